"""Touch: a hand contact is sensed, confirms the object's identity and place in memory with a small
uncertainty, and is an event for listeners and summary.json (docs/touch.md)."""

from __future__ import annotations

import json

import numpy as np

from eyehand import World
from eyehand.run import run_scenario
from eyehand.world.agent import TOUCH_SIGMA_M, TouchEvent


class Listener:
    def __init__(self):
        self.events = []

    def on_event(self, agent, ev, name):
        self.events.append((agent, ev, name))


def test_grasp_is_felt_and_memory_takes_the_felt_place():
    w = World(seed=3, record=False)
    w.add_object("table", "box", extents=(1.0, 0.7, 0.04), position=(0.0, 0.62, 0.70))
    w.add_object("glass", "cylinder", radius=0.035, height=0.12, position=(0.2, 0.5, 0.78))
    alice = w.add_agent("alice", posture_name="seated")
    alice.set_gaze_now(0.0, np.radians(-30))
    w.update_scene()
    li = Listener()
    w.add_listener(li)
    w.run(0.3)
    r = alice.pick_up("glass")
    w.run_until(lambda _w: r.done, 6.0)
    assert r.status == "held", (r.phases(), r.notes)
    gid = w.object_named("glass").object_id
    grasps = [e for e in alice.touches if e.how == "grasp"]
    assert len(grasps) == 1 and grasps[0].object_id == gid and grasps[0].segment == "hand_r"
    touch_events = [ev for _, ev, name in li.events if isinstance(ev, TouchEvent)]
    assert touch_events and all(str(ev.kind) == "touch" for ev in touch_events)
    # the felt place is the glass's place then, within a few sigma
    g = grasps[0]
    assert g.felt_at is not None  # the glass had not moved yet when the fingers closed on it
    assert np.linalg.norm(np.asarray(g.felt_at) - (0.2, 0.5, 0.78)) < 5.0 * np.sqrt(3.0) * TOUCH_SIGMA_M
    kinds = [k for t, k, n in alice.events if n == "glass" and abs(t - g.time) < 1e-9]
    assert "touched" in kinds
    out = alice.summary()["touches"]
    assert out[-1]["object"] == "glass" and out[-1]["how"] == "grasp"


def test_felt_places_scatter_as_documented():
    """Over 400 touches of one object the felt places scatter with TOUCH_SIGMA_M per axis."""
    w = World(seed=0, record=False)
    w.add_object("glass", "cylinder", radius=0.035, height=0.12, position=(0.2, 0.5, 0.78))
    alice = w.add_agent("alice", posture_name="standing")
    w.update_scene()
    gid = w.object_named("glass").object_id
    obj = w.scene.get(gid)
    T = w.scene.pose(gid)
    centre = T[:3, :3] @ np.asarray(obj.mesh.center) + T[:3, 3]
    felt = np.array([alice.touch(0.0, gid, "hand_r", "guard").felt_at for _ in range(400)])
    np.testing.assert_allclose(felt.mean(axis=0), centre, atol=1.5e-3)
    np.testing.assert_allclose(felt.std(axis=0), TOUCH_SIGMA_M, rtol=0.15)
    b = alice.memory.believed(gid)
    assert b.sense == "touch"
    np.testing.assert_allclose(alice.believed_in_world(gid), felt[-1], atol=1e-9)


def test_touches_are_listed_in_summary_json(tmp_path):
    out = tmp_path / "occluded"
    run_scenario("bar-occluded", out=str(out), exports=False, echo=None)
    s = json.loads((out / "summary.json").read_text())
    touches = s["agents"]["alice"]["touches"]
    contacts = s["agents"]["alice"]["contacts"]
    hand_contacts = [c for c in contacts if c["segment"].startswith("hand")]
    assert [t["time"] for t in touches if t["how"] == "guard"] == [c["time"] for c in hand_contacts]
    assert all(t["felt_at"] is not None for t in touches if t["object"] == "bottle")
