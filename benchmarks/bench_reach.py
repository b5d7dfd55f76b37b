"""Reach benchmark: visual model + correction to 1 mm; eyehand CCD, accurate, DLS vs IKPy and PyBullet.

    python benchmarks/bench_reach.py [--targets N] [--seed S] [--json]

The logic lives in ``eyehand.bench.reach`` (the CLI ``eyehand bench reach`` calls it too).
"""
from __future__ import annotations

import argparse
import json


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--targets", type=int, default=1000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", action="store_true", help="print the result as JSON")
    args = ap.parse_args(argv)
    from eyehand.bench.reach import format_table, run

    res = run(n_targets=args.targets, seed=args.seed)
    print(json.dumps(res, indent=2) if args.json else format_table(res))
    return res


if __name__ == "__main__":
    main()
