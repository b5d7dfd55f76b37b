"""`eyehand bench ... --json` prints exactly one JSON object with the documented keys."""

import json
import subprocess
import sys


def _bench(*args):
    out = subprocess.run(
        [sys.executable, "-m", "eyehand.cli", "bench", *args, "--json"],
        capture_output=True,
        text=True,
        timeout=600,
        check=True,
    )
    return json.loads(out.stdout)


def test_bench_reach_json():
    r = _bench("reach", "--targets", "20")
    assert set(r["solvers"]) == {"ccd", "accurate", "dls", "ikpy", "pybullet"}
    for s in r["solvers"].values():
        assert {"median_us", "p99_us", "success_rate", "within_limits_rate"} <= set(s)
    assert r["solvers"]["accurate"]["success_rate"] == 1.0


def test_bench_vision_json():
    r = _bench("vision", "--frames", "5")
    assert {"builtin", "gl", "pybullet", "mujoco"} <= set(r["backends"])
    assert r["backends"]["builtin"]["median_ms"] > 0
    assert "scaling" in r


def test_bench_crowd_json():
    r = _bench("crowd", "--sizes", "3")
    assert r["3"]["realtime_factor"] > 0


def test_crowd_human_motor_variant_runs_both_and_rejects_unknown_params():
    """The on/off comparison reports both variants, and a parameter name that BehaviourParams
    lacks is an error, not a silent default."""
    import pytest

    from eyehand.bench.crowd import HUMAN_MOTOR_OFF, _one, human_motor_cost

    r = human_motor_cost(3, 0.2, repeats=1)
    assert set(r["total_us_per_agent_tick"]) == {"on", "off"} and r["off"] == HUMAN_MOTOR_OFF
    assert r["total_ratio_on_over_off"] > 0 and set(r["stages_us_per_agent_tick"]["on"]) >= {"vision", "motion"}
    with pytest.raises(TypeError, match="no_such_param"):
        _one(3, 0.05, params={"no_such_param": 1.0})
