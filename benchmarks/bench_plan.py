"""Planning benchmark: eyehand's posture-based planner vs OMPL RRT-Connect on table-top problems.

    python benchmarks/bench_plan.py [--problems N] [--seed S] [--json]

The logic lives in ``eyehand.bench.plan`` (the CLI ``eyehand bench plan`` calls it too).
"""

from __future__ import annotations

import argparse
import json


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--problems", type=int, default=500)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", action="store_true", help="print the result as JSON")
    args = ap.parse_args(argv)
    from eyehand.bench.plan import format_table, run

    res = run(n_problems=args.problems, seed=args.seed)
    print(json.dumps(res, indent=2) if args.json else format_table(res))
    return res


if __name__ == "__main__":
    main()
