"""Telemetry: a tidy per-tick record of every agent, and the event stream.

Columns (one row per agent per tick): ``time, agent, phase, attention, hand_x, hand_y, hand_z``
(right-hand palm point, world m), ``lhand_x..z``, ``gaze_x, gaze_y, gaze_z`` (unit line of sight,
world), one ``q_<joint>`` column per joint (rad). Beliefs: one row per agent per remembered object
per tick in ``beliefs``: ``time, agent, object, believed_x..z, true_x..z, error_m``.
"""
from __future__ import annotations

import numpy as np


class Telemetry:
    def __init__(self, world, beliefs_every: int = 6):
        self.world = world
        self.beliefs_every = int(beliefs_every)
        self.rows: list[tuple] = []
        self.q_rows: list[np.ndarray] = []
        self.beliefs: list[tuple] = []
        self.events: list[tuple] = []

    def record(self, t: float) -> None:
        w = self.world
        for a in w.agents.values():
            r = a.controller.active
            phase = r.phase.value if r is not None and r.phase is not None else "idle"
            hr = a.hand_point_in_world("right")
            hl = a.hand_point_in_world("left")
            g = a.eye2world[:3, 1]
            self.rows.append((t, a.name, phase, a.attention_level, *hr, *hl, *g))
            self.q_rows.append(a.q.copy())
            if w.steps % self.beliefs_every == 0:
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

    COLUMNS = ("time", "agent", "phase", "attention", "hand_x", "hand_y", "hand_z",
               "lhand_x", "lhand_y", "lhand_z", "gaze_x", "gaze_y", "gaze_z")
    BELIEF_COLUMNS = ("time", "agent", "object", "believed_x", "believed_y", "believed_z",
                      "true_x", "true_y", "true_z", "error_m")
