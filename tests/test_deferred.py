"""Runtime checks inside rotjax's own compiled programs are data, not host callbacks
(``rotjax/_core/_deferred.py``): JAX does not write a program with a host callback to its
persistent cache, so ``rj.simulate``'s solve and ``rj.optimize``'s loop were compiled again in
every process. Checked here: those programs lower without a callback, a failure inside them is
still reported at the boundary with its reason, a user's own ``jax.jit`` still raises, and a
second process takes them from the cache."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import rotjax as rj
from rotjax._core import _deferred
from rotjax._core._results import RESULTS, raise_if_failed
from rotjax.models import PlanarPendulum

PEND = PlanarPendulum(Ix=1.0, Iy=2.0, Iz=0.5)  # leaning branch at omega = 2: cos(phi) = 1/(omega^2 (Iy - Iz))
TS = jnp.linspace(0.0, 1.0, 5)


def _callbacks(lowered) -> int:
    # a host callback is a custom call to JAX's CPU callback target in the lowered module
    return lowered.as_text().count("python_cpu_callback")


def _arguments_of(module, name, call):
    """The compiled program ``module.name`` and the arguments ``call()`` passes it."""
    seen = {}
    program = getattr(module, name)

    def spy(*args):
        seen["args"] = args
        return program(*args)

    monkeypatch = pytest.MonkeyPatch()
    monkeypatch.setattr(module, name, spy)
    try:
        call()
    finally:
        monkeypatch.undo()
    return program, seen["args"]


def test_the_simulation_and_design_programs_lower_without_host_callbacks():
    from rotjax._design import _optimize
    from rotjax._simulation import _simulate

    solve, args = _arguments_of(_simulate, "_solve",
                                lambda: rj.simulate(PEND, TS, jnp.array([0.3]), jnp.array([0.0]), omega=2.0))
    assert _callbacks(solve.lower(*args)) == 0
    # the check this module exists for: an equinox check in the same kind of program is a callback
    assert _callbacks(jax.jit(lambda x: rj.equilibrium(PEND, omega=x, guess=jnp.array([1.0])).q).lower(2.0)) > 0
    run, args = _arguments_of(_optimize, "_run", lambda: rj.optimize(
        lambda w: -rj.natural_frequencies(PEND, w[0], guess=jnp.array([1.0]))[0] + (w[0] - 2.0) ** 2,
        jnp.array([2.0]), lower=1.5, upper=2.5, max_steps=3, throw=False, progress=False))
    assert _callbacks(run.lower(*args)) == 0


def test_inside_the_mode_a_traced_failure_is_nan_and_outside_it_raises():
    good, bad = RESULTS.successful, RESULTS.newton_max_steps

    def f(flag, x):
        result = RESULTS.where(flag, bad, good)
        return raise_if_failed(result, throw=True, where="test", token=x)

    def in_mode(flag, x):
        with _deferred.checks_as_nan():
            return f(flag, x)

    x = jnp.arange(3.0)
    np.testing.assert_array_equal(jax.jit(in_mode)(False, x), x)
    assert np.all(np.isnan(jax.jit(in_mode)(True, x)))
    np.testing.assert_array_equal(jax.jit(f)(False, x), x)
    with pytest.raises(Exception, match="Newton solve did not converge"):
        jax.block_until_ready(jax.jit(f)(True, x))
    assert not _deferred.active()


def test_traced_save_times_that_decrease_are_an_outcome():
    def run(ts):
        return rj.simulate(PEND, ts, jnp.array([0.3]), jnp.array([0.0]), omega=2.0, throw=False).result

    assert jax.jit(run)(TS) == RESULTS.successful
    assert jax.jit(run)(TS[::-1]) == RESULTS.simulation_bad_times
    with pytest.raises(ValueError, match="'ts' must be strictly increasing"):  # concrete: before compiling
        rj.simulate(PEND, TS[::-1], jnp.array([0.3]), jnp.array([0.0]), omega=2.0)


def test_a_solve_that_fails_inside_optimize_is_named_at_its_boundary():
    def objective(w):  # one Newton step cannot reach the leaning branch from this guess
        return -rj.natural_frequencies(PEND, w[0], guess=jnp.array([0.2]), max_steps=1)[0]

    with pytest.raises(ValueError, match=r"not finite at x0.*raises RotjaxError: rotjax.linearize: .*max_steps"):
        rj.optimize(objective, jnp.array([2.0]), lower=1.5, upper=2.5, progress=False)
    r = rj.optimize(objective, jnp.array([2.0]), lower=1.5, upper=2.5, throw=False, progress=False)
    assert r.result == RESULTS.design_nonfinite and int(r.num_steps) == 1
    # the user's own jitted helper, traced inside the loop, still raises when the user calls it
    helper = jax.jit(lambda w: rj.natural_frequencies(PEND, w, guess=jnp.array([0.2]), max_steps=1)[0])
    r = rj.optimize(lambda w: -helper(w[0]), jnp.array([2.0]), lower=1.5, upper=2.5, throw=False, progress=False)
    assert r.result == RESULTS.design_nonfinite
    with pytest.raises(Exception, match="Newton solve did not converge"):
        jax.block_until_ready(helper(2.0))


NO_LEAK = textwrap.dedent("""
    import json
    import jax, jax.numpy as jnp
    import rotjax as rj
    pend = rj.models.PlanarPendulum(Ix=1.0, Iy=2.0, Iz=0.5)
    def checks():  # a user's own program: rotjax's check and lineax's (of the implicit derivative)
        f = lambda w: rj.natural_frequencies(pend, w, guess=jnp.array([1.0]))[0]
        g = lambda ts: rj.simulate(pend, ts, jnp.array([0.3]), jnp.array([0.0]), omega=2.0).q
        return [jax.jit(jax.grad(f)).lower(2.0).as_text().count("python_cpu_callback"),
                jax.jit(g).lower(jnp.linspace(0.0, 1.0, 5)).as_text().count("python_cpu_callback")]
    before = checks()
    rj.simulate(pend, jnp.linspace(0.0, 1.0, 5), jnp.array([0.3]), jnp.array([0.0]), omega=2.0)
    rj.optimize(lambda w: (w[0] - 2.0) ** 2 - rj.natural_frequencies(pend, w[0], guess=jnp.array([1.0]))[0],
                jnp.array([2.0]), lower=1.5, upper=2.5, max_steps=3, throw=False, progress=False)
    print(json.dumps([before, checks()]))
""")


@pytest.mark.slow  # a fresh process (12 s); the default run checks a user's jitted helper in-process
def test_a_users_own_jit_keeps_its_raising_checks_after_rotjaxs_programs(tmp_path):
    """A trace made inside rotjax's programs (checks as NaN) must not serve a user's program
    traced later (the mode is in the key of JAX's caches)."""
    env = dict(os.environ, ROTJAX_CACHE_DIR="off")
    out = subprocess.run([sys.executable, "-c", NO_LEAK], env=env, check=True, capture_output=True, text=True,
                         cwd=tmp_path).stdout.splitlines()[-1]
    before, after = json.loads(out)
    assert before[0] >= 4 and before[1] >= 2, before  # both checks of the gradient; simulate's boundary
    assert after == before


SECOND_PROCESS = textwrap.dedent("""
    import json
    import jax, jax.numpy as jnp, jax.monitoring
    # JAX records a cache hit or miss inside the compile step whose duration it records next
    compiled, last = {}, []
    jax.monitoring.register_event_listener(lambda event, **kw: last.append(event.rsplit("/", 1)[-1]))
    def on_duration(event, d, **kw):
        if event.endswith("backend_compile_duration"):
            compiled[str(kw.get("fun_name")).removeprefix("jit(").removesuffix(")")] = last[-1] if last else "?"
            last.clear()
    jax.monitoring.register_event_duration_secs_listener(on_duration)
    import rotjax as rj
    pend = rj.models.PlanarPendulum(Ix=1.0, Iy=2.0, Iz=0.5)
    rj.simulate(pend, jnp.linspace(0.0, 1.0, 5), jnp.array([0.3]), jnp.array([0.0]), omega=2.0)
    rj.optimize(lambda w: (w[0] - 2.0) ** 2 - rj.natural_frequencies(pend, w[0], guess=jnp.array([1.0]))[0],
                jnp.array([2.0]), lower=1.5, upper=2.5, max_steps=3, throw=False, progress=False)
    print(json.dumps(compiled))
""")


@pytest.mark.slow
def test_a_second_process_takes_both_programs_from_the_cache(tmp_path):
    env = dict(os.environ, ROTJAX_CACHE_DIR=str(tmp_path / "cache"))
    first, second = [json.loads(subprocess.run([sys.executable, "-c", SECOND_PROCESS], env=env, check=True,
                                               capture_output=True, text=True, cwd=tmp_path).stdout.splitlines()[-1])
                     for _ in range(2)]
    assert (first["_solve"], first["_run"]) == ("cache_misses", "cache_misses"), first
    assert (second["_solve"], second["_run"]) == ("cache_hits", "cache_hits"), second
    written = {f.name.split("-")[0] for f in (tmp_path / "cache").iterdir()}
    assert {"jit__solve", "jit__run"} <= written
