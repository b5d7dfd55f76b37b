"""Crowd benchmark: bar-crowd at 10, 100, 300, 1000, 3000 agents (``eyehand bench crowd`` runs the same)."""

from __future__ import annotations

import argparse
import json


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="10,100,300,1000,3000")
    ap.add_argument("--seconds", type=float, default=None)
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--threads", type=int, default=None, help="render threads (default: the world's, 2 on 2 cores)")
    ap.add_argument(
        "--long",
        type=float,
        default=None,
        metavar="MINUTES",
        help="instead: a long run of 100 agents, RSS at the start and the end",
    )
    args = ap.parse_args(argv)
    from eyehand.bench.crowd import long_run, print_table, run

    if args.long is not None:
        from pathlib import Path

        from eyehand.outputs.atomic import atomic_write_text

        res = long_run(100, args.long)
        print(json.dumps({k: v for k, v in res.items() if k != "rss_samples"}, indent=1))
        # run_all.py puts the latest long run into docs/benchmarks.md
        atomic_write_text(
            Path(__file__).resolve().parent.parent / "docs" / "benchmarks-long.json", json.dumps(res, indent=1)
        )
        return res

    res = run(sizes=tuple(int(s) for s in args.sizes.split(",")), seconds=args.seconds, threads=args.threads)
    print(json.dumps(res, indent=2)) if args.json else print_table(res)
    return res


if __name__ == "__main__":
    main()
