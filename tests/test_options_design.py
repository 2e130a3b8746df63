"""The options of rj.AugmentedLagrangian, each against what its docstring says, on problems whose
optimum and multipliers are known by hand: min (x - 2)^2 s.t. x = 1 (x* = 1, lambda* = 2);
min 100 x s.t. x >= 1 (x* = 1, nu* = 100); min -x (unbounded below); x <= -1 and x >= 1
(infeasible)."""

import jax.numpy as jnp
import numpy as np
import optax

import rotjax as rj

QUAD = lambda x: (x[0] - 2.0) ** 2
ONE = lambda x: x[0:1] - 1.0


def _rho(res):
    rho = np.asarray(res.history["rho"])
    return rho[np.isfinite(rho)]


def test_initial_penalty_and_its_growth():
    """rho = 2, growth = 3 and a decrease no step can meet (1e-6): the penalty starts at 2 and
    every outer update multiplies it by 3; with inner_steps = 1 every iteration is an outer
    update, so the growth starts one iteration earlier than with the default 200 inner steps."""
    runs = {}
    for steps in (1, 200):
        method = rj.AugmentedLagrangian(rho=2.0, growth=3.0, decrease=1e-6, inner_steps=steps)
        res = rj.optimize(QUAD, jnp.array([0.0]), equality=ONE, method=method, progress=False, max_steps=60)
        np.testing.assert_allclose(np.asarray(res.x), [1.0], atol=1e-6)
        np.testing.assert_allclose(np.asarray(res.multipliers["equality"]), [2.0], atol=1e-6)
        rho = _rho(res)
        assert rho[0] == 2.0
        ratios = rho[1:] / rho[:-1]
        assert np.all(np.isclose(ratios, 1.0) | np.isclose(ratios, 3.0)) and np.sum(np.isclose(ratios, 3.0)) >= 3
        k = np.log(float(res.rho) / 2.0) / np.log(3.0)
        assert abs(k - round(k)) < 1e-9  # the final penalty is 2 * 3^k
        runs[steps] = int(np.argmax(np.isclose(ratios, 3.0)))
    assert runs[1] < runs[200]


def test_multiplier_safeguard_is_reached_by_the_penalty():
    """The true multiplier (100) is above multiplier_max = 10: the run still converges to x = 1,
    reports the first-order estimate 100 (not clipped), and needs a larger penalty than with the
    default safeguard."""
    obj, cons = (lambda x: 100.0 * x[0]), (lambda x: 1.0 - x[0:1])
    default = rj.optimize(obj, jnp.array([3.0]), inequality=cons, progress=False)
    clipped = rj.optimize(obj, jnp.array([3.0]), inequality=cons, progress=False,
                          method=rj.AugmentedLagrangian(multiplier_max=10.0))
    for res in (default, clipped):
        assert res.message == "converged"
        np.testing.assert_allclose(np.asarray(res.x), [1.0], atol=1e-5)
        np.testing.assert_allclose(np.asarray(res.multipliers["inequality"]), [100.0], rtol=1e-5)
    assert float(clipped.rho) > float(default.rho)


def test_unbounded_threshold():
    """min -x by plain gradient steps of 0.5 (x0 = 0.5, |f(x0)| < 1): the run stops as unbounded at
    the first value below -unbounded, i.e. within one step (0.5) of it."""
    for u in (10.0, 40.0):
        res = rj.optimize(lambda x: -x[0], jnp.array([0.5]), optimizer=optax.sgd(0.5), progress=False,
                          throw=False, method=rj.AugmentedLagrangian(unbounded=u), max_steps=400)
        assert res.result == rj.RESULTS.design_unbounded
        assert -u - 0.5 <= float(res.value) < -u


def test_penalty_limit_ends_an_infeasible_run():
    """x <= -1 and x >= 1 cannot both hold: the run stops as infeasible once the penalty would
    pass rho_max, and the recorded penalty never exceeds it."""
    cons = lambda x: jnp.array([x[0] + 1.0, 1.0 - x[0]])
    for rho_max in (1e3, 1e6):
        res = rj.optimize(lambda x: x[0] ** 2, jnp.array([0.0]), inequality=cons, progress=False, throw=False,
                          method=rj.AugmentedLagrangian(rho_max=rho_max))
        assert res.result == rj.RESULTS.design_infeasible
        assert float(np.max(_rho(res))) <= rho_max and float(res.violation) >= 1.0 - 1e-6


def test_inner_tolerance_sets_the_first_outer_update():
    """Plain gradient steps of 0.1 on min (x - 2)^2 s.t. x = 1 from x0 = 0 with rho = 2: until the
    first outer update the multiplier is 0, so the iterates are those of the quadratic penalty
    problem, x_k = 1.5 - 1.5 * 0.6^k (gradient 4x - 6), and the first update comes at the first
    k with |4 x_k - 6| = 6 * 0.6^k <= inner_tol; the next iterate then moves by the new multiplier.
    So the recorded values follow (x_k - 2)^2 up to that k and leave it right after."""
    k = np.arange(60)
    penalty_only = (1.5 - 1.5 * 0.6**k - 2.0) ** 2
    for inner_tol, first_update in ((0.5, 5), (1e-2, 13), (None, 18)):  # default: max(tol, sqrt(tol)) = 1e-3
        expected = int(np.ceil(np.log(inner_tol / 6.0) / np.log(0.6))) if inner_tol is not None else 18
        assert expected == first_update  # (the closed form above, written out)
        res = rj.optimize(QUAD, jnp.array([0.0]), equality=ONE, optimizer=optax.sgd(0.1), progress=False,
                          tol=1e-6, max_steps=60, throw=False,
                          method=rj.AugmentedLagrangian(rho=2.0, inner_tol=inner_tol))
        value = np.asarray(res.history["value"])
        departs = np.abs(value - penalty_only) > 1e-9 * np.maximum(1.0, penalty_only)
        assert not np.any(departs[: first_update + 1])
        assert departs[first_update + 1]
