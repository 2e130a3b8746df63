"""Spectra of the linearised pendulums against the paper's closed forms, written by hand here:
(49)-(52) for the universal-joint pendulum, (55) for the planar one; the structure-preserving
route against the generic eigensolver; eigenvalue derivatives against central differences."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import rotjax as rj
from rotjax.models import PlanarChain, PlanarPendulum, UniversalJointPendulum


# ----------------------------------------------------------------------------------------------
# Hand-written references (the paper's notation, (49)-(51))


def coefficients_51(Ix, Iy, Iz, d1, d2, w):
    """(51): lambda^4 + c3 lambda^3 + c2 lambda^2 + c1 lambda + c0, alpha/beta/gamma as in (49)-(50)."""
    a1, a2 = (Iy - Iz) / Ix, (Ix - Iz) / Iy
    b1, b2 = d1 / Ix, d2 / Iy
    g1, g2 = 1 / Ix, 1 / Iy
    return np.array([
        1.0,
        b1 + b2,
        b1 * b2 + g1 + g2 + (1 + a1 * a2) * w**2,
        b1 * (g2 - a2 * w**2) + b2 * (g1 - a1 * w**2),
        (g1 - a1 * w**2) * (g2 - a2 * w**2),
    ])


def discriminant_52(Ix, Iy, Iz, w2):
    """b^2 - 4c of lambda^4 + b lambda^2 + c (zero damping), and its expansion in w2 = omega^2
    derived by hand: (g1 - g2)^2 + 2 [g1 (1 + a2 (2 + a1)) + g2 (1 + a1 (2 + a2))] w2
    + (1 - a1 a2)^2 w2^2."""
    a1, a2 = (Iy - Iz) / Ix, (Ix - Iz) / Iy
    g1, g2 = 1 / Ix, 1 / Iy
    b = g1 + g2 + (1 + a1 * a2) * w2
    c = (g1 - a1 * w2) * (g2 - a2 * w2)
    expanded = (g1 - g2) ** 2 + 2 * (g1 * (1 + a2 * (2 + a1)) + g2 * (1 + a1 * (2 + a2))) * w2 + (1 - a1 * a2) ** 2 * w2**2
    return b * b - 4 * c, expanded


@eqx.filter_jit
def uj_spectra(model, omegas, method):
    """Spectra at q = 0 over omegas (vmapped, traced route: the lax.switch path)."""
    q0 = jnp.zeros(2, omegas.dtype)

    def one(w):
        lin = rj.linearize(model, q0, w)
        sp = rj.spectrum(lin, method=method)
        return sp.full, sp.eigenvalues, sp.on_axis, sp.krein, rj.stability_code(lin, method=method)

    return jax.vmap(one)(omegas)


def CHAIN4(k, d):
    return PlanarChain(4, k=k, joint_damping=d)


PENDULUMS = [  # Ix, Iy, Iz, d1, d2
    (1.0, 0.9, 0.15, 0.0, 0.0),
    (1.0, 0.9, 0.15, 0.05, 0.02),
    (1.0, 1.0, 0.1, 0.01, 0.01),
    (1.0, 0.8, 0.25, 0.0, 0.0),
    (2.0, 1.5, 0.6, 0.3, 0.0),
]
OMEGAS = jnp.linspace(0.0, 3.5, 141)  # one grid for every uj_spectra call: one compilation


@pytest.mark.parametrize("p", PENDULUMS)
def test_spectrum_satisfies_51(p):
    """All four eigenvalues are roots of (51) to 1e-10 (relative), at every omega."""
    full, *_ = uj_spectra(UniversalJointPendulum(*p), OMEGAS, "auto")
    full = np.asarray(full)
    for w, lam in zip(np.asarray(OMEGAS), full):
        c = coefficients_51(*p, w)
        res = np.abs(np.polyval(c, lam))
        scale = sum(abs(ci) * np.abs(lam) ** (4 - i) for i, ci in enumerate(c))
        assert np.max(res / scale) < 1e-10, (p, w, lam)
        ref = np.roots(c)
        # same multiset of roots
        d = np.abs(np.sort_complex(np.round(lam, 6)) - np.sort_complex(np.round(ref, 6)))
        assert np.max(d) < 1e-5, (p, w, lam, ref)


def test_discriminant_52_never_negative():
    """(52): with zero damping (51) factors as (lambda^2 + r1)(lambda^2 + r2) with r1, r2 real
    whenever b^2 - 4c >= 0. We looked for parameters where b^2 - 4c < 0 (a complex quadruple,
    flutter) and there are none: its expansion in omega^2 (checked here against the direct
    formula) has a non-negative constant and leading term, and where K is negative definite
    (omega^2 > 1/(Iy - Iz)) the gyroscopic term always wins, h >= sqrt(Ix(Ix - Iz)) +
    sqrt(Iy(Iy - Iz)) with h = Ix + Iy - Iz (AM-GM). Checked on random, also unphysical, inertias
    and on the spectrum: lambda^2 is always real."""
    rng = np.random.default_rng(7)
    I = rng.uniform(0.05, 3.0, (4000, 3))
    w2 = rng.uniform(0.0, 50.0, 4000)
    direct, expanded = discriminant_52(I[:, 0], I[:, 1], I[:, 2], w2)
    np.testing.assert_allclose(direct, expanded, rtol=1e-9, atol=1e-9)
    assert np.min(direct) >= -1e-12
    # AM-GM bound used in the argument, physical or not, whenever Ix, Iy > Iz
    ok = (I[:, 0] > I[:, 2]) & (I[:, 1] > I[:, 2])
    h = I[:, 0] + I[:, 1] - I[:, 2]
    assert np.all(h[ok] >= np.sqrt(I[ok, 0] * (I[ok, 0] - I[ok, 2])) + np.sqrt(I[ok, 1] * (I[ok, 1] - I[ok, 2])))
    # the spectrum: lambda^2 real for all eigenvalues (purely imaginary or real), for a few inertias
    for Ix, Iy, Iz in [(1.0, 0.9, 0.15), (1.0, 3.0, 3.2), (1.0, 0.3, 0.7), (1.0, 1.0, 1.9), (2.0, 0.4, 1.7)]:
        full, lam, on, krein, code = uj_spectra(UniversalJointPendulum(Ix, Iy, Iz), OMEGAS, "auto")
        lam = np.asarray(lam)
        assert np.all(np.isreal(lam) | np.asarray(on)), (Ix, Iy, Iz)


def test_52_regimes():
    """The paper's three regimes for Ix >= Iy > Iz (no damping), and what happens when the
    ordering assumption fails (physical bodies: Iz >= |Ix - Iy|, Iz <= Ix + Iy):

    * Ix > Iy > Iz: stable (K positive definite) for omega^2 < g2/a2 = 1/(Ix - Iz); one positive
      real root between 1/(Ix - Iz) and 1/(Iy - Iz); purely imaginary spectrum (gyroscopic
      stabilisation, Krein signatures -1 and +1) above, as the paper says.
    * Iy < Iz < Ix (a1 < 0): 'g1/a1' is negative, the restabilisation never happens: unstable
      for every omega^2 > 1/(Ix - Iz).
    * Iz > Ix >= Iy (a flat, wide pendulum, a1, a2 < 0): K is positive definite for all omega,
      stable at every rate.
    """
    w2 = np.asarray(OMEGAS) ** 2
    # Ix > Iy > Iz
    Ix, Iy, Iz = 1.0, 0.9, 0.15
    _, lam, on, krein, code = (np.asarray(a) for a in uj_spectra(UniversalJointPendulum(Ix, Iy, Iz), OMEGAS, "auto"))
    lo, hi = 1 / (Ix - Iz), 1 / (Iy - Iz)
    below, mid, above = w2 < lo - 1e-3, (w2 > lo + 1e-3) & (w2 < hi - 1e-3), w2 > hi + 1e-3
    assert np.all(code[below] == 0) and np.all(on[below])
    assert np.all(code[mid] == 1)
    assert np.all(np.sum(np.isreal(lam[mid]) & (lam[mid].real > 0), axis=1) == 1)
    assert np.all(code[above] == 2) and np.all(on[above])
    assert np.all(np.sort(krein[above], axis=1) == [-1, 1])
    assert np.all(krein[below] == 1)
    # Iy < Iz < Ix: never restabilised
    _, lam, on, krein, code = (np.asarray(a) for a in uj_spectra(UniversalJointPendulum(1.0, 0.4, 0.7), OMEGAS, "auto"))
    beyond = w2 > 1 / (1.0 - 0.7) + 1e-3
    assert np.all(code[beyond] == 1) and np.all(code[w2 < 1 / 0.3 - 1e-3] == 0)
    # Iz > Ix >= Iy: always stable
    _, lam, on, krein, code = (np.asarray(a) for a in uj_spectra(UniversalJointPendulum(1.0, 0.8, 1.5), OMEGAS, "auto"))
    assert np.all(code == 0) and np.all(on)


# ----------------------------------------------------------------------------------------------
# Structure preservation


@eqx.filter_jit
def _matrices(model, omegas):
    q0 = jnp.zeros(2, omegas.dtype)
    lin = jax.vmap(lambda w: rj.linearize(model, q0, w))(omegas)
    return lin.M, lin.C, lin.G, lin.K


def _generic_reference(model, omegas, rtol=1e-7):
    """LAPACK geev (scipy: sgeev in float32, dgeev in float64) on the state matrices, and the
    stability rule on its eigenvalues."""
    import scipy.linalg

    lams, codes = [], []
    for M, C, G, K in zip(*(np.asarray(a) for a in _matrices(model, omegas))):
        n = M.shape[0]
        A = np.block([[np.zeros((n, n)), np.eye(n)], [-np.linalg.solve(M, K), -np.linalg.solve(M, C + G)]]).astype(M.dtype)
        lam = scipy.linalg.eigvals(A)
        scale = max(np.max(np.abs(lam)), 1.0)
        kpd = np.min(np.linalg.eigvalsh(K)) > rtol * np.max(np.abs(K))
        codes.append(1 if lam.real.max() > rtol * scale else (0 if kpd else 2))
        lams.append(lam)
    return np.array(lams), np.array(codes)


def test_structured_route_exactly_imaginary_where_generic_is_not():
    """Undamped gyroscopic stabilisation (UJ pendulum, omega^2 > 1/(Iy - Iz), K negative
    definite). float64: the generic eigensolver (LAPACK geev on the state matrix) leaves spurious
    real parts of either sign (~1e-15); the Krein route gives exactly zero. float32: the generic
    route's round-off (~1e-6) exceeds the default rtol at about a third of the points, which it
    would call unstable; the structured route says 'linearly stable' everywhere."""
    lams = {}
    for dtype, spurious in ((jnp.float64, 1e-16), (jnp.float32, 1e-7)):
        if dtype == jnp.float64:  # python floats, as in the other tests: the same compilation
            model = UniversalJointPendulum(1.0, 0.9, 0.15)
        else:
            model = UniversalJointPendulum(*(jnp.asarray(v, dtype) for v in (1.0, 0.9, 0.15)))
        ws = OMEGAS.astype(dtype)
        reg = np.asarray(ws, float) ** 2 > 1 / (0.9 - 0.15) + 1e-3
        lam_g, code_g = _generic_reference(model, ws[reg])
        method = "auto" if dtype == jnp.float64 else "gyroscopic"  # float64 shares test_51's compilation
        full_s, lam_s, on_s, _, code_s = (np.asarray(a) for a in uj_spectra(model, ws, method))
        assert np.max(lam_g.real) > spurious  # the generic route is off the axis
        assert np.all(full_s[reg].real == 0) and np.all(on_s[reg])
        assert np.all(code_s[reg] == 2)
        # same frequencies to round-off
        ref = np.sort(lam_g.imag, axis=1)[:, 2:]
        np.testing.assert_allclose(lam_s.imag[reg], ref, rtol=20 * float(jnp.finfo(dtype).eps) ** 0.5)
        if dtype == jnp.float32:
            assert np.mean(code_g == 1) > 0.1  # spurious instability of the generic route
        lams[dtype] = lam_s
    # float32 accuracy of the structured spectrum against float64 (|lambda| > 0.05): measured
    # 1.3e-6 at worst (a small frequency near the pitchfork), 1e-7 median
    big = np.abs(lams[jnp.float64]) > 0.05
    err = np.abs(lams[jnp.float32] - lams[jnp.float64]) / np.abs(lams[jnp.float64])
    assert np.max(err[big]) < 5e-6 and np.median(err[big]) < 5e-7


@pytest.mark.parametrize("case", ["symmetric", "definite"])
def test_definite_routes(case):
    """Symmetric route (chain, C = G = 0) and gyroscopic-definite route (UJ pendulum below the
    first pitchfork): eigenvalues exactly imaginary, equal to the generic ones, routes as named."""
    if case == "symmetric":
        lin = rj.linearize(CHAIN4(2.0, 0.0), jnp.zeros(4), 0.3)
        route = "symmetric"
    else:
        lin = rj.linearize(UniversalJointPendulum(1.0, 0.9, 0.15), jnp.zeros(2), 0.6)
        route = "gyroscopic_definite"
    sp = lin.spectrum()
    gen = np.linalg.eigvals(np.asarray(lin.state_matrix()))
    assert sp.route_name == route
    assert np.all(np.asarray(sp.eigenvalues).real == 0) and bool(jnp.all(sp.on_axis))
    np.testing.assert_allclose(sp.frequencies, np.sort(gen.imag)[gen.size // 2:], rtol=1e-12)
    assert rj.stability(lin) == "stable"
    # the mode shapes solve the pencil
    M, C, G, K = (np.asarray(a) for a in (lin.M, lin.C, lin.G, lin.K))
    for lam, x in zip(np.asarray(sp.eigenvalues), np.asarray(sp.modes).T):
        assert np.max(np.abs((lam**2 * M + lam * (C + G) + K) @ x)) < 1e-12


def test_symmetric_route_divergence_and_full_spectrum():
    """A buckled chain: real pairs +-sqrt(-mu) from the symmetric route (structurally real), the
    full spectrum pairs them; a damped pencil's full spectrum is the state matrix's."""
    lin = rj.linearize(CHAIN4(0.2, 0.0), jnp.zeros(4), 2.0)
    sp = lin.spectrum()
    lam = np.asarray(sp.eigenvalues)
    assert sp.route_name == "symmetric" and np.any(np.isreal(lam) & (lam.real > 0))
    full = np.asarray(lin.eigenvalues())
    np.testing.assert_allclose(np.sort(np.abs(full)), np.sort(np.abs(np.linalg.eigvals(np.asarray(lin.state_matrix())))), rtol=1e-10)
    assert rj.stability(lin) == "unstable"
    damped = rj.linearize(CHAIN4(0.2, 3.0), jnp.zeros(4), 0.3)
    full = np.asarray(damped.eigenvalues())
    ref = np.linalg.eigvals(np.asarray(damped.state_matrix()))
    assert np.any(np.isreal(ref))  # overdamped: real eigenvalues that are not +-pairs
    np.testing.assert_allclose(np.sort_complex(full), np.sort_complex(ref), rtol=1e-10, atol=1e-12)


# ----------------------------------------------------------------------------------------------
# The paradox of Section 6: (51) vs (55)


def planar_growth_55(Ix, Iy, Iz, d, w):
    """Largest root of lambda^2 + beta lambda + (gamma - alpha omega^2) = 0, (55)."""
    alpha, beta, gamma = (Iy - Iz) / Ix, d / Ix, 1 / Ix
    return (-beta + np.sqrt(beta**2 + 4 * (alpha * w**2 - gamma))) / 2


@eqx.filter_jit
def _growth(model, q0, omegas, method):
    return jax.vmap(lambda w: rj.linearize(model, q0, w).spectrum(method=method).growth_rate)(omegas)


def test_paradox_uj_vs_planar():
    """Ix = Iy = 1, Iz = 0.1 (alpha1 = alpha2 = alpha = 0.9, gamma = 1), omega^2 > gamma/alpha:
    the planar pendulum diverges with the growth rate of (55) (closed form, to 1e-12), ~
    sqrt(alpha omega^2 - gamma); the universal-joint pendulum with the same small damping is
    unstable too (Kelvin-Tait-Chetaev) but its growth rate is O(beta): the ratio
    sigma_UJ / sigma_planar is below 2 beta and sigma_UJ / beta converges as beta -> 0 to the
    first-order perturbation of the undamped (purely imaginary) eigenvalues."""
    Ix = Iy = 1.0
    Iz = 0.1
    ws = np.array([1.2, 1.5, 2.0, 3.0])
    assert np.all(0.9 * ws**2 > 1.0)
    ratios = {}
    for beta in (1e-2, 1e-3, 1e-4):
        uj = UniversalJointPendulum(Ix, Iy, Iz, d1=beta * Ix, d2=beta * Iy)
        pl = PlanarPendulum(Ix, Iy, Iz, d=beta * Ix)
        s_uj = np.asarray(_growth(uj, jnp.zeros(2), jnp.asarray(ws), "generic"))
        s_pl = np.asarray(_growth(pl, jnp.zeros(1), jnp.asarray(ws), "generic"))
        np.testing.assert_allclose(s_pl, planar_growth_55(Ix, Iy, Iz, beta * Ix, ws), rtol=1e-12)
        assert np.all(s_uj > 0)
        assert np.all(s_uj / s_pl < 2 * beta)
        ratios[beta] = s_uj / beta
    # sigma_UJ / beta -> first-order perturbation: d lambda / d beta at beta = 0
    und = UniversalJointPendulum(Ix, Iy, Iz)
    for i, w in enumerate(ws):
        lin0 = rj.linearize(und, jnp.zeros(2), w)
        sp0 = lin0.spectrum()
        dlin = lin0.__class__(jnp.zeros((2, 2)), jnp.diag(jnp.array([Ix, Iy])), jnp.zeros((2, 2)), jnp.zeros((2, 2)), lin0.q, lin0.omega)
        dlam = np.asarray(rj.eigenvalue_derivatives(sp0, lin0, dlin))
        first_order = np.max(dlam.real)
        assert first_order > 0
        np.testing.assert_allclose(ratios[1e-4][i], first_order, rtol=1e-3)
        # the undamped planar pendulum at the same omega: sqrt(alpha omega^2 - gamma)
    s_pl0 = np.asarray(_growth(PlanarPendulum(Ix, Iy, Iz), jnp.zeros(1), jnp.asarray(ws), "symmetric"))
    np.testing.assert_allclose(s_pl0, np.sqrt(0.9 * ws**2 - 1.0), rtol=1e-12)


# ----------------------------------------------------------------------------------------------
# Eigenvalue derivatives


def _fd(f, x, h=1e-6):
    return (f(x + h) - f(x - h)) / (2 * h)


DERIVATIVE_CASES = {
    # name: (linearisation as a function of a scalar parameter, its value, what to differentiate,
    #        the route it exercises)
    "symmetric_chain_k": (lambda k: rj.linearize(CHAIN4(k, 0.0), jnp.zeros(4), 0.3), 1.5,
                          lambda sp: sp.frequencies[1], "symmetric"),
    "definite_uj_Ix": (lambda a: rj.linearize(UniversalJointPendulum(a, 0.9, 0.15), jnp.zeros(2), 0.5), 1.0,
                       lambda sp: sp.frequencies[0], "gyroscopic_definite"),
    "krein_uj_Iz": (lambda a: rj.linearize(UniversalJointPendulum(1.0, 0.9, a), jnp.zeros(2), 2.5), 0.15,
                    lambda sp: sp.frequencies[0], "gyroscopic_krein"),
    "generic_uj_d1": (lambda d: rj.linearize(UniversalJointPendulum(1.0, 0.9, 0.15, d1=d, d2=0.02), jnp.zeros(2), 2.0),
                      0.05, lambda sp: sp.growth_rate, "generic"),
}


@pytest.mark.parametrize("name", list(DERIVATIVE_CASES))
def test_eigenvalue_derivatives_match_central_differences(name):
    """jax.grad through every spectrum route (traced: the lax.switch path) = central finite
    differences (h = 1e-6) of the concrete spectrum."""
    lin_of, x, what, route = DERIVATIVE_CASES[name]
    assert lin_of(x).spectrum().route_name == route
    family = {"gyroscopic_definite": "gyroscopic", "gyroscopic_krein": "gyroscopic"}.get(route, route)
    f = lambda p: what(lin_of(p).spectrum(method=family))
    g = float(jax.jit(jax.grad(f))(x))
    fd = float(_fd(f, x))
    assert abs(g - fd) <= 1e-6 * max(abs(fd), 1.0), (g, fd)
    assert abs(g) > 1e-3  # a derivative that can fail


def test_eigenvalue_derivative_formula_matches_jvp():
    """The left/right eigenvector formula (rj.eigenvalue_derivatives) along the tangent of the
    linearisation w.r.t. Iy = forward-mode derivative of the eigenvalues = central differences,
    damped (generic route) and undamped (Krein route)."""
    for d, method in ((0.0, "gyroscopic"), (0.05, "generic")):
        def lin_of(a):
            return rj.linearize(UniversalJointPendulum(1.0, a, 0.15, d1=d, d2=d), jnp.zeros(2), 1.7)

        lin, dlin = jax.jvp(lin_of, (0.9,), (1.0,))
        sp = lin.spectrum()
        formula = rj.eigenvalue_derivatives(sp, lin, dlin)
        auto = jax.jit(lambda a: jax.jvp(lambda b: lin_of(b).spectrum(method=method).eigenvalues, (a,), (1.0,))[1])(0.9)
        np.testing.assert_allclose(formula, auto, rtol=1e-9, atol=1e-12)
        fd = (lin_of(0.9 + 1e-6).spectrum().eigenvalues - lin_of(0.9 - 1e-6).spectrum().eigenvalues) / 2e-6
        np.testing.assert_allclose(formula, fd, rtol=1e-6, atol=1e-8)


def test_traced_route_matches_concrete():
    """Under jit/vmap the route is a lax.switch on the structure (uj_spectra): same spectrum and
    route as the concrete calls, which choose the route before compiling."""
    model = UniversalJointPendulum(1.0, 0.9, 0.15)
    full, lam, on, krein, code = uj_spectra(model, OMEGAS, "auto")
    for i in (10, 50, 100):
        lin = rj.linearize(model, jnp.zeros(2), OMEGAS[i])
        sp = lin.spectrum()
        np.testing.assert_allclose(sp.eigenvalues, lam[i], rtol=1e-13, atol=1e-14)
        np.testing.assert_array_equal(sp.krein, krein[i])
        assert rj.stability_code(lin) == code[i]
    assert {rj.linearize(model, jnp.zeros(2), OMEGAS[i]).spectrum().route_name for i in (10, 100)} == {
        "gyroscopic_definite", "gyroscopic_krein"}


def test_bad_input():
    lin = rj.linearize(UniversalJointPendulum(1.0, 0.9, 0.15), jnp.zeros(2), 0.5)
    with pytest.raises(ValueError, match="method"):
        rj.spectrum(lin, method="qz")
    with pytest.raises(ValueError, match="shape"):
        rj.pencil_spectrum(jnp.eye(2), jnp.zeros((2, 2)), jnp.zeros((3, 3)), jnp.eye(2))


@pytest.mark.parametrize("method", ["auto", "symmetric", "gyroscopic", "generic"])
def test_a_traced_pencil_with_nan_entries_has_nan_frequencies(method):
    """LAPACK's eigh answers 0 for [[nan]]; no route may pass that on as a frequency (a failed
    equilibrium inside a design loop gives such a stiffness)."""
    one, zero = jnp.eye(1), jnp.zeros((1, 1))
    spec = jax.jit(lambda K: rj.pencil_spectrum(one, zero, zero, K, method=method))(jnp.array([[jnp.nan]]))
    assert np.isnan(spec.frequencies[0]) and np.isnan(spec.growth_rates[0])
    ok = jax.jit(lambda K: rj.pencil_spectrum(one, zero, zero, K, method=method))(jnp.array([[4.0]]))
    np.testing.assert_allclose(ok.frequencies, [2.0], rtol=1e-14)


# ----------------------------------------------------------------------------------------------
# Singular mass matrix (massless coordinates)


def test_singular_mass_condensed_and_shift_invert():
    """A massless node (singular M). Undamped: condensed statically (exact Schur complement),
    structure kept: nu^2 = k1 + k2 k3/(k2 + k3) - omega^2 by hand, the massless coordinate an
    infinite eigenvalue sorted last. Damped massless node: (lambda^2 + k1 + k2 - omega^2)
    (c lambda + k2 + k3) = k2^2 (a cubic: three finite eigenvalues), by shift-and-invert,
    against numpy's roots."""
    from _linearize_models import MasslessSpring

    k1, k2, k3, w = 1.0, 2.0, 3.0, 0.6
    lin = rj.linearize(MasslessSpring(k1, k2, k3), jnp.zeros(2), w)
    assert float(jnp.min(jnp.linalg.eigvalsh(lin.M))) == 0.0
    sp = lin.spectrum()
    lam = np.asarray(sp.eigenvalues)
    np.testing.assert_allclose(lam[0], 1j * np.sqrt(k1 + k2 * k3 / (k2 + k3) - w**2), rtol=1e-13)
    assert lam[1].real == 0 and np.isinf(lam[1].imag) and sp.route_name == "symmetric"
    assert rj.stability(lin) == "stable"
    np.testing.assert_allclose(np.asarray(sp.modes)[:, 0] / np.asarray(sp.modes)[0, 0], [1.0, k2 / (k2 + k3)], rtol=1e-12)
    # traced path: same
    np.testing.assert_allclose(jax.jit(lambda l: rj.spectrum(l).eigenvalues)(lin)[0], lam[0], rtol=1e-13)
    # damped massless node
    c = 0.4
    lin = rj.linearize(MasslessSpring(k1, k2, k3, c=c), jnp.zeros(2), w)
    sp = lin.spectrum()
    ref = np.roots(np.polymul([1.0, 0.0, k1 + k2 - w**2], [c, k2 + k3]) - np.array([0, 0, 0, k2**2]))
    full = np.asarray(sp.all_eigenvalues())
    finite = full[np.isfinite(full)]
    assert finite.size == 3
    np.testing.assert_allclose(np.sort_complex(finite), np.sort_complex(ref), rtol=1e-11)
    # its derivative (d/dc of the growth rate of the oscillatory pair) by the same formula
    f = lambda cc: rj.linearize(MasslessSpring(k1, k2, k3, c=cc), jnp.zeros(2), w).spectrum().eigenvalues[0].real
    g = jax.jit(jax.grad(lambda cc: rj.pencil_spectrum(*_mats(cc, k1, k2, k3, w), method="generic").eigenvalues[0].real))(c)
    np.testing.assert_allclose(g, (f(c + 1e-6) - f(c - 1e-6)) / 2e-6, rtol=1e-6)


def _mats(c, k1, k2, k3, w):
    M = jnp.diag(jnp.array([1.0, 0.0]))
    C = jnp.diag(jnp.stack([jnp.zeros(()), jnp.asarray(c)]))
    K = jnp.array([[k1 + k2 - w**2, -k2], [-k2, k2 + k3]])
    return M, C, jnp.zeros((2, 2)), K


def test_inverted_pendulum_flutter_and_sleeping_top():
    """Where (52) does fail: the inverted equilibrium phi = (0, pi) of the universal-joint
    pendulum. There (by hand, from (44)) M = diag(Ix, Iy), G12 = -(Ix + Iy - Iz) omega,
    K = diag(-1 - (Iy - Iz) omega^2, -1 - (Ix - Iz) omega^2): (49)-(50) with gravity reversed, K
    negative definite at every omega. For Ix = Iy = I the discriminant of the biquadratic is
    negative, a complex quadruple (flutter), exactly when omega^2 < 4 I / Iz^2 (h^2 - 4 I (I - Iz)
    = Iz^2): Maxwell's sleeping-top condition; above it the spectrum is purely imaginary
    (gyroscopic stabilisation, structurally on the axis)."""
    I, Iz = 1.0, 0.25
    model = UniversalJointPendulum(I, I, Iz)
    w_s = 2 * np.sqrt(I) / Iz
    q = jnp.array([0.0, np.pi])
    for w in (0.5, 4.0, 0.97 * w_s, 1.03 * w_s, 12.0):
        lin = rj.linearize(model, q, w)
        h = 2 * I - Iz
        np.testing.assert_allclose(lin.G[0, 1], -h * w, rtol=1e-12)
        np.testing.assert_allclose(jnp.diag(lin.K), [-1 - (I - Iz) * w**2] * 2, rtol=1e-12)
        sp = lin.spectrum()
        lam = np.asarray(sp.eigenvalues)
        b = (2 * I * (-1 - (I - Iz) * w**2) + h**2 * w**2) / I**2
        c = ((-1 - (I - Iz) * w**2) / I) ** 2
        if w < w_s:
            assert b * b - 4 * c < 0
            assert np.all(np.abs(lam.real) > 1e-6) and np.all(np.abs(lam.imag) > 1e-6)  # quadruple
            assert rj.stability(lin) == "unstable"
        else:
            assert b * b - 4 * c > 0
            assert np.all(lam.real == 0) and bool(jnp.all(sp.on_axis))
            assert rj.stability(lin) == "linearly_stable"
            ref = np.sqrt(np.sort([(b - np.sqrt(b * b - 4 * c)) / 2, (b + np.sqrt(b * b - 4 * c)) / 2]))
            np.testing.assert_allclose(lam.imag, ref, rtol=1e-9)
