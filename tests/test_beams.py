"""The beams with two or three fields (Section 3): ExactBeam, NoShearBeam, EulerBernoulliBeam.

Every number is checked against a reference computed here or in ``_reference_beams.py``, never by
the library: the cantilever roots of cos(b) cosh(b) = -1; the closed-form straight equilibrium of
Theorem 3.3 (25)-(26) (pinned hub, and floating hub with the system centre of mass); Chebyshev
collocation of the linearised equations about that equilibrium, derived by hand for each model
(Timoshenko-type with tension for the exact beam, tensioned Euler-Bernoulli with stretch for the
no-shear beam, no tension term for the Euler-Bernoulli beam, the classical rotating beam in the
inextensible limit); the first-order Southwell coefficient by Rayleigh's quotient; closed-form
rigid-body kinetic energy. Convergence orders are fitted over three resolutions.

The test-side spectrum is a generalised (QZ) eigensolve in SciPy, which tolerates the singular mass
matrix of ExactBeam with rhoI = 0 (massless cross-section angles).
"""

from __future__ import annotations

import functools

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.linalg as sl

import rotjax as rj
from rotjax.models import EulerBernoulliBeam, ExactBeam, Hub, NoShearBeam
from _reference_beams import (
    axial_stretch,
    axial_stretch_floating,
    beam_frequencies,
    cantilever_betas,
    southwell_first_order,
)

# ----------------------------------------------------------------------------------------------
# shared machinery: one compiled Newton + second-order operators per model structure


def _second_order(model, q, omega):
    """Gradient ``dL/dq`` at rest and the Hessian of ``L`` in ``(q, qdot)`` at rest."""
    n = q.shape[0]
    f = lambda z: model.lagrangian(z[:n], z[n:], omega)
    z = jnp.concatenate([q, jnp.zeros_like(q)])
    return jax.grad(f)(z)[:n], jax.hessian(f)(z)


def analyse(model, omega):
    """Relative equilibrium by Newton from the undeformed shape (a private Newton, independent of
    rj.equilibrium), then ``M, G, K`` there. Returns ``(q, residual, M, G, K)``."""
    # omega as an array: a Python float would be static under filter_jit (one compile per value)
    return _analyse(model, jnp.asarray(omega))


@eqx.filter_jit
def _analyse(model, omega, iters=8):
    q0 = model.undeformed()
    n = q0.shape[0]
    omega = jnp.asarray(omega, q0.dtype)

    def body(_, carry):
        _, _, _, qn = carry
        g, h = _second_order(model, qn, omega)
        return qn, g, h, qn - jnp.linalg.solve(h[:n, :n], g)

    init = (q0, jnp.zeros_like(q0), jnp.zeros((2 * n, 2 * n), q0.dtype), q0)
    q, g, h, _ = jax.lax.fori_loop(0, iters, body, init)
    b = h[n:, :n]
    return q, jnp.max(jnp.abs(g)), h[n:, n:], b - b.T, -h[:n, :n]


def spectrum(M, G, K):
    """Eigenvalues of ``M x'' + G x' + K x = 0`` by QZ (``M`` may be singular), finite only."""
    M, G, K = (np.asarray(a, dtype=np.float64) for a in (M, G, K))
    n = M.shape[0]
    Z, I = np.zeros((n, n)), np.eye(n)
    lam = sl.eig(np.block([[Z, I], [-K, -G]]), np.block([[I, Z], [Z, M]]), right=False)
    return lam[np.isfinite(lam)]


def frequencies(M, G, K, k=3):
    lam = spectrum(M, G, K)
    return np.sort(lam.imag[lam.imag > 1e-9])[:k]


def fitted_order(ns, errs):
    """Least-squares slope of log(err) against log(h = 1/n)."""
    return float(np.polyfit(np.log(1.0 / np.asarray(ns, float)), np.log(np.asarray(errs)), 1)[0])


EA, GA, R = 1e4, 1e4, 0.2  # stiffnesses and hub radius of the rotating tests
BETA = cantilever_betas(3)

# name -> (constructor, resolutions, frequency order, reference model of _reference_beams)
MODELS = {
    "exact-p1": (lambda n, **kw: ExactBeam(n=n, degree=1, **kw), (8, 16, 32), 2, "exact"),
    "exact-p2": (lambda n, **kw: ExactBeam(n=n, degree=2, **kw), (4, 8, 16), 4, "exact"),
    "noshear": (lambda n, **kw: NoShearBeam(n=n, **kw), (4, 8, 16), 4, "noshear"),
    "euler-bernoulli": (lambda n, **kw: EulerBernoulliBeam(n=n, **kw), (4, 8, 16), 4, "eb"),
}


def build(name, n, *, EA=EA, GA=GA, radius=R, **kw):
    make = MODELS[name][0]
    if name.startswith("exact"):
        kw["GA"] = GA
    return make(n, EA=EA, hub=Hub(radius=radius), **kw)


@functools.lru_cache(maxsize=None)
def run(name, n, omega, EA=EA, GA=GA, radius=R):
    model = build(name, n, EA=EA, GA=GA, radius=radius)
    q, res, M, G, K = analyse(model, omega)
    return model, np.asarray(q), float(res), M, G, K


@functools.lru_cache(maxsize=None)
def reference(kind, omega, EA=EA, GA=GA, radius=R, k=3):
    return beam_frequencies(kind, omega, EA=EA, GA=GA, radius=radius, k=k, which="all")


# ----------------------------------------------------------------------------------------------
# convergence: non-rotating cantilever, bending and axial


def test_cantilever_roots():
    # the test's own roots of cos(b) cosh(b) = -1 against the textbook values
    np.testing.assert_allclose(BETA, [1.8751, 4.6941, 7.8548], atol=1e-4)


@pytest.mark.parametrize("name", list(MODELS))
def test_cantilever_bending_converges(name):
    _, ns, order, kind = MODELS[name]
    # the exact beam is a Timoshenko beam here (GA finite): its own reference; the others are the
    # Euler-Bernoulli cantilever (beta l)^2 sqrt(EI/rhoA)/l^2
    ref = reference("exact", 0.0, radius=R) if kind == "exact" else BETA**2
    errs = []
    for n in ns:
        _, q, res, M, G, K = run(name, n, 0.0)
        assert res < 1e-12 and np.all(q == 0)
        errs.append(np.abs(frequencies(M, G, K) / ref - 1))
    errs = np.array(errs)
    p = [fitted_order(ns, errs[:, j]) for j in range(3)]
    assert min(p) > order - 0.3, (p, errs)
    assert max(p) < order + 0.7, (p, errs)
    assert errs[-1, 0] < {2: 2e-4, 4: 3e-6}[order]


def test_timoshenko_reference_tends_to_euler_bernoulli():
    # the shear correction of the reference is O(EI/(GA l^2)): ~1e-4 at GA = 1e4, ~1e-6 at 1e6
    for ga, tol in ((1e4, 5e-4), (1e6, 5e-6)):
        d = beam_frequencies("exact", 0.0, GA=ga) / BETA**2 - 1
        assert np.all(d < 0) and np.all(np.abs(d) < tol * np.array([1, 20, 60]))


@pytest.mark.parametrize("name", list(MODELS))
def test_axial_frequencies_converge(name):
    _, ns, _, _ = MODELS[name]
    exact = (2 * np.arange(1, 4) - 1) * np.pi / 2 * np.sqrt(EA / 1.0)
    errs = []
    for n in ns:
        model, _, _, M, _, K = run(name, n, 0.0)
        i = model.dofs("u1")
        w = np.sqrt(sl.eigh(np.asarray(K)[np.ix_(i, i)], np.asarray(M)[np.ix_(i, i)], eigvals_only=True)[:3])
        errs.append(np.abs(w / exact - 1))
    errs = np.array(errs)
    p = fitted_order(ns, errs[:, 0])
    # Lagrange degree p: h^(2p); Hermite cubic on a second-order problem: h^6
    want = {"exact-p1": 2, "exact-p2": 4}.get(name, 6)
    assert p > want - 0.3, (p, errs)
    assert errs[-1, 0] < {"exact-p1": 2e-4}.get(name, 1e-6), errs


# ----------------------------------------------------------------------------------------------
# Theorem 3.3 (25)-(26): the straight rotating beam


@pytest.mark.parametrize("name", list(MODELS))
def test_rotating_equilibrium_closed_form(name):
    # a soft rod (k l = 0.8) so that the stretch is far from polynomial
    omega, ea = 8.0, 100.0
    _, ns, _, _ = MODELS[name]
    exact_tip = 1.0 + axial_stretch(1.0, omega, EA=ea, rhoA=1.0, length=1.0, radius=R)[0]
    errs = []
    for n in ns:
        model, q, res, *_ = run(name, n, omega, EA=ea)
        assert res < 1e-10
        tip = np.asarray(model.tip(jnp.asarray(q)))
        line = np.asarray(model.centerline(jnp.asarray(q)))
        assert np.all(line[:, 1] == 0.0) and tip[1] == 0.0  # u2 = alpha = 0 by symmetry
        x = np.linspace(0.0, 1.0, line.shape[0])
        u = axial_stretch(x, omega, EA=ea, rhoA=1.0, length=1.0, radius=R)[0]
        assert np.max(np.abs(line[:, 0] - x - u)) < 3e-3
        errs.append(abs(tip[0] - exact_tip))
    p = fitted_order(ns, errs)
    # tip (a linear functional, superconvergent): Lagrange p: h^(2p); Hermite: ~h^6 (fitted 5.6)
    want = {"exact-p1": 2, "exact-p2": 4}.get(name, 5.3)
    assert p > want - 0.3, (p, errs)


def test_rotating_equilibrium_floating_hub():
    # Floating hub, centre of mass fixed: the beam turns about the system centre of mass cbar (hub
    # *and deformed beam*), so (25) holds with -cbar1 in place of the printed -c1.
    omega, ea, mb, c1 = 8.0, 100.0, 2.0, -0.3
    hub = Hub(mass=mb, inertia=0.5, c=(c1, 0.0))
    u_ref, _, cbar = axial_stretch_floating(1.0, omega, EA=ea, rhoA=1.0, length=1.0, hub_mass=mb, c1=c1)
    # the printed (25) with the hub's own c1 (pinned about c1): a different answer
    u_printed = axial_stretch(1.0, omega, EA=ea, rhoA=1.0, length=1.0, radius=-c1)[0]
    assert abs(u_printed - u_ref) > 1e-2
    for model in (ExactBeam(n=8, degree=2, EA=ea, GA=GA, hub=hub),):
        q, res, *_ = analyse(model, omega)
        assert float(res) < 1e-10
        tip = np.asarray(model.tip(q))
        assert abs(tip[0] - 1.0 - u_ref) < 2e-5
        assert abs(tip[1]) < 1e-14


# ----------------------------------------------------------------------------------------------
# linearisation about the equilibrium: convergence to the hand-derived linearised PDEs


@pytest.mark.parametrize("name", list(MODELS))
def test_rotating_frequencies_converge(name):
    _, ns, order, kind = MODELS[name]
    omega = 2.0 if kind == "eb" else 6.0  # the Euler-Bernoulli beam diverges beyond ~3.5
    ref = reference(kind, omega)
    errs = []
    for n in ns:
        _, _, res, M, G, K = run(name, n, omega)
        assert res < 1e-9
        errs.append(np.abs(frequencies(M, G, K) / ref - 1))
    errs = np.array(errs)
    p = [fitted_order(ns, errs[:, j]) for j in range(3)]
    assert min(p) > order - 0.5, (p, errs)
    assert errs[-1].max() < {2: 1e-2, 4: 2e-4}[order]


def test_centrifugal_stiffening():
    omegas = (0.0, 2.0, 4.0, 6.0)
    w = {name: np.array([frequencies(*run(name, MODELS[name][1][-1], om)[3:])[0] for om in omegas])
         for name in ("exact-p2", "noshear")}
    for name, f in w.items():
        assert np.all(np.diff(f) > 0), (name, f)  # rising with omega
    # reference rise (hand-derived tensioned beam with stretch): 3.516 -> 4.40 at omega = 6
    assert abs(w["noshear"][-1] / reference("noshear", 6.0)[0] - 1) < 1e-5
    # the naive model: omega_1^2 = omega_10^2 - omega^2 up to the Coriolis coupling with the
    # axial modes (O(omega^2 omega_1^2 / omega_axial^2)), then divergence beyond omega_10
    f0 = frequencies(*run("euler-bernoulli", 8, 0.0)[3:])[0]
    for om in (1.0, 2.0, 3.0):
        f = frequencies(*run("euler-bernoulli", 8, om)[3:])[0]
        assert f < f0
        assert abs((f**2 - f0**2) / om**2 + 1.0) < 5e-3
    lam = spectrum(*run("euler-bernoulli", 8, 4.0)[3:])
    assert np.max(lam.real) > 1.0  # spurious divergence of the naive model
    lam = spectrum(*run("noshear", 8, 4.0)[3:])
    assert np.max(np.abs(lam.real)) < 1e-6 * np.max(np.abs(lam))


def test_undeformed_linearisation_is_the_naive_model():
    # Linearising the no-shear beam about the undeformed shape (not its equilibrium) gives exactly
    # the Euler-Bernoulli beam's operators: the Hessians of the strain energies agree at q = 0 and
    # the kinetic energies are the same function, so K(0, omega), M and G coincide at every omega
    # and the naive linearisation misses the stiffening (test_centrifugal_stiffening).
    _, ka, ma = _damped_operators(build("noshear", 2, EA=100.0))
    _, kb, mb = _damped_operators(build("euler-bernoulli", 2, EA=100.0))
    np.testing.assert_allclose(np.asarray(ka), np.asarray(kb), rtol=0, atol=1e-12 * float(jnp.max(jnp.abs(kb))))
    np.testing.assert_array_equal(np.asarray(ma), np.asarray(mb))


def test_small_omega_southwell_coefficient():
    # d(omega_1^2)/d(omega^2) at omega -> 0 in the inextensible limit: Rayleigh's quotient
    # int N w'^2 / int rho w^2 - 1 with the cantilever mode (0.19334 for r = 0), here r = R
    coeff = southwell_first_order(1, radius=R)
    f0 = frequencies(*run("noshear", 8, 0.0, EA=1e7)[3:])[0]
    f_tiny = frequencies(*run("noshear", 8, 1e-6, EA=1e7)[3:])[0]
    assert abs(f_tiny / f0 - 1) < 1e-12  # omega -> 0 is continuous
    om = 0.1
    f = frequencies(*run("noshear", 8, om, EA=1e7)[3:])[0]
    assert abs((f**2 - f0**2) / om**2 - coeff) < 1e-3 * coeff
    g = frequencies(*run("exact-p2", 16, om, EA=1e7, GA=1e7)[3:])[0]
    g0 = frequencies(*run("exact-p2", 16, 0.0, EA=1e7, GA=1e7)[3:])[0]
    assert abs((g**2 - g0**2) / om**2 - coeff) < 2e-3 * coeff


# ----------------------------------------------------------------------------------------------
# extremes: very stiff EA, GA (the inextensible limit), large resolution, float32


def test_stiff_limit_no_locking():
    omega = 6.0
    inext = reference("inextensible", omega)
    for name, n in (("exact-p1", 16), ("exact-p2", 8)):
        errs = []
        for s in (1e4, 1e6, 1e8):
            ref = reference("exact", omega, EA=s, GA=s) if s < 1e8 else inext
            _, _, res, M, G, K = run(name, n, omega, EA=s, GA=s)
            assert res < 1e-9 * s
            errs.append(np.max(np.abs(frequencies(M, G, K) / ref - 1)))
        # no locking: the error stays at the discretisation level as EA, GA grow 10^4-fold
        assert max(errs) < 2.0 * min(errs) + 1e-6, errs
    # full integration of the shear energy locks: degree 1, GA = 1e8 is orders of magnitude off
    locked = ExactBeam(n=16, EA=1e8, GA=1e8, hub=Hub(radius=R), integration="full")
    _, _, M, G, K = analyse(locked, omega)
    assert frequencies(M, G, K)[0] / inext[0] - 1 > 1.0
    # the no-shear beam with stiff EA approaches the inextensible beam too
    f = frequencies(*run("noshear", 16, omega, EA=1e8)[3:])
    assert np.max(np.abs(f / inext - 1)) < 5e-5  # the discretisation error at n = 16


def test_stiff_limit_against_inextensible_model():
    # the other engineer's InextensibleBeam (spectral, converged) as the limit of the exact beam
    omega = 6.0
    inext = rj.models.InextensibleBeam(n=12, discretization="spectral", hub=Hub(radius=R))
    _, _, M, G, K = analyse(inext, omega)
    f_inext = frequencies(M, G, K)
    np.testing.assert_allclose(f_inext, reference("inextensible", omega), rtol=1e-6)
    f = frequencies(*run("exact-p2", 16, omega, EA=1e8, GA=1e8)[3:])
    assert np.max(np.abs(f / f_inext - 1)) < 2e-4


def test_bent_equilibrium_approaches_inextensible_beam():
    # Floating hub with c2 != 0: the rotational elastica bends (Corollary 3.1). As EA = GA grow the
    # exact beam's equilibrium approaches the inextensible beam's (the other engineer's spectral
    # discretisation, converged), with no locking: measured tip errors 2.5e-4 (s = 1e4, the
    # physical stretch), 2.5e-6 (1e6), 2.8e-7 (1e8) at degree 2, n = 8. (The no-shear beam's cubic
    # Hermite u1 cannot follow -u2x^2/2 and locks in bent states: 7.8e-5 at s = 1e6, n = 8,
    # 2.8e-6 at n = 16; see docs/accuracy.md.)
    hub = Hub(mass=1.0, inertia=0.5, c=(-0.3, 0.3))
    omega = 3.0
    inext = rj.models.InextensibleBeam(n=16, discretization="spectral", hub=hub)
    q, res, *_ = analyse(inext, omega)
    tip_ref = np.asarray(inext.tip(q))
    assert float(res) < 1e-10 and tip_ref[1] < -0.1  # bent
    errs = []
    for s in (1e4, 1e6, 1e8):
        model = ExactBeam(n=8, degree=2, EA=s, GA=s, hub=hub)
        q, res, *_ = analyse(model, omega)
        assert float(res) < 1e-7 * s
        errs.append(np.max(np.abs(np.asarray(model.tip(q)) - tip_ref)))
    assert errs[0] < 5e-4 and errs[1] < 1e-5 and errs[2] < 1e-6, errs


@pytest.mark.parametrize("name,n", [pytest.param("noshear", 256, marks=pytest.mark.slow), ("exact-p1", 256)])
def test_large_resolution(name, n):
    import scipy.sparse as sp
    import scipy.sparse.linalg as spl

    omega = 6.0
    model = build(name, n)
    q, res, M, G, K = (np.asarray(a) for a in analyse(model, omega))
    assert res < 1e-8
    # lowest modes by shift-invert Arnoldi on the (banded) first-order pencil
    m = M.shape[0]
    Z, I = sp.csc_matrix((m, m)), sp.identity(m, format="csc")
    A = sp.bmat([[Z, I], [-sp.csc_matrix(K), -sp.csc_matrix(G)]], format="csc")
    B = sp.bmat([[I, Z], [Z, sp.csc_matrix(M)]], format="csc")
    lu = spl.splu(A)
    op = spl.LinearOperator(A.shape, matvec=lambda z: lu.solve(B @ z), dtype=float)
    v0 = np.ones(2 * m)  # ARPACK's start vector: its own is random, and so was the last digit checked
    mu = spl.eigs(op, k=8, which="LM", return_eigenvectors=False, v0=v0)
    lam = 1.0 / mu
    f = np.sort(lam.imag[lam.imag > 0])[:3]
    ref = reference(MODELS[name][3], omega)
    err = np.abs(f / ref - 1)
    # noshear: the round-off of this state pencil, not a discretisation error. Measured (AMD EPYC):
    # dense QZ of the same pencil (6.3e-8, 1.2e-9, 5.2e-9); ARPACK over 21 random start vectors,
    # (3.1e-9, 3e-9..1.2e-8, 8e-10..1.1e-7). An O(h^2) discretisation gives 1e-6..1e-4 here.
    # exact-p1: (3e-6, 2e-5, 9e-5), the h^2 error at n = 256 (16 x 16 = 256 times smaller than at n = 16)
    assert np.all(err < {"noshear": 5e-7, "exact-p1": 2e-4}[name]), err
    tip = model.tip(jnp.asarray(q))
    exact_tip = 1.0 + axial_stretch(1.0, omega, EA=EA, rhoA=1.0, length=1.0, radius=R)[0]
    assert abs(float(tip[0]) - exact_tip) < 1e-9


def _float32(model):
    return jax.tree_util.tree_map(lambda a: a.astype(jnp.float32) if eqx.is_inexact_array(a) else a, model)


@pytest.mark.parametrize("name,n,tol", [("noshear", 4, 2e-6), ("exact-p2", 8, 1e-2)])
def test_float32(name, n, tol):
    # operators in float32 (model, state and autodiff in single precision); eigensolve in float64
    # so that what is measured is the model's float32 accuracy. Measured relative frequency errors:
    # noshear (3e-7, 4e-7, 2e-7); exact-p2 (1e-3, 5e-5, 1e-5) at omega = 6 and 3.8e-3 at rest: the
    # bending modes of the (u2, alpha) block are the soft part of a matrix whose scale is set by
    # GA, so single precision loses ~eps32 * GA l^2 / (EI) * (degree n)^2 (an upper bound; 1e4 * 256
    # here). The no-shear beam has no such spread (bending and stretching decouple at the straight
    # equilibrium). Tip stretch: 3e-8 absolute on 1.6e-3.
    omega = 6.0
    m64 = build(name, n)
    m32 = _float32(m64)
    q32, res32, M, G, K = analyse(m32, jnp.float32(omega))
    assert q32.dtype == jnp.float32 and M.dtype == jnp.float32
    _, q64, _, M64, G64, K64 = run(name, n, omega)
    f32, f64 = frequencies(M, G, K), frequencies(M64, G64, K64)
    err_f = np.max(np.abs(f32 / f64 - 1))
    tip32, tip64 = (np.asarray(m.tip(jnp.asarray(q)), np.float64) for m, q in ((m32, q32), (m64, q64)))
    err_tip = abs(tip32[0] - tip64[0])
    assert err_f < tol, err_f
    assert err_tip < 2e-7, err_tip


# ----------------------------------------------------------------------------------------------
# kinetic energy, rotary inertia, damping


@eqx.filter_jit
def _energy_and_momentum(model, omega):
    q = model.undeformed()
    return model.lagrangian(q, q, omega), rj.momentum(model, q, q, omega)


@pytest.mark.parametrize("name", list(MODELS))
def test_rigid_rotation_kinetic_energy(name):
    # undeformed beam turning with the hub about an axis a distance r behind the root:
    # T = I_b w^2/2 + rho w^2 ((l + r)^3 - r^3)/6 + rhoI l w^2/2 (the beam's cross sections turn too)
    r, ib, rhoi, om, l, rho = 0.3, 0.7, 0.01, 1.7, 1.3, 1.1
    make = MODELS[name][0]
    kw = dict(length=l, rhoA=rho, rhoI=rhoi, EA=EA, **({"GA": GA} if name.startswith("exact") else {}))
    t, p = _energy_and_momentum(make(2, hub=Hub(radius=r, inertia=ib), **kw), jnp.asarray(om))
    want = 0.5 * ib * om**2 + rho * om**2 * ((l + r) ** 3 - r**3) / 6 + 0.5 * rhoi * l * om**2
    assert abs(float(t) - want) < 1e-13
    assert abs(float(p) - 2 * want / om) < 1e-12
    # floating hub (mass m_b at c): rotation about the system centre of mass,
    # T = w^2/2 (I_b + m_b |c|^2 + rho l^3/3 - m_tot |cbar|^2) + rhoI l w^2/2
    mb, c = 2.0, np.array([-0.2, 0.1])
    t, _ = _energy_and_momentum(make(2, hub=Hub(mass=mb, inertia=ib, c=tuple(c)), **kw), jnp.asarray(om))
    m_tot = mb + rho * l
    cbar = (mb * c + rho * np.array([l**2 / 2, 0.0])) / m_tot
    want = 0.5 * om**2 * (ib + mb * c @ c + rho * l**3 / 3 - m_tot * cbar @ cbar) + 0.5 * rhoi * l * om**2
    assert abs(float(t) - want) < 1e-13


def test_rotary_inertia_against_timoshenko():
    # Timoshenko cantilever with rotary inertia (reference: collocation with rho I b_tt)
    rhoi = 2e-3
    ref = beam_frequencies("exact", 0.0, rhoI=rhoi, which="all")
    ref_rot = beam_frequencies("exact", 6.0, rhoI=rhoi, radius=R, which="all")
    for om, rf in ((0.0, ref), (6.0, ref_rot)):
        model = ExactBeam(n=16, degree=2, EA=EA, GA=GA, rhoI=rhoi, hub=Hub(radius=R))
        _, _, M, G, K = analyse(model, om)
        assert np.max(np.abs(frequencies(M, G, K) / rf - 1)) < 2e-4
    assert ref[0] < reference("exact", 0.0)[0]  # rotary inertia lowers the frequencies


@eqx.filter_jit
def _damped_operators(model):
    q0 = model.undeformed()
    return rj.damping_matrix(model, q0), jax.hessian(model.potential)(q0), rj.mass_matrix(model, q0, 0.0)


@pytest.mark.parametrize("name", ["exact-p1", "noshear", "euler-bernoulli"])
def test_kelvin_voigt_damping(name):
    # D = tau/2 int (mu_i eps_i_dot^2): at the undeformed shape C = tau K_elastic exactly, and
    # each mode of the non-rotating beam decays at Re(lambda) = -tau omega_k^2 / 2
    tau = 1e-3
    model = build(name, 2, EA=100.0) if not name.startswith("exact") else build(name, 4, EA=100.0)
    model = eqx.tree_at(lambda m: m.damping, model, jnp.asarray(tau))
    C, K, M = (np.asarray(a) for a in _damped_operators(model))
    np.testing.assert_allclose(C, tau * K, rtol=0, atol=1e-12 * np.max(np.abs(K)))
    lam = spectrum(M, C, K)
    lam = lam[lam.imag > 1e-9]
    w2 = np.abs(lam) ** 2
    np.testing.assert_allclose(lam.real, -tau * w2 / 2, rtol=1e-8)


DAMPED = {
    "exact": lambda tau: ExactBeam(n=4, degree=2, EI=1.5, EA=100.0, GA=80.0, rhoI=1e-3, damping=tau),
    "noshear": lambda tau: NoShearBeam(n=3, EI=1.5, EA=100.0, damping=tau),
    "euler-bernoulli": lambda tau: EulerBernoulliBeam(n=3, EI=1.5, EA=100.0, damping=tau),
    "inextensible-chain": lambda tau: rj.models.InextensibleBeam(n=8, EI=1.5, damping=tau),
    "inextensible-spectral": lambda tau: rj.models.InextensibleBeam(n=6, EI=1.5, damping=tau,
                                                                    discretization="spectral"),
    "rod": lambda tau: rj.models.LongitudinalRod(n=6, EA=3.0, damping=tau),
    "shear-beam": lambda tau: rj.models.ShearBeam(n=6, GA=3.0, damping=tau),
}


@pytest.mark.parametrize("name", list(DAMPED))
def test_damping_ratio_is_tau_omega_over_two(name):
    # PLAN's one meaning of `damping` in every continuum: the Kelvin-Voigt retardation time tau, so
    # mode k of the undeformed, non-rotating beam has damping ratio tau omega_k / 2 (exactly, since
    # C = tau K there), independently of the stiffness scale
    tau = 2e-3
    C, K, M = (np.asarray(a) for a in _damped_operators(DAMPED[name](tau)))
    w0 = np.sqrt(sl.eigh(K, M, eigvals_only=True))
    lam = spectrum(M, C, K)
    lam = np.sort_complex(lam[lam.imag > 1e-9])
    lam = lam[np.argsort(np.abs(lam))][:4]
    zeta = -lam.real / np.abs(lam)
    np.testing.assert_allclose(zeta, tau * w0[:4] / 2, rtol=1e-8)
    np.testing.assert_allclose(np.abs(lam), w0[:4], rtol=1e-8)  # |lambda| = omega_k for C = tau K


# ----------------------------------------------------------------------------------------------
# the public surface, transformations, validation


@eqx.filter_jit
def _public_frequencies(model, omega):
    return rj.linearize(model, model.undeformed(), omega).frequencies()


def test_public_surface_frequencies():
    beam = NoShearBeam(n=8, length=1.0, EI=1.0, EA=1e4, rhoA=1.0)
    every = np.asarray(_public_frequencies(beam, jnp.asarray(0.0)))
    f = every[:3]
    np.testing.assert_allclose(f, BETA**2, rtol=1e-3)  # n = 8: discretisation error 6e-4
    # the symmetric eigensolve's rounding of nu_1: eps ||L^-1 K L^-T|| / (2 nu_1^2) ~ eps (nu_max / nu_1)^2 / 2
    # (1.0e-9 here, nu_max = 7.6e3 an axial mode). Measured against a 40-digit eigensolve of the same
    # matrices: the library 6e-11 (default LLVM level) to 1.6e-10 (level 0, this suite), the test's own
    # spectrum below 6e-13; the rounding depends on the machine's BLAS kernels
    rtol = np.finfo(float).eps * (every.max() / every[0]) ** 2
    np.testing.assert_allclose(f, frequencies(*analyse(beam, 0.0)[2:]), rtol=rtol)
    f = np.asarray(_public_frequencies(beam, jnp.asarray(2.0)))[:3]  # about q0, not an equilibrium
    np.testing.assert_allclose(f, beam_frequencies("eb", 2.0), rtol=1e-3)
    # the exact beam with rhoI = 0 (default): massless alpha dofs, singular mass matrix, which the
    # library's spectrum condenses; the same frequencies as the QZ eigensolve of the tests above
    exact, _, _, M, G, K = run("exact-p1", 8, 0.0)  # q0 is the equilibrium at omega = 0
    f = np.asarray(_public_frequencies(exact, jnp.asarray(0.0)))
    assert f.shape == (exact.n_dof,) and np.all(np.isfinite(f[:4]))
    np.testing.assert_allclose(f[:4], frequencies(M, G, K, k=4), rtol=1e-9)
    np.testing.assert_allclose(np.asarray(exact.tip(exact.undeformed())), [1.0, 0.0])


def test_tip_and_fields_of_an_interpolated_shape():
    # u1 = a x^2, u2 = b x^3 interpolated on each model: the tip is (l + a l^2, b l^3)
    a, b, l = 0.01, 0.02, 1.5
    for model in (NoShearBeam(n=3, length=l), EulerBernoulliBeam(n=3, length=l)):
        s1 = model.n_free_u1
        u1 = np.concatenate([[0.0], np.ravel([[a * x**2, 2 * a * x] for x in np.linspace(0, l, 4)[1:]])])
        u2 = np.ravel([[b * x**3, 3 * b * x**2] for x in np.linspace(0, l, 4)[1:]])
        q = jnp.asarray(np.concatenate([u1, u2]))
        assert q.shape == (model.n_dof,) and s1 == 7
        np.testing.assert_allclose(np.asarray(model.tip(q)), [l + a * l**2, b * l**3], rtol=1e-14)
        line = np.asarray(model.centerline(q, 5))  # Hermite cubics reproduce these fields exactly
        xs = np.linspace(0, l, 13)
        np.testing.assert_allclose(line, np.stack([xs + a * xs**2, b * xs**3], -1), atol=1e-15)
        eps1, gamma = model.strains(q, xi=np.array([0.0]))
        x = l * (np.arange(3) + 0.5) / 3
        if isinstance(model, EulerBernoulliBeam):
            np.testing.assert_allclose(np.asarray(eps1)[:, 0], 2 * a * x, rtol=1e-12)
            np.testing.assert_allclose(np.asarray(gamma)[:, 0], 6 * b * x, rtol=1e-12)
        else:
            d1, d11, d2, d22 = 2 * a * x, 2 * a, 3 * b * x**2, 6 * b * x
            s = (1 + d1) ** 2 + d2**2
            np.testing.assert_allclose(np.asarray(eps1)[:, 0], np.sqrt(s) - 1, rtol=1e-12)
            np.testing.assert_allclose(np.asarray(gamma)[:, 0], (d22 * (1 + d1) - d2 * d11) / s, rtol=1e-12)
    exact = ExactBeam(n=2, degree=2, length=l)
    nodes = np.linspace(0, l, 5)[1:]
    q = jnp.asarray(np.concatenate([a * nodes**2, b * nodes**2, 0.1 * nodes]))
    e1, e2, g = exact.strains(q, xi=np.array([0.0]))
    x = np.array([l / 4, 3 * l / 4])
    al = 0.1 * x
    np.testing.assert_allclose(np.asarray(e1)[:, 0], np.cos(al) * (1 + 2 * a * x) + np.sin(al) * 2 * b * x - 1, rtol=1e-12)
    np.testing.assert_allclose(np.asarray(e2)[:, 0], -np.sin(al) * (1 + 2 * a * x) + np.cos(al) * 2 * b * x, rtol=1e-12)
    np.testing.assert_allclose(np.asarray(g)[:, 0], 0.1, rtol=1e-12)
    np.testing.assert_allclose(np.asarray(exact.tip(q)), [l + a * l**2, b * l**2], rtol=1e-14)


def test_section_3_1_strains_are_the_exact_beam_without_shear():
    # Section 3.1: with tan(alpha) = u2x / (1 + u1x) (eps2 = 0) the exact beam's eps1 and Gamma are
    # the printed sqrt((1 + u1x)^2 + u2x^2) - 1 and (u2xx (1 + u1x) - u2x u1xx) / (...); Gamma as
    # the x-derivative of alpha by autodiff, eps1/eps2 from the strain definitions of Section 3
    u1 = lambda x: 0.3 * jnp.sin(1.3 * x) - 0.1 * x**2
    u2 = lambda x: 0.5 * x**2 - 0.2 * jnp.cos(2.0 * x)
    d = lambda f: jax.grad(f)
    alpha = lambda x: jnp.arctan2(d(u2)(x), 1.0 + d(u1)(x))
    for x in np.linspace(0.1, 1.9, 7):
        a, b, c, e = d(u1)(x), d(d(u1))(x), d(u2)(x), d(d(u2))(x)
        al = alpha(x)
        eps1 = jnp.cos(al) * (1 + a) + jnp.sin(al) * c - 1
        eps2 = -jnp.sin(al) * (1 + a) + jnp.cos(al) * c
        s = (1 + a) ** 2 + c**2
        assert abs(float(eps2)) < 1e-15
        assert abs(float(eps1 - (jnp.sqrt(s) - 1))) < 1e-15
        assert abs(float(d(alpha)(x) - (e * (1 + a) - c * b) / s)) < 1e-14


def test_jit_vmap_grad():
    model = NoShearBeam(n=2, EA=100.0)
    q = jnp.linspace(0.0, 0.05, model.n_dof)
    # grad of the strain energy in a parameter against a central difference
    f = lambda ea: eqx.tree_at(lambda m: m.EA, model, ea).potential(q)
    g = jax.jit(jax.grad(f))(jnp.asarray(100.0))
    fj = jax.jit(f)
    fd = (fj(100.0 + 1e-3) - fj(100.0 - 1e-3)) / 2e-3
    assert abs(float(g) - float(fd)) < 1e-8 * abs(float(fd))
    # vmap over a batch of models (stacked parameters) under jit
    eis = jnp.array([0.5, 1.0, 2.0])
    batch = jax.vmap(lambda ei: eqx.tree_at(lambda m: m.EI, model, ei))(eis)
    lag = eqx.filter_jit(jax.vmap(lambda m: m.lagrangian(q, q, 1.0)))(batch)
    single = [float(eqx.tree_at(lambda m: m.EI, model, ei).lagrangian(q, q, 1.0)) for ei in eis]
    np.testing.assert_allclose(np.asarray(lag), single, rtol=1e-13)


@pytest.mark.parametrize(
    "make,match",
    [
        (lambda: ExactBeam(n=0), "'n'"),
        (lambda: ExactBeam(n=2.5), "'n'"),
        (lambda: ExactBeam(degree=0), "'degree'"),
        (lambda: ExactBeam(GA=0.0), "'GA'"),
        (lambda: ExactBeam(integration="selective"), "'integration'"),
        (lambda: NoShearBeam(EA=-1.0), "'EA'"),
        (lambda: NoShearBeam(rhoI=-1.0), "'rhoI'"),
        (lambda: EulerBernoulliBeam(EI=np.nan), "'EI'"),
        (lambda: EulerBernoulliBeam(length=0.0), "'length'"),
        (lambda: EulerBernoulliBeam(rhoA=(1.0, 2.0)), "'rhoA'"),
        (lambda: EulerBernoulliBeam(damping=-1.0), "'damping'"),
        (lambda: NoShearBeam(hub="pinned"), "'hub'"),
    ],
)
def test_bad_input(make, match):
    with pytest.raises(ValueError, match=match):
        make()


def test_bad_state_shape():
    beam = NoShearBeam(n=2)
    with pytest.raises(ValueError, match="'q'"):
        rj.linearize(beam, jnp.zeros(3), 0.0)
