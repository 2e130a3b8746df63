"""Bad arguments of rj.campbell, rj.linearize, rj.compare_linearizations, rj.stability and the
spectra are refused before anything of rotjax is compiled (issue 11.8: n_modes=0 was refused
after 7 s of computation, n_modes=-1 after 18 s). The rows are test_bad_inputs.py's
linearisation section; each is called in one fresh process (nothing compiled yet, no persistent
cache) with JAX's caches cleared before it and its compile log captured, and no rotjax kernel
(a private function, its name starting with '_') may appear in it. The fresh process keeps this
suite's own compiled programs (clearing JAX's caches here would make every later test compile
again)."""

import json
import os
import pathlib
import subprocess
import sys

import pytest

from test_bad_inputs import CASES

SECTION = ("campbell-", "linearize-", "compare-", "stability-", "spectrum-", "pencil-", "series-")
ROWS = [c for c in CASES if c[0].startswith(SECTION)]
CONTROL = "valid-campbell"  # a valid call: the log must name the kernels it compiles

CHILD = r'''
import json, logging, re, sys
sys.path.insert(0, sys.argv[1])
import jax, jax.numpy as jnp
import rotjax as rj
from test_linearization_validation import ROWS, CONTROL


class Log(logging.Handler):
    def __init__(self):
        super().__init__()
        self.compiled = []

    def emit(self, record):
        m = re.match(r"Compiling jit\(([^)]*)\)", record.getMessage())
        if m:
            self.compiled.append(m.group(1))


def control():
    rj.campbell(rj.models.PlanarChain(3, k=0.7), jnp.linspace(0.0, 1.0, 3), kind="undeformed")


out = {}
for name, call in [(r[0], r[1]) for r in ROWS] + [(CONTROL, control)]:
    jax.clear_caches()  # a kernel compiled by an earlier row would otherwise run unlogged
    log = Log()
    logger = logging.getLogger("jax")
    logger.addHandler(log)
    try:
        with jax.log_compiles(True):
            call()
        raised = None
    except Exception as exc:
        raised = [[k.__name__ for k in type(exc).__mro__], str(exc)]
    finally:
        logger.removeHandler(log)
    out[name] = {"raised": raised, "compiled": log.compiled}
print("ROWS " + json.dumps(out))
'''


@pytest.fixture(scope="module")
def logs():
    here = pathlib.Path(__file__).parent
    env = dict(os.environ, ROTJAX_CACHE_DIR="off")
    r = subprocess.run([sys.executable, "-c", CHILD, str(here)], capture_output=True, text=True, timeout=900,
                       cwd=here.parent, env=env)
    assert r.returncode == 0, r.stderr[-3000:]
    line = [ln for ln in r.stdout.splitlines() if ln.startswith("ROWS ")][-1]
    return json.loads(line[5:])


@pytest.mark.parametrize("name, error, message", [(c[0], c[2], c[3]) for c in ROWS], ids=[c[0] for c in ROWS])
def test_refused_before_compiling(logs, name, error, message):
    import re

    row = logs[name]
    assert row["raised"] is not None, "not refused"
    kinds, text = row["raised"]
    assert error.__name__ in kinds and re.search(message, text), row["raised"]
    kernels = [k for k in row["compiled"] if k.startswith("_")]
    assert not kernels, f"compiled before refusing: {kernels}"


def test_the_log_sees_rotjax_kernels(logs):
    """The check can fail: a valid call compiles rotjax kernels and the log names them."""
    row = logs[CONTROL]
    assert row["raised"] is None, row["raised"]
    assert "_batched_spectrum" in row["compiled"]
