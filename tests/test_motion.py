"""Motion over time: minimum jerk, re-targeting, Fitts' law (docs/model.md#motion-over-time)."""

import numpy as np
import pytest

from eyehand.motion import (
    Trajectory,
    fitts_duration,
    hand_path_in_world,
    minimum_jerk,
    minimum_jerk_progress,
    path_speed,
    straight_line,
)


# --- the rest-to-rest profile --------------------------------------------------------------------
def test_zero_velocity_and_acceleration_at_both_ends(rng):
    x0 = rng.uniform(-1, 1, 7)
    xf = rng.uniform(-1, 1, 7)
    tr = Trajectory(x0, xf, 0.65, t0=1.3)
    q, qd, qdd = tr.sample(np.array([tr.t0, tr.t_end]))
    np.testing.assert_allclose(q[0], x0, atol=1e-15)
    np.testing.assert_allclose(q[1], xf, atol=1e-15)
    np.testing.assert_allclose(qd, 0.0, atol=1e-12)
    np.testing.assert_allclose(qdd, 0.0, atol=1e-12)
    # just inside the ends the velocity is small (cubic onset), not only at the clamp
    _, qd_in, _ = tr.sample(np.array([tr.t0 + 1e-4, tr.t_end - 1e-4]))
    tau = 1e-4 / tr.duration
    assert np.all(np.abs(qd_in) <= 30.0 * tau**2 * np.abs(xf - x0) / tr.duration * (1 + 1e-6))


def test_peak_speed_is_1_875_amplitude_over_duration_at_mid_movement(rng):
    T = 0.8
    x0 = rng.uniform(-2, 2, 5)
    xf = rng.uniform(-2, 2, 5)
    A = np.abs(xf - x0)
    tr = Trajectory(x0, xf, T, t0=0.25)
    _, qd_mid, _ = tr.sample(tr.t0 + T / 2)
    np.testing.assert_allclose(np.abs(qd_mid), 1.875 * A / T, rtol=0, atol=1e-9)
    # and it is the maximum: a fine grid that contains the midpoint peaks there
    t = tr.t0 + np.linspace(0.0, T, 20001)
    _, qd, qdd = tr.sample(t)
    assert np.all(np.argmax(np.abs(qd), axis=0) == 10000)
    np.testing.assert_allclose(qdd[10000], 0.0, atol=1e-9)  # inflection at mid-movement


def test_scalar_profile_matches_the_closed_form():
    tau = np.linspace(0.0, 1.0, 101)
    x, v, a = minimum_jerk(2.0, 5.0, 2.0, 2.0 * tau)
    s, ds, dds = minimum_jerk_progress(tau)
    # independent path: the textbook polynomial
    np.testing.assert_allclose(x, 2.0 + 3.0 * (10 * tau**3 - 15 * tau**4 + 6 * tau**5), atol=1e-13)
    np.testing.assert_allclose(v, 3.0 * ds / 2.0, atol=1e-12)
    np.testing.assert_allclose(a, 3.0 * dds / 4.0, atol=1e-12)


def test_analytic_derivatives_match_finite_differences(rng):
    x0, v0, a0 = rng.normal(size=(3, 4))
    xf = rng.normal(size=4)
    for skew in (0.0, 1.0):
        tr = Trajectory(x0, xf, 0.6, velocity=v0, acceleration=a0, skew=skew)
        t = np.linspace(0.01, 0.59, 40)
        h = 1e-5
        q_p, qd_p, _ = tr.sample(t + h)
        q_m, qd_m, _ = tr.sample(t - h)
        _, qd, qdd = tr.sample(t)
        np.testing.assert_allclose((q_p - q_m) / (2 * h), qd, atol=1e-6)
        np.testing.assert_allclose((qd_p - qd_m) / (2 * h), qdd, atol=1e-4)


def test_rest_to_rest_is_monotone_and_stays_between_start_and_goal(rng, body):
    # joint-space movements between postures inside the limits never leave them
    for _ in range(20):
        q0 = rng.uniform(body.lower, body.upper)
        qf = rng.uniform(body.lower, body.upper)
        tr = Trajectory(q0, qf, rng.uniform(0.3, 1.2))
        Q = tr.position(np.linspace(tr.t0, tr.t_end, 301))
        lo, hi = np.minimum(q0, qf), np.maximum(q0, qf)
        assert np.all(Q >= lo - 1e-12) and np.all(Q <= hi + 1e-12)
        assert np.all(np.diff(Q, axis=0) * np.sign(qf - q0) >= -1e-12)


def test_batch_equals_loop_over_components(rng):
    x0 = rng.normal(size=(3, 7))
    xf = rng.normal(size=(3, 7))
    t = np.linspace(-0.1, 0.9, 57)
    batch = Trajectory(x0, xf, 0.7).sample(t)
    for i in range(3):
        for j in range(7):
            single = Trajectory(x0[i, j], xf[i, j], 0.7).sample(t)
            for b, s in zip(batch, single):
                np.testing.assert_allclose(b[:, i, j], s, atol=1e-15)


def test_clamped_before_start_and_after_end(rng):
    x0 = rng.normal(size=3)
    xf = rng.normal(size=3)
    v0 = rng.normal(size=3)
    tr = Trajectory(x0, xf, 0.5, t0=2.0, velocity=v0)
    q, qd, qdd = tr.sample([2.5, 3.0, 100.0])
    assert np.array_equal(q, np.repeat(xf[None], 3, axis=0))
    assert np.array_equal(qd, np.zeros((3, 3))) and np.array_equal(qdd, np.zeros((3, 3)))
    q, qd, _ = tr.sample(1.0)
    assert np.array_equal(q, x0) and np.array_equal(qd, v0)
    assert tr.done(2.5) and not tr.done(2.4999)
    for t in (1.0, 2.2, 2.6):
        assert np.array_equal(tr.position_at(t), tr.position(t))


def test_sample_is_deterministic(rng):
    x0, xf = rng.normal(size=(2, 30))
    t = rng.uniform(0, 1, 200)
    a = Trajectory(x0, xf, 0.9, skew=0.5).sample(t)
    b = Trajectory(x0.copy(), xf.copy(), 0.9, skew=0.5).sample(t.copy())
    for u, w in zip(a, b):
        assert np.array_equal(u, w)


# --- re-targeting --------------------------------------------------------------------------------
@pytest.mark.parametrize("skew", [0.0, 0.8])
def test_retarget_at_40_percent_is_continuous(rng, skew):
    q0 = rng.uniform(-1, 1, 7)
    qf = rng.uniform(-1, 1, 7)
    new_goal = rng.uniform(-1, 1, 7)
    first = Trajectory(q0, qf, 0.6, t0=0.0, skew=skew)
    t_now = 0.4 * first.duration
    second = first.retarget(t_now, new_goal, 0.5)
    a = first.sample(t_now)
    b = second.sample(t_now)
    for u, w in zip(a, b):
        np.testing.assert_allclose(u, w, atol=1e-12)
    assert np.abs(a[1]).max() > 0.5  # really mid-movement
    # finite differences of the spliced path, either side of the switch
    h = 1e-6

    def spliced(t):
        return first.position(t) if t < t_now else second.position(t)

    v_left = (spliced(t_now - h) - spliced(t_now - 2 * h)) / h
    v_right = (spliced(t_now + 2 * h) - spliced(t_now + h)) / h
    np.testing.assert_allclose(v_left, a[1], atol=1e-4)
    np.testing.assert_allclose(v_right, a[1], atol=1e-4)
    # the new movement ends at rest on the new goal
    q, qd, qdd = second.sample(second.t_end)
    assert np.array_equal(q, new_goal) and not qd.any() and not qdd.any()
    assert second.t_end == pytest.approx(t_now + 0.5)


def test_retraction_is_a_retarget_to_rest(body):
    from eyehand.body import posture

    rest = posture(body, "seated")
    reach = rest.copy()
    reach[body.index("shoulder_flexion_r")] = np.radians(70)
    reach[body.index("elbow_flexion_r")] = np.radians(30)
    tr = Trajectory(rest, reach, 0.7)
    back = tr.retarget(0.5, rest, 0.6)
    q, qd, _ = back.sample(np.array([0.5, back.t_end]))
    np.testing.assert_allclose(qd[0], tr.sample(0.5)[1], atol=1e-12)
    assert np.array_equal(q[1], rest)


def test_retarget_after_the_end_starts_from_rest(rng):
    tr = Trajectory(rng.normal(size=2), rng.normal(size=2), 0.3)
    nxt = tr.retarget(5.0, np.zeros(2), 0.4)
    assert np.array_equal(nxt.start, tr.goal) and not nxt.velocity0.any()


# --- skew ------------------------------------------------------------------------------------------
def test_skew_moves_the_peak_earlier_and_lengthens_the_deceleration():
    t = np.linspace(0.0, 1.0, 10001)
    peaks = []
    for skew in (0.0, 0.5, 1.0, 2.0):
        q, qd, qdd = Trajectory(0.0, 1.0, 1.0, skew=skew).sample(t)
        assert qd.min() >= 0.0  # monotone
        assert abs(qd[0]) < 1e-12 and abs(qd[-1]) < 1e-12 and abs(qdd[-1]) < 1e-12
        np.testing.assert_allclose(np.trapezoid(qd, t), 1.0, atol=1e-6)
        peaks.append(t[np.argmax(qd)])
    assert peaks[0] == pytest.approx(0.5)
    assert all(a > b for a, b in zip(peaks, peaks[1:]))


# --- Fitts' law ----------------------------------------------------------------------------------
def test_fitts_defaults_give_the_methods_reach_time():
    # docs/model.md#motion-over-time: about 0.5-0.8 s for a 40 cm reach to a 4 cm target
    assert 0.5 <= fitts_duration(0.40, 0.04) <= 0.8
    # the range of starting values of docs/model.md#human-data brackets it too
    assert 0.5 <= fitts_duration(0.40, 0.04, a=0.1, b=0.1) <= fitts_duration(0.40, 0.04, a=0.2, b=0.15) <= 0.9


def test_fitts_one_bit_per_doubling_and_vectorised(rng):
    D = rng.uniform(0.05, 0.6, 10)
    W = rng.uniform(0.01, 0.05, 10)
    mt = fitts_duration(D, W, a=0.1, b=0.13)
    np.testing.assert_allclose(fitts_duration(2 * D, W, a=0.1, b=0.13) - mt, 0.13, atol=1e-12)
    np.testing.assert_allclose(fitts_duration(D, W / 2, a=0.1, b=0.13) - mt, 0.13, atol=1e-12)
    assert np.array_equal(mt, [fitts_duration(d, w, a=0.1, b=0.13) for d, w in zip(D, W)])
    assert fitts_duration(0.0, 0.04) == pytest.approx(0.15)  # inside the target: the intercept


# --- bad input -------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "call, name",
    [
        (lambda: Trajectory([0.0, 0.0], [np.nan, 1.0], 0.5), "goal"),
        (lambda: Trajectory([np.inf, 0.0], [1.0, 1.0], 0.5), "start"),
        (lambda: Trajectory([0.0, 0.0], [1.0, 1.0], 0.0), "duration"),
        (lambda: Trajectory([0.0, 0.0], [1.0, 1.0], -0.3), "duration"),
        (lambda: Trajectory([0.0, 0.0], [1.0, 1.0], np.nan), "duration"),
        (lambda: Trajectory([0.0, 0.0], [1.0, 1.0, 2.0], 0.5), "goal"),
        (lambda: Trajectory([0.0, 0.0], [1.0, 1.0], 0.5, velocity=[1.0]), "velocity"),
        (lambda: Trajectory([0.0], [1.0], 0.5, skew=-0.1), "skew"),
        (lambda: Trajectory([0.0], [1.0], 0.5, skew=10.0), "skew"),
        (lambda: Trajectory([0.0], [1.0], 0.5).sample(np.nan), "t"),
        (lambda: Trajectory([0.0], [1.0], 0.5).retarget(0.2, [np.nan], 0.5), "new_goal"),
        (lambda: Trajectory([0.0], [1.0], 0.5).retarget(0.2, [1.0, 2.0], 0.5), "new_goal"),
        (lambda: Trajectory([0.0], [1.0], 0.5).retarget(0.2, [1.0], 0.0), "new_duration"),
        (lambda: fitts_duration(0.4, 0.0), "width"),
        (lambda: fitts_duration(0.4, -0.01), "width"),
        (lambda: fitts_duration(-0.4, 0.04), "distance"),
        (lambda: fitts_duration(np.nan, 0.04), "distance"),
        (lambda: fitts_duration(0.4, 0.04, b=0.0), "b"),
        (lambda: straight_line([0, 0], [1, 1, 1], 0.5), "p_start"),
    ],
)
def test_bad_input_raises_value_error_naming_the_value(call, name):
    with pytest.raises(ValueError, match=name):
        call()


# --- the hand ----------------------------------------------------------------------------------
def test_joint_space_reach_gives_a_bell_shaped_hand_speed(body):
    from eyehand.body import forward_kinematics, place, posture
    from eyehand.body.kinematics import fingertip_in_world

    rest = posture(body, "seated")
    root = place(body, (0.0, 0.0), 0.3, "seated")
    goal = rest.copy()
    for name, deg in (
        ("shoulder_flexion_r", 60),
        ("shoulder_abduction_r", 10),
        ("elbow_flexion_r", 25),
        ("shoulder_rotation_r", 5),
    ):
        goal[body.index(name)] = np.radians(deg)
    T = 0.7
    tr = Trajectory(rest, goal, T)
    t = np.linspace(0.0, T, 701)
    P = hand_path_in_world(body, tr, t, root2world=root)
    # cross-check the helper against the FK of single samples
    for k in (0, 350, 700):
        p = fingertip_in_world(body, forward_kinematics(body, tr.position(t[k]), root), "right")
        np.testing.assert_allclose(P[k], p, atol=1e-12)
    speed = path_speed(P, t)
    peak = int(np.argmax(speed))
    assert speed[0] < 0.01 * speed[peak] and speed[-1] < 0.01 * speed[peak]
    assert 0.35 * T < t[peak] < 0.65 * T
    assert np.all(np.diff(speed[: peak + 1]) >= -1e-9) and np.all(np.diff(speed[peak:]) <= 1e-9)  # one peak
    # the 7-joint form over the arm gives the same path
    idx = body.arm_chain("right").joint_indices
    P7 = hand_path_in_world(body, Trajectory(rest[idx], goal[idx], T), t, root2world=root, q_base=rest)
    np.testing.assert_allclose(P7, P, atol=1e-12)


def test_straight_line_stays_on_the_segment_with_the_minimum_jerk_speed(rng):
    a, b = rng.normal(size=(2, 3))
    T = 0.55
    tr = straight_line(a, b, T)
    t = np.linspace(0.0, T, 551)
    P, V, _ = tr.sample(t)
    u = (b - a) / np.linalg.norm(b - a)
    off = (P - a) - ((P - a) @ u)[:, None] * u
    assert np.abs(off).max() < 1e-12
    speed = np.linalg.norm(V, axis=1)
    assert speed[275] == pytest.approx(1.875 * np.linalg.norm(b - a) / T, abs=1e-9)


def test_per_tick_position_is_numpys_horner_bit_for_bit():
    """``position_at`` (numba loops) against the quintic in numpy, Horner's scheme as the kernels
    document it, exactly; and against ``position`` (the validated, vectorised path) to roundoff;
    over seeded random plain, skewed and via movements of 1-8 joints."""
    from eyehand.motion.profiles import quintic_coefficients
    from eyehand.motion.via import ViaTrajectory, bump_at

    rng = np.random.default_rng(3)
    compared = 0
    for i in range(400):
        n = int(rng.integers(1, 9))
        skew = float(rng.uniform(0.0, 0.3)) if i % 2 else 0.0
        plain = Trajectory(rng.normal(size=n), rng.normal(size=n), float(rng.uniform(0.2, 2.0)), t0=0.1,
                           velocity=rng.normal(size=n), acceleration=rng.normal(size=n), skew=skew)  # fmt: skip
        via = ViaTrajectory(rng.normal(size=n), rng.normal(size=n), float(rng.uniform(0.2, 2.0)), t0=0.1,
                            velocity=rng.normal(size=n), via=0.3 * rng.normal(size=n))  # fmt: skip
        for t in rng.uniform(0.0, 2.5, 4):
            for traj in (plain, via):
                tau = (float(t) - traj.t0) / traj.duration
                got = traj.position_at(float(t))
                np.testing.assert_allclose(got, traj.position(float(t)), rtol=0, atol=1e-12)
                if not 0.0 < tau < 1.0:
                    continue
                if traj is plain and skew:
                    tau = tau + skew * tau * tau * tau * (1.0 - tau) ** 2
                b = quintic_coefficients(traj.start, traj.velocity0, traj.acceleration0, traj.goal, traj.duration)
                want = ((((b[5] * tau + b[4]) * tau + b[3]) * tau + b[2]) * tau + b[1]) * tau + b[0]
                if traj is via:
                    want = want + bump_at(tau) * traj.via
                assert np.array_equal(got, want)
                compared += 1
    assert compared > 1200  # the rest fall before the start or after the end
