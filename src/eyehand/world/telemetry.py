"""Telemetry: a tidy per-tick record of every agent, object poses, and the event stream.

``rows`` (one per agent per tick): ``time, agent, phase, attention, target, hand_x..z`` (right-hand
palm point, world m), ``lhand_x..z``, ``gaze_x..z`` (unit line of sight, world),
``hand_to_grasp_m`` (true distance of the reaching hand to the target's grasp point, empty when not
reaching), ``aperture_r``, ``aperture_l`` (grip aperture of each hand, m: docs/grasping.md), ``held``
(the objects in the agent's hands, ``;``-separated, empty when none) and one ``q_<joint>`` column per joint (rad). ``beliefs`` (every ``beliefs_every`` ticks,
one per agent per remembered object): ``time, agent, object, believed_x..z, true_x..z, error_m``.
Object poses per tick are kept for the glTF export.
"""

from __future__ import annotations

import numpy as np


class Telemetry:
    """A world listener (``on_tick``, ``on_event``) that keeps the run's tidy tables."""

    COLUMNS = (
        "time",
        "agent",
        "phase",
        "attention",
        "target",
        "hand_x",
        "hand_y",
        "hand_z",
        "lhand_x",
        "lhand_y",
        "lhand_z",
        "gaze_x",
        "gaze_y",
        "gaze_z",
        "hand_to_grasp_m",
        "aperture_r",
        "aperture_l",
        "held",
    )
    BELIEF_COLUMNS = (
        "time",
        "agent",
        "object",
        "believed_x",
        "believed_y",
        "believed_z",
        "true_x",
        "true_y",
        "true_z",
        "error_m",
    )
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

    def on_tick(self, world) -> None:
        self.record(world.time)

    def on_event(self, agent: str, ev, name) -> None:
        self.events.append((float(ev.time), agent, str(getattr(ev.kind, "value", ev.kind)), name))

    def record(self, t: float) -> None:
        w = self.world
        referee = w.referee
        tick = len(self.times)
        self.times.append(t)
        for o in w.scene.objects:
            if o.owner is None:
                self.object_poses.setdefault(o.name, {})[tick] = w.scene.pose(o.object_id)
        for a in w.agents.values():
            r = a.active_request or (a.requests[-1] if a.requests else None)
            phase = "idle" if r is None else r.phase_at(t)
            target = r.target if r is not None else ""
            e = None if r is None else referee.grasp_error(a, r)
            err = float("nan") if e is None else e
            hr = a.hand_point_in_world("right")
            hl = a.hand_point_in_world("left")
            g = a.eye2world[:3, 1]
            held = ";".join(str(w.name_of(i)) for _, i in sorted(a.state.held.items()))
            ap = a.state.aperture
            self.rows.append((t, a.name, phase, a.attention, target, *hr, *hl, *g, err, ap["right"], ap["left"], held))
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
                    true = referee.true_position(oid)
                    self.beliefs.append((t, a.name, obj.name, *p, *true, float(np.linalg.norm(p - true))))
