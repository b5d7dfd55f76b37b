"""The ``eyehand`` command: list, run, view, study, bench. Heavy imports live inside commands."""

from __future__ import annotations

import argparse
import json
import sys

from .validate import printable


def _console(stderr: bool = False):
    # rich drops colours and spinners by itself when the stream is not a terminal (piped, captured)
    from rich.console import Console

    return Console(stderr=stderr, highlight=False, soft_wrap=True, markup=False, emoji=False)


def _cmd_list(args) -> int:
    from .scenarios import builtin_names, load

    for name in builtin_names():
        data = load(name, agents=1) if name == "bar-crowd" else load(name)
        print(f"{name:16s} {data.get('description', '')}".rstrip())
    return 0


def _styled(line: str):
    from rich.text import Text

    text = Text(line)
    text.highlight_words(["PASS"], style="bold green")
    text.highlight_words(["FAIL"], style="bold red")
    return text


def _check_agents_option(command: str, args) -> str | None:
    from .scenarios.loader import GENERATED

    if args.agents is not None and args.scenario not in GENERATED:
        return (
            f"eyehand {command}: error: --agents does not apply to scenario {args.scenario!r} "
            f"(its agents are in its file); --agents is for {', '.join(GENERATED)}"
        )
    return None


def _cmd_run(args) -> int:
    from .run import RunError, run_scenario
    from .vision.render import RendererUnavailable

    bad = _check_agents_option("run", args)
    if bad:
        print(bad, file=sys.stderr)
        return 2
    echo = status = None
    if not args.quiet:
        console = _console()
        echo = lambda line: console.print(_styled(line))
        status = console.status if console.is_terminal else None
    try:
        summary = run_scenario(
            args.scenario,
            out=args.out,
            renderer=args.renderer,
            seed=args.seed,
            agents=args.agents,
            duration=args.duration,
            force=args.force,
            exports=not args.no_exports,
            echo=echo,
            status=status,
        )
    except (RunError, ValueError, RendererUnavailable) as exc:
        print(printable(f"eyehand run: error: {exc}"), file=sys.stderr)
        return 2
    if args.check:
        bad = summary.get("check_failures", [])
        for b in bad:
            print(printable(f"eyehand run: check failed: {b}"), file=sys.stderr)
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
        kwargs["sizes"] = args.sizes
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
    bad = _check_agents_option("view", args) if args.scenario is not None else None
    if bad:
        print(bad, file=sys.stderr)
        return 2
    from .viewer import main as viewer_main

    return viewer_main(args)


def _cmd_study(args) -> int:
    from .study import main as study_main

    return study_main(args)


def _positive_int(text: str, maximum: int | None = None) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    if maximum is not None and n > maximum:
        raise argparse.ArgumentTypeError(f"expected a positive integer at most {maximum}, got {text!r}")
    return n


def _agent_count(text: str) -> int:
    from .scenarios.loader import MAX_AGENTS

    return _positive_int(text, MAX_AGENTS)


def _scenario_options(s: argparse.ArgumentParser) -> None:
    """--renderer, --seed and --agents, the same for every command that builds a scenario's world."""
    s.add_argument(
        "--renderer",
        choices=("builtin", "gl"),
        default=None,
        help="vision backend (default: $EYEHAND_RENDERER, else builtin)",
    )
    s.add_argument(
        "--seed",
        type=int,
        default=None,
        metavar="N",
        help="seed of every random draw (default: the scenario's [world] seed, else 0)",
    )
    s.add_argument(
        "--agents",
        type=_agent_count,
        default=None,
        metavar="N",
        help="number of agents, bar-crowd only (default 20, at most 10000); an error for other scenarios",
    )


def _sizes(text: str) -> tuple[int, ...]:
    """``--sizes 10,100``: positive integers, at most the crowd's MAX_AGENTS."""
    from .scenarios.loader import MAX_AGENTS

    parts = text.split(",")
    try:
        return tuple(_positive_int(x.strip(), MAX_AGENTS) for x in parts)
    except argparse.ArgumentTypeError:
        raise argparse.ArgumentTypeError(
            f"expected comma-separated positive integers at most {MAX_AGENTS} such as 10,100, got {text!r}"
        ) from None


def _trial_timeout(text: str) -> float:
    import math

    try:
        v = float(text)
    except ValueError:
        v = math.nan
    if not (math.isfinite(v) and v > 0):
        raise argparse.ArgumentTypeError(f"expected a positive number of seconds, got {text!r}")
    return v


def build_parser() -> argparse.ArgumentParser:
    from ._version import __version__

    def sub_parser(name, **kw):
        return sub.add_parser(name, formatter_class=argparse.RawDescriptionHelpFormatter, **kw)

    p = argparse.ArgumentParser(
        prog="eyehand",
        description="Virtual humans that see, remember and reach.",
        epilog="Run 'eyehand COMMAND -h' for a command's options.",
    )
    p.add_argument("--version", action="version", version=f"eyehand {__version__}")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    s = sub_parser(
        "list",
        help="list the built-in scenarios, one line each",
        description="The built-in scenarios and what each one shows.",
    )
    s.set_defaults(func=_cmd_list)

    s = sub_parser(
        "run",
        help="run a scenario headless as fast as it can",
        description="Run a scenario headless; print a header, the timeline, one result per reach "
        "request and the files written.",
    )
    s.add_argument("scenario", help="built-in name (see 'eyehand list') or a TOML file")
    s.add_argument(
        "--out",
        metavar="DIR",
        help="output folder for summary.json, telemetry CSV, BVH, glTF and plots; missing parent "
        "folders are created (default: none, nothing is written)",
    )
    _scenario_options(s)
    s.add_argument(
        "--duration",
        type=float,
        default=None,
        metavar="S",
        help="simulated time in seconds (default: the scenario's [world] duration, else 10 s)",
    )
    s.add_argument(
        "--force",
        action="store_true",
        help="replace an existing --out folder of an earlier eyehand run, whole (default: refuse; "
        "a folder without the .eyehand-run marker is never replaced)",
    )
    s.add_argument(
        "--no-exports",
        action="store_true",
        help="write summary.json only, no telemetry, BVH, glTF or plots (default: write all)",
    )
    s.add_argument(
        "--check",
        action="store_true",
        help="exit 1 unless the scenario's [expect] holds (default: exit 0 whatever the outcome)",
    )
    s.add_argument("--quiet", action="store_true", help="print nothing but errors (default: print the report)")
    s.set_defaults(func=_cmd_run)

    s = sub_parser(
        "bench",
        help="run a benchmark (reach, vision, memory, crowd, plan)",
        description="One benchmark; 'python benchmarks/run_all.py' runs them all.",
    )
    s.add_argument("what", choices=("reach", "vision", "memory", "crowd", "plan"), help="which benchmark")
    s.add_argument("--json", action="store_true", help="print one JSON object instead of a table (default: table)")
    s.add_argument(
        "--targets",
        type=_positive_int,
        default=None,
        metavar="N",
        help="reach only: number of seeded targets (default 1000)",
    )
    s.add_argument(
        "--frames",
        type=_positive_int,
        default=None,
        metavar="N",
        help="vision only: frames timed per backend (default 200)",
    )
    s.add_argument(
        "--sizes",
        type=_sizes,
        default=None,
        metavar="N,N,...",
        help="crowd and memory: comma-separated sizes, agents or objects (default 10,100,1000)",
    )
    s.set_defaults(func=_cmd_bench)

    s = sub_parser(
        "view",
        help="live browser viewer (viser), or the replay of a run",
        description="Serve the live viewer of a scenario, or replay a folder written by 'eyehand run --out DIR'.",
    )
    s.add_argument("scenario", nargs="?", help="built-in name or TOML file (omit with --replay)")
    s.add_argument("--port", type=int, default=8080, metavar="PORT", help="TCP port to serve on (default 8080)")
    s.add_argument(
        "--host", default="127.0.0.1", metavar="HOST", help="bind address (default 127.0.0.1: this machine only)"
    )
    s.add_argument(
        "--replay",
        metavar="DIR",
        help="play a recorded run folder, from 'eyehand run --out DIR' (default: none, run the scenario live)",
    )
    _scenario_options(s)
    s.add_argument(
        "--no-token",
        action="store_true",
        help="serve without the secret token in the printed URL (default: a token is required)",
    )
    s.add_argument(
        "--allow-origin",
        action="append",
        default=None,
        metavar="ORIGIN",
        help="also accept browser pages from ORIGIN (http://host:port), repeatable "
        "(default: only the viewer's own address)",
    )
    s.add_argument(
        "--max-clients",
        type=_positive_int,
        default=64,
        metavar="N",
        help="WebSocket clients served at once; the next one is refused (default 64)",
    )
    s.set_defaults(func=_cmd_view)

    s = sub_parser(
        "study",
        help="run many trials and aggregate them",
        description="Many seeded trials of a study, in local processes or on a Ray cluster; a "
        "table, plots and a report.",
    )
    s.add_argument("name", help="pointing | crowd")
    s.add_argument(
        "--trials",
        type=_positive_int,
        default=None,
        metavar="N",
        help="trials (seeds) per condition, not in total (default: pointing 50, crowd 4)",
    )
    s.add_argument(
        "--executor",
        choices=("local", "ray"),
        default="local",
        help="local: a process pool on this machine; ray: a Ray cluster (default local)",
    )
    s.add_argument(
        "--address",
        default=None,
        metavar="ADDR",
        help="Ray cluster address host:port, executor ray only (default: start a local Ray)",
    )
    s.add_argument(
        "--workers",
        type=_positive_int,
        default=None,
        metavar="N",
        help="worker processes, or CPUs of a local Ray (default: the number of CPU cores)",
    )
    s.add_argument(
        "--out",
        default=None,
        metavar="DIR",
        help="output folder for the table, plots and report (default: none, nothing is written)",
    )
    s.add_argument(
        "--force",
        action="store_true",
        help="replace an existing --out folder of an earlier study or run, whole (default: refuse)",
    )
    s.add_argument(
        "--trial-timeout",
        type=_trial_timeout,
        default=None,
        metavar="S",
        help="seconds one trial attempt may take before it is stopped, failed and retried once (default 300)",
    )
    s.set_defaults(func=_cmd_study)
    return p


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    if args.command not in ("run", "study"):
        return int(args.func(args) or 0)
    from .util.signals import Interrupted, handling_signals, pending

    # SIGINT, SIGTERM, SIGHUP: the command cleans up (temporary folder, lock, workers), exits 128 + signum
    with handling_signals():
        try:
            return int(args.func(args) or 0)
        except Interrupted as exc:
            print(f"eyehand {args.command}: {exc}; nothing was written to --out", file=sys.stderr)
            return exc.exit_code
        except KeyboardInterrupt:
            print(f"eyehand {args.command}: interrupted; nothing was written to --out", file=sys.stderr)
            return 130
        except Exception:
            signum = pending()
            if signum is None:
                raise
            # the signal's exception was swallowed by a library and came back as another error
            stop = Interrupted(signum)
            print(f"eyehand {args.command}: {stop}; nothing was written to --out", file=sys.stderr)
            return stop.exit_code


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
