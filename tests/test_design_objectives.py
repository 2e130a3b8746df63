"""Design objectives: values against independent computations, every gradient against central
differences (relative error <= 1e-6; the step is stated at each check).

Why central differences reach 1e-6 here: the steps are 1e-5 to 1e-4 relative, the truncation error
is O(h^2) (about 1e-9), and every inner solve is converged far below h^2 (Newton to ~1e-15; the
simulation uses a fixed step, so the discrete solution is a smooth function of the parameters and
automatic differentiation gives the derivative of that same discrete map).
"""

import diffrax
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import rotjax as rj

M = rj.models


def _central(f, x, h):
    """Central differences of scalar f at x (float or 1-D array), step h (relative to |x|)."""
    x = np.atleast_1d(np.asarray(x, float))
    out = []
    for i in range(x.size):
        e = np.zeros_like(x)
        e[i] = h * max(abs(x[i]), 1.0)
        out.append((float(f(x + e)) - float(f(x - e))) / (2 * e[i]))
    return np.array(out)


def _rel(a, b):
    return np.max(np.abs(np.asarray(a) - np.asarray(b))) / np.max(np.abs(np.asarray(b)))


def test_smooth_min_and_max_bounds():
    v = jnp.array([0.3, -0.2, 0.1, 0.25])
    for s in (10.0, 100.0):
        lo = float(rj.smooth_min(v, sharpness=s))
        hi = float(rj.smooth_max(v, sharpness=s))
        assert lo <= -0.2 <= lo + np.log(4) / s
        assert hi - np.log(4) / s <= 0.3 <= hi


def _beam(p):
    return M.InextensibleBeam(n=3, EI=p[0], rhoA=p[1], hub=M.Hub(radius=0.2))


_freq = jax.jit(lambda p: rj.natural_frequencies(_beam(p), 3.0, n_modes=2)[0])


def test_natural_frequencies_gradient():
    p = jnp.array([1.3, 0.9])
    lin = rj.linearize(_beam(p), omega=3.0, kind="exact")
    np.testing.assert_allclose(float(_freq(p)), float(lin.frequencies()[0]), rtol=1e-13)
    g = np.asarray(jax.grad(_freq)(p))
    cd = _central(_freq, p, 1e-5)  # step 1e-5
    assert _rel(g, cd) <= 1e-6
    # forward mode too
    fwd = np.array([jax.jvp(_freq, (p,), (e,))[1] for e in jnp.eye(2)])
    assert _rel(fwd, g) <= 1e-10


OMEGAS = jnp.linspace(1.0, 2.0, 5)
_margin = jax.jit(lambda p: rj.campbell_margin(_beam(p), OMEGAS, orders=(1, 2, 3), n_modes=2, sharpness=100.0))


@pytest.mark.slow  # compiles the margin's gradient over a Campbell grid (~35 s); natural_frequencies' gradient stays in the default suite
def test_campbell_margin_value_and_gradient():
    p = jnp.array([1.3, 0.9])
    cd = rj.campbell(_beam(p), OMEGAS, n_modes=2, track=False)
    nu = np.asarray(cd.frequencies)
    lines = np.asarray(OMEGAS)[:, None, None] * np.array([1.0, 2.0, 3.0])[None, None, :]
    hard = np.min(np.abs(nu[:, :, None] - lines) / lines)
    m = float(_margin(p))
    assert m <= hard <= m + np.log(5 * 2 * 3) / 100.0
    g = np.asarray(jax.grad(_margin)(p))
    assert _rel(g, _central(_margin, p, 1e-5)) <= 1e-6  # step 1e-5


_SPIN = rj.SpinUp(omega_s=6.0, t_s=15.0)
_TS = jnp.linspace(0.0, 20.0, 41)


def _peak(p):
    beam = M.InextensibleBeam(n=2, length=10.0, EI=p[0], rhoA=p[1], rhoI=6e-4)
    return rj.peak_deflection(beam, _SPIN, _TS, solver=diffrax.Tsit5(),
                              stepsize_controller=diffrax.ConstantStepSize(), dt0=0.02, max_steps=2000)


_peak_jit = jax.jit(_peak)


@pytest.mark.slow  # 25-45 s of compiling (CI runs the slow checks)
def test_peak_deflection_of_the_spin_up_and_its_gradient():
    p = jnp.array([1.4e4, 1.2])
    val = float(_peak_jit(p))
    beam = M.InextensibleBeam(n=2, length=10.0, EI=p[0], rhoA=p[1], rhoI=6e-4)
    sol = rj.simulate(beam, _TS, beam.undeformed(), jnp.zeros(2), omega=_SPIN, rtol=1e-10, atol=1e-10)
    ref = float(jnp.max(jnp.abs(jax.vmap(beam.tip)(sol.q)[:, 1])))
    np.testing.assert_allclose(val, ref, rtol=1e-5)  # fixed step 0.02 (Tsit5) vs adaptive 1e-10
    g = np.asarray(jax.jit(jax.grad(_peak))(p))
    assert _rel(g, _central(_peak_jit, p, 1e-4)) <= 1e-6  # step 1e-4 (relative)
    assert g[0] < 0  # stiffer lags less
