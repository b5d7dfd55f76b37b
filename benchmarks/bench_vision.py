"""Vision benchmark: render + scan per agent frame, builtin vs gl vs PyBullet vs MuJoCo.

    python benchmarks/bench_vision.py [--frames N] [--json]

The logic lives in ``eyehand.bench.vision`` (the CLI ``eyehand bench vision`` calls it too).
"""
from __future__ import annotations

import argparse
import json
import os

os.environ.setdefault("MUJOCO_GL", "egl")


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=500)
    ap.add_argument("--json", action="store_true", help="print the result as JSON")
    args = ap.parse_args(argv)
    from eyehand.bench.vision import format_table, run

    res = run(n_frames=args.frames, json=args.json)
    print(json.dumps(res, indent=2) if args.json else format_table(res))
    return res


if __name__ == "__main__":
    main()
