"""Cost of rj.campbell and of the first rj.linearize(kind='exact') against bare kernels, in the
same run (issue 15).

**Campbell** (``PlanarChain(N)``, 200 rates, 8 tracked modes): steady state of
``rj.campbell(kind='undeformed' | 'exact')`` and of its pieces (batched linearisation, batched
spectrum kernel, mode tracking) against the bare baseline on the same matrices: a jitted
``vmap`` of Cholesky, two triangular solves and ``eigh`` of ``L^-1 K L^-T`` (the LAPACK work of
the symmetric route, nothing else). Calls are interleaved (one of each per round, ``--repeat``
rounds) and the minimum is reported; compile time is a first call in a fresh subprocess (the
persistent compilation cache off) minus that process's own steady call; the size of each lowered
program (StableHLO lines) is printed beside it.

**First exact linearisation** of every beam model at ``n`` (default 64): a fresh subprocess per
model (cache off) times ``import rotjax``, the first ``rj.linearize(model, omega=..., kind='exact')``
and a second call; the baseline in the same subprocess is a first jitted call of the model's bare
Hessian of its Lagrangian (what any autodiff linearisation must compile).

    python scripts/bench_campbell.py [--n 64] [--omegas 200] [--repeat 7] [--beam-n 64]
                                     [--skip-campbell] [--skip-linearize] [--one-thread]

Timings are wall-clock on whatever machine runs it; ratios within one run are the evidence. The
load (``os.getloadavg``) is printed before and after.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import textwrap
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)


def _load() -> str:
    return "load %.1f %.1f %.1f" % os.getloadavg()


def _subprocess(code: str, *args) -> dict:
    env = dict(os.environ, PYTHONPATH=ROOT + os.pathsep + os.environ.get("PYTHONPATH", ""),
               ROTJAX_CACHE_DIR="off", JAX_ENABLE_COMPILATION_CACHE="false")
    out = subprocess.run([sys.executable, "-c", code, *map(str, args)], env=env, capture_output=True,
                         text=True, timeout=1800)
    if out.returncode != 0:
        raise RuntimeError(out.stderr[-3000:])
    return json.loads(out.stdout.strip().splitlines()[-1])


# ---------------------------------------------------------------------------------------------
# Campbell

CAMPBELL_FIRST = textwrap.dedent("""
    import json, sys, time
    t0 = time.perf_counter()
    import jax, jax.numpy as jnp
    import rotjax as rj
    from rotjax.models import PlanarChain
    t_import = time.perf_counter() - t0
    n, N, kind = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3]
    chain = PlanarChain(n, l=1.0 / n, m=1.0 / n, k=1.0 / n)
    omegas = jnp.linspace(0.0, 2.0, N)
    t0 = time.perf_counter(); rj.campbell(chain, omegas, n_modes=8, kind=kind); first = time.perf_counter() - t0
    t0 = time.perf_counter(); rj.campbell(chain, omegas, n_modes=8, kind=kind); steady = time.perf_counter() - t0
    print(json.dumps({"import": t_import, "first": first, "steady": steady}))
""")


def bench_campbell(n, N, repeat, with_first=True):
    import jax
    import jax.numpy as jnp
    import numpy as np

    import rotjax as rj
    from rotjax._linearization import _campbell as cb
    from rotjax._linearization._plan import plan_batch
    from rotjax._linearization._tracking import track_modes
    from rotjax.models import PlanarChain

    chain = PlanarChain(n, l=1.0 / n, m=1.0 / n, k=1.0 / n)
    omegas = jnp.linspace(0.0, 2.0, N)
    block = jax.block_until_ready

    @jax.jit
    def bare(M, K):
        def one(m, k):
            L = jnp.linalg.cholesky(m)
            A = jax.scipy.linalg.solve_triangular(L, jax.scipy.linalg.solve_triangular(L, k, lower=True).T, lower=True).T
            return jnp.linalg.eigh(0.5 * (A + A.T))
        return jax.vmap(one)(M, K)

    lins = rj.AboutUndeformed().linearize_batch(chain, omegas, "prescribed", True)
    M, K = lins.M, lins.K
    sp = cb.spectra(lins, "auto")[0]
    modes, lam = np.asarray(sp.modes), np.asarray(sp.eigenvalues)
    calls = {
        "baseline: vmap chol + 2 trsm + eigh (same matrices)": lambda: bare(M, K)[0],
        "rj.campbell(kind='undeformed')": lambda: rj.campbell(chain, omegas, n_modes=8, kind="undeformed").frequencies,
        "rj.campbell(kind='exact')": lambda: rj.campbell(chain, omegas, n_modes=8, kind="exact").frequencies,
        "  linearisation, undeformed (vmap of one Hessian)":
            lambda: rj.AboutUndeformed().linearize_batch(chain, omegas, "prescribed", True).K,
        "  linearisation, exact (continued Newton + Hessians, one scan)":
            lambda: rj.AboutEquilibrium().linearize_batch(chain, omegas, "prescribed", True).K,
        "  spectrum kernel (symmetric route, modes, stability)": lambda: cb.spectra(lins, "auto")[0].eigenvalues,
        "  mode tracking, 8 of the modes (MAC + assignment, host)": lambda: track_modes(modes, lam, n_modes=8),
        "  mode tracking, every mode (not what campbell does)": lambda: track_modes(modes, lam),
    }
    for f in calls.values():  # compile everything first
        block(f())
    times = {k: [] for k in calls}
    cpu = {k: [] for k in calls}
    for _ in range(repeat):
        for k, f in calls.items():
            t0, c0 = time.perf_counter(), time.process_time()
            block(f())
            times[k].append(time.perf_counter() - t0)
            cpu[k].append(time.process_time() - c0)
    base = min(times[next(iter(calls))])
    cbase = min(cpu[next(iter(calls))])
    # program sizes
    (idx, plan), = plan_batch(M, lins.C, lins.G, K, omega=lins.omega)
    sizes = {
        "baseline": len(bare.lower(M, K).as_text().splitlines()),
        "spectrum kernel": len(cb._batched_spectrum.lower(M, lins.C, lins.G, K, lins.omega, lins.result, plan)
                               .lowered.as_text().splitlines()),
    }
    first = {kind: _subprocess(CAMPBELL_FIRST, n, N, kind) for kind in ("undeformed", "exact")} if with_first else {}
    # the relative error of the frequencies against the bare eigh (nothing may get less accurate)
    w_bare = np.sort(np.sqrt(np.abs(np.asarray(bare(M, K)[0]))), axis=1)
    w_cb = np.sort(np.abs(lam), axis=1)
    agree = float(np.max(np.abs(w_bare - w_cb) / np.maximum(w_bare, 1e-300)))
    threads = os.environ.get("NPROC", "all")
    print(f"\nPlanarChain({n}), {N} rates, {jax.devices()[0].platform}, jax {jax.__version__}, XLA/BLAS "
          f"threads: {threads}; {_load()}")
    print(f"{'':62} {'wall min s':>10} {'/ base':>7} {'cpu min s':>10} {'/ base':>7}")
    for k, t in times.items():
        print(f"{k:62} {min(t):10.4f} {min(t) / base:7.2f} {min(cpu[k]):10.4f} {min(cpu[k]) / cbase:7.2f}")
    for kind, r in first.items():  # noqa: B007
        print(f"fresh process, kind={kind!r}: import {r['import']:.2f} s, first call {r['first']:.2f} s, "
              f"second {r['steady']:.3f} s -> compile ~ {r['first'] - r['steady']:.2f} s")
    print(f"lowered program lines: {sizes}")
    print(f"max relative difference of the frequencies, campbell vs bare eigh: {agree:.1e}")
    return {"wall": {k: min(t) for k, t in times.items()}, "cpu": {k: min(c) for k, c in cpu.items()},
            "first": first, "sizes": sizes, "agree": agree, "load": _load()}


# ---------------------------------------------------------------------------------------------
# First exact linearisation of the beams

LINEARIZE_FIRST = textwrap.dedent("""
    import json, sys, time
    t0 = time.perf_counter()
    import jax, jax.numpy as jnp
    import rotjax as rj
    from rotjax import models
    t_import = time.perf_counter() - t0
    name, n, omega = sys.argv[1], int(sys.argv[2]), float(sys.argv[3])
    model = getattr(models, name)(n=n)
    out = {"import": t_import}
    if sys.argv[4] == "rotjax":
        t0 = time.perf_counter(); lin = rj.linearize(model, omega=omega, kind="exact"); jax.block_until_ready(lin.K)
        out["first"] = time.perf_counter() - t0
        t0 = time.perf_counter(); jax.block_until_ready(rj.linearize(model, omega=omega, kind="exact").K)
        out["steady"] = time.perf_counter() - t0
        out["n_dof"] = int(model.n_dof)
    elif sys.argv[4] == "newton":  # floor: a bare optimistix Newton from the undeformed shape + the Hessian
        import optimistix as optx
        q0 = model.undeformed()

        @jax.jit
        def exact(model, q0):
            grad = lambda q, _: jax.grad(lambda q: model.lagrangian(q, jnp.zeros_like(q), omega))(q)
            q = optx.root_find(grad, optx.Newton(rtol=1e-10, atol=1e-10), q0, throw=False).value
            z = jnp.concatenate([q, jnp.zeros_like(q)])
            # q is returned too: where the Hessian does not depend on q (LongitudinalRod, a linear
            # rod) XLA would otherwise drop the Newton solve from the program
            return q, jax.hessian(lambda z_: model.lagrangian(z_[:q.size], z_[q.size:], omega))(z)

        t0 = time.perf_counter(); jax.block_until_ready(exact(model, q0)); out["first"] = time.perf_counter() - t0
        t0 = time.perf_counter(); jax.block_until_ready(exact(model, q0)); out["steady"] = time.perf_counter() - t0
    else:  # baseline: the bare Hessian of L in (q, qdot), jitted, first call
        q0 = model.undeformed()
        f = jax.jit(lambda z: jax.hessian(lambda z_: model.lagrangian(z_[:q0.size], z_[q0.size:], omega))(z))
        z = jnp.concatenate([q0, jnp.zeros_like(q0)])
        t0 = time.perf_counter(); jax.block_until_ready(f(z)); out["first"] = time.perf_counter() - t0
        t0 = time.perf_counter(); jax.block_until_ready(f(z)); out["steady"] = time.perf_counter() - t0
    print(json.dumps(out))
""")

BEAMS = ("ExactBeam", "NoShearBeam", "EulerBernoulliBeam", "InextensibleBeam", "ShearBeam", "LongitudinalRod")


def bench_linearize(n, omega, models=None):
    print(f"\nfirst rj.linearize(model(n={n}), omega={omega}, kind='exact') in fresh processes (cache off); {_load()}")
    print(f"{'model':22} {'dof':>5} {'import s':>9} {'first s':>8} {'2nd s':>7} {'bare Hessian first s':>21} "
          f"{'ratio':>6} {'bare Newton + Hessian first s':>30}")
    rows = {}
    for name in models or BEAMS:
        try:
            r = _subprocess(LINEARIZE_FIRST, name, n, omega, "rotjax")
            b = _subprocess(LINEARIZE_FIRST, name, n, omega, "bare")
            f = _subprocess(LINEARIZE_FIRST, name, n, omega, "newton")
        except RuntimeError as exc:
            print(f"{name:22} failed: {str(exc).strip().splitlines()[-1][:80]}")
            rows[name] = {"error": str(exc).strip().splitlines()[-1][:200]}
            continue
        print(f"{name:22} {r['n_dof']:5d} {r['import']:9.2f} {r['first']:8.2f} {r['steady']:7.3f} "
              f"{b['first']:21.2f} {r['first'] / b['first']:6.2f} {f['first']:30.2f}")
        rows[name] = {"rotjax": r, "bare": b, "newton": f}
    return rows


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=64)
    ap.add_argument("--omegas", type=int, default=200)
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--beam-n", type=int, default=64)
    ap.add_argument("--beam-omega", type=float, default=3.0)
    ap.add_argument("--skip-campbell", action="store_true")
    ap.add_argument("--skip-linearize", action="store_true")
    ap.add_argument("--one-thread", action="store_true",
                    help="also the steady Campbell rows with one XLA and one BLAS thread (NPROC=1, "
                         "OPENBLAS_NUM_THREADS=1: CPU time robust to a loaded machine), in a subprocess")
    args = ap.parse_args()
    print(f"{os.cpu_count()} cores; {_load()}")
    if not args.skip_campbell:
        bench_campbell(args.n, args.omegas, args.repeat)
        if args.one_thread:
            env = dict(os.environ, NPROC="1", OPENBLAS_NUM_THREADS="1",
                       PYTHONPATH=ROOT + os.pathsep + os.environ.get("PYTHONPATH", ""))
            code = (f"import sys; sys.argv=['x']; sys.path.insert(0, {os.path.dirname(os.path.abspath(__file__))!r});"
                    f"import bench_campbell as b; b.bench_campbell({args.n}, {args.omegas}, {args.repeat}, with_first=False)")
            print(subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True).stdout)
    if not args.skip_linearize:
        bench_linearize(args.beam_n, args.beam_omega)
    print(f"\ndone; {_load()}")


if __name__ == "__main__":
    main()
