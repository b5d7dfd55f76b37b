"""A movement over time: ``Trajectory`` (a thin object over a quintic) and the straight hand line."""

from __future__ import annotations

import numpy as np

from ..validate import check_finite_array, check_positive
from .profiles import check_skew, evaluate_quintic, quintic_coefficients

_PER_TICK = None


def per_tick_kernels():
    """:mod:`eyehand.motion.kernels` (numba), imported on the first per-tick evaluation so that
    importing the motion package stays numpy only."""
    global _PER_TICK
    if _PER_TICK is None:
        from . import kernels

        _PER_TICK = kernels
    return _PER_TICK


class Trajectory:
    """Minimum-jerk movement from a state (position, velocity, acceleration) to rest at a goal.

    Vectorised over any shape S: a scalar, the 7 joints of an arm, the whole q vector (n_dof,),
    a Cartesian point (3,), or a batch (n_agents, n_dof). Each component follows the same
    normalised profile, so in joint space every joint starts and ends together.

    Parameters
    ----------
    start : array_like, shape S
        Position at ``t0`` (rad for joints, m for points).
    goal : array_like, shape S
        Position at ``t0 + duration``, reached at rest (zero velocity and acceleration).
    duration : float
        Movement time T, s (> 0), e.g. from :func:`eyehand.motion.fitts_duration`.
    t0 : float
        Start time, s (simulation clock).
    velocity, acceleration : array_like, shape S, optional
        State at ``t0`` (units/s, units/s^2); default zero (a movement from rest). Non-zero values
        give the general quintic, which is how :meth:`retarget` stays continuous.
    skew : float
        Deceleration skew (``eyehand.motion.profiles.warp``); 0 (default) is exact minimum jerk,
        with peak speed ``1.875 |goal - start| / T`` at mid-movement.

    Notes
    -----
    A rest-to-rest profile never overshoots (each component moves monotonically from start to
    goal), so a joint-space movement between postures inside the joint limits stays inside them.
    A re-targeted movement that starts with a velocity can overshoot slightly: clamp the sampled
    posture (``BodyModel.clamp``) where limits matter.
    """

    __slots__ = ("_b", "_b2", "_start", "_goal", "_v0", "_a0", "_T", "_t0", "_skew")

    def __init__(self, start, goal, duration, *, t0=0.0, velocity=None, acceleration=None, skew=0.0):
        start = check_finite_array("start", start)
        goal = check_finite_array("goal", goal)
        if goal.shape != start.shape:
            raise ValueError(f"goal must have the shape of start {start.shape}, got shape {goal.shape}: {goal!r}")
        v0 = np.zeros_like(start) if velocity is None else check_finite_array("velocity", velocity, start.shape)
        a0 = (
            np.zeros_like(start)
            if acceleration is None
            else check_finite_array("acceleration", acceleration, start.shape)
        )
        self._T = check_positive("duration", duration)
        self._t0 = float(check_finite_array("t0", t0, ()))
        self._skew = check_skew(skew)
        self._start, self._goal, self._v0, self._a0 = start.copy(), goal.copy(), v0.copy(), a0.copy()
        for arr in (self._start, self._goal, self._v0, self._a0):
            arr.setflags(write=False)
        self._b = quintic_coefficients(start, v0, a0, goal, self._T)
        self._b2 = np.ascontiguousarray(self._b.reshape(6, -1))  # (6, n) for the per-tick kernel

    # --- description -----------------------------------------------------------------------------
    @property
    def start(self) -> np.ndarray:
        return self._start

    @property
    def goal(self) -> np.ndarray:
        return self._goal

    @property
    def velocity0(self) -> np.ndarray:
        return self._v0

    @property
    def acceleration0(self) -> np.ndarray:
        return self._a0

    @property
    def duration(self) -> float:
        return self._T

    @property
    def t0(self) -> float:
        return self._t0

    @property
    def t_end(self) -> float:
        return self._t0 + self._T

    @property
    def skew(self) -> float:
        return self._skew

    @property
    def shape(self) -> tuple[int, ...]:
        return self._start.shape

    def done(self, t: float) -> bool:
        """Whether the movement is over at time ``t`` (s)."""
        return float(check_finite_array("t", t, ())) >= self.t_end

    # --- evaluation ------------------------------------------------------------------------------
    def sample(self, t):
        """Position, velocity and acceleration at time ``t``.

        Parameters
        ----------
        t : float or array_like, shape M
            Times, s (finite).

        Returns
        -------
        q, qd, qdd : float64 arrays of shape ``M + S`` (units, units/s, units/s^2).
            Before ``t0`` the start state is returned; from ``t_end`` on, the goal with zero
            velocity and acceleration (exactly).
        """
        t = check_finite_array("t", t)
        tau = (t - self._t0) / self._T
        q, qd, qdd = evaluate_quintic(self._b, tau, self._T, self._skew)
        after = tau >= 1.0
        before = tau <= 0.0
        if np.any(after) or np.any(before):
            shape_s = self._start.shape
            after = after.reshape(after.shape + (1,) * len(shape_s))
            before = before.reshape(after.shape)
            q = np.where(after, self._goal, np.where(before, self._start, q))
            qd = np.where(after, 0.0, np.where(before, self._v0, qd))
            qdd = np.where(after, 0.0, np.where(before, self._a0, qdd))
        return q, qd, qdd

    def position(self, t) -> np.ndarray:
        """Position only (see :meth:`sample`)."""
        return self.sample(t)[0]

    def position_at(self, t: float) -> np.ndarray:
        """Position at one time ``t`` (a float, s), shape S; the per-tick fast path of
        :meth:`position` (no validation of ``t``, same values)."""
        tau = (t - self._t0) / self._T
        if tau >= 1.0:
            return self._goal.copy()
        if tau <= 0.0:
            return self._start.copy()
        if self._skew != 0.0:
            tau = tau + self._skew * tau * tau * tau * (1.0 - tau) ** 2
        out = np.empty(self._b2.shape[1])
        per_tick_kernels().quintic_at(self._b2, tau, out)  # numpy's Horner expression, element by element
        return out.reshape(self._start.shape)

    # --- changing the goal -----------------------------------------------------------------------
    def retarget(self, t_now, new_goal, new_duration, *, skew=None) -> Trajectory:
        """A new trajectory that leaves this one at ``t_now`` for ``new_goal`` over ``new_duration``.

        Position, velocity and acceleration are continuous at ``t_now`` (the new quintic starts
        from this trajectory's state there). A retraction to rest is the same call with the rest
        posture as ``new_goal``. ``t_now`` after the end starts from rest at the old goal.
        """
        t_now = float(check_finite_array("t_now", t_now, ()))
        new_goal = check_finite_array("new_goal", new_goal)
        if new_goal.shape != self.shape:
            raise ValueError(
                f"new_goal must have the trajectory's shape {self.shape}, got shape {new_goal.shape}: {new_goal!r}"
            )
        new_duration = check_positive("new_duration", new_duration)
        q, qd, qdd = self.sample(t_now)
        return Trajectory(
            q,
            new_goal,
            new_duration,
            t0=t_now,
            velocity=qd,
            acceleration=qdd,
            skew=self._skew if skew is None else skew,
        )

    def __repr__(self) -> str:
        return f"Trajectory(shape={self.shape}, t0={self._t0:.4f} s, duration={self._T:.4f} s, skew={self._skew})"


def straight_line(p_start, p_goal, duration, *, t0=0.0, skew=0.0) -> Trajectory:
    """Cartesian minimum-jerk movement of a point along the straight segment ``p_start -> p_goal``.

    Parameters
    ----------
    p_start, p_goal : array_like (3,)
        End points in one frame (e.g. world), m.
    duration : float
        Movement time, s.

    Returns
    -------
    Trajectory of shape (3,); its speed is the bell-shaped minimum-jerk profile and every sample
    lies on the segment (rest to rest, no overshoot).
    """
    p_start = check_finite_array("p_start", p_start, (3,))
    p_goal = check_finite_array("p_goal", p_goal, (3,))
    return Trajectory(p_start, p_goal, duration, t0=t0, skew=skew)
