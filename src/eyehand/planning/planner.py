"""The posture-based arm planner (Rosenbaum et al. 2001) around obstacles (docs/planning.md).

The goal posture is given. The movement is the direct joint-space minimum-jerk movement from the
current state to rest at the goal; when it comes closer to an obstacle than the margin, a bounce
``via`` (7,) is added: an out-and-back movement that is zero at both ends and peaks at
mid-movement (:class:`eyehand.motion.ViaTrajectory`). The bounce is found by pushing it out of the
obstacles (a damped least-norm step on the linearised clearance of the violating samples, the
gradients by finite differences), then, if that stalls, among seeded random candidates; the
collision-free candidates found are compared by a cost (bounce size against clearance).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ..body import BodyModel
from ..collision import Obstacles, arm_capsules, path_clearance
from ..motion import Trajectory, ViaTrajectory, minimum_jerk_progress, quintic_coefficients
from ..motion.via import BUMP_MAX_ACCEL
from ..types import Side
from ..validate import check_choice, check_finite_array, check_positive, check_rigid_transform
from .params import PlannerParams
from .sampling import check_times, lever_arms, path_postures
from .swivel import swivel_goals

STATUSES = ("straight", "via", "goal_in_collision", "no_path")
COARSE = 4  # the first pass checks every COARSE-th sample; a stretch whose ends are clear enough is skipped
FD_STEP_RAD = 1e-4  # finite-difference step of the clearance gradients
MAX_GRADIENT_SAMPLES = 12
MIN_BUMP_WEIGHT = 0.05  # samples so near an end that the bounce barely moves them do not steer the push  # violating samples whose gradients one push step uses
_CUTOFF_FACTOR = 3.0  # clearance is computed exactly up to this many margins (cheaper beyond)


@dataclass(frozen=True, eq=False)
class ArmPath:
    """Outcome of :func:`plan_arm_path`.

    Attributes
    ----------
    status : str
        ``"straight"`` (the direct minimum-jerk movement is clear), ``"via"`` (clear with the bounce
        ``via``), ``"goal_in_collision"`` (the goal posture and every swivel alternative penetrate an
        obstacle), ``"no_path"`` (the budget was spent without a clear path).
    start, goal : (7,) float64
        Start posture and the goal used (the requested one, or a swivel alternative: ``swivel``).
    requested_goal : (7,) float64
    via : (7,) float64 or None
        The bounce displacement at mid-movement, rad (None unless ``status == "via"``).
    swivel : float
        Elbow swivel of ``goal`` from ``requested_goal``, rad (0 for the requested goal).
    min_clearance_m : float
        Smallest clearance of any capsule over the checked postures of the returned path (inf
        without obstacles, capped at a few margins; for a failed plan, of the best candidate).
    n_checks : int
        Postures whose clearance was computed (all candidates).
    iterations : int
        Candidate paths evaluated (the straight one included).
    velocity, acceleration : (7,) float64
        The start state the plan was made for (rad/s, rad/s^2).
    duration : float or None
        The movement time the plan was made for (None: any, for a start at rest).
    elapsed_s : float
        Planning wall-clock time, s.
    """

    status: str
    start: np.ndarray
    goal: np.ndarray
    requested_goal: np.ndarray
    via: np.ndarray | None
    swivel: float
    min_clearance_m: float
    n_checks: int
    iterations: int
    velocity: np.ndarray
    acceleration: np.ndarray
    duration: float | None
    elapsed_s: float

    @property
    def ok(self) -> bool:
        """A collision-free path was found (``straight`` or ``via``)."""
        return self.status in ("straight", "via")

    def trajectory(self, duration: float | None = None, t0: float = 0.0) -> Trajectory | ViaTrajectory:
        """The executable movement: a :class:`Trajectory` (``straight``) or a :class:`ViaTrajectory`.

        ``duration`` defaults to the planned one; a plan made for a moving start holds only for its
        own duration (the path's shape depends on it), so another one is a ValueError. A failed
        plan has no trajectory (ValueError naming the status).
        """
        if not self.ok:
            raise ValueError(f"no collision-free path to execute: the plan's status is {self.status!r}")
        if duration is None:
            if self.duration is None:
                raise ValueError("duration is required: the plan was made for any duration")
            duration = self.duration
        T = check_positive("duration", duration)
        if self.duration is not None and _moving(self.velocity, self.acceleration) and abs(T - self.duration) > 1e-12:
            raise ValueError(
                f"this plan starts moving and holds for its duration {self.duration} s only, got duration {duration!r}"
            )
        if self.via is None:
            return Trajectory(self.start, self.goal, T, t0=t0, velocity=self.velocity, acceleration=self.acceleration)
        return ViaTrajectory(
            self.start, self.goal, T, t0=t0, velocity=self.velocity, acceleration=self.acceleration, via=self.via
        )


def _moving(v: np.ndarray, a: np.ndarray) -> bool:
    return bool(np.any(v != 0.0) or np.any(a != 0.0))


class _Checker:
    """One planning problem's path evaluations (shared by the search steps)."""

    def __init__(self, model, side, sh2w, obstacles, params: PlannerParams):
        self.model, self.side, self.sh2w, self.obs, self.p = model, side, sh2w, obstacles, params
        self.c = params.clearance_m
        self.step = params.step_m
        self.c_s = self.c + 0.5 * self.step  # sample-level requirement: the continuous path keeps c
        self.cutoff = _CUTOFF_FACTOR * self.c
        self.L = _lever_arms(model, side)
        if len(obstacles):  # obstacles beyond the arm's reach (and the cutoff) never matter
            reach = float(self.L[0]) + 0.1 + self.cutoff
            d = np.linalg.norm(obstacles.centre - sh2w[:3, 3], axis=1) - obstacles.bound
            if np.any(d > reach):
                obstacles = obstacles.subset(np.flatnonzero(d <= reach))
        self.obs = obstacles
        self.n_checks = 0
        self.iterations = 0
        self.empty = len(obstacles) == 0

    def clearance(self, Q: np.ndarray) -> np.ndarray:
        """(k, 3) clearance of postures Q (k, 7)."""
        self.n_checks += len(Q)
        if self.empty:
            return np.full((len(Q), 3), np.inf)
        P0, P1, R = arm_capsules(self.model, self.side, self.sh2w, Q)
        return path_clearance(P0, P1, R, self.obs, cutoff=self.cutoff)

    def requirement(self, taus: np.ndarray, a: np.ndarray, g: np.ndarray) -> np.ndarray:
        """(k, 3) sample-level clearance required at ``taus``: ``c_s`` in the middle; over the
        approach fraction at each end it rises smoothly (minimum-jerk progress) from the smaller of
        half a step and the end posture's own clearance (``a`` at the start, ``g`` at the goal)."""
        fa = self.p.approach_fraction
        half = 0.5 * self.step
        s_a = minimum_jerk_progress(np.minimum(1.0, taus / fa))[0][:, None]
        s_g = minimum_jerk_progress(np.minimum(1.0, (1.0 - taus) / fa))[0][:, None]
        ra = np.maximum(self.c_s * s_a, np.minimum(a, half)[None, :])
        rg = np.maximum(self.c_s * s_g, np.minimum(g, half)[None, :])
        return np.minimum(np.minimum(ra, rg), self.c_s)

    def evaluate(self, b: np.ndarray, via: np.ndarray, a: np.ndarray, g: np.ndarray, *, full: bool):
        """Check one candidate. Returns ``(ok, min_clearance, taus, Q, slack)`` with ``slack`` (k, 3)
        the clearance minus the requirement at the evaluated samples (``taus``, ``Q``); ``ok``: no
        violation anywhere along the path. The end postures are not re-checked (the caller did).
        With ``full=False`` a violation among the coarse samples returns at once."""
        self.iterations += 1
        taus = check_times(b, via, self.L, self.step, BUMP_MAX_ACCEL)
        n = len(taus)
        Q = np.empty((n, 7))
        path_postures(b, via, taus, Q)
        coarse = np.arange(1, n - 1)[::COARSE]
        if n > 2 and coarse[-1] != n - 2:
            coarse = np.append(coarse, n - 2)
        clr = np.full((n, 3), np.inf)
        clr[0], clr[-1] = a, g
        evaluated = np.zeros(n, bool)
        if len(coarse):
            clr[coarse] = self.clearance(Q[coarse])
            evaluated[coarse] = True
        slack = clr - self.requirement(taus, a, g)
        if not full and len(coarse) and np.any(slack[coarse] < 0.0):
            return False, float(np.min(clr[coarse])), taus[coarse], Q[coarse], slack[coarse]
        # a stretch between two evaluated samples (m steps of at most `step`) needs no more checks
        # when both ends keep m * step / 2 beyond the margin; the others get all their samples checked
        ev = np.concatenate([[0], coarse, [n - 1]])
        margin = np.min(clr[ev], axis=1) - self.c
        todo = [
            np.arange(lo + 1, hi)
            for (lo, hi, m_lo, m_hi) in zip(ev[:-1], ev[1:], margin[:-1], margin[1:])
            if hi - lo > 1 and min(m_lo, m_hi) < 0.5 * (hi - lo) * self.step
        ]
        if todo:
            t_idx = np.concatenate(todo)
            clr[t_idx] = self.clearance(Q[t_idx])
            evaluated[t_idx] = True
            slack[t_idx] = clr[t_idx] - self.requirement(taus[t_idx], a, g)
        sel = np.flatnonzero(evaluated)
        if len(sel) == 0:
            return True, float(min(np.min(a), np.min(g))), taus[:0], Q[:0], slack[:0]
        sl = slack[sel]
        return bool(np.all(sl >= 0.0)), float(np.min(clr[sel])), taus[sel], Q[sel], sl

    def gradients(self, Q: np.ndarray) -> np.ndarray:
        """(k, 3, 7) d clearance / d q at postures Q (k, 7), by forward differences."""
        k = len(Q)
        Qp = np.repeat(Q, 8, axis=0).reshape(k, 8, 7)
        for j in range(7):
            Qp[:, j + 1, j] += FD_STEP_RAD
        C = self.clearance(Qp.reshape(-1, 7)).reshape(k, 8, 3)
        return np.transpose((C[:, 1:, :] - C[:, :1, :]) / FD_STEP_RAD, (0, 2, 1))


_LEVERS: dict = {}


def _lever_arms(model: BodyModel, side: Side) -> np.ndarray:
    key = (id(model), side)
    L = _LEVERS.get(key)
    if L is None or L[0] is not model:
        chain = model.arm_chain(side)
        P0, P1, _ = arm_capsules(model, side, np.eye(4), np.zeros((1, 7)))
        joints = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, -chain.upper_arm_length], [0.0, 0.0, 0.0]])
        joints[2, 2] = -chain.upper_arm_length - chain.forearm_length
        L = (model, lever_arms(chain.upper_arm_length, chain.forearm_length, P0[0], P1[0], joints))
        _LEVERS[key] = L
    return L[1]


def _cost(via: np.ndarray, min_clearance: float, p: PlannerParams) -> float:
    return float(np.linalg.norm(via)) - p.clearance_weight * min(min_clearance, 2.0 * p.clearance_m)


def plan_arm_path(
    model: BodyModel,
    side: Side,
    shoulder2world,
    q_start,
    q_goal,
    obstacles: Obstacles,
    params: PlannerParams | None = None,
    *,
    velocity=None,
    acceleration=None,
    duration=None,
    rng: np.random.Generator | None = None,
) -> ArmPath:
    """Plan an arm movement from ``q_start`` to rest at ``q_goal`` that keeps clear of ``obstacles``.

    Parameters
    ----------
    model : BodyModel
    side : {"right", "left"}
    shoulder2world : (4, 4) float64
        The arm's shoulder frame in the world (``eyehand.body.shoulder2world``), fixed during the move.
    q_start, q_goal : (7,) array_like
        Arm joint angles, rad (the chain's order); ``q_goal`` inside the joint limits.
    obstacles : eyehand.collision.Obstacles
        Everything the arm must avoid, the target left out (and the agent's own arm).
    params : PlannerParams, optional
    velocity, acceleration : (7,) array_like, optional
        The arm's state at the start (rad/s, rad/s^2), default rest.
    duration : float, optional
        Movement time, s; required when the start moves (the path's shape depends on it then).
    rng : numpy.random.Generator, optional
        Source of the fallback candidates (default ``np.random.default_rng(0)``): the plan is a
        deterministic function of its inputs and the generator's state.

    Returns
    -------
    ArmPath
    """
    t_begin = time.perf_counter()
    if not isinstance(model, BodyModel):
        raise TypeError(f"model must be an eyehand BodyModel, got {model!r}")
    check_choice("side", side, ("right", "left"))
    sh2w = check_rigid_transform("shoulder2world", shoulder2world)
    q0 = check_finite_array("q_start", q_start, (7,)).copy()
    qg_req = check_finite_array("q_goal", q_goal, (7,)).copy()
    if not isinstance(obstacles, Obstacles):
        raise TypeError(f"obstacles must be an eyehand.collision.Obstacles, got {obstacles!r}")
    p = PlannerParams() if params is None else params
    if not isinstance(p, PlannerParams):
        raise TypeError(f"params must be a PlannerParams, got {params!r}")
    v0 = np.zeros(7) if velocity is None else check_finite_array("velocity", velocity, (7,)).copy()
    a0 = np.zeros(7) if acceleration is None else check_finite_array("acceleration", acceleration, (7,)).copy()
    T = None if duration is None else check_positive("duration", duration)
    if T is None and _moving(v0, a0):
        raise ValueError("duration is required when the start moves (velocity or acceleration non-zero)")
    if rng is not None and not isinstance(rng, np.random.Generator):
        raise TypeError(f"rng must be a numpy.random.Generator or None, got {rng!r}")
    chain = model.arm_chain(side)
    lo, hi = chain.lower, chain.upper
    if np.any(qg_req < lo - 1e-9) or np.any(qg_req > hi + 1e-9):
        raise ValueError(f"q_goal must be inside the arm's joint limits, got {qg_req!r}")
    deadline = None if p.time_budget_s is None else t_begin + p.time_budget_s
    ck = _Checker(model, side, sh2w, obstacles, p)
    Tn = 1.0 if T is None else T

    def result(status, goal, via, swivel, mc):
        return ArmPath(
            status=status,
            start=q0,
            goal=goal,
            requested_goal=qg_req,
            via=via,
            swivel=float(swivel),
            min_clearance_m=float(mc),
            n_checks=ck.n_checks,
            iterations=ck.iterations,
            velocity=v0,
            acceleration=a0,
            duration=T,
            elapsed_s=time.perf_counter() - t_begin,
        )

    # the start and goal postures
    ends = ck.clearance(np.stack([q0, qg_req]))
    a = ends[0]
    goals = []  # (goal, swivel angle, its clearance)
    if np.all(ends[1] >= 0.0):
        goals.append((qg_req, 0.0, ends[1]))
    if not goals or True:
        angles = np.asarray(p.swivel_angles)
        if len(angles):
            S = swivel_goals(model, side, qg_req, angles)
            # swivel_goals drops infeasible angles: recover which angle each row is
            kept = _kept_angles(model, side, qg_req, angles, S)
            if len(S):
                CS = ck.clearance(S)
                for qs, ang, cs in zip(S, kept, CS):
                    if np.all(cs >= 0.0):
                        goals.append((qs, ang, cs))
    if not goals:
        return result("goal_in_collision", qg_req, None, 0.0, float(np.min(ends[1])))

    def out_of_budget() -> bool:
        return ck.iterations >= p.max_iterations or (deadline is not None and time.perf_counter() > deadline)

    best_fail = (-np.inf, goals[0][0])
    # 1. the straight movement to each goal (the requested one first)
    coeffs = []
    for qg, ang, g in goals:
        b = quintic_coefficients(q0, v0, a0, qg, Tn)
        coeffs.append(b)
        ok, mc, *_ = ck.evaluate(b, np.zeros(7), a, g, full=True)
        if ok:
            return result("straight", qg, None, ang, mc)
        if mc > best_fail[0]:
            best_fail = (mc, qg)
        if out_of_budget():
            return result("no_path", best_fail[1], None, 0.0, best_fail[0])
    gen = np.random.default_rng(0) if rng is None else rng
    # 2. the bounce, per goal: pushed out of the obstacles, then seeded candidates
    n_goals = len(goals)
    for gi, ((qg, ang, g), b) in enumerate(zip(goals, coeffs)):
        share = ck.iterations + max(2, (p.max_iterations - ck.iterations) // (n_goals - gi))
        via_lo = lo - np.minimum(q0, qg)
        via_hi = hi - np.maximum(q0, qg)
        found = []
        via = np.zeros(7)
        stalled = 0
        while not out_of_budget() and ck.iterations < share:
            ok, mc, taus, Q, slack = ck.evaluate(b, via, a, g, full=False)
            if ok:
                found.append((via.copy(), mc))
                break
            if mc > best_fail[0]:
                best_fail = (mc, qg)
            step = _push_step(ck, taus, Q, slack, p)
            if step is None:
                stalled += 1
                break
            via = np.clip(via + step, via_lo, via_hi)
        # seeded candidates around what the push reached (or around zero)
        scale = max(0.3, float(np.linalg.norm(via)))
        while not found and not out_of_budget() and ck.iterations < share:
            d = gen.standard_normal(7)
            d *= gen.uniform(0.5, 1.5) * scale / max(float(np.linalg.norm(d)), 1e-12)
            cand = np.clip(via + d, via_lo, via_hi)
            ok, mc, *_ = ck.evaluate(b, cand, a, g, full=False)
            if ok:
                found.append((cand, mc))
            scale *= 1.05
        if found:
            # compare a smaller and a larger bounce by the cost
            v1, m1 = found[0]
            for f in (0.75, 1.3):
                if out_of_budget():
                    break
                cand = np.clip(f * v1, via_lo, via_hi)
                ok, mc, *_ = ck.evaluate(b, cand, a, g, full=False)
                if ok:
                    found.append((cand, mc))
            best = min(found, key=lambda vm: _cost(vm[0], vm[1], p))
            return result("via", qg, best[0], ang, best[1])
        if out_of_budget():
            break
    return result("no_path", best_fail[1], None, 0.0, best_fail[0])


def _push_step(ck: _Checker, taus, Q, slack, p: PlannerParams) -> np.ndarray | None:
    """A damped least-norm change of the bounce that lifts the violating samples above the requirement."""
    from ..motion.via import bump

    viol = np.min(slack, axis=1) < 0.0
    idx = np.flatnonzero(viol)
    if len(idx) == 0:
        return None
    if len(idx) > MAX_GRADIENT_SAMPLES:
        order = np.argsort(np.min(slack[idx], axis=1))
        idx = np.sort(idx[order[:MAX_GRADIENT_SAMPLES]])
    G = ck.gradients(Q[idx])  # (k, 3, 7)
    w = bump(taus[idx])[0]  # how much of the bounce each sample gets
    rows, rhs = [], []
    for r, k in enumerate(idx):
        if w[r] < MIN_BUMP_WEIGHT:
            continue
        for i in range(3):
            if slack[k, i] < 0.0:
                rows.append(w[r] * G[r, i])
                rhs.append(-slack[k, i] + ck.step)  # overshoot a little
    if not rows:
        return None
    J = np.array(rows)
    e = np.array(rhs)
    if not np.any(np.abs(J) > 1e-9):
        return None
    lam = 1e-3
    step = J.T @ np.linalg.solve(J @ J.T + lam * np.eye(len(e)), e)
    n = float(np.linalg.norm(step))
    if n > p.max_step_rad:
        step *= p.max_step_rad / n
    return step


def _kept_angles(model, side, q, angles, S) -> list[float]:
    """Which of ``angles`` produced the rows of ``S`` (swivel_goals keeps their order)."""
    if len(S) == len(angles):
        return [float(a) for a in angles]
    out = []
    for a in angles:
        r = swivel_goals(model, side, q, [a])
        if len(r):
            out.append(float(a))
    return out
