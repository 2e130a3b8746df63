"""Benchmark: the size of each model's Lagrangian and of its Hessian (primitives in the jaxpr, the
count every derivative traces again), and the Hessian's trace, compile and run times.

The primitive counts are exact and machine-independent; the times come from fresh processes
(nothing traced or compiled before, ``ROTJAX_CACHE_DIR=off``), ``--runs`` rounds, minima reported.
``--compare PATH`` runs every model also with ``PYTHONPATH=PATH`` (another checkout of rotjax, e.g.
``git worktree add /tmp/old HEAD~1``), interleaved with this tree, and prints the ratios.

    python scripts/bench_trace.py [--runs 3] [--compare /path/to/other/checkout]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import textwrap

HERE = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

MODELS = {
    "ExactBeam(n=4, degree=2)": "M.ExactBeam(n=4, degree=2)",
    "ExactBeam(n=64)": "M.ExactBeam(n=64)",
    "NoShearBeam(n=4)": "M.NoShearBeam(n=4)",
    "EulerBernoulliBeam(n=32)": "M.EulerBernoulliBeam(n=32)",
    "ShearBeam(n=8)": "M.ShearBeam(n=8)",
    "InextensibleBeam(n=16)": "M.InextensibleBeam(n=16)",
    "LongitudinalRod(n=8)": "M.LongitudinalRod(n=8)",
}

CHILD = textwrap.dedent(
    r"""
    import json, sys, time
    import jax, jax.extend.core, jax.numpy as jnp, numpy as np
    import rotjax as rj
    M = rj.models

    def count(jaxpr):
        n = 0
        for e in jaxpr.eqns:
            n += 1
            for p in e.params.values():
                if isinstance(p, jax.extend.core.ClosedJaxpr):
                    n += count(p.jaxpr)
                elif isinstance(p, jax.extend.core.Jaxpr):
                    n += count(p)
        return n

    model = eval(sys.argv[1])
    q = model.undeformed() + 0.01
    qd = jnp.full_like(q, 0.1)
    w = jnp.asarray(1.3, q.dtype)
    hess = lambda: jax.hessian(lambda a, b: model.lagrangian(a, b, w), argnums=(0, 1))
    t = time.perf_counter(); jaxpr = jax.make_jaxpr(hess())(q, qd); trace = time.perf_counter() - t
    f = jax.jit(hess())
    t = time.perf_counter(); lowered = f.lower(q, qd); lower = time.perf_counter() - t
    t = time.perf_counter(); compiled = lowered.compile(); comp = time.perf_counter() - t
    jax.block_until_ready(compiled(q, qd))
    runs = []
    for _ in range(20):
        t = time.perf_counter(); jax.block_until_ready(compiled(q, qd)); runs.append(time.perf_counter() - t)
    print(json.dumps({"L": count(jax.make_jaxpr(lambda a, b: model.lagrangian(a, b, w))(q, qd).jaxpr),
                      "H": count(jaxpr.jaxpr), "trace": trace, "lower": lower, "compile": comp, "run": min(runs)}))
    """
)


def _child(path, expr):
    env = dict(os.environ, PYTHONPATH=path + os.pathsep + os.environ.get("PYTHONPATH", ""), ROTJAX_CACHE_DIR="off")
    out = subprocess.run([sys.executable, "-c", CHILD, expr], env=env, capture_output=True, text=True, timeout=600,
                         cwd=os.path.dirname(path) or "/")
    if out.returncode != 0:
        raise RuntimeError(out.stderr[-2000:])
    return json.loads(out.stdout.strip().splitlines()[-1])


def _load():
    try:
        return "load " + " ".join(open("/proc/loadavg").read().split()[:3])
    except OSError:
        return "load ?"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--compare", default=None, help="another checkout of rotjax, run interleaved with this one")
    args = ap.parse_args()
    trees = [("this", HERE)] + ([("other", os.path.abspath(args.compare))] if args.compare else [])
    print(f"{os.cpu_count()} cores; {_load()}; fresh processes, cache off, {args.runs} rounds, minima")
    best = {}
    for _ in range(args.runs):
        for name, expr in MODELS.items():
            for tag, path in trees:
                r = _child(path, expr)
                b = best.setdefault((tag, name), dict(r))
                for k in ("trace", "lower", "compile", "run"):
                    b[k] = min(b[k], r[k])
    head = f"{'model':26} {'tree':6} {'L prims':>8} {'H prims':>8} {'trace ms':>9} {'lower ms':>9} {'compile s':>10} {'run us':>9}"
    print(head)
    for name in MODELS:
        for tag, _ in trees:
            b = best[(tag, name)]
            print(f"{name:26} {tag:6} {b['L']:8d} {b['H']:8d} {1e3 * b['trace']:9.1f} {1e3 * b['lower']:9.1f} "
                  f"{b['compile']:10.2f} {1e6 * b['run']:9.1f}")
        if args.compare:
            a, o = best[("this", name)], best[("other", name)]
            print(f"{'':26} {'ratio':6} {a['L'] / o['L']:8.2f} {a['H'] / o['H']:8.2f} {a['trace'] / o['trace']:9.2f} "
                  f"{a['lower'] / o['lower']:9.2f} {a['compile'] / o['compile']:10.2f} {a['run'] / o['run']:9.2f}")
    print(f"done; {_load()}")


if __name__ == "__main__":
    main()
