"""Benchmark: the whole Fig. 9 bifurcation diagram (universal-joint pendulum, Ix > Iy, damped;
all three branches, both pitchforks located and switched at) by ``rj.continuation``.

Reports, in one run:

* the first call (compile + run) and the steady state (median of repeated calls), separately;
* a call with other parameter values (same model type and size: must not recompile);
* the baseline: the same number of plain Newton solves (``rj.equilibrium``, jit-compiled,
  steady state) at the points of the diagram, so the ratio says what continuation, detection,
  location, branch switching and the spectrum of every point cost over bare solves;
* the symmetric case Ix = Iy (degenerate point with the family probe).

    python scripts/bench_fig9.py [--repeat 5]
"""

from __future__ import annotations

import argparse
import statistics
import time

import jax
import jax.numpy as jnp
import numpy as np

import rotjax as rj


def _median(fn, repeat):
    """Median and best of ``repeat`` timings (the machine may be shared: best-of-N is the
    less noisy figure, the median the typical one)."""
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), min(times)


def main(repeat: int):
    pend = rj.models.UniversalJointPendulum(Ix=1.0, Iy=0.8, Iz=0.05, d1=0.02, d2=0.02)
    other = rj.models.UniversalJointPendulum(Ix=1.1, Iy=0.7, Iz=0.04, d1=0.03, d2=0.01)
    run = lambda m: rj.continuation(m, jnp.zeros(2), omega=(0.0, 2.0))
    t0 = time.perf_counter()
    d = run(pend)
    first = time.perf_counter() - t0
    first = (first, first)
    steady = _median(lambda: run(pend), repeat)
    t0 = time.perf_counter()
    d2 = run(other)
    other_t = time.perf_counter() - t0
    other_t = (other_t, other_t)

    # baseline: the same number of Newton solves, from the diagram's points (perturbed guesses)
    arr = d.arrays()
    solves = d.stats["solves"]
    idx = np.resize(np.arange(arr["q"].shape[0]), solves)
    qs, ws = jnp.asarray(arr["q"][idx] + 1e-3), jnp.asarray(arr["omega"][idx])
    newton = jax.jit(lambda w, q: rj.equilibrium(pend, omega=w, guess=q, throw=False).q)
    jax.block_until_ready(newton(ws[0], qs[0]))

    def baseline():
        for w, q in zip(ws, qs):
            jax.block_until_ready(newton(w, q))

    base = _median(baseline, repeat)
    batched = jax.jit(jax.vmap(lambda w, q: rj.equilibrium(pend, omega=w, guess=q, throw=False).q))
    jax.block_until_ready(batched(ws, qs))
    base_vmap = _median(lambda: jax.block_until_ready(batched(ws, qs)), repeat)

    sym = rj.models.UniversalJointPendulum(Ix=1.0, Iy=1.0, Iz=0.05, d1=0.02, d2=0.02)
    t0 = time.perf_counter()
    ds = run(sym)
    sym_first = time.perf_counter() - t0
    sym_first = (sym_first, sym_first)
    sym_steady = _median(lambda: run(sym), repeat)

    npts = sum(len(b) for b in d.branches)
    bps = sorted(p.omega**2 for p in d.special_points)
    err = max(abs(a - b) / b for a, b in zip(bps, [1 / 0.95, 1 / 0.75]))
    rows = [
        ("Fig. 9 Ix > Iy, first call (compile + run)", first),
        ("Fig. 9 Ix > Iy, steady state", steady),
        ("Fig. 9, other parameters (no recompile)", other_t),
        (f"baseline: {solves} jitted Newton solves, one by one", base),
        (f"baseline: {solves} Newton solves, one vmapped call", base_vmap),
        ("Fig. 9 Ix = Iy (degenerate + family probe), first call", sym_first),
        ("Fig. 9 Ix = Iy, steady state", sym_steady),
    ]
    print(f"jax {jax.__version__}, backend {jax.default_backend()}, devices {jax.device_count()}")
    print(f"diagram: {len(d.branches)} branches, {npts} points, {len(d.special_points)} special points, "
          f"{solves} corrector solves; branch points omega^2 {bps} (max rel. error {err:.1e}); "
          f"other parameters: {len(d2.branches)} branches; Ix = Iy: {[p.kind for p in ds.special_points]}")
    print(f"{'case':58s} {'median s':>10s} {'best s':>10s}")
    for name, (med, best) in rows:
        print(f"{name:58s} {med:10.4f} {best:10.4f}")
    print(f"{'ratio steady diagram / one-by-one Newton baseline (best)':58s} {steady[1] / base[1]:10.1f}")
    print(f"{'ratio first call / steady diagram (best)':58s} {first[1] / steady[1]:10.1f}")


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeat", type=int, default=5)
    main(p.parse_args().repeat)
