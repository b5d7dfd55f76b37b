"""The senses port: everything the reach policy may read, and nothing else.

The policy gets no back-reference to the world. It reads the time, what the eyes see now, the
memory (a complete :class:`~eyehand.memory.base.MemoryModel`), object names, and the body sense:
proprioception and the efference copy of its own motor plans. Hearing and touch feed the same
memory (docs/hearing.md, docs/touch.md); the latest touch and whether the eyes can see are in the
body sense.
"""

from __future__ import annotations

from typing import NamedTuple, Protocol

import numpy as np

from ..memory.base import MemoryModel
from ..types import Side
from ..vision.observation import Observation


class BodySense(NamedTuple):
    """What the agent knows of its own body and of the movements it planned (immutable; a named
    tuple because one is built per reaching agent per tick).

    Attributes
    ----------
    eye2world, root2world : ndarray (4, 4)
        The view frame (the memory's frame) and the body root, world metres.
    dominant_hand : {"right", "left"}
    gaze_settled : bool
        No gaze shift under way or pending.
    gaze_settled_at : float or None
        When the latest gaze shift ended, s (None while one is under way).
    gaze_onset : float or None
        Saccade onset of the gaze shift asked for last (pending or started), s.
    gaze_landed_at : float or None
        When the eyes landed at the end of that shift's saccade, s (None while it is pending or
        the eyes are in flight).
    gaze_latency : float
        Saccade latency, s (a new gaze request starts its saccade this much later).
    gaze_in_chest : tuple (azimuth, elevation)
        The line of sight now in the chest frame, rad.
    arm_plan : tuple (t0, duration) or None
        The arm trajectory under way or last planned, s.
    goal_status : str or None
        The solver's status for the arm's current goal (``reached``, ``out_of_reach``, ...).
    goal_foveal : bool
        That goal came from a foveal look (not the peripheral box centre).
    plan_miss_m : float or None
        How far from that goal the arm's planned end posture would put the palm, with the trunk as
        it is now (m; the efference copy: a trunk that turned under the shoulder shows here).
    spine_planned : bool
        A trunk (lean) trajectory exists.
    spine_plan_end : float or None
        When it ends, s.
    held : tuple of (side, object id)
        What each hand holds (touch): empty when the hands are free.
    grasp_result : str or None
        How the latest grasp felt: ``held`` (the object is in the hand), ``held_by_other`` (another
        hand grips it), ``missed`` (the hand closed on nothing), None before any.
    last_touch : tuple (time, object id, side) or None
        The latest touch of a hand (docs/touch.md): when, what it touched, which hand.
    vision_on : bool
        The eyes can see (not in the dark, not blindfolded).
    """

    eye2world: np.ndarray
    root2world: np.ndarray
    dominant_hand: Side
    gaze_settled: bool
    gaze_settled_at: float | None
    gaze_onset: float | None
    gaze_landed_at: float | None
    gaze_latency: float
    gaze_in_chest: tuple[float, float]
    arm_plan: tuple[float, float] | None
    goal_status: str | None
    goal_foveal: bool
    plan_miss_m: float | None
    spine_planned: bool
    spine_plan_end: float | None
    held: tuple[tuple[Side, int], ...] = ()
    grasp_result: str | None = None
    last_touch: tuple[float, int, Side] | None = None
    vision_on: bool = True


class Senses(Protocol):
    """The port a policy reads (read-only: the policy changes nothing through it)."""

    @property
    def time(self) -> float:
        """Simulation time of the decision, s."""

    @property
    def memory(self) -> MemoryModel:
        """The agent's memory (read it; commands change the world)."""

    @property
    def body(self) -> BodySense:
        """Proprioception and the efference copy of the agent's motor plans."""

    @property
    def attention(self) -> str:
        """The agent's attention level now."""

    @property
    def percept_time(self) -> float | None:
        """Time of the latest visual percept, s (None before the first)."""

    def seen_now(self, object_id: int) -> Observation | None:
        """The observation of ``object_id`` in the latest percept if that percept is fresh (taken
        within one attention period), else None."""

    def object_id(self, name: str) -> int:
        """The id of a named object (``ValueError`` for an unknown name)."""

    def seen_in_other_hand(self, object_id: int) -> bool:
        """The latest fresh percept shows ``object_id`` at a hand of another body (docs/grasping.md)."""


def believed_in_world(senses: Senses, object_id: int) -> np.ndarray | None:
    """Where the memory believes ``object_id`` is, world metres (None if it does not know it)."""
    b = senses.memory.believed(object_id)
    if b is None:
        return None
    E = senses.body.eye2world
    return E[:3, :3] @ np.asarray(b.p_in_view, dtype=float) + E[:3, 3]
