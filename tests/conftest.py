import gc
import os
import subprocess
import sys

import pytest

# XLA settings of the test processes (ROTJAX_TEST_KEEP_XLA_FLAGS=1 leaves XLA_FLAGS as the caller set them):
# - under pytest-xdist (README's `python -m pytest -n auto`, one worker per core), XLA's intra-op pool
#   of one thread per worker, so that the workers' pools do not compete for the same cores;
# - in the default selection (`-m 'not slow'`), LLVM's optimisation level 0 for the compiled kernels:
#   the same XLA programs, compiled about a quarter faster (tests/test_beams.py with nothing cached:
#   108 s -> 83 s) and run slower, which a suite of many small first calls does not notice. The slow
#   checks (CI) and every user keep XLA's default level. docs/performance.md has the measurements.
# - in the default selection, XLA CPU's older elemental emitters for every program, where the
#   installed jaxlib has the flag (XLA aborts the process on an unknown flag, so a child process
#   tries it first, once, and the workers inherit the answer): rotjax compiles its own programs
#   with them anyway (rotjax/_core/_compile.py); this extends it to the tests' own reference
#   programs and eager operations (tests/test_beams.py + test_core.py: 133 s -> 112 s).
# rotjax keeps traced programs between processes (rotjax/_core/_traces.py); the suite runs with that
# off, so that the tests that count traces and compilations count them (tests/test_traces.py turns it
# on; ROTJAX_TRACE_CACHE=on runs the whole suite through the kept programs)
os.environ.setdefault("ROTJAX_TRACE_CACHE", "off")
ONE_THREAD = "--xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1"
QUICK_COMPILE = "--xla_backend_optimization_level=0"
LEGACY_EMITTERS = "--xla_cpu_use_fusion_emitters=false"


def _xla_accepts(flag):
    """Whether XLA starts with ``flag`` (decided once, in the first pytest process; workers inherit)."""
    known = os.environ.get("ROTJAX_TEST_LEGACY_EMITTERS")
    if known is None:
        probe = "import jax.numpy as jnp; jnp.zeros(1).block_until_ready()"
        env = {**os.environ, "XLA_FLAGS": flag, "JAX_PLATFORMS": "cpu"}
        done = subprocess.run([sys.executable, "-c", probe], env=env, capture_output=True, timeout=300)
        known = os.environ["ROTJAX_TEST_LEGACY_EMITTERS"] = "1" if done.returncode == 0 else "0"
    return known == "1"


def pytest_configure(config):
    if os.environ.get("ROTJAX_TEST_KEEP_XLA_FLAGS"):
        return
    flags = [os.environ.get("XLA_FLAGS", "")]
    if "PYTEST_XDIST_WORKER" in os.environ:
        flags.append(ONE_THREAD)
    if (config.getoption("markexpr") or "").strip() == "not slow":
        flags.append(QUICK_COMPILE)
        if _xla_accepts(LEGACY_EMITTERS):
            flags.append(LEGACY_EMITTERS)
    words = " ".join(flags).split()
    os.environ["XLA_FLAGS"] = " ".join(dict.fromkeys(words))  # read when XLA starts (its first computation)


import jax  # noqa: E402,F401  (rotjax itself turns on float64: tests/test_strength_setup.py checks it)


# Python's cyclic garbage collector in a test process: every full collection walks every object
# the process holds, and a worker holds more with each file (JAX's traces and compiled programs,
# the test modules). At the end of collection and after each file, collect once and then freeze
# what is left (gc.freeze: still freed by reference counting, never walked again), so that later
# collections walk only what the next file makes. Six files, two workers, nothing cached, two
# interleaved rounds: 95-106 s -> 83-87 s. ROTJAX_TEST_GC_FREEZE=0 turns it off (e.g. to look
# for a reference cycle that a frozen object keeps).
def _freeze_garbage_collector():
    if os.environ.get("ROTJAX_TEST_GC_FREEZE", "1") != "0":
        gc.collect()
        gc.freeze()


def pytest_collection_finish(session):
    _freeze_garbage_collector()


@pytest.hookimpl(trylast=True)  # after the fixtures of the file's last test are torn down
def pytest_runtest_teardown(item, nextitem):
    if nextitem is None or nextitem.path != item.path:  # the last test of a file
        _freeze_garbage_collector()
