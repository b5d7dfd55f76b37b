"""Gaze controller: timing, head share, VOR, limits (docs/model.md#human-data "Saccades", "Eye and head")."""

import math

import numpy as np
import pytest

from eyehand.behaviour.gaze import (
    GazeController,
    GazeParams,
    GazePhase,
    allocate_gaze,
    head_delay,
    head_involvement,
    look_at_point,
    look_direction,
    saccade_duration,
)
from eyehand.body import eye2world, forward_kinematics, place, posture
from eyehand.transforms import heading2world

DEG = math.pi / 180.0
GAZE_JOINTS = ("spine_yaw", "neck_yaw", "neck_pitch", "eye_yaw_r", "eye_yaw_l", "eye_pitch_r", "eye_pitch_l")


def run_shift(body, target, *, q=None, root=None, t_end=1.5, dt=0.001, params=None):
    """Request ``target`` at t = 0 from rest and tick until ``t_end``; returns a record."""
    q = posture(body, "standing") if q is None else q
    root = place(body, (0.0, 0.0)) if root is None else root
    g = GazeController(body) if params is None else GazeController(body, params)
    g.update(0.0, q, root)
    g.request(target, 0.0)
    ts = np.arange(0.0, t_end + dt / 2, dt)
    Q, err, sight = [], [], []
    for t in ts:
        Q.append(g.update(t, q))
        err.append(np.nan if g.gaze_error is None else g.gaze_error)
        sight.append(g.gaze_direction)
    return g, ts, np.array(Q), np.array(err), np.array(sight)


def j(body, Q, name):
    return Q[:, body.index(name)]


def head_azimuth(body, Q):
    return j(body, Q, "spine_yaw") + j(body, Q, "neck_yaw")


# --- pure timing functions against the human data -------------------------------------------------
def test_timing_functions_reproduce_the_human_data():
    assert saccade_duration(50 * DEG) == pytest.approx(0.131, abs=1e-12)  # 2.2 * 50 + 21 ms
    assert saccade_duration(10 * DEG) == pytest.approx(0.043, abs=1e-12)
    assert head_delay(10 * DEG) == pytest.approx(0.139)
    assert head_delay(40 * DEG) == pytest.approx(0.050)
    assert head_delay(25 * DEG) == pytest.approx(0.5 * (0.139 + 0.050))
    assert head_delay(80 * DEG) == pytest.approx(0.050)  # held beyond the data
    assert head_involvement(5 * DEG) == 0.0 and head_involvement(40 * DEG) == 1.0
    assert 0.0 < head_involvement(20 * DEG) < 1.0


def test_allocation_shares_and_limits(body):
    g = GazeController(body)
    lim = g.limits
    spine, neck, pitch = allocate_gaze(60 * DEG, 0.0, 60 * DEG, 0.0, 0.0, lim)
    assert (spine + neck) / (60 * DEG) == pytest.approx(0.69)
    _, _, up = allocate_gaze(0.0, 30 * DEG, 30 * DEG, 0.0, 0.0, lim)
    _, _, down = allocate_gaze(0.0, -30 * DEG, 30 * DEG, 0.0, 0.0, lim)
    assert up == pytest.approx(0.52 * 30 * DEG) and down == pytest.approx(-0.08 * 30 * DEG)
    # small shift: the head stays where it is
    assert np.array_equal(allocate_gaze(8 * DEG, 0.0, 8 * DEG, 0.0, 0.0, lim), [0.0, 0.0, 0.0])
    # behind: neck at its limit, spine_yaw takes the rest, all clamped
    spine, neck, pitch = allocate_gaze(math.pi, 0.0, math.pi, 0.0, 0.0, lim)
    assert neck == pytest.approx(lim.neck_yaw[1]) and spine == pytest.approx(lim.spine_yaw[1])


# --- the controller -----------------------------------------------------------------------------
def test_head_share_of_a_60_degree_azimuth_shift(body):
    g, ts, Q, err, _ = run_shift(body, look_direction(60 * DEG, 0.0, "world"))
    assert g.settled and g.phase is GazePhase.FIXATING
    share = head_azimuth(body, Q)[-1] / (60 * DEG)
    assert 0.6 <= share <= 0.8
    assert err[-1] < 1e-9
    np.testing.assert_allclose(j(body, Q, "eye_yaw_r")[-1] + head_azimuth(body, Q)[-1], 60 * DEG, atol=1e-9)


def test_eye_moves_first_then_the_head(body):
    g, ts, Q, _, _ = run_shift(body, look_direction(40 * DEG, 0.0, "world"))
    p = g.plan
    eye = j(body, Q, "eye_yaw_r")
    head = head_azimuth(body, Q)
    assert p.t_onset == pytest.approx(0.200)  # the default latency
    assert p.t_head_start == pytest.approx(p.t_onset + 0.050)  # 50 ms at 40 deg
    before = ts < p.t_onset
    assert np.all(eye[before] == 0.0) and np.all(head[before] == 0.0)
    eye_start = ts[np.argmax(eye != 0.0)]
    head_start = ts[np.argmax(head != 0.0)]
    assert p.t_onset <= eye_start < p.t_onset + 0.002
    assert p.t_head_start <= head_start < p.t_head_start + 0.002
    assert head_start - eye_start > 0.040


def test_head_has_covered_about_13_percent_when_the_eye_lands_on_a_50_degree_target(body):
    g, ts, Q, _, _ = run_shift(body, look_direction(50 * DEG, 0.0, "world"))
    p = g.plan
    assert p.saccade_duration == pytest.approx(0.131)
    head = head_azimuth(body, Q)
    k = np.searchsorted(ts, p.t_saccade_end)
    frac = head[k] / head[-1]
    assert 0.05 < frac < 0.25
    # head movement time within the design range, on a minimum-jerk profile
    assert 0.3 <= p.head_duration <= 0.6


def test_vor_keeps_gaze_on_target_while_the_head_finishes(body):
    g, ts, Q, err, _ = run_shift(body, look_direction(40 * DEG, 0.0, "world"))
    p = g.plan
    during = (ts >= p.t_saccade_end) & (ts <= p.t_head_end)
    head = head_azimuth(body, Q)
    eye = j(body, Q, "eye_yaw_r")
    assert head[during].max() - head[during].min() > 20 * DEG  # the head really moves meanwhile
    assert err[during].max() < 1e-9
    assert np.all(np.diff(eye[during]) <= 1e-12)  # the eye counter-rotates
    # larger shift: the eye meets its limit, then gaze reaches the target and stays there
    g, ts, Q, err, _ = run_shift(body, look_direction(60 * DEG, 0.0, "world"))
    on = np.argmax(err < 1e-6)
    assert ts[on] >= g.plan.t_saccade_end - 1e-9
    assert err[on:].max() < 1e-6


def test_gaze_follows_a_near_point_and_matches_forward_kinematics(body, rng):
    root = place(body, (0.3, -0.2), 0.4, "seated")
    q = posture(body, "seated")
    q[body.index("spine_flexion")] = 15 * DEG  # leaning, rolled head: read from q every tick
    q[body.index("neck_roll")] = -8 * DEG
    F = forward_kinematics(body, q, root)
    c = eye2world(body, F)[:3, 3]
    p_glass = c + root[:3, :3] @ np.array([0.25, 0.45, -0.35])
    g, ts, Q, err, sight = run_shift(body, look_at_point(p_glass), q=q, root=root)
    assert err[-1] < 1e-9
    for k in rng.integers(0, len(ts), 25).tolist() + [len(ts) - 1]:
        V = eye2world(body, forward_kinematics(body, Q[k], root))
        np.testing.assert_allclose(V[:3, 1], sight[k], atol=1e-12)
    V = eye2world(body, forward_kinematics(body, Q[-1], root))
    d = p_glass - V[:3, 3]
    assert np.linalg.norm(np.cross(V[:3, 1], d)) / np.linalg.norm(d) < 1e-9  # the line hits the glass
    others = [i for i, n in enumerate(body.joint_names) if n not in GAZE_JOINTS]
    assert np.array_equal(Q[:, others], np.repeat(q[None, others], len(ts), axis=0))


def test_small_shift_moves_only_the_eyes(body):
    g, ts, Q, err, _ = run_shift(body, look_direction(8 * DEG, -3 * DEG, "world"), t_end=0.6)
    for name in ("spine_yaw", "neck_yaw", "neck_pitch"):
        assert not j(body, Q, name).any()
    assert err[-1] < 1e-9 and g.settled
    assert g.plan.t_end == pytest.approx(g.plan.t_saccade_end)


def test_target_behind_uses_spine_yaw_and_clamps_without_nan(body):
    root = place(body, (0.0, 0.0))
    c = eye2world(body, forward_kinematics(body, posture(body, "standing"), root))[:3, 3]
    behind = c + np.array([0.05, -3.0, 0.0])
    g, ts, Q, err, sight = run_shift(body, look_at_point(behind), root=root)
    active = ts >= g.plan.t_onset  # before the onset there is no target (gaze_error None)
    assert np.all(np.isfinite(Q)) and np.all(np.isfinite(err[active])) and np.all(np.isfinite(sight))
    spine = j(body, Q, "spine_yaw")
    assert abs(spine[-1]) > 10 * DEG
    lo, hi = body.lower, body.upper
    assert np.all(Q >= lo - 1e-12) and np.all(Q <= hi + 1e-12)
    assert abs(j(body, Q, "neck_yaw")[-1]) == pytest.approx(body.limits("neck_yaw")[1])
    # the gaze turned as far as the joints allow: the remaining error is what lies beyond them
    reach = sum(body.limits(n)[1] for n in ("spine_yaw", "neck_yaw", "eye_yaw_r"))
    assert err[-1] == pytest.approx(math.pi - reach, abs=3 * DEG)


@pytest.mark.parametrize("frame", ["world", "chest"])
@pytest.mark.parametrize("elevation", [math.pi / 2, -math.pi / 2])
def test_straight_up_or_down_is_reached_with_neck_pitch_and_eyes(body, frame, elevation):
    g, ts, Q, err, sight = run_shift(body, look_direction(0.0, elevation, frame))
    assert np.all(np.isfinite(Q)) and np.all(Q >= body.lower - 1e-12) and np.all(Q <= body.upper + 1e-12)
    lo, hi = body.limits("neck_pitch")
    e_lo, e_hi = body.limits("eye_pitch_r")
    reach = hi + e_hi if elevation > 0 else -(lo + e_lo)
    assert err[-1] == pytest.approx(max(0.0, math.pi / 2 - reach), abs=1e-9)


def test_limits_never_exceeded_for_random_targets(body, rng):
    q = posture(body, "standing")
    root = heading2world((0.0, 0.0, body.dims["hip_height"]), 0.7)
    g = GazeController(body)
    t = 0.0
    g.update(t, q, root)
    for _ in range(12):
        d = rng.normal(size=3)
        target = look_at_point(root[:3, 3] + 3.0 * d / np.linalg.norm(d))
        g.request(target, t)
        for _ in range(rng.integers(150, 700)):  # often re-targeted mid-shift
            t += 0.002
            qn = g.update(t, q)
            assert np.all(np.isfinite(qn))
            assert np.all(qn >= body.lower - 1e-12) and np.all(qn <= body.upper + 1e-12)


def test_retarget_mid_shift_keeps_the_head_continuous(body):
    g = GazeController(body)
    q = posture(body, "standing")
    g.update(0.0, q, place(body, (0.0, 0.0)))
    g.request(look_direction(60 * DEG, 0.0, "world"), 0.0)
    ts = np.arange(0.0, 1.6, 0.001)
    H = []
    for t in ts:
        if abs(t - 0.25) < 1e-9:  # onset 0.45 s: the first head movement (0.25-0.57 s) is under way
            g.request(look_direction(-50 * DEG, 10 * DEG, "world"), t)
        H.append(g.update(t, q)[[body.index("neck_yaw"), body.index("neck_pitch")]])
    H = np.array(H)
    v = np.diff(H, axis=0) / 0.001
    p = g.plan
    assert p.t_request == pytest.approx(0.25)
    k = int(round(p.t_head_start / 0.001))
    assert abs(v[k - 1, 0]) > 0.5  # the head was moving when the new shift took it over
    dv = np.diff(v, axis=0)  # velocity change per tick: smooth (acceleration-continuous) at the switch
    assert np.abs(np.diff(dv[k - 5 : k + 5], axis=0)).max() < 0.01
    assert np.abs(dv).max() < 0.1  # and no jump anywhere (a jump would be of the order of v itself)
    assert g.settled and g.gaze_error < 1e-9


def test_vor_holds_the_target_while_the_body_turns(body):
    g = GazeController(body)
    q = posture(body, "standing")
    g.update(0.0, q, place(body, (0.0, 0.0)))
    p = np.array([1.0, 2.5, 1.4])
    g.request(look_at_point(p), 0.0)
    for t in np.arange(0.0, 1.0, 0.01):
        g.update(t, q)
    assert g.settled
    for k, t in enumerate(np.arange(1.0, 1.5, 0.01)):
        g.update(t, q, place(body, (0.01 * k, 0.0), heading=0.004 * k))
        assert g.gaze_error < 1e-9


def test_chest_direction_resolves_with_the_heading(body):
    heading = 0.6
    root = place(body, (1.0, 2.0), heading)
    g, _, _, err, sight = run_shift(body, look_direction(30 * DEG, 10 * DEG, "chest"), root=root)
    expected = heading2world((0, 0, 0), heading)[:3, :3] @ np.array(
        [math.cos(10 * DEG) * math.sin(30 * DEG), math.cos(10 * DEG) * math.cos(30 * DEG), math.sin(10 * DEG)]
    )
    np.testing.assert_allclose(sight[-1], expected, atol=1e-9)
    assert err[-1] < 1e-9


def test_latency_is_a_parameter(body):
    g, ts, Q, _, _ = run_shift(body, look_direction(30 * DEG, 0.0, "world"), params=GazeParams(latency=0.12))
    eye = j(body, Q, "eye_yaw_r")
    assert ts[np.argmax(eye != 0.0)] == pytest.approx(0.121, abs=1.5e-3)


def test_deterministic(body):
    a = run_shift(body, look_at_point((0.7, 1.2, 1.0)), dt=0.003)
    b = run_shift(body, look_at_point((0.7, 1.2, 1.0)), dt=0.003)
    for u, w in zip(a[1:], b[1:]):
        assert np.array_equal(u, w, equal_nan=True)


def test_idle_passes_q_through(body, rng):
    g = GazeController(body)
    q = rng.uniform(body.lower, body.upper)
    for a, b in (("eye_yaw_l", "eye_yaw_r"), ("eye_pitch_l", "eye_pitch_r")):
        q[body.index(a)] = q[body.index(b)]  # no vergence, as the controller drives them
    out = g.update(0.0, q)
    assert np.array_equal(out, q) and out is not q
    assert g.settled and g.phase is GazePhase.IDLE and g.gaze_error is None
    V = eye2world(body, forward_kinematics(body, q))
    np.testing.assert_allclose(g.gaze_direction, V[:3, 1], atol=1e-12)


def test_line_of_sight_matches_full_body_fk_mid_shift(body):
    """The controller's own chain walk (a jitted kernel) against the body's forward kinematics:
    over seeded random postures, placements and targets, at ticks before, during and after each
    shift, its line of sight and eye position are those of ``eye2world`` of the posture it wrote."""
    rng = np.random.default_rng(11)
    checked = 0
    for trial in range(12):
        q = rng.uniform(0.5 * body.lower, 0.5 * body.upper)
        for a, b in (("eye_yaw_l", "eye_yaw_r"), ("eye_pitch_l", "eye_pitch_r")):
            q[body.index(a)] = q[body.index(b)]
        root = heading2world((*rng.uniform(-3.0, 3.0, 2), 0.0), float(rng.uniform(-math.pi, math.pi)))
        g = GazeController(body)
        g.update(0.0, q, root)
        g.request(look_at_point(root[:3, 3] + rng.uniform(-1.0, 1.0, 3) + (0.0, 0.0, 1.2)), 0.0)
        for t in (0.1, 0.25, 0.3, 0.4, 0.6, 1.2):
            out = g.update(t, q, root)
            V = eye2world(body, forward_kinematics(body, out, root))
            np.testing.assert_allclose(g.gaze_direction, V[:3, 1], atol=1e-12)
            np.testing.assert_allclose(g.gaze_origin, V[:3, 3], atol=1e-12)
            checked += 1
    assert checked == 72


@pytest.mark.parametrize(
    "call, name",
    [
        (lambda g: g.request((0.0, np.nan, 1.0), 0.0), "p_in_world"),
        (lambda g: g.request((0.0, 1.0), 0.0), "p_in_world"),
        (lambda g: g.request(look_at_point((0, 1, 1)), np.inf), "t_now"),
        (lambda g: look_direction(0.1, 2.0), "elevation"),
        (lambda g: look_direction(np.nan, 0.0), "azimuth"),
        (lambda g: look_direction(0.1, 0.0, frame="head"), "frame"),
        (lambda g: g.update(0.0, np.zeros(3)), "q"),
        (lambda g: g.update(np.nan, np.zeros(g.model.n_dof)), "t"),
        (lambda g: (g.update(1.0, np.zeros(g.model.n_dof)), g.update(0.5, np.zeros(g.model.n_dof))), "backwards"),
        (lambda g: g.update(0.0, np.zeros(g.model.n_dof), root2world=np.ones((4, 4))), "root2world"),
        (lambda g: GazeParams(latency=-0.1), "latency"),
        (lambda g: GazeParams(head_share_azimuth=1.5), "head_share_azimuth"),
    ],
)
def test_bad_input_raises_value_error_naming_the_value(body, call, name):
    with pytest.raises(ValueError, match=name):
        call(GazeController(body))


def test_settled_is_the_phase_idle_or_fixating(body):
    """``settled`` (worked out without the phase enum) agrees with ``phase`` over seeded shifts
    requested at random times, some before the last one has landed."""
    rng = np.random.default_rng(8)
    q = posture(body, "seated")
    root = place(body, [0.0, 0.0], 0.0, "seated")
    g = GazeController(body)
    assert g.settled == (g.phase in (GazePhase.IDLE, GazePhase.FIXATING))  # before any update
    t = 0.0
    q = g.update(t, q, root)
    seen = set()
    for _ in range(600):
        if rng.random() < 0.03:
            p = np.array([rng.uniform(-1, 1), rng.uniform(0.3, 1.5), rng.uniform(0.2, 1.6)])
            g.look_at_point(p, t)
        t += float(rng.choice([0.001, 0.01, 0.03]))
        q = g.update(t, q)
        seen.add(g.phase)
        assert g.settled == (g.phase in (GazePhase.IDLE, GazePhase.FIXATING)), (t, g.phase)
    assert {GazePhase.LATENT, GazePhase.SACCADE, GazePhase.FIXATING} <= seen
