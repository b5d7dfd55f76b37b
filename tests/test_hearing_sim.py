"""Sounds the simulation makes: a glass set down, a bottle that falls, speech, footsteps (docs/hearing.md)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from eyehand import World
from eyehand.run import run_scenario


def _bar(seed=0):
    w = World(seed=seed, record=False)
    w.add_object("table", "box", extents=(1.0, 0.7, 0.04), position=(0.0, 0.62, 0.70))
    alice = w.add_agent("alice", posture_name="seated")
    alice.set_gaze_now(0.0, np.radians(-30))
    w.update_scene()
    return w, alice


def test_a_bottle_that_falls_lies_on_the_table_and_is_heard():
    w, alice = _bar()
    w.add_object("bottle", "cylinder", radius=0.04, height=0.3, position=(-0.3, 0.7, 0.87))
    w.run(0.5)
    w.script.add({"at": w.time, "do": "fall", "object": "bottle", "heading_deg": 90.0})
    w.run(0.2)
    oid = w.object_named("bottle").object_id
    T = w.scene.pose(oid)
    np.testing.assert_allclose(T[:3, 2], [1.0, 0.0, 0.0], atol=1e-9)  # its axis along +x now
    V = w.scene.world_vertices(oid)
    assert V[:, 2].min() == pytest.approx(0.72, abs=1e-9)  # resting on the table top
    assert [o.source for o, _ in alice.heard] == ["bottle"] and alice.heard[0][0].kind == "impact"


def test_a_walking_agent_is_heard_by_its_footsteps():
    w, alice = _bar()
    bob = w.add_agent("bob", posture_name="standing", position=(1.5, -1.0))
    w.update_scene()
    bob.walk_to((1.5, 1.5))
    w.run(3.0)
    steps = [o for o, _ in alice.heard if o.kind == "footstep" and o.source == "bob"]
    assert len(steps) >= 3
    assert all(s.source_id == 0 or s.source_id == bob.head_id for s in steps)


def test_bar_drink_set_down_and_conversation_speech_are_heard(tmp_path):
    out = tmp_path / "drink"
    run_scenario("bar-drink", out=str(out), exports=False, echo=None)
    s = json.loads((out / "summary.json").read_text())
    heard = [h for a in s["agents"].values() for h in a.get("heard", [])]
    assert any(h["kind"] == "impact" and h["source"] == "glass" for h in heard)  # the glass set down
    out = tmp_path / "conv"
    run_scenario("bar-conversation", out=str(out), exports=False, echo=None)
    s = json.loads((out / "summary.json").read_text())
    heard = [h for a in s["agents"].values() for h in a.get("heard", [])]
    assert any(h["kind"] == "speech" for h in heard)


def test_vision_and_fall_script_entries_are_checked():
    from eyehand.world.script import check_entry

    with pytest.raises(ValueError, match="state"):
        check_entry({"at": 1.0, "do": "vision", "state": "dim"})
    with pytest.raises(ValueError, match="level_db"):
        check_entry({"at": 1.0, "do": "fall", "object": "bottle", "level_db": 500.0})
    w, _ = _bar()
    with pytest.raises(ValueError, match="nobody"):
        w.set_vision(False, agent="nobody")


def test_hearing_cost_benchmark_reports_the_stage_and_both_totals():
    from eyehand.bench.crowd import hearing_cost

    r = hearing_cost(n_agents=4, seconds=1.0, repeats=1)
    assert r["sounds_per_run"] == 1 and r["heard_per_run"] >= 4  # every agent hears the sound
    assert r["hearing_us_per_agent_tick"] > 0.0
    assert r["stages_us_per_agent_tick"]["without"]["hearing"] == 0.0
    assert set(r["total_us_per_agent_tick"]) == {"with", "without"}
