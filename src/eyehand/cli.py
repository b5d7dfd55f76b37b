"""The ``eyehand`` command: list, run, view, study, bench. Heavy imports live inside commands."""
from __future__ import annotations

import argparse
import json
import sys


def _cmd_list(args) -> int:
    from .scenarios import builtin_names, load

    for name in builtin_names():
        if name == "bar-crowd":
            print(f"{name:16s} many tables and agents, each reaching for its own glass (--agents N)")
            continue
        data = load(name)
        exp = data.get("expect", {})
        outcome = "; ".join(f"{a}: {e.get('status')}" for a, e in exp.items())
        print(f"{name:16s} expected {outcome}")
    return 0


def _cmd_run(args) -> int:
    from .run import RunError, run_scenario
    from .vision.render import RendererUnavailable

    try:
        summary = run_scenario(args.scenario, out=args.out, renderer=args.renderer, seed=args.seed,
                               agents=args.agents, duration=args.duration, force=args.force,
                               exports=not args.no_exports, echo=None if args.quiet else print)
    except (RunError, ValueError, RendererUnavailable) as exc:
        print(f"eyehand run: error: {exc}", file=sys.stderr)
        return 2
    if args.check:
        bad = summary.get("check_failures", [])
        for b in bad:
            print(f"eyehand run: check failed: {b}", file=sys.stderr)
        return 1 if bad else 0
    return 0


def _cmd_bench(args) -> int:
    import importlib

    mod = importlib.import_module(f"eyehand.bench.{args.what}")
    kwargs = {}
    if args.targets is not None:
        kwargs["n_targets"] = args.targets
    if args.frames is not None:
        kwargs["n_frames"] = args.frames
    if getattr(args, "sizes", None):
        kwargs["sizes"] = tuple(int(x) for x in args.sizes.split(","))
    if args.json:
        # peers print banners from C (pybullet's "build time"): keep stdout for the one JSON object
        import os

        sys.stdout.flush()
        saved = os.dup(1)
        os.dup2(2, 1)
        try:
            result = mod.run(**kwargs)
        finally:
            sys.stdout.flush()
            os.dup2(saved, 1)
            os.close(saved)
        print(json.dumps(result, indent=None, sort_keys=True, default=float))
        return 0
    result = mod.run(**kwargs)
    if hasattr(mod, "print_table"):
        mod.print_table(result)
    elif hasattr(mod, "format_table"):
        print(mod.format_table(result))
    else:
        print(json.dumps(result, indent=2, default=float))
    return 0


def _cmd_view(args) -> int:
    from .viewer import main as viewer_main

    return viewer_main(args)


def _cmd_study(args) -> int:
    from .study import main as study_main

    return study_main(args)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="eyehand", description="Virtual humans that see, remember and reach.")
    sub = p.add_subparsers(dest="command", required=True)

    s = sub.add_parser("list", help="list the built-in scenarios")
    s.set_defaults(func=_cmd_list)

    s = sub.add_parser("run", help="run a scenario headless as fast as it can")
    s.add_argument("scenario", help="built-in name (eyehand list) or a TOML file")
    s.add_argument("--out", help="output folder: summary.json, telemetry CSV, BVH, glTF, plots")
    s.add_argument("--renderer", choices=("builtin", "gl"), default=None)
    s.add_argument("--seed", type=int, default=None)
    s.add_argument("--agents", type=int, default=None, help="agent count for bar-crowd")
    s.add_argument("--duration", type=float, default=None, help="simulated seconds (default: the scenario's)")
    s.add_argument("--force", action="store_true", help="replace an existing output folder (whole)")
    s.add_argument("--no-exports", action="store_true", help="write summary.json only")
    s.add_argument("--check", action="store_true", help="exit 1 unless the scenario's [expect] holds")
    s.add_argument("--quiet", action="store_true")
    s.set_defaults(func=_cmd_run)

    s = sub.add_parser("bench", help="run a benchmark (reach, vision, memory, crowd)")
    s.add_argument("what", choices=("reach", "vision", "memory", "crowd"))
    s.add_argument("--json", action="store_true")
    s.add_argument("--targets", type=int, default=None, help="reach: number of targets")
    s.add_argument("--frames", type=int, default=None, help="vision: frames per backend")
    s.add_argument("--sizes", default=None, help="crowd: comma-separated agent counts (default 10,100,1000)")
    s.set_defaults(func=_cmd_bench)

    s = sub.add_parser("view", help="live browser viewer (viser)")
    s.add_argument("scenario", nargs="?", help="built-in name or TOML file")
    s.add_argument("--port", type=int, default=8080)
    s.add_argument("--host", default="127.0.0.1", help="bind address (default 127.0.0.1: this machine only)")
    s.add_argument("--replay", help="play a recorded run folder (from eyehand run --out)")
    s.add_argument("--renderer", choices=("builtin", "gl"), default=None)
    s.add_argument("--seed", type=int, default=None)
    s.add_argument("--agents", type=int, default=None)
    s.set_defaults(func=_cmd_view)

    s = sub.add_parser("study", help="run many trials and aggregate them")
    s.add_argument("name", help="pointing | crowd")
    s.add_argument("--trials", type=int, default=None)
    s.add_argument("--executor", choices=("local", "ray"), default="local")
    s.add_argument("--address", default=None, help="Ray cluster address (executor ray)")
    s.add_argument("--workers", type=int, default=None)
    s.add_argument("--out", default=None)
    s.add_argument("--force", action="store_true")
    s.set_defaults(func=_cmd_study)
    return p


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    return int(args.func(args) or 0)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
