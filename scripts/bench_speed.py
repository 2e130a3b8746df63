"""Benchmark: every figure of the speed issue (15) in one table, each beside a same-run baseline.

Rows (``--only`` takes these names):

``fig9``
    The Fig. 9 diagram of ``scripts/bench_fig9.py`` (its child process, reused): fresh processes,
    ``import rotjax`` + first call with the persistent cache off (``ROTJAX_CACHE_DIR=off``) and with
    a warm private cache, steady state; baselines: the same child on the baseline tree
    (``--baseline``) and, for the steady state, as many jitted Newton solves one by one; floor:
    the bare JAX program of ``scripts/bench_floors.py`` (cache off and a warm JAX cache).
``chain``
    ``PlanarChain(N)`` Lagrangian -> all frequencies at 200 rates (``rj.campbell(...,
    kind='undeformed', n_modes=None)``), a fresh process each, whole process wall time including
    the interpreter and ``import rotjax``, cache off; baseline: the same problem with SymPy (second
    derivatives of the Lagrangian at q = 0, lambdify, SciPy ``eigh``) in a fresh process; floor:
    the same problem as a bare JAX program importing only ``jax`` (``bench_floors.py``; its
    frequencies are checked against rotjax's), and the import time of each layer of the stack.
``campbell``
    ``rj.campbell(PlanarChain(64), 200 rates)`` steady state against a bare batched Cholesky +
    ``eigh`` of the same matrices, and its compile time in a fresh process
    (``scripts/bench_campbell.py``'s ``bench_campbell``, reused, in a subprocess); floor of the
    compile: the bare chain program's first call less its second.
``linearize``
    First ``rj.linearize(model(n=64), omega=3, kind='exact')`` of every beam model in fresh
    processes, cache off, against the first jitted call of the bare Hessian of its Lagrangian
    (``bench_campbell``'s ``bench_linearize``); floor: a bare jitted optimistix Newton from the
    undeformed shape and the Hessian there, in one program.
``spinup``
    Lowering and compile time of the whole ``rj.simulate`` spin-up solve in fresh processes, this
    tree against the baseline tree (``scripts/bench_spinup.py``'s child, reused).
``step``
    The implicit step of ``InextensibleBeam(n=32)``: field evaluations per step of the structured
    Jacobian against the baseline (forward mode through the autodiff mass matrix) in the same solve
    (``bench_spinup``'s ``section_step``).
``scenes``
    The main job ``rotjax scenes`` (its scenes shared out over one worker process per core, the
    ``--jobs`` default) in a fresh process: cache off, then an empty private cache
    (which it fills) and a second run on that warm cache; baseline: the same command on the suite
    baseline tree (``--suite-baseline``), cache off. Per-scene seconds are printed.
``tests``
    The default test suite (README's ``python -m pytest -n auto``: one worker process per core) the
    same way: cache off, empty cache, warm cache; baseline: the suite baseline tree's own tests and
    library with its own command (``python -m pytest``, one process), cache off.

Fresh processes are run interleaved (one of each configuration per round, ``--runs`` rounds; the
scenes and the tests once each) and minima are reported; ``uptime`` is recorded before and after
every row. The baseline trees are ``git archive`` extracts of the given revisions.

    python scripts/bench_speed.py                      # every row (about 40 min on an idle 2-core machine)
    python scripts/bench_speed.py --quick              # fewer sizes and rounds, no scenes/tests rows
    python scripts/bench_speed.py --only fig9 chain    # some rows
    python scripts/bench_speed.py --only scenes --profile-scenes        # + compile vs compute per scene
    python scripts/bench_speed.py --markdown out.md    # also write the table there
"""

from __future__ import annotations

import argparse
import json
import os
import re
import resource
import shutil
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCRIPTS = ROOT / "scripts"
sys.path.insert(0, str(SCRIPTS))

# the revision before issue 15's work (no persistent cache, the unstructured implicit step, the old
# Campbell kernel): the baseline of the library-call rows
BASELINE = "2487524"
# the suite baseline (scenes and tests): main before the test-suite and scene work of this issue
SUITE_BASELINE = "108fc2e"
ROWS = ("fig9", "chain", "campbell", "linearize", "spinup", "step", "scenes", "tests")


def uptime() -> str:
    try:
        out = subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()
    except OSError:
        return "load %.2f %.2f %.2f" % os.getloadavg()
    return out[out.find("load average"):] if "load average" in out else out


def run(cmd, *, pythonpath, cache="off", cwd=None, timeout=3600, env_extra=None):
    """Run ``cmd`` in a fresh process; returns (wall s, cpu s of the child, stdout, stderr, rc)."""
    env = dict(os.environ, PYTHONPATH=str(pythonpath), ROTJAX_CACHE_DIR=str(cache), MPLBACKEND="Agg")
    env.pop("JAX_COMPILATION_CACHE_DIR", None)
    env.update(env_extra or {})
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t = time.perf_counter()
    try:
        out = subprocess.run(cmd, env=env, cwd=cwd or tempfile.gettempdir(), capture_output=True, text=True,
                             timeout=timeout)
        rc, so, se = out.returncode, out.stdout, out.stderr
    except subprocess.TimeoutExpired as exc:
        rc, so, se = -9, exc.stdout or "", f"timeout after {timeout} s"
        so = so.decode() if isinstance(so, bytes) else so
    wall = time.perf_counter() - t
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu, so, se, rc


def result_line(stdout: str):
    for line in reversed(stdout.splitlines()):
        if line.startswith("RESULT "):
            return json.loads(line[len("RESULT "):])
    raise RuntimeError("no RESULT line in the child's output:\n" + stdout[-2000:])


def call_script(module: str, func: str, *args, pythonpath=ROOT, timeout=3600, namespace=False, **kwargs):
    """``module.func(*args, **kwargs)`` of a sibling bench script, in a fresh process; its printed
    output goes to our stdout, its return value (JSON) comes back. ``namespace``: the one argument
    is a dict passed as an ``argparse.Namespace`` (the scripts' sections take their parsed options)."""
    wrap = "argparse.Namespace(**a[0])" if namespace else "*a"
    code = (f"import argparse, json, sys; sys.path.insert(0, {str(SCRIPTS)!r}); import {module} as m; "
            f"a = json.loads(sys.argv[1]); r = m.{func}({wrap}, **json.loads(sys.argv[2])); "
            "print('RESULT ' + json.dumps(r))")
    wall, cpu, so, se, rc = run([sys.executable, "-c", code, json.dumps(args), json.dumps(kwargs)],
                                pythonpath=pythonpath, timeout=timeout)
    if rc != 0:
        raise RuntimeError(f"{module}.{func} failed (rc {rc}):\n{se[-3000:]}")
    print(textwrap.indent("\n".join(x for x in so.splitlines() if not x.startswith("RESULT ")), "    "), flush=True)
    return result_line(so)


_TREES: dict[str, Path] = {}


def tree(rev: str, what=("rotjax",)) -> Path:
    """A ``git archive`` extract of ``rev`` (cached for the run)."""
    key = rev + ":" + ",".join(what)
    if key not in _TREES:
        tmp = Path(tempfile.mkdtemp(prefix=f"rotjax-{rev}-"))
        archive = subprocess.run(["git", "-C", str(ROOT), "archive", rev, *what], capture_output=True, check=True)
        subprocess.run(["tar", "-x", "-C", str(tmp)], input=archive.stdout, check=True)
        _TREES[key] = tmp
    return _TREES[key]


class Table:
    def __init__(self):
        self.rows = []  # (what, baseline, now, target, verdict)
        self.notes = []

    def add(self, what, baseline, now, target, verdict):
        self.rows.append((what, baseline, now, target, verdict))
        print(f"  => {what}: {now}  [baseline {baseline}; target {target}: {verdict}]", flush=True)

    def note(self, text):
        self.notes.append(text)

    def markdown(self) -> str:
        lines = ["| what | baseline (same run) | now | target | met |", "|---|---|---|---|---|"]
        lines += ["| " + " | ".join(r) + " |" for r in self.rows]
        return "\n".join(lines + [""] + [f"- {n}" for n in self.notes])


def met(ok) -> str:
    return "n/a" if ok is None else ("yes" if ok else "no")


def s(x, digits=2) -> str:
    return "n/a" if x is None else f"{x:.{digits}f} s"


# ------------------------------------------------------------------------------------------------ rows


def row_fig9(args, table):
    import bench_fig9
    import bench_floors

    trees = {"this": ROOT, "baseline": tree(args.baseline)}
    with tempfile.TemporaryDirectory() as tmp:
        caches = {k: os.path.join(tmp, k) for k in trees}
        res = {k: {"off": [], "warm": []} for k in trees}
        failed = {}
        for k, path in trees.items():  # fill the warm caches
            try:
                bench_fig9._child(str(path), caches[k], 1)
            except (subprocess.CalledProcessError, StopIteration) as exc:
                failed[k] = (getattr(exc, "stderr", None) or repr(exc)).strip().splitlines()[-1:]
        if "this" in failed:
            raise RuntimeError(f"the Fig. 9 child failed on this tree: {failed['this']}")
        floor = {"off": [], "warm": []}  # the bare program (scripts/bench_floors.py), same rounds
        floor_cache = os.path.join(tmp, "floor")
        bench_floors.fig9_child(run, result_line, ROOT, floor_cache)
        for _ in range(args.runs):
            for k, path in trees.items():
                if k in failed:
                    continue
                res[k]["off"].append(bench_fig9._child(str(path), "off", args.repeat))
                res[k]["warm"].append(bench_fig9._child(str(path), caches[k], args.repeat))
            floor["off"].append(bench_floors.fig9_child(run, result_line, ROOT)[2]["first"])
            floor["warm"].append(bench_floors.fig9_child(run, result_line, ROOT, floor_cache)[2]["first"])

    def m(k, cache, field, i=0):  # i = 0: wall, 1: CPU time of the process
        rows = res[k][cache]
        return min(r[field][i] for r in rows) if rows else None

    def wc(k, cache, field):
        w, c = m(k, cache, field), m(k, cache, field, 1)
        return "n/a" if w is None else f"{w:.2f} s ({c:.2f} s cpu)"

    for k in failed:
        table.note(f"fig9 on the {k} tree failed: {failed[k]}")
    first, warm, steady, newton = (m("this", c, f) for c, f in (("off", "first"), ("warm", "first"),
                                                                ("off", "steady"), ("off", "baseline")))
    info = res["this"]["off"][0]
    bare = "bare JAX program (optimistix Newton + Hessian + eigenvalues, 41 rates), first call"
    table.add("Fig. 9 diagram, fresh process, cache off",
              f"{args.baseline}: import {wc('baseline', 'off', 'import')} + first {wc('baseline', 'off', 'first')}; "
              f"floor: {bare} {s(min(floor['off']))}",
              f"import {wc('this', 'off', 'import')} + first {wc('this', 'off', 'first')} "
              f"({info['compilations_first']} compilations)", "first call <= 1 s", met(first <= 1.0))
    table.add("Fig. 9 diagram, first call, warm persistent cache",
              f"{args.baseline}: {wc('baseline', 'warm', 'first')}; floor: {bare}, warm JAX cache "
              f"{s(min(floor['warm']))}",
              wc("this", "warm", "first"), "<= 0.3 s", met(warm <= 0.3))
    table.add("Fig. 9 diagram, steady state", f"{info['info']['solves']} jitted Newton solves: {s(newton, 3)}",
              f"{s(steady, 3)} ({steady / newton:.1f}x Newton)", "(issue: 0.09 s)", "n/a")


SYMPY_CHILD = textwrap.dedent(r"""
    import json, sys, time
    t0 = time.perf_counter()
    import numpy as np, scipy.linalg, sympy as sp
    n, N = int(sys.argv[1]), int(sys.argv[2])
    l = m = k = 1.0 / n; g = 1.0  # PlanarChain(n, l=1/n, m=1/n, k=1/n), its default g
    q = sp.symbols(f"q0:{n}"); v = sp.symbols(f"v0:{n}"); w = sp.Symbol("w")
    psi = [sum(q[: i + 1]) for i in range(n)]; dpsi = [sum(v[: i + 1]) for i in range(n)]
    P = [(0, 0)]; V = [(0, 0)]
    for i in range(n):
        P.append((P[-1][0] + l * sp.sin(psi[i]), P[-1][1] - l * sp.cos(psi[i])))
        V.append((V[-1][0] + l * sp.cos(psi[i]) * dpsi[i], V[-1][1] + l * sp.sin(psi[i]) * dpsi[i]))
    L = 0
    for i in range(n):
        (xa, za), (xb, zb), (ua, wa), (ub, wb) = P[i], P[i + 1], V[i], V[i + 1]
        L += m / 6 * (ua**2 + wa**2 + ua * ub + wa * wb + ub**2 + wb**2 + w**2 * (xa**2 + xa * xb + xb**2))
        L -= m * g * (za + zb) / 2 + k * q[i] ** 2 / 2
    at0 = {**{x: 0 for x in q}, **{x: 0 for x in v}}
    Mm = sp.Matrix(n, n, lambda i, j: sp.diff(L, v[i], v[j]).subs(at0))
    Km = sp.Matrix(n, n, lambda i, j: -sp.diff(L, q[i], q[j]).subs(at0))
    fM, fK = sp.lambdify([w], Mm, "numpy"), sp.lambdify([w], Km, "numpy")
    freqs = []
    for om in np.linspace(0.0, 2.0, N):
        lam = scipy.linalg.eigh(np.asarray(fK(om), float), np.asarray(fM(om), float), eigvals_only=True)
        freqs.append(np.sqrt(np.clip(lam, 0.0, None)))  # a real pair (unstable): frequency 0
    print("RESULT " + json.dumps({"total": time.perf_counter() - t0, "freqs": np.sort(np.asarray(freqs), 1).tolist()}))
""")

CHAIN_CHILD = textwrap.dedent(r"""
    import json, sys, time
    t0 = time.perf_counter()
    import jax, jax.numpy as jnp, numpy as np
    import rotjax as rj
    t_import = time.perf_counter() - t0
    n, N = int(sys.argv[1]), int(sys.argv[2])
    chain = rj.models.PlanarChain(n, l=1.0 / n, m=1.0 / n, k=1.0 / n)
    omegas = jnp.linspace(0.0, 2.0, N)
    t = time.perf_counter()
    d = rj.campbell(chain, omegas, n_modes=None, kind="undeformed")
    f = np.asarray(d.frequencies)
    first = time.perf_counter() - t
    t = time.perf_counter(); np.asarray(rj.campbell(chain, omegas, n_modes=None, kind="undeformed").frequencies)
    second = time.perf_counter() - t
    print("RESULT " + json.dumps({"import": t_import, "first": first, "second": second,
                                  "freqs": np.sort(np.abs(f), 1).tolist()}))
""")


def row_chain(args, table):
    import bench_floors
    import numpy as np

    sizes = [4, 64] if args.quick else [4, 16, 64]
    sym_sizes = [4] if args.quick else [4, 8]
    res = {n: [] for n in sizes}
    warm = {n: [] for n in sizes}
    sym = {n: [] for n in sym_sizes}
    floor = {n: {"off": [], "warm": []} for n in sizes}  # the bare JAX program (scripts/bench_floors.py)
    imports = []
    caches = tempfile.TemporaryDirectory()
    for n in sizes:  # fill a private cache per size (the warm runs: a second process, as a user's)
        if run([sys.executable, "-c", CHAIN_CHILD, str(n), "200"], pythonpath=ROOT,
               cache=os.path.join(caches.name, str(n)))[4]:
            raise RuntimeError(f"chain child failed at N = {n}")
        diff = bench_floors.chain_child(run, result_line, n, 200, ROOT, os.path.join(caches.name, f"floor{n}"),
                                        check=True)[2]["agree"]
        if diff > 1e-9:
            raise RuntimeError(f"the bare chain's frequencies differ from rotjax's by {diff:.1e} at N = {n}")
    for _ in range(args.runs):
        for n in sizes:
            for cache, out in (("off", res), (os.path.join(caches.name, str(n)), warm)):
                wall, cpu, so, se, rc = run([sys.executable, "-c", CHAIN_CHILD, str(n), "200"], pythonpath=ROOT,
                                            cache=cache)
                if rc:
                    raise RuntimeError(se[-2000:])
                out[n].append(dict(result_line(so), wall=wall, cpu=cpu))
            for key, jc in (("off", None), ("warm", os.path.join(caches.name, f"floor{n}"))):
                wall, cpu, r = bench_floors.chain_child(run, result_line, n, 200, ROOT, jc)
                floor[n][key].append(dict(r, wall=wall, cpu=cpu))
        imports.append(bench_floors.imports_child(run, result_line, ROOT)[2])
        for n in sym_sizes:
            if sym[n]:  # one SymPy run: the baseline is 10-100 times slower, its spread does not matter
                continue
            wall, cpu, so, se, rc = run([sys.executable, "-c", SYMPY_CHILD, str(n), "200"], pythonpath=ROOT)
            if rc:
                raise RuntimeError(se[-2000:])
            sym[n].append(dict(result_line(so), wall=wall, cpu=cpu))
    agree = {}
    for n in sym_sizes:
        if n in res:
            a, b = np.asarray(res[n][0]["freqs"]), np.asarray(sym[n][0]["freqs"])
            agree[n] = float(np.max(np.abs(a - b)) / np.max(np.abs(b)))
    base = ", ".join(f"N = {n}: {s(min(r['wall'] for r in sym[n]), 1)} ({min(r['cpu'] for r in sym[n]):.1f} s cpu)"
                     for n in sym_sizes)
    def parts(rs):
        return (f"{s(min(r['wall'] for r in rs))} whole process ({min(r['cpu'] for r in rs):.2f} s cpu; import "
                f"{s(min(r['import'] for r in rs))}, first call {s(min(r['first'] for r in rs))}, second "
                f"{s(min(r['second'] for r in rs), 3)})")

    for n in sizes:
        for label, rs, key in (("cache off", res[n], "off"), ("warm persistent cache", warm[n], "warm")):
            wall = min(r["wall"] for r in rs)
            table.add(f"PlanarChain({n}) Lagrangian -> all frequencies at 200 rates, fresh process, {label}",
                      f"SymPy {base}; floor: bare JAX program, `import jax` only, {label}: {parts(floor[n][key])}",
                      parts(rs), "<= 2.5 s including import", met(wall <= 2.5))
    caches.cleanup()
    table.note("imports of a fresh process, each layer after the ones before it (min of the rounds): " + ", ".join(
        f"{k} {min(r[k] for r in imports):.2f} s" for k in imports[0])
        + " (scipy.linalg: what JAX imports when it first initialises LAPACK)")
    if agree:
        table.note("chain: largest difference of the frequencies rotjax vs SymPy, relative to the largest: "
                   + ", ".join(f"N = {n}: {e:.1e}" for n, e in agree.items()))


def row_campbell(args, table):
    import bench_floors

    r = call_script("bench_campbell", "bench_campbell", 64, 200, 3 if args.quick else 7)
    bare = [bench_floors.chain_child(run, result_line, 64, 200, ROOT)[2] for _ in range(args.runs)]
    bare_compile = min(b["first"] - b["second"] for b in bare)
    wall = r["wall"]
    keys = list(wall)
    base = wall[keys[0]]
    for kind in ("undeformed", "exact"):
        k = f"rj.campbell(kind='{kind}')"
        first = r["first"][kind]
        compile_s = first["first"] - first["steady"]
        table.add(f"rj.campbell(PlanarChain(64), 200 rates, kind='{kind}') steady",
                  f"bare vmap Cholesky + eigh: {s(base, 4)}", f"{s(wall[k], 4)} = {wall[k] / base:.1f}x bare",
                  "<= 1.5x", met(wall[k] / base <= 1.5))
        table.add(f"rj.campbell(PlanarChain(64), kind='{kind}') compile, fresh process",
                  f"floor: bare JAX program (Hessian at every rate + Cholesky + eigvalsh, "
                  f"scripts/bench_floors.py), first - second call: {s(bare_compile)}",
                  f"{s(compile_s)} (first {s(first['first'])}, import {s(first['import'])})", "<= 1.5 s",
                  met(compile_s <= 1.5))
    table.note("campbell pieces (steady, wall min / bare): " + "; ".join(
        f"{k.strip()}: {v / base:.2f}x" for k, v in wall.items()) + f"; frequencies vs bare eigh {r['agree']:.1e}")


def row_linearize(args, table):
    models = ["ExactBeam", "InextensibleBeam", "LongitudinalRod"] if args.quick else None
    rows = call_script("bench_campbell", "bench_linearize", 64, 3.0, models)
    worst, worst_name, bare_worst, newton = 0.0, None, 0.0, {}
    for name, r in rows.items():
        if "error" in r:
            table.note(f"linearize {name}: {r['error']}")
            continue
        if r["rotjax"]["first"] > worst:
            worst, worst_name = r["rotjax"]["first"], name
        bare_worst = max(bare_worst, r["bare"]["first"])
        newton[name] = r["newton"]["first"]
    each = ", ".join(f"{k} {v['rotjax']['first']:.1f}" for k, v in rows.items() if "error" not in v)
    if worst_name is None:
        raise RuntimeError("no model could be measured")
    table.add("rj.linearize(beam(n=64), kind='exact') first call, fresh process, every model",
              f"bare jitted Hessian of L, first call: up to {s(bare_worst)}; floor: bare jitted optimistix "
              f"Newton + Hessian, first call: " + ", ".join(f"{k} {v:.1f}" for k, v in newton.items()) + " s",
              f"up to {s(worst)} ({worst_name}); {each} s", "<= 2 s", met(worst <= 2.0))


def row_spinup(args, table):
    import bench_spinup

    cases = [("ExactBeam", 2)] if args.quick else [("ExactBeam", 2), ("InextensibleBeam", 8),
                                                   ("EulerBernoulliBeam", 2), ("NoShearBeam", 2)]
    base_tree = tree(args.baseline)
    for name, n in cases:
        eb = name == "EulerBernoulliBeam"
        spec = dict(model=name, n=n, t1=11.0 if eb else 30.0, nts=45 if eb else 121, tol=1e-6,
                    max_steps=3000 if eb else None)
        res = {"this": [], "baseline": []}
        for _ in range(args.runs):
            for key, path in (("baseline", base_tree), ("this", ROOT)):
                env_cache = os.environ.get("ROTJAX_CACHE_DIR")
                os.environ["ROTJAX_CACHE_DIR"] = "off"  # bench_spinup.child passes our environment
                try:
                    res[key].append(bench_spinup.child(spec, path))
                except RuntimeError as exc:
                    table.note(f"spin-up {name}({n}) on {key}: {str(exc).strip().splitlines()[-1][:150]}")
                finally:
                    if env_cache is None:
                        os.environ.pop("ROTJAX_CACHE_DIR")
                    else:
                        os.environ["ROTJAX_CACHE_DIR"] = env_cache
        mins = {k: ({f: min(r[f] for r in v) for f in v[0]} if v else None) for k, v in res.items()}
        t, b = mins["this"], mins["baseline"]
        if t is None:
            table.add(f"spin-up solve {name}(n={n})", "-", "FAILED (see the notes)", "compile <= 3 s", "n/a")
            continue
        bt = "n/a" if b is None else f"lower {s(b['lower_s'])} + compile {s(b['compile_s'])}"
        table.add(f"spin-up solve {name}(n={n}), fresh process, cache off", f"{args.baseline}: {bt}",
                  f"lower {s(t['lower_s'])} + compile {s(t['compile_s'])} (run {s(t['run_s'], 3)})",
                  "compile <= 3 s", met(t["compile_s"] <= 3.0))


def row_step(args, table):
    ns = argparse.Namespace(t1=30.0, tol=1e-6, repeat=2 if args.quick else 3, quick=True)
    r = call_script("bench_spinup", "section_step", ns.__dict__, namespace=True)
    for case, v in r.items():
        b, st = v["baseline"], v["structured"]
        table.add(f"implicit step {case}, field evaluations per step",
                  f"forward mode through the mass matrix: {b['fields_per_step']:.0f} ({1e3 * b['run'] / b['steps']:.1f} ms/step)",
                  f"{st['fields_per_step']:.0f} ({1e3 * st['run'] / st['steps']:.1f} ms/step), "
                  f"{b['fields_per_step'] / st['fields_per_step']:.1f}x fewer; tip error {st['tip_err']:.1e} m "
                  f"(baseline {b['tip_err']:.1e} m)",
                  ">= 3x fewer", met(b["fields_per_step"] / st["fields_per_step"] >= 3.0))


SCENE_PROFILE = textwrap.dedent(r"""
    import json, os, sys, tempfile, time
    from collections import Counter
    import matplotlib
    matplotlib.use("Agg")
    import jax
    from jax import monitoring
    import rotjax
    from rotjax.scenes import SCENES
    acc = Counter()
    def listen(event, duration, **kw):
        for key, name in (("jaxpr_trace", "trace"), ("jaxpr_to_mlir", "lower"), ("backend_compile", "compile")):
            if key in event:
                acc[name] += duration
                acc["n_" + name] += 1
    monitoring.register_event_duration_secs_listener(listen)
    out = {}
    names = sys.argv[1:] or list(SCENES)
    with tempfile.TemporaryDirectory() as d:
        for name in names:
            acc.clear()
            c, w = time.process_time(), time.perf_counter()
            from pathlib import Path
            SCENES[name](Path(d))
            out[name] = dict(wall=time.perf_counter() - w, cpu=time.process_time() - c, **acc)
            print(name, json.dumps(out[name]), file=sys.stderr, flush=True)
    print("RESULT " + json.dumps(out))
""")


def scene_profile(names=(), pythonpath=ROOT, cache="off"):
    """Per scene in one fresh process: wall, CPU, and the seconds JAX spent tracing, lowering and
    compiling (its monitoring events), so compile and compute are told apart."""
    wall, cpu, so, se, rc = run([sys.executable, "-c", SCENE_PROFILE, *names], pythonpath=pythonpath, cache=cache)
    if rc:
        raise RuntimeError(se[-2000:])
    return result_line(so)


SCENE_RE = re.compile(r"scene \d+/\d+ (\S+) \.\.\.\s*\n\[rotjax\]\s+(?:FAILED: .*\n\[rotjax\]\s+)?done in ([\d.]+) s")
# since --jobs: one line per finished scene, "[rotjax]   NAME done in S s (k/N, total T s)"
SCENE_DONE_RE = re.compile(r"\[rotjax\]\s+(\S+) done in ([\d.]+) s \(")
CLI = "import sys; from rotjax._cli import main; sys.exit(main(sys.argv[1:]))"


def _suite(args, table, label, cmd_for, target_s, parse=None, subset=False):
    """cache off / empty cache / warm cache on this tree, cache off on the suite baseline tree."""
    base = tree(args.suite_baseline, ("rotjax", "tests", "pyproject.toml", "scripts", "notebooks"))
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        cache = os.path.join(tmp, "cache")
        configs = [("off", ROOT, "off"), ("empty", ROOT, cache), ("warm", ROOT, cache)]
        if not args.no_suite_baseline:
            configs.insert(1, ("baseline", base, "off"))
        for key, path, c in configs:
            print(f"  {label} [{key}] ... ({uptime()})", flush=True)
            with tempfile.TemporaryDirectory() as outdir:
                wall, cpu, so, se, rc = run(cmd_for(path, outdir), pythonpath=path, cache=c, cwd=path)
            lines = so.strip().splitlines() or [""]
            tail = next((x for x in reversed(lines) if re.search(r"passed|failed|error|wrote", x)), lines[-1])
            out[key] = dict(wall=wall, cpu=cpu, rc=rc, tail=tail, parsed=parse(so) if parse else None)
            print(f"    {wall:.1f} s wall, {cpu:.1f} s cpu, rc {rc}: {out[key]['tail'][:160]}", flush=True)
            if rc not in (0,) and key != "baseline":
                table.note(f"{label} [{key}] exited {rc}: {(se or so).strip().splitlines()[-1:]}")
    verdict = (lambda ok: "n/a (a part)") if subset else met  # a part of the job: its target does not apply
    b = out.get("baseline")
    btext = "not run" if b is None else f"{args.suite_baseline}: {s(b['wall'], 0)} (rc {b['rc']})"
    table.add(f"{label}, cache off", btext, f"{s(out['off']['wall'], 0)} ({out['off']['cpu']:.0f} s cpu)",
              f"<= {target_s} s", verdict(out["off"]["wall"] <= target_s and out["off"]["rc"] == 0))
    table.add(f"{label}, empty cache, then warm cache", "-",
              f"{s(out['empty']['wall'], 0)} ({out['empty']['cpu']:.0f} s cpu), then {s(out['warm']['wall'], 0)} "
              f"({out['warm']['cpu']:.0f} s cpu)", f"<= {target_s} s",
              verdict(out["warm"]["wall"] <= target_s and out["warm"]["rc"] == 0))
    return out


def row_scenes(args, table):
    def parse(so):
        found = {m.group(1): float(m.group(2)) for m in SCENE_RE.finditer(so)}
        found.update({m.group(1): float(m.group(2)) for m in SCENE_DONE_RE.finditer(so)})
        return found

    only = ["--only", *args.scenes] if args.scenes else []
    label = "main job `rotjax scenes`" + (f" --only {' '.join(args.scenes)}" if args.scenes else "")
    out = _suite(args, table, label, lambda path, outdir: [sys.executable, "-c", CLI, "scenes", "--out", outdir, *only],
                 90, parse, subset=bool(args.scenes))
    names = list(out["off"]["parsed"] or {})
    lines = [f"{'scene':36}" + "".join(f"{k:>10}" for k in out)]
    for n in names:
        lines.append(f"{n:36}" + "".join(f"{(out[k]['parsed'] or {}).get(n, float('nan')):10.1f}" for k in out))
    print("  per scene, seconds:\n" + textwrap.indent("\n".join(lines), "    "), flush=True)
    table.note("scenes per scene (s, " + "/".join(out) + "): " + "; ".join(
        f"{n} " + "/".join(f"{(out[k]['parsed'] or {}).get(n, float('nan')):.0f}" for k in out) for n in names))
    if args.profile_scenes:  # where the cold run's time goes: compile against compute, per scene
        prof = scene_profile(args.scenes or ())
        print(f"  cold, one process: {'scene':34}{'wall':>8}{'cpu':>8}{'trace':>8}{'lower':>8}{'compile':>8}{'n':>6}")
        for k, v in prof.items():
            print(f"  {'':18}{k:34}{v['wall']:8.1f}{v['cpu']:8.1f}{v.get('trace', 0):8.1f}{v.get('lower', 0):8.1f}"
                  f"{v.get('compile', 0):8.1f}{v.get('n_compile', 0):6d}", flush=True)
        tot = {f: sum(v.get(f, 0) for v in prof.values()) for f in ("wall", "trace", "lower", "compile")}
        table.note(f"scenes, cold, one process: {tot['wall']:.0f} s, of which JAX traced {tot['trace']:.0f} s, lowered "
                   f"{tot['lower']:.0f} s, compiled {tot['compile']:.0f} s "
                   f"({sum(v.get('n_compile', 0) for v in prof.values())} compilations)")


def row_tests(args, table):
    label = "default test suite `python -m pytest -n auto" + (f" {' '.join(args.tests)}`" if args.tests else "`")

    def cmd(path, outdir):  # README's command of each tree: this one runs one pytest process per core
        parallel = ["-n", "auto"] if path == ROOT else []
        return [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", *parallel, *args.tests]

    _suite(args, table, label, cmd, 300, subset=bool(args.tests))


# ------------------------------------------------------------------------------------------------ main


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--only", nargs="+", choices=ROWS, help="run only these rows")
    p.add_argument("--quick", action="store_true",
                   help="fewer sizes, models and rounds; without --only, skips the scenes and tests rows")
    p.add_argument("--runs", type=int, default=None, help="rounds of fresh processes (default 3, quick 1)")
    p.add_argument("--repeat", type=int, default=5, help="calls per steady-state figure")
    p.add_argument("--baseline", default=BASELINE, help="git revision of the library-call rows' baseline tree")
    p.add_argument("--suite-baseline", default=SUITE_BASELINE, help="git revision of the scenes/tests baseline")
    p.add_argument("--no-suite-baseline", action="store_true", help="skip the baseline runs of scenes and tests")
    p.add_argument("--scenes", nargs="+", default=None, metavar="SCENE",
                   help="scenes row: only these scenes (rotjax scenes --only ...)")
    p.add_argument("--tests", nargs="+", default=[], metavar="ARG", help="tests row: pytest arguments (files, -k ...)")
    p.add_argument("--profile-scenes", action="store_true",
                   help="scenes row: also one cold process timing trace/lower/compile per scene")
    p.add_argument("--markdown", default=None, help="also write the table (markdown) to this file")
    args = p.parse_args(argv)
    # children run in a private directory: `python -c` puts its working directory first on sys.path,
    # and a stray module in the shared temporary directory (a string.py, say) would shadow the stdlib
    private = tempfile.mkdtemp(prefix="bench-speed-")
    tempfile.tempdir = os.environ["TMPDIR"] = private
    if args.runs is None:
        args.runs = 1 if args.quick else 3
    rows = args.only or [r for r in ROWS if not (args.quick and r in ("scenes", "tests"))]
    table = Table()
    t_all = time.perf_counter()
    import jax

    head = (f"rotjax bench_speed on {os.cpu_count()} cores, jax {jax.__version__}, this tree {ROOT} "
            f"({_rev()}), baseline {args.baseline}, suite baseline {args.suite_baseline}; runs {args.runs}")
    print(head, flush=True)
    table.note(head)
    for name in rows:
        t0, load0 = time.perf_counter(), uptime()
        print(f"\n[{name}] {load0}", flush=True)
        try:
            globals()[f"row_{name}"](args, table)
        except Exception as exc:  # one broken row must not lose the others
            table.add(name, "-", f"FAILED: {type(exc).__name__}: {str(exc).strip().splitlines()[-1][:200]}", "-", "n/a")
        load1 = uptime()
        table.note(f"{name}: {time.perf_counter() - t0:.0f} s; before: {load0}; after: {load1}")
    for path in _TREES.values():
        shutil.rmtree(path, ignore_errors=True)
    shutil.rmtree(private, ignore_errors=True)
    text = table.markdown() + f"\n- whole run: {time.perf_counter() - t_all:.0f} s"
    print("\n" + text)
    if args.markdown:
        Path(args.markdown).write_text(text + "\n")


def _rev() -> str:
    r = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"], capture_output=True, text=True)
    dirty = subprocess.run(["git", "-C", str(ROOT), "status", "--porcelain", "rotjax", "tests"], capture_output=True,
                           text=True).stdout.strip()
    return r.stdout.strip() + ("+dirty" if dirty else "")


if __name__ == "__main__":
    main()
