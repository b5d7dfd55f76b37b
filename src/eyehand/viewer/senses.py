"""Sounds, what the agents heard, and touches, drawn in the viewer (live and replay).

Both viewers turn the rows of :class:`eyehand.world.telemetry.SenseLog` (live: drained from a
listener on the world; replay: ``senses.csv``) into marks with :func:`marks_from_rows` and draw
them with :class:`SenseMarks`, whose drawing at a time ``t`` depends only on ``t`` (a replay can
seek). Every mark is a viser primitive (a flat ring mesh, line segments, icospheres):

- a **sound**: a flat ring at the source that grows from ``RING_START_M`` to ``RING_END_M`` and
  fades out over the sound's duration (at least ``RING_MIN_S``, so a short clink is seen), coloured
  by the sound's kind;
- a **heard** sound (the selected agent's): a line from the agent's ears to where it heard the
  sound and a small ball there, shown for ``HEARD_SHOW_S``; a line apart from the ring is the
  localisation error;
- a **touch** (every agent's): a ball at the touched point, green when the agent expected the
  object there, red when not, shown for ``TOUCH_SHOW_S``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

RING_START_M = 0.05
RING_END_M = 0.40
RING_MIN_S = 0.6  # a ring lasts the sound's duration, but at least this long
RING_OPACITY = 0.85
HEARD_SHOW_S = 1.0
TOUCH_SHOW_S = 3.0
TOUCH_RADIUS_M = 0.015
HEARD_RADIUS_M = 0.02
SOUND_COLORS = {
    "impact": (255, 150, 30),
    "speech": (60, 120, 255),
    "footstep": (140, 140, 140),
    "other": (170, 60, 200),
}
TOUCH_EXPECTED = (40, 180, 70)
TOUCH_UNEXPECTED = (230, 30, 30)
PARTIAL_COLOR = (255, 200, 0)
"""Memory ghosts of beliefs in the ``partial`` state (seen with the image box cut): amber wireframe."""

LEGEND = f"""**Marks**
- ring: a sound at its source (orange impact, blue speech, grey footstep, purple other), growing and
  fading over its duration (at least {RING_MIN_S:g} s)
- line + ball (selected agent's colour): from its ears to where it heard a sound
- ball, green / red: a touch the agent expected / did not expect
- translucent ghost: the selected agent's belief; amber wireframe: a belief in the *partial* state
  (last seen with its image box cut)"""


@dataclass(frozen=True)
class SoundMark:
    index: int
    onset: float
    duration: float
    p_in_world: tuple[float, float, float]
    level_db: float
    kind: str
    source: str

    @property
    def end(self) -> float:
        return self.onset + max(self.duration, RING_MIN_S)


@dataclass(frozen=True)
class HeardMark:
    agent: str
    time: float
    sound: int | None
    p_ears: tuple[float, float, float]
    p_heard: tuple[float, float, float]


@dataclass(frozen=True)
class TouchMark:
    agent: str
    time: float
    p_in_world: tuple[float, float, float]
    expected: bool
    object: str
    segment: str


def _num(v) -> float:
    """A field of a row (a float, or a CSV string; empty or None -> NaN)."""
    if v is None or v == "":
        return math.nan
    return float(v)


def _point(r: dict, a: str, b: str, c: str) -> tuple[float, float, float] | None:
    p = (_num(r.get(a)), _num(r.get(b)), _num(r.get(c)))
    return p if all(math.isfinite(v) for v in p) else None


def _bool(v) -> bool:
    return v is True or str(v).lower() == "true"


def marks_from_rows(rows) -> tuple[list[SoundMark], list[HeardMark], list[TouchMark]]:
    """Sense rows (dicts keyed by :data:`~eyehand.world.telemetry.SENSE_COLUMNS`) -> marks.
    Rows without a finite place are skipped (a touch whose point could not be found). ValueError
    for a field that is not a number where one is needed."""
    sounds, heard, touches = [], [], []
    for r in rows:
        ev = r.get("event")
        t = _num(r.get("time"))
        if not math.isfinite(t):
            continue
        p = _point(r, "x", "y", "z")
        if ev == "sound" and p is not None:
            dur, level = _num(r.get("duration_s")), _num(r.get("level_db"))
            if not (math.isfinite(dur) and dur > 0 and math.isfinite(level)):
                continue
            sounds.append(
                SoundMark(
                    int(_num(r.get("sound"))),
                    t,
                    dur,
                    p,
                    level,
                    str(r.get("kind") or "other"),
                    str(r.get("object") or ""),
                )
            )
        elif ev == "heard":
            ears, where = _point(r, "ears_x", "ears_y", "ears_z"), _point(r, "heard_x", "heard_y", "heard_z")
            if ears is None or where is None:
                continue
            s = _num(r.get("sound"))
            heard.append(HeardMark(str(r.get("agent")), t, int(s) if math.isfinite(s) else None, ears, where))
        elif r.get("segment") not in (None, "") and p is not None:  # a touch (contact or a later kind)
            touches.append(
                TouchMark(
                    str(r.get("agent")), t, p, _bool(r.get("expected")), str(r.get("object")), str(r.get("segment"))
                )
            )
    return sounds, heard, touches


def ring_mesh(segments: int = 48, inner: float = 0.85) -> tuple[np.ndarray, np.ndarray]:
    """A flat annulus in the xy plane, outer radius 1 (scaled to the ring's radius)."""
    a = np.linspace(0.0, 2.0 * np.pi, segments, endpoint=False)
    c, s = np.cos(a), np.sin(a)
    V = np.concatenate([np.stack([c, s, np.zeros_like(a)], 1), np.stack([inner * c, inner * s, np.zeros_like(a)], 1)])
    i = np.arange(segments)
    j = (i + 1) % segments
    F = np.concatenate([np.stack([i, j, segments + i], 1), np.stack([j, segments + j, segments + i], 1)])
    return V.astype(np.float32), F.astype(np.uint32)


def ring_state(mark: SoundMark, t: float) -> tuple[float, float] | None:
    """(radius m, opacity) of a sound's ring at ``t``, or None when it is not shown."""
    if not mark.onset <= t < mark.end:
        return None
    f = (t - mark.onset) / (mark.end - mark.onset)
    return RING_START_M + (RING_END_M - RING_START_M) * f, round(RING_OPACITY * (1.0 - f), 2)


class SenseMarks:
    """The sound, heard and touch marks of one viewer, under ``/senses`` in a viser scene.

    A mark's node exists only while it is shown (a long replay does not pile up hidden nodes in
    the browsers).

    ``agent_colors``: agent name -> RGB (the heard lines take the listener's colour).
    Node names: ``/senses/sound/s{index}`` (a ring), ``/senses/heard/h{n}`` (a line from the ears
    to the heard place) with ``/senses/heard/h{n}/place`` (a ball there), ``/senses/touch/t{n}``.
    """

    def __init__(self, scene, agent_colors: dict):
        self.scene = scene
        self.colors = dict(agent_colors)
        self.sounds: list[SoundMark] = []
        self.heard: list[HeardMark] = []
        self.touches: list[TouchMark] = []
        self._ring = ring_mesh()
        self.rings: dict[int, Any] = {}  # sound index -> handle
        self.lines: dict[int, Any] = {}  # heard mark number -> line handle
        self.balls: dict[int, Any] = {}  # heard mark number -> ball handle
        self.markers: dict[int, Any] = {}  # touch mark number -> handle
        self._n_heard = 0
        self._n_touch = 0
        self._heard_no: list[int] = []
        self._touch_no: list[int] = []

    def add(self, sounds, heard, touches) -> None:
        self.sounds.extend(sounds)
        for h in heard:
            self.heard.append(h)
            self._heard_no.append(self._n_heard)
            self._n_heard += 1
        for m in touches:
            self.touches.append(m)
            self._touch_no.append(self._n_touch)
            self._n_touch += 1

    def prune(self, t: float) -> None:
        """Forget the marks that ended before ``t`` (a live session keeps only what it may show)."""
        keep = [s for s in self.sounds if s.end > t]
        for s in self.sounds:
            if s.end <= t:
                _drop(self.rings, s.index)
        self.sounds = keep
        kept = [(h, n) for h, n in zip(self.heard, self._heard_no) if h.time + HEARD_SHOW_S > t]
        for n in set(self._heard_no) - {n for _, n in kept}:
            self._drop_heard(n)
        self.heard, self._heard_no = [h for h, _ in kept], [n for _, n in kept]
        kept_t = [(m, n) for m, n in zip(self.touches, self._touch_no) if m.time + TOUCH_SHOW_S > t]
        for n in set(self._touch_no) - {n for _, n in kept_t}:
            _drop(self.markers, n)
        self.touches, self._touch_no = [m for m, _ in kept_t], [n for _, n in kept_t]

    def _drop_heard(self, n: int) -> None:
        self.balls.pop(n, None)  # a child of the line: removed with it
        _drop(self.lines, n)

    def draw(self, t: float, selected: str | None) -> None:
        """Show the marks due at ``t`` (the heard lines of ``selected`` only); remove the others."""
        sc = self.scene
        for s in self.sounds:
            st = ring_state(s, t)
            h = self.rings.get(s.index)
            if st is None:  # over (or not yet): its node goes, a seek back makes it again
                _drop(self.rings, s.index)
                continue
            radius, opacity = st
            if h is None:
                self.rings[s.index] = sc.add_mesh_simple(
                    f"/senses/sound/s{s.index}",
                    *self._ring,
                    color=SOUND_COLORS.get(s.kind, SOUND_COLORS["other"]),
                    opacity=opacity,
                    side="double",
                    scale=radius,
                    position=s.p_in_world,
                    cast_shadow=False,
                    receive_shadow=False,
                )
                continue
            if abs(float(np.max(h.scale)) - radius) > 1e-4:
                h.scale = radius
            if h.opacity != opacity:
                h.opacity = opacity
        for m, n in zip(self.heard, self._heard_no):
            on = m.agent == selected and m.time <= t < m.time + HEARD_SHOW_S
            line = self.lines.get(n)
            if line is None:
                if not on:
                    continue
                color = self.colors.get(m.agent, (0, 0, 0))
                self.lines[n] = sc.add_line_segments(
                    f"/senses/heard/h{n}", np.array([[m.p_ears, m.p_heard]]), colors=color, thickness=0.008
                )
                self.balls[n] = sc.add_icosphere(
                    f"/senses/heard/h{n}/place", radius=HEARD_RADIUS_M, color=color, position=m.p_heard
                )
                continue
            if not on:
                self._drop_heard(n)
        for tm, n in zip(self.touches, self._touch_no):
            on = tm.time <= t < tm.time + TOUCH_SHOW_S
            h = self.markers.get(n)
            if h is None:
                if on:
                    self.markers[n] = sc.add_icosphere(
                        f"/senses/touch/t{n}",
                        radius=TOUCH_RADIUS_M,
                        color=TOUCH_EXPECTED if tm.expected else TOUCH_UNEXPECTED,
                        position=tm.p_in_world,
                    )
                continue
            if not on:
                _drop(self.markers, n)

    def shown(self, t: float) -> list[str]:
        """One line per mark shown at ``t`` for the status panel (plain text, to be escaped)."""
        out = []
        for s in self.sounds:
            if ring_state(s, t) is not None:
                out.append(f"sound: {s.kind} {s.source or '-'} {s.level_db:.0f} dB")
        for m in self.touches:
            if m.time <= t < m.time + TOUCH_SHOW_S:
                out.append(f"touch: {m.agent} {m.segment} on {m.object} ({'expected' if m.expected else 'unexpected'})")
        return out


def _drop(nodes: dict, key) -> None:
    """Remove the viewer node under ``key`` (if there is one) and forget it."""
    h = nodes.pop(key, None)
    if h is not None:
        h.remove()
