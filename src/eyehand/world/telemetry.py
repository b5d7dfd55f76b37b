"""Telemetry: a tidy per-tick record of every agent, object poses, and the event stream.

``rows`` (one per agent per tick): ``time, agent, phase, attention, target, hand_x..z`` (right-hand
palm point, world m), ``lhand_x..z``, ``gaze_x..z`` (unit line of sight, world),
``hand_to_grasp_m`` (true distance of the reaching hand to the target's grasp point, empty when not
reaching), ``aperture_r``, ``aperture_l`` (grip aperture of each hand, m: docs/grasping.md), ``held``
(the objects in the agent's hands, ``;``-separated, empty when none) and one ``q_<joint>`` column per joint (rad). ``beliefs`` (every ``beliefs_every`` ticks,
one per agent per remembered object): ``time, agent, object, believed_x..z, true_x..z, error_m,
state, layer`` (``state``: the belief's visibility after the last look, ``seen``, ``partial``,
``occluded``...: :class:`eyehand.memory.base.Visibility`; ``layer``: the first memory layer holding it).
``senses`` (:class:`SenseLog`, ``senses.csv``): the sounds, what each agent heard and its touches, one
row per event at the tick it happens. Object poses per tick are kept for the glTF export.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from ..transforms import apply
from ..types import Side

SENSE_COLUMNS = (
    "time",
    "agent",
    "event",
    "object",
    "sound",
    "x",
    "y",
    "z",
    "heard_x",
    "heard_y",
    "heard_z",
    "ears_x",
    "ears_y",
    "ears_z",
    "azimuth",
    "elevation",
    "distance_m",
    "level_db",
    "duration_s",
    "kind",
    "segment",
    "depth_m",
    "expected",
    "confused",
    "heard_by",
)
"""Columns of ``senses.csv``; a row fills those its event has (the others are empty):

- ``sound`` (``agent`` empty; at its onset): ``object`` the source ("" for none), ``sound`` its
  index in the world's sound list, ``x..z`` where it sounds (world m), ``level_db`` at 1 m (dB SPL),
  ``duration_s``, ``kind``, ``heard_by`` how many agents heard it (at least once, by the end);
- ``heard`` (one per localisation of a sound by an agent): ``sound``, ``object`` the source,
  ``x..z`` the true source place, ``heard_x..z`` where the agent heard it (world m, its
  localisation errors included), ``ears_x..z`` its ears (the eyes' midpoint) at that moment,
  ``azimuth``, ``elevation`` (rad, head frame, as heard), ``distance_m`` (as heard), ``level_db``
  at the ears, ``kind``, ``confused`` (a front-back confusion: the referee's record);
- ``contact`` (an arm stopped against something): ``object``, ``segment`` of the agent's body,
  ``x..z`` the touched point on the object's surface (world m, at the stopped posture),
  ``depth_m`` how far the unguarded movement would have gone in, ``expected``;
- ``touch`` (what a hand felt, the touch sense that feeds memory): ``object``, ``segment``,
  ``x..z`` the felt place (empty for an object too big to be felt whole), ``kind`` how (``guard``
  or ``grasp``), ``expected`` true.

A sound is heard or not per agent: it was when that agent has a ``heard`` row with its index.
"""

SenseFields = Callable[["SenseLog", str, object, "str | None"], dict]


def heard_fields(log: SenseLog, agent: str, ev, name: str | None) -> dict:
    """A :class:`~eyehand.world.agent.HeardEvent`: the agent's latest auditory observation
    (``Agent.heard``), matched to the sound it localises."""
    a = log.world.agents[agent]
    row: dict = {"object": name or ""}
    n = len(a.heard)
    if n <= log.heard_seen.get(agent, 0):  # the agent's list is full: no observation to read
        return row
    log.heard_seen[agent] = n
    obs, p_heard = a.heard[-1]
    i = log.match_sound(obs)
    ears = a.eye2world[:3, 3]
    row.update(
        sound=i,
        heard_x=float(p_heard[0]),
        heard_y=float(p_heard[1]),
        heard_z=float(p_heard[2]),
        ears_x=float(ears[0]),
        ears_y=float(ears[1]),
        ears_z=float(ears[2]),
        azimuth=float(obs.azimuth),
        elevation=float(obs.elevation),
        distance_m=float(obs.distance),
        level_db=float(obs.level_db),
        kind=obs.kind,
        confused=bool(obs.front_back_confused),
    )
    if i is not None:
        p = log.world.sounds.sounds[i].p_in_world
        row.update(x=p[0], y=p[1], z=p[2])
        log.heard_by(i, agent)
    return row


def touch_fields(log: SenseLog, agent: str, ev, name: str | None) -> dict:
    """A touch (:class:`~eyehand.world.contacts.ContactEvent`, or any event with ``segment``,
    ``object_id``, ``depth_m``, ``expected`` and optionally ``p_in_world``). Without
    ``p_in_world`` the touched point is found at the end of the tick, at the stopped posture."""
    row: dict = {
        "object": name or "",
        "segment": str(ev.segment),
        "depth_m": float(ev.depth_m),
        "expected": bool(ev.expected),
    }
    p = getattr(ev, "p_in_world", None)
    if p is not None:
        row.update(x=float(p[0]), y=float(p[1]), z=float(p[2]))
    else:
        log.pending_touches.append((log.next_row, agent, str(ev.segment), int(ev.object_id)))
    return row


def felt_fields(log: SenseLog, agent: str, ev, name: str | None) -> dict:
    """What a hand felt (:class:`~eyehand.world.agent.TouchEvent`, the touch sense): the felt place
    (empty for an object too big to be felt whole), the hand segment, and how (``guard``/``grasp``)."""
    row: dict = {"object": name or "", "segment": str(ev.segment), "kind": str(ev.how), "expected": True}
    if ev.felt_at is not None:
        row.update(x=float(ev.felt_at[0]), y=float(ev.felt_at[1]), z=float(ev.felt_at[2]))
    return row


SENSE_EVENTS: dict[str, SenseFields] = {
    "heard": heard_fields,
    "contact": touch_fields,
    "touch": felt_fields,
}
"""Listener events that go to ``senses.csv``, by their kind, with the function that makes their
row's fields. A new kind of sense event is one line here (a touch observation with the
ContactEvent fields: ``"touch": touch_fields``)."""


class SenseLog:
    """A world listener that keeps the run's sounds, what each agent heard and its touches
    (:data:`SENSE_COLUMNS`); ``rows`` are tuples in that order (None for an empty field).

    Parameters
    ----------
    world : World
    """

    def __init__(self, world):
        self.world = world
        self.rows: list = []
        self.heard_seen: dict[str, int] = {}  # agent -> len(agent.heard) already read
        self.pending_touches: list[tuple[int, str, str, int]] = []  # (row, agent, segment, object id)
        self._n_sounds = 0
        self._sound_row: dict[int, int] = {}  # sound index -> its row
        self._listeners: dict[int, set[str]] = {}  # sound index -> agents that heard it
        self._active: list[int] = []  # sounds not yet over
        self._base = 0  # rows dropped by drain() before self.rows[0]

    # ------------------------------------------------------------------ listener
    def on_event(self, agent: str, ev, name) -> None:
        kind = str(getattr(ev.kind, "value", ev.kind))
        make = SENSE_EVENTS.get(kind)
        if make is None:
            return
        self._sync_sounds()
        fields = make(self, agent, ev, name)
        self._add(float(ev.time), agent, kind, fields)

    def on_tick(self, world) -> None:
        self._sync_sounds()
        if self._active:
            t = world.time
            sounds = world.sounds.sounds
            self._active = [i for i in self._active if sounds[i].onset > t or sounds[i].active(t)]
        if self.pending_touches:
            for row, agent, segment, oid in self.pending_touches:
                p = self.touch_point(agent, segment, oid)
                if p is not None and row >= self._base:
                    r = list(self.rows[row - self._base])
                    r[5:8] = (float(p[0]), float(p[1]), float(p[2]))
                    self.rows[row - self._base] = tuple(r)
            self.pending_touches.clear()

    # ------------------------------------------------------------------ helpers
    @property
    def next_row(self) -> int:
        """The number the next row gets (counting the drained rows too)."""
        return self._base + len(self.rows)

    def _add(self, t: float, agent: str, kind: str, fields: dict) -> int:
        self.rows.append(tuple({"time": t, "agent": agent, "event": kind, **fields}.get(c) for c in SENSE_COLUMNS))
        return self._base + len(self.rows) - 1

    def _sync_sounds(self) -> None:
        sounds = self.world.sounds.sounds
        for i in range(self._n_sounds, len(sounds)):
            s = sounds[i]
            p = s.p_in_world
            self._sound_row[i] = self._add(
                s.onset,
                "",
                "sound",
                dict(
                    object=s.source,
                    sound=i,
                    x=p[0],
                    y=p[1],
                    z=p[2],
                    level_db=s.level_db,
                    duration_s=s.duration,
                    kind=s.kind,
                    heard_by=0,
                ),
            )
            self._active.append(i)
        self._n_sounds = len(sounds)

    def match_sound(self, obs) -> int | None:
        """Index of the sound an auditory observation localises: sounding at its time, from the
        same source and of the same kind (the latest such one)."""
        sounds = self.world.sounds.sounds
        for i in reversed(self._active):
            s = sounds[i]
            if s.source_id == obs.source_id and s.source == obs.source and s.kind == obs.kind and s.active(obs.time):
                return i
        return None

    def heard_by(self, sound: int, agent: str) -> None:
        who = self._listeners.setdefault(sound, set())
        who.add(agent)
        row = self._sound_row.get(sound)
        if row is not None and row >= self._base:
            r = list(self.rows[row - self._base])
            r[-1] = len(who)
            self.rows[row - self._base] = tuple(r)

    def touch_point(self, agent: str, segment: str, object_id: int) -> np.ndarray | None:
        """The point of ``object_id``'s surface nearest the agent's arm ``segment`` (``forearm_r``,
        ...) at its current posture, world m; None for a segment that is not an arm's or an
        object no longer in the scene."""
        from ..body import shoulder2world
        from ..collision import ARM_SEGMENTS, Obstacles, arm_capsules, closest_contacts

        w = self.world
        base, _, suffix = segment.rpartition("_")
        if base not in ARM_SEGMENTS or suffix not in ("r", "l") or object_id not in w.scene:
            return None
        a = w.agents[agent]
        side: Side = "right" if suffix == "r" else "left"
        chain = a.model.arm_chain(side)
        P0, P1, R = arm_capsules(a.model, side, shoulder2world(a.model, a.frames2world, side), a.q[chain.joint_indices])
        k = ARM_SEGMENTS.index(base)
        c = closest_contacts(P0[k : k + 1], P1[k : k + 1], R[k : k + 1], Obstacles.from_scene(w.scene, ids=[object_id]))
        return None if c.index[0] < 0 else c.point_on_obstacle[0].copy()

    def drain(self) -> list:
        """The rows so far, removed from the log (a live viewer's reader); touches still waiting
        for their point stay until the tick ends, so drain after a tick."""
        rows = self.rows
        self._base += len(rows)
        self.rows = []
        return rows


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
        "state",
        "layer",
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
        self.sense_log = SenseLog(world)

    def extra_tables(self) -> dict[str, tuple[tuple, list]]:
        """Tables besides telemetry, beliefs and events, for the run folder: file -> (header, rows)."""
        return {"senses.csv": (SENSE_COLUMNS, self.sense_log.rows)}

    def on_tick(self, world) -> None:
        self.sense_log.on_tick(world)
        self.record(world.time)

    def on_event(self, agent: str, ev, name) -> None:
        self.events.append((float(ev.time), agent, str(getattr(ev.kind, "value", ev.kind)), name))
        self.sense_log.on_event(agent, ev, name)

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
                    b = a.memory.believed(oid)
                    if b is None:
                        continue
                    p = apply(a.state.eye2world, b.p_in_view)  # Agent.believed_in_world, the belief at hand
                    true = referee.true_position(oid)
                    state = str(getattr(b.visibility, "value", b.visibility))
                    err = float(np.linalg.norm(p - true))
                    self.beliefs.append((t, a.name, obj.name, *p, *true, err, state, b.source))
