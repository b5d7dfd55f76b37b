"""The posture-based planner (eyehand.planning) and the bounce trajectory (eyehand.motion.ViaTrajectory)."""

import numpy as np
import pytest

from eyehand.body import build_humanoid, forward_kinematics, place, posture, shoulder2world
from eyehand.collision import Obstacles, arm_capsules, path_clearance
from eyehand.motion import Trajectory, ViaTrajectory
from eyehand.planning import PlannerParams, plan_arm_path, swivel_goals
from eyehand.scene import Scene
from eyehand.transforms import transform


@pytest.fixture(scope="module")
def arm():
    m = build_humanoid(1.75)
    q = posture(m, "seated")
    F = forward_kinematics(m, q, place(m, (0.0, 0.0), 0.0, "seated"))
    sh = shoulder2world(m, F, "right")
    c = m.arm_chain("right")
    q0 = q[c.joint_indices].copy()
    qg = q0 + np.array([0.6, 0.1, 0.0, -0.5, 0.0, 0.0, 0.0])
    return m, sh, q0, np.clip(qg, c.lower, c.upper)


def _dense_clearance(m, sh, traj, obs, n=400):
    Q = traj.position(np.linspace(traj.t0, traj.t_end, n))
    P0, P1, R = arm_capsules(m, "right", sh, Q)
    return path_clearance(P0, P1, R, obs)


def test_via_trajectory_state_and_rest():
    rng = np.random.default_rng(3)
    for _ in range(20):
        s, g, v, a, via = (rng.normal(size=7) for _ in range(5))
        T, t0 = rng.uniform(0.3, 2.0), rng.uniform(-1, 1)
        tr = ViaTrajectory(s, g, T, t0=t0, velocity=v, acceleration=a, via=via)
        q, qd, qdd = tr.sample(t0 + 1e-9)
        assert np.allclose(q, s, atol=1e-6) and np.allclose(qd, v, atol=1e-5) and np.allclose(qdd, a, atol=1e-3)
        q, qd, qdd = tr.sample(tr.t_end - 1e-9)
        assert np.allclose(q, g, atol=1e-6) and np.allclose(qd, 0, atol=1e-5) and np.allclose(qdd, 0, atol=1e-3)
        ts = np.linspace(t0 - 0.1, tr.t_end + 0.1, 37)
        assert np.allclose(np.array([tr.position_at(t) for t in ts]), tr.sample(ts)[0], atol=1e-12)
        mid = tr.position(t0 + T / 2)
        assert np.allclose(mid, Trajectory(s, g, T, t0=t0, velocity=v, acceleration=a).position(t0 + T / 2) + via)
        # velocity and acceleration are the derivatives of position (finite differences)
        t, h = t0 + 0.37 * T, 1e-6
        assert np.allclose((tr.position(t + h) - tr.position(t - h)) / (2 * h), tr.sample(t)[1], atol=1e-4)
        r = tr.retarget(t0 + 0.4 * T, g + 0.1, 0.5, via=via * 0.5)
        assert np.allclose(r.sample(t0 + 0.4 * T)[1], tr.sample(t0 + 0.4 * T)[1], atol=1e-9)


def test_straight_when_nothing_is_in_the_way(arm):
    m, sh, q0, qg = arm
    r = plan_arm_path(m, "right", sh, q0, qg, Obstacles.empty())
    assert r.status == "straight" and r.via is None
    tr = r.trajectory(0.8, t0=1.0)
    ref = Trajectory(q0, qg, 0.8, t0=1.0)
    ts = np.linspace(0.9, 1.9, 50)
    assert np.array_equal(tr.sample(ts)[0], ref.sample(ts)[0])


def _box_case(arm):
    m, sh, q0, qg = arm
    P0, P1, _ = arm_capsules(m, "right", sh, np.stack([q0, qg]))
    mid_hand = 0.5 * (P1[0, 2] + P1[1, 2])  # hand capsule tips at start and goal
    sc = Scene()
    sc.add_box((0.06, 0.06, 0.06), transform(t=mid_hand), name="box")
    return Obstacles.from_scene(sc)


def test_via_around_a_box_keeps_the_margin(arm):
    m, sh, q0, qg = arm
    obs = _box_case(arm)
    p = PlannerParams(max_iterations=80)
    r = plan_arm_path(m, "right", sh, q0, qg, obs, p)
    assert r.status == "via", r
    assert r.margin_m == p.clearance_m  # found at the full margin
    clr = _dense_clearance(m, sh, r.trajectory(1.0), obs, n=2001)
    tau = np.linspace(0.0, 1.0, 2001)
    middle = (tau >= 0.4) & (tau <= 0.6)
    assert clr[middle].min() >= p.clearance_m - 1e-9  # the margin, away from the end postures
    assert clr.min() >= 0.0  # and no penetration anywhere
    r2 = plan_arm_path(m, "right", sh, q0, qg, obs, p)
    assert np.array_equal(r.via, r2.via)  # deterministic


def test_enclosed_goal_ends_with_a_status(arm):
    m, sh, q0, qg = arm
    P0, P1, _ = arm_capsules(m, "right", sh, qg)
    sc = Scene()
    sc.add_sphere(0.25, transform(t=P1[2]), name="shell")
    r = plan_arm_path(m, "right", sh, q0, qg, Obstacles.from_scene(sc), PlannerParams(max_iterations=10))
    assert r.status in ("goal_in_collision", "no_path")
    assert r.iterations <= 10


def test_swivel_keeps_the_hand(arm):
    from eyehand.body import arm_forward_kinematics

    m, sh, q0, qg = arm
    c = m.arm_chain("right")
    S = swivel_goals(m, "right", qg, np.radians([-30, -10, 10, 30]))
    assert len(S) >= 1
    F0 = arm_forward_kinematics(c, qg)[7]
    for q in S:
        assert np.allclose(arm_forward_kinematics(c, q)[7], F0, atol=1e-9)
        assert np.all(q >= c.lower) and np.all(q <= c.upper)


def test_swivel_goals_name_the_angles_they_kept(arm):
    """Each kept angle's posture is that angle's own swivel goal, bit for bit, and the angles left
    out have none (seeded goals spread over the reachable space, so some angles leave the limits)."""
    from eyehand.planning.swivel import swivel_goals_with_angles

    m, sh, q0, qg = arm
    c = m.arm_chain("right")
    rng = np.random.default_rng(4)
    angles = np.radians([-80, -60, -40, -20, 20, 40, 60, 80])
    n_dropped = 0
    for _ in range(40):
        q = c.lower + rng.uniform(0.1, 0.9, 7) * (c.upper - c.lower)
        S, kept = swivel_goals_with_angles(m, "right", q, angles)
        assert len(S) == len(kept)
        one_by_one = [(float(a), swivel_goals(m, "right", q, [a])) for a in angles]
        assert kept == [a for a, r in one_by_one if len(r)]
        for row, (a, r) in zip(S, [(a, r) for a, r in one_by_one if len(r)]):
            assert np.array_equal(row, r[0])
        assert np.array_equal(S, swivel_goals(m, "right", q, angles))
        n_dropped += len(angles) - len(kept)
    assert n_dropped > 0


def test_bad_input(arm):
    m, sh, q0, qg = arm
    with pytest.raises(ValueError, match="clearance_m"):
        PlannerParams(clearance_m=-1.0)
    with pytest.raises(ValueError, match="q_start"):
        plan_arm_path(m, "right", sh, [np.nan] * 7, qg, Obstacles.empty())
    with pytest.raises(ValueError, match="side"):
        plan_arm_path(m, "middle", sh, q0, qg, Obstacles.empty())
    with pytest.raises(ValueError, match="duration"):
        plan_arm_path(m, "right", sh, q0, qg, Obstacles.empty(), velocity=np.ones(7))
    with pytest.raises(TypeError, match="obstacles"):
        plan_arm_path(m, "right", sh, q0, qg, None)
    with pytest.raises(ValueError, match="via"):
        ViaTrajectory(np.zeros(7), np.ones(7), 1.0, via=np.ones(3))


def test_start_resting_on_the_table_with_the_default_margin(arm):
    """A forearm resting 2 mm above the table top leaves it with the default parameters (the
    requirement near the start grows from its own clearance with the distance moved)."""
    m, sh, q0, qg = arm
    P0, P1, R = arm_capsules(m, "right", sh, q0)
    low = float(np.min(np.minimum(P0[:, 2], P1[:, 2]) - R))  # the arm's lowest point (at the elbow)
    near_y = float(min(P0[1, 1], P1[1, 1])) - 0.05  # the table's near edge, behind the elbow
    sc = Scene()
    sc.add_box((1.4, 0.8, 0.04), transform(t=(0.0, near_y + 0.4, low - 0.002 - 0.02)), name="table")
    obs = Obstacles.from_scene(sc)
    ends = path_clearance(*arm_capsules(m, "right", sh, np.stack([q0, qg])), obs)
    assert 0.0 < ends[0].min() < 0.0025 and ends[1].min() >= 0.0
    p = PlannerParams()
    r = plan_arm_path(m, "right", sh, q0, qg, obs, p)
    assert r.ok, r
    # the full margin and departure slope find nothing here; a relaxed pass does (reported)
    assert any(r.margin_m == pytest.approx(f * p.clearance_m) for f in p.relaxed_fractions)
    clr = _dense_clearance(m, sh, r.trajectory(1.0), obs, n=2001)
    assert clr.min() >= 0.0
    assert clr[900:1100].min() >= r.margin_m - 1e-9  # the margin kept, mid-movement
    strict = plan_arm_path(m, "right", sh, q0, qg, obs, PlannerParams(relaxed_fractions=()))
    assert strict.status == "no_path" and strict.margin_m == p.clearance_m


@pytest.fixture(scope="module")
def bench_problems():
    from eyehand.planning.problems import table_top_problems

    return table_top_problems(12, 3)


def test_problem_generator_balances_the_kinds(bench_problems):
    ps = bench_problems
    kinds = [p.kind for p in ps]
    assert all(kinds.count(k) == 4 for k in ("bottles", "box", "shelf"))
    assert ps.dropped == sum(ps.dropped_by_kind.values())
    for p in ps:  # the start is clear and the goal posture does not penetrate (or a swivel of it)
        P0, P1, R = arm_capsules(p.model, p.side, p.shoulder2world, p.q_start)
        assert path_clearance(P0, P1, R, p.obstacles).min() >= 0.0


def test_requirement_checker_bounds_and_ends(bench_problems):
    from eyehand.planning import RequirementChecker

    p = bench_problems[0]
    c = PlannerParams().clearance_m
    ck = RequirementChecker(p.model, p.side, p.shoulder2world, p.q_start, p.q_goal, p.obstacles)
    assert ck.valid(p.q_start) and ck.valid(p.q_goal)  # the end postures keep their own allowance
    chain = p.model.arm_chain(p.side)
    rng = np.random.default_rng(0)
    for _ in range(50):  # 0 <= requirement <= margin, against the independent clearance query
        q = rng.uniform(chain.lower, chain.upper)
        clr = path_clearance(*arm_capsules(p.model, p.side, p.shoulder2world, q), p.obstacles)[0]
        s = ck.slack(q)
        near = clr < 0.12  # the checker's clearance is exact up to its cap (the margin plus 8 steps)
        assert np.all(s[near] <= clr[near] + 1e-9) and np.all(s[near] >= clr[near] - c - 1e-9)
    with pytest.raises(ValueError, match="q"):
        ck.slack(np.full(7, np.nan))


def test_every_point_of_a_plan_keeps_the_checkers_rule(bench_problems):
    """The rule the benchmark gives OMPL is the one eyehand's paths keep, at every point."""
    from dataclasses import replace

    from eyehand.planning import RequirementChecker

    p0 = PlannerParams()
    n_ok = 0
    for p in bench_problems:
        r = plan_arm_path(p.model, p.side, p.shoulder2world, p.q_start, p.q_goal, p.obstacles)
        if not r.ok:
            continue
        n_ok += 1
        f = r.margin_m / p0.clearance_m
        prm = p0 if f == 1.0 else replace(p0, clearance_m=r.margin_m, approach_slope=f * p0.approach_slope)
        ck = RequirementChecker(p.model, p.side, p.shoulder2world, p.q_start, r.goal, p.obstacles, prm)
        Q = r.trajectory(1.0).position(np.linspace(0.0, 1.0, 801))
        assert min(float(ck.slack(q).min()) for q in Q) >= 0.0, p.index
    assert n_ok >= 10


def test_relaxed_fractions_validated():
    with pytest.raises(ValueError, match="relaxed_fractions"):
        PlannerParams(relaxed_fractions=(0.5, 0.7))
    with pytest.raises(ValueError, match="relaxed_fractions"):
        PlannerParams(relaxed_fractions=(1.5,))
    assert PlannerParams(relaxed_fractions=()).relaxed_fractions == ()
