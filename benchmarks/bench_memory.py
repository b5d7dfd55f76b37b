"""Print the memory benchmark table (see eyehand.bench.memory). Usage: python benchmarks/bench_memory.py [--json]"""
from __future__ import annotations

import json
import sys

from eyehand.bench.memory import run, table


def main(argv: list[str]) -> None:
    res = run(json="--json" in argv)
    print(json.dumps(res, indent=2) if "--json" in argv else table(res))


if __name__ == "__main__":
    main(sys.argv[1:])
