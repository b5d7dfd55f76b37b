"""The posture-based arm planner (Rosenbaum et al. 2001) around obstacles (docs/planning.md).

The goal posture is given. The movement is the direct joint-space minimum-jerk movement from the
current state to rest at the goal; when it comes closer to an obstacle than the margin, a bounce
``via`` (7,) is added: an out-and-back movement that is zero at both ends and peaks at
mid-movement (:class:`eyehand.motion.ViaTrajectory`). Each candidate path is checked by one numba
kernel (:func:`eyehand.planning.kernel.evaluate_path`). The bounce is found deterministically: from
the worst sample of a failed candidate the joint-space push ``J^T n`` (analytic point Jacobian,
contact normal) gives the direction and its linearisation the smallest magnitude that clears that
sample; when the pushes stall, seeds along the hand's lift ``J^T z`` and a few fixed joint
directions are tried, smallest bounce first, each pushed on in the same way.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np

from ..body import BodyModel
from ..collision import Obstacles, arm_capsule_geometry, arm_capsules, path_clearance
from ..motion import Trajectory, ViaTrajectory, quintic_coefficients
from ..motion.via import BUMP_MAX_ACCEL
from ..types import Side
from ..validate import check_choice, check_finite_array, check_positive, check_rigid_transform
from .kernel import (
    bump_value,
    capsule_levers,
    evaluate_path,
    least_norm_step,
    posture_clearances,
    posture_slack,
    push_directions,
)
from .params import PlannerParams
from .sampling import GRID, lever_arms
from .swivel import swivel_goals_with_angles

STATUSES = ("straight", "via", "goal_in_collision", "no_path")
MANY_OBSTACLES = 32  # above this many, those out of the arm's reach are dropped first
CAP_STEPS = 8  # clearance is computed exactly up to the margin plus this many steps (skips beyond)
EARLY_EXIT = True  # a failed candidate is checked only up to the end of its first violated stretch
MIN_BUMP = 0.05  # a sample this near an end is pushed as if the bounce moved it this much
OVERSHOOT = 0.5  # a push aims this many steps beyond the requirement at the worst sample
STALL = 3  # pushes without progress before the next seed
MAX_ROWS = 6  # linearised constraints kept (the worst checks of the last candidates)
SEED_MAGNITUDES = (0.25, 0.5, 0.8, 1.2)  # rad, smallest bounce first
FIXED_DIRECTIONS = np.array(
    [  # shoulder flexion, abduction, flexion + elbow flexion, the opposites (chain order)
        [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [0.7071, 0.0, 0.0, 0.7071, 0.0, 0.0, 0.0],
        [0.0, -1.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [-1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0],
        [0.0, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0],
    ]
)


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
        Planning wall-clock time, s (all passes).
    margin_m : float
        The margin the path keeps mid-movement, m: ``params.clearance_m``, or a relaxed one
        (``params.relaxed_fractions``) when no path kept the full margin; for a failed plan, the
        last one tried.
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
    margin_m: float = 0.0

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


class _Problem:
    """One planning problem's geometry and candidate evaluations (numba kernels)."""

    def __init__(self, model, side, sh2w, obstacles, params: PlannerParams):
        self.p = params
        self.c = params.clearance_m
        self.step = params.step_m
        self.half = 0.5 * self.step
        self.c_s = self.c + self.half  # sample-level requirement: the continuous path keeps c
        self.cap = self.c_s + CAP_STEPS * self.step
        self.L = _lever_arms(model, side)
        self.origins, self.axes, self.frame, self.c0, self.c1, self.R, self.Lc, _, _ = _geometry(model, side)
        self.D = np.empty((3, GRID + 1))
        self.S = np.ascontiguousarray(sh2w)
        self.model, self.side = model, side
        if len(obstacles) > MANY_OBSTACLES:  # obstacles beyond the arm's reach (and the cap) never matter
            reach = float(self.L[0]) + 0.1 + self.cap
            d = np.linalg.norm(obstacles.centre - sh2w[:3, 3], axis=1) - obstacles.bound
            if np.any(d > reach):
                obstacles = obstacles.subset(np.flatnonzero(d <= reach))
        self.obs = obstacles
        self.oargs = (
            obstacles.kind,
            obstacles.world2object,
            obstacles.params,
            obstacles.centre,
            obstacles.bound,
            obstacles.tri_start,
            obstacles.tri_count,
            obstacles.triangles,
            obstacles.tri_sphere,
            obstacles.pseudo,
        )
        self.empty = len(obstacles) == 0
        self.n_checks = 0
        self.iterations = 0
        self.q_worst = np.empty(7)
        self.push = np.empty(7)
        self.lift = np.empty(7)

    def capsules(self, Q: np.ndarray):
        return arm_capsules(self.model, self.side, self.S, Q)

    def end_clearances(self, Q: np.ndarray):
        """``(P0, P1, clearance)`` of the arm capsules at the postures ``Q`` (k, 7) (capped)."""
        k = len(Q)
        P0, P1, out = np.empty((k, 3, 3)), np.empty((k, 3, 3)), np.empty((k, 3))
        self.n_checks += k
        if self.empty:
            P0[:], P1[:], _ = self.capsules(Q)
            out[:] = np.inf
            return P0, P1, out
        posture_clearances(
            np.ascontiguousarray(Q), self.origins, self.axes, self.S, self.frame, self.c0, self.c1, self.R,
            *self.oargs, self.cap, P0, P1, out,
        )  # fmt: skip
        return P0, P1, out

    def clearance(self, P0, P1) -> np.ndarray:
        """(k, 3) clearance of the capsules P0, P1 (k, 3, 3)."""
        self.n_checks += len(P0)
        if self.empty:
            return np.full((len(P0), 3), np.inf)
        return path_clearance(P0, P1, self.R, self.obs)

    def base(self, own: np.ndarray) -> np.ndarray:
        """(3,) sample-level requirement at an end posture of clearance ``own`` (3,)."""
        return np.maximum(np.minimum(own, self.half), np.minimum(own, self.c_s) - self.half)

    def evaluate(self, b, via, ends) -> tuple[float, int, float, float]:
        """``(worst slack, its capsule, min clearance, tau of the worst check)`` of one candidate."""
        self.iterations += 1
        if self.empty:
            return np.inf, -1, np.inf, 0.5
        clr_a, clr_g, base_a, base_g, PA0, PA1, PG0, PG1 = ends
        self.ends = (base_a, base_g, PA0, PA1, PG0, PG1)
        worst, t, i, mc, n = evaluate_path(
            b, via, self.Lc, BUMP_MAX_ACCEL, self.origins, self.axes, self.S, self.frame, self.c0, self.c1, self.R,
            *self.oargs, self.c_s, self.step, self.p.approach_slope, clr_a, clr_g, base_a, base_g, PA0, PA1, PG0,
            PG1, self.cap, self.D, self.q_worst, EARLY_EXIT,
        )  # fmt: skip
        self.n_checks += n
        return float(worst), int(i), float(mc), float(t)

    def directions(self, capsule: int) -> float:
        """Push and lift directions at ``q_worst`` (into ``push``, ``lift``); returns the push gain."""
        return float(
            push_directions(
                self.q_worst,
                self.origins,
                self.axes,
                self.S,
                self.frame,
                self.c0,
                self.c1,
                self.R,
                *self.oargs,
                self.c_s,
                capsule,
                self.push,
                self.lift,
                self.p.approach_slope,
                *self.ends,
            )  # fmt: skip
        )


_LEVERS: dict = {}
_GEOMETRY: dict = {}


def _geometry(model: BodyModel, side: Side) -> tuple:
    """The arm's chain and capsules in chain frames and their lever arms, cached per model and side."""
    key = (id(model), side)
    G = _GEOMETRY.get(key)
    if G is None or G[0] is not model:
        chain, frame, c0, c1, R = arm_capsule_geometry(model, side)
        Lc = capsule_levers(chain.origins, frame, c0, c1)
        G = (model, (chain.origins, chain.axes, frame, c0, c1, R, Lc, chain.lower, chain.upper))
        _GEOMETRY[key] = G
    return G[1]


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


_DEFAULT_PARAMS = PlannerParams()
REFINE: tuple = ()
LIFT_SEEDS = np.array(
    [  # the arm lifted clear first: elbow flexed, upper arm abducted (the elbow out), wrist flexed
        [-0.3, 0.5, 0.0, 1.0, 0.0, 0.0, 0.2],
        [-0.2, 0.5, 0.0, 1.0, 0.0, 1.2, 0.0],
        [-0.2, 0.5, 0.0, 0.8, -0.7, 1.0, -0.3],
        [-0.2, 0.5, 0.0, 0.8, 0.4, 1.2, -0.3],
        [0.0, 0.7, 0.3, 1.0, 0.0, 0.0, 0.2],
        [-0.5, 0.8, 0.0, 0.6, 0.0, 0.0, 0.2],
    ]
)
PRIORS = np.array(
    [  # the usual bounces (rad, chain order), tried in turn before the pushes
        [0.0, 0.1, 0.0, 0.6, 0.0, 0.0, 0.15],
        [-0.1, 0.1, 0.0, 0.45, 0.0, 0.0, 0.1],
    ]
)
REQUESTED_SHARE = 0.5  # part of the candidate budget the requested goal's bounce may use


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
        Accepted for compatibility and unused: the search is deterministic.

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
    p = _DEFAULT_PARAMS if params is None else params
    if not isinstance(p, PlannerParams):
        raise TypeError(f"params must be a PlannerParams, got {params!r}")
    v0 = np.zeros(7) if velocity is None else check_finite_array("velocity", velocity, (7,)).copy()
    a0 = np.zeros(7) if acceleration is None else check_finite_array("acceleration", acceleration, (7,)).copy()
    T = None if duration is None else check_positive("duration", duration)
    if T is None and _moving(v0, a0):
        raise ValueError("duration is required when the start moves (velocity or acceleration non-zero)")
    if rng is not None and not isinstance(rng, np.random.Generator):
        raise TypeError(f"rng must be a numpy.random.Generator or None, got {rng!r}")
    lo, hi = _geometry(model, side)[7:]
    if np.any(qg_req < lo - 1e-9) or np.any(qg_req > hi + 1e-9):
        raise ValueError(f"q_goal must be inside the arm's joint limits, got {qg_req!r}")
    deadline = None if p.time_budget_s is None else t_begin + p.time_budget_s
    n_checks = iterations = 0
    r = None
    for f in (1.0, *p.relaxed_fractions):  # the full margin, then the relaxed ones
        pf = (
            p
            if f == 1.0
            else replace(p, clearance_m=f * p.clearance_m, approach_slope=f * p.approach_slope, relaxed_fractions=())
        )
        r = _plan_once(model, side, sh2w, q0, qg_req, obstacles, pf, v0, a0, T, lo, hi, deadline, t_begin)
        n_checks += r.n_checks
        iterations += r.iterations
        if r.status != "no_path" or (deadline is not None and time.perf_counter() > deadline):
            break
    assert r is not None
    return replace(r, n_checks=n_checks, iterations=iterations, elapsed_s=time.perf_counter() - t_begin)


def _plan_once(model, side, sh2w, q0, qg_req, obstacles, p, v0, a0, T, lo, hi, deadline, t_begin) -> ArmPath:
    """One pass of the planner at the margin ``p.clearance_m`` (see :func:`plan_arm_path`)."""
    pb = _Problem(model, side, sh2w, obstacles, p)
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
            n_checks=pb.n_checks,
            iterations=pb.iterations,
            velocity=v0,
            acceleration=a0,
            duration=T,
            elapsed_s=time.perf_counter() - t_begin,
            margin_m=p.clearance_m,
        )

    def out_of_budget() -> bool:
        return pb.iterations >= p.max_iterations or (deadline is not None and time.perf_counter() > deadline)

    # the start and the requested goal postures
    P0, P1, ends = pb.end_clearances(np.stack([q0, qg_req]))
    a = ends[0]
    base_a = pb.base(a)
    goals = []  # (goal, swivel angle, end data for the kernel)
    if np.all(ends[1] >= 0.0):
        goals.append((qg_req, 0.0, (a, ends[1], base_a, pb.base(ends[1]), P0[0], P1[0], P0[1], P1[1]), ends[1]))
    best_fail = [-np.inf, qg_req, np.inf]  # (worst slack, goal, min clearance) of the best failure

    def straight(goal):
        qg, ang, e, g = goal
        b = quintic_coefficients(q0, v0, a0, qg, Tn)
        ev = pb.evaluate(b, np.zeros(7), e)
        worst, mc = ev[0], min(ev[2], float(np.min(a)), float(np.min(g)))
        if worst >= 0.0:
            return (b, ev), result("straight", qg, None, ang, mc)
        if worst > best_fail[0]:
            best_fail[:] = [worst, qg, mc]
        return (b, ev), None

    # 1. the straight movement to the requested goal, then its bounce
    coeffs = []
    if goals:
        be, r = straight(goals[0])
        if r is not None:
            return r
        coeffs.append(be)
        share = max(2, int(p.max_iterations * REQUESTED_SHARE))
        r = _bounce(pb, p, q0, goals[0], be[0], a, share, out_of_budget, best_fail, result, lo, hi, be[1])
        if r is not None:
            return r
    # 2. the swivelled goals: straight movements, then bounces
    angles = np.asarray(p.swivel_angles)
    if len(angles) and not out_of_budget():
        S_, kept = swivel_goals_with_angles(model, side, qg_req, angles)
        if len(S_):
            Q0, Q1, CS = pb.end_clearances(S_)
            for qs, ang, cs, s0, s1 in zip(S_, kept, CS, Q0, Q1):
                if np.all(cs >= 0.0):
                    goals.append((qs, ang, (a, cs, base_a, pb.base(cs), P0[0], P1[0], s0, s1), cs))
    if not goals:
        return result("goal_in_collision", qg_req, None, 0.0, float(np.min(ends[1])))
    first = 1 if coeffs else 0
    for goal in goals[first:]:
        if out_of_budget():
            break
        be, r = straight(goal)
        if r is not None:
            return r
        coeffs.append(be)
    n_sw = len(goals) - first
    for gi, (goal, be) in enumerate(zip(goals[first:], coeffs[first:])):
        if out_of_budget():
            break
        share = max(2, (p.max_iterations - pb.iterations) // (n_sw - gi))
        pb.evaluate(be[0], np.zeros(7), goal[2])  # its worst posture again (q_worst)
        pb.iterations -= 1
        r = _bounce(pb, p, q0, goal, be[0], a, share, out_of_budget, best_fail, result, lo, hi, be[1])
        if r is not None:
            return r
    return result("no_path", best_fail[1], None, 0.0, best_fail[2])


def _least_norm(rows, via, max_step) -> np.ndarray | None:
    """The smallest bounce meeting the linearised constraints ``a . v >= c`` of ``rows`` (active set
    on the violated rows, least-norm), moved at most ``max_step`` from ``via``; None if degenerate."""
    A = np.array([r[0] for r in rows])
    c = np.array([r[1] for r in rows])
    out = np.empty(7)
    if not least_norm_step(A, c, len(rows), via, max_step, out):
        return None
    return out


def _bounce(pb: _Problem, p: PlannerParams, q0, goal, b, a, share, out_of_budget, best_fail, result, lo, hi, first):
    """The bounce search for one goal within ``share`` more candidates, from the straight
    candidate's evaluation ``first`` (``pb.q_worst`` still holds its worst posture); an ArmPath or None."""
    qg, ang, e, g = goal
    limit = pb.iterations + share
    via_lo = lo - np.minimum(q0, qg)
    via_hi = hi - np.maximum(q0, qg)
    end_mc = min(float(np.min(a)), float(np.min(g)))
    zero = np.zeros(7)

    def run(via):
        worst, i, mc, tau = pb.evaluate(b, via, e)
        mc = min(mc, end_mc)
        if worst < 0.0 and worst > best_fail[0]:
            best_fail[:] = [worst, qg, mc]
        return worst, i, mc, tau

    def accept(via, mc):
        found = [(via, mc)]
        for f in REFINE:  # a smaller and a larger bounce, compared by the cost
            if out_of_budget():
                break
            cand = np.clip(f * via, via_lo, via_hi)
            w, _, m, _ = run(cand)
            if w >= 0.0:
                found.append((cand, m))
        best = min(found, key=lambda vm: _cost(vm[0], vm[1], p))
        return result("via", qg, best[0], ang, best[1])

    rows: list = []  # linearised constraints: (w g (7,), need at via = 0)
    state: dict = {"seeds": None}

    def add_row(cap_i, tau, worst, via) -> bool:
        """The worst check's push direction and linear gain (at ``pb.q_worst``) as one more row."""
        gain = pb.directions(cap_i)
        g = pb.push.copy()
        gn = float(np.linalg.norm(g))
        if state["seeds"] is None:  # the seeds: along the first push, the hand's lift and fixed directions
            dirs = [d / np.linalg.norm(d) for d in (g, pb.lift.copy()) if np.linalg.norm(d) > 1e-9]
            dirs += list(FIXED_DIRECTIONS)
            seeds = list(LIFT_SEEDS) + [m * d for m in SEED_MAGNITUDES for d in dirs]
            seeds.reverse()  # popped from the end: the lifts, then the smallest first
            state["seeds"] = seeds
        if gn <= 1e-12 or gain <= 1e-12:
            return False
        w = max(bump_value(tau), MIN_BUMP)
        u = g * (np.sqrt(gain) / gn)  # the worst capsule's clearance gradient, along the push
        # clearance(via') ~ clearance(via) + w u . (via' - via) >= requirement + overshoot
        rows.append((w * u, -worst + OVERSHOOT * pb.step + w * float(u @ via)))
        if len(rows) > MAX_ROWS:
            rows.pop(0)
        return True

    worst, cap_i, mc, tau = first
    via = zero
    best = None
    for prior in PRIORS:  # the usual bounces first: the elbow flexes, the hand rises off the table
        v = np.clip(prior, via_lo, via_hi)
        ev = run(v)
        if ev[0] >= 0.0:
            return accept(v, ev[2])
        if best is None or ev[0] > best[0][0]:
            best = (ev, v, pb.q_worst.copy())
    if best is not None:  # the pushes go on from the best of them
        (worst, cap_i, mc, tau), via, qw = best
        pb.q_worst[:] = qw
    best_w = worst
    stalled = 0
    while not out_of_budget() and pb.iterations < limit:
        new_via = None
        if stalled < STALL and add_row(cap_i, tau, worst, via):
            new_via = _least_norm(rows, via, p.max_step_rad)
        if new_via is not None:
            new_via = np.clip(new_via, via_lo, via_hi)
            if float(np.max(np.abs(new_via - via))) < 1e-6:
                new_via = None  # the joint limits leave no move: next seed
        if new_via is None:
            seeds = state["seeds"]
            while seeds:
                new_via = np.clip(seeds.pop(), via_lo, via_hi)
                if float(np.max(np.abs(new_via - via))) >= 1e-6:
                    break
            else:
                return None
            rows.clear()
            stalled = 0
            best_w = -np.inf
        via = new_via
        worst, cap_i, mc, tau = run(via)
        if worst >= 0.0:
            return accept(via, mc)
        if worst > best_w + 1e-4:
            best_w = worst
            stalled = 0
        else:
            stalled += 1
    return None


class RequirementChecker:
    """The clearance rule of :func:`plan_arm_path` as a per-posture test (e.g. another planner's
    state validity checker): capsule ``i`` at posture ``q`` must keep
    ``max(0, min(clearance_m, base_i - step / 2 + approach_slope * d_i))``, ``d_i`` its witness
    point's displacement from the start (or goal) posture, ``base_i`` as the planner's
    (docs/planning.md#the-requirement). Every point of a path the planner returns keeps it.

    ``RequirementChecker(model, side, shoulder2world, q_start, q_goal, obstacles, params=None)``;
    ``slack(q)`` gives the (3,) clearance minus requirement, ``valid(q)`` whether all are >= 0.
    """

    def __init__(self, model, side, shoulder2world, q_start, q_goal, obstacles, params: PlannerParams | None = None):
        if not isinstance(model, BodyModel):
            raise TypeError(f"model must be an eyehand BodyModel, got {model!r}")
        check_choice("side", side, ("right", "left"))
        sh2w = check_rigid_transform("shoulder2world", shoulder2world)
        q0 = check_finite_array("q_start", q_start, (7,))
        qg = check_finite_array("q_goal", q_goal, (7,))
        if not isinstance(obstacles, Obstacles):
            raise TypeError(f"obstacles must be an eyehand.collision.Obstacles, got {obstacles!r}")
        p = PlannerParams() if params is None else params
        if not isinstance(p, PlannerParams):
            raise TypeError(f"params must be a PlannerParams, got {params!r}")
        pb = _Problem(model, side, sh2w, obstacles, p)
        P0, P1, ends = pb.end_clearances(np.stack([q0, qg]))
        self._pb = pb
        self._ends = (pb.base(ends[0]), pb.base(ends[1]), P0[0], P1[0], P0[1], P1[1])
        self._out = np.empty(3)

    def slack(self, q) -> np.ndarray:
        """(3,) clearance minus requirement of the arm's capsules at posture ``q`` (7,), m."""
        q = check_finite_array("q", q, (7,))
        pb = self._pb
        if pb.empty:
            return np.full(3, np.inf)
        posture_slack(
            q, pb.origins, pb.axes, pb.S, pb.frame, pb.c0, pb.c1, pb.R, *pb.oargs, pb.c, pb.half,
            pb.p.approach_slope, *self._ends, pb.cap, self._out,
        )  # fmt: skip
        return self._out.copy()

    def valid(self, q) -> bool:
        """Every capsule keeps the requirement at posture ``q``."""
        return bool(np.all(self.slack(q) >= 0.0))
