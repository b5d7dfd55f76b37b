"""Phases and statuses of a reach request (docs/model.md#the-reach-behaviour), and the request object."""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import StrEnum

from ..types import Side
from ..validate import TIME_EPS


class Phase(StrEnum):
    """What the agent is doing for a reach request. Values are the names used in summaries."""

    LOOK = "look"  # gaze goes to the target; the hand starts ``hand_delay`` later
    VISUAL_REACH = "visual_reach"  # visual model (Eq. 2) + corrector, toward the perceived grasp point
    CORRECTION = "correction"  # the slow final part: re-inspect, corrective sub-movement
    MEMORY_REACH = "memory_reach"  # memory model (Eq. 1) toward the remembered place, gaze turning to it
    LOOK_AROUND = "look_around"  # remembered place covered: lean to look from another angle
    RETRACT = "retract"  # arm back to rest
    SEARCH = "search"  # head scan over +-90 deg of the chest's forward direction
    GRASP = "grasp"  # the hand closes on the object (docs/grasping.md)
    LIFT = "lift"  # the held object goes up a few cm
    DRINK = "drink"  # a held glass to the mouth, a pause there
    CARRY = "carry"  # the held object to a hold posture or above the place it is put down on
    PLACE = "place"  # lowered onto the surface
    RELEASE = "release"  # the hand opens: the object stands on its own
    HAPTIC_SEARCH = "haptic_search"  # no sight: the hand sweeps around the remembered place (docs/touch.md)
    DONE = "done"


class Status(StrEnum):  # str() and format() give the value: 'reached', not 'Status.REACHED'
    REACHED = "reached"
    NOT_FOUND = "not_found"
    OUT_OF_REACH = "out_of_reach"
    BLOCKED = "blocked"  # within reach, but no collision-free path to it (an enclosed glass)
    CANCELLED = "cancelled"
    HELD = "held"  # pick_up, drink: the object is in the hand at the end
    PLACED = "placed"  # put_down: the object stands at the place, released
    TAKEN = "taken"  # another agent holds the object: seen in its hand, or felt held when grasping


ACTIONS = ("reach", "pick_up", "drink", "put_down")
"""What a request asks for: a plain reach, reach + grasp + lift, the held glass to the mouth and
back, the held object put down at a place (docs/grasping.md)."""


@dataclass(eq=False)
class ReachRequest:
    """A request returned by ``agent.reach(target)``; the world loop fills it in.

    Attributes
    ----------
    target : str
        Name of the object to reach.
    hand : str or None
        ``"right"``/``"left"``; chosen by the agent when None at request time.
    status : Status or None
        None while running.
    timeline : list of (time, Phase)
        Every phase entered, with the simulation time it began.
    retarget_distance : float or None
        For a memory reach that re-targeted: true hand-to-grasp-point distance (m) at that moment.
    final_error : float or None
        True hand-to-grasp-point distance (m) when the request ended.
    """

    agent: str
    target: str
    target_id: int
    requested_at: float
    hand: Side | None = None
    status: Status | None = None
    phase: Phase | None = None
    timeline: list = field(default_factory=list)
    retarget_distance: float | None = None
    final_error: float | None = None
    ended_at: float | None = None
    notes: list = field(default_factory=list)
    cancel_requested: bool = False
    gaze_onset: float | None = None  # the first saccade's onset for this request, s
    head_onset: float | None = None  # when the head started to turn with it (None: it did not)
    hand_onset: float | None = None  # when the arm started to move, s
    action: str = "reach"  # one of ACTIONS
    place: tuple[float, float, float] | None = None  # put_down: the object's base goes there, world m
    grip: dict | None = None  # a grasping reach: peak aperture (m), its time fraction, the width closed to

    @property
    def grasps(self) -> bool:
        """The reach ends in a grasp (``pick_up``)."""
        return self.action == "pick_up"

    @property
    def done(self) -> bool:
        return self.status is not None

    def cancel(self) -> None:
        """Ask the agent to stop: the arm retracts and the status becomes ``cancelled``."""
        if self.status is None:
            self.cancel_requested = True

    def phase_at(self, t: float) -> str:
        """The phase name at time ``t`` as telemetry and the viewer show it: ``idle`` before the
        first decision and after the tick the request ended on."""
        if self.phase is None or (self.done and self.ended_at is not None and t > self.ended_at + TIME_EPS):
            return "idle"
        return self.phase.value

    def enter(self, phase: Phase, t: float) -> None:
        self.phase = phase
        self.timeline.append((float(t), phase))

    def phases(self) -> list[str]:
        return [p.value for _, p in self.timeline]

    def as_dict(self) -> dict:
        out = {
            "target": self.target,
            "hand": self.hand,
            "status": None if self.status is None else self.status.value,
            "requested_at": round(self.requested_at, 6),
            "ended_at": None if self.ended_at is None else round(self.ended_at, 6),
            "timeline": [[round(t, 6), p.value] for t, p in self.timeline],
            "final_error_m": None if self.final_error is None else round(self.final_error, 6),
            "retarget_distance_m": None if self.retarget_distance is None else round(self.retarget_distance, 6),
            "notes": list(self.notes),
            "onsets_s": {
                k: None if v is None else round(v, 6)
                for k, v in (("gaze", self.gaze_onset), ("head", self.head_onset), ("hand", self.hand_onset))
            },
        }
        if self.action != "reach":  # plain reaches keep their summary as it was
            out["action"] = self.action
            if self.place is not None:
                out["place"] = [round(float(v), 6) for v in self.place]
            if self.grip is not None:
                out["grip"] = {k: None if v is None else round(float(v), 6) for k, v in self.grip.items()}
        return out
