"""Grasping: the grip aperture (Jeannerod 1984), holding, drinking, putting down, taken."""

from __future__ import annotations

import numpy as np
import pytest

from eyehand.behaviour.params import BehaviourParams
from eyehand.motion import grip
from eyehand.scenarios.loader import ScenarioError, build_world, duration, load, validate
from eyehand.world import World
from eyehand.world.script import check_entry

PLACE = (0.20, 0.58, 0.72)


def bar(seed=0, glass=(0.20, 0.58, 0.78), params=None, record=False):
    w = World(seed=seed, record=record)
    w.add_object("table", "box", extents=(1.0, 0.7, 0.04), position=(0.0, 0.62, 0.70))
    w.add_object("glass", "cylinder", radius=0.035, height=0.12, position=glass)
    a = w.add_agent("alice", posture_name="seated", params=params)
    a.set_gaze_now(0.0, np.radians(-30))
    w.update_scene()
    w.run(0.5)
    return w, a


def base_of(w, name):
    V = w.scene.world_vertices(w.object_named(name).object_id)
    return np.array([V[:, 0].mean(), V[:, 1].mean(), V[:, 2].min()])


# --- the grip aperture (pure functions)
@pytest.mark.parametrize("width", [0.0, 0.03, 0.07, 0.12])
@pytest.mark.parametrize("pf", [0.6, 0.65, 0.7])
def test_aperture_peaks_at_width_plus_margin_at_the_peak_fraction(width, pf):
    s = np.linspace(0.0, 1.0, 2001)
    a = grip.aperture(s, width, peak_fraction=pf)
    i = int(np.argmax(a))
    assert abs(s[i] - pf) <= 1e-3
    assert a[i] == pytest.approx(width + grip.PEAK_MARGIN_M, abs=1e-12)
    assert a[0] == pytest.approx(grip.REST_APERTURE_M) and a[-1] == pytest.approx(width)
    assert grip.aperture(1.5, width) == pytest.approx(width)  # stays closed on the object after contact
    assert np.all(np.diff(a[: i + 1]) >= -1e-12) and np.all(np.diff(a[i:]) <= 1e-12)  # opens, then closes
    assert grip.peak_aperture(width) == pytest.approx(width + 0.025)


def test_aperture_at_is_the_profile_over_the_movement_time():
    t0, t1 = 1.0, 1.8
    for t in np.linspace(t0, t1, 9):
        assert grip.aperture_at(t, t0, t1, 0.07) == pytest.approx(grip.aperture((t - t0) / (t1 - t0), 0.07))


@pytest.mark.parametrize(
    "kw, match",
    [
        ({"width": -0.01}, "width"),
        ({"width": float("nan")}, "width"),
        ({"width": 0.3}, "wider than a hand"),
        ({"width": 0.05, "peak_fraction": 1.0}, "peak_fraction"),
        ({"width": 0.05, "margin": -1.0}, "margin"),
    ],
)
def test_aperture_bad_inputs_name_the_value(kw, match):
    width = kw.pop("width")
    with pytest.raises(ValueError, match=match):
        grip.aperture(0.5, width, **kw)


# --- pick up, hold, drink, put down
@pytest.mark.parametrize("seed", range(2))
def test_pick_up_holds_the_object_and_it_follows_the_hand_every_frame(seed):
    w, a = bar(seed)
    gid = w.object_named("glass").object_id
    r = a.pick_up("glass")
    d = a.drink()
    spread = []
    while w.time < 8.0 and not d.done:
        w.step()
        if a.holding("right") == gid:
            spread.append(np.linalg.norm(a.hand_point_in_world("right") - w.scene.pose(gid)[:3, 3]))
    assert r.status.value == "held" and d.status.value == "held"
    assert r.phases() == ["look", "visual_reach", "correction", "grasp", "lift", "done"]
    assert d.phases() == ["drink", "carry", "done"]
    assert len(spread) > 100 and np.ptp(spread) < 1e-3  # palm to object constant while held
    assert w.holder_of("glass") == ("alice", "right")
    # the grip: peak = the perceived width + 2.5 cm, some way into the movement; closed to the width
    g = r.grip
    assert g["peak_aperture_m"] == pytest.approx(g["width_m"] + 0.025, abs=1e-3)
    assert 0.04 < g["width_m"] < 0.1  # the glass is 7 cm wide: the agent's own eye, not the scene
    assert 0.4 < g["peak_time_fraction"] <= 0.66
    assert a.aperture("right") == pytest.approx(g["width_m"])


@pytest.mark.parametrize("seed, glass", [(0, (0.20, 0.58, 0.78)), (1, (0.10, 0.50, 0.78)), (2, (0.30, 0.45, 0.78))])
def test_put_down_lands_the_base_within_1_cm_of_the_place_upright(seed, glass):
    w, a = bar(seed, glass)
    a.pick_up("glass")
    place = (glass[0], glass[1], 0.72)
    p = a.put_down(place)
    w.run_until(lambda w: p.done, 10.0)
    assert p.status.value == "placed", p.phases()
    assert p.phases() == ["carry", "place", "release", "retract", "done"]
    assert np.linalg.norm(base_of(w, "glass") - place) < 0.01
    np.testing.assert_allclose(w.scene.pose(w.object_named("glass").object_id)[:3, 2], (0, 0, 1), atol=1e-9)
    assert a.holding("right") is None and w.holder_of("glass") is None


def test_put_down_on_a_named_surface_stands_on_its_top():
    w, a = bar()
    r = a.pick_up("glass")
    w.run_until(lambda w: r.done, 5.0)
    p = a.put_down("table")
    w.run_until(lambda w: p.done, 6.0)
    assert p.status.value == "placed"
    assert base_of(w, "glass")[2] == pytest.approx(0.72, abs=1e-9)


def test_the_hand_stays_above_the_table_while_carrying():
    w, a = bar()
    a.pick_up("glass")
    d = a.drink()
    lowest = np.inf
    while w.time < 8.0 and not d.done:
        w.step()
        r = a.active_request
        if r is not None and r.phase is not None and r.phase.value in ("lift", "drink", "carry"):
            lowest = min(lowest, base_of(w, "glass")[2])
    assert lowest > 0.72 - 0.005  # the glass's base does not go into the table top


def test_bar_drink_ends_on_the_table_and_bob_sees_it_move():
    data = load("bar-drink")
    w = build_world(data, record=False)
    while w.time < duration(data):
        w.step()
    alice, bob = w.agent("alice"), w.agent("bob")
    assert [r.status.value for r in alice.requests] == ["held", "held", "placed"]
    place = alice.requests[-1].place
    assert np.linalg.norm(base_of(w, "glass") - place) < 0.01
    moved = [t for t, k, n in bob.events if k == "moved" and n == "glass"]
    picked = next(t for t, ph in alice.requests[0].timeline if ph.value == "lift")
    put = alice.requests[-1].ended_at
    assert moved and all(picked < t <= put + 0.5 for t in moved), (picked, put, moved)  # while in alice's hand
    truth = w.event_truth.summary()
    assert truth["counts"]["moved"]["false"] == 0 and truth["counts"]["moved"]["true"] > 0  # true moved events


def test_two_agents_one_glass_one_holds_the_other_ends_taken():
    data = load("bar-two-hands")
    w = build_world(data, record=False)
    while w.time < duration(data):
        w.step()
    agents = {n: w.agent(n) for n in ("alice", "carol")}
    held = [n for n, a in agents.items() if a.requests[-1].status.value == "held"]
    assert len(held) == 1, {n: a.requests[-1].status for n, a in agents.items()}  # one glass, one holder
    holder = held[0]
    other = agents["carol" if holder == "alice" else "alice"]
    c = other.requests[-1]
    assert c.status.value == "taken" and "taken" in c.notes
    assert c.phases()[-2:] == ["retract", "done"]
    assert w.holder_of("glass")[0] == holder and other.holding("right") is None and other.holding("left") is None
    # the scene's [expect] block names the same holder
    assert data["expect"][holder]["status"] == "held"


def test_bar_taken_barman_really_takes_the_glass():
    data = load("bar-taken")
    w = build_world(data, record=False)
    held_by_sam = False
    while w.time < duration(data):
        w.step()
        if "glass" in [o.name for o in w.scene.objects]:
            held_by_sam |= w.holder_of("glass") == ("sam", "right")
    assert held_by_sam
    assert w.agent("sam").requests[0].status.value == "held"
    assert w.agent("alice").requests[-1].status.value == "not_found"


def test_a_script_move_or_remove_of_a_held_object_releases_it():
    w, a = bar()
    r = a.pick_up("glass")
    w.run_until(lambda w: r.done, 5.0)
    d = a.drink()
    w.run(0.3)
    w.move_object("glass", (0.0, 0.5, 0.78))
    assert w.holder_of("glass") is None and a.holding("right") is None
    w.run_until(lambda w: d.done, 3.0)
    assert d.status.value == "cancelled" and "let_go" in d.notes
    np.testing.assert_allclose(w.scene.pose(w.object_named("glass").object_id)[:3, 3], (0.0, 0.5, 0.78))
    r = a.pick_up("glass")
    w.run_until(lambda w: r.done, 5.0)
    w.remove_object("glass")
    assert a.holding("right") is None and not w.holds


# --- bad inputs
def test_bad_grasp_requests_raise_clear_errors():
    w, a = bar()
    with pytest.raises(ValueError, match="holds nothing to drink"):
        a.drink()
    with pytest.raises(ValueError, match="holds nothing to put down"):
        a.put_down(PLACE)
    with pytest.raises(ValueError, match="unknown object 'cup'"):
        a.pick_up("cup")
    with pytest.raises(ValueError, match="hand"):
        a.pick_up("glass", hand="middle")
    r = a.pick_up("glass")
    w.run_until(lambda w: r.done, 5.0)
    with pytest.raises(ValueError, match="already holds 'glass'"):
        a.pick_up("glass", hand="right")
    with pytest.raises(ValueError, match="put_down place"):
        a.put_down((0.0, float("nan"), 0.7))
    with pytest.raises(ValueError, match="put_down place 'alice/head'"):
        a.put_down("alice/head")
    with pytest.raises(ValueError, match="is not held"):
        w.release(w.object_named("table").object_id)
    with pytest.raises(ValueError, match="grip_margin"):
        BehaviourParams(grip_margin=0.5)


@pytest.mark.parametrize(
    "entry, match",
    [
        ({"at": 1.0, "do": "put_down", "agent": "alice"}, "needs key"),
        ({"at": 1.0, "do": "put_down", "agent": "alice", "place": [0, 1]}, "place"),
        ({"at": 1.0, "do": "put_down", "agent": "alice", "place": [0, 1, 1e9]}, "world size limit"),
        ({"at": 1.0, "do": "drink", "agent": "alice", "target": "glass"}, "unknown key"),
        ({"at": 1.0, "do": "pick_up", "agent": "alice"}, "needs key"),
    ],
)
def test_bad_grasp_script_entries_name_the_key(entry, match):
    with pytest.raises(ValueError, match=match):
        check_entry(entry)


def test_scenario_put_down_on_an_unknown_surface_is_an_error_at_load():
    data = load("bar-drink")
    data.pop("name")
    data["events"][-1]["place"] = "bar_counter"
    with pytest.raises(ScenarioError, match="unknown object place = 'bar_counter'"):
        validate(data)
