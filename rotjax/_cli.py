"""Command-line entry point: ``rotjax scenes`` runs the paper's scenes with built-in defaults."""

from __future__ import annotations

import argparse
import json
import pathlib
import sys
import time


def _run_scenes(args) -> int:
    import matplotlib

    matplotlib.use("Agg")
    from .scenes import SCENES

    names = args.only or list(SCENES)
    unknown = [n for n in names if n not in SCENES]
    if unknown:
        print(f"unknown scene(s): {', '.join(unknown)}; available: {', '.join(SCENES)}", file=sys.stderr)
        return 2
    out = pathlib.Path(args.out).resolve()
    out.mkdir(parents=True, exist_ok=True)
    summary = {}
    failed = []
    for name in names:
        t0 = time.perf_counter()
        print(f"[rotjax] scene {name} ...", flush=True)
        try:
            result = SCENES[name](out)
        except Exception as exc:  # report and go on with the other scenes
            failed.append(name)
            result = {"error": f"{type(exc).__name__}: {exc}"}
            print(f"[rotjax]   FAILED: {result['error']}", flush=True)
        result["seconds"] = round(time.perf_counter() - t0, 2)
        summary[name] = result
    (out / "summary.json").write_text(json.dumps(summary, indent=2, default=float))
    lines = [f"# rotjax scenes\n"]
    for name, result in summary.items():
        lines.append(f"## {name}\n")
        for key, value in result.items():
            lines.append(f"- {key}: {value}")
        lines.append("")
    (out / "summary.md").write_text("\n".join(lines))
    print(f"[rotjax] wrote {len(names)} scene(s) to {out} (summary.md, summary.json, *.png)")
    return 1 if failed else 0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="rotjax", description=__doc__)
    sub = parser.add_subparsers(dest="command")
    p = sub.add_parser("scenes", help="run the paper's scenes and write figures and a summary")
    p.add_argument("--out", default="rotjax-output", help="output folder (default: ./rotjax-output)")
    p.add_argument("--only", nargs="*", help="run only these scenes")
    p.add_argument("--list", action="store_true", help="list the scenes and exit")
    args = parser.parse_args(argv)
    if args.command is None:
        args = parser.parse_args(["scenes", *(argv or [])])
    if args.command == "scenes" and args.list:
        from .scenes import SCENES

        print("\n".join(SCENES))
        return 0
    return _run_scenes(args)


if __name__ == "__main__":
    sys.exit(main())
