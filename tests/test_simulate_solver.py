"""The default solver of ``rj.simulate`` (``default_solver``): diffrax's Kvaerno5 with its step behind a ``jit``
boundary, so that diffrax's four traces of the step per solve become one; the solution is
bitwise that of ``diffrax.Kvaerno5``. Gradients (forward and reverse) and ``vmap`` through it are
checked in tests/test_simulate.py, whose solves use the default solver."""

from __future__ import annotations

import diffrax
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import rotjax as rj
from rotjax._simulation._simulate import default_solver

PEND = rj.models.PlanarPendulum(Ix=1.0, Iy=2.0, Iz=0.5)
TS = jnp.linspace(0.0, 2.0, 13)  # a length no other test saves at: the trace count needs an uncached solve


def _run(solver, q0=0.3):
    return rj.simulate(PEND, TS, [q0], [0.0], omega=0.7, solver=solver)


@pytest.fixture
def step_traces(monkeypatch):
    """How often diffrax's Kvaerno5 step is traced (Python calls of its ``step``)."""
    count = {"n": 0}
    original = diffrax.Kvaerno5.step

    def counting(self, *args):
        count["n"] += 1
        return original(self, *args)

    monkeypatch.setattr(diffrax.Kvaerno5, "step", counting)
    # a jitted step of its own, so that no earlier solve's trace of the step (of a model with the
    # same state shape) is a cache hit here
    from rotjax._core._compile import filter_jit
    from rotjax._simulation import _simulate

    monkeypatch.setattr(_simulate, "_kvaerno5_step", filter_jit(lambda *args: diffrax.Kvaerno5.step(*args)))
    return count


def test_default_solver_is_kvaerno5_and_traces_its_step_once(step_traces):
    solver = default_solver()
    assert isinstance(solver, diffrax.Kvaerno5)
    new = _run(solver, q0=0.31)  # a fresh start value: nothing cached for it
    traced_default = step_traces["n"]
    step_traces["n"] = 0
    old = _run(diffrax.Kvaerno5(), q0=0.31)
    traced_plain = step_traces["n"]
    assert traced_default == 1 and traced_plain == 4  # with the DivergenceGuard's event
    np.testing.assert_array_equal(np.asarray(new.q), np.asarray(old.q))
    np.testing.assert_array_equal(np.asarray(new.qdot), np.asarray(old.qdot))
