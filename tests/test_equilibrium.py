"""Relative equilibria: Newton solves checked against closed forms derived by hand here,
derivatives against finite differences, batching against the unbatched solves."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import rotjax as rj
from rotjax.models import BeadOnHoop, RadialSpringDisc, TransverseSpringDisc, UniversalJointPendulum

IX, IY, IZ = 1.0, 0.8, 0.05
PEND = UniversalJointPendulum(Ix=IX, Iy=IY, Iz=IZ)


# Closed forms (derived from (43) by hand, not from the library):
# V_eff = -1/2 w^2 ((Iz c1^2 + Iy s1^2) c2^2 + Ix s2^2) - c1 c2, so with phi1 = 0 the branch is
# cos(phi2) = 1/((Ix - Iz) w^2) and with phi2 = 0 it is cos(phi1) = 1/((Iy - Iz) w^2).
def branch_a(w):
    return np.array([0.0, np.arccos(1.0 / ((IX - IZ) * w**2))])


def branch_b(w):
    return np.array([np.arccos(1.0 / ((IY - IZ) * w**2)), 0.0])


@pytest.mark.parametrize("w,guess,exact", [
    (1.2, [0.0, 0.5], branch_a(1.2)),
    (1.5, [0.9, 0.0], branch_b(1.5)),
    (0.7, [0.1, -0.1], np.zeros(2)),
])
def test_pendulum_closed_forms(w, guess, exact):
    eq = rj.equilibrium(PEND, omega=w, guess=jnp.array(guess))
    assert eq.success and eq.result == rj.RESULTS.successful and eq.message == "converged"
    np.testing.assert_allclose(eq.q, exact, atol=1e-12)
    assert float(eq.residual) < 1e-12
    # momentum dL/domega at rest: (Iz c1^2 + Iy s1^2) c2^2 w + Ix s2^2 w
    c1, c2, s1, s2 = np.cos(exact[0]), np.cos(exact[1]), np.sin(exact[0]), np.sin(exact[1])
    np.testing.assert_allclose(eq.momentum, ((IZ * c1**2 + IY * s1**2) * c2**2 + IX * s2**2) * w, rtol=1e-12)


def test_bead_on_hoop():
    bead = BeadOnHoop(R=0.5, g=9.81)
    w = 6.0
    eq = rj.equilibrium(bead, omega=w, guess=jnp.array([1.0]))
    np.testing.assert_allclose(np.cos(eq.q[0]), 9.81 / (0.5 * w**2), rtol=1e-12)


DISC = dict(I=1.0, m=1.0, m1=1.0, k=1.0, r=1.0)  # alpha = 1/2


@pytest.mark.parametrize("M,guess", [(1.0, [1.3]), (3.0, [-1.2]), (3.0, [-0.3])])
def test_radial_disc_momentum(M, guess):
    disc = RadialSpringDisc(**DISC)
    a, k, r, inertia = 0.5, 1.0, 1.0, 1.0
    eq = rj.equilibrium(disc, momentum=M, guess=jnp.array(guess))
    x, w = float(eq.q[0]), float(eq.omega)
    np.testing.assert_allclose((k - a * w**2) * x - k * r, 0.0, atol=1e-12)  # (29)
    np.testing.assert_allclose((inertia + a * x**2) * w, M, rtol=1e-12)  # (30)
    assert float(eq.momentum) == M


def test_transverse_disc_momentum():
    disc = TransverseSpringDisc(**DISC)
    eq = rj.equilibrium(disc, momentum=5.0, guess=jnp.array([1.0]), omega_guess=1.4)
    np.testing.assert_allclose(eq.omega**2, 1.0 / 0.5, rtol=1e-12)  # omega^2 = k/alpha
    y = float(eq.q[0])
    np.testing.assert_allclose((1.0 + 0.5 * (1.0 + y**2)) * float(eq.omega), 5.0, rtol=1e-12)


_amended_hessian = jax.jit(jax.hessian(lambda d, q: rj.amended_potential(d, q, 3.0), argnums=1))
_amended_grad = jax.jit(jax.grad(lambda d, q: rj.amended_potential(d, q, 3.0), argnums=1))


def test_amended_stiffness_matches_hand_formula_and_autodiff_hessian():
    # K_M = k - a w^2 + 4 a^2 w^2 x^2 / (I + a x^2) for the radial disc (hand-derived Routhian).
    disc = RadialSpringDisc(**DISC)
    for guess in ([-1.2], [-0.3], [1.5]):
        eq = rj.equilibrium(disc, momentum=3.0, guess=jnp.array(guess))
        x, w = float(eq.q[0]), float(eq.omega)
        hand = 1.0 - 0.5 * w**2 + 4 * 0.25 * w**2 * x**2 / (1.0 + 0.5 * x**2)
        lin = rj.free_linearization(disc, eq.q, eq.omega)
        np.testing.assert_allclose(lin.K[0, 0], hand, rtol=1e-12)
        hess = _amended_hessian(disc, eq.q)
        np.testing.assert_allclose(hess[0, 0], hand, rtol=1e-9)
        # reduced mass at fixed M: alpha (the x-velocity does not couple to omega here)
        np.testing.assert_allclose(lin.M[0, 0], 0.5, rtol=1e-12)
        # gradient of the amended potential vanishes at the equilibrium
        g = _amended_grad(disc, eq.q)
        assert abs(float(g[0])) < 1e-10


def test_transverse_routh_gyroscopic_free_of_sign_errors():
    # Transverse disc at y=0: L has the term a r w ydot, L_{ydot w} = a r, so the Routh mass is
    # a - (a r)^2/(I + a r^2) (hand computation); no gyroscopic matrix in one dof.
    disc = TransverseSpringDisc(**DISC)
    lin = rj.free_linearization(disc, jnp.zeros(1), 0.7)
    np.testing.assert_allclose(lin.M[0, 0], 0.5 - 0.25 / 1.5, rtol=1e-12)
    np.testing.assert_allclose(lin.K[0, 0], 1.0 - 0.5 * 0.49, rtol=1e-12)


def _qa(w):
    return rj.equilibrium(PEND, omega=w, guess=jnp.array([0.0, 0.7])).q


def test_forward_mode_in_omega_first_and_second_order():
    w, h = 1.3, 1e-5
    d1 = jax.jit(jax.jacfwd(_qa))(w)
    fd1 = (branch_a(w + h) - branch_a(w - h)) / (2 * h)
    np.testing.assert_allclose(d1, fd1, rtol=1e-8, atol=1e-10)
    # exact: d phi2/dw = 2/(a w^3 sin phi2), a = Ix - Iz
    a = IX - IZ
    phi2 = branch_a(w)[1]
    np.testing.assert_allclose(d1[1], 2.0 / (a * w**3 * np.sin(phi2)), rtol=1e-12)
    d2 = jax.jit(jax.jacfwd(jax.jacfwd(_qa)))(w)
    h2 = 1e-4
    fd2 = (branch_a(w + h2) - 2 * branch_a(w) + branch_a(w - h2)) / h2**2
    np.testing.assert_allclose(d2, fd2, rtol=1e-5, atol=1e-8)
    np.testing.assert_allclose(jax.jit(jax.jacrev(_qa))(w), d1, rtol=1e-12)


def test_grad_wrt_parameter_matches_central_differences():
    def phi2(ix, iz):
        pend = UniversalJointPendulum(Ix=ix, Iy=IY, Iz=iz)
        return rj.equilibrium(pend, omega=1.3, guess=jnp.array([0.0, 0.7])).q[1]

    g = jax.jit(jax.grad(phi2, argnums=(0, 1)))(IX, IZ)
    h = 1e-6
    fd = [(phi2(IX + h, IZ) - phi2(IX - h, IZ)) / (2 * h), (phi2(IX, IZ + h) - phi2(IX, IZ - h)) / (2 * h)]
    np.testing.assert_allclose(g, fd, rtol=1e-7)

    def disc_x(k):
        disc = RadialSpringDisc(I=1.0, m=1.0, m1=1.0, k=k, r=1.0)
        return rj.equilibrium(disc, momentum=3.0, guess=jnp.array([-1.2])).q[0]

    gk = jax.jit(jax.grad(disc_x))(1.0)
    np.testing.assert_allclose(gk, (disc_x(1.0 + h) - disc_x(1.0 - h)) / (2 * h), rtol=1e-7)


def test_vmap_over_parameter_equals_unbatched():
    ixs = jnp.array([0.9, 1.0, 1.1, 1.2])

    def solve(ix):
        pend = UniversalJointPendulum(Ix=ix, Iy=IY, Iz=IZ)
        return rj.equilibrium(pend, omega=1.3, guess=jnp.array([0.0, 0.9]), throw=False)

    batched = jax.vmap(solve)(ixs)
    assert batched.q.shape == (4, 2) and bool(jnp.all(batched.success))
    for i, ix in enumerate(ixs):
        single = solve(ix)
        np.testing.assert_allclose(batched.q[i], single.q, rtol=1e-13, atol=1e-14)
        np.testing.assert_allclose(np.cos(single.q[1]), 1.0 / ((float(ix) - IZ) * 1.69), rtol=1e-12)


def test_failures_are_errors_or_status():
    with pytest.raises(rj.RotjaxError, match="did not converge"):
        rj.equilibrium(PEND, omega=1.2, guess=jnp.array([0.0, 0.5]), max_steps=1)
    eq = jax.jit(lambda w: rj.equilibrium(PEND, omega=w, guess=jnp.array([0.0, 0.5]), max_steps=1, throw=False))(1.2)
    assert eq.result == rj.RESULTS.newton_max_steps and not bool(eq.success)
    with pytest.raises(Exception, match="did not converge"):  # throw=True under jit: a runtime error
        jax.block_until_ready(jax.jit(lambda w: rj.equilibrium(PEND, omega=w, guess=jnp.array([0.0, 0.5]),
                                                               max_steps=1).q)(1.2))
    # no equilibrium at all: at alpha w^2 = k exactly, (29) reads 0 x = k r (singular Jacobian):
    # a failure status, never a silent answer
    disc = RadialSpringDisc(I=1.0, m=1.0, m1=1.0, k=2.0, r=1.0)
    eq = rj.equilibrium(disc, omega=2.0, guess=jnp.array([1.0]), throw=False)
    assert eq.result != rj.RESULTS.successful, eq.q
    with pytest.raises(rj.RotjaxError, match="did not converge|non-finite|failed"):
        rj.equilibrium(disc, omega=2.0, guess=jnp.array([1.0]))


def test_any_solver_optimistix_root_find_takes():
    """A least-squares solver (Levenberg-Marquardt) and a minimiser (BFGS) are accepted as well as
    root finders, and find the bead's leaning equilibrium cos(theta) = g / (R w^2)."""
    import optimistix as optx

    bead = BeadOnHoop(m=1.0, R=1.0, g=1.0)
    for solver in (optx.Newton(rtol=1e-12, atol=1e-12), optx.LevenbergMarquardt(rtol=1e-12, atol=1e-12),
                   optx.BFGS(rtol=1e-12, atol=1e-12)):
        eq = rj.equilibrium(bead, omega=1.7, guess=jnp.array([1.0]), solver=solver, max_steps=256)
        np.testing.assert_allclose(np.cos(float(eq.q[0])), 1 / 1.7**2, rtol=1e-8)


def test_bad_input_is_valueerror():
    with pytest.raises(ValueError, match="exactly one"):
        rj.equilibrium(PEND, guess=jnp.zeros(2))
    with pytest.raises(ValueError, match="exactly one"):
        rj.equilibrium(PEND, omega=1.0, momentum=1.0, guess=jnp.zeros(2))
    with pytest.raises(ValueError, match="guess"):
        rj.equilibrium(PEND, omega=1.0, guess=jnp.zeros(3))
    with pytest.raises(ValueError, match="guess"):
        rj.equilibrium(PEND, omega=1.0, guess=jnp.array([0.0, jnp.nan]))
    with pytest.raises(ValueError, match="omega"):
        rj.equilibrium(PEND, omega=jnp.ones(3), guess=jnp.zeros(2))
    with pytest.raises(ValueError, match="omega"):
        rj.equilibrium(PEND, omega=np.inf, guess=jnp.zeros(2))
    with pytest.raises(ValueError, match="model"):
        rj.equilibrium("pendulum", omega=1.0, guess=jnp.zeros(2))


def test_float32_accuracy_measured():
    pend32 = UniversalJointPendulum(Ix=jnp.float32(IX), Iy=jnp.float32(IY), Iz=jnp.float32(IZ))
    eq = rj.equilibrium(pend32, omega=jnp.float32(1.2), guess=jnp.array([0.0, 0.5], jnp.float32))
    assert eq.q.dtype == jnp.float32
    err = abs(float(eq.q[1]) - branch_a(1.2)[1])
    assert err < 1e-5, err  # measured ~1e-7 (a few ulps of float32)
