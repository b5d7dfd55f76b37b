"""Planning benchmark: eyehand's posture-based planner against OMPL's RRT-Connect (docs/planning.md).

    python benchmarks/bench_plan.py [--problems N] [--seed S] [--json]

Protocol. ``eyehand.planning.problems.table_top_problems(n, seed)`` (a seated humanoid, a table,
a glass among bottles, behind a box, under a shelf). Both planners get the same start and goal
postures and the same collision checker (``eyehand.collision``, the same obstacles):

- ``eyehand``: ``plan_arm_path`` with the default ``PlannerParams`` (margin 3 cm), executed as its
  ``ArmPath.trajectory`` over ``DURATION_S``;
- ``ompl``: ``RealVectorStateSpace(7)`` with the arm's joint limits, a Python validity checker
  :class:`eyehand.planning.RequirementChecker` on the same capsule clearance: a state is valid when
  each capsule keeps ``max(0, min(margin, base - step / 2 + slope * d))``, the rule every point of
  an eyehand path keeps (its own end allowance where it is closer than the margin, growing with
  the distance moved from the start or goal); RRT-Connect with a ``OMPL_TIME_LIMIT_S`` limit, then
  ``simplifySolution`` (shortcutting and smoothing). OMPL checks the motions between its states at
  its default resolution (1% of the space's extent). Its waypoint path is executed over the same
  duration: arc length in joint space mapped through the minimum-jerk progress ``s(t / T)``.

eyehand's relaxed passes (``PlannerParams.relaxed_fractions``) may return a path with a smaller
margin where the full one finds nothing; ``margins`` counts the returned paths by the margin kept
and ``eyehand_full_margin_where_ompl_succeeded`` gives the share at the full margin.

Each plan is timed alone (``time.perf_counter``). ``success_rate``: a path was returned;
``collision_free_rate``: of all problems, a returned path whose executed trajectory keeps every arm
capsule out of every obstacle (clearance >= 0) at ``N_CHECK`` evenly spaced times, independently of
the planner's own samples; ``path_length_rad``: mean joint-space length of the executed path (from
the same samples); ``max_jerk``: mean over problems of the largest joint jerk (rad/s^3) by third
finite differences of the executed trajectory on a fine time grid.
"""

from __future__ import annotations

import time

import numpy as np

from ..validate import check_int

DURATION_S = 1.0
N_CHECK = 400
N_JERK = 2001
OMPL_TIME_LIMIT_S = 1.0
PLANNERS = ("eyehand", "ompl")


def _executed_clearance(p, Q) -> float:
    from eyehand.collision import arm_capsules, path_clearance

    P0, P1, R = arm_capsules(p.model, p.side, p.shoulder2world, Q)
    return float(np.min(path_clearance(P0, P1, R, p.obstacles)))


def _metrics(p, position_fn) -> tuple[float, float, float]:
    t = np.linspace(0.0, DURATION_S, N_CHECK)
    Q = position_fn(t)
    clr = _executed_clearance(p, Q)
    length = float(np.sum(np.linalg.norm(np.diff(Q, axis=0), axis=1)))
    tj = np.linspace(0.0, DURATION_S, N_JERK)
    h = tj[1] - tj[0]
    J = np.diff(position_fn(tj), n=3, axis=0) / h**3
    return clr, length, float(np.max(np.abs(J)))


def _summary(times_s, ok, free, lengths, jerks) -> dict:
    t = np.asarray(times_s) * 1e6
    ok = np.asarray(ok, bool)
    return {
        "median_us": float(np.median(t)),
        "p99_us": float(np.percentile(t, 99)),
        "success_rate": float(np.mean(ok)),
        "collision_free_rate": float(np.mean(free)),
        "path_length_rad": float(np.mean(np.asarray(lengths)[ok])) if ok.any() else None,
        "max_jerk": float(np.mean(np.asarray(jerks)[ok])) if ok.any() else None,
        "n": int(len(t)),
    }


def _eyehand(problems) -> tuple[dict, list]:
    from eyehand.planning import plan_arm_path

    for p0 in problems[:6]:  # compile (or load the cache) outside the timings
        plan_arm_path(p0.model, p0.side, p0.shoulder2world, p0.q_start, p0.q_goal, p0.obstacles)
    from eyehand.planning import PlannerParams

    r_margin = PlannerParams().clearance_m
    times, ok, free, lengths, jerks, per, full = [], [], [], [], [], [], []
    statuses: dict[str, int] = {}
    margins: dict[str, int] = {}
    for p in problems:
        t0 = time.perf_counter()
        r = plan_arm_path(p.model, p.side, p.shoulder2world, p.q_start, p.q_goal, p.obstacles)
        times.append(time.perf_counter() - t0)
        statuses[r.status] = statuses.get(r.status, 0) + 1
        if r.ok:
            key = f"{100 * r.margin_m:.2g} cm"
            margins[key] = margins.get(key, 0) + 1
            tr = r.trajectory(DURATION_S)
            clr, length, jerk = _metrics(p, tr.position)
            ok.append(True)
            free.append(clr >= 0.0)
            lengths.append(length)
            jerks.append(jerk)
        else:
            ok.append(False)
            free.append(False)
            lengths.append(np.nan)
            jerks.append(np.nan)
        per.append(bool(free[-1]))
        full.append(bool(free[-1]) and r.margin_m == r_margin)
    out = _summary(times, ok, free, lengths, jerks)
    out["statuses"] = statuses
    out["margins"] = margins  # the margin kept by the returned paths (the full one, or a relaxed pass)
    out["full_margin"] = full
    return out, per


def _waypoint_position(W: np.ndarray):
    """position(t) of a waypoint path (m, 7): arc length through the minimum-jerk progress."""
    from eyehand.motion import minimum_jerk_progress

    seg = np.linalg.norm(np.diff(W, axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    total = cum[-1]

    def position(t):
        s = minimum_jerk_progress(np.asarray(t) / DURATION_S)[0] * total
        return np.stack([np.interp(s, cum, W[:, j]) for j in range(W.shape[1])], axis=-1)

    return position


def _ompl(problems, params) -> tuple[dict, list]:
    from ompl import base as ob  # type: ignore[import-untyped]
    from ompl import geometric as og
    from ompl import util as ou

    from eyehand.planning import RequirementChecker

    ou.setLogLevel(ou.LOG_NONE)
    times, ok, free, lengths, jerks, per = [], [], [], [], [], []
    for p in problems:
        chain = p.model.arm_chain(p.side)
        space = ob.RealVectorStateSpace(7)
        bounds = ob.RealVectorBounds(7)
        for j in range(7):
            bounds.setLow(j, float(chain.lower[j]))
            bounds.setHigh(j, float(chain.upper[j]))
        space.setBounds(bounds)
        checker = RequirementChecker(p.model, p.side, p.shoulder2world, p.q_start, p.q_goal, p.obstacles, params)
        q = np.empty(7)

        def valid(state, checker=checker, q=q):
            for i in range(7):
                q[i] = state[i]
            return checker.valid(q)

        ss = og.SimpleSetup(space)
        ss.setStateValidityChecker(valid)
        start, goal = space.allocState(), space.allocState()
        for j in range(7):
            start[j] = float(p.q_start[j])
            goal[j] = float(p.q_goal[j])
        ss.setStartAndGoalStates(start, goal)
        ss.setPlanner(og.RRTConnect(ss.getSpaceInformation()))
        t0 = time.perf_counter()
        solved = ss.solve(OMPL_TIME_LIMIT_S)
        exact = bool(solved) and ss.haveExactSolutionPath()
        if exact:
            ss.simplifySolution()
        times.append(time.perf_counter() - t0)
        if exact:
            path = ss.getSolutionPath()
            W = np.array([[path.getState(k)[j] for j in range(7)] for k in range(path.getStateCount())])
            clr, length, jerk = _metrics(p, _waypoint_position(W))
            ok.append(True)
            free.append(clr >= 0.0)
            lengths.append(length)
            jerks.append(jerk)
        else:
            ok.append(False)
            free.append(False)
            lengths.append(np.nan)
            jerks.append(np.nan)
        per.append(bool(ok[-1]))
    return _summary(times, ok, free, lengths, jerks), per


def run(n_problems: int = 500, seed: int = 0, planners=PLANNERS, n_targets: int | None = None) -> dict:
    """Run the benchmark; ``n_targets`` is an alias of ``n_problems`` (the CLI's ``--targets``).

    Returns ``{"planners": {"eyehand": {...}, "ompl": {...}}, "ratios": {"ompl_over_eyehand"},
    "eyehand_free_where_ompl_succeeded", "n_problems", "dropped", "seed", ...}``; a missing OMPL
    gives ``{"error": ...}`` for it.
    """
    from eyehand.planning import PlannerParams
    from eyehand.planning.problems import table_top_problems

    if n_targets is not None:
        n_problems = n_targets
    n_problems = check_int("n_problems", n_problems, minimum=1)
    unknown = [s for s in planners if s not in PLANNERS]
    if unknown:
        raise ValueError(f"unknown planners {unknown!r}; known: {PLANNERS}")
    ps = table_top_problems(n_problems, seed)
    problems = list(ps)
    out: dict = {
        "n_problems": len(problems),
        "dropped": ps.dropped,
        "dropped_by_kind": ps.dropped_by_kind,
        "clutter_redrawn": ps.clutter_redrawn,
        "seed": int(seed),
        "duration_s": DURATION_S,
        "clearance_m": PlannerParams().clearance_m,
        "kinds": {k: sum(p.kind == k for p in problems) for k in ("bottles", "box", "shelf")},
        "planners": {},
    }
    per = {}
    for name in planners:
        if name == "eyehand":
            out["planners"][name], per[name] = _eyehand(problems)
        else:
            try:
                out["planners"][name], per[name] = _ompl(problems, PlannerParams())
            except ImportError as exc:
                out["planners"][name] = {"error": f"OMPL is not importable ({type(exc).__name__}: {exc}); skipped"}
    e, o = out["planners"].get("eyehand", {}), out["planners"].get("ompl", {})
    out["ratios"] = {}
    if "median_us" in e and "median_us" in o:
        out["ratios"]["ompl_over_eyehand"] = o["median_us"] / e["median_us"]
    if "eyehand" in per and "ompl" in per:
        both = [a for a, b in zip(per["eyehand"], per["ompl"]) if b]
        out["eyehand_free_where_ompl_succeeded"] = float(np.mean(both)) if both else None
        fm = out["planners"]["eyehand"].pop("full_margin")
        both_full = [a for a, b in zip(fm, per["ompl"]) if b]
        out["eyehand_full_margin_where_ompl_succeeded"] = float(np.mean(both_full)) if both_full else None
        out["ompl_failed_eyehand_succeeded"] = int(sum(a and not b for a, b in zip(per["eyehand"], per["ompl"])))
    out["planners"].get("eyehand", {}).pop("full_margin", None)
    return out


def format_table(res: dict) -> str:
    rows = [
        f"plan benchmark: {res['n_problems']} table-top problems (seed {res['seed']}, {res['dropped']} dropped: goal "
        f"in collision for every swivel: {res.get('dropped_by_kind')}), margin {100 * res['clearance_m']:.0f} cm, executed over {res['duration_s']} s",
        f"{'planner':<8} {'median us':>10} {'p99 us':>10} {'success':>8} {'coll-free':>9} {'length rad':>10} {'max jerk':>10}",
    ]
    for name, r in res["planners"].items():
        if "error" in r:
            rows.append(f"{name:<8} {r['error']}")
            continue
        ln = "-" if r["path_length_rad"] is None else f"{r['path_length_rad']:.3f}"
        mj = "-" if r["max_jerk"] is None else f"{r['max_jerk']:.0f}"
        rows.append(
            f"{name:<8} {r['median_us']:>10.0f} {r['p99_us']:>10.0f} {100 * r['success_rate']:>7.1f}% "
            f"{100 * r['collision_free_rate']:>8.1f}% {ln:>10} {mj:>10}"
        )
    if "statuses" in res["planners"].get("eyehand", {}):
        rows.append(f"  eyehand statuses: {res['planners']['eyehand']['statuses']}")
        rows.append(f"  eyehand margins kept mid-movement: {res['planners']['eyehand'].get('margins')}")
    for k, v in res.get("ratios", {}).items():
        rows.append(f"  {k.replace('_over_', ' / ')} median time: {v:.1f}x")
    if res.get("eyehand_free_where_ompl_succeeded") is not None:
        rows.append(
            f"  eyehand collision-free where OMPL succeeded: {100 * res['eyehand_free_where_ompl_succeeded']:.1f}%"
            f" (at the full margin: {100 * res['eyehand_full_margin_where_ompl_succeeded']:.1f}%); eyehand found a"
            f" path where OMPL did not: {res['ompl_failed_eyehand_succeeded']}"
        )
    return "\n".join(rows)
