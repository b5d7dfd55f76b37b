"""Scripted events of a scenario: actions at a time or when a condition first holds.

An entry is a dict: ``{"at": 2.0, "do": "move", ...}`` or ``{"when": {"arrived": "bob"},
"delay": 0.5, "do": "look", ...}``. Actions (``do``):

- ``move``: ``object``, ``to`` [x, y, z] (m), optional ``heading_deg``
- ``remove``: ``object``
- ``add``: ``object`` (name), ``shape``, ``position``, the shape's size keys, and optionally one
  orientation (``heading_deg``, ``quaternion``, ``rpy_deg``), ``scale`` (mesh) and ``colour``
- ``walk``: ``agent``, ``to`` [x, y], optional ``speed`` (m/s), ``heading_deg`` at arrival
- ``look``: ``agent``, ``target`` (object or agent name), or ``direction_deg`` [azimuth, elevation]
  of the chest frame, deg
- ``reach``: ``agent``, ``target``, optional ``hand``
- ``pick_up``: ``agent``, ``target``, optional ``hand`` (reach, grasp, lift: docs/grasping.md)
- ``drink``: ``agent`` (the glass it holds to the mouth and back)
- ``put_down``: ``agent``, ``place`` (an [x, y, z] world point for the object's base, or the name of
  a surface object)
- ``attention``: ``agent``, ``level``
- ``sound``: ``level_db`` (dB SPL at 1 m), ``duration`` (s), and ``source`` (object or agent name) or
  ``position`` [x, y, z]; optional ``kind`` (speech, impact, footstep, other)
- ``say``: ``agent`` speaks for ``duration`` s (speech, ``level_db`` default 60 dB at 1 m)

Conditions (``when``): ``{"arrived": AGENT}`` (its walk ended), ``{"reach_done": AGENT}`` (its
latest reach request ended), ``{"phase": [AGENT, PHASE]}`` (its current reach entered PHASE).
"""

from __future__ import annotations

import math

import numpy as np

from ..validate import WORLD_LIMIT_M, check_name

ACTIONS = {
    "move": ({"object", "to"}, {"heading_deg"}),
    "remove": ({"object"}, set()),
    "add": (
        {"object", "shape", "position"},
        {"radius", "height", "extents", "p0", "p1", "path", "heading_deg", "quaternion", "rpy_deg", "scale", "colour"},
    ),
    "walk": ({"agent", "to"}, {"speed", "heading_deg"}),
    "look": ({"agent"}, {"target", "direction_deg"}),
    "reach": ({"agent", "target"}, {"hand"}),
    "pick_up": ({"agent", "target"}, {"hand"}),
    "drink": ({"agent"}, set()),
    "put_down": ({"agent", "place"}, set()),
    "attention": ({"agent", "level"}, set()),
    "sound": ({"level_db", "duration"}, {"source", "position", "kind"}),
    "say": ({"agent", "duration"}, {"level_db"}),
    "vision": ({"state"}, {"agent"}),  # off: lights out (every agent), or a blindfold (one agent)
    "fall": ({"object"}, {"heading_deg", "level_db"}),  # it topples over (toward heading_deg) with a clatter
}
CONDITIONS = ("arrived", "reach_done", "phase")
SPEECH_DB = 60.0  # conversational speech at 1 m, dB SPL
SOUND_KINDS = ("speech", "impact", "footstep", "other")


def check_entry(entry: dict, where: str = "event") -> dict:
    """Validate one script entry; ``ValueError`` names the bad key or value and ``where``."""
    if not isinstance(entry, dict):
        raise ValueError(f"{where}: an event must be a table, got {entry!r}")
    keys = set(entry)
    do = entry.get("do")
    if not isinstance(do, str) or do not in ACTIONS:
        raise ValueError(f"{where}: unknown action do = {do!r}; known: {', '.join(ACTIONS)}")
    required, optional = ACTIONS[do]
    timing = {"at", "when", "delay"}
    missing = required - keys
    if missing:
        raise ValueError(f"{where}: action {do!r} needs key(s) {', '.join(sorted(missing))}")
    unknown = keys - required - optional - timing - {"do"}
    if do == "look" and "direction" in unknown:
        raise ValueError(f"{where}: look takes direction_deg = [azimuth, elevation] (degrees), not 'direction'")
    if unknown:
        raise ValueError(f"{where}: unknown key(s) {', '.join(sorted(unknown))} for action {do!r}")
    if ("at" in entry) == ("when" in entry):
        raise ValueError(f"{where}: give exactly one of 'at' or 'when'")
    if "at" in entry:
        at = entry["at"]
        if not _is_finite(at) or at < 0:
            raise ValueError(f"{where}: at = {at!r} must be a non-negative time in seconds")
    if "delay" in entry:
        d = entry["delay"]
        if not _is_finite(d) or d < 0:
            raise ValueError(f"{where}: delay = {d!r} must be a non-negative time in seconds")
    if "when" in entry:
        w = entry["when"]
        arg = next(iter(w.values())) if isinstance(w, dict) and len(w) == 1 else None
        if (
            not isinstance(w, dict)
            or len(w) != 1
            or next(iter(w)) not in CONDITIONS
            or not (
                _is_name(arg)
                if "phase" not in w
                else isinstance(arg, (list, tuple)) and len(arg) == 2 and all(map(_is_name, arg))
            )
        ):
            raise ValueError(
                f"{where}: when = {w!r} must be one of {{arrived = AGENT}}, "
                f"{{reach_done = AGENT}}, {{phase = [AGENT, PHASE]}}"
            )
    if do == "look" and ("target" in entry) == ("direction_deg" in entry):
        raise ValueError(f"{where}: look needs exactly one of 'target' or 'direction_deg'")
    for k, v in entry.items():  # value types, so that a bad value fails here and not mid-run
        if k in _NAMES and not _is_name(v):
            raise ValueError(f"{where}: {k} = {v!r} must be a non-empty string")
        n = 2 if (k == "to" and do == "walk") else _VECTORS.get(k)
        if n is not None and not (isinstance(v, (list, tuple)) and len(v) == n and all(map(_is_finite, v))):
            raise ValueError(f"{where}: {k} = {v!r} must be {n} finite numbers")
        if k in _NUMBERS and not (_is_finite(v) and (k == "heading_deg" or v > 0)):
            raise ValueError(f"{where}: {k} = {v!r} must be a finite{'' if k == 'heading_deg' else ' positive'} number")
        if k in _PLACES and any(abs(x) > WORLD_LIMIT_M for x in v):
            raise ValueError(
                f"{where}: {k} = {v!r} must lie within {WORLD_LIMIT_M:g} m of the origin on every "
                f"axis (the world size limit)"
            )
    if "direction_deg" in entry and not -90.0 <= entry["direction_deg"][1] <= 90.0:
        raise ValueError(
            f"{where}: direction_deg = {entry['direction_deg']!r}: the elevation (second value) must "
            f"be within -90..90 deg"
        )
    if do in ("sound", "say"):
        if do == "sound" and ("source" in entry) == ("position" in entry):
            raise ValueError(f"{where}: sound needs exactly one of 'source' or 'position'")
        _check_level(where, entry.get("level_db", 0.0))
        if entry.get("kind", "other") not in SOUND_KINDS:
            raise ValueError(f"{where}: kind = {entry.get('kind')!r} must be one of {', '.join(SOUND_KINDS)}")
    if do == "vision" and entry["state"] not in ("on", "off"):
        raise ValueError(f"{where}: state = {entry['state']!r} must be 'on' or 'off'")
    if do == "fall":
        _check_level(where, entry.get("level_db", 75.0))
    if do == "put_down":
        pl = entry["place"]
        if not (_is_name(pl) or (isinstance(pl, (list, tuple)) and len(pl) == 3 and all(map(_is_finite, pl)))):
            raise ValueError(f"{where}: place = {pl!r} must be an object name or [x, y, z], 3 finite numbers")
        if not isinstance(pl, str) and any(abs(x) > WORLD_LIMIT_M for x in pl):
            raise ValueError(
                f"{where}: place = {pl!r} must lie within {WORLD_LIMIT_M:g} m of the origin on every "
                f"axis (the world size limit)"
            )
    if do == "add":  # the object's name becomes node and file names (already a non-empty string here)
        try:
            check_name("object", entry["object"])
        except ValueError as exc:
            raise ValueError(f"{where}: {exc}") from None
    return entry


_NAMES = {"object", "agent", "target", "shape", "hand", "level", "path", "source", "kind", "state"}
_VECTORS = {"to": 3, "position": 3, "extents": 3, "p0": 3, "p1": 3, "direction_deg": 2, "quaternion": 4, "rpy_deg": 3}
_NUMBERS = {"speed", "heading_deg", "radius", "height", "duration"}
_PLACES = {"to", "position"}  # world coordinates (move, walk, add): within WORLD_LIMIT_M


def _is_name(v) -> bool:
    return isinstance(v, str) and bool(v)


def _check_level(where: str, level) -> None:
    """A sound level of a script entry: finite, within -20..160 dB SPL at 1 m."""
    if not _is_finite(level) or not -20.0 <= level <= 160.0:
        raise ValueError(f"{where}: level_db = {level!r} must be a level within -20..160 dB SPL at 1 m")


def _is_finite(v) -> bool:
    if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)):
        return False
    try:
        return math.isfinite(v)
    except OverflowError:  # an int beyond float range
        return False


class Script:
    def __init__(self, world):
        self.world = world
        self.entries: list[dict] = []
        self._fired: list[bool] = []
        self._armed: list[float | None] = []  # when a 'when' condition first held (+ delay)

    def add(self, entry: dict, where: str = "event") -> None:
        check_entry(entry, where)
        self.entries.append(dict(entry))
        self._fired.append(False)
        self._armed.append(None)

    def at(self, time: float, do: str, **kw) -> None:
        self.add({"at": time, "do": do, **kw})

    def when(self, condition: dict, do: str, delay: float = 0.0, **kw) -> None:
        self.add({"when": condition, "delay": delay, "do": do, **kw})

    def _holds(self, cond: dict) -> bool:
        ((kind, arg),) = cond.items()
        w = self.world
        if kind == "arrived":
            a = w.agent(arg)
            return a.arrived
        if kind == "reach_done":
            a = w.agent(arg)
            return bool(a.requests) and a.requests[-1].done
        if kind == "phase":
            a = w.agent(arg[0])
            return bool(a.requests) and any(p.value == arg[1] for _, p in a.requests[-1].timeline)
        return False

    def run_due(self, t: float) -> None:
        for i, e in enumerate(self.entries):
            if self._fired[i]:
                continue
            if "at" in e:
                due = t >= float(e["at"]) - 1e-9
            else:
                if self._armed[i] is None and self._holds(e["when"]):
                    self._armed[i] = t + float(e.get("delay", 0.0))
                armed = self._armed[i]
                due = armed is not None and t >= armed - 1e-9
            if due:
                self._fired[i] = True
                self._do(e)

    def _do(self, e: dict) -> None:
        w = self.world
        do = e["do"]
        if do == "move":
            w.move_object(e["object"], e["to"], e.get("heading_deg"))
        elif do == "remove":
            w.remove_object(e["object"])
        elif do == "add":
            size = {
                k: e[k]
                for k in (
                    "radius",
                    "height",
                    "extents",
                    "p0",
                    "p1",
                    "path",
                    "quaternion",
                    "rpy_deg",
                    "scale",
                    "colour",
                    "heading_deg",
                )
                if k in e
            }
            w.add_object(e["object"], e["shape"], position=e["position"], **size)
        elif do == "walk":
            a = w.agent(e["agent"])
            h = e.get("heading_deg")
            a.walk_to(e["to"], speed=e.get("speed", 1.2), heading=None if h is None else np.radians(h))
        elif do == "look":
            a = w.agent(e["agent"])
            if "direction_deg" in e:
                a.look_at(direction=tuple(np.radians(v) for v in e["direction_deg"]))
            else:
                a.look_at(e["target"])
        elif do == "reach":
            w.agent(e["agent"]).reach(e["target"], e.get("hand"))
        elif do == "pick_up":
            w.agent(e["agent"]).pick_up(e["target"], e.get("hand"))
        elif do == "drink":
            w.agent(e["agent"]).drink()
        elif do == "put_down":
            pl = e["place"]
            w.agent(e["agent"]).put_down(pl if isinstance(pl, str) else tuple(float(v) for v in pl))
        elif do == "attention":
            w.agent(e["agent"]).attention = e["level"]
        elif do == "sound":
            w.emit_sound(
                e["level_db"],
                e["duration"],
                source=e.get("source"),
                position=e.get("position"),
                kind=e.get("kind", "other"),
            )
        elif do == "say":
            w.agent(e["agent"])  # a known agent
            w.emit_sound(e.get("level_db", SPEECH_DB), e["duration"], source=e["agent"], kind="speech")
        elif do == "vision":
            w.set_vision(e["state"] == "on", agent=e.get("agent"))
        elif do == "fall":
            kw = {"level_db": e["level_db"]} if "level_db" in e else {}
            w.knock_over(e["object"], heading_deg=e.get("heading_deg", 0.0), **kw)
