"""Numerical stability at the extremes, with the accuracy measured (issue 14, item 4).

Each test states the measured figure (this machine, float64 unless said) and asserts it with a
margin, against a reference derived independently: closed forms (cantilever roots, Theorem 3.3's
(25), the string's exact equilibrium, the rotating-string Legendre frequencies, Kelvin-Voigt
roots), the Chebyshev collocation of ``tests/_reference_beams.py`` or a converged discretisation
of a different kind. The figures are the numbers the models' docstrings should quote
(``/work/coord/accuracy.md`` lists them for the owners).
"""

import math
import warnings

import diffrax
import equinox as eqx
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.linalg as sl
from scipy.optimize import brentq, linear_sum_assignment

import rotjax as rj
from rotjax.models import (EulerBernoulliBeam, ExactBeam, Hub, InextensibleBeam, LongitudinalRod,
                           NoShearBeam, RotatingString)

import _reference_beams as ref

BETA2 = ref.cantilever_betas(4) ** 2  # cantilever frequencies for EI = rhoA = l = 1


def freqs(model, omega, k=3):
    return np.asarray(rj.linearize(model, omega=omega, kind="exact").frequencies()[:k])


def string_equilibrium(s, w):
    """The discrete string's relative equilibrium (Newton from the closed form)."""
    return rj.equilibrium(s, omega=w, guess=s.exact_equilibrium(w)).q


def orders(ns, errs):
    return -np.diff(np.log(errs), axis=0) / np.diff(np.log(ns))[:, None]


# ----------------------------------------------------------------------------------------------
# omega -> 0


def test_omega_to_1e_minus_12():
    """At omega = 1e-12 nothing degenerates: the inextensible beam's frequencies equal those at
    rest to rounding (the stiffening S omega^2 is 1e-24), and the rod's stretch, ~omega^2, is
    resolved to full relative precision although it is 4e-25: (25) gives u(l) -> rho omega^2
    (l^3/3 + r l^2/2)/EA + O(omega^4) (measured relative error 5e-16 at omega = 1e-12, 1e-6)."""
    beam = InextensibleBeam(n=16, hub=Hub(radius=0.2))
    f0 = freqs(beam, 0.0)
    for w in (1e-12, 1e-8):
        np.testing.assert_allclose(freqs(beam, w), f0, rtol=1e-14)
    rod = LongitudinalRod(n=8, EA=1.0, hub=Hub(radius=0.1), degree=2)
    for w in (1e-12, 1e-6):
        eq = rj.equilibrium(rod, omega=w, guess=rod.undeformed())
        leading = w**2 * (1.0 / 3.0 + 0.1 / 2.0)
        assert abs(float(eq.q[-1]) / leading - 1) < 1e-9  # O(omega^2) and the FE error (1e-8 at n = 8)
    string = RotatingString(n=16, k=2.0, sigma=1.5)
    q = string_equilibrium(string, 1e-12)
    np.testing.assert_allclose(np.asarray(q), np.asarray(string.undeformed()), atol=1e-15)
    np.testing.assert_allclose(float(string.transverse_stiffness(0.5, 1e-12)), 2.0 * (1 - 1 / 1.5), rtol=1e-15)


# ----------------------------------------------------------------------------------------------
# critical speeds


def test_string_towards_the_slack_and_critical_speeds():
    """RotatingString (k = 2, sigma = 1.5, n = 16): the nodal error of the equilibrium against
    Section 5.2's closed form stays 2.1e-5 .. 3.3e-5 up to 0.999 of the slack speed (nothing is
    singular there); between the slack speed and omega_c (the model warns) it grows tenfold, to
    2.7e-4 at 96 % and 3.4e-4 at 99.96 % of omega_c (the fold u_x(l) -> 0); at omega_c it refuses."""
    s = RotatingString(n=16, k=2.0, sigma=1.5)
    ws, wc = float(s.slack_speed), float(s.critical_speed)
    below = []
    for frac in (0.9, 0.99, 0.999):
        w = frac * ws
        below.append(float(jnp.max(jnp.abs(string_equilibrium(s, w) - s.exact_equilibrium(w)))))
    assert max(below) < 5e-5 and max(below) / min(below) < 2.0, below
    between = []
    with pytest.warns(rj.models.StringSpeedWarning):
        for frac in (0.9, 0.999):
            w = ws + frac * (wc - ws)
            between.append(float(jnp.max(jnp.abs(string_equilibrium(s, w) - s.exact_equilibrium(w)))))
    assert 5 * max(below) < between[0] < between[1] < 5e-4, between
    with pytest.raises(ValueError, match="critical speed"):
        rj.equilibrium(s, omega=wc, guess=s.undeformed())


def rod_tip(omega, EA=1.0, r=0.1):
    k = omega / math.sqrt(EA)
    return r * math.cos(k) + (1.0 + r * k * math.sin(k)) / (k * math.cos(k)) * math.sin(k) - 1.0 - r


def test_rod_towards_its_axial_critical_speed():
    """(25) is singular at k l = pi/2 (omega_ax = pi sqrt(EA/rho)/(2 l)): the stretch diverges and
    the relative error of the FE equilibrium (degree 2, n = 8) grows like 1.0e-6 / delta at
    omega = (1 - delta) omega_ax (measured 8.6e-6, 1.0e-4, 1.0e-3 at delta = 0.1, 0.01, 0.001).
    Beyond omega_ax the rod still returns a 'converged' straight equilibrium -- compressed (tip
    -4739 at 1.0001 omega_ax) and unstable: no warning says so (requested)."""
    rod = LongitudinalRod(n=8, EA=1.0, hub=Hub(radius=0.1), degree=2)
    wax = math.pi / 2
    rel = []
    for delta in (1e-1, 1e-2, 1e-3):
        w = (1 - delta) * wax
        eq = rj.equilibrium(rod, omega=w, guess=rod.undeformed())
        rel.append(abs(float(eq.q[-1]) / rod_tip(w) - 1) * delta)
    np.testing.assert_allclose(rel, 1.0e-6, rtol=0.2)
    eq = rj.equilibrium(rod, omega=1.0001 * wax, guess=rod.undeformed())
    assert eq.success and float(eq.q[-1]) < -100  # the silent answer measured above
    assert rj.stability(rj.linearize(rod, omega=1.0001 * wax, kind="exact")) == "unstable"


@pytest.mark.slow
def test_naive_beam_towards_its_divergence():
    """The Euler-Bernoulli beam (first-order strains) has no geometric stiffness, so its bending
    stiffness EI d^4 - rho omega^2 is singular at omega_d = (beta_1 l)^2 sqrt(EI/rho)/l^2 = 3.5160
    whatever the hub radius. Hermite n = 8 puts it at +2.1e-6 (relative); approaching it, f1 ->
    0 like sqrt(omega_d - omega) and its relative error (against the collocation) grows like
    1.04e-6 / delta at omega = (1 - delta) omega_d (measured 1.1e-5, 1.05e-4, 1.04e-3, 1.04e-2 at
    delta = 1e-1 .. 1e-4); the stability label is 'unstable' from 1e-4 past the discrete divergence
    (not closer: see the next test)."""
    eb = EulerBernoulliBeam(n=8, hub=Hub(radius=0.2))

    @eqx.filter_jit
    def kmin(model, w):
        return jnp.linalg.eigvalsh(rj.linearize(model, omega=w, kind="exact").K)[0]

    wd = BETA2[0]
    wd_h = brentq(lambda w: float(kmin(eb, jnp.asarray(w))), 3.3, 3.7, xtol=1e-13)
    assert 1e-6 < wd_h / wd - 1 < 4e-6, wd_h
    for delta in (1e-2, 1e-4):
        w = wd * (1 - delta)
        f1 = freqs(eb, w, k=1)[0]
        r = ref.beam_frequencies("eb", w, radius=0.2, which="all", k=1)[0]
        assert 0.7e-6 < abs(f1 / r - 1) * delta < 1.5e-6
    assert rj.stability(rj.linearize(eb, omega=wd_h * (1 - 1e-6), kind="exact")) != "unstable"
    assert rj.stability(rj.linearize(eb, omega=wd_h * (1 + 1e-4), kind="exact")) == "unstable"


@pytest.mark.slow
def test_just_past_the_divergence_is_unstable():
    """1e-5 past the naive beam's discrete divergence K has exactly one negative eigenvalue
    (-4.8e-6): an odd Morse index is unstable whatever the gyroscopic terms (Kelvin-Tait-Chetaev),
    with growth rate 1.57e-2 here (the state matrix's real pair, by NumPy below). The Krein route
    once put that real pair on the imaginary axis (its Krein quotient is round-off) and called the
    beam 'linearly_stable' up to 1e-5 past the divergence."""
    eb = EulerBernoulliBeam(n=8, hub=Hub(radius=0.2))

    @eqx.filter_jit
    def kmin(model, w):
        return jnp.linalg.eigvalsh(rj.linearize(model, omega=w, kind="exact").K)[0]

    wd_h = brentq(lambda w: float(kmin(eb, jnp.asarray(w))), 3.3, 3.7, xtol=1e-13)
    lin = rj.linearize(eb, omega=wd_h * (1 + 1e-5), kind="exact")
    assert int(np.sum(np.linalg.eigvalsh(np.asarray(lin.K)) < 0)) == 1
    assert rj.stability(lin) == "unstable"
    n = lin.M.shape[0]
    A = np.block([[np.zeros((n, n)), np.eye(n)],
                  [-np.linalg.solve(lin.M, lin.K), -np.linalg.solve(lin.M, lin.C + lin.G)]])
    np.testing.assert_allclose(float(lin.growth_rate()), np.max(np.linalg.eigvals(A).real), rtol=1e-6)


# ----------------------------------------------------------------------------------------------
# large rotation rate: 12 times the first frequency at rest


@pytest.mark.slow
def test_omega_twelve_times_the_first_frequency():
    """Omega = 12 x 3.516 = 42.19, hub radius 0.2: the tension (~1e3) makes the bending modes
    string-like with a layer at the root. Reference: the spectral inextensible beam at n = 32
    (agrees with the collocation at N = 40 to 2e-9; the collocation at its default N = 24 is off
    by 6e-5 here), for the no-shear beam its own collocation at N = 40 (N = 32 agrees to 1e-7; its
    stretch of ~12 % makes it differ from the inextensible beam by 16 %). Measured first-frequency
    errors, 3.0 -> 42.2: chain n = 32 6.3e-4 -> 9.3e-3,
    n = 64 1.6e-4 -> 2.7e-3 (observed orders 1.8, 1.7, 1.4 for f1..f3 between 32 and 64, not yet
    2: pre-asymptotic); spectral n = 16 converged to 4e-8; the no-shear beam
    n = 8 5.2e-6 -> 8.4e-3 (1600 times worse), n = 16 1.2e-3 (observed order 2.8 instead of 4:
    the root layer is not resolved)."""
    hub = Hub(radius=0.2)
    w = 12 * BETA2[0]
    reference = freqs(InextensibleBeam(n=32, discretization="spectral", hub=hub), w)
    np.testing.assert_allclose(reference, ref.beam_frequencies("inextensible", w, radius=0.2, which="all", N=40),
                               rtol=1e-8)
    spec16 = freqs(InextensibleBeam(n=16, discretization="spectral", hub=hub), w)
    assert np.max(np.abs(spec16 / reference - 1)) < 2e-7
    with pytest.warns(rj.ResolutionWarning, match="boundary layer"):  # n = 32 does not resolve the root layer
        freqs(InextensibleBeam(n=32, hub=hub), w)
    chain = [np.abs(freqs(InextensibleBeam(n=n, hub=hub), w) / reference - 1) for n in (32, 64)]
    assert 5e-3 < chain[0][0] < 1.5e-2 and 1.5e-3 < chain[1][0] < 4e-3, chain
    p = orders([32, 64], np.array(chain))
    assert np.all((p > 1.2) & (p < 1.95)), p  # the error falls, slower than the asymptotic order 2
    noshear = NoShearBeam(n=8, hub=hub)
    own = ref.beam_frequencies("noshear", w, radius=0.2, which="all", N=40, k=1)[0]
    assert abs(ref.beam_frequencies("noshear", w, radius=0.2, which="all", N=32, k=1)[0] / own - 1) < 1e-6
    err8 = abs(freqs(noshear, w, k=1)[0] / own - 1)
    err3 = abs(freqs(noshear, 3.0, k=1)[0] / ref.beam_frequencies("noshear", 3.0, radius=0.2, which="all", k=1)[0] - 1)
    assert err8 > 500 * err3 and 4e-3 < err8 < 2e-2, (err8, err3)


# ----------------------------------------------------------------------------------------------
# stiff axial and shear springs, soft bending


@pytest.mark.slow
def test_no_locking_at_ea_ga_1e8():
    """EA = GA = 1e8 EI/l^2: the exact beam with reduced integration (p = 2) keeps its
    discretisation error (6.3e-6, 2.4e-4, 1.9e-3 at n = 8; order 4 from n = 4) against the
    Euler-Bernoulli cantilever roots, the same as at 1e4 against the Timoshenko collocation: no
    shear or membrane locking, and the 1e4:1 stiffness ratio costs no accuracy in the
    eigensolve. Full integration (p = 1, n = 16) locks: 180 times too stiff."""
    s = 1e8
    errs = [np.abs(freqs(ExactBeam(n=n, degree=2, EA=s, GA=s), 0.0) / BETA2[:3] - 1) for n in (4, 8)]
    assert np.all(errs[1] < [1e-5, 4e-4, 3e-3]), errs
    assert np.all(orders([4, 8], np.array(errs)) > 3.5), errs
    timoshenko = ref.beam_frequencies("exact", 0.0, EA=1e4, GA=1e4, which="all")
    at_1e4 = np.abs(freqs(ExactBeam(n=8, degree=2, EA=1e4, GA=1e4), 0.0) / timoshenko - 1)
    np.testing.assert_allclose(errs[1], at_1e4, rtol=0.05)
    locked = freqs(ExactBeam(n=16, degree=1, EA=s, GA=s, integration="full"), 0.0, k=1)[0] / BETA2[0]
    assert locked > 50


def test_soft_bending_tends_to_the_rotating_string():
    """EI -> 0 (hub radius 0, omega = 1): the in-plane modes of the rotating string, tension
    T = rho omega^2 (l^2 - x^2)/2 and centrifugal softening, solve ((1 - s^2) W')' + 2 (nu^2/omega^2
    + 1) W = 0 with W(0) = 0: odd Legendre polynomials, nu = omega sqrt(m(m + 1)/2 - 1) = 0, sqrt 5,
    sqrt 14, sqrt 27 (m = 1, 3, 5, 7; derived in this docstring). The chain (n = 64) approaches
    them as EI falls: deviation of modes 2-4 1.5e-2, 3.4e-2, 7.1e-2 at EI = 1e-4, 4.6e-4,
    1.4e-3, 3.7e-3 at 1e-6 (partly the chain's O(h^2)). The lowest mode (the hinge at the clamp,
    0 for the string) is set by a boundary layer of width sqrt(EI/T(0)) = 1.4e-3 at EI = 1e-6,
    far below h: 0.014, 0.019, 0.027 at n = 32, 64, 128 -- not converged (measured), and the model
    says so (rj.ResolutionWarning: the chain needs n >= 708 here)."""
    exact = np.sqrt([5.0, 14.0, 27.0])
    devs = []
    for EI in (1e-4, 1e-6):
        with pytest.warns(rj.ResolutionWarning, match="boundary layer"):  # the hinge mode is not converged
            f = freqs(InextensibleBeam(n=64, EI=EI), 1.0, k=4)
        devs.append(np.abs(f[1:] / exact - 1))
        assert 0 < f[0] < 0.2
    assert np.all(devs[1] < devs[0] / 4), devs
    assert np.all(devs[1] < [1e-3, 3e-3, 6e-3]), devs


@pytest.mark.slow
def test_soft_bending_lowest_mode_is_not_resolved():
    """The measured non-convergence of the hinge mode quoted above (EI = 1e-6): it changes by
    more than 30 % from n = 64 to 128 while modes 2-4 change by < 0.2 %."""
    with pytest.warns(rj.ResolutionWarning):
        f64 = freqs(InextensibleBeam(n=64, EI=1e-6), 1.0, k=4)
        f128 = freqs(InextensibleBeam(n=128, EI=1e-6), 1.0, k=4)
    assert f128[0] / f64[0] - 1 > 0.3
    assert np.all(np.abs(f128[1:] / f64[1:] - 1) < 2e-3)


# ----------------------------------------------------------------------------------------------
# large resolutions: the chain at n >= 512, the spectral beam near its rounding limit


@pytest.mark.slow
def test_chain_at_512_links():
    """The inextensible chain keeps order 2 to n = 512, to within the eigensolve's rounding of the
    first mode: cantilever errors at n = 512 of 1.4e-6, 6.1e-6, 1.0e-5 (fitted orders 2.0-2.3 over
    128, 256, 512) on the machine of the earlier sessions, 2.2e-6, 6.0e-6, 1.0e-5 on an AMD EPYC
    (the first mode 4.6e-7 above its O(h^2) extrapolation 1.77e-6 from n = 256: order 1.67 from
    256 to 512, the other modes 2.00-2.02). The rounding depends on the BLAS kernels; the orders
    from 128 to 256 are 1.99-2.00 on both machines."""
    ns = (128, 256, 512)
    errs = np.array([np.abs(freqs(InextensibleBeam(n=n), 0.0) / BETA2[:3] - 1) for n in ns])
    assert np.all(errs[-1] < [3e-6, 8e-6, 1.3e-5]), errs
    p = orders(ns, errs)  # rows: 128 -> 256, 256 -> 512
    assert np.all(np.abs(p[0] - 2.0) < 0.1), p
    assert np.all((p[1, 1:] > 1.85) & (p[1, 1:] < 2.45)) and 1.6 < p[1, 0] < 2.45, p


@pytest.mark.slow
def test_spectral_degree_near_its_rounding_limit():
    """The spectral beam's highest frequency grows like n^4 (8e3, 1.1e5, 5.0e5 times the first at
    n = 16, 32, 48), so rounding in the eigensolve, ~eps (omega_max/omega_1)^2, overtakes its
    spectral convergence. Measured first-frequency errors through rj.linearize(...).frequencies()
    (structure-preserving symmetric route): 5.5e-9, 7.2e-7, 2.1e-6, 8.8e-6 at n = 16, 32, 40, 48;
    SciPy's generalized symmetric eigensolver on the same matrices: 4.7e-11, 4.8e-9, 1.6e-8,
    7.2e-8 (the library's route loses ~100x: requested). Above n = 40 the model warns. On an AMD
    EPYC (other BLAS kernels, other rounding) at n = 16: the library 6.6e-9, SciPy 3.6e-10; the
    bound of both is eps (omega_max/omega_1)^2 = 1.4e-8."""
    rows = {}
    for n in (16, 32, 40, 48):
        with warnings.catch_warnings(record=True) as rec:
            warnings.simplefilter("always")
            model = InextensibleBeam(n=n, discretization="spectral")
        assert (len(rec) > 0) == (n > 40)
        lin = rj.linearize(model, omega=0.0, kind="exact")
        lib = abs(float(lin.frequencies()[0]) / BETA2[0] - 1)
        scipy_f = math.sqrt(sl.eigh(np.asarray(lin.K), np.asarray(lin.M), eigvals_only=True)[0])
        rows[n] = (lib, abs(scipy_f / BETA2[0] - 1))
    assert rows[16][0] < 2e-8 and rows[16][1] < 1e-9
    assert rows[32][0] < 3e-6 and rows[48][0] < 3e-5
    assert rows[48][0] > rows[16][0] * 100  # the floor is real
    assert all(rows[n][1] < rows[n][0] for n in rows)


def test_float32_keeps_the_lowest_mode():
    """float32, pinned hub R = 0.2, omega = 3: the lowest mode of a discretisation whose highest
    frequency is far above it ((omega_max/omega_1)^2 ~ 5e5 > 1/(4 n eps_32)) must not be lost to the
    eigensolver's rounding. Measured: the first three frequencies within 1.3e-9 (chain n = 32) and
    6e-10 (spectral n = 8) of float64 (the float32 matrices' own rounding; an earlier float32
    eigensolve reported f1 = 0 here)."""
    f32 = lambda v: jnp.asarray(v, jnp.float32)
    for kw in (dict(n=32), dict(n=8, discretization="spectral")):
        single = InextensibleBeam(**kw, length=f32(1.0), EI=f32(1.0), rhoA=f32(1.0), rhoI=f32(0.0),
                                  damping=f32(0.0), hub=Hub(radius=np.float32(0.2)))
        double = InextensibleBeam(**kw, hub=Hub(radius=0.2))
        a, b = freqs(single, 3.0), freqs(double, 3.0)
        assert np.max(np.abs(a.astype(float) / b - 1)) < 1e-7, (kw, a, b)


# ----------------------------------------------------------------------------------------------
# the hub radius


def test_hub_radius_from_zero_to_1e4():
    """The small-omega stiffening d(omega_1^2)/d(omega^2) = int N w'^2 / int rho w^2 - 1 (Southwell;
    N/omega^2 = rho [r (l - x) + (l^2 - x^2)/2], w the cantilever mode; quadrature in the
    reference) from the order-2 series' K_2 (Taylor-mode autodiff) and the first mode at rest:
    0.19334 at r = 0, 1e-8, 0.50751 at 0.2, 157.28 at 100, 15709 at 1e4, all to 3e-11 relative
    (spectral n = 12): no loss as the hub radius grows by 4 orders (the kinetic energy's
    |r + R|^2 loses only R eps of x) or shrinks to 0."""
    for r in (0.0, 1e-8, 0.2, 1e2, 1e4):
        model = InextensibleBeam(n=12, discretization="spectral", hub=Hub(radius=r))
        ser = rj.series_coefficients(model, order=2)
        M0, K0, K2 = (np.asarray(a) for a in (ser.M[0], ser.K[0], ser.K[2]))
        _, V = sl.eigh(K0, M0)
        v = V[:, 0]
        S = (v @ K2 @ v) / (v @ M0 @ v)
        assert abs(S / ref.southwell_first_order(1, radius=r) - 1) < 1e-9, (r, S)


# ----------------------------------------------------------------------------------------------
# damping, from tiny to overdamped


def test_kelvin_voigt_damping_tiny_to_overdamped():
    """Kelvin-Voigt damping about the undeformed beam at rest is proportional, C = tau K (EI = 1),
    so each undamped mode omega_k gives the pair lambda^2 + tau omega_k^2 lambda + omega_k^2 = 0
    (derived here; omega_k from the undamped pencil of the same discretisation). Chain n = 16: all
    32 eigenvalues match the pairs to 1.2e-10 relative for tau = 1e-12 .. 0.1 (overdamped high modes
    from tau ~ 0.1) and to 1.4e-8 at tau = 10 (all overdamped: the slow roots ~ -1/tau sit under
    the rounding of a state matrix of norm ~ tau omega_max^2). The damping of the first mode, Re lambda_1
    = -tau omega_1^2 / 2, is resolved to the state-matrix eigensolver's rounding, eps omega_max absolute
    (3.9e-13; omega_max = 1745): measured 0.14 to 0.29 of it on an AMD EPYC (relative error 8.9e-3 at
    tau = 1e-12, damping ratio 1.8e-12; 1.8e-5 at 1e-9; 1.8e-8 at 1e-6) and 1.4e-3, 5e-6, 2e-8 on the
    machine of the earlier sessions; 1e-9 relative from tau = 0.1 on."""
    wk = freqs(InextensibleBeam(n=16), 0.0, k=16)
    floor = np.finfo(float).eps * wk[-1]
    for tau, re_tol in ((1e-12, 0.0), (1e-9, 0.0), (1e-6, 0.0), (1e-1, 1e-9), (10.0, 1e-9)):
        lin = rj.linearize(InextensibleBeam(n=16, damping=tau), omega=0.0, kind="exact")
        np.testing.assert_allclose(np.asarray(lin.C), tau * np.asarray(lin.K), rtol=1e-12, atol=1e-14 * tau)
        lam = np.asarray(lin.spectrum().all_eigenvalues())
        exact = np.concatenate([np.roots([1.0, tau * w**2, w**2]) for w in wk])
        cost = np.abs(lam[:, None] - exact[None, :]) / np.abs(exact[None, :])
        i, j = linear_sum_assignment(cost)
        assert np.max(cost[i, j]) < (1e-9 if tau < 1 else 1e-7), (tau, np.max(cost[i, j]))
        if tau < 1:
            z = -tau * wk[0] ** 2 / 2 + 1j * wk[0] * math.sqrt(1 - (tau * wk[0] / 2) ** 2)
            got = lam[np.argmin(np.abs(lam - z))]
            assert abs(got.real - z.real) < max(re_tol * abs(z.real), floor), (tau, got, z)


# ----------------------------------------------------------------------------------------------
# very long runs


@pytest.mark.slow
def test_energy_drift_per_unit_time():
    """Prescribed rotation omega = 2, chain n = 4, 100 time units (~65 periods of the first mode),
    default tolerances: the Jacobi integral drifts linearly, by 5.2e-10 (Kvaerno5, the default)
    and 3.4e-11 (Tsit5) relative per unit time, 89 000 and 92 000 accepted steps: the step is set
    by the accuracy of the fast modes, and a run of 1e3 units needs max_steps ~1e6."""
    model = InextensibleBeam(n=4, hub=Hub(radius=0.2))
    ts = jnp.linspace(0.0, 100.0, 11)
    q0, v0 = 0.05 * jnp.ones(4), jnp.zeros(4)
    for solver, rate_max in ((None, 1e-9), (diffrax.Tsit5(), 1e-10)):
        sol = rj.simulate(model, ts, q0, v0, omega=2.0, **({} if solver is None else {"solver": solver}))
        e = np.asarray(sol.energy)
        drift = np.abs(e - e[0]) / abs(e[0])
        rate = np.polyfit(np.asarray(ts), drift, 1)[0]
        assert 0 < rate < rate_max, (solver, rate)
        # linear in time (a steady drift, not a random walk): the fit leaves < 10 % of it
        resid = drift - np.polyval(np.polyfit(np.asarray(ts), drift, 1), np.asarray(ts))
        assert np.max(np.abs(resid)) < 0.1 * drift[-1]
