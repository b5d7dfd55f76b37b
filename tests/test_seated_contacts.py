"""Seated bodies fitted to their chair and table, and arms that stop at what they touch.

- the pelvis rests on the seat and the hands on the table top (a couple of millimetres above, never
  in), over seeded chair and table heights;
- an arm moving toward something it has never seen stops at the first contact (a ``contact``
  event, not a pass-through), checked tick by tick against the scene's true geometry.
"""

from __future__ import annotations

import numpy as np
import pytest

import eyehand
from eyehand.body import capsules_in_world, pelvis_drop
from eyehand.collision import Obstacles, capsule_clearance
from eyehand.world.contacts import ContactEvent


def _seated_world(seat_top, table_top, seed=0, glass=True):
    w = eyehand.World(seed=seed, record=False)
    w.add_object("table", "box", extents=(1.0, 0.7, 0.04), position=(0.0, 0.62, table_top - 0.02))
    w.add_object("chair", "box", extents=(0.44, 0.42, 0.04), position=(0.0, 0.06, seat_top - 0.02))
    if glass:
        w.add_object("glass", "cylinder", radius=0.035, height=0.12, position=(0.20, 0.60, table_top + 0.06))
    a = w.add_agent("alice", posture_name="seated")
    a.set_gaze_now(0.0, np.radians(-30))
    w.update_scene()
    return w, a


def _segments(a):
    P0, P1, R = capsules_in_world(a.model, a.frames2world)
    return {c.segment: (P0[i], P1[i], R[i]) for i, c in enumerate(a.model.capsules)}


@pytest.mark.parametrize("case", range(12))
def test_pelvis_on_the_seat_hands_on_the_table(case):
    rng = np.random.default_rng(case)
    seat, table = float(rng.uniform(0.40, 0.48)), float(rng.uniform(0.68, 0.78))
    w, a = _seated_world(seat, table)
    assert (a.seat_name, a.table_name) == ("chair", "table")
    seg = _segments(a)
    p0, p1, r = seg["pelvis"]
    assert 0.0 <= min(p0[2], p1[2]) - r - seat <= 0.005
    assert a.root2world[2, 3] == pytest.approx(seat + pelvis_drop(a.model) + 0.002)
    for s in ("hand_r", "hand_l"):
        p0, p1, r = seg[s]
        gap = min(p0[2], p1[2]) - r - table
        assert 0.0 <= gap <= 0.005, (s, gap)  # resting on the top, not in it
    # nothing of the body is inside the table, the chair or the glass
    obs = Obstacles.from_scene(w.scene, exclude_owners=["alice"])
    P0, P1, R = capsules_in_world(a.model, a.frames2world)
    assert capsule_clearance(P0, P1, R, obs).min() >= 0.0


def test_no_table_rests_the_forearms_on_the_thighs():
    w = eyehand.World(record=False)
    w.add_object("chair", "box", extents=(0.44, 0.42, 0.04), position=(0.0, 0.06, 0.40))
    a = w.add_agent("alice", posture_name="seated")
    assert (a.seat_name, a.table_name) == ("chair", None)
    seg = _segments(a)
    thigh_top = max(seg["thigh_r"][0][2], seg["thigh_r"][1][2]) + seg["thigh_r"][2]
    fore = seg["forearm_r"]
    assert min(fore[0][2], fore[1][2]) - fore[2] == pytest.approx(thigh_top, abs=0.006)


def test_an_unseen_obstacle_stops_the_arm_with_a_contact_event():
    """The glass is remembered; while Alice looks at the ceiling a box is put between her hand and
    it. The memory reach runs into the box: the arm stops at the contact, it does not pass."""
    w, a = _seated_world(0.42, 0.72)
    w.run(0.5)  # she sees the glass and remembers it
    a.look_at(direction=(0.0, np.radians(60.0)))
    w.run(0.8)
    w.add_object("box", "box", extents=(0.30, 0.04, 0.20), position=(0.20, 0.47, 0.82))
    assert w.scene.by_name("box").object_id not in a.memory.known_ids()
    a.reach("glass")
    obs = None
    worst = np.inf
    for _ in range(120):
        w.step()
        if obs is None:
            obs = Obstacles.from_scene(
                w.scene, exclude_owners=["alice"], exclude_ids=[w.scene.by_name("glass").object_id]
            )
        seg = _segments(a)
        for s in ("upper_arm_r", "forearm_r", "hand_r"):
            p0, p1, r = seg[s]
            worst = min(worst, float(capsule_clearance(p0[None], p1[None], r, obs)[0]))
    contacts = [e for e in a.contacts if w.name_of(e.object_id) == "box"]
    assert contacts, f"no contact with the box; contacts: {a.contacts}"
    ev = contacts[0]
    assert isinstance(ev, ContactEvent) and ev.kind == "contact" and ev.expected is False
    assert ev.segment in ("hand_r", "forearm_r", "upper_arm_r")
    assert worst >= -0.002  # the guard's tolerance, not a pass-through


def test_a_caged_glass_ends_blocked_not_a_hang():
    """The glass stands in a cage of posts too close for the hand, with a lid. The hand is stopped
    by the cage (a contact, not a pass-through) short of the glass, and the request ends
    ``blocked``, well within the scene's time (the planner's budget is bounded)."""
    w, a = _seated_world(0.42, 0.72)
    cx, cy = 0.20, 0.60
    for k in range(10):
        ang = 2 * np.pi * k / 10
        w.add_object(f"post{k}", "cylinder", radius=0.008, height=0.16,
                     position=(cx + 0.06 * np.cos(ang), cy + 0.06 * np.sin(ang), 0.80))  # fmt: skip
    w.add_object("lid", "cylinder", radius=0.07, height=0.01, position=(cx, cy, 0.885))
    w.update_scene()
    r = a.reach("glass")
    assert w.run_until(lambda w: r.done, 6.0), r.phases()
    assert r.status.value == "blocked", (r.status, r.phases())
    glass = w.scene.by_name("glass").object_id
    cage = Obstacles.from_scene(w.scene, exclude_owners=["alice"], exclude_ids=[glass])
    seg = _segments(a)
    for s in ("forearm_r", "hand_r"):
        p0, p1, rad = seg[s]
        assert capsule_clearance(p0[None], p1[None], rad, cage)[0] >= -0.002
    assert any(w.name_of(e.object_id) in {f"post{k}" for k in range(10)} | {"lid"} for e in a.contacts)
