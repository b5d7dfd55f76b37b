"""Same seed, same run: each bar scene's summary.json against a golden file, bit for bit.

The golden files in ``tests/data/golden/`` are regenerated only on purpose (a behaviour change
that is meant), with::

    EYEHAND_REGENERATE_GOLDEN=1 python -m pytest tests/test_golden_runs.py
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from eyehand.run import run_scenario

GOLDEN = Path(__file__).parent / "data" / "golden"
SCENES = [
    "bar-visible",
    "bar-remembered",
    "bar-moved",
    "bar-taken",
    "bar-occluded",
    "bar-unknown",
    "bar-clink",
    "bar-conversation",
    "bar-drink",
    "bar-two-hands",
    "bar-obstacle",
    "bar-dark",
]


@pytest.mark.parametrize("name", SCENES)
def test_summary_matches_golden(name, tmp_path):
    out = tmp_path / name
    run_scenario(name, out=str(out), exports=False, echo=None)
    got = (out / "summary.json").read_text(encoding="utf-8")
    path = GOLDEN / f"{name}.json"
    if os.environ.get("EYEHAND_REGENERATE_GOLDEN") == "1":
        path.write_text(got, encoding="utf-8")
    want = path.read_text(encoding="utf-8")
    if got != want:  # show the first difference readably, then fail on the bytes
        g, w = json.loads(got), json.loads(want)
        for agent in sorted(set(g["agents"]) | set(w["agents"])):
            assert g["agents"].get(agent) == w["agents"].get(agent), f"{name}: agent {agent} differs"
    assert got == want
