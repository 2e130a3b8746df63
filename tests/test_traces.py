"""Traced programs kept between processes (rotjax/_core/_traces.py): a second process traces
nothing and returns the same bits; the key sees every part a trace depends on; what cannot be
kept (host callbacks, user code) is traced as usual; a damaged entry is traced again.

The rest of the suite runs with the cache off (tests/conftest.py), so that the tests that count
traces and compilations count them."""

import json
import os
import shutil
import subprocess
import sys

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import rotjax as rj
from rotjax._core import _deferred, _traces
from rotjax._core._compile import filter_jit
from rotjax._core._model import AbstractModel

# Every kind of program rotjax compiles at the top level, at small sizes: a Newton solve, an
# exact linearisation, a batch of spectra, a continuation (host loop of kernels), a simulation.
CHILD = r"""
import hashlib, json, sys
import jax, jax.numpy as jnp, numpy as np
import rotjax as rj
M = rj.models
calls = {}
for cls in (M.PlanarPendulum, M.NoShearBeam, M.PlanarChain, M.UniversalJointPendulum):
    def counted(self, *a, _orig=cls.lagrangian, _name=cls.__name__, **k):
        calls[_name] = calls.get(_name, 0) + 1
        return _orig(self, *a, **k)
    cls.lagrangian = counted
pend = M.PlanarPendulum(Ix=1.0, Iy=2.0, Iz=0.5)
out = {
    "equilibrium": rj.equilibrium(pend, omega=2.0, guess=jnp.array([1.0])).q,
    "linearize": rj.linearize(M.NoShearBeam(n=2), omega=3.0, kind="exact").K,
    "campbell": rj.campbell(M.PlanarChain(3), jnp.linspace(0.0, 2.0, 7), kind="undeformed").frequencies,
    "continuation": rj.continuation(M.UniversalJointPendulum(Ix=1.0, Iy=0.8, Iz=0.05, d1=0.02, d2=0.02),
                                    jnp.zeros(2), omega=(0.0, 2.0)).arrays()["q"],
    "simulate": rj.simulate(pend, jnp.linspace(0.0, 1.0, 5), jnp.array([0.3]), jnp.array([0.0]), omega=1.0).q,
}
digest = {k: hashlib.sha256(np.ascontiguousarray(np.asarray(v)).tobytes()).hexdigest() for k, v in out.items()}
print(json.dumps({"digest": digest, "lagrangian_calls": calls}))
"""


def _child(cache, trace_cache="on"):
    env = {**os.environ, "ROTJAX_CACHE_DIR": str(cache), "ROTJAX_TRACE_CACHE": trace_cache, "JAX_PLATFORMS": "cpu"}
    done = subprocess.run([sys.executable, "-c", CHILD], env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    return json.loads(done.stdout.strip().splitlines()[-1])


def test_a_second_process_traces_nothing_and_returns_the_same_bits(tmp_path):
    first = _child(tmp_path / "cache")
    second = _child(tmp_path / "cache")
    usual = _child(tmp_path / "other", trace_cache="off")
    assert first["digest"] == usual["digest"]  # the exported programs compute what the traced ones do
    assert second["digest"] == usual["digest"]
    assert all(n > 0 for n in first["lagrangian_calls"].values())
    assert second["lagrangian_calls"] == {}, second["lagrangian_calls"]  # nothing traced again
    assert any((tmp_path / "cache" / "rotjax-traces").rglob("*")), "no program was kept"


class _UsersPendulum(AbstractModel):
    """A model class of the user's: its code is not in the key, so it is never kept."""

    a: jax.Array

    def lagrangian(self, q, qdot, omega):
        return 0.5 * jnp.sum(qdot**2) - self.a * jnp.sum(q**2) + omega * jnp.sum(q)

    def undeformed(self):
        return jnp.zeros(1)


def _linearize_key(model):
    from rotjax._linearization._targets import _exact_one

    args = (model, jnp.asarray(2.0), model.undeformed(), {"max_steps": 64, "rtol": None, "atol": None}, "prescribed")
    return _traces.key(_exact_one._fun, args, {}, None)


def test_the_key_sees_every_part_of_a_trace():
    base = _linearize_key(rj.models.NoShearBeam(n=2))
    assert base is not None
    assert _linearize_key(rj.models.NoShearBeam(n=2)) == base  # equal arguments, equal key
    assert _linearize_key(rj.models.NoShearBeam(n=2, EI=3.0)) == base  # values of arrays: not part of it
    assert _linearize_key(rj.models.NoShearBeam(n=3)) != base  # shapes
    assert _linearize_key(rj.models.EulerBernoulliBeam(n=2)) != base  # the model's class
    assert _linearize_key(rj.models.ExactBeam(n=2, degree=1)) != _linearize_key(rj.models.ExactBeam(n=2, degree=2))
    f32 = jax.tree_util.tree_map(lambda a: a.astype(jnp.float32) if eqx_is_float(a) else a, rj.models.NoShearBeam(n=2))
    assert _linearize_key(f32) != base  # dtypes
    with _deferred.checks_as_nan():
        assert _linearize_key(rj.models.NoShearBeam(n=2)) != base  # the mode of runtime checks
    old = jax.config.jax_debug_nans
    try:
        jax.config.update("jax_debug_nans", not old)
        assert _linearize_key(rj.models.NoShearBeam(n=2)) != base  # JAX's configuration
    finally:
        jax.config.update("jax_debug_nans", old)
    assert _linearize_key(_UsersPendulum(a=jnp.asarray(1.0))) is None  # the user's code
    from rotjax._linearization._targets import _exact_one

    opts = {"max_steps": 64, "rtol": None, "atol": None, "solver": lambda: None}
    m = rj.models.NoShearBeam(n=2)
    assert _traces.key(_exact_one._fun, (m, jnp.asarray(2.0), m.undeformed(), opts, "prescribed"), {}, None) is None
    assert _traces.key(lambda x: x, (jnp.ones(2),), {}, None) is None  # not a module-level function of rotjax


def eqx_is_float(a):
    return isinstance(a, jax.Array) and jnp.issubdtype(a.dtype, jnp.floating)


def test_the_code_digest_sees_every_file(tmp_path):
    root = tmp_path / "pkg"
    shutil.copytree(os.path.dirname(rj.__file__) + "/_core", root, ignore=shutil.ignore_patterns("__pycache__"))
    before = _traces.tree_digest(str(root))
    assert _traces.tree_digest(str(root)) == before
    (root / "__pycache__").mkdir()
    (root / "__pycache__" / "x.pyc").write_bytes(b"compiled")
    assert _traces.tree_digest(str(root)) == before  # compiled files do not count
    path = root / "_traces.py"
    path.write_text(path.read_text() + " ")
    assert _traces.tree_digest(str(root)) != before  # one byte more
    path.write_text(path.read_text()[:-1])
    assert _traces.tree_digest(str(root)) == before
    (root / "new.py").write_text("")
    assert _traces.tree_digest(str(root)) != before  # one file more


def _probe(x):
    """A rotjax program holding a host callback (cannot be exported: its address is the process's)."""
    jax.debug.callback(lambda v: None, x)
    return 2.0 * x


_probe.__module__ = "rotjax._probe"  # so that the cache treats it as rotjax's own
_probe_jit = filter_jit(_probe)


def _square(x):
    return x * x


_square.__module__ = "rotjax._probe"
_square_jit = filter_jit(_square)


@pytest.fixture
def trace_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("ROTJAX_TRACE_CACHE", "on")
    monkeypatch.setattr(_traces, "_directory", str(tmp_path / "traces"))
    monkeypatch.setattr(_traces, "_memory", {})
    return tmp_path / "traces"


def test_a_program_with_a_host_callback_is_traced_as_usual(trace_cache):
    x = jnp.arange(3.0)
    np.testing.assert_array_equal(_probe_jit(x), 2.0 * x)
    assert [p.suffix for p in trace_cache.rglob("*") if p.is_file()] == [".none"]  # remembered as such
    _traces._memory.clear()
    np.testing.assert_array_equal(_probe_jit(x + 1), 2.0 * (x + 1))


def test_a_damaged_entry_is_traced_again(trace_cache):
    x = jnp.arange(4.0)
    np.testing.assert_array_equal(_square_jit(x), x * x)
    (entry,) = [p for p in trace_cache.rglob("*") if p.is_file()]
    size = entry.stat().st_size
    entry.write_bytes(entry.read_bytes()[: size // 2])  # truncated: an interrupted writer, a full disk
    _traces._memory.clear()
    np.testing.assert_array_equal(_square_jit(x), x * x)
    assert entry.stat().st_size == size  # written again, whole


def test_calls_inside_a_trace_and_with_the_cache_off_do_not_use_it(trace_cache, monkeypatch):
    x = jnp.arange(4.0)
    np.testing.assert_array_equal(jax.jit(_square_jit)(x), x * x)  # inside the user's jit
    np.testing.assert_array_equal(jax.grad(lambda v: jnp.sum(_square_jit(v)))(x), 2 * x)
    assert not trace_cache.exists()
    monkeypatch.setenv("ROTJAX_TRACE_CACHE", "off")
    np.testing.assert_array_equal(_square_jit(x), x * x)
    assert not trace_cache.exists()
