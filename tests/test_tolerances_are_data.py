"""Tolerances are data, not part of the program: calling an entry point again with another
tolerance compiles nothing (a notebook user tightening ``rtol`` does not wait for XLA again), and
the tolerance still acts (the answers move the way the tolerance says). One registry: the entry
point, two tolerances, and what the tighter one must change."""

import contextlib
from types import SimpleNamespace

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import rotjax as rj
from rotjax.models import BeadOnHoop, PlanarPendulum, UniversalJointPendulum

BEAD = BeadOnHoop(m=1.0, R=1.0, g=1.0)  # leans at cos(theta) = g / (R w^2)
PEND = PlanarPendulum(Ix=1.0, Iy=2.0, Iz=0.5)  # pitchfork at omega^2 = mgl / (Iy - Iz) = 2/3
UJ = UniversalJointPendulum(Ix=1.0, Iy=0.9, Iz=0.15)


def _quartic(x):  # minimum where 2 (x - 1) + 0.4 x^3 = 0: approached gradually by Adam
    return jnp.sum((x - 1.0) ** 2 + 0.1 * x**4)


def _lean_error(q):
    return abs(float(np.cos(np.asarray(q)[0])) - 1 / 1.7**2)


CASES = {
    # entry point: (call with a tolerance, a loose and a tight value, the answer's error)
    "equilibrium": (lambda t: rj.equilibrium(BEAD, omega=1.7, guess=[1.0], rtol=t, atol=t).q, (1e-4, 1e-13),
                    _lean_error),
    "linearize-exact": (lambda t: rj.linearize(BEAD, omega=1.7, kind="exact", guess=[1.0], rtol=t, atol=t).q,
                        (1e-4, 1e-13), _lean_error),
    "critical_speed": (lambda t: rj.critical_speed(PEND, 0.7, kind="undeformed", rtol=t, atol=t).omega, (1e-3, 1e-13),
                       lambda w: abs(float(w) - np.sqrt(2 / 3))),
    "optimize": (lambda t: rj.optimize(_quartic, jnp.zeros(2), tol=t, progress=False, max_steps=4000).x,
                 (1e-3, 1e-8), lambda x: float(np.max(np.abs(2 * (x - 1.0) + 0.4 * x**3)))),
}


@contextlib.contextmanager
def _compilations():
    """The list of XLA compilations made inside the block."""
    seen = []

    def listen(event, duration, **kw):
        if event.endswith("backend_compile_duration"):
            seen.append(event)

    jax.monitoring.register_event_duration_secs_listener(listen)
    try:
        yield seen
    finally:
        jax.monitoring.unregister_event_duration_listener(listen)


@pytest.mark.parametrize("name", list(CASES))
def test_another_tolerance_compiles_nothing_and_still_acts(name):
    call, (loose, tight), error = CASES[name]
    loose_answer = jax.block_until_ready(call(loose))  # compiles the program once
    with _compilations() as compiles:
        tight_answer = jax.block_until_ready(call(tight))
    assert compiles == [], f"{name}: rtol={tight} compiled {len(compiles)} program(s) again"
    assert error(tight_answer) < error(loose_answer)


def test_spectrum_and_stability_tolerances_compile_nothing():
    """krein_tol / zero_tol of the spectrum kernel and the growth threshold of stability."""
    lin = rj.linearize(UJ, omega=1.2, kind="undeformed")
    calls = [lambda t: rj.spectrum(lin, krein_tol=t, zero_tol=t).eigenvalues,
             lambda t: rj.stability_code(lin, rtol=t)]
    for call in calls:
        first = jax.block_until_ready(call(1e-6))
        with _compilations() as compiles:
            again = jax.block_until_ready(call(1e-7))
        assert compiles == []
        np.testing.assert_array_equal(np.asarray(first), np.asarray(again))  # well-separated: no tolerance decides
    # the growth threshold acts: K = diag(-1e-6, 1), M = 1 grows at 1e-3 of its frequency scale 1
    z = jnp.zeros((2, 2))
    grow = SimpleNamespace(M=jnp.eye(2), C=z, G=z, K=jnp.diag(jnp.array([-1e-6, 1.0])))
    assert int(rj.stability_code(grow, rtol=1e-4)) == 1 and int(rj.stability_code(grow, rtol=1e-2)) != 1
