"""Commands from the browser to the simulation thread.

GUI callbacks run on viser's threads; they never touch the world. They put a :class:`Command`
into a :class:`CommandQueue`, and the simulation thread executes the queue between ticks. Every
argument a client sends is checked again there (a client may send any value for a dropdown): a
name must be one of the names the page offers, a position must be finite and inside the limits.
"""

from __future__ import annotations

import math
import queue
from dataclasses import dataclass

from ..validate import show_value

KINDS = frozenset(
    {
        "pause",  # (bool,)
        "connected",  # () a browser connected (the first one starts a waiting run)
        "step",  # ()
        "speed",  # (float,)
        "select",  # (agent name,)
        "target",  # (object name,)  the object dropdown: where the gizmo sits
        "gizmo",  # (bool,) show the drag gizmo
        "drag",  # ("start" | "end",)
        "move",  # ((x, y, z),) the gizmo's position for the current target object
        "reach",  # (agent, object)
        "look",  # (agent, object)
        "forget",  # (agent,)
        "raw",  # (bool,) raw codec bytes in the false-colour image
        "seek",  # (time,) replay only
        "play",  # (bool,) replay only
    }
)

MOVE_LIMITS = ((-50.0, 50.0), (-50.0, 50.0), (0.0, 10.0))
"""Where a dragged object may go, world metres (x, y, z): inside the bar, above the floor."""


@dataclass(frozen=True)
class Command:
    kind: str
    args: tuple = ()


class CommandQueue:
    """Bounded, thread-safe FIFO of commands (a flooding client loses commands, not memory)."""

    def __init__(self, maxsize: int = 1000):
        self._q: queue.Queue = queue.Queue(maxsize=maxsize)
        self.dropped = 0

    def put(self, kind: str, *args) -> bool:
        if kind not in KINDS:
            raise ValueError(f"unknown viewer command {kind!r}; known: {', '.join(sorted(KINDS))}")
        try:
            self._q.put_nowait(Command(kind, tuple(args)))
            return True
        except queue.Full:
            self.dropped += 1
            return False

    def drain(self) -> list[Command]:
        out = []
        while True:
            try:
                out.append(self._q.get_nowait())
            except queue.Empty:
                return out


def checked_name(value, allowed, what: str) -> str:
    """``value`` if it is one of ``allowed`` (strings), else ValueError naming it."""
    if not isinstance(value, str) or value not in allowed:
        raise ValueError(f"{what} {show_value(value)} is not one of {(', '.join(sorted(allowed)) or '(none)')[:200]}")
    return value


def checked_position(value, limits=MOVE_LIMITS) -> tuple[float, float, float]:
    """A finite (x, y, z) clipped into ``limits``; ValueError naming a bad value."""
    try:
        p = tuple(float(v) for v in value)
    except (TypeError, ValueError):
        raise ValueError(f"position must be three numbers, got {show_value(value)}") from None
    if len(p) != 3 or not all(math.isfinite(v) for v in p):
        raise ValueError(f"position must be three finite numbers, got {show_value(value)}")
    x, y, z = (min(max(v, lo), hi) for v, (lo, hi) in zip(p, limits))
    return float(x), float(y), float(z)


def checked_number(value, lo: float, hi: float, what: str) -> float:
    """A finite number clipped into [lo, hi]; ValueError naming a bad value."""
    if isinstance(value, bool):
        raise ValueError(f"{what} must be a number, got {show_value(value)}")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{what} must be a number, got {show_value(value)}") from None
    if not math.isfinite(v):
        raise ValueError(f"{what} must be finite, got {show_value(value)}")
    return min(max(v, lo), hi)
