"""Body model: proportions, joint table, forward kinematics invariants, bad input."""

import numpy as np
import pytest

from eyehand.body import (
    BodyState,
    build_humanoid,
    eye2world,
    forward_kinematics,
    forward_kinematics_batch,
    place,
    point_in_world,
    posture,
    shoulder2world,
    wrist_in_world,
)
from eyehand.transforms import rot_axis_angle


def random_q(model, rng):
    return rng.uniform(model.lower, model.upper)


def test_winter_proportions_at_175(body):
    F = forward_kinematics(body, body.zero(), place(body, (0.0, 0.0)))
    sh = shoulder2world(body, F, "right")[:3, 3]
    eye = eye2world(body, F)[:3, 3]
    wrist = wrist_in_world(body, F, "right")
    elbow = point_in_world(body, F, "forearm_r")
    assert sh[2] == pytest.approx(0.818 * 1.75, abs=1e-12)  # shoulder height
    assert eye[2] == pytest.approx(0.936 * 1.75, abs=1e-12)  # eye height
    assert eye[2] - sh[2] == pytest.approx(0.118 * 1.75, abs=1e-9)  # eyes above shoulders
    assert sh[0] == pytest.approx(0.129 * 1.75, abs=1e-12)  # shoulder to midline
    assert np.linalg.norm(elbow - sh) == pytest.approx(0.326, abs=1e-3)  # 32.6 cm upper arm
    assert np.linalg.norm(wrist - elbow) == pytest.approx(0.2555, abs=1e-3)  # 25.6 cm forearm
    assert eye[1] - sh[1] == pytest.approx(0.10, abs=1e-12)  # forward eye offset (design default)
    feet = [point_in_world(body, F, s, (0, 0, -body.dims["ankle_height"])) for s in ("foot_r", "foot_l")]
    assert feet[0][2] == pytest.approx(0.0, abs=1e-12) and feet[1][2] == pytest.approx(0.0, abs=1e-12)


def test_height_scales_lengths():
    a, b = build_humanoid(1.5), build_humanoid(1.9)
    assert b.dims["upper_arm"] / a.dims["upper_arm"] == pytest.approx(1.9 / 1.5)
    assert a.arm_chain("right").upper_arm_length == pytest.approx(0.186 * 1.5)


def test_named_limits_match_aaos(body):
    deg = np.degrees
    assert [round(deg(v)) for v in body.limits("shoulder_flexion_r")] == [-60, 180]
    assert [round(deg(v)) for v in body.limits("elbow_flexion_l")] == [0, 150]
    assert [round(deg(v)) for v in body.limits("forearm_pronation_r")] == [-80, 80]
    assert [round(deg(v)) for v in body.limits("wrist_flexion_r")] == [-70, 80]
    assert [round(deg(v)) for v in body.limits("wrist_deviation_r")] == [-30, 20]
    assert [round(deg(v)) for v in body.limits("neck_yaw")] == [-80, 80]
    assert [round(deg(v)) for v in body.limits("shoulder_rotation_r")] == [-90, 70]


def test_positive_angles_do_what_the_names_say(body):
    F0 = forward_kinematics(body, body.zero())
    w0 = wrist_in_world(body, F0, "right")

    def wrist_after(joint, deg):
        q = body.zero()
        q[body.index(joint)] = np.radians(deg)
        return wrist_in_world(body, forward_kinematics(body, q), "right")

    assert wrist_after("shoulder_flexion_r", 90)[1] > w0[1] + 0.5  # raised forward
    assert wrist_after("shoulder_abduction_r", 90)[0] > w0[0] + 0.5  # raised to the right side
    q = body.zero()
    q[body.index("elbow_flexion_r")] = np.radians(90)
    F = forward_kinematics(body, q)
    assert wrist_in_world(body, F, "right")[1] > 0.2  # forearm points forward
    q[body.index("shoulder_rotation_r")] = np.radians(60)  # internal rotation: hand toward the belly
    assert wrist_in_world(body, forward_kinematics(body, q), "right")[0] < wrist_in_world(body, F, "right")[0] - 0.1
    q = body.zero()
    q[body.index("neck_yaw")] = np.radians(30)  # head turns right: line of sight gains +x
    assert eye2world(body, forward_kinematics(body, q))[:3, 1][0] == pytest.approx(np.sin(np.radians(30)))
    q = body.zero()
    q[body.index("spine_flexion")] = np.radians(30)  # lean forward
    assert eye2world(body, forward_kinematics(body, q))[1, 3] > 0.3


def test_left_mirrors_right(body, rng):
    """The same angles on both sides give mirror-image arm positions through x = 0."""
    for _ in range(200):
        q = body.zero()
        for base in (
            "shoulder_flexion",
            "shoulder_abduction",
            "shoulder_rotation",
            "elbow_flexion",
            "forearm_pronation",
            "wrist_flexion",
            "wrist_deviation",
        ):
            lo, hi = body.limits(base + "_r")
            v = rng.uniform(lo, hi)
            q[body.index(base + "_r")] = v
            q[body.index(base + "_l")] = v
        F = forward_kinematics(body, q)
        for seg in ("upper_arm", "forearm", "hand"):
            r = point_in_world(body, F, seg + "_r", (0.01, 0.02, -0.05))
            l = point_in_world(body, F, seg + "_l", (-0.01, 0.02, -0.05))
            np.testing.assert_allclose(l, r * (-1, 1, 1), atol=1e-12)


def test_fk_matches_independent_rodrigues_chain(body, rng):
    """numba FK against a plain-numpy product of transforms."""
    for _ in range(50):
        q = random_q(body, rng)
        root = np.eye(4)
        root[:3, :3] = rot_axis_angle(rng.normal(size=3), rng.uniform(-3, 3))
        root[:3, 3] = rng.normal(size=3)
        F = forward_kinematics(body, q, root)
        ref = [root]
        for j in range(body.n_dof):
            T = np.eye(4)
            T[:3, 3] = body.joint_origin[j]
            R = np.eye(4)
            R[:3, :3] = rot_axis_angle(body.joint_axis[j], q[j])
            ref.append(ref[body.joint_parent[j]] @ T @ R)
        np.testing.assert_allclose(F, np.array(ref), atol=1e-12)


def test_batch_equals_loop(body, rng):
    Q = np.array([random_q(body, rng) for _ in range(20)])
    roots = np.array([place(body, rng.uniform(-5, 5, 2), rng.uniform(-3, 3)) for _ in range(20)])
    B = forward_kinematics_batch(body, Q, roots)
    for i in range(20):
        np.testing.assert_array_equal(B[i], forward_kinematics(body, Q[i], roots[i]))


def test_root_placement_turns_the_body(body):
    F = forward_kinematics(body, body.zero(), place(body, (2.0, 3.0), np.pi / 2))
    # heading +90 deg (counter-clockwise): forward (+y body) is world -x
    np.testing.assert_allclose(eye2world(body, F)[:3, 1], (-1.0, 0.0, 0.0), atol=1e-12)
    assert eye2world(body, F)[0, 3] == pytest.approx(2.0 - 0.10)


def test_seated_posture_geometry(body):
    q = posture(body, "seated")
    F = forward_kinematics(body, q, place(body, (0, 0), 0.0, "seated"))
    knee = point_in_world(body, F, "shank_r")
    ankle = point_in_world(body, F, "foot_r")
    assert ankle[2] == pytest.approx(body.dims["ankle_height"], abs=1e-9)  # feet on the floor
    assert knee[1] > 0.4  # thighs forward
    assert 1.1 < eye2world(body, F)[2, 3] < 1.3  # seated eye height


def test_state_named_access_and_limits(body):
    s = BodyState(body)
    s["elbow_flexion_r"] = np.radians(45)
    assert s["elbow_flexion_r"] == pytest.approx(np.radians(45))
    with pytest.raises(ValueError, match="elbow_flexion_r"):
        s["elbow_flexion_r"] = np.radians(170)
    with pytest.raises(ValueError, match="elbow_flex_r"):
        s["elbow_flex_r"] = 0.1
    with pytest.raises(ValueError, match="nan"):
        s["neck_yaw"] = float("nan")


@pytest.mark.parametrize("bad", [0.0, -1.7, float("nan"), float("inf"), "tall", 5.0])
def test_bad_height(bad):
    with pytest.raises(ValueError, match="height"):
        build_humanoid(bad)


def test_bad_fk_input(body):
    with pytest.raises(ValueError, match="shape"):
        forward_kinematics(body, np.zeros(5))
    q = body.zero()
    q[3] = np.nan
    with pytest.raises(ValueError, match="finite"):
        forward_kinematics(body, q)
    with pytest.raises(ValueError, match="side"):
        body.arm_chain("middle")
    with pytest.raises(ValueError, match="posture"):
        posture(body, "lying")


def test_batched_fk_of_bodies_is_each_bodys_fk_bit_for_bit():
    """``forward_kinematics_bodies`` (one kernel call for a tick's moving bodies) and
    ``eye2world_bodies`` against ``forward_kinematics`` and ``eye2world`` body by body, exactly:
    seeded bodies of different sizes and arm lengths, random postures and placements, one body
    with unequal eye angles (vergence: the averaged rotation)."""
    from eyehand.body import eye2world, eye2world_bodies, forward_kinematics, forward_kinematics_bodies
    from eyehand.transforms import heading2world

    rng = np.random.default_rng(21)
    models = [
        build_humanoid(float(h), upper_arm=float(u))
        for h, u in zip(rng.uniform(1.5, 1.95, 6), rng.uniform(0.26, 0.36, 6))
    ]
    Q = np.stack([rng.uniform(0.5 * m.lower, 0.5 * m.upper) for m in models])
    for m, q in zip(models, Q):  # no vergence, as the gaze controller drives the eyes
        q[m.index("eye_yaw_l")], q[m.index("eye_pitch_l")] = q[m.index("eye_yaw_r")], q[m.index("eye_pitch_r")]
    Q[2, models[2].index("eye_yaw_l")] += 0.2  # one body verges
    roots = np.stack([heading2world((*rng.uniform(-5, 5, 2), 0.0), float(rng.uniform(-3, 3))) for _ in models])
    m0 = models[0]
    F = forward_kinematics_bodies(m0.joint_parent, m0.joint_axis, np.stack([m.joint_origin for m in models]), Q, roots)
    E = eye2world_bodies(m0.segments["eye_r"], m0.segments["eye_l"], F)
    for i, m in enumerate(models):
        want = forward_kinematics(m, Q[i], roots[i])
        assert np.array_equal(F[i], want)
        assert np.array_equal(E[i], eye2world(m, want))
        r, l = want[m.segments["eye_r"]], want[m.segments["eye_l"]]  # the view frame's definition
        assert np.array_equal(E[i, :3, 3], 0.5 * (r[:3, 3] + l[:3, 3]))
        if i == 2:  # verging: the rotation nearest the mean of the two eyes' rotations
            np.testing.assert_allclose(E[i, :3, :3] @ E[i, :3, :3].T, np.eye(3), atol=1e-12)
            assert np.abs(E[i, :3, :3] - 0.5 * (r[:3, :3] + l[:3, :3])).max() < 0.02
            assert not np.array_equal(E[i, :3, :3], r[:3, :3])
        else:
            assert np.array_equal(E[i, :3, :3], r[:3, :3])
    with pytest.raises(ValueError, match="Q"):
        forward_kinematics_bodies(
            m0.joint_parent, m0.joint_axis, np.stack([m.joint_origin for m in models]), Q[:, :-1], roots
        )
    bad = roots.copy()
    bad[1, 0, 3] = np.nan
    with pytest.raises(ValueError, match="roots2world"):
        forward_kinematics_bodies(m0.joint_parent, m0.joint_axis, np.stack([m.joint_origin for m in models]), Q, bad)
