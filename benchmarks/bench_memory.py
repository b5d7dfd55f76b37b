"""Print the memory benchmark table (see eyehand.bench.memory). Usage: python benchmarks/bench_memory.py [--json]"""
from __future__ import annotations

import json
import sys

from eyehand.bench.memory import print_table, run


def main(argv: list[str]) -> None:
    res = run(json="--json" in argv)
    if "--json" in argv:
        print(json.dumps(res, indent=2))
    else:
        print_table(res)


if __name__ == "__main__":
    main(sys.argv[1:])
