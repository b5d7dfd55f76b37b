"""Hearing in memory: a heard object is a belief with the ear's larger uncertainty (docs/hearing.md).

Cross-checks: the covariance the memory reports against the spread of its own draws and against
the spread of seeded localisations; the rules a heard place follows against sharper sights.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from eyehand import World
from eyehand.hearing import HearingParams, heard_covariance, localise
from eyehand.memory import IconicMemory, LayeredMemory, observations_from_points

COV = np.diag([0.05, 0.20, 0.05]) ** 2  # 20 cm along the line of sight, 5 cm across


@pytest.fixture(params=[IconicMemory, LayeredMemory])
def memory(request):
    return request.param()


def kinds(events):
    return [e.kind.value for e in events]


def test_heard_belief_is_marked_and_carries_the_ear_uncertainty(memory):
    ev = memory.observe_heard(3, [0.2, 0.6, -0.2], COV, 1.0)
    assert kinds(ev) == ["first_heard"]
    b = memory.believed(3)
    assert b.sense == "heard" and memory.sense_of(3) == "heard"
    np.testing.assert_allclose(b.p_in_view, [0.2, 0.6, -0.2])
    C = memory.covariance(3, 1.0)
    # the ear's covariance plus the memory's own growth (small: a few cm**2 at most)
    assert np.all(np.linalg.eigvalsh(C - COV) >= -1e-12)
    assert C[1, 1] == pytest.approx(COV[1, 1], rel=0.1)
    draws = memory.sample_position(3, np.random.default_rng(1), 1.0, size=20000)
    np.testing.assert_allclose(np.cov(draws.T), C, atol=4e-4, rtol=0.05)  # its draws have that spread
    np.testing.assert_allclose(draws.mean(axis=0), b.p_in_view, atol=0.01)


def test_sight_within_the_heard_uncertainty_corrects_without_moved(memory):
    memory.observe_heard(3, [0.2, 0.6, -0.2], COV, 1.0)
    ev = memory.observe(observations_from_points([3], [[0.25, 0.72, -0.2]], 2.0), 2.0)
    assert "moved" not in kinds(ev)
    b = memory.believed(3)
    assert b.sense == "sight"
    np.testing.assert_allclose(b.p_in_view, [0.25, 0.72, -0.2])
    assert memory.covariance(3, 2.0)[1, 1] < 0.001  # the visual uncertainty again


def test_heard_place_never_overrides_a_sharper_sight(memory):
    memory.observe(observations_from_points([3], [[0.25, 0.7, -0.2]], 1.0), 1.0)
    for k, dy in enumerate((0.05, 0.15, 0.3)):  # inside the combined uncertainty (3 sigma of ~21 cm)
        ev = memory.observe_heard(3, [0.25, 0.7 + dy, -0.2], COV, 1.5 + k)
        assert ev == [] and memory.believed(3).sense == "sight"
        np.testing.assert_allclose(memory.believed(3).p_in_view, [0.25, 0.7, -0.2])
    ev = memory.observe_heard(3, [-1.0, -0.8, -0.2], COV, 5.0)  # far outside: it moved
    assert kinds(ev)[0] == "moved"
    assert memory.believed(3).sense == "heard"
    assert ev[0].displacement == pytest.approx(math.hypot(1.25, 1.5), abs=1e-9)


def test_heard_again_replaces_heard_and_touch_confirms(memory):
    memory.observe_heard(3, [0.2, 0.6, -0.2], COV, 1.0)
    memory.observe_heard(3, [0.22, 0.65, -0.2], COV, 1.5)  # as sharp as the aged belief: taken
    np.testing.assert_allclose(memory.believed(3).p_in_view, [0.22, 0.65, -0.2])
    ev = memory.observe_touched(3, [0.25, 0.7, -0.2], 2.0)
    assert kinds(ev)[0] == "touched" and memory.believed(3).sense == "touch"
    C = memory.covariance(3, 2.0)
    assert np.sqrt(np.linalg.eigvalsh(C).max()) < 0.03  # a touch is sharp


def test_sensed_bad_input_is_named():
    m = IconicMemory()
    with pytest.raises(ValueError, match="cov_in_view"):
        m.observe_heard(3, [0.0, 1.0, 0.0], np.array([[1.0, 0.5, 0], [0, 1, 0], [0, 0, 1]]), 0.0)
    with pytest.raises(ValueError, match="p_in_view"):
        m.observe_heard(3, [0.0, np.nan, 0.0], COV, 0.0)
    with pytest.raises(ValueError, match="sense"):
        m.observe_sensed(3, [0.0, 1.0, 0.0], COV, 0.0, "smell")
    with pytest.raises(ValueError, match="object_id"):
        m.observe_heard(0, [0.0, 1.0, 0.0], COV, 0.0)
    m.observe(observations_from_points([4], [[0.0, 1.0, 0.0]], 2.0), 2.0)
    with pytest.raises(ValueError, match="time"):
        m.observe_heard(3, [0.0, 1.0, 0.0], COV, 1.0)
    assert 3 not in m  # nothing half-applied


@pytest.mark.parametrize("az_deg", [0.0, 60.0, 100.0, 160.0])
def test_heard_covariance_matches_the_spread_of_localisations(az_deg):
    """The covariance memory gets for a heard place against 4000 seeded localisations of one
    source (confusions off: they are mirrored, not spread)."""
    params = HearingParams(front_back_p=0.0)
    a, d = math.radians(az_deg), 1.5
    p = d * np.array([math.sin(a), math.cos(a), 0.1])
    rng = np.random.default_rng(7)
    obs = [localise(p, rng, params, time=0.0, level_db=60.0) for _ in range(4000)]
    P = np.array([o.p_in_head for o in obs])
    emp = np.cov(P.T)
    mid = localise(
        p,
        np.random.default_rng(0),
        HearingParams(
            front_back_p=0.0,
            az_sd_front_deg=0.0,
            az_sd_side_deg=0.0,
            az_sd_back_deg=0.0,
            el_sd_deg=0.0,
            distance_log_sd=0.0,
        ),
        time=0.0,
        level_db=60.0,
    )  # the noise-free heard place (with the distance compression)
    C = heard_covariance(mid, params)
    # per principal axis of the model: the empirical variance along it within 35%
    w, V = np.linalg.eigh(C)
    emp_w = np.einsum("ij,jk,ki->i", V.T, emp, V)
    np.testing.assert_allclose(emp_w, w, rtol=0.35)


def _heard_only_reach(seed):
    w = World(seed=seed, record=False)
    w.add_object("side_table", "box", extents=(0.3, 0.4, 0.04), position=(0.6, -0.05, 0.70))
    alice = w.add_agent("alice", posture_name="seated")
    alice.set_gaze_now(0.0, np.radians(-30))
    w.update_scene()
    w.run(0.5)
    w.add_object("glass", "cylinder", radius=0.035, height=0.12, position=(0.48, 0.0, 0.78))
    w.emit_sound(70.0, 0.8, source="glass", kind="impact")
    w.run(1 / 60)  # heard, not seen yet: the head has not turned
    gid = w.object_named("glass").object_id
    return w, alice, gid


@pytest.mark.parametrize("seed", [0, 1])
def test_reach_for_a_heard_object_is_a_memory_reach_to_the_heard_place(seed):
    w, alice, gid = _heard_only_reach(seed)
    b = alice.memory.believed(gid)
    assert b is not None and b.sense == "heard"
    heard_place = alice.believed_in_world(gid)
    assert alice.seen_now(gid) is None
    r = alice.reach("glass")
    w.run(0.2)
    assert r.phases()[0] == "memory_reach" and "heard_place" in r.notes
    # the gaze turns to the heard place (the saccade's goal is the heard place, not the truth)
    np.testing.assert_allclose(alice.state.gaze_point, heard_place, atol=1e-9)
    w.run(2.8)
    assert r.status == "reached", (r.phases(), r.notes)
    assert alice.memory.believed(gid).sense == "sight"  # the later sight corrected it
    assert r.final_error < 0.02
    assert any(k == "first_heard" and n == "glass" for _, k, n in alice.events)


def test_a_voice_heard_before_the_speaker_is_seen_enters_memory_at_the_head():
    """bar-conversation: Bob speaks at 1.0 s, his head out of Alice's view; her memory takes it at the
    heard place (sense ``heard``, a ``first_heard`` event on the head), within the ear's error."""
    from eyehand.scenarios import build_world, load

    w = build_world(load("bar-conversation"), record=False)
    alice, bob = w.agents["alice"], w.agents["bob"]
    events = []
    alice.memory.subscribe(lambda e: events.append((e.time, e.kind.value, e.object_id)))
    w.run(1.05)
    belief = alice.memory.believed(bob.head_id)
    assert belief is not None and belief.sense == "heard"
    assert (1.0, "first_heard", bob.head_id) in [(round(t, 6), k, i) for t, k, i in events]
    assert not any(k == "first_seen" and i == bob.head_id for _, k, i in events)  # his head was not seen
    obs, p_heard = alice.heard[0]
    assert obs.source == "bob" and obs.kind == "speech"
    E = alice.state.eye2world
    p_world = E[:3, :3] @ belief.p_in_view + E[:3, 3]
    assert np.allclose(p_world, p_heard, atol=1e-9)  # the belief is the heard place itself
    true_head = bob.eye2world[:3, 3]
    # the heard direction is off by at most a few SD of the side's azimuth error (about 10 deg)
    u_true = (true_head - alice.eye2world[:3, 3]) / np.linalg.norm(true_head - alice.eye2world[:3, 3])
    u_heard = (p_heard - alice.eye2world[:3, 3]) / np.linalg.norm(p_heard - alice.eye2world[:3, 3])
    assert math.degrees(math.acos(float(np.clip(u_true @ u_heard, -1.0, 1.0)))) < 40.0


def test_footsteps_enter_no_memory():
    w = World(seed=0)
    w.add_object("table", "box", extents=(1.0, 0.7, 0.04), position=(0.0, 0.62, 0.70))
    alice = w.add_agent("alice", posture_name="seated")
    w.add_agent("bob", posture_name="standing", position=(-2.0, -1.5), heading=0.0)
    w.emit_sound(60.0, 0.1, source="bob", position=(-2.0, -1.5, 0.0), kind="footstep")
    w.run(0.1)
    assert alice.heard and alice.heard[0][0].kind == "footstep"
    bob = w.agents["bob"]
    assert alice.memory.sense_of(bob.head_id) != "heard"
