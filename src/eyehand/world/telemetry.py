"""Telemetry: a tidy per-tick record of every agent, object poses, and the event stream.

``rows`` (one per agent per tick): ``time, agent, phase, attention, target, hand_x..z`` (right-hand
palm point, world m), ``lhand_x..z``, ``gaze_x..z`` (unit line of sight, world),
``hand_to_grasp_m`` (true distance of the reaching hand to the target's grasp point, empty when not
reaching) and one ``q_<joint>`` column per joint (rad). ``beliefs`` (every ``beliefs_every`` ticks,
one per agent per remembered object): ``time, agent, object, believed_x..z, true_x..z, error_m``.
Object poses per tick are kept for the glTF export.
"""
from __future__ import annotations

import numpy as np

from ..behaviour.grasp import true_grasp_point


class Telemetry:
    COLUMNS = ("time", "agent", "phase", "attention", "target", "hand_x", "hand_y", "hand_z",
               "lhand_x", "lhand_y", "lhand_z", "gaze_x", "gaze_y", "gaze_z", "hand_to_grasp_m")
    BELIEF_COLUMNS = ("time", "agent", "object", "believed_x", "believed_y", "believed_z",
                      "true_x", "true_y", "true_z", "error_m")
    EVENT_COLUMNS = ("time", "agent", "event", "object")

    def __init__(self, world, beliefs_every: int = 6):
        self.world = world
        self.beliefs_every = int(beliefs_every)
        self.times: list[float] = []
        self.rows: list[tuple] = []
        self.q: dict[str, list] = {}
        self.roots: dict[str, list] = {}
        self.object_poses: dict[str, dict[int, np.ndarray]] = {}  # name -> {tick: pose}
        self.beliefs: list[tuple] = []
        self.events: list[tuple] = []

    def record(self, t: float) -> None:
        w = self.world
        tick = len(self.times)
        self.times.append(t)
        for o in w.scene.objects:
            if o.owner is None:
                self.object_poses.setdefault(o.name, {})[tick] = w.scene.pose(o.object_id)
        for a in w.agents.values():
            r = a.controller.active or (a.requests[-1] if a.requests else None)
            phase = r.phase.value if r is not None and r.phase is not None else "idle"
            if r is not None and r.done and r.ended_at is not None and t > r.ended_at + 1e-9:
                phase = "idle"
            target = r.target if r is not None else ""
            err = float("nan")
            if r is not None and r.hand is not None and r.target_id in w.scene:
                g = true_grasp_point(w.scene.get(r.target_id), w.scene.pose(r.target_id), a.shoulder_in_world(r.hand))
                err = float(np.linalg.norm(a.hand_point_in_world(r.hand) - g))
            hr = a.hand_point_in_world("right")
            hl = a.hand_point_in_world("left")
            g = a.eye2world[:3, 1]
            self.rows.append((t, a.name, phase, a.attention_level, target, *hr, *hl, *g, err))
            self.q.setdefault(a.name, []).append(a.q.copy())
            self.roots.setdefault(a.name, []).append(a.root2world.copy())
            if tick % self.beliefs_every == 0:
                for oid in a.memory.known_ids():
                    if oid not in w.scene:
                        continue
                    obj = w.scene.get(oid)
                    if obj.owner is not None:
                        continue
                    p = a.believed_in_world(oid)
                    true = w.scene.pose(oid)[:3, 3]
                    self.beliefs.append((t, a.name, obj.name, *p, *true, float(np.linalg.norm(p - true))))

    def event(self, agent: str, ev, name) -> None:
        self.events.append((float(ev.time), agent, str(getattr(ev.kind, "value", ev.kind)), name))
