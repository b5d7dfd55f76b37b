"""An agent: a fixed description (body model, hand, parameters) and its changing state.

The split is the model/data split of MuJoCo and Pinocchio: :class:`Agent` holds what does not
change during a run (name, body model, dominant hand, behaviour parameters, memory, random
stream) and an :class:`AgentState` (posture, view frame, gaze, motor plans, reach state, walk).

Each tick the world calls, in stages: :meth:`Agent.look` / :meth:`Agent.perceive` (vision and
memory), :meth:`Agent.decide` (the pure reach policy reads the senses port and returns commands),
:meth:`Agent.act` (the commands are applied at the decision time, then the body moves to the next
tick) and :meth:`Agent.update_memory_frame`. The agent never reads an object's true position to
plan: it plans from its percepts and memory; the world's referee scores.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from enum import StrEnum
from typing import TYPE_CHECKING, Any, cast

import numpy as np

from ..behaviour import policy
from ..behaviour.commands import (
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
from ..behaviour.gaze import DEFAULT_PARAMS as GAZE_PARAMS
from ..behaviour.gaze import GazeController, GazePhase
from ..behaviour.grasp import (
    cut_silhouette_grasp_point,
    palm_aim,
    perceived_grasp_point,
    remembered_grasp_point,
)
from ..behaviour.haptic import palm_point
from ..behaviour.orienting import CAPTURE_HOLD_S, Orient, orient
from ..behaviour.params import BehaviourParams
from ..behaviour.phases import Phase, ReachRequest, Status
from ..behaviour.senses import BodySense
from ..body import (
    arm_forward_kinematics,
    build_humanoid,
    eye2world,
    forward_kinematics,
    place,
    point_in_world,
    posture,
    shoulder2world,
)
from ..collision import (
    arm_capsules,
    arm_clearance,
    capsule_clearance,
    capsule_distances,
    closest_contacts,
    path_clearance,
)
from ..hearing import AuditoryObservation, HearingParams, heard_covariance
from ..memory.base import MemoryModel
from ..memory.events import EventKind
from ..motion import grip
from ..motion.gait import WalkPlan, cadence, plan_walk, walk_pose
from ..motion.noise import signal_dependent
from ..planning import swivel_goals
from ..planning.kernel import point_jacobian
from ..transforms import apply, cartesian_from_spherical, invert, look_rotation, transform
from ..types import ArmModel, PostureName, Side
from ..validate import check_choice, check_finite_array, check_positive, check_world_point
from .contacts import ContactEvent
from .motor import PALM_REACHED_M, Motor
from .supports import fit_seated

CONTACT_TOLERANCE_M = 0.001  # an arm stops when it would go further than this into anything
PUSH_OUT_STEPS = 4
CARRIED_HOLD_S = 0.05  # an arm pushed out of the way holds its new posture this long (then rests there)
ARM_SEGMENT_FRAME = (3, 5, 7)  # the chain frame carrying the upper arm, forearm, hand (joints before it move it)
CONTACT_REPEAT_S = 0.25  # a touch that goes on (or comes back) within this is the same contact
GOAL_LIFT_STEP_M, GOAL_LIFT_STEPS = 0.015, 8  # a goal posture in a known obstacle: aim up to 12 cm higher
WRIST_GRID = np.array(  # (flexion, deviation) changes tried on an open-loop posture, smallest first
    sorted(
        ((f, d) for f in np.radians(np.arange(-60.0, 61.0, 10.0)) for d in np.radians([0.0, -15.0, 15.0])),
        key=lambda fd: abs(fd[0]) + abs(fd[1]),
    )
)
HAND_PITCHES = tuple(float(p) for p in np.radians([0.0, 25.0, 45.0]))  # a level or pitched-down hand
LEAN_LIFT = np.array([0.0, 0.0, 0.03])  # a resting palm is lifted this much off the table for a lean
NOISE_SCALES = np.array([1.0, 0.75, 0.5, 0.25, 0.0])  # a noisy command that collides is scaled down
GOAL_SWIVELS_RAD = tuple(np.radians([20.0, -20.0, 40.0, -40.0, 60.0, -60.0, 80.0, -80.0]))
ARM_SEGMENTS = ("upper_arm", "forearm", "hand")  # the order of eyehand.collision.arm_capsules

if TYPE_CHECKING:
    from ..vision.observation import Observation
    from ..vision.percept import Percept
    from .world import World

HANDS = ("right", "left")


class OnsetKind(StrEnum):
    """Movement onsets of a request, as events for listeners (``events.csv``)."""

    GAZE = "gaze_onset"
    HEAD = "head_onset"
    HAND = "hand_onset"


@dataclass(frozen=True)
class OnsetEvent:
    time: float
    kind: OnsetKind
    object_id: int


class HeardKind(StrEnum):
    HEARD = "heard"


@dataclass(frozen=True)
class HeardEvent:
    """A sound an agent heard, as an event for listeners (``events.csv``)."""

    time: float
    kind: HeardKind
    object_id: int


class TouchKind(StrEnum):
    TOUCH = "touch"


@dataclass(frozen=True)
class TouchEvent:
    """A hand touched an object, as an event for listeners (``events.csv``, the viewer): when,
    what, with which hand segment, where the hand felt it (world m; None for an object too big to
    be felt whole, such as a table: the touch then says only what it is), and how (``guard``: the
    contact guard stopped the hand; ``grasp``: the hand closed on it)."""

    time: float
    kind: TouchKind
    object_id: int
    segment: str
    felt_at: tuple[float, float, float] | None
    how: str


TOUCH_SIGMA_M = 0.005  # a touched object's felt place (docs/touch.md)
FEEL_WHOLE_M = 0.2  # objects with a bounding radius up to this are felt whole (a glass, a bottle)
MAX_TOUCHES = 10_000  # kept for summary.json
GAZE_POINT_TOLERANCE_M = 0.05  # a tracked target that moved less than this is not re-fixated
DEFAULT_HALF_WIDTH_M = 0.04  # an object the agent never measured: a hand-sized thing to grasp
MAX_HEARD = 10_000  # heard sounds kept for summary.json
FOOTSTEP_DB = 50.0  # a footstep at 1 m, dB SPL (soft shoes on a hard floor)
FOOTSTEP_S = 0.05
HELD_NEAR_M = 0.12  # an object seen this close to another body's hand is in that hand (docs/grasping.md)
STOOP_DEG = (20.0, 35.0, 50.0)  # trunk flexions tried, in order, for a grasp out of reach upright
MOUTH_BELOW_EYES_M = 0.07  # the mouth, below the eyes and
MOUTH_FORWARD_M = 0.02  # in front of them (head frame)
DEFAULT_HEIGHT_M = 0.10  # an object whose height the agent never measured


@dataclass
class Grip:
    """The grip of one hand over a grasping reach: onset, the perceived width, the peak so far."""

    request: ReachRequest
    t0: float
    width: float
    peak: float = 0.0
    t_peak: float = 0.0
    closed_at: float | None = None


@dataclass
class AgentState:
    """Everything about an agent that changes during a run (the model/data split's *data*)."""

    q: np.ndarray  # joint angles, rad (the body model's joint order)
    q_rest: np.ndarray
    root2world: np.ndarray
    frames2world: np.ndarray
    eye2world: np.ndarray
    gaze: GazeController
    motor: Motor
    reach: policy.ReachState = field(default_factory=policy.ReachState)
    walk: WalkPlan | None = None
    walked: bool = False  # a walk was started (for the script's ``arrived`` condition)
    look_target: tuple | None = None  # (kind, value) the gaze tracks outside reaching
    gaze_point: np.ndarray | None = None  # the world point of the latest gaze shift
    gaze_settled_at: float | None = 0.0
    percept: Any = None
    n_renderings: int = 0
    vision_seconds: float = 0.0
    still: bool = False  # True once a full act() ran with nothing moving
    moved: bool = True  # did the last act() change the body? (the world then updates the scene)
    commands: tuple[Command, ...] = ()  # decided this tick, applied in the act stage
    decided_at: float = 0.0
    old_eye2world: np.ndarray | None = None  # the view frame before this tick's motion
    half_widths: dict = field(default_factory=dict)  # object id -> half-width the agent's eye measured, m
    heights: dict = field(default_factory=dict)  # object id -> height the agent's eye measured, m
    orient_pending: Orient | None = None  # a sound's orienting response, waiting for its gaze onset
    pose_due: bool = False  # act() moved the joints this tick: the world poses the body, then posed()
    capture_until: float | None = None  # attention raised by a sound until then
    attention_before_capture: str | None = None
    next_footstep_at: float | None = None  # while walking: when the next foot strikes the floor
    held: dict = field(default_factory=dict)  # side -> object id in that hand (touch; the world sets it)
    grasp_result: str | None = None  # how the latest grasp felt (held, held_by_other, missed)
    grips: dict = field(default_factory=dict)  # side -> Grip of a grasping reach under way
    aperture: dict = field(default_factory=lambda: dict.fromkeys(HANDS, grip.REST_APERTURE_M))  # m
    opening: dict = field(default_factory=dict)  # side -> (t0, width) of a hand opening at release
    held_points: dict = field(default_factory=dict)  # side -> (base, top) of the held object in the hand, own estimate
    hold_point: dict = field(default_factory=dict)  # side -> the palm after the lift, body (root) frame
    stooping: bool = False  # a trunk flexion was planned so that a grasp comes within reach


def fresh_observation(percept, fresh_after: float, object_id: int) -> Observation | None:
    """The observation of ``object_id`` in ``percept`` if the percept was taken at or after
    ``fresh_after`` (within one attention period), else None."""
    if percept is None or percept.time < fresh_after:
        return None
    return percept.observations.get(object_id)


class AgentSenses:
    """The senses port (:class:`eyehand.behaviour.senses.Senses`) of one agent at one decision."""

    __slots__ = (
        "time",
        "memory",
        "body",
        "attention",
        "percept_time",
        "_percept",
        "_fresh_after",
        "_ids",
        "_in_other_hand",
    )

    def __init__(
        self,
        time: float,
        memory: MemoryModel,
        body: BodySense,
        attention: str,
        percept,
        fresh_after: float,
        ids,
        in_other_hand=None,
    ):
        self.time = time
        self.memory = memory
        self.body = body
        self.attention = attention
        self._percept = percept
        self.percept_time = None if percept is None else float(percept.time)
        self._fresh_after = fresh_after
        self._ids = ids
        self._in_other_hand = in_other_hand

    def seen_now(self, object_id: int) -> Observation | None:
        return fresh_observation(self._percept, self._fresh_after, object_id)

    def seen_in_other_hand(self, object_id: int) -> bool:
        return self._in_other_hand is not None and self._in_other_hand(object_id)

    def object_id(self, name: str) -> int:
        return self._ids(name)


class Agent:
    """One virtual human in a :class:`~eyehand.world.World`. Create it with ``world.add_agent``.

    Public API: :meth:`reach`, :meth:`look_at`, :meth:`walk_to`, :meth:`forget`,
    :meth:`set_gaze_now`, :attr:`attention`, :attr:`memory`, :attr:`percept`, :attr:`requests`,
    :attr:`active_request`, :attr:`reach_goal_in_world`. Angles are radians.
    """

    def __init__(
        self,
        world: World,
        name: str,
        *,
        memory: MemoryModel,
        rng: np.random.Generator,
        height: float = 1.75,
        position=(0.0, 0.0),
        heading: float = 0.0,
        posture_name: PostureName = "seated",
        hand: Side = "right",
        params: BehaviourParams | None = None,
        upper_arm: float | None = None,
        forearm: float | None = None,
        hearing: HearingParams | None = None,
    ):
        self.world = world
        self.name = name
        self.model = build_humanoid(height, upper_arm=upper_arm, forearm=forearm)
        self.posture_name = cast(PostureName, check_choice("posture", posture_name, ("standing", "seated")))
        self.dominant_hand = cast(Side, check_choice("hand", hand, HANDS))
        self.params = params if params is not None else BehaviourParams()
        if not isinstance(self.params, BehaviourParams):
            raise ValueError(f"params must be a BehaviourParams, got {params!r}")
        self.memory = memory
        self.rng = rng  # memory draws (a memory reach's aim)
        # one stream per source of noise, so that hearing a sound does not shift the motor noise
        seeds = rng.bit_generator.seed_seq.spawn(2)  # type: ignore[attr-defined]
        self.motor_rng = np.random.default_rng(seeds[0])
        self.hearing_rng = np.random.default_rng(seeds[1])
        self.hearing = hearing if hearing is not None else HearingParams()
        if not isinstance(self.hearing, HearingParams):
            raise ValueError(f"hearing must be a HearingParams, got {hearing!r}")
        self.heard: list = []  # (AuditoryObservation, heard place in world (3,)), for summary.json
        self.touches: list[TouchEvent] = []  # what the hands touched, for summary.json
        self.touch_rng = np.random.default_rng(rng.bit_generator.seed_seq.spawn(1)[0])  # type: ignore[attr-defined]
        self._last_hand_touch: tuple[float, int, Side] | None = None
        self.requests: list[ReachRequest] = []
        self.followups: list[ReachRequest] = []  # a drink or put-down waiting for the pick-up under way
        self.events: list = []  # (time, kind, object_name) of non-body objects, for summary.json
        self.contacts: list[ContactEvent] = []  # where an arm stopped against something
        self._other_hand_answer: tuple | None = None  # ((percept, object id, geometry version), answer)
        self._last_touch: tuple[str, int, float] | None = None  # (segment, object, time) of the latest touch
        self.arm_plans: list[tuple[float, str, str]] = []  # (time, side, planner status) of each arm movement
        self.body_ids: np.ndarray = np.zeros(0, dtype=np.int64)
        self.body_frames: np.ndarray = np.zeros(0, dtype=np.int64)
        self.head_id = 0
        self._chest_frame = int(self.model.segments["chest"])
        xy = check_finite_array("position", position, (2,))
        heading = float(check_finite_array("heading", heading, ()))
        self.seat_name: str | None = None  # what a seated body sits on and rests its forearms on
        self.table_name: str | None = None
        if self.posture_name == "seated":
            q, root2world, self.seat_name, self.table_name = fit_seated(world.scene, self.model, xy, heading)
        else:
            q = posture(self.model, self.posture_name)
            root2world = place(self.model, xy, heading, self.posture_name)
        frames2world = forward_kinematics(self.model, q, root2world)
        self.state = AgentState(
            q=q,
            q_rest=q.copy(),
            root2world=root2world,
            frames2world=frames2world,
            eye2world=eye2world(self.model, frames2world),
            gaze=GazeController(self.model),
            motor=Motor(self.model, self.params),
        )

    # ------------------------------------------------------------------ state, read-only views
    @property
    def q(self) -> np.ndarray:
        """Joint angles, rad (the body model's joint order)."""
        return self.state.q

    @property
    def q_rest(self) -> np.ndarray:
        return self.state.q_rest

    @property
    def root2world(self) -> np.ndarray:
        return self.state.root2world

    @property
    def frames2world(self) -> np.ndarray:
        return self.state.frames2world

    @property
    def eye2world(self) -> np.ndarray:
        """The view frame (the memory's frame), world."""
        return self.state.eye2world

    @property
    def gaze(self) -> GazeController:
        return self.state.gaze

    @property
    def walk(self) -> WalkPlan | None:
        """The walk under way (None when not walking)."""
        return self.state.walk

    @property
    def arrived(self) -> bool:
        """A walk was started and has ended."""
        return self.state.walked and self.state.walk is None

    @property
    def percept(self) -> Percept | None:
        """The latest visual percept."""
        return self.state.percept

    @property
    def n_renderings(self) -> int:
        return self.state.n_renderings

    @property
    def vision_seconds(self) -> float:
        return self.state.vision_seconds

    @property
    def moved(self) -> bool:
        return self.state.moved

    @property
    def active_request(self) -> ReachRequest | None:
        """The request being worked on (or queued), None when idle."""
        r = self.state.reach
        return r.queued if r.queued is not None else r.request

    @property
    def reach_goal_in_world(self) -> np.ndarray | None:
        """Where the running reach aims, as the agent believes (world m), None when not reaching."""
        r = self.state.reach
        if r.request is None or r.phase not in (
            Phase.VISUAL_REACH,
            Phase.CORRECTION,
            Phase.MEMORY_REACH,
            Phase.LOOK_AROUND,
        ):
            return None
        g = self.state.motor.goal_in_world
        return None if g is None else g.copy()

    @property
    def attention(self) -> str:
        """The attention level (``passive``, ``normal``, ``active``): how often vision updates."""
        return self.world.scheduler.level(self.name).value

    @attention.setter
    def attention(self, level: str) -> None:
        self.world.scheduler.set_level(self.name, level)

    # ------------------------------------------------------------------ requests (public API)
    def reach(self, target: str, hand: Side | None = None) -> ReachRequest:
        """Ask the agent to reach for the object named ``target`` with ``hand`` (None: it chooses).

        A running request is cancelled (status ``cancelled``) when the new one is taken up, at the
        next tick. Returns the new request.
        """
        obj = self.world.object_named(target)
        if obj.owner is not None:
            raise ValueError(f"unknown object {target!r} to reach: it is a body segment of agent {obj.owner[0]!r}")
        if hand is not None:
            check_choice("hand", hand, HANDS)
        for r in self.requests:
            if not r.done:
                r.cancel()
        for r in self.followups:  # they waited for a request that is cancelled now
            r.status, r.ended_at = Status.CANCELLED, float(self.world.time)
        self.followups.clear()
        req = ReachRequest(
            agent=self.name, target=obj.name, target_id=obj.object_id, requested_at=self.world.time, hand=hand
        )
        self.requests.append(req)
        self._measure(req.target_id, self.state.percept)
        t = self.world.time
        self.state.reach, cancelling = policy.submit(self.state.reach, req, self.senses(t), self.params)
        for c in cancelling:
            self._apply(c, t)
        # object size for Fitts' law and the grasp offset: from the agent's own eye, not the scene
        self.state.motor.half_width = self.state.half_widths.get(req.target_id, DEFAULT_HALF_WIDTH_M)
        if self.memory.believed(req.target_id) is not None:
            self.memory.mark_interest(req.target_id, self.world.time, reason="reach_target")
        self.state.still = False
        return req

    def pick_up(self, target: str, hand: Side | None = None) -> ReachRequest:
        """Reach for ``target``, grasp it (the grip opens to the perceived width + a margin and
        closes on it, Jeannerod 1984) and lift it ``params.lift_m``. Ends ``held`` (or as a reach
        does: ``not_found``, ``out_of_reach``; ``taken`` when another hand has it). One object a
        hand: ``ValueError`` when ``hand`` (or, with None, both hands) already holds something."""
        if hand is not None:
            check_choice("hand", hand, HANDS)
            in_hand = self.holding(hand)
            if in_hand is not None:
                raise ValueError(
                    f"agent {self.name!r}: the {hand} hand already holds "
                    f"{self.world.name_of(in_hand)!r}; put it down first"
                )
        elif all(self.state.held.get(h) is not None for h in HANDS):
            raise ValueError(f"agent {self.name!r}: both hands are full; put something down first")
        obj = self.world.object_named(target)
        if obj.object_id in self.state.held.values():
            raise ValueError(f"agent {self.name!r} already holds {target!r}")
        if hand is None:  # the free hand when the other is full
            full = [h for h in HANDS if self.state.held.get(h) is not None]
            hand = cast(Side, next(h for h in HANDS if h not in full)) if full else None
        return self._request(target, hand, "pick_up")

    def drink(self) -> ReachRequest:
        """Bring the held glass to the mouth (its rim ``params.mouth_forward_m`` in front of it),
        hold it there ``params.drink_s``, and back to where it was lifted to. Ends ``held``.
        ``ValueError`` when the agent holds nothing (and is not picking something up)."""
        side, name = self._held_for("drink")
        return self._request(name, side, "drink")

    def put_down(self, place) -> ReachRequest:
        """Put the held object down: its base on ``place``, a world point (x, y, z) m, or the name
        of a surface object (the object's base lands on its top, at the xy where the object is
        now, or at the surface's centre when that is not over it); the hand lets go and goes back
        to rest. Ends ``placed``. ``ValueError`` for a bad place or when nothing is held."""
        if isinstance(place, str):
            obj = self.world.object_named(place)
            if obj.owner is not None or obj.object_id not in self.world.scene:
                raise ValueError(f"put_down place {place!r} is not an object in the scene")
            side, name = self._held_for("put down", check_only=True)
            p = self._surface_place(obj.object_id, side, name)
        else:
            p = check_world_point("put_down place", place, (3,))
            side, name = self._held_for("put down", check_only=True)
        side, name = self._held_for("put down")
        req = self._request(name, side, "put_down")
        req.place = (float(p[0]), float(p[1]), float(p[2]))
        return req

    def holding(self, side: Side) -> int | None:
        """The id of the object hand ``side`` holds (None: the hand is free)."""
        return self.state.held.get(check_choice("hand", side, HANDS))

    def aperture(self, side: Side) -> float:
        """Hand ``side``'s grip aperture now, m."""
        return float(self.state.aperture[check_choice("hand", side, HANDS)])

    def _held_for(self, what: str, check_only: bool = False) -> tuple[Side, str]:
        """(hand, object name) of what the agent holds, or will hold when its pick_up ends."""
        for side in HANDS:
            oid = self.state.held.get(side)
            if oid is not None:
                return cast(Side, side), str(self.world.name_of(oid))
        r = self.active_request
        if r is not None and r.action == "pick_up" and not r.done:
            return cast(Side, r.hand or self.dominant_hand), r.target
        raise ValueError(f"agent {self.name!r} holds nothing to {what}: pick something up first")

    def _surface_place(self, surface_id: int, side: Side, name: str) -> np.ndarray:
        """Where on a surface object the held object goes: its top, at the xy of the hand's object
        now if that is over the surface, else the surface's centre."""
        V = self.world.scene.world_vertices(surface_id)
        lo, hi = V.min(axis=0), V.max(axis=0)
        oid = self.world.object_named(name).object_id
        xy = self.believed_in_world(oid)
        if xy is None or not (lo[0] <= xy[0] <= hi[0] and lo[1] <= xy[1] <= hi[1]):
            xy = 0.5 * (lo + hi)
        return np.array([float(xy[0]), float(xy[1]), float(hi[2])])

    def _request(self, target: str, hand: Side | None, action: str) -> ReachRequest:
        if action in ("drink", "put_down"):
            # a drink or put-down asked for while the pick-up runs waits for it: not a cancellation
            r = self.active_request
            if r is not None and r.action == "pick_up" and not r.done:
                req = ReachRequest(
                    agent=self.name,
                    target=target,
                    target_id=self.world.object_named(target).object_id,
                    requested_at=self.world.time,
                    hand=hand,
                    action=action,
                )
                self.requests.append(req)
                self.followups.append(req)
                return req
        req = self.reach(target, hand)
        req.action = action
        return req

    def look_at(self, target=None, *, direction: tuple[float, float] | None = None) -> None:
        """Look at an object or agent (by name: where it is perceived or remembered), a world point
        (3,), or ``direction=(azimuth, elevation)`` of the chest frame, rad."""
        st = self.state
        if direction is not None:
            if target is not None:
                raise ValueError(f"look_at takes a target or a direction, not both: {target!r}, {direction!r}")
            az, el = check_finite_array("direction", direction, (2,))
            if abs(el) > np.pi / 2:
                raise ValueError(f"elevation must be within [-pi/2, pi/2] rad, got {direction[1]!r}")
            st.look_target = ("direction", (float(az), float(el)))
        elif isinstance(target, str):
            if target in self.world.agents:
                st.look_target = ("agent", target)
            else:
                st.look_target = ("object", self.world.object_named(target).object_id)
        elif isinstance(target, tuple) and len(target) == 3 and isinstance(target[0], str):
            raise ValueError(
                f"look_at({target!r}): give a direction as look_at(direction=(azimuth, elevation)) in radians"
            )
        elif target is None:
            raise ValueError("look_at needs a target (name or world point) or direction=(azimuth, elevation)")
        else:
            st.look_target = ("point", check_finite_array("look target", target, (3,)))
        self._aim_gaze_at_look_target(self.world.time)

    def walk_to(self, xy, speed: float = 1.2, heading: float | None = None) -> None:
        """Walk (standing) to world ``xy`` (m) at ``speed`` m/s, then turn to ``heading`` (rad) if
        given. The gait is :func:`eyehand.motion.gait.plan_walk`: smooth turns, speed ramps."""
        xy = check_world_point("walk target", xy, (2,))  # within the world size limit
        speed = check_positive("speed", speed)
        if heading is not None:
            heading = float(check_finite_array("heading", heading, ()))
        R = self.state.root2world
        h0 = float(np.arctan2(R[1, 0], R[0, 0]))
        self.state.walk = plan_walk(R[:2, 3], h0, xy, speed, self.world.time, heading)
        self.state.walked = True

    def forget(self, target: str | None = None) -> None:
        """Forget one object (by name) or everything."""
        if target is None:
            self.memory.forget()
        else:
            self.memory.forget(self.world.object_named(target).object_id)

    def set_task(self, targets) -> list[int]:
        """The objects this agent's task names (names): its memory keeps them in LTM from the
        first sight (``memory.mark_task``, reason ``"task"``; docs/memory.md). Returns their ids."""
        if isinstance(targets, str):
            raise ValueError(f"targets must be a list of object names, got the string {targets!r}")
        ids = [self.world.object_named(name).object_id for name in targets]
        mark = getattr(self.memory, "mark_task", None)
        if mark is not None:
            mark(ids, self.world.time)
        return ids

    def set_gaze_now(self, azimuth: float, elevation: float) -> None:
        """Set the line of sight at once (no movement), in the chest frame, rad. The head carries
        the gaze model's final shares (:class:`~eyehand.behaviour.gaze.GazeParams`: 69% of the
        azimuth, 52% of an upward and 8% of a downward elevation), the eyes the rest."""
        m, st = self.model, self.state
        q = st.q
        az = float(check_finite_array("azimuth", azimuth, ()))
        el = float(check_finite_array("elevation", elevation, ()))
        gp = GAZE_PARAMS
        lo, hi = m.limits("neck_yaw")
        neck = min(max(gp.head_share_azimuth * az, lo), hi)
        lo, hi = m.limits("neck_pitch")
        pitch = min(max((gp.head_share_up if el > 0 else gp.head_share_down) * el, lo), hi)
        q[m.index("neck_yaw")] = neck
        q[m.index("neck_pitch")] = pitch
        for s in ("_r", "_l"):
            q[m.index("eye_yaw" + s)] = np.clip(az - neck, *m.limits("eye_yaw" + s))
            q[m.index("eye_pitch" + s)] = np.clip(el - pitch, *m.limits("eye_pitch" + s))
        forward_kinematics(m, q, st.root2world, out=st.frames2world)
        st.eye2world = eye2world(m, st.frames2world)
        st.still = False
        st.moved = True

    # ------------------------------------------------------------------ geometry helpers
    @property
    def hand_radius_m(self) -> float:
        """The hand capsule's radius, m."""
        return next(c.radius for c in self.model.capsules if c.segment == "hand_r")

    @property
    def grasp_standoff(self) -> float:
        """How far the palm point stays off the surface it grasps, m: the hand is a straight rigid
        capsule in line with the forearm, so its far end (the fingers) meets the surface first; the
        palm point stops where that end touches (its offset past the palm point plus its radius)."""
        cap = next(c for c in self.model.capsules if c.segment == "hand_r")
        palm = abs(self.params.palm_in_hand(self.model)[2])
        return max(abs(cap.p0[2]), abs(cap.p1[2])) - palm + cap.radius

    def shoulder_in_world(self, side: Side) -> np.ndarray:
        return shoulder2world(self.model, self.state.frames2world, side)[:3, 3].copy()

    def hand_point_in_world(self, side: Side) -> np.ndarray:
        """The hand's contact point (palm), the end point that grasping aims at."""
        seg = "hand_r" if side == "right" else "hand_l"
        return point_in_world(self.model, self.state.frames2world, seg, self.params.palm_in_hand(self.model))

    def hand_frame_in_world(self, side: Side) -> np.ndarray:
        """The hand segment's frame (world); a held object keeps its pose in it."""
        return self.state.frames2world[self.model.segments["hand_r" if side == "right" else "hand_l"]]

    def believed_in_world(self, object_id: int) -> np.ndarray | None:
        b = self.memory.believed(object_id)
        if b is None:
            return None
        return apply(self.state.eye2world, b.p_in_view)

    def seen_now(self, object_id: int) -> Observation | None:
        """Observation of ``object_id`` in the latest percept if that percept is fresh, else None."""
        return fresh_observation(self.state.percept, self._fresh_after(), object_id)

    def _fresh_after(self) -> float:
        w = self.world
        return w.time - w.scheduler.period(self.name) * w.dt - 1e-9

    # ------------------------------------------------------------------ stage: perceive
    def look(self, t: float, eyes=None) -> Percept:
        """Render and scan this agent's view (no state change; safe in a worker thread)."""
        eyes = self.world.eyes if eyes is None else eyes
        return eyes.perceive(self.world.scene, self.state.eye2world, t, exclude_ids=(self.head_id,))

    def perceive(self, t: float, percept: Percept) -> None:
        """One vision update: keep the percept and update memory with it."""
        st = self.state
        st.percept = percept
        st.n_renderings += 1
        st.vision_seconds += percept.elapsed_s
        self.world.scheduler.record_vision_time(percept.elapsed_s)
        events = self.memory.observe(percept, t, st.eye2world, view=percept) or ()
        sink = getattr(getattr(self.memory, "events", None), "sink", None)
        if not getattr(sink, "delivers_to_agent", False):  # a memory the world did not make
            for ev in events:
                self.record_event(ev)
        r = st.reach.request or st.reach.queued
        if r is not None and self._measure(r.target_id, percept):
            st.motor.half_width = st.half_widths[r.target_id]

    def _measure(self, object_id: int, percept) -> bool:
        """Keep the object's half-width as the image box shows it (the visible width at the depth
        of its nearest pixel, halved). Returns whether the percept measured it."""
        extent = getattr(getattr(percept, "observations", None), "extent_m", None)
        wh = extent(object_id) if extent is not None else None
        if wh is None:
            return False
        self.state.half_widths[object_id] = 0.5 * wh[0]
        self.state.heights[object_id] = float(wh[1])
        return True

    def inspect(self, object_id: int, t: float):
        """A narrow, high-acuity look along the line of sight (the fovea): it measures
        ``object_id``'s visible surface only when the object's perceived direction is within
        ``params.fovea_deg`` of where the eyes point.

        Returns ``(P_surface_in_world (n, 3) or None, occluded)`` (see ``Eyes.surface_points``);
        ``(None, False)`` when the object is not believed or not foveated. Counts as a rendering
        when it renders.
        """
        b = self.memory.believed(object_id)
        if b is None:
            return None, False
        E = self.state.eye2world
        p_eye = E[:3, 3]
        p = np.asarray(b.p_in_view, dtype=float)
        if np.arctan2(np.hypot(p[0], p[2]), p[1]) > np.radians(self.params.fovea_deg):
            return None, False  # in the periphery: the box centre is all the eye has
        look = transform(look_rotation(E[:3, 1]), p_eye)
        out = self.world.eyes.surface_points(self.world.scene, look, object_id, exclude_ids=(self.head_id,))
        self.state.n_renderings += 1
        return out

    # ------------------------------------------------------------------ stage: decide
    def senses(self, t: float) -> AgentSenses:
        """The senses port at decision time ``t``."""
        st, motor = self.state, self.state.motor
        gaze = st.gaze
        plan = gaze.plan
        phase = gaze.phase
        landed = None
        if plan is not None and phase not in (GazePhase.LATENT, GazePhase.SACCADE):
            landed = plan.t_saccade_end
        # the line of sight in the chest frame (plain floats: this runs per reaching agent per tick)
        C, v = st.frames2world[self._chest_frame], st.eye2world[:3, 1].tolist()
        c0, c1, c2 = C[:3, 0].tolist(), C[:3, 1].tolist(), C[:3, 2].tolist()
        dx = c0[0] * v[0] + c0[1] * v[1] + c0[2] * v[2]
        dy = c1[0] * v[0] + c1[1] * v[1] + c1[2] * v[2]
        dz = c2[0] * v[0] + c2[1] * v[1] + c2[2] * v[2]
        gaze_in_chest = (math.atan2(dx, dy), math.asin(max(-1.0, min(1.0, dz))))
        body = BodySense(
            eye2world=st.eye2world,
            root2world=st.root2world,
            dominant_hand=self.dominant_hand,
            gaze_settled=phase in (GazePhase.IDLE, GazePhase.FIXATING),
            gaze_settled_at=st.gaze_settled_at,
            gaze_onset=gaze.onset,
            gaze_landed_at=landed,
            gaze_latency=gaze.params.latency,
            gaze_in_chest=gaze_in_chest,
            arm_plan=motor.arm_plan,
            goal_status=motor.goal_status,
            goal_foveal=motor.goal_foveal,
            # only the correction phase reads it (an arm FK)
            plan_miss_m=motor.plan_miss(self._planning_frames()) if st.reach.phase == Phase.CORRECTION else None,
            spine_planned=motor.spine is not None,
            spine_plan_end=motor.spine_plan_end,
            held=tuple(sorted(st.held.items())),
            grasp_result=st.grasp_result,
            last_touch=self._last_hand_touch,
            vision_on=self.world.vision_on(self.name),
        )
        return AgentSenses(
            t,
            self.memory,
            body,
            self.attention,
            st.percept,
            self._fresh_after(),
            lambda name: self.world.object_named(name).object_id,
            self._seen_in_other_hand,
        )

    def _seen_in_other_hand(self, object_id: int) -> bool:
        """The latest fresh percept shows ``object_id`` within ``HELD_NEAR_M`` of a hand segment of
        another body (both as this agent's eye sees them: box centres from its own percept)."""
        st = self.state
        percept = st.percept
        if percept is None or percept.time < self._fresh_after():
            return False
        # the answer depends only on the look, the object and the bodies' hands: asked every tick
        # of a reach, it is worked out once per look
        key = (percept, int(object_id), self.world.scene.geometry_version)
        cached = self._other_hand_answer
        if cached is not None and cached[0][0] is key[0] and cached[0][1:] == key[1:]:
            return cached[1]
        obs = percept.observations.get(object_id)
        if obs is None:
            self._other_hand_answer = (key, False)
            return False
        table = percept.observations
        lut = self.world.hand_segment_lut()  # id -> is a hand segment of some body
        ids = np.asarray(table.ids, dtype=np.int64)
        mask = lut[np.minimum(ids, len(lut) - 1)] & (ids < len(lut))
        for own in self.hand_ids:
            mask &= ids != own
        answer = False
        if mask.any():
            # the other bodies' hands in this look, in the same view frame as the object: one array
            P = cartesian_from_spherical(table.sph[mask])
            answer = bool((np.linalg.norm(P - obs.p_in_view(), axis=1) < HELD_NEAR_M).any())
        self._other_hand_answer = (key, answer)
        return answer

    @property
    def hand_ids(self) -> tuple[int, ...]:
        """The scene ids of this agent's two hand segments."""
        ids = getattr(self, "_hand_ids", None)
        if ids is None:
            segs = [self.world.scene.get(int(i)) for i in self.body_ids]
            ids = self._hand_ids = tuple(
                o.object_id for o in segs if o.owner is not None and o.owner[1] in ("hand_r", "hand_l")
            )
        return ids

    def decide(self, t: float) -> None:
        """Run the reach policy (pure); its commands wait for the act stage."""
        st = self.state
        st.decided_at = t
        if st.reach.idle and self.followups:
            self._start_followup(t)
        if st.reach.idle:
            st.commands = ()
            return
        st.reach, st.commands = policy.step(st.reach, self.senses(t), self.params)

    def _start_followup(self, t: float) -> None:
        """A drink or put-down that waited for the pick-up: it starts now if the hand holds the
        object, else it ends ``cancelled`` (note ``not_holding``)."""
        req = self.followups.pop(0)
        side = next((h for h, oid in self.state.held.items() if oid == req.target_id), None)
        if side is None:
            req.notes.append("not_holding")
            req.status, req.ended_at = Status.CANCELLED, float(t)
            return
        req.hand = cast(Side, side)
        req.requested_at = float(t)
        self.state.reach, cancelling = policy.submit(self.state.reach, req, self.senses(t), self.params)
        for c in cancelling:
            self._apply(c, t)
        self.state.still = False

    # ------------------------------------------------------------------ stage: act
    def act(self, t_next: float) -> None:
        """Apply this tick's commands at the decision time, keep tracking a look target, then move
        the body to ``t_next``."""
        st = self.state
        t = st.decided_at
        for c in st.commands:
            self._apply(c, t)
        st.commands = ()
        self._orienting(t)
        lt = st.look_target
        if st.reach.request is None and lt is not None and lt[0] in ("agent", "object"):
            self._aim_gaze_at_look_target(t, only_if_seen=True)  # keep tracking it whenever seen again
        # A still agent (no request, no trajectory, gaze settled, not walking) costs nothing:
        # its posture, eye and memory frame are exactly as after the last full update.
        moving = not st.reach.idle or st.motor.moving(t_next) or st.walk is not None or not st.gaze.settled
        st.old_eye2world = None
        if st.still and not moving:
            st.moved = False
            return
        st.still = not moving
        st.moved = True
        st.old_eye2world = st.eye2world
        q = st.q
        st.motor.apply(t_next, q)
        self._update_grips(t_next)
        self._walk_step(t_next, q)
        st.gaze.update(t_next, q, st.root2world, out=q)
        if st.gaze_settled_at is None and st.gaze.settled:
            st.gaze_settled_at = t_next
        r, plan = st.reach.request, st.gaze.plan
        if (
            r is not None
            and r.gaze_onset is not None
            and r.head_onset is None
            and plan is not None
            and plan.t_onset == r.gaze_onset
            and plan.head_duration > 0.0
        ):
            r.head_onset = float(plan.t_head_start)
            self._onset(OnsetKind.HEAD, r)
        st.pose_due = True  # the world runs the FK of every moving body in one call, then posed()

    def posed(self, t_next: float, eye2world_now: np.ndarray) -> None:
        """The rest of the act stage once the world's batched FK wrote this tick's frames into
        ``frames2world``: the view frame it worked out, then the contact guard (from the decision
        time to ``t_next``)."""
        st = self.state
        assert st.pose_due  # act() moved the joints this tick
        st.pose_due = False
        st.eye2world = eye2world_now
        if st.motor.arms:
            self._guard_arms(st.decided_at, t_next)

    def update_memory_frame(self) -> None:
        """Re-express the memory in the view frame the body moved to this tick."""
        st = self.state
        if st.old_eye2world is not None:
            self.memory.on_view_moved(st.old_eye2world, st.eye2world)
            st.old_eye2world = None

    # ------------------------------------------------------------------ command execution
    def _apply(self, c: Command, t: float) -> None:
        st, motor = self.state, self.state.motor
        if isinstance(c, EnterPhase):
            c.request.enter(c.phase, t)
        elif isinstance(c, SetHand):
            c.request.hand = c.side
        elif isinstance(c, AddNote):
            c.request.notes.append(c.note)
        elif isinstance(c, LookAtPoint):
            self._gaze_point(np.asarray(c.p_in_world, dtype=float), t)
            self._note_gaze_onset()
        elif isinstance(c, LookDirection):
            self._gaze_direction(c.azimuth, c.elevation, t)
        elif isinstance(c, SetAttention):
            if self.attention != c.level:
                self.attention = c.level
        elif isinstance(c, ScoreRetarget):
            c.request.retarget_distance = self.world.referee.grasp_error(self, c.request)
        elif isinstance(c, ReachVisually):
            if c.correction:
                self._correct(c.target_id, c.side, t)
            else:
                self._reach_visually(c.target_id, c.side, t)
        elif isinstance(c, ReachFromMemory):
            self._reach_from_memory(c.target_id, c.side, t)
        elif isinstance(c, Retract):
            q7_rest = st.q_rest[motor.chain(c.side).joint_indices]
            dist = float(np.linalg.norm(self.hand_point_in_world(c.side) - self._rest_hand_point(c.side)))
            self._plan_arm(t, c.side, q7_rest, motor.fitts(dist, width=self.params.retract_width))
        elif isinstance(c, Lean):
            motor.lean(t, c.lateral, st.q)
            st.stooping = False
            self._keep_arms_clear_of_lean(t)
        elif isinstance(c, Finish):
            r = c.request
            if c.status == Status.REACHED and self._stopped_short(r):
                c = Finish(r, Status.BLOCKED)  # the planned goal was fine, but something stopped the hand on the way
            r.final_error = self.world.referee.grasp_error(self, r)
            r.status = c.status
            r.ended_at = float(t)
            r.enter(Phase.DONE, t)
            if r.hand is not None and r.action == "pick_up":
                st.grips.pop(r.hand, None)  # a grip that never closed on the object
        elif isinstance(c, Grasp):
            self._grasp(c, t)
        elif isinstance(c, MoveHeld):
            self._move_held(c, t)
        elif isinstance(c, FeelAt):
            self._feel_at(c, t)
        elif isinstance(c, Release):
            oid = st.held.get(c.side)
            if oid is not None:
                self.world.release(oid)
                st.opening[c.side] = (float(t), float(st.aperture[c.side]))
            st.held_points.pop(c.side, None)
        else:
            raise TypeError(f"unknown command {c!r}")

    def _plan_arm(
        self,
        t: float,
        side: Side,
        q7_goal: np.ndarray,
        duration: float,
        target_id: int | None = None,
        frames2world: np.ndarray | None = None,
        exclude_ids: tuple[int, ...] = (),
    ):
        """Plan an arm movement around the obstacles the agent knows (its memory's objects and the
        other bodies; the target left out, and ``exclude_ids``). A reach whose plan fails keeps the
        direct movement (the contact guard stops it at the first contact) and its goal's status
        becomes ``blocked``."""
        st, motor = self.state, self.state.motor
        chain = motor.chain(side)
        q7_goal = np.clip(q7_goal, chain.lower, chain.upper)
        sh2w = shoulder2world(self.model, st.frames2world if frames2world is None else frames2world, side)
        known = set(self.memory.known_ids())
        geo = self.world.geometry
        held = self._held_ids() + tuple(exclude_ids)  # held ones move with the hands
        obstacles = geo.near(sh2w[:3, 3], self.name, known_ids=known, exclude_ids=held)
        status = motor.plan_arm(t, side, q7_goal, duration, st.q, shoulder2world=sh2w, obstacles=obstacles)
        if target_id is not None and status == "goal_in_collision":
            # the goal touches the target itself (the grasp, or motor noise past its surface): the
            # path still goes round it (it was an obstacle above); only the goal may touch it
            obstacles = geo.near(sh2w[:3, 3], self.name, known_ids=known, exclude_ids=held + (target_id,))
            status = motor.plan_arm(t, side, q7_goal, duration, st.q, shoulder2world=sh2w, obstacles=obstacles)
        if target_id is not None and status in ("goal_in_collision", "no_path"):
            motor.goal_status = "blocked"
        self.arm_plans.append((float(t), side, status))
        return status

    def _solve_clear(self, aim: np.ndarray, F: np.ndarray, side: Side, model: ArmModel, corrector, target_id: int):
        """The goal posture for ``aim`` that keeps the arm out of what the agent knows (posture-based
        planning's constraint on the goal, Rosenbaum et al. 2001). The sensorimotor model's posture
        first; if it would put the arm into something (the table under a low glass: the straight
        hand points down at it, or the open-loop memory posture drops the forearm), the same hand
        with the elbow swivelled out, then a level hand (visual reaches), then an aim up to
        ``GOAL_LIFT_STEPS`` steps higher. The first clear candidate wins. Returns (solution, aim)."""
        motor = self.state.motor
        res = motor.solve(aim, F, side, model, corrector)
        if res.q is None:
            return res, aim
        sh2w = shoulder2world(self.model, F, side)
        obs = self.world.geometry.near(
            sh2w[:3, 3], self.name, known_ids=set(self.memory.known_ids()), exclude_ids=self._held_ids() + (target_id,)
        )
        if len(obs) == 0:
            return res, aim

        chain = motor.chain(side)

        def first_clear(r):
            P0, P1, R = arm_capsules(self.model, side, sh2w, r.q[None])
            if path_clearance(P0, P1, R, obs).min() >= 0.0:  # the model's posture is clear: no alternatives needed
                return r.q
            Q = np.vstack([r.q[None], swivel_goals(self.model, side, r.q, GOAL_SWIVELS_RAD)])
            if corrector is None:  # the open-loop memory posture: the wrist may bend the hand up off the table
                W = np.repeat(r.q[None], len(WRIST_GRID), axis=0)
                W[:, 5:] = np.clip(W[:, 5:] + WRIST_GRID, chain.lower[5:], chain.upper[5:])
                Q = np.vstack([Q, W])
            P0, P1, R = arm_capsules(self.model, side, sh2w, Q)
            ok = np.flatnonzero(path_clearance(P0, P1, R, obs).min(axis=1) >= 0.0)
            return None if len(ok) == 0 else Q[int(ok[0])]

        # a higher aim still grasps the object only below its top (as the agent's eye measured it);
        # the open-loop memory reach only brings the hand near the place, so it may aim higher
        believed = self.believed_in_world(target_id) if target_id >= 0 and corrector is not None else None
        top = np.inf if believed is None else believed[2] + 0.5 * self.state.heights.get(target_id, DEFAULT_HEIGHT_M)
        for k in range(GOAL_LIFT_STEPS + 1):
            a = aim + np.array([0.0, 0.0, k * GOAL_LIFT_STEP_M])
            if k > 0 and a[2] > top:
                break
            for pitch in (None, *HAND_PITCHES) if corrector is not None else (None,):  # None: the model's hand
                r = res if (k == 0 and pitch is None) else motor.solve(a, F, side, model, corrector, hand_pitch=pitch)
                if r.q is None:
                    continue
                q = first_clear(r)
                if q is not None:
                    return replace(r, q=q), a
        return res, aim

    def _guard_arms(self, t_prev: float, t_next: float) -> None:
        """Stop a moving arm at its first contact with anything (the truth, seen or not): the
        posture where it touches, found by bisection on the trajectory between the ticks."""
        st, motor = self.state, self.state.motor
        trunk_moving = (motor.spine is not None and t_next <= motor.spine.t_end + 1e-9) or st.walk is not None
        for side in ("right", "left"):
            side = cast(Side, side)
            traj = motor.arms.get(side)
            if traj is None or t_next > traj.t_end + 1e-9 or t_next <= traj.t0:
                if trunk_moving:  # an arm at rest carried by the trunk (a stoop, a lean, a turn)
                    self._carried_arm_clear(side, t_next)
                continue
            chain = motor.chain(side)
            sh2w = shoulder2world(self.model, st.frames2world, side)
            obs = self.world.geometry.near(sh2w[:3, 3], self.name, exclude_ids=self._held_ids())
            if len(obs) == 0:
                continue

            def clearance(tt: float, side=side, sh2w=sh2w, traj=traj, chain=chain, obs=obs):
                q7 = np.clip(traj.position_at(tt), chain.lower, chain.upper)
                c = arm_clearance(self.model, side, sh2w, q7, obs)
                return q7, c

            q7, c = clearance(t_next)
            if c.min() >= -CONTACT_TOLERANCE_M:
                continue
            lo, hi = max(t_prev, traj.t0), t_next  # clear at lo (the guard held it there), touching at hi
            q_lo, c_lo = clearance(lo)
            if c_lo.min() < -CONTACT_TOLERANCE_M:  # already in (the trunk carried it there): give way
                q_out = self._push_out(side, sh2w, q_lo, obs)
                motor.stop_arm(lo, side, q_out)
                self._set_arm_posture(side, q_out)
                continue
            for _ in range(8):
                if hi - lo < 1e-4:
                    break
                mid = 0.5 * (lo + hi)
                qm, cm = clearance(mid)
                if cm.min() < -CONTACT_TOLERANCE_M:
                    hi = mid
                else:
                    lo, q_lo = mid, qm
            motor.stop_arm(lo, side, q_lo)
            P0, P1, R = arm_capsules(self.model, side, sh2w, q7)
            D = capsule_distances(
                P0.reshape(-1, 3), P1.reshape(-1, 3), R, obs
            )  # (3 segments, m obstacles) at the touching posture
            k, j = np.unravel_index(int(np.argmin(D)), D.shape)
            seg = ARM_SEGMENTS[int(k)] + ("_r" if side == "right" else "_l")
            oid = int(obs.ids[int(j)])
            if side == motor.arm_side:
                motor.stopped_by = oid  # the reaching arm stopped short against this (until the next plan)
            last = self._last_touch
            self._last_touch = (seg, oid, float(t_next))
            if last is None or last[:2] != (seg, oid) or lo - last[2] > CONTACT_REPEAT_S:
                ev = ContactEvent(float(lo), seg, oid, float(-c.min()), oid in set(self.memory.known_ids()))
                self.contacts.append(ev)  # one event per touch, not one per tick it lasts
                self.world.notify_event(self.name, ev, self.world.name_of(oid))
                if ARM_SEGMENTS[int(k)] == "hand":
                    self.touch(float(lo), oid, seg, "guard")
            self._set_arm_posture(side, q_lo)

    def _set_arm_posture(self, side: Side, q7: np.ndarray) -> None:
        """Put arm ``side`` at ``q7`` now (the guard stopped or pushed it): posture, frames and eye."""
        st = self.state
        st.q[self.state.motor.chain(side).joint_indices] = q7
        forward_kinematics(self.model, st.q, st.root2world, out=st.frames2world)
        st.eye2world = eye2world(self.model, st.frames2world)

    def _carried_arm_clear(self, side: Side, t: float) -> None:
        """An arm that is not moving of its own but is carried into something by the trunk gives
        way (pushed out along the contact normals) and holds there."""
        st, motor = self.state, self.state.motor
        chain = motor.chain(side)
        sh2w = shoulder2world(self.model, st.frames2world, side)
        obs = self.world.geometry.near(sh2w[:3, 3], self.name, exclude_ids=self._held_ids())
        if len(obs) == 0:
            return
        q7 = st.q[chain.joint_indices].copy()
        P0, P1, R = arm_capsules(self.model, side, sh2w, q7)
        if capsule_clearance(P0.reshape(-1, 3), P1.reshape(-1, 3), R, obs).min() >= -CONTACT_TOLERANCE_M:
            return
        q_out = self._push_out(side, sh2w, q7, obs)
        motor.hold_arm(t, side, q_out, CARRIED_HOLD_S)
        self._set_arm_posture(side, q_out)

    def _push_out(self, side: Side, sh2w: np.ndarray, q7: np.ndarray, obs) -> np.ndarray:
        """The arm posture nearest ``q7`` whose capsules are out of the obstacles: a few least-norm
        joint steps along the contact normals (``J^+`` of the penetrating points' way out)."""
        chain = self.state.motor.chain(side)
        q = q7.copy()
        for _ in range(PUSH_OUT_STEPS):
            P0, P1, R = arm_capsules(self.model, side, sh2w, q)
            con = closest_contacts(P0.reshape(-1, 3), P1.reshape(-1, 3), R, obs)
            bad = np.flatnonzero(con.distance < 0.0)
            if len(bad) == 0:
                break
            rows, rhs = [], []
            J = np.empty((3, 7))
            for i in bad:  # the witness point's Jacobian (the joints that move its segment), along the normal
                point_jacobian(chain.origins, chain.axes, sh2w, q, ARM_SEGMENT_FRAME[i], con.point_on_capsule[i], J)
                rows.append(con.normal[i] @ J)
                rhs.append(-con.distance[i] + 0.002)
            dq = np.linalg.lstsq(np.array(rows), np.array(rhs), rcond=None)[0]
            q = np.clip(q + dq, chain.lower, chain.upper)
        return q

    def _stopped_short(self, r: ReachRequest) -> bool:
        """The reaching arm's last movement was stopped by something other than the target, with
        the palm still more than ``PALM_REACHED_M`` from its goal."""
        motor = self.state.motor
        if motor.stopped_by is None or motor.stopped_by == r.target_id or r.hand is None or motor.goal_in_world is None:
            return False
        return float(np.linalg.norm(self.hand_point_in_world(r.hand) - motor.goal_in_world)) > PALM_REACHED_M

    def _held_ids(self) -> tuple[int, ...]:
        """The objects this agent's hands hold (they move with the hands: not obstacles to them)."""
        return tuple(oid for oid, h in self.world.holds.items() if h.agent == self.name)

    # ------------------------------------------------------------------ grasping (docs/grasping.md)
    def _start_grip(self, side: Side, t: float) -> None:
        r = self.state.reach.request
        if r is not None and r.grasps and side not in self.state.grips:
            self.state.grips[side] = Grip(r, float(t), 2.0 * self.state.motor.half_width)

    def _update_grips(self, t: float) -> None:
        """Each hand's aperture at ``t``: the grip of a grasping reach (open to the perceived width
        + margin, peak at ``grip_peak_fraction``, closed to the width at contact), the opening at a
        release and the relaxing after it; a holding hand keeps the width it closed to."""
        st, p = self.state, self.params
        for side, g in st.grips.items():
            arm = st.motor.arms.get(side)
            if arm is None or arm.t0 + arm.duration <= g.t0:
                continue
            t_end = arm.t0 + arm.duration
            g.width = min(2.0 * st.motor.half_width, grip.MAX_APERTURE_M - p.grip_margin)
            a = grip.aperture_at(
                min(t, t_end), g.t0, t_end, g.width, margin=p.grip_margin, peak_fraction=p.grip_peak_fraction
            )
            if a > g.peak:
                g.peak, g.t_peak = a, min(t, t_end)
            st.aperture[side] = a
        for side, (t0, width) in list(st.opening.items()):
            u = (t - t0) / max(p.release_s, 1e-6)
            if u <= 1.0:
                st.aperture[side] = grip.opening(u, width, margin=p.grip_margin)
            elif u <= 1.0 + 0.5 / max(p.release_s, 1e-6):  # relaxes to rest over 0.5 s
                u2 = (u - 1.0) * max(p.release_s, 1e-6) / 0.5
                st.aperture[side] = grip.opening(u2, width, margin=p.grip_margin, closed=True)
            else:
                st.aperture[side] = grip.REST_APERTURE_M
                del st.opening[side]

    def _grasp(self, c: Grasp, t: float) -> None:
        st = self.state
        res = self.world.grasp(self, c.side, c.request.target_id)
        st.grasp_result = res
        g = st.grips.pop(c.side, None)
        if g is not None:
            span = max(float(t) - g.t0, 1e-9)
            c.request.grip = {
                "width_m": g.width,
                "peak_aperture_m": g.peak,
                "peak_time_fraction": (g.t_peak - g.t0) / span,
            }
            st.aperture[c.side] = g.width
        if res != "held":
            st.opening[c.side] = (float(t), float(st.aperture[c.side]))
            return
        self.touch(float(t), c.request.target_id, "hand_r" if c.side == "right" else "hand_l", "grasp")
        # where the object's base and top are in the hand, as the agent knows them: the palm
        # (proprioception) is the grasp standoff off the object's side, the centre a perceived half-width further
        # from the shoulder, at the palm's height (the grasp is at mid-height); the height its eye
        # measured. Never the scene's truth.
        oid = c.request.target_id
        palm = self.hand_point_in_world(c.side)
        away = palm - self.shoulder_in_world(c.side)
        away[2] = 0.0
        n = float(np.linalg.norm(away))
        centre = palm + ((self.grasp_standoff + st.motor.half_width) / n * away if n > 1e-9 else 0.0)
        h = st.heights.get(oid, DEFAULT_HEIGHT_M)
        w2h = invert(self.hand_frame_in_world(c.side))
        up = np.array([0.0, 0.0, 0.5 * h])
        st.held_points[c.side] = (apply(w2h, centre - up), apply(w2h, centre + up))

    def _keep_arms_clear_of_lean(self, t: float) -> None:
        """The trunk is about to lean: an arm whose planned (or resting) posture would be carried
        into something the agent knows (the table under a resting hand, the glass under a reaching
        one) is re-planned so that its palm goes where it was going in the world (a resting palm a
        little higher), solved for the leaned trunk."""
        st, motor = self.state, self.state.motor
        assert motor.spine is not None
        q = st.q.copy()
        q[motor.spine_idx] = motor.spine.goal
        F_end = forward_kinematics(self.model, q, st.root2world)
        r = st.reach.request
        for side in ("right", "left"):
            side = cast(Side, side)
            chain = motor.chain(side)
            traj = motor.arms.get(side)
            q7 = traj.goal if traj is not None else st.q_rest[chain.joint_indices]
            sh_end = shoulder2world(self.model, F_end, side)
            obs = self.world.geometry.near(
                sh_end[:3, 3], self.name, known_ids=set(self.memory.known_ids()), exclude_ids=self._held_ids()
            )
            if len(obs) == 0:
                continue
            P0, P1, R = arm_capsules(self.model, side, sh_end, q7)
            if capsule_clearance(P0.reshape(-1, 3), P1.reshape(-1, 3), R, obs).min() >= 0.0:
                continue
            reaching = r is not None and side == motor.arm_side and motor.goal_in_world is not None
            if reaching:
                assert r is not None and motor.goal_in_world is not None
                aim, target = motor.goal_in_world, r.target_id
            else:
                aim, target = motor.palm_in_world(q7, side, st.frames2world) + LEAN_LIFT, -1
            res, _ = self._solve_clear(aim, F_end, side, "visual", self.params.corrector or "ccd", target)
            if res.q is None:
                continue
            remaining = 0.0 if traj is None else traj.t_end - t
            arm_side = motor.arm_side
            self._plan_arm(t, side, res.q, max(remaining, self.params.lean_duration), None, frames2world=F_end)
            motor.arm_side = arm_side  # re-planning the other arm does not make it the reaching one

    def _planning_frames(self) -> np.ndarray:
        """The body frames a reach is planned in: as now, or with the trunk where a stoop under
        way takes it."""
        st, motor = self.state, self.state.motor
        if not st.stooping or motor.spine is None:
            return st.frames2world
        q = st.q.copy()
        q[motor.spine_idx] = motor.spine.goal
        return forward_kinematics(self.model, q, st.root2world)

    def _stoop(self, g: np.ndarray, side: Side, t: float, res, status: str):
        """A grasp out of reach upright: the smallest trunk flexion of ``STOOP_DEG`` that brings it
        within reach (planned with the arm); returns (solution, status, frames, aim)."""
        st, motor = self.state, self.state.motor
        r = st.reach.request
        if status != "out_of_reach" or r is None or not r.grasps:
            return res, status, st.frames2world, g
        i = self.model.index("spine_flexion")
        for deg in STOOP_DEG:
            q = st.q.copy()
            q[i] = np.radians(deg)
            F = forward_kinematics(self.model, q, st.root2world)
            res2, g2 = self._solve_clear(g, F, side, "visual", self.params.corrector, r.target_id)
            s2 = motor.goal_status_of(res2, g2, F, side)
            if s2 == "reached":
                lateral = float(q[self.model.index("spine_lateral")])
                dist = float(np.linalg.norm(self.hand_point_in_world(side) - g))
                motor.lean(t, lateral, st.q, flexion=float(np.radians(deg)), duration=motor.fitts(dist))
                st.stooping = True
                return res2, s2, F, g2
        return res, status, st.frames2world, g

    def _mouth_in_world(self) -> np.ndarray:
        """The mouth: below and in front of the eyes, in the head's frame."""
        H = self.state.frames2world[self.model.segments["head"]]
        eye = self.state.eye2world[:3, 3]
        return eye - MOUTH_BELOW_EYES_M * H[:3, 2] + MOUTH_FORWARD_M * H[:3, 1]

    def _move_held(self, c: MoveHeld, t: float) -> None:
        """Plan arm ``c.side`` so that the held object's base (or rim, for the mouth) or the palm
        goes where ``c.goal`` says (see :class:`~eyehand.behaviour.commands.MoveHeld`)."""
        st, motor, p = self.state, self.state.motor, self.params
        side = c.side
        palm = self.hand_point_in_world(side)
        point_in_hand = None
        pts = st.held_points.get(side)
        if c.goal == "lift":
            target = palm + (0.0, 0.0, p.lift_m)
        elif c.goal == "hold":
            hp = st.hold_point.get(side)
            target = palm if hp is None else apply(st.root2world, hp)
        elif c.goal == "clear":  # up and back toward the shoulder, off the released object
            back = self.shoulder_in_world(side) - palm
            back[2] = 0.0
            n = float(np.linalg.norm(back))
            target = palm + (0.0, 0.0, 0.04) + (0.05 / n * back if n > 1e-9 else 0.0)
        else:
            if pts is None:  # nothing held (the policy checks by touch first)
                return
            if c.goal == "mouth":
                point_in_hand = pts[1]  # the rim
                fwd = self.state.frames2world[self.model.segments["head"]][:3, 1]
                target = self._mouth_in_world() + p.mouth_forward_m * fwd
            else:
                if c.place is None:
                    raise ValueError(f"MoveHeld {c.goal!r} needs a place")
                point_in_hand = pts[0]
                target = np.asarray(c.place, dtype=float) + (0.0, 0.0, p.carry_m if c.goal == "above" else 0.0)
        F = st.frames2world
        sh2w = shoulder2world(self.model, F, side)
        goal_palm = np.asarray(target, dtype=float)
        res = None
        for _ in range(1 if point_in_hand is None else 3):
            if point_in_hand is not None:  # the held point lands on the target: palm goal from the hand's pose
                if res is None:
                    hand2w = self.hand_frame_in_world(side)
                    palm_now = palm
                else:
                    hand2w = sh2w @ arm_forward_kinematics(motor.chain(side), res.q)[7]
                    palm_now = motor.palm_in_world(res.q, side, F)
                goal_palm = np.asarray(target, dtype=float) - (apply(hand2w, point_in_hand) - palm_now)
            res = motor.solve(goal_palm, F, side, "visual", p.corrector)
        assert res is not None
        dist = float(np.linalg.norm(palm - goal_palm))
        T = max(p.hold_duration, motor.fitts(dist, width=0.05))
        motor.goal_in_world, motor.goal_status = goal_palm, motor.goal_status_of(res, goal_palm, F, side)
        self._plan_arm(t, side, self._noisy(res.q, side, t), T)
        if c.goal == "lift":
            st.hold_point[side] = apply(invert(st.root2world), goal_palm)
        st.still = False

    def _note_gaze_onset(self) -> None:
        r = self.state.reach.request
        if r is not None and r.gaze_onset is None:
            r.gaze_onset = self.state.gaze.onset
            self._onset(OnsetKind.GAZE, r)

    def _note_hand_onset(self, t: float) -> None:
        r = self.state.reach.request
        if r is not None and r.hand_onset is None:
            r.hand_onset = float(t)
            self._onset(OnsetKind.HAND, r)

    def _onset(self, kind: OnsetKind, r: ReachRequest) -> None:
        t = {OnsetKind.GAZE: r.gaze_onset, OnsetKind.HEAD: r.head_onset, OnsetKind.HAND: r.hand_onset}[kind]
        assert t is not None  # set just before
        self.world.notify_event(self.name, OnsetEvent(float(t), kind, r.target_id), r.target)

    def _rest_hand_point(self, side: Side) -> np.ndarray:
        """Where the palm point is with the arm at rest and the rest of the body as now."""
        st = self.state
        return st.motor.palm_in_world(st.q_rest[st.motor.chain(side).joint_indices], side, st.frames2world)

    def _noisy(
        self, q7_goal: np.ndarray, side: Side, t: float, frames2world: np.ndarray | None = None, target: tuple = ()
    ) -> np.ndarray:
        """Signal-dependent motor noise (Harris & Wolpert 1998): each joint's command is off by a
        Gaussian whose SD grows in proportion to the joint's travel (``params.motor_noise`` rad
        per rad)."""
        k = self.params.motor_noise
        if k <= 0.0:
            return q7_goal
        q0, _, _ = self.state.motor.arm_state(t, side, self.state.q)
        noisy = signal_dependent(q7_goal, q0, k, self.motor_rng)
        if frames2world is None:
            return noisy
        # the error lies in the task-irrelevant directions where it can: a command that would put
        # the arm into a known obstacle (the table just under the grasp) has its error scaled down
        sh2w = shoulder2world(self.model, frames2world, side)
        obs = self.world.geometry.near(
            sh2w[:3, 3], self.name, known_ids=set(self.memory.known_ids()), exclude_ids=self._held_ids() + target
        )
        if len(obs) == 0:
            return noisy
        Q = q7_goal[None] + NOISE_SCALES[:, None] * (noisy - q7_goal)[None]
        P0, P1, R = arm_capsules(self.model, side, sh2w, Q)
        ok = np.flatnonzero(path_clearance(P0, P1, R, obs).min(axis=1) >= 0.0)
        return Q[int(ok[0])] if len(ok) else q7_goal

    def _perceived_grasp(self, object_id: int, side: Side, t: float, robust_to_cuts: bool = False):
        """Grasp point from a foveal inspection look, else from the believed box centre (None if
        neither), whether the target's silhouette was cut by something nearer, and whether the
        point is foveal. ``robust_to_cuts``: for a cut silhouette, the centre of the visible
        surface pushed back by the half-width, then moved toward the shoulder (the nearest-pixel
        rule would follow the cut edge, usually the approaching hand)."""
        sh = self.shoulder_in_world(side)
        P, occluded = self.inspect(object_id, t)
        if P is not None and occluded and robust_to_cuts and len(P) >= 3:
            eye = self.state.eye2world[:3, 3]
            return cut_silhouette_grasp_point(P, eye, self.state.motor.half_width, sh), True, True
        g: np.ndarray | None = perceived_grasp_point(P, sh) if P is not None else None
        if g is None:
            p = self.believed_in_world(object_id)
            if p is None:
                return None, True, False
            return remembered_grasp_point(p, self.state.motor.half_width, sh), True, False
        return g, occluded, True

    def _reach_visually(self, object_id: int, side: Side, t: float) -> None:
        st, motor = self.state, self.state.motor
        g, _, foveal = self._perceived_grasp(object_id, side, t)
        motor.goal_foveal = foveal
        if g is None:  # the policy starts a visual reach only for a believed target
            raise RuntimeError(f"agent {self.name!r}: visual reach for object {object_id} it does not believe in")
        aim = palm_aim(g, self.shoulder_in_world(side), self.grasp_standoff)
        F = self._planning_frames()
        res, aim = self._solve_clear(aim, F, side, "visual", self.params.corrector, object_id)
        status = motor.goal_status_of(res, aim, F, side)
        res, status, F, aim = self._stoop(aim, side, t, res, status)
        motor.goal_surface = g
        motor.goal_in_world, motor.goal_status = aim, status
        dist = float(np.linalg.norm(self.hand_point_in_world(side) - aim))
        self._plan_arm(
            t, side, self._noisy(res.q, side, t, F, (object_id,)), motor.fitts(dist), object_id, frames2world=F
        )
        self._note_hand_onset(t)
        self._start_grip(side, t)
        # the eyes go on to the grasp point: the same saccade's goal when it is near (no new latency)
        if not st.gaze.refine(g, np.radians(2.0 * self.params.fovea_deg)):
            self._gaze_point(g, t)
        else:
            st.gaze_point = np.asarray(g, dtype=float).copy()

    def _correct(self, object_id: int, side: Side, t: float) -> None:
        """The correction phase: aim again from the current body (the trunk may have moved under
        the shoulder) at a fresh estimate, unless the target's silhouette is cut by something
        nearer (usually the approaching hand), in which case the earlier estimate is kept."""
        motor = self.state.motor
        if motor.goal_status in ("out_of_reach", "blocked"):
            return
        g, occluded, foveal = self._perceived_grasp(object_id, side, t, robust_to_cuts=not motor.goal_foveal)
        if g is None or (occluded and motor.goal_foveal) or (motor.goal_foveal and not foveal):
            g = motor.goal_surface  # keep a foveal estimate over a cut or a peripheral one
        else:
            motor.goal_foveal = foveal
        assert g is not None  # the correction follows a visual reach, which set a surface goal
        aim = palm_aim(g, self.shoulder_in_world(side), self.grasp_standoff)
        F = self._planning_frames()
        res, aim = self._solve_clear(aim, F, side, "visual", self.params.corrector, object_id)
        assert motor.arm is not None  # the correction follows the visual reach's plan
        if np.max(np.abs(res.q - motor.arm.goal)) < 1e-4:
            return
        before = (motor.arms[side], motor.goal_surface, motor.goal_in_world, motor.goal_status)
        motor.goal_surface = g
        motor.goal_in_world, motor.goal_status = aim, motor.goal_status_of(res, aim, F, side)
        remaining = motor.arm.t0 + motor.arm.duration - t
        q7 = self._noisy(res.q, side, t, F, (object_id,))
        status = self._plan_arm(t, side, q7, max(remaining, self.params.correction_duration), object_id, frames2world=F)
        if status in ("goal_in_collision", "no_path"):  # no clear path to the new aim: keep the running plan
            motor.arms[side], motor.goal_surface, motor.goal_in_world, motor.goal_status = before

    def _reach_from_memory(self, object_id: int, side: Side, t: float) -> None:
        st, motor = self.state, self.state.motor
        p_aim = self.believed_in_world(object_id)
        sense_of = getattr(self.memory, "sense_of", None)
        heard = sense_of is not None and sense_of(object_id) == "heard"
        if self.params.sample_memory and not heard:  # a heard place: toward it (its spread is the ear's)
            s = self.memory.sample_position(object_id, self.rng, t)
            if s is not None:
                p_aim = apply(st.eye2world, np.asarray(s, dtype=float))
        sh = self.shoulder_in_world(side)
        g = remembered_grasp_point(p_aim, motor.half_width, sh)
        aim = palm_aim(g, sh, self.grasp_standoff)
        res, aim = self._solve_clear(aim, st.frames2world, side, "memory", None, object_id)
        motor.goal_surface = g
        motor.goal_in_world, motor.goal_status = aim, motor.goal_status_of(res, aim, st.frames2world, side)
        dist = float(np.linalg.norm(self.hand_point_in_world(side) - aim))
        self._plan_arm(
            t, side, self._noisy(res.q, side, t, st.frames2world, (object_id,)), motor.fitts(dist), object_id
        )
        self._note_hand_onset(t)
        self._start_grip(side, t)

    def _feel_at(self, c: FeelAt, t: float) -> None:
        """One movement of the haptic search (docs/touch.md): the palm to the search point, level,
        at the object's remembered height but with the hand above the support's top (as seen
        before the dark); guided by the body sense (the visual model's accuracy, no corrective
        look). The path is planned around what the agent knows except the target: the hand is
        meant to bump into it, and the contact guard stops it there."""
        st, motor = self.state, self.state.motor
        oid, side = c.target_id, c.side
        believed = self.believed_in_world(oid)
        z_obj = float(c.centre[2] if believed is None else believed[2])
        support = self.world.support_height((c.centre[0], c.centre[1], z_obj), exclude=oid)
        p = palm_point(c.centre, c.offset, z_obj, support, self.hand_radius_m, self.params.haptic_clearance_m)
        F = st.frames2world
        res, aim = self._solve_clear(p, F, side, "visual", self.params.corrector, oid)
        if res.q is None:
            return  # out of reach: the policy goes on to the next point
        motor.goal_surface = None
        motor.goal_in_world, motor.goal_status = aim, motor.goal_status_of(res, aim, F, side)
        dist = float(np.linalg.norm(self.hand_point_in_world(side) - aim))
        self._plan_arm(t, side, res.q, motor.fitts(dist), frames2world=F, exclude_ids=(oid,))
        self._note_hand_onset(t)

    def _gaze_point(self, p_in_world: np.ndarray, t: float) -> None:
        """Start a gaze shift to a world point (human timing: see eyehand.behaviour.gaze)."""
        st = self.state
        st.gaze_point = np.asarray(p_in_world, dtype=float).copy()
        st.gaze.look_at_point(st.gaze_point, t)
        st.gaze_settled_at = None
        st.still = False

    def _gaze_direction(self, azimuth: float, elevation: float, t: float) -> None:
        """Start a gaze shift to a direction of the chest frame (rad)."""
        st = self.state
        st.gaze_point = None
        st.gaze.look_direction(azimuth, elevation, t, frame="chest")
        st.gaze_settled_at = None
        st.still = False

    def record_event(self, ev) -> None:
        """Keep a memory event (the summary's list keeps non-body objects) and tell the listeners."""
        w = self.world
        obj = w.object_by_id(ev.object_id)  # a removed object too: it keeps its name
        name = None if obj is None else obj.name
        if obj is None or obj.owner is None:
            # the agent's event list (summary.json) keeps objects; body segments (hundreds in a
            # crowd) go to the listeners (telemetry) only
            kind = ev.kind  # an EventKind is the str of its value (read so: its ``value`` property costs more)
            value = str.__str__(kind) if type(kind) is EventKind else getattr(kind, "value", kind)
            self.events.append((float(ev.time), str(value), name))
        if w.hears_events:
            w.notify_event(self.name, ev, name)

    def _aim_gaze_at_look_target(self, t: float, only_if_seen: bool = False) -> None:
        st = self.state
        assert st.look_target is not None
        kind, value = st.look_target
        if kind == "direction":
            self._gaze_direction(value[0], value[1], t)
            return
        if kind == "point":
            self._gaze_point(value, t)
            return
        if kind == "agent":
            other = self.world.agents[value]
            # the head if it is believed somewhere, else any believed segment of that body
            oid = other.head_id
            if self.memory.believed(oid) is None:
                known = [i for i in other.body_ids if self.memory.believed(int(i)) is not None]
                oid = int(known[0]) if known else oid
        else:
            oid = value
        if only_if_seen and self.seen_now(oid) is None:
            return
        p = self.believed_in_world(oid)
        if p is not None:
            if (
                only_if_seen
                and st.gaze_point is not None
                and np.linalg.norm(p - st.gaze_point) < GAZE_POINT_TOLERANCE_M
            ):
                return
            self._gaze_point(p, t)

    def _walk_step(self, t: float, q: np.ndarray) -> None:
        st = self.state
        if st.walk is None:
            return
        pose = walk_pose(st.walk, t)
        st.root2world = place(self.model, pose.p_root_in_world, pose.heading, "standing")
        m = self.model
        q[m.index("hip_flexion_r")] = pose.hip_flexion_r
        q[m.index("hip_flexion_l")] = pose.hip_flexion_l
        q[m.index("knee_flexion_r")] = pose.knee_flexion_r
        q[m.index("knee_flexion_l")] = pose.knee_flexion_l
        self._footstep(t, pose)
        if pose.done:
            st.walk = None
            st.next_footstep_at = None

    def _footstep(self, t: float, pose) -> None:
        """A walking agent's footsteps are sounds (one per step, at the feet, ``FOOTSTEP_DB``)."""
        st, plan = self.state, self.state.walk
        assert plan is not None
        if pose.done or t < plan.t_walk_start or t > plan.t_walk_end:
            return
        if st.next_footstep_at is None:
            st.next_footstep_at = plan.t_walk_start
        if t + 1e-9 >= st.next_footstep_at:
            p = pose.p_root_in_world
            self.world.emit_sound(
                FOOTSTEP_DB, FOOTSTEP_S, source=self.name, position=(float(p[0]), float(p[1]), 0.0), kind="footstep"
            )
            st.next_footstep_at += 0.5 / cadence(plan.peak_speed)  # two steps a stride

    # ------------------------------------------------------------------ touch (docs/touch.md)
    def touch(self, t: float, object_id: int, segment: str, how: str) -> TouchEvent | None:
        """A hand segment touched ``object_id`` at ``t``: sensed. An object small enough to be
        felt whole is felt at its place (within ``TOUCH_SIGMA_M``) and memory takes it in as a
        touch (identity and place, small uncertainty); a larger one (a table) is only known to be
        there. Tells the listeners (a :class:`TouchEvent`). Body segments are not touch targets."""
        w = self.world
        if object_id not in w.scene:
            return None
        obj = w.scene.get(object_id)
        if obj.owner is not None:
            return None
        side: Side = "right" if segment.endswith("_r") else "left"
        felt = None
        if float(obj.mesh.radius) <= FEEL_WHOLE_M:
            T = w.scene.pose(object_id)
            p = T[:3, :3] @ np.asarray(obj.mesh.center) + T[:3, 3] + TOUCH_SIGMA_M * self.touch_rng.standard_normal(3)
            felt = (float(p[0]), float(p[1]), float(p[2]))
            observe_touched = getattr(self.memory, "observe_touched", None)
            if observe_touched is not None:
                E = self.state.eye2world
                p_view = E[:3, :3].T @ (p - E[:3, 3])
                events = observe_touched(object_id, p_view, t, TOUCH_SIGMA_M, eye2world=E) or ()
                self._record_unless_delivered(events)
        ev = TouchEvent(float(t), TouchKind.TOUCH, int(object_id), segment, felt, how)
        if len(self.touches) < MAX_TOUCHES:
            self.touches.append(ev)
        self._last_hand_touch = (float(t), int(object_id), side)
        w.notify_event(self.name, ev, obj.name)
        return ev

    # ------------------------------------------------------------------ hearing
    def hear(self, obs: AuditoryObservation, head2world_R: np.ndarray, p_ears_in_world: np.ndarray) -> None:
        """One heard sound (from the world's sound field): keep it, tell the listeners, and turn
        toward it if it captures attention (:func:`eyehand.behaviour.orienting.orient`)."""
        st = self.state
        p_heard = head2world_R @ obs.p_in_head + p_ears_in_world
        if len(self.heard) < MAX_HEARD:
            self.heard.append((obs, p_heard))
        self.world.notify_event(self.name, HeardEvent(obs.time, HeardKind.HEARD, obs.source_id), obs.source or None)
        speaker = obs.source if obs.source in self.world.agents else None
        believed = self.believed_in_world(obs.source_id) if obs.source_id > 0 else None
        o = orient(
            obs, p_heard, believed_in_world=believed, reaching=not st.reach.idle, speaker=speaker, params=self.hearing
        )
        if o is not None:
            st.orient_pending = o
        self._remember_heard(obs, head2world_R, p_heard)

    def _remember_heard(self, obs: AuditoryObservation, head2world_R: np.ndarray, p_heard: np.ndarray) -> None:
        """A heard object enters memory at the heard place, with the localisation's uncertainty
        (docs/hearing.md#hearing-in-memory). A speaker's voice is heard at its head: it updates the
        speaker's body (one item in memory). Footsteps (they sound at the feet, not at the head the
        source names) and sounds of no source do not enter memory."""
        observe_heard = getattr(self.memory, "observe_heard", None)
        if observe_heard is None or obs.source_id <= 0:
            return
        if obs.source in self.world.agents and obs.kind != "speech":
            return
        if obs.source_id not in self.world.scene:
            return
        E = self.state.eye2world
        Rv = E[:3, :3]
        p_view = Rv.T @ (p_heard - E[:3, 3])
        R = Rv.T @ head2world_R
        C = R @ heard_covariance(obs, self.hearing) @ R.T
        events = observe_heard(obs.source_id, p_view, 0.5 * (C + C.T), obs.time, eye2world=E) or ()
        self._record_unless_delivered(events)

    def _record_unless_delivered(self, events) -> None:
        sink = getattr(getattr(self.memory, "events", None), "sink", None)
        if not getattr(sink, "delivers_to_agent", False):  # a memory the world did not make
            for ev in events:
                self.record_event(ev)

    def _orienting(self, t: float) -> None:
        st = self.state
        if st.capture_until is None and st.orient_pending is None:
            return  # nothing heard to turn to, no capture to end (every agent, every tick)
        if st.capture_until is not None and t >= st.capture_until - 1e-9 and st.reach.idle:
            if st.attention_before_capture is not None:
                self.attention = st.attention_before_capture
            st.capture_until = st.attention_before_capture = None
        o = st.orient_pending
        if o is None or not st.reach.idle:
            st.orient_pending = None if not st.reach.idle else o
            return
        latency = st.gaze.params.latency
        if t < o.gaze_onset - latency - 1e-9:
            return  # the auditory latency is longer than the visual: ask for the saccade later
        st.orient_pending = None
        if o.speaker is not None:
            st.look_target = ("agent", o.speaker)  # keep looking at the speaker once seen
        self._gaze_point(np.asarray(o.p_in_world), t)
        if o.capture:
            if st.capture_until is None:
                st.attention_before_capture = self.attention
            if self.attention == "passive":
                self.attention = "active"
            st.capture_until = t + CAPTURE_HOLD_S

    def summary(self) -> dict:
        out = {
            "requests": [r.as_dict() for r in self.requests],
            "memory_events": [[round(t, 6), k, n] for t, k, n in self.events],
            "renderings": int(self.state.n_renderings),
        }
        if self.arm_plans:  # arm movements planned around obstacles: (time, side, the planner's status)
            out["arm_plans"] = [[round(t, 6), side, status] for t, side, status in self.arm_plans]
        if self.contacts:  # where an arm stopped against something
            out["contacts"] = [
                {
                    "time": round(e.time, 6),
                    "segment": e.segment,
                    "object": self.world.name_of(e.object_id),
                    "depth_m": round(e.depth_m, 5),
                    "expected": e.expected,
                }
                for e in self.contacts
            ]
        if self.touches:  # what the hands touched (docs/touch.md)
            out["touches"] = [
                {
                    "time": round(e.time, 6),
                    "object": self.world.name_of(e.object_id),
                    "segment": e.segment,
                    "how": e.how,
                    "felt_at": None if e.felt_at is None else [round(v, 4) for v in e.felt_at],
                }
                for e in self.touches
            ]
        if self.heard:  # only agents that heard something carry the key
            out["heard"] = [
                {
                    "time": round(o.time, 6),
                    "source": o.source or None,
                    "kind": o.kind,
                    "level_db": round(o.level_db, 2),
                    "heard_at": [round(float(v), 4) for v in p],
                }
                for o, p in self.heard
            ]
        return out
