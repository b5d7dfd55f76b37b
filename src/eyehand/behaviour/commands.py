"""Commands: what the reach policy asks the body to do, as small frozen values.

The policy (:mod:`eyehand.behaviour.policy`) never moves anything itself. It returns a tuple of
these; the world applies them, in order, in the act stage of the same tick (at the decision time
``t``), through the agent's motor system (:mod:`eyehand.world.motor`). Angles are radians, points
are world metres, durations seconds.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..types import Side
from .phases import Phase, ReachRequest, Status


@dataclass(frozen=True)
class EnterPhase:
    """Record that ``request`` entered ``phase`` (its timeline)."""

    request: ReachRequest
    phase: Phase


@dataclass(frozen=True)
class SetHand:
    """The hand chosen for ``request``."""

    request: ReachRequest
    side: Side


@dataclass(frozen=True)
class AddNote:
    """A note on ``request`` (``moved``, ``possibly_occluded``, ...)."""

    request: ReachRequest
    note: str


@dataclass(frozen=True)
class LookAtPoint:
    """Start a gaze shift to a world point (human timing)."""

    p_in_world: tuple[float, float, float]


@dataclass(frozen=True)
class LookDirection:
    """Start a gaze shift to a direction of the chest frame (rad)."""

    azimuth: float
    elevation: float


@dataclass(frozen=True)
class SetAttention:
    """Raise (or lower) the attention level while the request runs."""

    level: str


@dataclass(frozen=True)
class ScoreRetarget:
    """Record on ``request`` the true hand-to-target distance at a re-target (the referee)."""

    request: ReachRequest


@dataclass(frozen=True)
class ReachVisually:
    """Plan the arm toward the grasp point perceived by an inspection look (visual model + the
    corrector), over the Fitts time of the movement; the gaze's goal moves to that grasp point
    (without a new saccade latency when it is near the goal already asked for).

    ``correction``: the correction phase's re-aim instead (a fresh inspection unless the target's
    silhouette is cut, the remaining movement time, no gaze shift).
    """

    target_id: int
    side: Side
    correction: bool = False


@dataclass(frozen=True)
class ReachFromMemory:
    """Plan the arm with the memory model (Eq. 1) toward the remembered grasp point, drawn from the
    memory's uncertainty when the parameters say so."""

    target_id: int
    side: Side


@dataclass(frozen=True)
class Retract:
    """Arm ``side`` back to its rest posture, over the Fitts time of the distance (like any other
    movement)."""

    side: Side


@dataclass(frozen=True)
class Lean:
    """Lean the trunk: ``lateral`` rad to the side (positive: right), with 10 deg forward flexion
    while leaning; 0 brings the trunk back upright."""

    lateral: float


@dataclass(frozen=True)
class Finish:
    """End ``request`` with ``status`` (it enters ``done``); the referee scores it (the true
    hand-to-grasp-point distance)."""

    request: ReachRequest
    status: Status


@dataclass(frozen=True)
class Grasp:
    """Close hand ``side`` on the request's target: the world makes it a hold when the palm touches
    the object and no other hand holds it (the result comes back through the body sense)."""

    request: ReachRequest
    side: Side


@dataclass(frozen=True)
class MoveHeld:
    """Move hand ``side`` (holding, or about to let go) so that the held object goes to ``goal``:
    ``lift`` (up ``params.lift_m`` from where it is), ``mouth`` (its rim ``params.mouth_forward_m``
    in front of the mouth), ``hold`` (back to where it was lifted to), ``above`` (``params.carry_m``
    above ``place``), ``place`` (its base on ``place``), ``clear`` (the open hand up and back off
    the released object). ``place``: world m."""

    side: Side
    goal: str
    place: tuple[float, float, float] | None = None


@dataclass(frozen=True)
class FeelAt:
    """Haptic search (docs/touch.md): move hand ``side``'s palm to search point ``index`` of the
    spiral around ``centre`` (world m, the remembered place), level, at the object's remembered
    height above the support, feeling for ``target_id``."""

    target_id: int
    side: Side
    centre: tuple[float, float, float]
    offset: tuple[float, float]  # the point's horizontal offset from ``centre``, m
    index: int


@dataclass(frozen=True)
class Release:
    """Open hand ``side``: the held object is let go and stands where it is."""

    side: Side


Command = (
    EnterPhase
    | SetHand
    | AddNote
    | LookAtPoint
    | LookDirection
    | SetAttention
    | ScoreRetarget
    | ReachVisually
    | ReachFromMemory
    | Retract
    | Lean
    | Finish
    | Grasp
    | MoveHeld
    | Release
    | FeelAt
)
