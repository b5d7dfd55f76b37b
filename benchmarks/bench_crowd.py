"""Crowd benchmark: bar-crowd at 10, 100, 1000 agents (``eyehand bench crowd`` runs the same)."""
from __future__ import annotations

import argparse
import json


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="10,100,1000")
    ap.add_argument("--seconds", type=float, default=None)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    from eyehand.bench.crowd import print_table, run

    res = run(sizes=tuple(int(s) for s in args.sizes.split(",")), seconds=args.seconds)
    print(json.dumps(res, indent=2)) if args.json else print_table(res)
    return res


if __name__ == "__main__":
    main()
