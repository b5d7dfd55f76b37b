"""The bar scenes (docs/model.md#the-bar-scene) end as they should, from the API and the CLI."""

import json

import numpy as np
import pytest

from eyehand.behaviour.grasp import palm_aim, true_grasp_point
from eyehand.cli import main
from eyehand.scenarios import build_world, builtin_names, duration, load

SCENES = ["bar-visible", "bar-remembered", "bar-moved", "bar-taken", "bar-occluded", "bar-unknown"]


def run(name, seed=None):
    data = load(name)
    w = build_world(data, seed=seed, record=False)
    w.run(duration(data))
    return data, w


def test_builtin_names_listed():
    names = builtin_names()
    for s in SCENES + ["bar-crowd"]:
        assert s in names


@pytest.mark.parametrize("name", SCENES)
def test_scene_outcome_from_api(name):
    data, w = run(name)
    exp = data["expect"]["alice"]
    r = w.agent("alice").requests[-1]
    assert r.status.value == exp["status"]
    assert r.phases() == exp["phases"]
    if r.status.value == "reached":
        assert r.final_error < 0.01  # within 1 cm of the true grasp point


@pytest.mark.parametrize("name", SCENES)
def test_scene_outcome_from_cli(name, tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["run", name, "--out", str(out), "--no-exports", "--check"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    exp = load(name)["expect"]["alice"]
    req = summary["agents"]["alice"]["requests"][-1]
    assert req["status"] == exp["status"]
    assert [p for _, p in req["timeline"]] == exp["phases"]
    text = capsys.readouterr().out
    assert f"reach glass: {exp['status']}" in text  # the readable timeline


def test_remembered_over_20_seeds():
    """The memory reach is inaccurate (> 3 cm at re-targeting on average); the final reach is not."""
    retarget, final = [], []
    for seed in range(20):
        _, w = run("bar-remembered", seed=seed)
        r = w.agent("alice").requests[-1]
        assert r.status.value == "reached", (seed, r.phases())
        assert r.phases()[0] == "memory_reach" and "visual_reach" in r.phases()
        retarget.append(r.retarget_distance)
        final.append(r.final_error)
    assert np.mean(retarget) > 0.03
    assert max(final) < 0.01, final
    assert len(set(np.round(retarget, 6))) > 1  # the seed changes the memory draw


def test_moved_and_seen_retargets_from_the_current_posture_to_the_new_place():
    """The paper: "if the object appears in view then the arm will be moved to the object location
    from its current position"; retract and search only when it is seen nowhere."""
    _, w = run("bar-moved")
    a = w.agent("alice")
    r = a.requests[-1]
    ph = r.phases()
    assert "retract" not in ph and "search" not in ph
    assert ph == ["memory_reach", "visual_reach", "correction", "done"] and "moved" in r.notes
    assert r.status.value == "reached"
    glass = w.scene.by_name("glass")
    p = w.scene.pose(glass.object_id)[:3, 3]
    np.testing.assert_allclose(p, (-0.10, 0.58, 0.78))  # it really is at the new place
    sh = a.shoulder_in_world(r.hand)
    g = palm_aim(true_grasp_point(glass, w.scene.pose(glass.object_id), sh), sh, a.grasp_standoff)
    assert np.linalg.norm(a.hand_point_in_world(r.hand) - g) < 0.01  # the palm where the hand meets the glass


def test_search_sweeps_90_each_side_with_active_attention():
    data = load("bar-taken")
    w = build_world(data, record=False)
    a = w.agent("alice")

    az_rel, levels = [], []
    while w.time < duration(data):
        w.step()
        r = a.active_request
        if r is not None and r.phase is not None and r.phase.value == "search":
            chest = a.frames2world[a.model.segments["chest"]]
            d = chest[:3, :3].T @ a.eye2world[:3, 1]  # line of sight in the chest frame
            az_rel.append(np.degrees(np.arctan2(d[0], d[1])))
            levels.append(a.attention)
    half_fov = a.world.camera.fov_h_deg / 2.0  # the view around each fixation
    assert max(az_rel) + half_fov >= 90.0 + 20.0 and min(az_rel) - half_fov <= -90.0 - 20.0, (min(az_rel), max(az_rel))
    assert set(levels) == {"active"}
    assert a.requests[-1].status.value == "not_found"


def test_occluded_is_not_treated_as_moved():
    _, w = run("bar-occluded")
    r = w.agent("alice").requests[-1]
    assert "possibly_occluded" in r.notes
    assert "retract" not in r.phases()
    assert r.status.value == "reached" and r.final_error < 0.01


def test_same_seed_identical_summary(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    assert main(["run", "bar-moved", "--out", str(a), "--seed", "3", "--no-exports", "--quiet"]) == 0
    assert main(["run", "bar-moved", "--out", str(b), "--seed", "3", "--no-exports", "--quiet"]) == 0
    assert (a / "summary.json").read_bytes() == (b / "summary.json").read_bytes()


def test_bit_identical_state():
    _, w1 = run("bar-remembered", seed=5)
    _, w2 = run("bar-remembered", seed=5)
    for n in w1.agents:
        assert np.array_equal(w1.agents[n].q, w2.agents[n].q)
        assert np.array_equal(w1.agents[n].root2world, w2.agents[n].root2world)
    assert np.array_equal(w1.scene.poses, w2.scene.poses)
