"""rj.critical_speed against closed forms and hand-written references derived in this file.

References (independent of the library):

* universal-joint pendulum (43), gravity mgl: at q = 0, K = diag(mgl - (Iy - Iz) w^2,
  mgl - (Ix - Iz) w^2), so the branch points are w^2 = mgl/(Ix - Iz) (mode phi2) and
  w^2 = mgl/(Iy - Iz) (mode phi1) (Proposition 6.1); with w = (mgl/(Ix - Iz))^(1/2),
  dw/dIx = -w/(2 (Ix - Iz)), dw/dIz = +w/(2 (Ix - Iz)), dw/dIy = 0, dw/dmgl = w/(2 mgl).
* offset pendulum (hinge at distance a from the axis, in the rotating plane, l = m = 1):
  L = phi'^2/2 + w^2 (a + sin phi)^2/2 + g cos phi, R = g sin phi - w^2 (a + sin phi) cos phi,
  K = dR/dphi = g cos phi - w^2 (cos^2 phi - (a + sin phi) sin phi). A fold of the inward branch
  solves R = K = 0 (scipy.optimize.fsolve on these two hand-written functions).
* Euler-Bernoulli beam (15)-(16), pinned hub of radius r: the straight state u2 = 0 is an
  equilibrium at every rate; the effective potential is V - T(q, 0, w) with
  T(q, 0, w) = rho w^2/2 int((x + u1 + r)^2 + u2^2): its u2-block is K_EI - w^2 M_u2 (no tension
  term, independent of r). So the stiffness is singular exactly when w^2 is an eigenvalue of
  (K_EI, M_u2), i.e. at the first non-rotating bending frequency of the same discretisation with
  rhoI = 0 (the rotary term rhoI (alpha' + w)^2/2 adds no stiffness at rest, so with rhoI > 0 the
  divergence stays there, above the beam's own first frequency), which converges at order 4
  (cubic Hermite) to (beta l)^2 sqrt(EI/rhoA)/l^2,
  cos(beta l) cosh(beta l) = -1. w scales like sqrt(EI/rhoA)/l^2: dw/dEI = w/(2 EI),
  dw/drhoA = -w/(2 rhoA).
* rotating string (Section 5.2): the transverse stiffness c(x) = k(1 - 1/|u_x|) of the straight
  equilibrium turns negative at the outer end above the slack speed a l cot(a l) = 1/sigma
  (a = w sqrt(rho/k)); a discrete string then has a negative stiffness eigenvalue once the region
  c < 0 holds about an element, so its first critical speed lies above the slack speed and tends to
  it at first order in h; the paper's w_c = pi sqrt(k)/(2 l) (where c is singular) is far above.
* inverted universal-joint pendulum q = (0, pi) (phi2 = pi + psi): expanding (43),
  M = diag(Ix, Iy), G = w h [[0, -1], [1, 0]] with h = Ix + Iy - Iz, K = diag(-1 - w^2 (Iy - Iz),
  -1 - w^2 (Ix - Iz)) (negative definite: no divergence at any rate), and
  det(lam^2 M + lam G + K) = a mu^2 + b mu + c in mu = lam^2 with a = Ix Iy,
  b = Ix K22 + Iy K11 + w^2 h^2, c = K11 K22. Undamped, the spectrum is on the imaginary axis iff
  b > 0 and b^2 >= 4 a c: the flutter onset is the root of b^2 - 4 a c (brentq), where the two
  frequencies collide at nu^2 = b/(2a) (docs/paper-notes.md, L3).
"""

import warnings

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.optimize import brentq, fsolve

import rotjax as rj
from rotjax import AbstractModel
from rotjax._core._validate import as_param

M = rj.models
IX, IY, IZ = 1.0, 0.8, 0.05


def _uj(Ix=IX, Iy=IY, Iz=IZ, mgl=1.0):
    return M.UniversalJointPendulum(Ix=Ix, Iy=Iy, Iz=Iz, mgl=mgl)


_uj_omega = jax.jit(lambda Ix, Iy, Iz, mgl: rj.critical_speed(_uj(Ix, Iy, Iz, mgl), 0.9).omega)


def test_uj_pendulum_branch_points_proposition_6_1():
    c1 = rj.critical_speed(_uj(), 0.9)
    c2 = rj.critical_speed(_uj(), 1.3)
    np.testing.assert_allclose(c1.omega**2, 1.0 / (IX - IZ), rtol=1e-13)
    np.testing.assert_allclose(c2.omega**2, 1.0 / (IY - IZ), rtol=1e-13)
    np.testing.assert_allclose(jnp.abs(c1.mode), [0.0, 1.0], atol=1e-12)  # into phi2
    np.testing.assert_allclose(jnp.abs(c2.mode), [1.0, 0.0], atol=1e-12)  # into phi1
    np.testing.assert_allclose(c1.q, 0.0, atol=1e-14)
    assert bool(c1.branch_point) and bool(c2.branch_point) and c1.message == "converged"
    # from the unstable side of the first branch point; from 1.1 the nearest predicted crossing is
    # the second one (eigenvalues 0.0925 and -0.1495 at w = 1.1, slopes -1.65 and -2.09)
    np.testing.assert_allclose(rj.critical_speed(_uj(), 1.05).omega ** 2, 1.0 / (IX - IZ), rtol=1e-13)
    np.testing.assert_allclose(rj.critical_speed(_uj(), 1.1).omega ** 2, 1.0 / (IY - IZ), rtol=1e-13)


def test_uj_pendulum_derivatives_forward_and_reverse():
    args = (IX, IY, IZ, 1.0)
    w = (1.0 / (IX - IZ)) ** 0.5
    exact = np.array([-w / (2 * (IX - IZ)), 0.0, w / (2 * (IX - IZ)), w / 2])
    rev = np.array(jax.grad(_uj_omega, argnums=(0, 1, 2, 3))(*args))
    np.testing.assert_allclose(rev, exact, rtol=1e-10, atol=1e-12)
    fwd = np.array([jax.jvp(lambda t: _uj_omega(*(a + t * (i == j) for j, a in enumerate(args))), (0.0,), (1.0,))[1]
                    for i in range(4)])
    np.testing.assert_allclose(fwd, exact, rtol=1e-10, atol=1e-12)
    # central differences, step h = 1e-5 (truncation ~ h^2 w''' ~ 1e-10, Newton converged to ~1e-16)
    h = 1e-5
    for i in range(4):
        up = [a + h * (j == i) for j, a in enumerate(args)]
        dn = [a - h * (j == i) for j, a in enumerate(args)]
        cd = (float(_uj_omega(*up)) - float(_uj_omega(*dn))) / (2 * h)
        assert abs(cd - rev[i]) <= 1e-6 * max(abs(rev[i]), 1e-3 * abs(w))


@pytest.mark.slow
def test_vmap_over_parameters():
    ixs = jnp.array([0.9, 1.0, 1.2])
    ws = jax.vmap(lambda a: _uj_omega(a, IY, IZ, 1.0))(ixs)
    np.testing.assert_allclose(ws**2, 1.0 / (ixs - IZ), rtol=1e-12)


def test_agrees_with_continuation_branch_points():
    d = rj.continuation(_uj(), jnp.zeros(2), omega=(0.0, 2.0))
    bps = sorted(p.omega for p in d.special_points if p.kind == "branch_point")
    ours = [float(rj.critical_speed(_uj(), g).omega) for g in (0.9, 1.3)]
    np.testing.assert_allclose(ours, bps, rtol=1e-9)


@pytest.mark.slow
def test_series_and_undeformed_kinds_on_the_pendulum():
    # q = 0 is the equilibrium at every rate and K(0, w) is exactly quadratic in w: all kinds agree
    for kind in ("undeformed", "series"):
        c = rj.critical_speed(_uj(), 0.9, kind=kind)
        np.testing.assert_allclose(c.omega**2, 1.0 / (IX - IZ), rtol=1e-12)


# ---- a fold ----------------------------------------------------------------------------------


class OffsetPendulum(AbstractModel):
    """Pendulum in the rotating plane hinged at distance a from the axis (test model)."""

    a: jax.Array = eqx.field(converter=as_param, default=0.1)
    g: jax.Array = eqx.field(converter=as_param, default=1.0)

    def lagrangian(self, q, qdot, omega):
        p = q[0]
        return 0.5 * qdot[0] ** 2 + 0.5 * omega**2 * (self.a + jnp.sin(p)) ** 2 + self.g * jnp.cos(p)

    def undeformed(self):
        return jnp.zeros(1, dtype=jnp.result_type(self.a))


def _fold_by_hand(a, g=1.0):
    def eqs(z):
        p, w = z
        r = g * np.sin(p) - w**2 * (a + np.sin(p)) * np.cos(p)
        k = g * np.cos(p) - w**2 * (np.cos(p) ** 2 - (a + np.sin(p)) * np.sin(p))
        return [r, k]

    p, w = fsolve(eqs, [-0.5, 1.2], xtol=1e-13)
    assert max(abs(v) for v in eqs([p, w])) < 1e-13
    return p, w


_fold_omega = jax.jit(lambda a: rj.critical_speed(OffsetPendulum(a=a), 1.2, guess=jnp.array([-0.7])).omega)


def test_fold_of_the_offset_pendulum_and_its_derivative():
    c = rj.critical_speed(OffsetPendulum(), 1.2, guess=jnp.array([-0.7]))
    p_ref, w_ref = _fold_by_hand(0.1)
    assert not bool(c.branch_point)  # the fold system was chosen
    np.testing.assert_allclose([float(c.q[0]), float(c.omega)], [p_ref, w_ref], rtol=1e-12)
    # d omega_fold / d a: implicit derivative vs central differences of the hand-written fold,
    # step h = 1e-5 (fsolve to 1e-15: error ~ 1e-10)
    h = 1e-5
    cd = (_fold_by_hand(0.1 + h)[1] - _fold_by_hand(0.1 - h)[1]) / (2 * h)
    g_rev = float(jax.grad(_fold_omega)(0.1))
    g_fwd = float(jax.jvp(_fold_omega, (0.1,), (1.0,))[1])
    assert abs(g_rev - cd) <= 1e-6 * abs(cd)
    assert abs(g_fwd - cd) <= 1e-6 * abs(cd)
    # the same fold as rj.continuation's special point
    d = rj.continuation(OffsetPendulum(), jnp.array([-0.3]), omega=(0.5, 3.0), start=2.0)
    folds = [p.omega for p in d.special_points if p.kind == "fold"]
    assert len(folds) == 1
    np.testing.assert_allclose(float(c.omega), folds[0], rtol=1e-10)


def test_branch_point_system_refuses_a_fold():
    out = rj.critical_speed(OffsetPendulum(), 1.2, guess=jnp.array([-0.7]), point="branch_point", throw=False)
    assert not bool(out.success)


# ---- the Euler-Bernoulli beam's divergence ------------------------------------------------------

BETA1 = brentq(lambda b: np.cos(b) * np.cosh(b) + 1.0, 1.5, 2.5)  # 1.8751...
EB_EXACT = BETA1**2  # EI = rhoA = l = 1


@pytest.fixture(scope="module")
def eb2():
    beam = M.EulerBernoulliBeam(n=2)
    return rj.critical_speed(beam, 3.0), float(rj.linearize(beam, omega=0.0, kind="exact").frequencies()[0])


def test_euler_bernoulli_divergence_at_first_bending_frequency(eb2):
    c, w0 = eb2
    assert bool(c.branch_point)
    np.testing.assert_allclose(float(c.omega), w0, rtol=1e-9)  # the discrete identity
    u1, u2 = M.EulerBernoulliBeam(n=2).split(c.mode)
    assert float(jnp.sum(u1**2)) < 1e-20  # a purely transverse (in-plane bending) mode
    assert 0 < float(c.omega) - EB_EXACT < 2e-3  # Rayleigh-Ritz: from above; n = 2 cubic elements


def test_euler_bernoulli_divergence_with_rotary_inertia(eb2):
    # the centrifugal term rho w^2 u2^2 / 2 acts on the translational mass only, so with rhoI > 0 the
    # divergence stays at the frequency of the beam without rotary inertia, above its own first
    # non-rotating frequency
    beam = M.EulerBernoulliBeam(n=2, rhoI=0.01)
    c = rj.critical_speed(beam, 3.0)
    np.testing.assert_allclose(float(c.omega), float(eb2[0].omega), rtol=1e-10)
    assert float(rj.linearize(beam, omega=0.0, kind="exact").frequencies()[0]) < float(c.omega) - 0.05


@pytest.mark.slow
def test_euler_bernoulli_divergence_converges_at_order_4():
    errs = [float(rj.critical_speed(M.EulerBernoulliBeam(n=n), 3.0).omega) - EB_EXACT for n in (2, 4, 8)]
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all((orders > 3.6) & (orders < 4.4)), orders
    assert errs[-1] < 1e-5


def test_euler_bernoulli_divergence_independent_of_hub_radius(eb2):
    c = rj.critical_speed(M.EulerBernoulliBeam(n=2, hub=M.Hub(radius=0.5)), 3.0)
    np.testing.assert_allclose(float(c.omega), float(eb2[0].omega), rtol=1e-10)


@pytest.mark.slow
def test_euler_bernoulli_divergence_derivatives():
    f = lambda p: rj.critical_speed(M.EulerBernoulliBeam(n=2, EI=p[0], rhoA=p[1]), 3.0 * (p[0] / p[1]) ** 0.5).omega
    p = jnp.array([2.0, 1.5])
    w = float(f(p))
    g = jax.grad(f)(p)
    np.testing.assert_allclose(np.asarray(g), [w / (2 * 2.0), -w / (2 * 1.5)], rtol=1e-8)


@pytest.mark.slow
def test_undeformed_no_shear_beam_is_the_naive_divergence(eb2):
    c = rj.critical_speed(M.NoShearBeam(n=2), 3.0, kind="undeformed")
    np.testing.assert_allclose(float(c.omega), float(eb2[0].omega), rtol=1e-9)


# ---- the string -------------------------------------------------------------------------------


def _slack_factor(sigma):
    return brentq(lambda z: z / np.tan(z) - 1.0 / sigma, 1e-6, np.pi / 2 - 1e-9, xtol=1e-13)


def _string_critical(n, sigma):
    w_slack = _slack_factor(sigma)  # k = rho = l = 1
    s = M.RotatingString(n=n, k=1.0, sigma=sigma)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", M.StringSpeedWarning)
        c = rj.critical_speed(s, w_slack, guess=s.exact_equilibrium(w_slack))
        u1, u2 = s.split(c.mode)
        assert float(jnp.sum(u1**2)) < 1e-20  # transverse
        # no singular stiffness below the value found: K positive definite there
        for w in (0.5 * w_slack, 0.999 * float(c.omega)):
            q = rj.equilibrium(s, omega=w, guess=s.exact_equilibrium(w)).q
            assert float(jnp.linalg.eigvalsh(rj.stiffness_matrix(s, q, w))[0]) > 0
    return float(c.omega) - w_slack, w_slack


@pytest.mark.slow  # ~25 s of compilation; CI runs it
def test_string_first_critical_speed_is_above_the_slack_speed_far_below_omega_c():
    excess, w_slack = _string_critical(8, 1.5)
    assert 0 < excess < 0.1 * w_slack
    assert w_slack + excess < 0.7 * np.pi / 2  # the paper's w_c = pi sqrt(k)/(2 l)


@pytest.mark.slow
def test_string_first_critical_speed_tends_to_the_slack_speed_at_order_1():
    excess = [_string_critical(n, 1.5)[0] for n in (8, 16, 32)]
    orders = np.log2(np.array(excess[:-1]) / np.array(excess[1:]))
    assert np.all((orders > 0.9) & (orders < 1.2)), orders


# ---- flutter and failures ---------------------------------------------------------------------


def _inverted_onset(Ix, Iy, Iz):
    def parts(w):
        k11, k22 = -1 - w**2 * (Iy - Iz), -1 - w**2 * (Ix - Iz)
        a, b = Ix * Iy, Ix * k22 + Iy * k11 + w**2 * (Ix + Iy - Iz) ** 2
        return b * b - 4 * a * k11 * k22, a, b

    w = brentq(lambda w: parts(w)[0], 10.0, 25.0, xtol=1e-14)
    _, a, b = parts(w)
    return w, (b / (2 * a)) ** 0.5


INVERTED = jnp.array([0.0, jnp.pi])


def test_flutter_is_reported_not_mistaken_for_a_divergence():
    p = M.UniversalJointPendulum(Ix=1.0, Iy=0.9, Iz=0.1)
    out = rj.critical_speed(p, 15.0, guess=INVERTED, throw=False)
    assert not bool(out.success)
    with pytest.raises(rj.RotjaxError, match="flutter"):
        rj.critical_speed(p, 15.0, guess=INVERTED)


@pytest.mark.slow  # 17 s of compiling on a cold cache (CI runs the slow checks)
def test_flutter_onset_of_the_inverted_pendulum():
    w_ref, nu_ref = _inverted_onset(1.0, 0.9, 0.1)
    p = M.UniversalJointPendulum(Ix=1.0, Iy=0.9, Iz=0.1)
    for start in (15.0, 22.0):  # from the fluttering side and from the gyroscopically stable side
        c = rj.critical_speed(p, start, guess=INVERTED, point="flutter")
        assert c.instability == "flutter"
        np.testing.assert_allclose([float(c.omega), float(c.frequency)], [w_ref, nu_ref], rtol=1e-10)
    # d omega / d Iz: implicit derivative vs central differences of the hand-written onset, h = 1e-5
    f = lambda iz: rj.critical_speed(M.UniversalJointPendulum(Ix=1.0, Iy=0.9, Iz=iz), 18.0, guess=INVERTED,
                                     point="flutter").omega
    h = 1e-5
    cd = (_inverted_onset(1.0, 0.9, 0.1 + h)[0] - _inverted_onset(1.0, 0.9, 0.1 - h)[0]) / (2 * h)
    assert abs(float(jax.grad(f)(0.1)) - cd) <= 1e-6 * abs(cd)


def test_failure_under_jit_is_a_runtime_error():
    f = jax.jit(lambda iz: rj.critical_speed(M.UniversalJointPendulum(Ix=1.0, Iy=0.9, Iz=iz), 15.0,
                                            guess=jnp.array([0.0, jnp.pi])).omega)
    with pytest.raises(Exception, match="critical-speed"):
        jax.block_until_ready(f(0.1))
