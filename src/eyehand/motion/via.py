"""A minimum-jerk movement with a superimposed out-and-back "bounce" (docs/planning.md).

Rosenbaum, Meulenbroek, Vaughan & Jansen (2001) plan a movement around an obstacle as the direct
movement to the goal posture plus a movement out to a *bounce* posture and back, both superimposed
so that the path stays smooth. Here the direct part is the general minimum-jerk quintic of
:class:`eyehand.motion.Trajectory` (from any start position, velocity and acceleration to rest at
the goal) and the bounce is ``via * bump(tau)``, with

    bump(tau) = (20 u^3 - 25 u^4 + 8 u^5) / 3,   u = 2 tau (tau <= 1/2),  u = 2 - 2 tau (tau > 1/2)

``bump`` is 0 at both ends with zero velocity and acceleration there, 1 at mid-movement with zero
velocity, and continuous up to its fourth derivative (jerk and snap included). It is the
minimum-jerk out-and-back movement of Flash & Hogan (1985) through a via point at mid-time, so the
sum of the two is *the* minimum-jerk movement from the start state to rest at the goal that passes
through ``direct(1/2) + via`` at mid-movement (a piecewise quintic, C4 at the via point, is the
unique minimiser of the integrated squared jerk with that constraint).

Flash, T. & Hogan, N. (1985). The coordination of arm movements: an experimentally confirmed
mathematical model. Journal of Neuroscience 5(7):1688-1703.
"""

from __future__ import annotations

import numpy as np

from ..validate import check_finite_array, check_positive
from .profiles import evaluate_quintic, quintic_coefficients
from .trajectory import Trajectory, per_tick_kernels

BUMP_MAX_SPEED = 3.4664
"""An upper bound on max |d bump / d tau| over [0, 1] (3.46632, at u = 0.5785, i.e. tau = 0.289 and 0.711)."""
BUMP_MAX_ACCEL = 80.0 / 3.0
"""max |d^2 bump / d tau^2| (at mid-movement: 4 |B''(1)|, B''(u) = 40 u - 100 u^2 + 160 u^3 / 3)."""
BUMP_MAX_JERK = 320.0
"""max |d^3 bump / d tau^3| (at the ends: 8 * 40)."""


def bump(tau):
    """The out-and-back profile and its first three tau-derivatives at ``tau`` (clipped to [0, 1]).

    Returns ``(b, db, ddb, dddb)``, arrays of the shape of ``tau``.
    """
    tau = np.clip(np.asarray(tau, dtype=np.float64), 0.0, 1.0)
    first = tau <= 0.5
    u = np.where(first, 2.0 * tau, 2.0 - 2.0 * tau)
    s = np.where(first, 1.0, -1.0)
    u2 = u * u
    b = u2 * u * (20.0 - 25.0 * u + 8.0 * u2) / 3.0
    db = 2.0 * s * u2 * (20.0 - 100.0 / 3.0 * u + 40.0 / 3.0 * u2)
    ddb = 4.0 * u * (40.0 - 100.0 * u + 160.0 / 3.0 * u2)
    dddb = 8.0 * s * (40.0 - 200.0 * u + 160.0 * u2)
    return b, db, ddb, dddb


def bump_at(tau: float) -> float:
    """``bump(tau)`` for one float (no validation; the per-tick fast path)."""
    if tau <= 0.0 or tau >= 1.0:
        return 0.0
    u = 2.0 * tau if tau <= 0.5 else 2.0 - 2.0 * tau
    return u * u * u * (20.0 - 25.0 * u + 8.0 * u * u) / 3.0


class ViaTrajectory:
    """Minimum-jerk movement from a state to rest at a goal, plus a bounce of ``via`` at mid-movement.

    The interface of :class:`eyehand.motion.Trajectory` (``start``, ``goal``, ``duration``,
    ``t0``, ``t_end``, ``done``, ``sample``, ``position``, ``position_at``, ``shape``,
    ``retarget``), for any shape S (the 7 joints of an arm in practice).

    Parameters
    ----------
    start, goal : array_like, shape S
        Position at ``t0`` and at ``t0 + duration`` (reached at rest).
    duration : float
        Movement time T, s (> 0).
    t0 : float
        Start time, s.
    velocity, acceleration : array_like, shape S, optional
        State at ``t0`` (default zero).
    via : array_like, shape S, optional
        The bounce displacement (units of ``start``): the posture at mid-movement is the direct
        movement's plus ``via``. Default zero (then the movement equals the ``Trajectory``).
    """

    __slots__ = ("_b", "_b2", "_start", "_goal", "_v0", "_a0", "_T", "_t0", "_via", "_via2")

    def __init__(self, start, goal, duration, *, t0=0.0, velocity=None, acceleration=None, via=None):
        start = check_finite_array("start", start)
        goal = check_finite_array("goal", goal)
        if goal.shape != start.shape:
            raise ValueError(f"goal must have the shape of start {start.shape}, got shape {goal.shape}: {goal!r}")
        shape = start.shape
        v0 = np.zeros(shape) if velocity is None else check_finite_array("velocity", velocity, shape)
        a0 = np.zeros(shape) if acceleration is None else check_finite_array("acceleration", acceleration, shape)
        via_a = np.zeros(shape) if via is None else check_finite_array("via", via, shape)
        self._T = check_positive("duration", duration)
        self._t0 = float(check_finite_array("t0", t0, ()))
        self._start, self._goal, self._v0, self._a0 = start.copy(), goal.copy(), v0.copy(), a0.copy()
        self._via = via_a.copy()
        for arr in (self._start, self._goal, self._v0, self._a0, self._via):
            arr.setflags(write=False)
        self._b = quintic_coefficients(start, v0, a0, goal, self._T)
        self._b2 = np.ascontiguousarray(self._b.reshape(6, -1))  # (6, n) for the per-tick kernel
        self._via2 = np.ascontiguousarray(self._via.reshape(-1))

    # --- description -----------------------------------------------------------------------------
    @property
    def start(self) -> np.ndarray:
        return self._start

    @property
    def goal(self) -> np.ndarray:
        return self._goal

    @property
    def via(self) -> np.ndarray:
        """The bounce displacement at mid-movement (shape S)."""
        return self._via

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
        """Always 0: the bounce is defined on the unwarped minimum-jerk time."""
        return 0.0

    @property
    def shape(self) -> tuple[int, ...]:
        return self._start.shape

    @property
    def coefficients(self) -> np.ndarray:
        """The direct quintic's normalised coefficients (6, *S) (read-only copy)."""
        return self._b.copy()

    def done(self, t: float) -> bool:
        """Whether the movement is over at time ``t`` (s)."""
        return float(check_finite_array("t", t, ())) >= self.t_end

    # --- evaluation ------------------------------------------------------------------------------
    def sample(self, t):
        """Position, velocity and acceleration at time(s) ``t`` (as :meth:`Trajectory.sample`).

        Returns arrays of shape ``M + S``; before ``t0`` the start state, from ``t_end`` on the goal
        at rest (exactly).
        """
        t = check_finite_array("t", t)
        tau = (t - self._t0) / self._T
        q, qd, qdd = evaluate_quintic(self._b, tau, self._T)
        bb, db, ddb, _ = bump(tau)
        ext = (1,) * len(self.shape)
        T = self._T
        q = q + bb.reshape(bb.shape + ext) * self._via
        qd = qd + (db / T).reshape(db.shape + ext) * self._via
        qdd = qdd + (ddb / (T * T)).reshape(ddb.shape + ext) * self._via
        after = tau >= 1.0
        before = tau <= 0.0
        if np.any(after) or np.any(before):
            after = after.reshape(after.shape + ext)
            before = before.reshape(after.shape)
            q = np.where(after, self._goal, np.where(before, self._start, q))
            qd = np.where(after, 0.0, np.where(before, self._v0, qd))
            qdd = np.where(after, 0.0, np.where(before, self._a0, qdd))
        return q, qd, qdd

    def jerk(self, t) -> np.ndarray:
        """Jerk (units/s^3) at time(s) ``t``, analytically (shape ``M + S``; zero outside the movement)."""
        t = check_finite_array("t", t)
        tau = np.clip((t - self._t0) / self._T, 0.0, 1.0)
        ext = (1,) * len(self.shape)
        tt = tau.reshape(tau.shape + ext)
        b = self._b
        d3 = 6.0 * b[3] + 24.0 * b[4] * tt + 60.0 * b[5] * tt * tt
        d3 = d3 + bump(tau)[3].reshape(tau.shape + ext) * self._via
        inside = ((t - self._t0) > 0.0) & ((t - self._t0) < self._T)
        return np.where(inside.reshape(tau.shape + ext), d3 / self._T**3, 0.0)

    def position(self, t) -> np.ndarray:
        """Position only (see :meth:`sample`)."""
        return self.sample(t)[0]

    def position_at(self, t: float) -> np.ndarray:
        """Position at one float time ``t`` (s), shape S: the per-tick fast path of :meth:`position`."""
        tau = (t - self._t0) / self._T
        if tau >= 1.0:
            return self._goal.copy()
        if tau <= 0.0:
            return self._start.copy()
        out = np.empty(self._b2.shape[1])
        per_tick_kernels().quintic_via_at(self._b2, tau, bump_at(tau), self._via2, out)  # as numpy, per element
        return out.reshape(self._start.shape)

    # --- changing the goal -----------------------------------------------------------------------
    def retarget(self, t_now, new_goal, new_duration, *, via=None, skew=None):
        """A new movement that leaves this one at ``t_now`` for ``new_goal`` over ``new_duration``.

        Position, velocity and acceleration are continuous at ``t_now``. With ``via`` (shape S) the
        result is a ``ViaTrajectory`` with that bounce; without it a plain :class:`Trajectory`
        (with ``skew``, default 0), as a re-target of a straight movement would be.
        """
        t_now = float(check_finite_array("t_now", t_now, ()))
        new_goal = check_finite_array("new_goal", new_goal)
        if new_goal.shape != self.shape:
            raise ValueError(
                f"new_goal must have the trajectory's shape {self.shape}, got shape {new_goal.shape}: {new_goal!r}"
            )
        new_duration = check_positive("new_duration", new_duration)
        q, qd, qdd = self.sample(t_now)
        if via is None:
            return Trajectory(
                q, new_goal, new_duration, t0=t_now, velocity=qd, acceleration=qdd, skew=0.0 if skew is None else skew
            )
        if skew not in (None, 0, 0.0):
            raise ValueError(f"a ViaTrajectory has no skew: pass skew=None or 0 with via, got {skew!r}")
        return ViaTrajectory(q, new_goal, new_duration, t0=t_now, velocity=qd, acceleration=qdd, via=via)

    def __repr__(self) -> str:
        return (
            f"ViaTrajectory(shape={self.shape}, t0={self._t0:.4f} s, duration={self._T:.4f} s, "
            f"|via|={float(np.linalg.norm(self._via)):.3f})"
        )
