"""The reach behaviour of the method (docs/model.md#the-reach-behaviour) as a pure policy.

``step(state, senses, params) -> (state, commands)``: the state is a frozen :class:`ReachState`,
``senses`` the read-only port of :mod:`eyehand.behaviour.senses`, the commands small frozen values
(:mod:`eyehand.behaviour.commands`) that the world applies in the act stage. The policy reads no
truth from the scene and changes nothing itself, so each rule can be tested from a table of
(phase, what the agent senses) -> (next phase, commands).

Rules (every decision uses the agent's own percept, memory and body sense):

1. **Target in view** (at the request or later): ``look`` (a saccade to it; the hand starts
   ``hand_delay`` after the saccade's onset: the eye leads the hand), then ``visual_reach``: the
   visual model (Eq. 2) plus the corrector toward the grasp point perceived by an inspection look
   where the eyes point (else the peripheral box centre); from ``correction_start`` of the
   movement time on, ``correction``: a fresh inspection, and a corrective sub-movement, unless the
   target's silhouette is cut by something nearer (the approaching hand). Seen gone from its place
   on the way (``expected_but_absent``): ``retract`` then ``search``.
2. **Not in view, in memory**: ``memory_reach``: the gaze turns to the remembered place and the
   hand follows ``hand_delay`` after the saccade's onset, with the memory model (Eq. 1) toward the
   remembered grasp point (drawn from the memory's uncertainty when the model has one; attention
   ``attention_check``). Then:
   - the target is seen (near the remembered place, or elsewhere: it moved): re-target from the
     current mid-movement posture (``visual_reach``), velocity continuous (the paper: "if the
     object appears in view then the arm will be moved to the object location from its current
     position"); note ``moved`` when it is farther than ``retarget_radius`` from the place;
   - the place is in view (gaze settled on it) and uncovered, and the target is not seen:
     ``retract`` then ``search``;
   - **beyond the paper**: the place is covered by something nearer: the target may be hidden,
     not gone. Do not retract: ``look_around`` leans the trunk to one side then the other
     (``lean_deg``) with the gaze held on the place. Seen: re-target. Uncovered and absent: retract
     and search. Still covered from both sides: finish the reach by memory (status ``reached``,
     note ``reached_by_memory``).
3. **Neither**: ``search``: the eyes visit ``search_fixations_deg`` of the chest frame in the order
   of ``search_strategy``, each held ``fixation_s`` from landing to the next saccade's onset (the
   next saccade is asked for one latency before), attention active; found: rule 1; not found
   after the sweep: ``not_found``, gaze and arm back to rest.

4. **Grasping** (docs/grasping.md): a ``pick_up`` request is a reach that ends in ``grasp`` (the
   hand closes on the object; the world makes it a hold when the palm touches it) and ``lift``
   (up ``lift_m``), status ``held``. ``drink``: ``drink`` (the held glass to the mouth, a pause of
   ``drink_s``), ``carry`` (back to where it was lifted to), ``held``. ``put_down``: ``carry``
   (above the place), ``place`` (the base onto it), ``release``, ``retract``, ``placed``.
   **Taken**: while reaching, the target is seen at another agent's hand and away from where it
   was when the request started (or the grasp feels it held by another hand): ``retract``, then
   status ``taken``. The agent does not wait for it to come back: a held glass is not free again
   until it is put down, and the caller can ask again.

Hand: the requested one, else the side of the believed target in the body frame (within 5 cm of
the midline: the dominant hand). When a request ends, attention returns to the level the agent had
when it started.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Literal

import numpy as np

from ..memory.base import Visibility
from .commands import (
    AddNote,
    Command,
    EnterPhase,
    FeelAt,
    Finish,
    Grasp,
    Lean,
    LookAtPoint,
    LookDirection,
    MoveHeld,
    ReachFromMemory,
    ReachVisually,
    Release,
    Retract,
    ScoreRetarget,
    SetAttention,
    SetHand,
)
from .haptic import spiral_offsets
from .params import BehaviourParams
from .phases import Phase, ReachRequest, Status
from .search import STRATEGIES
from .senses import Senses, Side, believed_in_world

EPS_TIME = 1e-9  # s: a phase due "at" t fires on the tick whose time rounds to t
MIDLINE_M = 0.05  # targets this close to the body's midline go to the dominant hand
PLAN_MISS_M = 0.005  # the correction phase re-aims when the plan would miss the goal by more
TAKEN_MOVE_M = 0.02  # seen at another's hand and this far from where it was: taken
REACHING = (Phase.LOOK, Phase.VISUAL_REACH, Phase.CORRECTION, Phase.MEMORY_REACH, Phase.LOOK_AROUND)


@dataclass(frozen=True)
class ReachState:
    """The reach policy's state for one agent (one request at a time).

    Attributes
    ----------
    request : ReachRequest or None
        The request being worked on (None: idle).
    queued : ReachRequest or None
        A new request, taken up at the next step (cancelling ``request``).
    phase : Phase or None
        The phase of ``request`` (None before its first decision).
    pending : bool
        ``request`` has not been started yet.
    t_phase : float
        When the current phase was entered, s.
    hand : {"right", "left"} or None
    hand_requested : bool
        The caller named the hand (a search does not re-choose it).
    after_retract : Status, "search" or None
        What follows the retraction under way.
    place_in_world : tuple of 3 floats or None
        The remembered place a memory reach goes to, world m.
    search_index : int
        The fixation of the search sweep (-1 before the first).
    fixation_since : float or None
        When the gaze settled on the current search fixation, s.
    lean_sides : tuple of floats
        The sides (+1 right, -1 left) already leaned to while looking around.
    arm_started : bool
        The arm has started moving for this request (a memory reach waits for the gaze).
    fixations : tuple of (azimuth, elevation)
        The search's fixations in visiting order, chest frame, rad.
    fixation_requested_at : float or None
        When the current search fixation was asked for, s.
    attention_before : str or None
        The attention level when the request started (restored when it ends).
    """

    request: ReachRequest | None = None
    queued: ReachRequest | None = None
    phase: Phase | None = None
    pending: bool = False
    t_phase: float = 0.0
    hand: Side | None = None
    hand_requested: bool = False
    after_retract: Status | Literal["search"] | None = None
    place_in_world: tuple[float, float, float] | None = None
    search_index: int = -1
    fixation_since: float | None = None
    lean_sides: tuple[float, ...] = ()
    attention_before: str | None = None
    arm_started: bool = False
    fixations: tuple[tuple[float, float], ...] = ()
    fixation_requested_at: float | None = None
    target_start: tuple[float, float, float] | None = None
    pause_until: float | None = None
    haptic_offsets: tuple[tuple[float, float], ...] = ()  # the haptic search's palm points (offsets, m)

    @property
    def idle(self) -> bool:
        return self.request is None and self.queued is None


def submit(
    state: ReachState, request: ReachRequest, senses: Senses, params: BehaviourParams
) -> tuple[ReachState, tuple[Command, ...]]:
    """A new request: any running (or queued) one is cancelled now, the new one is taken up at
    the next step. Returns the state and the cancellation's commands (to apply at once)."""
    s = _Step(state, senses, params)
    if state.request is not None:
        s.finish(Status.CANCELLED)
    if state.queued is not None:  # asked for and replaced before it ever started
        s.emit(Finish(state.queued, Status.CANCELLED))
    s.s = replace(s.s, queued=request)
    return s.s, tuple(s.out)


class _Step:
    """One policy step: the state so far and the commands issued so far (local to ``step``)."""

    def __init__(self, state: ReachState, senses: Senses, params: BehaviourParams):
        self.s = state
        self.senses = senses
        self.p = params
        self.t = senses.time
        self.out: list[Command] = []

    # --- bookkeeping
    @property
    def r(self) -> ReachRequest:
        r = self.s.request
        assert r is not None  # the rules run only for a request
        return r

    @property
    def side(self) -> Side:
        hand = self.s.hand
        assert hand is not None  # chosen when the request is taken up
        return hand

    def believed(self, object_id: int) -> tuple[float, float, float]:
        """Where the target is believed (world m); the rules ask only when memory holds it."""
        p = believed_in_world(self.senses, object_id)
        assert p is not None
        return (float(p[0]), float(p[1]), float(p[2]))

    def emit(self, *commands: Command) -> None:
        self.out.extend(commands)

    def enter(self, phase: Phase) -> None:
        assert self.s.request is not None
        self.emit(EnterPhase(self.s.request, phase))
        self.s = replace(self.s, phase=phase, t_phase=self.t)

    def note(self, note: str) -> None:
        assert self.s.request is not None
        self.emit(AddNote(self.s.request, note))

    def has_arm_plan(self) -> bool:
        return self.senses.body.arm_plan is not None or any(
            isinstance(c, (ReachVisually, ReachFromMemory, Retract, MoveHeld)) for c in self.out
        )

    def holding(self, object_id: int | None = None) -> bool:
        """Hand ``self.hand`` holds ``object_id`` (any object when None), by touch."""
        return any(
            side == self.s.hand and (object_id is None or oid == object_id) for side, oid in self.senses.body.held
        )

    def arm_done(self) -> bool:
        arm = self.senses.body.arm_plan
        return arm is None or self.t >= arm[0] + arm[1] - EPS_TIME

    def taken_seen(self) -> bool:
        """The target is seen at another agent's hand, away from where it was at the request."""
        s, r = self.s, self.r
        seen_in_other_hand = getattr(self.senses, "seen_in_other_hand", None)
        if s.target_start is None or seen_in_other_hand is None or not seen_in_other_hand(r.target_id):
            return False
        p = believed_in_world(self.senses, r.target_id)
        return p is not None and float(np.linalg.norm(p - np.asarray(s.target_start))) > TAKEN_MOVE_M

    def has_spine_plan(self) -> bool:
        return self.senses.body.spine_planned or any(isinstance(c, Lean) for c in self.out)

    def set_attention(self, level: str) -> None:
        self.emit(SetAttention(level))

    def unlean(self) -> None:
        if self.has_spine_plan():
            self.emit(Lean(0.0))

    # --- hand
    def choose_hand(self, object_id: int) -> Side:
        body = self.senses.body
        p = believed_in_world(self.senses, object_id)
        if p is None:
            return body.dominant_hand
        R, o = body.root2world[:3, :3], body.root2world[:3, 3]
        x_in_body = float((R.T @ (p - o))[0])
        if abs(x_in_body) < MIDLINE_M:
            return body.dominant_hand
        return "right" if x_in_body > 0 else "left"

    def set_hand(self, side: Side) -> None:
        assert self.s.request is not None
        self.emit(SetHand(self.s.request, side))
        self.s = replace(self.s, hand=side)

    # --- phase starts
    def start_look(self) -> None:
        r = self.r
        self.enter(Phase.LOOK)
        self.set_attention(self.p.attention_reach)
        self.emit(LookAtPoint(self.believed(r.target_id)))

    def hand_may_start(self) -> bool:
        """The eye leads the hand: ``hand_delay`` after the onset of the saccade asked for."""
        onset = self.senses.body.gaze_onset
        return onset is not None and self.t >= onset + self.p.hand_delay - EPS_TIME

    def start_visual(self, score_retarget: bool = False) -> None:
        r = self.r
        if self.senses.memory.believed(r.target_id) is None:  # nothing to aim at after all
            self.start_search()
            return
        if score_retarget:
            self.emit(ScoreRetarget(r))
        self.emit(ReachVisually(r.target_id, self.side))
        self.s = replace(self.s, arm_started=True)
        self.enter(Phase.VISUAL_REACH)
        self.set_attention(self.p.attention_reach)

    def start_memory_reach(self) -> None:
        place = self.believed(self.r.target_id)
        self.s = replace(self.s, place_in_world=place, lean_sides=(), arm_started=False)
        self.enter(Phase.MEMORY_REACH)
        if getattr(self.senses.memory.believed(self.r.target_id), "sense", "sight") == "heard":
            self.note("heard_place")  # the paper's memory rule on a place only heard
        self.set_attention(self.p.attention_check)
        self.emit(LookAtPoint(place))  # the hand follows hand_delay after this saccade's onset

    def start_retract(self, then: Status | Literal["search"]) -> None:
        self.enter(Phase.RETRACT)
        self.s = replace(self.s, after_retract=then)
        if self.s.hand is not None:
            self.emit(Retract(self.s.hand))

    def start_search(self) -> None:
        self.enter(Phase.SEARCH)
        self.set_attention("active")
        order = STRATEGIES[self.p.search_strategy]
        fixations = tuple((float(np.radians(a)), float(np.radians(e))) for a, e in self.p.search_fixations_deg)
        self.s = replace(
            self.s, search_index=-1, fixation_since=None, fixations=order(fixations, self.senses.body.gaze_in_chest)
        )
        self.next_fixation()

    def next_fixation(self) -> bool:
        i = self.s.search_index + 1
        self.s = replace(self.s, search_index=i, fixation_since=None, fixation_requested_at=self.t)
        if i >= len(self.s.fixations):
            return False
        az, el = self.s.fixations[i]
        self.emit(LookDirection(az, el))
        return True

    def finish(self, status: Status) -> None:
        self.emit(Finish(self.r, status))
        self.unlean()
        if self.s.attention_before is not None:
            self.set_attention(self.s.attention_before)
        if (
            status not in (Status.REACHED, Status.HELD)
            and self.s.hand is not None
            and self.has_arm_plan()
            and not self.holding()  # a cancelled carry keeps the object in the hand where it is
        ):
            self.emit(Retract(self.s.hand))
        self.s = replace(self.s, request=None, phase=Phase.DONE, t_phase=self.t, pending=False)

    def retract_and_search(self, note: str) -> None:
        self.note(note)
        self.unlean()
        self.start_retract("search")

    # --- phase rules
    def remembered_place(self) -> None:
        s, senses, body = self.s, self.senses, self.senses.body
        oid = self.r.target_id
        leaning = (
            s.phase == Phase.LOOK_AROUND
            and body.spine_planned
            and body.spine_plan_end is not None
            and self.t < body.spine_plan_end
        )
        if not s.arm_started:
            if not self.hand_may_start():
                return  # the eye leads: the hand waits for the saccade
            if senses.memory.believed(oid) is None:  # forgotten while the eyes went to it: look for it
                self.note("forgotten")
                self.start_search()
                return
            if not body.vision_on:
                self.emit(ReachFromMemory(oid, self.side))
                self.s = replace(self.s, arm_started=True)
                return
            if senses.seen_now(oid) is not None:
                self.start_visual()  # in view by the time the hand goes: a visual reach
            else:
                self.emit(ReachFromMemory(oid, self.side))
                self.s = replace(self.s, arm_started=True)
            return
        if not body.vision_on and senses.seen_now(oid) is None:
            # no sight (docs/touch.md): the hand may touch it on the way; else it feels around
            if self.touched_target():
                self.found_by_touch()
            elif self.arm_done():
                self.start_haptic()
            return
        if senses.seen_now(oid) is not None and not leaning:
            assert s.place_in_world is not None  # set when the memory reach started
            place = self.believed(oid)
            if np.linalg.norm(np.subtract(place, s.place_in_world)) > self.p.retarget_radius:
                # seen elsewhere (it moved): the eyes go there first and the hand follows from
                # where it is, hand_delay after that saccade's onset (the other hand if it is now
                # on the other side)
                self.note("heard_place_corrected" if "heard_place" in self.r.notes else "moved")
                self.emit(ScoreRetarget(self.r))
                other = self.choose_hand(oid)
                if not s.hand_requested and other != s.hand:
                    self.emit(Retract(self.side))
                    self.set_hand(other)
                self.s = replace(self.s, place_in_world=place, arm_started=False)
                self.emit(LookAtPoint(place))
                return
            self.start_visual(score_retarget=True)  # keep any lean: the arm is planned from it
            return
        b = senses.memory.believed(oid)
        if b is None or not body.gaze_settled or leaning:
            return
        pt = senses.percept_time
        fresh = pt is not None and pt > s.t_phase and body.gaze_settled_at is not None and pt >= body.gaze_settled_at
        if not fresh:
            return
        if b.visibility == Visibility.ABSENT:
            self.retract_and_search("expected_but_absent")
        elif b.visibility == Visibility.OCCLUDED:
            self.look_around()

    # --- reaching without sight (docs/touch.md)
    def touched_target(self) -> bool:
        """A hand touched the target since the request started."""
        lt = self.senses.body.last_touch
        return lt is not None and lt[1] == self.r.target_id and lt[0] >= self.r.requested_at - EPS_TIME

    def found_by_touch(self) -> None:
        self.note("found_by_touch")
        if self.r.grasps:
            self.enter(Phase.GRASP)
            self.emit(Grasp(self.r, self.side))
        else:
            self.finish(Status.REACHED)

    def start_haptic(self) -> None:
        p = self.p
        place = self.s.place_in_world
        assert place is not None  # set when the memory reach started
        o = self.senses.body.root2world[:3, 3]
        toward_body = float(np.arctan2(o[1] - place[1], o[0] - place[0]))  # the spiral starts on the near side
        offsets = spiral_offsets(p.haptic_pitch_m, p.haptic_spacing_m, p.haptic_radius_m, toward_body)
        self.enter(Phase.HAPTIC_SEARCH)
        self.s = replace(self.s, haptic_offsets=tuple((float(a), float(b)) for a, b in offsets), search_index=-1)
        self.next_feel()

    def next_feel(self) -> bool:
        i = self.s.search_index + 1
        if i >= len(self.s.haptic_offsets):
            return False
        self.s = replace(self.s, search_index=i)
        place = self.s.place_in_world
        assert place is not None
        self.emit(FeelAt(self.r.target_id, self.side, place, self.s.haptic_offsets[i], i))
        return True

    def haptic(self) -> None:
        if self.senses.seen_now(self.r.target_id) is not None:  # the lights came back on
            self.start_visual(score_retarget=True)
            return
        if self.touched_target():
            self.found_by_touch()
        elif self.t >= self.s.t_phase + self.p.haptic_budget_s - EPS_TIME:
            self.note("haptic_budget")
            self.finish(Status.NOT_FOUND)
        elif self.arm_done() and not self.next_feel():
            self.note("haptic_searched")
            self.finish(Status.NOT_FOUND)

    def look_around(self) -> None:
        s = self.s
        first = 1.0 if s.hand == "right" else -1.0
        sides = [x for x in (first, -first) if x not in s.lean_sides]
        if not sides:
            self.note("reached_by_memory")
            self.unlean()
            self.enter(Phase.CORRECTION)  # complete the memory reach where it was going
            return
        if "possibly_occluded" not in self.r.notes:
            self.note("possibly_occluded")
        self.s = replace(self.s, lean_sides=s.lean_sides + (sides[0],))
        self.emit(Lean(float(sides[0] * np.radians(self.p.lean_deg))))
        self.enter(Phase.LOOK_AROUND)
        assert self.s.place_in_world is not None  # set when the memory reach started
        self.emit(LookAtPoint(self.s.place_in_world))

    def search(self) -> None:
        s = self.s
        if self.senses.seen_now(self.r.target_id) is not None:
            if not s.hand_requested:
                self.set_hand(self.choose_hand(self.r.target_id))  # where it was found
            self.start_look()
            return
        body = self.senses.body
        landed = body.gaze_landed_at
        if landed is None or s.fixation_requested_at is None or landed <= s.fixation_requested_at:
            return  # the eyes are still on their way to this fixation
        if s.fixation_since is None:
            self.s = s = replace(s, fixation_since=landed)
        last = s.search_index >= len(s.fixations) - 1
        # the next saccade starts fixation_s after landing: ask for it one latency earlier
        since = landed if s.fixation_since is None else s.fixation_since
        due = since + self.p.fixation_s - (0.0 if last else body.gaze_latency)
        if self.t >= due - EPS_TIME:
            if not self.next_fixation():
                self.emit(LookDirection(0.0, 0.0))
                self.finish(Status.NOT_FOUND)

    def run(self) -> None:
        s, t, p = self.s, self.t, self.p
        if s.queued is not None:
            before = s.attention_before
            if s.request is not None:
                self.finish(Status.CANCELLED)
            else:
                before = self.senses.attention
            q = s.queued
            self.s = replace(
                self.s,
                request=q,
                queued=None,
                phase=None,
                pending=True,
                hand=q.hand,
                hand_requested=q.hand is not None,
                attention_before=before,
            )
        s = self.s
        r = s.request
        if r is None:
            return
        if r.cancel_requested:
            self.finish(Status.CANCELLED)
            return
        if s.pending:
            self.s = replace(s, pending=False)
            if r.action in ("drink", "put_down"):
                self.start_held_action()
                return
            p0 = believed_in_world(self.senses, r.target_id)
            self.s = replace(self.s, target_start=None if p0 is None else (float(p0[0]), float(p0[1]), float(p0[2])))
            if s.hand is None:
                self.set_hand(self.choose_hand(r.target_id))
            if self.senses.seen_now(r.target_id) is not None:
                self.start_look()
            elif self.senses.memory.believed(r.target_id) is not None:
                self.start_memory_reach()
            else:
                self.start_search()
            return
        ph = s.phase
        if ph in REACHING and self.taken_seen():
            self.note("taken")
            self.unlean()
            self.start_retract(Status.TAKEN)
            return
        if ph in (Phase.LOOK, Phase.VISUAL_REACH, Phase.CORRECTION):
            b = self.senses.memory.believed(r.target_id)
            if b is not None and b.visibility == Visibility.ABSENT:
                # seen gone from where it was (taken, or moved out of view) mid-reach: as rule 2
                self.retract_and_search("expected_but_absent")
                return
        arm = self.senses.body.arm_plan
        if ph == Phase.LOOK:
            if self.hand_may_start():
                self.start_visual()
        elif ph == Phase.VISUAL_REACH:
            assert arm is not None  # a visual reach has planned the arm
            if t >= arm[0] + p.correction_start * arm[1] - EPS_TIME:
                self.enter(Phase.CORRECTION)
                self.emit(ReachVisually(r.target_id, self.side, correction=True))
        elif ph == Phase.CORRECTION:
            assert arm is not None
            if t >= arm[0] + arm[1] - EPS_TIME:
                ended = {"out_of_reach": Status.OUT_OF_REACH, "blocked": Status.BLOCKED}
                end = ended.get(self.senses.body.goal_status or "")
                if r.grasps and end is None:
                    self.enter(Phase.GRASP)
                    self.emit(Grasp(r, self.side))
                else:
                    self.finish(end or Status.REACHED)
            elif t > s.t_phase + p.correction_duration + EPS_TIME:
                pass  # re-aims only within the correction window: the movement ends
            elif not self.senses.body.goal_foveal and self.senses.seen_now(r.target_id) is not None:
                # the eyes were not on the target yet: re-aim as soon as a foveal look measures it
                self.emit(ReachVisually(r.target_id, self.side, correction=True))
            elif (self.senses.body.plan_miss_m or 0.0) > PLAN_MISS_M and self.senses.body.goal_status not in (
                "out_of_reach",
                "blocked",
            ):
                # the trunk turned under the shoulder (a large gaze shift): aim again from the body now
                self.emit(ReachVisually(r.target_id, self.side, correction=True))
        elif ph in (Phase.MEMORY_REACH, Phase.LOOK_AROUND):
            self.remembered_place()
        elif ph == Phase.RETRACT:
            if arm is None or t >= arm[0] + arm[1] - EPS_TIME:
                nxt = s.after_retract
                self.s = replace(s, after_retract=None)
                if nxt == "search" or nxt is None:
                    self.start_search()
                else:
                    self.finish(nxt)
        elif ph == Phase.SEARCH:
            self.search()
        elif ph == Phase.HAPTIC_SEARCH:
            self.haptic()
        elif ph in (Phase.GRASP, Phase.LIFT, Phase.DRINK, Phase.CARRY, Phase.PLACE, Phase.RELEASE):
            self.hold_rules(ph)

    # --- grasping (rule 4)
    def start_held_action(self) -> None:
        r = self.r
        if not self.holding(r.target_id):
            self.note("not_holding")
            self.finish(Status.CANCELLED)
            return
        if r.action == "drink":
            self.enter(Phase.DRINK)
            self.emit(MoveHeld(self.side, "mouth"))
        else:
            self.enter(Phase.CARRY)
            self.emit(MoveHeld(self.side, "above", r.place))
        self.s = replace(self.s, pause_until=None)

    def hold_rules(self, ph: Phase) -> None:
        r, p, body = self.r, self.p, self.senses.body
        if ph == Phase.GRASP:
            if self.t < self.s.t_phase + p.grasp_s - EPS_TIME:
                return
            if body.grasp_result == "held" and self.holding(r.target_id):
                self.enter(Phase.LIFT)
                self.emit(MoveHeld(self.side, "lift"))
            elif body.grasp_result == "held_by_other":
                self.note("taken")
                self.unlean()
                self.start_retract(Status.TAKEN)
            else:
                self.note("grasp_missed")
                self.unlean()
                self.start_retract(Status.NOT_FOUND)
            return
        if ph != Phase.RELEASE and not self.holding(r.target_id):
            self.note("let_go")  # the object left the hand (a script moved or removed it)
            self.unlean()
            self.start_retract(Status.CANCELLED)
            return
        if not self.arm_done():
            return
        if ph == Phase.LIFT:
            self.finish(Status.HELD)
        elif ph == Phase.DRINK:
            if self.s.pause_until is None:
                self.s = replace(self.s, pause_until=self.t + p.drink_s)
            elif self.t >= self.s.pause_until - EPS_TIME:
                self.enter(Phase.CARRY)
                self.emit(MoveHeld(self.side, "hold"))
        elif ph == Phase.CARRY:
            if r.action == "put_down":
                self.enter(Phase.PLACE)
                self.emit(MoveHeld(self.side, "place", r.place))
            else:
                self.finish(Status.HELD)
        elif ph == Phase.PLACE:
            self.s = replace(self.s, pause_until=None)
            self.enter(Phase.RELEASE)
            self.emit(Release(self.side))
        elif ph == Phase.RELEASE:
            if self.s.pause_until is not None:  # the open hand is clear of the object: back to rest
                self.start_retract(Status.PLACED)
            elif self.t >= self.s.t_phase + p.release_s - EPS_TIME:
                self.emit(MoveHeld(self.side, "clear"))
                self.s = replace(self.s, pause_until=self.t)


def step(state: ReachState, senses: Senses, params: BehaviourParams) -> tuple[ReachState, tuple[Command, ...]]:
    """One decision of the reach policy.

    Parameters
    ----------
    state : ReachState
    senses : Senses
        What the agent senses now (read-only).
    params : BehaviourParams

    Returns
    -------
    (ReachState, tuple of Command)
        The next state, and the commands for the world to apply in order at ``senses.time``.
    """
    if state.idle:
        return state, ()
    s = _Step(state, senses, params)
    s.run()
    return s.s, tuple(s.out)
