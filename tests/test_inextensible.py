"""The inextensible, unshearable beam (Theorem 3.1, Corollary 3.1, Theorem 4.1) against
references computed here, independently of the library:

* the non-rotating cantilever, cos(b) cosh(b) = -1 solved by bracketing;
* the first-order (Rayleigh) Southwell slope of the first in-plane frequency from the exact
  cantilever mode shape;
* the linearised PDE (31) with g of (32), both corrected (see docs/paper-notes.md), with its
  boundary conditions (one of them non-local) and the delta-theta coupling of a free hub, solved by
  a well-conditioned integral Chebyshev collocation;
* the first integral (22) of the rotational elastica (21), evaluated by quadrature;
* the centre-of-mass inertia of the straight beam for the free-rotation steady states.
"""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.linalg as sl
import scipy.optimize as so
from numpy.polynomial import chebyshev as cheb

import rotjax as rj
from rotjax.models import Hub, InextensibleBeam

BETA_L = np.array([so.brentq(lambda b: np.cos(b) * np.cosh(b) + 1, a, a + 1.5) for a in (1.2, 4.0, 7.2)])


def fitted_order(hs, errs):
    return float(np.polyfit(np.log(hs), np.log(errs), 1)[0])


@eqx.filter_jit
def matrices(model, q, omega):
    lin = rj.linearize(model, q, omega)
    return lin.M, lin.G, lin.K, lin.C


@eqx.filter_jit
def free_matrices(model, q, omega):
    lin = rj.free_linearization(model, q, omega)
    return lin.M, lin.G, lin.K, lin.C


def frequencies(model, omega=0.0, q=None, free=False, count=3):
    """Generalised symmetric eigenvalues (G = 0 at the straight beam: checked)."""
    q = model.undeformed() if q is None else q
    m, g, k, _ = (free_matrices if free else matrices)(model, q, jnp.asarray(omega, q.dtype))
    assert float(jnp.max(jnp.abs(g))) <= 1e-10 * float(jnp.max(jnp.abs(k)))
    w2 = sl.eigh(np.asarray(k, np.float64), np.asarray(m, np.float64), eigvals_only=True)
    return np.sqrt(w2[:count])


def state_eigenvalues(m, c, g, k):
    """Eigenvalues of lambda^2 M + lambda (C + G) + K (NumPy, first-order form)."""
    m, c, g, k = (np.asarray(a, np.float64) for a in (m, c, g, k))
    n = m.shape[0]
    a = np.block([[np.zeros((n, n)), np.eye(n)], [-np.linalg.solve(m, k), -np.linalg.solve(m, c + g)]])
    return np.linalg.eigvals(a)


def cantilever(length=1.0, EI=1.0, rhoA=1.0):
    return BETA_L**2 / length**2 * np.sqrt(EI / rhoA)


# ----------------------------------------------------------------------------------------------
# Convergence at rest


def test_chain_converges_at_order_2():
    """Remark 3.5's chain (root spring 2 EI/h): first three frequencies, fitted order 2."""
    ns = [8, 16, 32]
    errs = [np.abs(frequencies(InextensibleBeam(n=n)) / cantilever() - 1) for n in ns]
    orders = [fitted_order(1.0 / np.array(ns), [e[j] for e in errs]) for j in range(3)]
    assert all(1.95 < p < 2.05 for p in orders), orders
    assert np.max(errs[-1]) < 3e-3


def test_spectral_converges_spectrally():
    """LGL polynomial of degree n: the algebraic order fitted between successive resolutions keeps
    growing (exponential convergence) and degree 8 is already at 1e-6 for the third mode."""
    ns = [4, 6, 8]
    errs = np.array([np.abs(frequencies(InextensibleBeam(n=n, discretization="spectral")) / cantilever() - 1)
                     for n in ns])
    third = errs[:, 2]
    p1 = np.log(third[0] / third[1]) / np.log(6 / 4)
    p2 = np.log(third[1] / third[2]) / np.log(8 / 6)
    assert p1 > 8 and p2 > p1, (p1, p2, third)
    assert np.max(errs[-1]) < 2e-6
    assert errs[-1][0] < 1e-10


# ----------------------------------------------------------------------------------------------
# Section 4: the linearised PDE (31), corrected


def cheb_integral(N, l):
    """Chebyshev points on [0, l] (ascending) and the matrix of int_0^x at them."""
    t = -np.cos(np.pi * np.arange(N + 1) / N)
    vi = np.linalg.inv(cheb.chebvander(t, N))
    q = np.zeros((N + 1, N + 1))
    for k in range(N + 1):
        e = np.zeros(N + 1)
        e[k] = 1
        q[:, k] = cheb.chebval(t, cheb.chebint(e, lbnd=-1))
    return (t + 1) * l / 2, q @ vi * (l / 2)


def pde_frequencies(l, EI, rho, rhoI, omega, cbar1, mtot=None, I0=None, paper=False, N=32, count=4):
    r"""Frequencies of the linearised inextensible beam about alpha_0 = 0, c2 = 0, from

        rho y_tt - rhoI y_ttxx + EI y_xxxx - omega^2 [(g y_x)_x + g' y_x] + rho dtheta_tt = 0,
        g = rho [(l^2 - x^2)/2 - cbar1 (l - x)]                       ((31), (32) corrected)

    (``paper=True``: (31)-(32) as printed), with y(0) = 0, y_x(l) = 0 and the two conditions
    E(l) = E_x(l) = 0 of the integrated equation
    E = rhoI (y_tt + dtheta_tt) - EI y_xx + omega^2 g y + int_x^l W,
    W = rho [(w_tt - w^2 w) - (Wbar_tt - w^2 Wbar) + (s - cbar1) dtheta_tt], w = int_0^x y,
    Wbar = int rho w / m_tot (floating hub only), and for a free hub the angular momentum
    I0 dtheta_t + int rho (x - cbar1) w_t + rhoI int y_t = 0. Unknowns: v = y_xxxx at Chebyshev
    points plus a cubic (integral formulation: well conditioned).
    """
    x, Q = cheb_integral(N, l)
    n1 = N + 1
    free = I0 is not None
    m = n1 + 4 + int(free)
    qk = [np.eye(n1)]
    for _ in range(4):
        qk.append(Q @ qk[-1])

    def cubic(d):
        p = np.zeros((n1, 4))
        for j in range(4):
            c = np.zeros(4)
            c[j] = 1
            p[:, j] = np.polynomial.polynomial.polyval(x, np.polynomial.polynomial.polyder(c, d))
        return p

    def pad(a):
        out = np.zeros((a.shape[0], m))
        out[:, : a.shape[1]] = a
        return out

    Y = [pad(np.hstack([qk[4 - d], cubic(d)])) for d in range(5)]  # y^(d) at the points
    Wy = Q @ Y[0]
    wint = Q[-1]
    if paper:
        g, gp = rho * (l**2 - x**2) / 2 - cbar1 * (l - x), cbar1 - rho * x
    else:
        g, gp = rho * ((l**2 - x**2) / 2 - cbar1 * (l - x)), rho * (cbar1 - x)
    A, B = np.zeros((m, m)), np.zeros((m, m))
    if paper:
        A[:n1] = EI * Y[4] + omega**2 * (rho * Y[0] + g[:, None] * Y[2] + 2 * gp[:, None] * Y[1])
    else:
        A[:n1] = EI * Y[4] - omega**2 * (g[:, None] * Y[2] + 2 * gp[:, None] * Y[1])
    B[:n1] = rho * Y[0] - rhoI * Y[2]
    if free:
        B[:n1, -1] += rho
    r = n1
    A[r] = Y[0][0]                                   # y(0) = 0
    A[r + 1] = Y[1][-1]                              # y_x(l) = 0
    A[r + 2], B[r + 2] = -EI * Y[2][-1], rhoI * Y[0][-1]   # E(l) = 0
    wl = Wy[-1] - (rho * (wint @ Wy) / mtot if mtot is not None else 0.0)
    A[r + 3] = -EI * Y[3][-1] + omega**2 * gp[-1] * Y[0][-1] + rho * omega**2 * wl   # E_x(l) = 0
    B[r + 3] = rhoI * Y[1][-1] - rho * wl
    if free:
        B[r + 2, -1] += rhoI
        B[r + 3, -1] -= rho * (l - cbar1)
        A[r + 4] = rho * ((x - cbar1) * wint) @ Wy + rhoI * wint @ Y[0]
        A[r + 4, -1] = I0
    nu = sl.eig(A, B, right=False)
    nu = nu[np.isfinite(nu)]
    nu = np.real(nu[np.abs(nu.imag) <= 1e-8 * np.abs(nu)])
    return np.sqrt(np.sort(nu[nu > 0]))[:count]


PDE = dict(length=1.2, EI=2.0, rhoA=1.5, rhoI=0.004)
FLOAT = dict(mass=2.0, inertia=0.2, c=(-0.3, 0.0))


def floating_constants(length, rhoA, rhoI, mass, inertia, c):
    mtot = mass + rhoA * length
    cbar = (mass * c[0] + rhoA * length**2 / 2) / mtot
    i0 = inertia + mass * (c[0] - cbar) ** 2 + rhoA * ((length - cbar) ** 3 + cbar**3) / 3 + rhoI * length
    return mtot, cbar, i0


def test_pde_reference_itself():
    """The Chebyshev reference reproduces the Rayleigh cantilever at rest to 1e-11 (rhoI = 0) and
    is converged in N."""
    p = dict(PDE, rhoI=0.0)
    f = pde_frequencies(p["length"], p["EI"], p["rhoA"], 0.0, 0.0, 0.0, count=3)
    np.testing.assert_allclose(f, cantilever(p["length"], p["EI"], p["rhoA"]), rtol=1e-11)
    a = pde_frequencies(PDE["length"], PDE["EI"], PDE["rhoA"], PDE["rhoI"], 4.0, 0.1, N=24)
    b = pde_frequencies(PDE["length"], PDE["EI"], PDE["rhoA"], PDE["rhoI"], 4.0, 0.1, N=40)
    np.testing.assert_allclose(a, b, rtol=1e-10)


@pytest.mark.parametrize("case", ["pinned", "floating", "free"])
def test_spectral_matches_pde_31(case):
    """alpha_0 = 0, c2 = 0: the spectral beam's spectrum equals that of the corrected PDE (31)-(32)
    (pinned hub at distance R: cbar1 = -R; floating hub at prescribed rate; free hub at fixed
    angular momentum, Routh reduction), with rho = 1.5 and rhoI > 0 so that every factor counts.
    The PDE as printed is far off (sign of the omega^2 bracket, missing rho in (32))."""
    omega = 4.0
    l, EI, rho, rhoI = PDE["length"], PDE["EI"], PDE["rhoA"], PDE["rhoI"]
    if case == "pinned":
        hub, kw = Hub(radius=0.1), dict(cbar1=-0.1)
    else:
        mtot, cbar, i0 = floating_constants(l, rho, rhoI, **FLOAT)
        hub, kw = Hub(**FLOAT), dict(cbar1=cbar, mtot=mtot, I0=i0 if case == "free" else None)
    ref = pde_frequencies(l, EI, rho, rhoI, omega, **kw)
    beam = InextensibleBeam(n=14, hub=hub, discretization="spectral", **PDE)
    f = frequencies(beam, omega, free=case == "free", count=4)
    np.testing.assert_allclose(f, ref, rtol=1e-8)
    printed = pde_frequencies(l, EI, rho, rhoI, omega, paper=True, **kw)
    assert np.max(np.abs(printed - ref) / ref) > 0.05


def test_chain_converges_to_pde_31_free_hub():
    """The chain on a free floating hub (the most coupled case) converges to the PDE at order 2."""
    omega = 4.0
    l, EI, rho, rhoI = PDE["length"], PDE["EI"], PDE["rhoA"], PDE["rhoI"]
    mtot, cbar, i0 = floating_constants(l, rho, rhoI, **FLOAT)
    ref = pde_frequencies(l, EI, rho, rhoI, omega, cbar1=cbar, mtot=mtot, I0=i0, count=3)
    ns = [8, 16, 32]
    errs = [np.max(np.abs(frequencies(InextensibleBeam(n=n, hub=Hub(**FLOAT), **PDE), omega, free=True) / ref - 1))
            for n in ns]
    assert 1.9 < fitted_order(1.0 / np.array(ns), errs) < 2.1, errs


# ----------------------------------------------------------------------------------------------
# Centrifugal stiffening (pinned hub)


def rayleigh_southwell_slope(R=0.0):
    """d(omega_1^2)/d(Omega^2) at Omega = 0 for in-plane bending: int g phi'^2 / int phi^2 - 1,
    g = (1 - x^2)/2 + R (1 - x), phi the exact first cantilever mode (l = EI = rho = 1)."""
    b = BETA_L[0]
    s = (np.cosh(b) + np.cos(b)) / (np.sinh(b) + np.sin(b))
    t, w = np.polynomial.legendre.leggauss(60)
    x = (t + 1) / 2
    w = w / 2
    phi = np.cosh(b * x) - np.cos(b * x) - s * (np.sinh(b * x) - np.sin(b * x))
    dphi = b * (np.sinh(b * x) + np.sin(b * x) - s * (np.cosh(b * x) - np.cos(b * x)))
    g = (1 - x**2) / 2 + R * (1 - x)
    return np.sum(w * g * dphi**2) / np.sum(w * phi**2) - 1


@pytest.mark.parametrize("R", [0.0, 0.2])
def test_centrifugal_stiffening_southwell(R):
    """Hub pinned and rotating: all three frequencies rise with Omega; the Southwell coefficient
    K1 = (omega_1^2 - omega_10^2)/Omega^2 of the spectral discretisation tends, as Omega -> 0, to the
    Rayleigh slope computed from the exact mode (0.1933 for R = 0: the flapwise 1.193 minus 1 for
    in-plane motion), and the chain's K1 converges to the spectral one at order 2 (fitted); it
    varies with Omega (Southwell's form is only the first term)."""
    spec = InextensibleBeam(n=14, hub=Hub(radius=R), discretization="spectral")
    omegas = np.array([0.0, 0.05, 2.0, 5.0])
    fs = np.array([frequencies(spec, w) for w in omegas])
    assert np.all(np.diff(fs[1:], axis=0) > 0)
    k1s = (fs[1:, 0] ** 2 - fs[0, 0] ** 2) / omegas[1:] ** 2
    np.testing.assert_allclose(k1s[0], rayleigh_southwell_slope(R), rtol=2e-4)
    assert k1s[0] > 0
    errs = []
    for n in (8, 16, 32):
        chain = InextensibleBeam(n=n, hub=Hub(radius=R))
        fc = np.array([frequencies(chain, w) for w in omegas])
        assert np.all(np.diff(fc[1:], axis=0) > 0)
        k1c = (fc[1:, 0] ** 2 - fc[0, 0] ** 2) / omegas[1:] ** 2
        errs.append(np.max(np.abs(k1c[1:] / k1s[1:] - 1)))
    assert 1.9 < fitted_order([1 / 8, 1 / 16, 1 / 32], errs) < 2.1, errs
    assert errs[-1] < 1e-2  # measured 6.5e-3 at n = 32


def test_omega_to_zero_is_continuous():
    """Omega = 1e-7: frequencies equal the resting ones to the size of the K1 Omega^2 term."""
    chain = InextensibleBeam(n=16)
    np.testing.assert_allclose(frequencies(chain, 1e-7), frequencies(chain, 0.0), rtol=1e-12)


# ----------------------------------------------------------------------------------------------
# Rotational elastica (c2 != 0), locality (Theorem 4.1), free rotation (Remark 3.4)

BENT = dict(mass=2.0, inertia=0.3, c=(-0.3, 0.2))
W_BENT = 3.0


@eqx.filter_jit
def newton(model, q, omega):
    """Plain Newton on grad V_eff = 0 (a cheaper compile than the library's solver); returns q and
    the final residual."""
    veff = lambda q_: -model.lagrangian(q_, jnp.zeros_like(q_), omega)
    step = lambda _, q_: q_ - jnp.linalg.solve(jax.hessian(veff)(q_), jax.grad(veff)(q_))
    q = jax.lax.fori_loop(0, 12, step, q)
    return q, jnp.max(jnp.abs(jax.grad(veff)(q)))


class _Eq:
    def __init__(self, q):
        self.q = q


@pytest.fixture(scope="module")
def bent_chain():
    out = {}
    for n in (8, 16, 32):
        beam = InextensibleBeam(n=n, hub=Hub(**BENT))
        q, res = newton(beam, beam.undeformed(), jnp.asarray(W_BENT))
        assert float(res) < 1e-12
        out[n] = (beam, _Eq(q))
    return out


@pytest.fixture(scope="module")
def bent_spectral():
    beam = InextensibleBeam(n=16, hub=Hub(**BENT), discretization="spectral")
    return beam, rj.equilibrium(beam, omega=W_BENT, guess=beam.undeformed())


def test_elastica_first_integral_22(bent_spectral):
    """The spectral equilibrium satisfies the first integral (22) of (21),
    omega^2 [int_x^l rho int_x^s e^{i alpha}] x_2 [u(x) - cbar] - kappa alpha'(x) = 0,
    evaluated by Gauss quadrature here (cbar: system centre of mass), to 1e-9; and bends (c2 != 0)."""
    beam, eq = bent_spectral
    assert eq.success and abs(float(beam.tip(eq.q)[1])) > 0.05
    alpha = jax.jit(lambda x: beam.angle(eq.q, x))
    dalpha = jax.jit(jax.vmap(jax.grad(lambda x: beam.angle(eq.q, x))))
    t, w = np.polynomial.legendre.leggauss(40)

    def u(x):  # int_0^x e^{i alpha}
        s = (t + 1) * x / 2
        a = np.asarray(alpha(jnp.asarray(s)))
        return np.array([np.sum(w * np.cos(a)), np.sum(w * np.sin(a))]) * x / 2

    def integral(f, a, b):
        s = (t + 1) * (b - a) / 2 + a
        return sum(wi * f(si) for wi, si in zip(w, s)) * (b - a) / 2

    rho, kappa, l = 1.0, 1.0, 1.0
    mb, c = BENT["mass"], np.array(BENT["c"])
    cbar = (mb * c + rho * integral(u, 0.0, l)) / (mb + rho * l)
    xs = np.array([0.0, 0.3, 0.6, 0.9])
    res = []
    for x in xs:
        ux = u(x)
        lever = integral(lambda s: u(s) - ux, x, l) * rho
        arm = ux - cbar
        res.append(W_BENT**2 * (lever[0] * arm[1] - lever[1] * arm[0]) - kappa * float(dalpha(jnp.array([x]))[0]))
    assert np.max(np.abs(res)) < 1e-9, res
    np.testing.assert_allclose(beam.centre_of_mass(eq.q), cbar, atol=1e-12)


def test_chain_elastica_converges(bent_chain, bent_spectral):
    """The chain's bent equilibrium converges to the spectral one at order 2 (tip position)."""
    ref = np.asarray(bent_spectral[0].tip(bent_spectral[1].q))
    ns = sorted(bent_chain)
    errs = [np.linalg.norm(np.asarray(bent_chain[n][0].tip(bent_chain[n][1].q)) - ref) for n in ns]
    assert 1.9 < fitted_order(1.0 / np.array(ns), errs) < 2.1, errs


locality = eqx.filter_jit(rj.locality)


def test_locality_theorem_4_1(bent_chain):
    """Straight beam (alpha_0 = 0, c2 = 0, floating hub): after the second difference
    the linearisation is local to rounding at every resolution. Bent elastica (c2 != 0): the
    non-local fraction is O(1e-2) and converges under refinement (a property of the PDE, not of
    the mesh)."""
    for n, hub in ((16, Hub(**FLOAT)), (32, Hub(**FLOAT))):
        beam = InextensibleBeam(n=n, hub=hub, rhoI=0.01)
        loc = locality(beam, beam.undeformed(), jnp.asarray(W_BENT))
        assert bool(loc.local) and float(loc.defect) < 1e-12, (n, hub, loc)
    d = {n: locality(bent_chain[n][0], bent_chain[n][1].q, jnp.asarray(W_BENT)) for n in (16, 32)}
    assert not bool(d[16].local) and not bool(d[32].local)
    assert float(d[32].defect) > 1e-2
    assert abs(float(d[32].defect) / float(d[16].defect) - 1) < 0.1
    with pytest.raises(ValueError, match="chain"):
        rj.locality(InextensibleBeam(n=4, discretization="spectral"), jnp.zeros(4), 1.0)


def test_free_rotation_rates_vary_continuously_with_momentum():
    """Remark 3.4 for the inextensible beam on a free floating hub. c2 = 0: the steady state is
    straight, omega = M / I0 (I0 the centre-of-mass inertia, computed here). c2 != 0: the beam
    bends, and omega is still a continuous, increasing function of M."""
    beam = InextensibleBeam(n=8, hub=Hub(**FLOAT), discretization="spectral")
    _, _, i0 = floating_constants(1.0, 1.0, 0.0, **FLOAT)
    for m_target in (1.0, 2.0):
        eq = rj.equilibrium(beam, momentum=m_target, guess=beam.undeformed())
        np.testing.assert_allclose(float(eq.omega), m_target / i0, rtol=1e-12)
        assert float(jnp.max(jnp.abs(eq.q))) < 1e-12
    bent = InextensibleBeam(n=8, hub=Hub(**BENT), discretization="spectral")
    omegas, tips = [], []
    for m_target in (2.0, 2.05, 2.5):
        eq = rj.equilibrium(bent, momentum=m_target, guess=bent.undeformed())
        omegas.append(float(eq.omega))
        tips.append(float(bent.tip(eq.q)[1]))
        assert eq.success and float(eq.residual) < 1e-10
    assert omegas[0] < omegas[1] < omegas[2] and abs(tips[0]) > 0.01
    slope_near = (omegas[1] - omegas[0]) / 0.05
    slope_far = (omegas[2] - omegas[0]) / 0.5
    assert 0.5 < slope_near / slope_far < 2.0  # no jump: a smooth branch


def test_free_floating_simulation_conserves():
    """A floating hub with c2 != 0, rotation='free': angular momentum and energy are conserved
    along a short undamped run (to the integrator's tolerance); with joint damping the energy
    decreases while the momentum stays."""
    import diffrax

    for eta in (0.0, 0.05):
        beam = InextensibleBeam(n=4, hub=Hub(**BENT), damping=eta)
        sol = rj.simulate(beam, jnp.linspace(0.0, 2.0, 5), jnp.full(4, 0.1), jnp.zeros(4),
                          rotation="free", omega0=2.0, solver=diffrax.Tsit5(), rtol=1e-10, atol=1e-12)
        m, e = np.asarray(sol.momentum), np.asarray(sol.energy)
        assert np.max(np.abs(m / m[0] - 1)) < 1e-8
        if eta == 0.0:
            assert np.max(np.abs(e / e[0] - 1)) < 1e-8
        else:
            assert np.all(np.diff(e) < 0) and e[-1] < (1 - 1e-3) * e[0]


# ----------------------------------------------------------------------------------------------
# Damping, transformations, precision, extremes, input checks


def test_kelvin_voigt_damping():
    """Kelvin-Voigt damping with retardation time tau is stiffness-proportional at rest, C = tau K:
    the decay rate of mode j is tau omega_j^2 / 2 and its damping ratio tau omega_j / 2, whatever
    EI (tau is a time, not a coefficient)."""
    for tau, ei in ((0.002, 1.0), (0.002, 2.5)):
        beam = InextensibleBeam(n=16, damping=tau, EI=ei)
        m, g, k, c = matrices(beam, beam.undeformed(), jnp.asarray(0.0))
        np.testing.assert_allclose(np.asarray(c), tau * np.asarray(k), rtol=1e-12, atol=1e-14 * ei)
        lam = state_eigenvalues(m, c, g, k)
        lam = lam[lam.imag > 0]
        lam = lam[np.argsort(lam.imag)][:3]
        w0 = frequencies(InextensibleBeam(n=16, EI=ei))
        np.testing.assert_allclose(-lam.real, tau * w0**2 / 2, rtol=1e-8)
        np.testing.assert_allclose(-lam.real / np.abs(lam), tau * w0 / 2, rtol=1e-8)


def test_public_surface():
    """The one-liners of the issue: frequencies(), tip(), undeformed()."""
    beam = InextensibleBeam(n=16, length=1.0, EI=1.0, rhoA=1.0, hub=Hub(radius=0.1))
    q0 = beam.undeformed()
    f = eqx.filter_jit(lambda b, q, w: rj.linearize(b, q, w).frequencies())(beam, q0, jnp.asarray(2.0))
    assert f.shape == (16,) and np.all(np.diff(np.asarray(f)) > 0)
    np.testing.assert_allclose(np.asarray(f)[:3], frequencies(beam, 2.0), rtol=1e-9)
    np.testing.assert_allclose(beam.tip(q0), [1.0, 0.0], atol=1e-15)
    q = jnp.full(16, 0.1)
    np.testing.assert_allclose(beam.tip(q), [np.cos(0.1), np.sin(0.1)], rtol=1e-14)
    spec = InextensibleBeam(n=6, discretization="spectral")
    # a linear angle alpha = 0.3 x / l: exact tip (sin(0.3)/0.3, (1 - cos 0.3)/0.3)
    xs = spec.nodes()
    np.testing.assert_allclose(spec.tip(0.3 * xs), [np.sin(0.3) / 0.3, (1 - np.cos(0.3)) / 0.3], rtol=1e-13)


def test_vmap_and_grad():
    """Batched over EI with filter_vmap; d omega_1 / d EI = omega_1 / (2 EI) by autodiff."""

    def first(ei):
        beam = InextensibleBeam(n=8, EI=ei)
        lin = rj.linearize(beam, beam.undeformed(), jnp.asarray(0.0))
        lm = jnp.linalg.cholesky(lin.M)
        a = jax.scipy.linalg.solve_triangular(lm, jax.scipy.linalg.solve_triangular(lm, lin.K, lower=True).T, lower=True)
        return jnp.sqrt(jnp.linalg.eigvalsh(a)[0])

    eis = jnp.array([0.5, 1.0, 2.0])
    f = jax.jit(jax.vmap(first))(eis)
    np.testing.assert_allclose(np.asarray(f) / np.sqrt(np.asarray(eis)), float(f[1]), rtol=1e-12)
    np.testing.assert_allclose(float(jax.grad(first)(1.0)), float(f[1]) / 2, rtol=1e-9)


def float32_beam(n, disc):
    f32 = np.float32
    return InextensibleBeam(n=n, length=f32(1), EI=f32(1), rhoA=f32(1), rhoI=f32(0), damping=f32(0),
                            hub=Hub(radius=f32(0.1), inertia=f32(0), c=np.zeros(2, f32)), discretization=disc)


@pytest.mark.parametrize("disc,n,tol", [("chain", 8, 1e-7), ("spectral", 8, 2e-6)])
def test_float32(disc, n, tol):
    """float32 in, float32 out. Measured: (a) the float32 *matrices* (eigen-solved in float64) give
    the first three frequencies to 2e-9 (chain) / 5e-7 (spectral) at rest and at Omega = 3;
    (b) a float32 eigensolve adds rounding eps32 (omega_max/omega_1)^2 to the lowest mode:
    5e-4 for the chain at n = 8 (1e-2 at n = 16): float32 suits small models only."""
    b32 = float32_beam(n, disc)
    b64 = InextensibleBeam(n=n, hub=Hub(radius=0.1), discretization=disc)
    for w in (0.0, 3.0):
        m, _, k, _ = matrices(b32, b32.undeformed(), jnp.asarray(w, jnp.float32))
        assert m.dtype == jnp.float32 and k.dtype == jnp.float32
        ref = frequencies(b64, w)
        err = np.max(np.abs(frequencies(b32, np.float32(w)) / ref - 1))
        assert err < tol, (disc, w, err)
        if disc == "chain":
            lm = jnp.linalg.cholesky(m)
            a = jax.scipy.linalg.solve_triangular(lm, jax.scipy.linalg.solve_triangular(lm, k, lower=True).T, lower=True)
            mu = jnp.linalg.eigvalsh(0.5 * (a + a.T))
            assert mu.dtype == jnp.float32
            err32 = np.max(np.abs(np.sqrt(np.asarray(mu[:3], np.float64)) / ref - 1))
            assert err32 < 2e-3, err32


@pytest.mark.slow
def test_large_resolution():
    """n = 256 links: the chain keeps its O(h^2) (error ratio 64 -> 256 is 16). The spectral
    discretisation warns above degree 40, where rounding (its highest frequency ~ n^4) spoils the
    lowest modes: measured 1.1e-7 at n = 64 with a symmetric-definite eigensolver."""
    e64 = np.abs(frequencies(InextensibleBeam(n=64)) / cantilever() - 1)
    e256 = np.abs(frequencies(InextensibleBeam(n=256)) / cantilever() - 1)
    # measured 15.72, 15.99, 15.99 on the earlier sessions' machine, 16.50, 15.99, 15.99 on an AMD EPYC:
    # rounding of 1e-7 to 2e-7 in mode 1 (error 7e-6), depending on the BLAS kernels
    np.testing.assert_allclose(e64 / e256, 16.0, rtol=0.05)
    assert np.max(e256) < 5e-5  # measured 7e-6, 2.4e-5, 4.0e-5
    with pytest.warns(RuntimeWarning, match="ill-conditioned"):
        beam = InextensibleBeam(n=64, discretization="spectral")
    e = np.abs(frequencies(beam) / cantilever() - 1)
    assert np.max(e) < 1e-6, e


@pytest.mark.parametrize("kw,name", [
    (dict(EI=0.0), "'EI'"),
    (dict(EI=-1.0), "'EI'"),
    (dict(rhoA=0.0), "'rhoA'"),
    (dict(rhoI=-1.0), "'rhoI'"),
    (dict(length=-1.0), "'length'"),
    (dict(damping=-0.1), "'damping'"),
    (dict(n=0), "'n'"),
    (dict(n=3.0), "'n'"),
    (dict(n=True), "'n'"),
    (dict(discretization="fem"), "'discretization'"),
    (dict(hub="pinned"), "'hub'"),
    (dict(EI=np.inf), "'EI'"),
])
def test_bad_input(kw, name):
    with pytest.raises(ValueError, match=name):
        InextensibleBeam(**kw)
