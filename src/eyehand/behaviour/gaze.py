"""Gaze controller over eyes, neck and chest (spine_yaw), with human timing (docs/motion.md).

A request starts a gaze shift after a saccade latency. The eyes make a saccade of duration
``2.2 ms/deg * A + 21 ms``; the head starts later (139 ms at 10 deg, 50 ms at 40 deg) on a
minimum-jerk profile of 0.3-0.6 s and ends carrying about 69% of the azimuth (52% of the elevation
above the horizontal, 8% below; little or none for shifts under about 20 deg); spine_yaw takes what
the neck cannot. From the moment the saccade lands the eyes counter-rotate (vestibulo-ocular
reflex) so the line of sight stays on the target while the head finishes, and afterwards while the
body moves. Sources: docs/model.md#human-data, "Saccades" and "Eye and head".

Cost per tick: no full forward kinematics. The controller composes only the six joints from the
pelvis to the head (spine and neck) from precomputed Rodrigues factors, then two ``atan2`` give the
eye angles; see :meth:`GazeController.update`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum
from typing import TYPE_CHECKING

import numpy as np

from ..motion.profiles import minimum_jerk_progress
from ..motion.trajectory import Trajectory
from ..transforms import cartesian_from_spherical, rot_axis_cos_sin
from ..types import GazeFrame
from ..validate import (
    TINY,
    check_choice,
    check_finite_array,
    check_nonnegative,
    check_point,
    check_rigid_transform,
)

if TYPE_CHECKING:  # keep this module free of the body's numba import
    from ..body.model import BodyModel

_DEG = math.pi / 180.0


# --- parameters and pure timing functions ----------------------------------------------------------
@dataclass(frozen=True)
class GazeParams:
    """Timing and head-share parameters (radians, seconds; the data's degrees noted).

    Attributes
    ----------
    latency : float
        Saccade latency from request to eye onset, s (docs/model.md#human-data: 100-300 ms, typically 180-200).
    saccade_slope, saccade_intercept : float
        Saccade duration ``slope * A + intercept``: 2.2 ms/deg (stored per rad) and 21 ms.
    head_delay_amplitudes, head_delays : tuple of two floats
        Head onset after eye onset, interpolated linearly in the gaze amplitude and held constant
        outside: 139 ms at 10 deg, 50 ms at 40 deg.
    head_share_azimuth, head_share_up, head_share_down : float
        Final head share of the target azimuth (0.69) and elevation above (0.52) / below (0.08)
        the horizontal of the trunk.
    head_free, head_full : float
        Gaze amplitudes (rad) below which the head does not move (10 deg) and from which it takes
        its full share (30 deg); linear in between (*design default*, "little or no head movement
        under about 20 deg").
    head_duration_base, head_duration_slope, head_duration_min, head_duration_max : float
        Head movement time ``base + slope * head amplitude`` clipped to [min, max]: 0.2 s +
        3 ms/deg within 0.3-0.6 s (*design default*; gives ~13% of the head movement done when the
        eye lands on a 50 deg target).
    eye_margin : float
        The planned final eye-in-head angle keeps this far (rad, 5 deg) inside the eye limits; the
        head (then spine_yaw) takes the rest. Transient eye angles may reach the limits.
    """

    latency: float = 0.200
    saccade_slope: float = 0.0022 / _DEG
    saccade_intercept: float = 0.021
    head_delay_amplitudes: tuple[float, float] = (10.0 * _DEG, 40.0 * _DEG)
    head_delays: tuple[float, float] = (0.139, 0.050)
    head_share_azimuth: float = 0.69
    head_share_up: float = 0.52
    head_share_down: float = 0.08
    head_free: float = 10.0 * _DEG
    head_full: float = 30.0 * _DEG
    head_duration_base: float = 0.20
    head_duration_slope: float = 0.003 / _DEG
    head_duration_min: float = 0.30
    head_duration_max: float = 0.60
    eye_margin: float = 5.0 * _DEG

    def __post_init__(self):
        for name in (
            "latency",
            "saccade_slope",
            "saccade_intercept",
            "head_share_azimuth",
            "head_share_up",
            "head_share_down",
            "head_free",
            "head_duration_base",
            "head_duration_slope",
            "eye_margin",
        ):
            check_nonnegative(name, getattr(self, name))
        for name in ("head_share_azimuth", "head_share_up", "head_share_down"):
            if getattr(self, name) > 1.0:
                raise ValueError(f"{name} must be in [0, 1], got {getattr(self, name)!r}")
        if not self.head_full > self.head_free:
            raise ValueError(f"head_full must exceed head_free ({self.head_free!r}), got {self.head_full!r}")
        if not 0.0 < self.head_duration_min <= self.head_duration_max:
            raise ValueError(
                f"need 0 < head_duration_min <= head_duration_max, got {self.head_duration_min!r}, "
                f"{self.head_duration_max!r}"
            )
        a0, a1 = self.head_delay_amplitudes
        if not a1 > a0 or min(self.head_delays) < 0.0:
            raise ValueError(
                f"head delay table must be increasing in amplitude and non-negative: "
                f"{self.head_delay_amplitudes!r}, {self.head_delays!r}"
            )


DEFAULT_PARAMS = GazeParams()


def saccade_duration(amplitude, params: GazeParams = DEFAULT_PARAMS) -> float:
    """Saccade duration, s, for a gaze amplitude in rad (2.2 ms/deg * A + 21 ms)."""
    return params.saccade_intercept + params.saccade_slope * check_nonnegative("amplitude", amplitude)


def head_delay(amplitude, params: GazeParams = DEFAULT_PARAMS) -> float:
    """Head onset after eye onset, s, for a gaze amplitude in rad (139 ms at 10 deg, 50 ms at 40)."""
    return float(np.interp(check_nonnegative("amplitude", amplitude), params.head_delay_amplitudes, params.head_delays))


def head_duration(head_amplitude, params: GazeParams = DEFAULT_PARAMS) -> float:
    """Head movement time, s, for the head's own amplitude in rad."""
    T = params.head_duration_base + params.head_duration_slope * check_nonnegative("head_amplitude", head_amplitude)
    return float(min(max(T, params.head_duration_min), params.head_duration_max))


def head_involvement(amplitude, params: GazeParams = DEFAULT_PARAMS) -> float:
    """0 .. 1: how much of its share the head takes for a gaze shift of ``amplitude`` rad."""
    a = check_nonnegative("amplitude", amplitude)
    return float(min(max((a - params.head_free) / (params.head_full - params.head_free), 0.0), 1.0))


@dataclass(frozen=True)
class GazeLimits:
    """Joint limits the allocation respects (rad), read from the body model."""

    spine_yaw: tuple[float, float]
    neck_yaw: tuple[float, float]
    neck_pitch: tuple[float, float]
    eye_yaw: tuple[float, float]
    eye_pitch: tuple[float, float]


def allocate_gaze(
    target_azimuth: float,
    target_elevation: float,
    amplitude: float,
    head_azimuth0: float,
    head_elevation0: float,
    limits: GazeLimits,
    params: GazeParams = DEFAULT_PARAMS,
) -> np.ndarray:
    """Final (spine_yaw, neck_yaw, neck_pitch) of a gaze shift, rad.

    All angles are in the trunk frame (the frame spine_yaw turns in): ``target_*`` is the target
    direction seen from the eye, ``head_*0`` the head's current azimuth (spine_yaw + neck_yaw) and
    elevation (neck_pitch), ``amplitude`` the gaze shift. The head moves toward its preferred
    direction (a share of the target's azimuth and elevation) in proportion to
    :func:`head_involvement`; then it turns further if the eyes would end beyond their limits less
    ``eye_margin``; the part of the head azimuth beyond the neck's range goes to spine_yaw.
    Everything is clamped to the limits (a target behind the body is approached as far as they allow).
    """
    w = head_involvement(amplitude, params)
    share_el = params.head_share_up if target_elevation >= 0.0 else params.head_share_down
    h_az = head_azimuth0 + w * (params.head_share_azimuth * target_azimuth - head_azimuth0)
    h_el = head_elevation0 + w * (share_el * target_elevation - head_elevation0)
    m = params.eye_margin
    e_lo, e_hi = limits.eye_yaw[0] + m, limits.eye_yaw[1] - m
    h_az = target_azimuth - min(max(target_azimuth - h_az, e_lo), e_hi)
    p_lo, p_hi = limits.eye_pitch[0] + m, limits.eye_pitch[1] - m
    h_el = target_elevation - min(max(target_elevation - h_el, p_lo), p_hi)
    n_lo, n_hi = limits.neck_yaw
    s_lo, s_hi = limits.spine_yaw
    h_az = min(max(h_az, n_lo + s_lo), n_hi + s_hi)
    spine = max(h_az - n_hi, 0.0) + min(h_az - n_lo, 0.0)  # only the excess beyond the neck's range
    spine = min(max(spine, s_lo), s_hi)
    neck = min(max(h_az - spine, n_lo), n_hi)
    pitch = min(max(h_el, limits.neck_pitch[0]), limits.neck_pitch[1])
    return np.array([spine, neck, pitch])


# --- targets ---------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class GazeTarget:
    """Where to look: a world point, or a direction in the world or chest frame.

    Build it with :func:`look_at_point` or :func:`look_direction`. A chest-frame direction is
    turned into a world direction once, at the saccade onset (the chest then turns with the gaze).
    """

    kind: str  # "point" | "direction"
    vector: np.ndarray  # (3,) point in world (m) or unit direction
    frame: str = "world"  # "world" | "chest" (directions only)


def look_at_point(p_in_world) -> GazeTarget:
    """Target a world point (m), e.g. a perceived or remembered object position, another agent's face."""
    p = check_point("p_in_world", p_in_world).copy()
    p.setflags(write=False)
    return GazeTarget("point", p, "world")


def look_direction(azimuth, elevation, frame: GazeFrame = "chest") -> GazeTarget:
    """Target a direction (rad, conventions.md spherical): in the ``"chest"`` frame, or in the
    ``"world"`` frame (azimuth from world +y toward world +x, elevation from the horizontal)."""
    az = float(check_finite_array("azimuth", azimuth, ()))
    el = float(check_finite_array("elevation", elevation, ()))
    if abs(el) > 0.5 * math.pi:
        raise ValueError(f"elevation must be within [-pi/2, pi/2] rad, got {elevation!r}")
    check_choice("frame", frame, ("chest", "world"))
    d = cartesian_from_spherical((1.0, az, el))
    d.setflags(write=False)
    return GazeTarget("direction", d, frame)


class GazePhase(Enum):
    IDLE = "idle"  # no target yet; q passes through unchanged
    LATENT = "latent"  # a request waits for its saccade onset; the previous shift goes on
    SACCADE = "saccade"
    HEAD = "head"  # eyes on target (VOR), head still moving
    FIXATING = "fixating"  # all done, eyes hold the target (VOR)


@dataclass(frozen=True)
class GazePlan:
    """Timeline of one gaze shift (s, rad).

    ``head_start`` and ``head_goal`` are (spine_yaw, neck_yaw, neck_pitch) at ``t_head_start`` and
    at the end; ``head_duration`` is 0 when the head does not move (``t_head_start = t_onset``).
    """

    t_request: float
    t_onset: float
    amplitude: float
    saccade_duration: float
    t_head_start: float
    head_duration: float
    head_start: np.ndarray
    head_goal: np.ndarray

    @property
    def t_saccade_end(self) -> float:
        return self.t_onset + self.saccade_duration

    @property
    def t_head_end(self) -> float:
        return self.t_head_start + self.head_duration

    @property
    def t_end(self) -> float:
        return max(self.t_saccade_end, self.t_head_end)


def gaze_phase(t: float, plan: GazePlan | None, pending: bool) -> GazePhase:
    """The phase at time ``t`` of the active plan (pure transition function)."""
    if plan is None:
        return GazePhase.LATENT if pending else GazePhase.IDLE
    if pending and t >= plan.t_end:
        return GazePhase.LATENT
    if t < plan.t_saccade_end:
        return GazePhase.SACCADE
    if t < plan.t_head_end:
        return GazePhase.HEAD
    return GazePhase.LATENT if pending else GazePhase.FIXATING


# --- the controller --------------------------------------------------------------------------------
class _Active:
    """Internal state of the shift in progress."""

    __slots__ = ("plan", "kind", "vector", "d0_in_world", "daz", "head_before", "head")

    def __init__(self, plan, kind, vector, d0_in_world, daz, head_before, head):
        self.plan = plan
        self.kind = kind
        self.vector = vector
        self.d0_in_world = d0_in_world
        self.daz = daz
        self.head_before = head_before
        self.head = head


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def _angle(u, v) -> float:
    """Angle between unit vectors, accurate near 0 and pi (acos is not)."""
    c = u @ v
    x = np.array((u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]))
    return math.atan2(math.sqrt(x @ x), c)


def _az_el(d) -> tuple[float, float]:
    return math.atan2(d[0], d[1]), math.atan2(d[2], math.hypot(d[0], d[1]))


def _dir(az: float, el: float) -> np.ndarray:
    c = math.cos(el)
    return np.array([c * math.sin(az), c * math.cos(az), math.sin(el)])


_HEAD_POSE = None


def _head_pose_kernel():
    """The jitted chain walk (:mod:`eyehand.behaviour.gaze_kernel`), imported on first use so that
    importing the behaviour package does not import numba."""
    global _HEAD_POSE
    if _HEAD_POSE is None:
        from .gaze_kernel import head_pose_kernel

        _HEAD_POSE = head_pose_kernel
    return _HEAD_POSE


class GazeController:
    """Thin state machine that turns eyes, neck and spine_yaw toward a target with human timing.

    Parameters
    ----------
    model : BodyModel
        Provides the joint indices, limits and the spine/neck/eye offsets.
    params : GazeParams
        Timing and head-share parameters.

    Notes
    -----
    The controller owns ``spine_yaw``, ``neck_yaw``, ``neck_pitch`` and the four eye joints: from
    its first shift on, :meth:`update` writes them and ignores their values in ``q``. It reads the
    other joints on the way to the head (spine_flexion, spine_lateral, neck_roll) from ``q`` on
    every tick, so a leaning or rolling body keeps the gaze right. Both eyes get the same yaw and
    pitch (no vergence), aimed so that the cyclopean line of sight (``eye2world``) passes through
    the target.
    """

    def __init__(self, model: BodyModel, params: GazeParams = DEFAULT_PARAMS):
        if not isinstance(params, GazeParams):
            raise ValueError(f"params must be a GazeParams, got {params!r}")
        self.model = model
        self.params = params
        idx = model.index
        self._i_spine_yaw = idx("spine_yaw")
        self._i_neck_yaw = idx("neck_yaw")
        self._i_neck_pitch = idx("neck_pitch")
        self._i_head = np.array([self._i_spine_yaw, self._i_neck_yaw, self._i_neck_pitch])
        self._i_eye_yaw = (idx("eye_yaw_r"), idx("eye_yaw_l"))
        self._i_eye_pitch = (idx("eye_pitch_r"), idx("eye_pitch_l"))
        self._head_lo = model.lower[self._i_head].copy()
        self._head_hi = model.upper[self._i_head].copy()
        lo = lambda ii: max(model.lower[i] for i in ii)  # noqa: E731
        hi = lambda ii: min(model.upper[i] for i in ii)  # noqa: E731
        self._eye_yaw_lim = (lo(self._i_eye_yaw), hi(self._i_eye_yaw))
        self._eye_pitch_lim = (lo(self._i_eye_pitch), hi(self._i_eye_pitch))
        self.limits = GazeLimits(
            spine_yaw=model.limits("spine_yaw"),
            neck_yaw=model.limits("neck_yaw"),
            neck_pitch=model.limits("neck_pitch"),
            eye_yaw=self._eye_yaw_lim,
            eye_pitch=self._eye_pitch_lim,
        )
        # The chain pelvis -> head: joint indices, origins, Rodrigues factors K and K @ K.
        head_frame = model.segments["head"]
        chain = []
        f = head_frame
        while f != 0:
            chain.append(f - 1)
            f = int(model.joint_parent[f - 1])
        chain.reverse()
        if self._i_spine_yaw not in chain or self._i_neck_yaw not in chain:
            raise ValueError("the body model's head chain must contain spine_yaw and neck_yaw")
        self._trunk_pos = chain.index(self._i_spine_yaw)  # the trunk is the parent frame of spine_yaw
        self._chain_arr = np.array(chain, dtype=np.int64)
        self._origins_arr = np.ascontiguousarray(model.joint_origin[chain], dtype=np.float64)
        self._axes_arr = np.ascontiguousarray(model.joint_axis[chain], dtype=np.float64)
        self._axis_spine_yaw = model.joint_axis[self._i_spine_yaw].copy()
        eye_r, eye_l = self._i_eye_yaw
        for j in (eye_r, eye_l):
            if model.joint_parent[j] != head_frame:
                raise ValueError("the eye joints must hang directly from the head frame")
        self._p_eye_in_head = 0.5 * (model.joint_origin[eye_r] + model.joint_origin[eye_l])
        # state
        self._pending: tuple[GazeTarget, float] | None = None
        self._active: _Active | None = None
        self._t_last: float | None = None
        self._root2world = np.eye(4)
        self._gaze_dir = np.array([0.0, 1.0, 0.0])
        self._gaze_origin = np.zeros(3)
        self._gaze_error: float | None = None

    # --- requests --------------------------------------------------------------------------------
    def request(self, target, t_now: float) -> None:
        """Ask for a gaze shift to ``target`` (a :class:`GazeTarget` or a world point (3,), m).

        The saccade starts ``params.latency`` after ``t_now``; a later request before that onset
        replaces this one. The shift in progress goes on until the new onset.
        """
        t_now = float(check_finite_array("t_now", t_now, ()))
        if not isinstance(target, GazeTarget):
            target = look_at_point(target)
        self._pending = (target, t_now)

    def look_at_point(self, p_in_world, t_now: float) -> None:
        """``request(look_at_point(p_in_world), t_now)``."""
        self.request(look_at_point(p_in_world), t_now)

    def look_direction(self, azimuth, elevation, t_now: float, frame: GazeFrame = "chest") -> None:
        """``request(look_direction(azimuth, elevation, frame), t_now)``."""
        self.request(look_direction(azimuth, elevation, frame), t_now)

    def refine(self, p_in_world, max_angle: float) -> bool:
        """Move the target of the shift already asked for (pending or under way) to a nearby world
        point, without a new saccade latency: the eyes land on (or hold) the refined point.

        People do not restart a saccade's latency to land on a better estimate of the same
        object; the oculomotor system updates the goal. Returns False (and changes nothing) when
        there is no point target, or the new point is more than ``max_angle`` rad away from it as
        seen from the eye: then the caller asks for a new shift.
        """
        p = check_finite_array("p_in_world", p_in_world, (3,)).copy()
        c_eye = self._gaze_origin
        if self._pending is not None:
            target, t_req = self._pending
            if target.kind != "point" or _angle(target.vector - c_eye, p - c_eye) > max_angle:
                return False
            self._pending = (look_at_point(p), t_req)
            return True
        act = self._active
        if act is None or act.kind != "point" or _angle(act.vector - c_eye, p - c_eye) > max_angle:
            return False
        act.vector = p
        return True

    @property
    def onset(self) -> float | None:
        """Saccade onset of the shift pending or last started, s (None before any request)."""
        if self._pending is not None:
            return self._pending[1] + self.params.latency
        return None if self._active is None else self._active.plan.t_onset

    @property
    def in_saccade(self) -> bool:
        """Are the eyes in flight (between saccade onset and landing) at the last update?"""
        return self.phase == GazePhase.SACCADE

    # --- state -----------------------------------------------------------------------------------
    @property
    def plan(self) -> GazePlan | None:
        """Timeline of the current (or last) shift; None before the first onset."""
        return None if self._active is None else self._active.plan

    @property
    def phase(self) -> GazePhase:
        t = -math.inf if self._t_last is None else self._t_last
        return gaze_phase(t, self.plan, self._pending is not None)

    @property
    def settled(self) -> bool:
        """No request waiting and the last shift complete at the last update (``phase`` IDLE or
        FIXATING, worked out without the enum: asked for every agent every tick)."""
        if self._pending is not None:
            return False  # LATENT, SACCADE or HEAD
        act = self._active
        if act is None:
            return True  # IDLE
        return self._t_last is not None and self._t_last >= act.plan.t_end  # FIXATING

    @property
    def gaze_direction(self) -> np.ndarray:
        """Cyclopean line of sight after the last update, world frame, unit (3,)."""
        return self._gaze_dir.copy()

    @property
    def gaze_origin(self) -> np.ndarray:
        """Cyclopean eye position after the last update, world frame, m (3,)."""
        return self._gaze_origin.copy()

    @property
    def gaze_error(self) -> float | None:
        """Angle between the line of sight and the target direction after the last update, rad
        (None without a target)."""
        return self._gaze_error

    # --- geometry --------------------------------------------------------------------------------
    def _head_pose(self, q, head, root2world):
        """Trunk and head rotations and the cyclopean eye position in the world.

        ``head`` is (spine_yaw, neck_yaw, neck_pitch); the other chain joints come from ``q``.
        One jitted walk of the chain (:mod:`eyehand.behaviour.gaze_kernel`): it runs every tick.
        """
        R_trunk, R_head, p = np.empty(9), np.empty(9), np.empty(3)
        _head_pose_kernel()(
            root2world, q, head, self._chain_arr, self._origins_arr, self._axes_arr, self._trunk_pos,
            self._i_spine_yaw, self._i_neck_yaw, self._i_neck_pitch, R_trunk, R_head, p,
        )  # fmt: skip
        R_head = R_head.reshape(3, 3)
        return R_trunk.reshape(3, 3), R_head, R_head @ self._p_eye_in_head + p

    def _eyes_for(self, g_in_world, R_head):
        """Eye yaw and pitch (clamped) that point the line of sight along ``g_in_world``."""
        g = R_head.T @ g_in_world
        yaw, pitch = _az_el(g)
        yaw = min(max(yaw, self._eye_yaw_lim[0]), self._eye_yaw_lim[1])
        pitch = min(max(pitch, self._eye_pitch_lim[0]), self._eye_pitch_lim[1])
        return yaw, pitch

    def _target_dir(self, kind, vector, c_eye, fallback):
        if kind == "direction":
            return vector
        d = vector - c_eye
        n = math.sqrt(d @ d)
        return fallback if n < TINY else d / n  # target inside the eye: hold the line of sight

    def _evaluate(self, act: _Active, t: float, q, root2world):
        """Head angles, eye angles, line of sight and target direction of ``act`` at time ``t``."""
        traj = act.head if t >= act.plan.t_head_start else act.head_before
        head = np.clip(traj.position_at(t), self._head_lo, self._head_hi)
        R_trunk, R_head, c_eye = self._head_pose(q, head, root2world)
        d_t = self._target_dir(act.kind, act.vector, c_eye, act.d0_in_world)
        plan = act.plan
        if t < plan.t_saccade_end:
            # saccade: trunk azimuth/elevation interpolated on the minimum-jerk profile
            s = float(minimum_jerk_progress((t - plan.t_onset) / plan.saccade_duration)[0])
            az0, el0 = _az_el(R_trunk.T @ act.d0_in_world)
            az1, el1 = _az_el(R_trunk.T @ d_t)
            daz = act.daz + _wrap((az1 - az0) - act.daz)  # keep the planned turning sense
            g = R_trunk @ _dir(az0 + s * daz, el0 + s * (el1 - el0))
        else:
            g = d_t  # vestibulo-ocular reflex: the line of sight stays on the target
        yaw, pitch = self._eyes_for(g, R_head)
        sight = R_head @ _dir(yaw, pitch)
        return head, yaw, pitch, sight, c_eye, d_t

    def _current_from_q(self, q, root2world):
        """Head state and line of sight of a posture the controller did not produce."""
        head = q[self._i_head].copy()
        R_trunk, R_head, c_eye = self._head_pose(q, head, root2world)
        yaw = 0.5 * (q[self._i_eye_yaw[0]] + q[self._i_eye_yaw[1]])
        pitch = 0.5 * (q[self._i_eye_pitch[0]] + q[self._i_eye_pitch[1]])
        return head, R_trunk, R_head @ _dir(yaw, pitch), c_eye

    def _start_shift(self, target: GazeTarget, t_request: float, q, root2world) -> None:
        p = self.params
        t_onset = t_request + p.latency
        if self._t_last is not None:
            t_onset = max(t_onset, self._t_last)  # never rewrite a posture already emitted
        old = self._active
        if old is None:
            head0, R_trunk, d0, c_eye = self._current_from_q(q, root2world)
            head_before = Trajectory(head0, head0, 1.0, t0=t_onset - 1.0)  # at rest, done
        else:
            head0, _, _, d0, c_eye, _ = self._evaluate(old, t_onset, q, root2world)
            R_trunk, _, _ = self._head_pose(q, head0, root2world)
            head_before = old.head if t_onset >= old.plan.t_head_start else old.head_before
        if target.kind == "direction" and target.frame == "chest":
            R_chest = R_trunk @ rot_axis_cos_sin(self._axis_spine_yaw, math.cos(head0[0]), math.sin(head0[0]))
            vector = R_chest @ target.vector
        else:
            vector = np.array(target.vector, dtype=np.float64)
        d_t = self._target_dir(target.kind, vector, c_eye, d0)
        amplitude = _angle(d0, d_t)
        az0, el0 = _az_el(R_trunk.T @ d0)
        az1, el1 = _az_el(R_trunk.T @ d_t)
        head_goal = allocate_gaze(az1, el1, amplitude, head0[0] + head0[1], head0[2], self.limits, p)
        head_amp = math.hypot((head_goal[0] + head_goal[1]) - (head0[0] + head0[1]), head_goal[2] - head0[2])
        if np.all(np.abs(head_goal - head0) < 1e-12) and head_before.done(t_onset):
            # a small shift: the head stays (and the shift ends with the saccade)
            t_head_start, T_head, head = t_onset, 0.0, head_before
        else:
            t_head_start = t_onset + head_delay(amplitude, p)
            T_head = head_duration(head_amp, p)
            head = head_before.retarget(t_head_start, head_goal, T_head)
        plan = GazePlan(
            t_request=t_request,
            t_onset=t_onset,
            amplitude=amplitude,
            saccade_duration=saccade_duration(amplitude, p),
            t_head_start=t_head_start,
            head_duration=T_head,
            head_start=head.position_at(t_head_start),
            head_goal=head_goal,
        )
        self._active = _Active(plan, target.kind, vector, d0, _wrap(az1 - az0), head_before, head)

    # --- the tick ----------------------------------------------------------------------------------
    def update(self, t: float, q, root2world=None, out=None) -> np.ndarray:
        """Advance to time ``t`` and return the posture with the gaze joints written.

        Parameters
        ----------
        t : float
            Simulation time, s; never less than at the previous update.
        q : (n_dof,) array
            The body's current joint vector (rad); not modified.
        root2world : (4, 4) array, optional
            Body placement at ``t``; by default the last one given (identity at first).
        out : (n_dof,) array, optional
            Where to write the result (may be ``q`` itself).

        Returns
        -------
        (n_dof,) float64 array: ``q`` with spine_yaw, neck_yaw, neck_pitch and the eye joints set
        (unchanged while idle). Cost: one pass over the six pelvis-to-head joints and a few
        ``atan2``; a new shift costs two more passes at its onset.
        """
        t = float(check_finite_array("t", t, ()))
        if self._t_last is not None and t < self._t_last:
            raise ValueError(f"t must not go backwards: got t = {t!r} after t = {self._t_last!r}")
        q = check_finite_array("q", q, (self.model.n_dof,))
        if root2world is not None:
            r = np.asarray(root2world, dtype=np.float64)
            if r.shape != (4, 4) or not (r == self._root2world).all():  # validate only when it moved
                self._root2world = check_rigid_transform("root2world", root2world).copy()
        root = self._root2world
        if self._pending is not None:
            target, t_req = self._pending
            if t >= t_req + self.params.latency:
                self._pending = None
                self._start_shift(target, t_req, q, root)
        if out is None:
            out = q.copy()
        elif out is not q:
            out[:] = q
        act = self._active
        if act is None:
            _, _, sight, c_eye = self._current_from_q(q, root)
            self._gaze_dir, self._gaze_origin, self._gaze_error = sight, c_eye, None
        else:
            head, yaw, pitch, sight, c_eye, d_t = self._evaluate(act, t, q, root)
            out[self._i_head] = head
            out[self._i_eye_yaw[0]] = out[self._i_eye_yaw[1]] = yaw
            out[self._i_eye_pitch[0]] = out[self._i_eye_pitch[1]] = pitch
            self._gaze_dir, self._gaze_origin = sight, c_eye
            self._gaze_error = _angle(sight, d_t)
        self._t_last = t
        return out
