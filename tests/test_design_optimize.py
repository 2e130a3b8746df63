"""rj.optimize against known optima, closed forms and SciPy's SLSQP (finite-difference gradients)
on the same objectives.

References:

* Hock & Schittkowski problem 71: min x1 x4 (x1 + x2 + x3) + x3 s.t. x1 x2 x3 x4 >= 25,
  sum x_i^2 = 40, 1 <= x_i <= 5; f* = 17.0140173 at x* = (1, 4.7429994, 3.8211503, 1.3794082)
  (published optimum; x1 at its lower bound).
* The closest inertias to a nominal (Ix0, Iz0) with the pendulum's first branch point
  w_c = (Ix - Iz)^(-1/2) at or above w_r (by hand): the constraint is the half-plane
  Ix - Iz <= d = 1/w_r^2, so for Ix0 - Iz0 > d the optimum is the projection
  (Ix0, Iz0) - (Ix0 - Iz0 - d)/2 (1, -1); with g = w_r - w_c the multiplier is
  nu = 2 d^(3/2) (Ix0 - Iz0 - d) (from 2 (x - x0) + nu grad g = 0, grad g = (1, -1)/(2 d^(3/2))).
"""

import jax
import jax.numpy as jnp
import numpy as np
import optax
import pytest
from scipy.optimize import minimize

import rotjax as rj

M = rj.models


def _hs71(x):
    return x[0] * x[3] * (x[0] + x[1] + x[2]) + x[2]


def _hs71_eq(x):
    return jnp.array([jnp.sum(x**2) - 40.0])


def _hs71_ineq(x):
    return jnp.array([25.0 - jnp.prod(x)])


def _slsqp(fun, x0, *, eq=None, ineq=None, bounds=None):
    """SciPy SLSQP with its own finite-difference gradients on the same (numpy-wrapped) functions;
    scipy's inequality convention is c(x) >= 0."""
    cons = []
    if eq is not None:
        cons.append({"type": "eq", "fun": lambda x: np.asarray(eq(jnp.asarray(x)))})
    if ineq is not None:
        cons.append({"type": "ineq", "fun": lambda x: -np.asarray(ineq(jnp.asarray(x)))})
    return minimize(lambda x: float(fun(jnp.asarray(x))), np.asarray(x0), method="SLSQP", bounds=bounds,
                    constraints=cons, options={"ftol": 1e-10, "maxiter": 500})


def test_hs71_known_optimum_and_slsqp():
    x0 = jnp.array([1.0, 5.0, 5.0, 1.0])
    r = rj.optimize(_hs71, x0, equality=_hs71_eq, inequality=_hs71_ineq, lower=1.0, upper=5.0, progress=False)
    assert r.message == "converged"
    assert float(r.kkt) <= 1e-6 and float(r.violation) <= 1e-6
    np.testing.assert_allclose(float(r.value), 17.0140173, rtol=1e-7)
    np.testing.assert_allclose(r.x, [1.0, 4.7429994, 3.8211503, 1.3794082], atol=2e-6)
    ref = _slsqp(_hs71, x0, eq=_hs71_eq, ineq=_hs71_ineq, bounds=[(1, 5)] * 4)
    assert ref.success
    np.testing.assert_allclose(r.x, ref.x, atol=1e-5)
    np.testing.assert_allclose(float(r.value), ref.fun, rtol=1e-8)
    # first-order conditions by hand at the optimum: grad f + J_h^T lam + J_g^T nu = bound multipliers
    x = np.asarray(r.x)
    lam, nu = float(r.multipliers["equality"][0]), float(r.multipliers["inequality"][0])
    grad = np.asarray(jax.grad(_hs71)(r.x)) + lam * 2 * x + nu * (-np.prod(x) / x)
    np.testing.assert_allclose(grad[1:], 0.0, atol=1e-5)  # free coordinates
    assert grad[0] > 0  # x1 held at its lower bound by a positive bound multiplier
    assert nu > 0 and abs(_hs71_ineq(r.x)[0]) < 1e-6  # active inequality
    np.testing.assert_allclose(r.constraints["equality"], _hs71_eq(r.x), rtol=0, atol=1e-12)
    np.testing.assert_allclose(r.constraints["inequality"], _hs71_ineq(r.x), rtol=0, atol=1e-12)


def test_a_run_stopped_at_max_steps_reports_the_iterate_it_returns():
    # the loop's last step moves x before the iteration limit stops it; the value, the
    # violation and the constraints returned must be those of the x returned (they were the
    # previous iterate's: here a reported violation 0 at an x that violates g by 0.02)
    f = lambda x: jnp.sum((x - 3.0) ** 2) + jnp.sum(x**4)
    g = lambda x: x[0] - 0.5
    for steps in (1, 2, 3, 4):
        r = rj.optimize(f, jnp.ones(3), inequality=g, max_steps=steps, throw=False, progress=False)
        assert r.result == rj.RESULTS.design_max_steps
        assert float(r.value) == float(f(r.x))
        assert float(r.constraints["inequality"][0]) == float(g(r.x))
        assert float(r.violation) == max(float(g(r.x)), 0.0)
        assert r.constraints["equality"].shape == (0,)


_OMEGA_REQ = 1.3
_ID0 = jnp.array([1.0, 0.25])  # nominal (Ix, Iz), Iy = 0.8


def _closest(x):
    return jnp.sum((x - _ID0) ** 2)


def _branch_point_margin(x):
    # throw=False: a line search may try inertias without a branch point near the guess; a
    # failed solve is NaN there, which the line search steps back from
    c = rj.critical_speed(M.UniversalJointPendulum(Ix=x[0], Iy=0.8, Iz=x[1]), 1.0, mode=jnp.array([0.0, 1.0]),
                          throw=False)
    return jnp.array([_OMEGA_REQ - jnp.where(c.success, c.omega, jnp.nan)])


@pytest.mark.slow  # 20 s of compiling on a cold cache (CI runs the slow checks)
def test_closed_form_optimum_of_a_critical_speed_constraint():
    r = rj.optimize(_closest, _ID0, inequality=_branch_point_margin, lower=0.01, tol=1e-9, progress=False)
    d = 1.0 / _OMEGA_REQ**2
    gap = float(_ID0[0] - _ID0[1]) - d
    exact = np.asarray(_ID0) - 0.5 * gap * np.array([1.0, -1.0])
    np.testing.assert_allclose(r.x, exact, rtol=1e-8)
    np.testing.assert_allclose(float(r.multipliers["inequality"][0]), 2 * d**1.5 * gap, rtol=1e-7)
    assert float(r.kkt) <= 1e-9 and float(r.violation) <= 1e-9
    ref = _slsqp(_closest, _ID0, ineq=_branch_point_margin, bounds=[(0.01, None)] * 2)
    np.testing.assert_allclose(r.x, ref.x, atol=1e-6)


def test_rosenbrock_with_an_active_bound_against_slsqp():
    rosen = lambda x: (1 - x[0]) ** 2 + 100 * (x[1] - x[0] ** 2) ** 2
    x0 = jnp.array([-1.2, 1.0])
    r = rj.optimize(rosen, x0, upper=jnp.array([0.5, jnp.inf]), progress=False)
    ref = _slsqp(rosen, x0, bounds=[(None, 0.5), (None, None)])
    np.testing.assert_allclose(r.x, [0.5, 0.25], atol=1e-6)  # by hand: x2 = x1^2 on the bound
    np.testing.assert_allclose(r.x, ref.x, atol=1e-5)
    assert float(r.kkt) <= 1e-6


def test_history_and_pytree_variables():
    x0 = {"a": jnp.array(0.0), "b": jnp.zeros(2)}
    f = lambda x: (x["a"] - 1.0) ** 2 + jnp.sum((x["b"] - jnp.array([2.0, -3.0])) ** 2)
    r = rj.optimize(f, x0, equality=lambda x: x["a"] + x["b"][0] - 1.0, lower={"a": 0.0, "b": -1.0},
                    progress=False)
    # by hand: b1 = -1 at its bound; a + b0 = 1 with a - 1 = b0 - 2 -> a = 0, b0 = 1
    np.testing.assert_allclose(r.x["a"], 0.0, atol=1e-6)
    np.testing.assert_allclose(r.x["b"], [1.0, -1.0], atol=1e-6)
    n = int(r.num_steps)
    v = np.asarray(r.history["value"])
    assert np.all(np.isfinite(v[:n])) and np.all(np.isnan(v[n:]))
    np.testing.assert_allclose(v[n - 1], float(r.value))
    assert int(r.num_evaluations) >= n


def test_progress_chunks_give_the_same_iterates():
    kw = dict(equality=_hs71_eq, inequality=_hs71_ineq, lower=1.0, upper=5.0)
    x0 = jnp.array([1.0, 5.0, 5.0, 1.0])
    a = rj.optimize(_hs71, x0, progress=False, **kw)
    b = rj.optimize(_hs71, x0, progress=True, chunk=7, **kw)
    assert int(a.num_steps) == int(b.num_steps)
    np.testing.assert_array_equal(np.asarray(a.x), np.asarray(b.x))


def test_any_optax_transformation():
    # a fixed-step method on a bound-constrained quadratic (by hand: x = (2.5, -1))
    f = lambda x: jnp.sum((x - jnp.array([3.0, -1.0])) ** 2)
    r = rj.optimize(f, jnp.zeros(2), optimizer=optax.sgd(0.25), upper=2.5, max_steps=500, progress=False)
    np.testing.assert_allclose(r.x, [2.5, -1.0], atol=1e-6)
    # L-BFGS with a backtracking line search instead of the default zoom line search (it needs
    # the value_fn the optimiser passes) on the constrained HS71
    tx = optax.chain(optax.scale_by_lbfgs(), optax.scale(-1.0),
                     optax.scale_by_backtracking_linesearch(max_backtracking_steps=40))
    r = rj.optimize(_hs71, jnp.array([1.0, 5.0, 5.0, 1.0]), equality=_hs71_eq, inequality=_hs71_ineq, lower=1.0,
                    upper=5.0, optimizer=tx, max_steps=2000, progress=False)
    np.testing.assert_allclose(float(r.value), 17.0140173, rtol=1e-7)


def test_jit_and_vmap():
    f = lambda x: jnp.sum((x - 2.0) ** 2)
    run = lambda x0: rj.optimize(f, x0, upper=1.5, progress=False).x
    np.testing.assert_allclose(jax.jit(run)(jnp.zeros(2)), [1.5, 1.5], atol=1e-7)
    np.testing.assert_allclose(jax.vmap(run)(jnp.array([[0.0, 0.0], [1.0, -3.0]])), 1.5, atol=1e-7)


def test_infeasible_and_unbounded_problems_end_with_clear_messages():
    r = rj.optimize(lambda x: jnp.sum(x**2), jnp.array([1.0]), equality=lambda x: x**2 + 1.0, throw=False,
                    progress=False)
    assert r.result == rj.RESULTS.design_infeasible and float(r.violation) >= 1.0 - 1e-9
    with pytest.raises(rj.RotjaxError, match="infeasible"):
        rj.optimize(lambda x: jnp.sum(x**2), jnp.array([1.0]), equality=lambda x: x**2 + 1.0, progress=False)
    with pytest.raises(rj.RotjaxError, match="unbounded"):
        rj.optimize(lambda x: -x[0], jnp.array([1.0]), progress=False)
    with pytest.raises(rj.RotjaxError, match="max_steps"):
        rj.optimize(lambda x: (1 - x[0]) ** 2 + 100 * (x[1] - x[0] ** 2) ** 2, jnp.array([-1.2, 1.0]), max_steps=3,
                    progress=False)
    with pytest.raises(ValueError, match="not finite at x0"):
        rj.optimize(lambda x: jnp.log(x[0]), jnp.array([-1.0]), progress=False)
    r = rj.optimize(lambda x: jnp.log(x[0]) ** 2, jnp.array([-1.0]), throw=False, progress=False)
    assert r.result == rj.RESULTS.design_nonfinite
