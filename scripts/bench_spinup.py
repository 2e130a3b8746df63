"""Benchmark: the spin-up maneuver -- the implicit step, compile times, a diverging run, threads.

The spin-up (length 10 m, EI 1.4e4, rhoA 1.2, EA 2.8e7, GA 1e7, rhoI 6e-4, Os = 6 rad/s,
Ts = 15 s) of the beam models, default solver (Kvaerno5 + PI controller). Sections:

``step``
    The implicit step, in one process. Two vector fields in the same ``diffrax.diffeqsolve``
    (same solver, controller, tolerances, save times): the *baseline* differentiates the
    accelerations of ``rotjax._core._mechanics.acceleration`` by forward mode through the
    autodiff mass matrix and its Cholesky factorisation (what rotjax did before); the
    *structured* field (``rotjax._simulation._field``, what ``rj.simulate`` uses) differentiates
    by the implicit-function rule (one forward pass through the Euler--Lagrange residual per
    direction, solves with the primal's Cholesky factor). Per model: steps, steady-state run
    time (minimum of interleaved repeats), the cost per step in *field evaluations* (run /
    (steps * one jitted field call), the measure of the issue), the Jacobian alone (lineax's
    path: ``jax.linearize`` + ``vmap`` over the identity) in field evaluations, the compile time
    of each solve, and the accuracy: the tip deflection of each against a converged reference
    (structured field, tolerance 1e-10) and against each other.
``compile``
    Lowering and compile time of the whole ``rj.simulate`` spin-up solve, each in a fresh
    process, this tree against a baseline revision of the repository (``--baseline``, default
    the commit before the structured field), interleaved, minima over ``--repeat``.
``issue``
    The call of the simulation issue, ``rj.simulate(EulerBernoulliBeam(n=4), linspace(0, 20,
    2001), ...)`` with every default, in a fresh process: wall time (import, call) and message.
``threads``
    The spin-up of ``ExactBeam(n=2)`` in fresh processes with ``NPROC=1`` against the default
    thread pool (compile and run), interleaved.
``solvers`` (only when asked for)
    Solvers on the stiff exact beam and on the non-stiff Example 2.1: steps, run time and the
    error against a reference (Kvaerno5 at 1e-7 for the beam, Dopri8 at 1e-12 for Example 2.1);
    the measured basis of the default solver of ``rj.simulate``.

    python scripts/bench_spinup.py                       # every section
    python scripts/bench_spinup.py --section step        # one section
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BEAM = dict(length=10.0, EI=1.4e4, rhoA=1.2)
EA, GA, RHOI = 2.8e7, 1.0e7, 6.0e-4
BASELINE = "2487524"  # the last commit before the structured Jacobian and the divergence guard


def make(M, name, n):
    if name == "ExactBeam":
        return M.ExactBeam(n=n, EA=EA, GA=GA, rhoI=RHOI, **BEAM)
    if name == "NoShearBeam":
        return M.NoShearBeam(n=n, EA=EA, rhoI=RHOI, **BEAM)
    if name == "InextensibleBeam":
        return M.InextensibleBeam(n=n, rhoI=RHOI, **BEAM)
    if name == "EulerBernoulliBeam":
        return M.EulerBernoulliBeam(n=n, EA=EA, rhoI=RHOI, **BEAM)
    raise ValueError(name)


def load():
    out = subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()
    return out[out.find("load average"):] if "load average" in out else out


# --------------------------------------------------------------------------------------------
# step: baseline vs structured field inside the same diffeqsolve


def section_step(args):
    import diffrax
    import equinox as eqx
    import jax
    import jax.numpy as jnp
    import numpy as np

    import rotjax as rj
    from rotjax._core import _mechanics as mech
    from rotjax._simulation._field import Field

    class BaselineField(Field):
        """Field.rhs with the accelerations of _mechanics.acceleration (plain autodiff)."""

        def __call__(self, t, y, model):
            return _baseline(self, t, y, model)

    @eqx.filter_jit
    def _baseline(field, t, y, model):
        n = field.n
        w, wdot = field.rotation_rate(t, y)
        a = mech.acceleration(model, y[:n], y[n : 2 * n], w, omega_dot=wdot)
        return jnp.concatenate([y[n : 2 * n], a, jnp.reshape(w, (1,))]).astype(y.dtype)

    om = rj.SpinUp(6.0, 15.0)
    ts = jnp.linspace(0.0, args.t1, int(4 * args.t1) + 1)

    def solver_fn(field, tol):
        def solve(model, y0):
            sol = diffrax.diffeqsolve(
                diffrax.ODETerm(field), diffrax.Kvaerno5(), ts[0], ts[-1], None, y0, args=model,
                saveat=diffrax.SaveAt(ts=ts), max_steps=200_000, throw=False,
                stepsize_controller=diffrax.PIDController(rtol=tol, atol=tol, pcoeff=0.3, icoeff=0.3),
            )
            return sol.ys, sol.stats["num_steps"]
        return jax.jit(solve)

    def best(fn, *a, repeat):
        times = []
        for _ in range(repeat):
            t = time.perf_counter()
            jax.block_until_ready(fn(*a))
            times.append(time.perf_counter() - t)
        return min(times)

    cases = [("InextensibleBeam", 8), ("InextensibleBeam", 16), ("InextensibleBeam", 32), ("ExactBeam", 4),
             ("NoShearBeam", 2)]
    if args.quick:
        cases = [("InextensibleBeam", 32)]
    print(f"[step] spin-up t in [0, {args.t1}] s, Kvaerno5 + PI, rtol = atol = {args.tol}; {load()}")
    hdr = (f"{'model':<20}{'n':>3}{'dofs':>5} {'field':<11}{'compile s':>10}{'steps':>7}{'run s':>8}{'ms/step':>9}"
           f"{'field us':>9}{'fields/step':>12}{'jac fields':>11}{'tip err':>10}")
    print(hdr + "\n" + "-" * len(hdr))
    summary = {}
    for name, n in cases:
        beam = make(rj.models, name, n)
        q0 = beam.undeformed()
        y0 = jnp.concatenate([q0, jnp.zeros_like(q0), jnp.zeros(1)])
        fields = {"baseline": BaselineField(om, n=beam.n_dof, planar=True, rotation="prescribed"),
                  "structured": Field(om, n=beam.n_dof, planar=True, rotation="prescribed")}
        res = {}
        for key, field in fields.items():
            f = solver_fn(field, args.tol)
            t = time.perf_counter()
            compiled = f.lower(beam, y0).compile()
            res[key] = dict(compile=time.perf_counter() - t, fn=compiled)
            ys, steps = compiled(beam, y0)
            res[key].update(ys=np.asarray(ys), steps=int(steps))
            # one jitted field call; the Jacobian as lineax forms it (linearize + vmap over I)
            y = jnp.asarray(ys[len(ts) // 2])
            call = jax.jit(lambda y_, m, fl=field: fl(jnp.asarray(8.0), y_, m))
            eye = jnp.eye(y.shape[0])
            jac = jax.jit(lambda y_, m, fl=field: jax.vmap(jax.linearize(lambda z: fl(jnp.asarray(8.0), z, m), y_)[1])(eye))
            res[key].update(call=call, jac=jac, y=y)
        for key in res:  # warm up
            jax.block_until_ready(res[key]["call"](res[key]["y"], beam))
            jax.block_until_ready(res[key]["jac"](res[key]["y"], beam))
        for key in res:
            res[key].update(run=1e9, field=1e9, jt=1e9)
        for _ in range(args.repeat):  # interleaved, minima
            for key, r in res.items():
                r["run"] = min(r["run"], best(r["fn"], beam, y0, repeat=1))
                t = time.perf_counter()
                for _ in range(200):
                    out = r["call"](r["y"], beam)
                jax.block_until_ready(out)
                r["field"] = min(r["field"], (time.perf_counter() - t) / 200)
                r["jt"] = min(r["jt"], best(r["jac"], r["y"], beam, repeat=5))
        # converged reference: structured field at tolerance 1e-10 (the beams with axial strain: 1e-7,
        # the tightest their error estimate allows, see rj.simulate)
        ref_tol = 1e-10 if beam.simulation_tolerances is None else 1e-7
        ref_ys, _ = solver_fn(fields["structured"], ref_tol)(beam, y0)
        tip = lambda ys_: np.asarray(jax.vmap(beam.tip)(jnp.asarray(ys_)[:, : beam.n_dof]))[:, 1]
        tip_ref = tip(ref_ys)
        field_us = res["structured"]["field"]  # the same primal in both: one unit for both rows
        for key, r in res.items():
            per_step = r["run"] / r["steps"]
            err = float(np.max(np.abs(tip(r["ys"]) - tip_ref)))
            print(f"{name:<20}{n:>3}{beam.n_dof:>5} {key:<11}{r['compile']:>10.2f}{r['steps']:>7}{r['run']:>8.3f}"
                  f"{1e3 * per_step:>9.2f}{1e6 * field_us:>9.1f}{per_step / field_us:>12.1f}"
                  f"{r['jt'] / field_us:>11.1f}{err:>10.2e}", flush=True)
        b, s = res["baseline"], res["structured"]
        diff = float(np.max(np.abs(tip(b["ys"]) - tip(s["ys"]))))
        print(f"{'':<28} per step baseline/structured = {(b['run'] / b['steps']) / (s['run'] / s['steps']):.1f}x, "
              f"Jacobian {b['jt'] / s['jt']:.1f}x, compile {b['compile'] / s['compile']:.2f}x; "
              f"max |tip baseline - tip structured| = {diff:.1e} m", flush=True)
        summary[f"{name}({n})"] = {
            key: dict(compile=r["compile"], steps=r["steps"], run=r["run"], field=r["field"], jac=r["jt"],
                      fields_per_step=r["run"] / r["steps"] / field_us, jac_fields=r["jt"] / field_us,
                      tip_err=float(np.max(np.abs(tip(r["ys"]) - tip_ref))))
            for key, r in res.items()}
        summary[f"{name}({n})"]["tip_diff"] = diff
    return summary


# --------------------------------------------------------------------------------------------
# compile / issue / threads: fresh processes


_CHILD = r"""
import json, sys, time
t0 = time.perf_counter()
import jax, jax.numpy as jnp
import rotjax as rj
t_import = time.perf_counter() - t0
spec = json.loads(sys.argv[1])
sys.path.insert(0, spec["scripts"])
from bench_spinup import make
beam = make(rj.models, spec["model"], spec["n"])
q0 = beam.undeformed()
ts = jnp.linspace(0.0, spec["t1"], spec["nts"])
kw = dict(omega=rj.SpinUp(6.0, 15.0), rtol=spec["tol"], atol=spec["tol"])
if spec.get("issue"):
    t = time.perf_counter()
    try:
        sol = rj.simulate(beam, ts, q0, jnp.zeros_like(q0), omega=rj.SpinUp(6.0, 15.0))
        message = sol.message
    except Exception as exc:
        message = f"{type(exc).__name__}: {exc}"
    print(json.dumps(dict(import_s=t_import, call_s=time.perf_counter() - t, message=message)))
    raise SystemExit
if spec.get("max_steps"):
    kw["max_steps"] = spec["max_steps"]
try:  # the XLA options rj.simulate's own top-level program is compiled with (rotjax/_core/_compile.py)
    from rotjax._core._compile import compiler_options
    options = compiler_options()
except ImportError:  # a tree before them
    options = None
f = jax.jit(lambda m: rj.simulate(m, ts, q0, jnp.zeros_like(q0), throw=False, **kw).q, compiler_options=options)
t = time.perf_counter(); low = f.lower(beam); t_lower = time.perf_counter() - t
t = time.perf_counter(); c = low.compile(); t_compile = time.perf_counter() - t
jax.block_until_ready(c(beam))
runs = []
for _ in range(3):
    t = time.perf_counter(); jax.block_until_ready(c(beam)); runs.append(time.perf_counter() - t)
print(json.dumps(dict(import_s=t_import, lower_s=t_lower, compile_s=t_compile, run_s=min(runs),
                      hlo_kb=len(low.as_text()) / 1e3)))
"""


def child(spec, pythonpath, env_extra=None):
    env = dict(os.environ, PYTHONPATH=str(pythonpath))
    env.update(env_extra or {})
    spec = dict(spec, scripts=str(ROOT / "scripts"))
    out = subprocess.run([sys.executable, "-c", _CHILD, json.dumps(spec)], capture_output=True, text=True, env=env,
                         cwd=tempfile.gettempdir())
    if out.returncode != 0:
        raise RuntimeError(out.stderr[-2000:])
    return json.loads(out.stdout.strip().splitlines()[-1])


def baseline_tree(rev):
    tmp = Path(tempfile.mkdtemp(prefix="rotjax-baseline-"))
    archive = subprocess.run(["git", "-C", str(ROOT), "archive", rev, "rotjax"], capture_output=True, check=True)
    subprocess.run(["tar", "-x", "-C", str(tmp)], input=archive.stdout, check=True)
    return tmp


def section_compile(args):
    base = baseline_tree(args.baseline)
    cases = [("ExactBeam", 2), ("InextensibleBeam", 8), ("EulerBernoulliBeam", 2), ("NoShearBeam", 2)]
    if args.quick:
        cases = cases[:1]
    print(f"[compile] rj.simulate spin-up, t in [0, {args.t1}] s, rtol = atol = {args.tol}, fresh processes, "
          f"minima of {args.repeat}; this tree vs {args.baseline}; {load()}")
    hdr = f"{'model':<20}{'n':>3} {'tree':<10}{'lower s':>9}{'compile s':>11}{'run s':>8}{'HLO kB':>8}"
    print(hdr + "\n" + "-" * len(hdr))
    for name, n in cases:
        eb = name == "EulerBernoulliBeam"
        # the Euler-Bernoulli beam diverges: the baseline (no guard) is run to t = 11 s only
        spec = dict(model=name, n=n, t1=11.0 if eb else args.t1, nts=45 if eb else int(4 * args.t1) + 1, tol=args.tol,
                    max_steps=3000 if eb else None)
        res = {"this": [], "baseline": []}
        for _ in range(args.repeat):
            for key, path in (("baseline", base), ("this", ROOT)):
                res[key].append(child(spec, path))
        for key in ("baseline", "this"):
            m = {k: min(r[k] for r in res[key]) for k in res[key][0]}
            print(f"{name:<20}{n:>3} {key:<10}{m['lower_s']:>9.2f}{m['compile_s']:>11.2f}{m['run_s']:>8.3f}"
                  f"{m['hlo_kb']:>8.0f}", flush=True)


def section_issue(args):
    print(f"[issue] rj.simulate(EulerBernoulliBeam(n=4), linspace(0, 20, 2001), ..., SpinUp(6, 15)), every default, "
          f"fresh process; {load()}")
    r = child(dict(model="EulerBernoulliBeam", n=4, t1=20.0, nts=2001, tol=None, issue=True), ROOT)
    print(f"import {r['import_s']:.1f} s, call {r['call_s']:.1f} s\n{r['message']}", flush=True)


def section_threads(args):
    spec = dict(model="ExactBeam", n=2, t1=args.t1, nts=int(4 * args.t1) + 1, tol=args.tol)
    print(f"[threads] ExactBeam(n=2) spin-up, fresh processes, NPROC=1 vs default pool, interleaved; {load()}")
    res = {"default": [], "NPROC=1": []}
    for _ in range(args.repeat):
        res["default"].append(child(spec, ROOT))
        res["NPROC=1"].append(child(spec, ROOT, {"NPROC": "1"}))
    for key, rows in res.items():
        m = {k: min(r[k] for r in rows) for k in rows[0]}
        print(f"{key:<10} lower {m['lower_s']:.2f} s  compile {m['compile_s']:.2f} s  run {m['run_s']:.3f} s", flush=True)


def section_solvers(args):
    import diffrax
    import jax
    import jax.numpy as jnp
    import numpy as np

    import rotjax as rj

    def timed(fn, *a):
        out = []
        for _ in range(args.repeat):
            t = time.perf_counter()
            jax.block_until_ready(fn(*a))
            out.append(time.perf_counter() - t)
        return min(out)

    def run(model, ts, solver, tol, y0, **kw):
        def solve(m):
            s = rj.simulate(m, ts, *y0, solver=solver, rtol=tol, atol=tol, throw=False, max_steps=1_000_000, **kw)
            return s.q, s.omega, s.stats["num_steps"]

        f = jax.jit(solve)
        t = time.perf_counter()
        c = f.lower(model).compile()
        t_c = time.perf_counter() - t
        q, w, steps = c(model)
        return t_c, timed(c, model), int(steps), q, w

    print(f"[solvers] error = max |tip y - reference| (beam) or |omega - reference| (Example 2.1); {load()}")
    print(f"{'problem':<24}{'solver':<12}{'tol':>8}{'compile s':>11}{'run s':>9}{'steps':>9}{'error':>11}")
    beam = make(rj.models, "ExactBeam", 4)
    ts = jnp.linspace(0.0, 20.0, 81)
    q0 = beam.undeformed()
    spin = dict(omega=rj.SpinUp(6.0, 15.0))
    tip = lambda q: np.asarray(jax.vmap(beam.tip)(q))[:, 1]
    tip_ref = tip(run(beam, ts, None, 1e-7, y0=(q0, jnp.zeros_like(q0)), **spin)[3])
    for solver in (diffrax.Kvaerno5(), diffrax.Kvaerno3(), diffrax.Tsit5()):
        for tol in (1e-4, 1e-6):
            t_c, t_r, steps, q, _ = run(beam, ts, solver, tol, y0=(q0, jnp.zeros_like(q0)), **spin)
            err = float(np.max(np.abs(tip(q) - tip_ref)))
            print(f"{'ExactBeam(4) spin-up':<24}{type(solver).__name__:<12}{tol:>8.0e}{t_c:>11.2f}{t_r:>9.3f}"
                  f"{steps:>9}{err:>11.2e}", flush=True)
    body = rj.models.RigidBodySpringMass(I1=4.0, I2=2.0, I3=1.5, k=0.8, x0=1.0, c=0.2)
    ts_b = jnp.linspace(0.0, 200.0, 201)
    free = dict(rotation="free", omega0=jnp.array([1.0, 0.3, 0.2]))
    y0 = (jnp.array([1.0]), jnp.array([0.0]))
    w_ref = run(body, ts_b, diffrax.Dopri8(), 1e-12, y0=y0, **free)[4]
    for solver in (diffrax.Kvaerno5(), diffrax.Kvaerno3(), diffrax.Tsit5()):
        for tol in (1e-5, 1e-8):
            t_c, t_r, steps, _, w = run(body, ts_b, solver, tol, y0=y0, **free)
            print(f"{'Example 2.1 (t<=200)':<24}{type(solver).__name__:<12}{tol:>8.0e}{t_c:>11.2f}{t_r:>9.3f}"
                  f"{steps:>9}{float(jnp.max(jnp.abs(w - w_ref))):>11.2e}", flush=True)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--section", choices=["step", "compile", "issue", "threads", "solvers"], action="append")
    parser.add_argument("--quick", action="store_true", help="one case per section")
    parser.add_argument("--t1", type=float, default=30.0, help="end time of the spin-up run [s]")
    parser.add_argument("--tol", type=float, default=1e-6, help="rtol = atol")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--baseline", default=BASELINE, help="git revision of the baseline tree (compile section)")
    args = parser.parse_args(argv)
    for section in args.section or ["step", "compile", "issue", "threads"]:
        {"step": section_step, "compile": section_compile, "issue": section_issue, "threads": section_threads,
         "solvers": section_solvers}[section](args)
        print()


if __name__ == "__main__":
    main()
