"""The Campbell hang (issue 11.7). jaxlib's batched CPU LAPACK kernels wait, on an intra-op pool
thread, for chunks they scheduled on that same pool; two independent batched LAPACK calls in one
program can occupy both threads of a two-core machine's pool and wait for ever (seen with gdb:
one thread in CholeskyFactorization, one in TriMatrixEquationSolver, both in
BlockingCounter::Wait). The spectrum kernel therefore orders all its LAPACK calls by data
dependencies. Checked here on the compiled programs of every route (deterministic, fast), and by
running the Campbell diagram that hung, in a subprocess with a timeout (slow; the reproduction
loop is scripts/repro_lapack_hang.py)."""

import os
import subprocess
import sys
import textwrap

import jax
import jax.numpy as jnp
import pytest

import rotjax as rj
from rotjax._linearization._kernel import solve
from rotjax._linearization._lapack import lapack_calls_ordered
from rotjax._linearization._plan import SpectrumPlan, plan_batch
from rotjax._linearization._stability import code_from_spectrum
from rotjax.models import PlanarChain, UniversalJointPendulum

from _linearize_models import MasslessSpring

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _kernel_text(lins, plan):
    def one(M, C, G, K, w):
        sp = solve(M, C, G, K, plan, omega=w, full=False, derivative=False)
        return sp, code_from_spectrum(sp)

    args = (lins.M, lins.C, lins.G, lins.K, lins.omega)
    return jax.jit(jax.vmap(one)).lower(*args).compile().as_text()


CASES = {  # model, rates, kind: one case per route and mass treatment
    "symmetric": (PlanarChain(6, k=0.5), jnp.linspace(0.0, 1.0, 6)),
    "gyroscopic_definite": (UniversalJointPendulum(1.0, 0.9, 0.15), jnp.linspace(0.1, 1.0, 6)),
    "gyroscopic_krein": (UniversalJointPendulum(1.0, 0.9, 0.15), jnp.linspace(2.7, 3.0, 6)),
    "generic": (UniversalJointPendulum(1.0, 0.9, 0.15, d1=0.05, d2=0.05), jnp.linspace(0.1, 3.0, 6)),
    "condensed": (MasslessSpring(1.0, 2.0, 3.0), jnp.linspace(0.0, 1.0, 6)),
    "shift_invert": (MasslessSpring(1.0, 2.0, 3.0, c=0.4), jnp.linspace(0.0, 1.0, 6)),
}


@pytest.mark.parametrize("case", list(CASES))
def test_lapack_calls_of_every_route_are_ordered(case):
    model, ws = CASES[case]
    lins = rj.AboutUndeformed().linearize_batch(model, ws, "prescribed", True)
    groups = plan_batch(lins.M, lins.C, lins.G, lins.K, omega=lins.omega)
    assert len(groups) == 1
    plan = groups[0][1]
    text = _kernel_text(lins, plan)
    assert text.count('custom_call_target="lapack_') >= 3
    ordered, pairs = lapack_calls_ordered(text)
    assert ordered, pairs
    # the traced plan (every route behind a switch, the mass decided inside) too
    ordered, pairs = lapack_calls_ordered(_kernel_text(lins, SpectrumPlan(None, (0, 1, 2, 3))))
    assert ordered, pairs


def test_the_check_sees_independent_lapack_calls():
    """The check can fail: two Cholesky factorisations of independent inputs (what the Campbell
    program had: the stiffness for the stability test beside the spectrum route)."""
    f = jax.jit(jax.vmap(lambda a, b: (jnp.linalg.cholesky(a), jnp.linalg.cholesky(b))))
    x = jnp.broadcast_to(jnp.eye(4), (3, 4, 4))
    ordered, pairs = lapack_calls_ordered(f.lower(x, x).compile().as_text())
    assert not ordered and len(pairs) == 1


@pytest.mark.slow
def test_campbell_that_hung_finishes():
    """The loop that hung on a two-core machine (PlanarChain(32), 200 rates, ~1 in 10 calls before
    the LAPACK calls were ordered) finishes in a subprocess with a timeout."""
    code = textwrap.dedent("""
        import jax.numpy as jnp
        import rotjax as rj
        from rotjax.models import PlanarChain
        chain = PlanarChain(32, l=1 / 32, m=1 / 32, k=1 / 32)
        omegas = jnp.linspace(0.0, 2.0, 200)
        for _ in range(25):
            rj.campbell(chain, omegas, n_modes=4, kind="undeformed", track=False)
        print("done")
    """)
    env = dict(os.environ, PYTHONPATH=ROOT + os.pathsep + os.environ.get("PYTHONPATH", ""))
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0 and "done" in out.stdout, out.stderr[-2000:]


def test_host_linear_algebra_runs_on_one_blas_thread():
    """rotjax's host NumPy (route planning, mode tracking) runs with the BLAS libraries limited to
    one thread (spinning OpenBLAS workers took the cores from the next XLA kernel:
    rotjax/_core/_host.py), and the caller's setting comes back afterwards, also after an error."""
    import scipy.linalg  # noqa: F401 - SciPy's BLAS too (jaxlib's CPU LAPACK kernels call it)
    from threadpoolctl import threadpool_info, threadpool_limits

    from rotjax._core._host import one_blas_thread

    seen = []

    @one_blas_thread
    def host(fail=False):
        seen.append({i["filepath"]: i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"})
        if fail:
            raise RuntimeError("inside")

    with threadpool_limits(limits=2, user_api="blas"):
        before = {i["filepath"]: i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"}
        host()
        with pytest.raises(RuntimeError, match="inside"):
            host(fail=True)
        after = {i["filepath"]: i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"}
    assert before and set(before.values()) == {2} and after == before
    assert all(set(s.values()) == {1} and set(s) == set(before) for s in seen)
