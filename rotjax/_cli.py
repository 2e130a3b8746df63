"""Command line of rotjax.

``rotjax scenes`` (the default command) runs the paper's scenes with built-in defaults and writes
their figures and a summary; ``rotjax sweep MODULE:FUNCTION --axis NAME=START:STOP:NUM ...
--store PATH`` runs a parameter sweep into a zarr store, resumable by running the same line again.
"""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import json
import os
import pathlib
import sys
import threading
import time

COMMANDS = ("scenes", "sweep")
HEARTBEAT_SECONDS = 15.0


class _Heartbeat:
    """Prints a line every ``every`` seconds while a long step runs (so a log never goes quiet)."""

    def __init__(self, label: str, every: float | None = None):
        self.label, self.every = label, HEARTBEAT_SECONDS if every is None else every
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self):
        t0 = time.perf_counter()
        while not self._stop.wait(self.every):
            print(f"[rotjax]   ... {self.label}: {time.perf_counter() - t0:.0f} s", flush=True)

    def __enter__(self):
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join()


def _output_folder(out: str) -> pathlib.Path | str:
    """The resolved output folder, created; or an error message naming ``--out`` and why."""
    path = pathlib.Path(out).expanduser()
    if path.exists() and not path.is_dir():
        return f"--out {out!r} is a file, not a folder: pass a folder (it is created if missing)"
    try:
        path.mkdir(parents=True, exist_ok=True)
    except (OSError, ValueError) as exc:
        reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
        return f"--out {out!r} cannot be created ({reason}): pass a folder you can write to"
    probe = path / ".rotjax-write-test"
    try:
        probe.write_text("")
        probe.unlink()
    except OSError as exc:
        return f"--out {out!r} is not writable ({exc.strerror}): pass a folder you can write to"
    return path.resolve()


ONE_THREAD_XLA = "--xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1"


def default_jobs() -> int:
    """Worker processes for ``rotjax scenes``: the cores this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not Linux
        return max(1, os.cpu_count() or 1)


def _one_scene(name: str, out) -> dict:
    """Run one scene; its summary, or the error it raised, with its wall time."""
    from .scenes import SCENES

    t0 = time.perf_counter()
    try:
        result = SCENES[name](out)
    except Exception as exc:  # report and go on with the other scenes
        result = {"error": f"{type(exc).__name__}: {exc}"}
    result["seconds"] = round(time.perf_counter() - t0, 2)
    return result


def _worker_init():
    import matplotlib

    matplotlib.use("Agg")


def _scenes_in_order(names, jobs, out):
    """One scene after another in this process (its compiled programs shared between scenes)."""
    for i, name in enumerate(names, 1):
        print(f"[rotjax] scene {i}/{len(names)} {name} ...", flush=True)
        with _Heartbeat(f"scene {name} still running"):
            result = _one_scene(name, out)
        yield name, result


def _scenes_in_parallel(names, jobs, out):
    """The scenes shared out over ``jobs`` worker processes, each with XLA's thread pool of one
    thread (two processes' pools would compete for the same cores), longest first (the seconds of
    an earlier summary in ``out``, else :data:`rotjax.scenes.TYPICAL_SECONDS`)."""
    import concurrent.futures as cf
    import multiprocessing

    from .scenes import TYPICAL_SECONDS

    cost = dict(TYPICAL_SECONDS)
    try:
        before = json.loads((out / "summary.json").read_text())
        cost.update({n: float(before[n]["seconds"]) for n in names
                     if isinstance(before.get(n), dict) and isinstance(before[n].get("seconds"), (int, float))})
    except (OSError, ValueError, TypeError, KeyError):
        pass
    order = sorted(names, key=lambda n: -cost.get(n, 0.0))
    previous = os.environ.get("XLA_FLAGS")
    os.environ["XLA_FLAGS"] = f"{previous or ''} {ONE_THREAD_XLA}".strip()  # the workers inherit it
    try:
        pool = cf.ProcessPoolExecutor(max_workers=jobs, mp_context=multiprocessing.get_context("spawn"),
                                      initializer=_worker_init)
        with pool, _Heartbeat(f"{len(names)} scenes on {jobs} processes"):
            futures = {pool.submit(_one_scene, name, out): name for name in order}
            print(f"[rotjax] {len(names)} scenes on {jobs} worker processes ...", flush=True)
            for future in cf.as_completed(futures):
                name = futures[future]
                try:
                    result = future.result()
                except Exception as exc:  # the worker process died (BrokenProcessPool, ...)
                    result = {"error": f"{type(exc).__name__}: {exc}", "seconds": None}
                yield name, result
    finally:
        if previous is None:
            os.environ.pop("XLA_FLAGS", None)
        else:
            os.environ["XLA_FLAGS"] = previous


def _run_scenes(args) -> int:
    import matplotlib

    matplotlib.use("Agg")
    from .scenes import SCENES

    names = args.only or list(SCENES)
    unknown = [n for n in names if n not in SCENES]
    if unknown:
        print(f"rotjax scenes: unknown scene(s): {', '.join(unknown)}; available: {', '.join(SCENES)}", file=sys.stderr)
        return 2
    jobs = default_jobs() if args.jobs is None else args.jobs
    if jobs < 1:
        print(f"rotjax scenes: --jobs must be a positive integer, got {jobs}", file=sys.stderr)
        return 2
    out = _output_folder(args.out)
    if isinstance(out, str):
        print(f"rotjax scenes: {out}", file=sys.stderr)
        return 2
    jobs = min(jobs, len(names))
    results, failed = {}, []
    t_all = time.perf_counter()
    run = _scenes_in_order if jobs == 1 else _scenes_in_parallel
    for done, (name, result) in enumerate(run(names, jobs, out), 1):
        if "error" in result:
            failed.append(name)
            print(f"[rotjax]   {name} FAILED: {result['error']}", flush=True)
        seconds = result.get("seconds")
        took = f"{seconds:.1f} s" if seconds is not None else "?"
        print(f"[rotjax]   {name} done in {took} ({done}/{len(names)}, total {time.perf_counter() - t_all:.0f} s)",
              flush=True)
        results[name] = result
    summary = {name: results[name] for name in names}  # the scenes' own order, however they ran
    (out / "summary.json").write_text(json.dumps(summary, indent=2, default=float))
    lines = ["# rotjax scenes\n"]
    for name, result in summary.items():
        lines.append(f"## {name}\n")
        for key, value in result.items():
            lines.append(f"- {key}: {value}")
        lines.append("")
    (out / "summary.md").write_text("\n".join(lines))
    print(f"[rotjax] wrote {len(names)} scene(s) to {out} (summary.md, summary.json, *.png) in "
          f"{time.perf_counter() - t_all:.0f} s on {jobs} process(es)")
    return 1 if failed else 0


# --- rotjax sweep ------------------------------------------------------------------------------


def parse_axis(text: str):
    """``NAME=START:STOP:NUM`` (``numpy.linspace``) or ``NAME=V1,V2,...`` -> ``(name, values)``."""
    import numpy as np

    name, sep, spec = text.partition("=")
    name = name.strip()
    if not sep or not name or not spec:
        raise ValueError(f"--axis {text!r}: expected NAME=START:STOP:NUM or NAME=V1,V2,...")
    try:
        if ":" in spec:
            parts = spec.split(":")
            if len(parts) != 3:
                raise ValueError
            start, stop, num = float(parts[0]), float(parts[1]), int(parts[2])
            if num < 1:
                raise ValueError
            return name, np.linspace(start, stop, num)
        return name, np.array([float(v) for v in spec.split(",")])
    except ValueError:
        raise ValueError(f"--axis {text!r}: expected NAME=START:STOP:NUM (NUM a positive integer) or "
                         "NAME=V1,V2,... (numbers)") from None


def load_function(target: str):
    """``MODULE:FUNCTION`` (an importable module, or a path to a ``.py`` file) -> the function."""
    module_name, sep, attr = target.rpartition(":")
    if not sep or not module_name or not attr:
        raise ValueError(f"{target!r}: expected MODULE:FUNCTION (e.g. mysweeps:peak, or path/to/file.py:peak)")
    if module_name.endswith(".py") or "/" in module_name:
        path = pathlib.Path(module_name)
        if not path.is_file():
            raise ValueError(f"{target!r}: no such file {module_name!r}")
        spec = importlib.util.spec_from_file_location(path.stem, path)
        module = importlib.util.module_from_spec(spec)
        sys.modules[path.stem] = module
        spec.loader.exec_module(module)
    else:
        if "" not in sys.path and str(pathlib.Path.cwd()) not in sys.path:
            sys.path.insert(0, str(pathlib.Path.cwd()))
        try:
            module = importlib.import_module(module_name)
        except ModuleNotFoundError as exc:
            raise ValueError(f"{target!r}: cannot import module {module_name!r} ({exc})") from None
    fn = module
    for part in attr.split("."):
        if not hasattr(fn, part):
            raise ValueError(f"{target!r}: module {module_name!r} has no function {attr!r}")
        fn = getattr(fn, part)
    if not callable(fn):
        raise ValueError(f"{target!r}: {attr!r} is not a function")
    return fn


def _run_sweep(args) -> int:
    try:
        axes = dict(parse_axis(a) for a in args.axis)
        if len(axes) != len(args.axis):
            raise ValueError("--axis: each axis name may be given once")
        fn = load_function(args.target)
    except ValueError as exc:
        print(f"rotjax sweep: {exc}", file=sys.stderr)
        return 2
    import numpy as np

    import rotjax as rj

    client = None
    if args.scheduler:
        from distributed import Client

        try:
            client = Client(args.scheduler, timeout="30s")
        except OSError as exc:
            print(f"rotjax sweep: --scheduler {args.scheduler!r}: cannot connect ({exc})", file=sys.stderr)
            return 2
    try:
        t0 = time.perf_counter()
        ds = rj.sweep(fn, axes, chunk_size=args.chunk_size, store=args.store, resume=not args.restart,
                      progress=not args.no_progress, client=client)
    except ValueError as exc:
        print(f"rotjax sweep: {exc}", file=sys.stderr)
        return 2
    finally:
        if client is not None:
            client.close()
    codes = np.asarray(ds["result"].values)
    meanings = ds["result"].attrs["flag_meanings"].split()
    values = list(ds["result"].attrs["flag_values"])
    counts = {meanings[values.index(int(c))]: int(n) for c, n in zip(*np.unique(codes, return_counts=True))}
    print(f"[rotjax] sweep {ds.attrs['function']} over {' x '.join(f'{k}[{len(v)}]' for k, v in axes.items())}: "
          f"{codes.size} points, outcomes {counts}, {time.perf_counter() - t0:.1f} s; "
          f"store {args.store} (xarray.open_zarr reads it; run the same line again to resume)")
    return 0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="rotjax", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command")
    p = sub.add_parser("scenes", help="run the paper's scenes and write figures and a summary (default)")
    p.add_argument("--out", default="rotjax-output", help="output folder (default: ./rotjax-output)")
    p.add_argument("--only", nargs="+", metavar="SCENE", help="run only these scenes (at least one name)")
    p.add_argument("--list", action="store_true", help="list the scenes and exit")
    p.add_argument("--jobs", type=int, default=None, metavar="N",
                   help="worker processes (default: the cores available; 1 runs every scene in this process)")
    s = sub.add_parser("sweep", help="run a parameter sweep into a zarr store (resumable: run the same line again)")
    s.add_argument("target", metavar="MODULE:FUNCTION",
                   help="the function of one point (keyword arguments named like the axes), returning a dict of arrays")
    s.add_argument("--axis", action="append", required=True, metavar="NAME=START:STOP:NUM",
                   help="an axis of the grid: NAME=START:STOP:NUM (linspace) or NAME=V1,V2,...; repeat per axis")
    s.add_argument("--store", required=True, metavar="PATH", help="the zarr store (created, or resumed if it exists)")
    s.add_argument("--scheduler", metavar="ADDRESS", help="a dask scheduler address (e.g. tcp://host:8786)")
    s.add_argument("--chunk-size", type=int, default=None, metavar="N", help="points per compiled chunk")
    s.add_argument("--no-progress", action="store_true", help="no progress bar")
    s.add_argument("--restart", action="store_true", help="delete the store's results and start over")
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or (argv[0] not in COMMANDS and argv[0] not in ("-h", "--help")):
        argv = ["scenes", *argv]  # `rotjax --out DIR` is `rotjax scenes --out DIR`
    args = parser.parse_args(argv)
    if args.command == "sweep":
        return _run_sweep(args)
    if args.list:
        from .scenes import SCENES

        print("\n".join(SCENES))
        return 0
    return _run_scenes(args)


if __name__ == "__main__":
    sys.exit(main())
