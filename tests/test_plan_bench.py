"""A small run of the planning benchmark (eyehand bench plan)."""

import pytest

from eyehand.bench.plan import run


def test_plan_bench_small():
    pytest.importorskip("ompl")
    r = run(n_problems=12, seed=1)
    assert set(r["planners"]) == {"eyehand", "ompl"}
    for s in r["planners"].values():
        assert {"median_us", "p99_us", "success_rate", "collision_free_rate", "path_length_rad", "max_jerk"} <= set(s)
    e = r["planners"]["eyehand"]
    assert e["collision_free_rate"] == e["success_rate"]  # every path it returns is penetration-free
    assert "ompl_over_eyehand" in r["ratios"]
