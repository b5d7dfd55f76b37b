"""eyehand.collision: signed distances cross-checked against python-fcl and brute force.

python-fcl's GJK stops at an absolute tolerance of about 1e-6 in its own length unit, so the
cross-checks hand it the geometry in units of 0.1 mm (``FCL_SCALE``): its answers are then good to
about 1e-8 m, which lets the 1e-6 m comparison test this package and not fcl's tolerance.
"""

from __future__ import annotations

import numpy as np
import pytest

from eyehand.body import build_humanoid, capsules_in_world, forward_kinematics, shoulder2world
from eyehand.collision import (
    BOX,
    CAPSULE,
    CYLINDER,
    MESH,
    SPHERE,
    Obstacles,
    arm_capsules,
    arm_clearance,
    capsule_clearance,
    capsule_distances,
    closest_contacts,
    path_clearance,
    path_first_collision,
)
from eyehand.scene import Scene
from eyehand.transforms import transform

FCL_SCALE = 1e4  # fcl works in 0.1 mm units (see the module docstring)
N_PAIRS = 240  # random pairs per shape kind


def rand_rot(rng) -> np.ndarray:
    q = rng.normal(size=4)
    w, x, y, z = q / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def rand_pose(rng, spread=0.1) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = rand_rot(rng)
    T[:3, 3] = rng.uniform(-spread, spread, 3)
    return T


def one(kind, T, p, tri=None) -> Obstacles:
    # Obstacles._build is the private packer; tests build single obstacles through a scene instead
    scene = Scene()
    if kind == BOX:
        scene.add_box(2 * np.asarray(p[:3]), T)
    elif kind == SPHERE:
        scene.add_sphere(p[0], T)
    elif kind == CYLINDER:
        scene.add_cylinder(p[0], 2 * p[1], T)
    elif kind == CAPSULE:
        scene.add_capsule(p[0:3], p[3:6], p[6], T)
    else:
        scene.add_mesh(tri, T)
    return Obstacles.from_scene(scene)


def random_shape(rng, kind):
    """(params as the scene wants them, kind)."""
    if kind == BOX:
        return np.r_[rng.uniform(0.025, 0.2, 3)]
    if kind == SPHERE:
        return np.r_[rng.uniform(0.03, 0.2)]
    if kind == CYLINDER:
        return np.r_[rng.uniform(0.03, 0.2), rng.uniform(0.025, 0.2)]
    h = rng.uniform(0.0, 0.2)
    return np.r_[0.0, 0.0, -h, 0.0, 0.0, h, rng.uniform(0.03, 0.2)]


def random_capsule(rng, spread=0.4):
    a = rng.uniform(-spread, spread, 3)
    b = a + rng.normal(size=3) * 0.2
    return a, b, rng.uniform(0.01, 0.06)


# ------------------------------------------------------------------------------------- fcl helpers
def fcl_capsule(fcl, a, b, r, s=FCL_SCALE):
    d = b - a
    L = float(np.linalg.norm(d))
    z = d / L
    x = np.cross(z, [1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.cross(z, [0.0, 1.0, 0.0])
    x /= np.linalg.norm(x)
    R = np.column_stack([x, np.cross(z, x), z])
    return fcl.CollisionObject(fcl.Capsule(r * s, L * s), fcl.Transform(R, 0.5 * (a + b) * s))


def fcl_shape(fcl, kind, T, p, s=FCL_SCALE):
    if kind == BOX:
        g = fcl.Box(*(2 * s * np.asarray(p[:3])))
    elif kind == SPHERE:
        g = fcl.Sphere(p[0] * s)
    elif kind == CYLINDER:
        g = fcl.Cylinder(p[0] * s, 2 * p[1] * s)
    else:
        g = fcl.Capsule(p[6] * s, (p[5] - p[2]) * s)
    return fcl.CollisionObject(g, fcl.Transform(T[:3, :3], T[:3, 3] * s))


def fcl_distance(fcl, o1, o2, s=FCL_SCALE) -> float:
    req = fcl.DistanceRequest(enable_nearest_points=True, enable_signed_distance=True)
    return fcl.distance(o1, o2, req, fcl.DistanceResult()) / s


# ------------------------------------------------------------------------------------- brute force
def shape_boundary_points(kind, p, n_rim=400, grow=1.0):
    """Points whose convex hull is the primitive (box: its corners) or, for a cylinder, the prism on
    two regular ``n_rim``-gons: inscribed (``grow`` 1) or circumscribed (``grow`` 1 / cos(pi / n_rim))."""
    if kind == BOX:
        c = np.array([[(k >> 2) & 1, (k >> 1) & 1, k & 1] for k in range(8)], dtype=float) * 2 - 1
        return c * np.asarray(p[:3])
    phi = np.linspace(0.0, 2 * np.pi, n_rim, endpoint=False)
    ring = grow * p[0] * np.column_stack([np.cos(phi), np.sin(phi), np.zeros(n_rim)])
    return np.concatenate([ring + [0, 0, p[1]], ring - [0, 0, p[1]]])


def hull_penetration(kind, p, a, b, **kw) -> float:
    """Penetration depth of segment a-b (object frame) into a polytope: the distance from the
    origin to the boundary of the Minkowski difference shape - segment, from its convex hull
    (scipy's qhull)."""
    from scipy.spatial import ConvexHull

    X = shape_boundary_points(kind, p, **kw)
    hull = ConvexHull(np.concatenate([X - a, X - b]))
    return float(-hull.equations[:, 3].max())


def grid_min(f, n=4001) -> float:
    """Minimum over [0, 1] of a function vectorised over t: a grid, then bounded refinement."""
    from scipy.optimize import minimize_scalar

    ts = np.linspace(0.0, 1.0, n)
    v = f(ts)
    k = int(np.argmin(v))
    lo, hi = ts[max(k - 1, 0)], ts[min(k + 1, n - 1)]
    res = minimize_scalar(
        lambda t: float(f(np.array([t]))[0]), bounds=(lo, hi), method="bounded", options={"xatol": 1e-12}
    )
    return float(min(res.fun, v[k]))


def point_segment_distance(X, c, e):
    """Distances of points X (k, 3) to the segment c-e (projection, clamped)."""
    d = e - c
    dd = float(d @ d)
    s = np.zeros(len(X)) if dd == 0.0 else np.clip((X - c) @ d / dd, 0.0, 1.0)
    return np.linalg.norm(X - (c + s[:, None] * d), axis=1)


def brute_penetration(kind, p, a, b) -> float:
    """Penetration depth of segment a-b (object frame) into the shape, by an independent route."""
    if kind == BOX:
        return hull_penetration(kind, p, a, b)
    if kind == SPHERE:  # a ball's depth is its deepest point's
        return -grid_min(lambda t: np.linalg.norm(a + t[:, None] * (b - a), axis=1) - p[0])
    c, e = np.asarray(p[0:3]), np.asarray(p[3:6])
    return -grid_min(lambda t: point_segment_distance(a + t[:, None] * (b - a), c, e) - p[6])


def to_object(T, x):
    return T[:3, :3].T @ (x - T[:3, 3])


# ------------------------------------------------------------------------------------- tests
@pytest.mark.parametrize("kind", [BOX, SPHERE, CYLINDER, CAPSULE], ids=["box", "sphere", "cylinder", "capsule"])
def test_separation_matches_fcl(kind):
    fcl = pytest.importorskip("fcl", reason="python-fcl is not installed (pip install python-fcl)")
    rng = np.random.default_rng(10 + kind)
    n_sep = 0
    for _ in range(N_PAIRS):
        T = rand_pose(rng)
        p = random_shape(rng, kind)
        a, b, r = random_capsule(rng)
        mine = capsule_distances(a, b, r, one(kind, T, p))[0, 0]
        if mine <= 1e-5:
            continue
        n_sep += 1
        ref = fcl_distance(fcl, fcl_capsule(fcl, a, b, r), fcl_shape(fcl, kind, T, p))
        assert mine == pytest.approx(ref, abs=1e-6), (kind, a, b, r, T, p)
    assert n_sep >= 200


@pytest.mark.parametrize("kind", [BOX, SPHERE, CYLINDER, CAPSULE], ids=["box", "sphere", "cylinder", "capsule"])
def test_penetration_depth_matches_brute_force(kind):
    rng = np.random.default_rng(20 + kind)
    n_pen = 0
    while n_pen < 60:
        T = rand_pose(rng, 0.02)
        p = random_shape(rng, kind)
        a, b, r = random_capsule(rng, 0.12)
        mine = capsule_distances(a, b, r, one(kind, T, p))[0, 0]
        if mine >= -r - 1e-6:  # the axis itself must be inside for a depth test worth the name
            continue
        n_pen += 1
        a_obj, b_obj = to_object(T, a), to_object(T, b)
        if kind == CYLINDER:
            # the depth lies between those of the inscribed and the circumscribed 400-gon prisms
            # (they differ by radius * (1 / cos(pi / 400) - 1), about 3e-5 radius)
            n_rim = 400
            lo = hull_penetration(kind, p, a_obj, b_obj, n_rim=n_rim)
            hi = hull_penetration(kind, p, a_obj, b_obj, n_rim=n_rim, grow=1.0 / np.cos(np.pi / n_rim))
            assert lo - 1e-9 <= -(mine + r) <= hi + 1e-9, (lo, -(mine + r), hi, a, b, r, T, p)
            continue
        depth = brute_penetration(kind, p, a_obj, b_obj)
        assert mine == pytest.approx(-depth - r, abs=2e-6), (kind, a, b, r, T, p)


def test_penetrating_pairs_agree_with_fcl_on_collision():
    fcl = pytest.importorskip("fcl", reason="python-fcl is not installed (pip install python-fcl)")
    rng = np.random.default_rng(3)
    for kind in (BOX, SPHERE, CYLINDER, CAPSULE):
        for _ in range(100):
            T = rand_pose(rng, 0.05)
            p = random_shape(rng, kind)
            a, b, r = random_capsule(rng, 0.25)
            mine = capsule_distances(a, b, r, one(kind, T, p))[0, 0]
            if abs(mine) < 1e-6:
                continue
            res = fcl.CollisionResult()
            hit = fcl.collide(fcl_capsule(fcl, a, b, r), fcl_shape(fcl, kind, T, p), fcl.CollisionRequest(), res)
            assert bool(hit) == (mine < 0.0), (kind, mine)


def test_arm_capsules_match_capsules_in_world():
    model = build_humanoid(1.75)
    rng = np.random.default_rng(4)
    for side in ("right", "left"):
        chain = model.arm_chain(side)
        s = "_r" if side == "right" else "_l"
        idx = [i for i, c in enumerate(model.capsules) if c.segment in ("upper_arm" + s, "forearm" + s, "hand" + s)]
        Qs, want0, want1, S = [], [], [], None
        root = transform(t=(0.3, -0.2, 0.1))
        root[:3, :3] = rand_rot(rng)
        q_rest = rng.uniform(model.lower, model.upper)
        for _ in range(20):
            q = q_rest.copy()
            q[chain.joint_indices] = rng.uniform(chain.lower, chain.upper)
            F = forward_kinematics(model, q, root)
            P0, P1, R = capsules_in_world(model, F)
            S = shoulder2world(model, F, side)
            Qs.append(q[chain.joint_indices])
            want0.append(P0[idx])
            want1.append(P1[idx])
        A, B, RR = arm_capsules(model, side, S, np.array(Qs))
        assert A.shape == (20, 3, 3) and B.shape == (20, 3, 3)
        np.testing.assert_allclose(A, np.array(want0), atol=1e-12, rtol=0)
        np.testing.assert_allclose(B, np.array(want1), atol=1e-12, rtol=0)
        np.testing.assert_array_equal(RR, R[idx])
        a1, b1, _ = arm_capsules(model, side, S, Qs[0])
        assert a1.shape == (3, 3)
        np.testing.assert_allclose(a1, want0[0], atol=1e-12, rtol=0)


def test_arm_clearance_is_capsule_clearance_of_the_arm_capsules():
    """The guard's one-call test against the two public queries it fuses, exactly, over seeded
    postures near a box, a sphere and a capsule; bad input names the value."""
    model = build_humanoid(1.75)
    rng = np.random.default_rng(9)
    S = transform(t=(0.0, 0.0, 1.4))
    obs = Obstacles.from_capsules([[0.1, 0.3, 1.0]], [[0.4, 0.3, 1.1]], 0.05)
    sc = Scene()
    sc.add_box((0.6, 0.4, 0.04), transform(t=(0.0, 0.45, 0.9)))
    sc.add_sphere(0.06, transform(t=(-0.2, 0.35, 1.2)))
    obs = Obstacles.concatenate([obs, Obstacles.from_scene(sc)])
    touching = 0
    for side in ("right", "left"):
        chain = model.arm_chain(side)
        for _ in range(60):
            q7 = rng.uniform(chain.lower, chain.upper)
            got = arm_clearance(model, side, S, q7, obs)
            P0, P1, R = arm_capsules(model, side, S, q7)
            assert np.array_equal(got, capsule_clearance(P0, P1, R, obs))
            touching += bool(got.min() < 0.0)
    assert 0 < touching < 120  # some postures go into the obstacles, some do not
    with pytest.raises(ValueError, match="q7"):
        arm_clearance(model, "right", S, np.zeros(6), obs)
    with pytest.raises(TypeError, match="obstacles"):
        arm_clearance(model, "right", S, np.zeros(7), "table")


def test_bad_input_names_the_value():
    obs = one(BOX, np.eye(4), np.r_[0.1, 0.1, 0.1])
    a = np.zeros((2, 3))
    b = np.ones((2, 3))
    with pytest.raises(ValueError, match="p0"):
        capsule_clearance(np.full((2, 3), np.nan), b, 0.01, obs)
    with pytest.raises(ValueError, match="p1"):
        capsule_clearance(a, np.ones((3, 3)), 0.01, obs)
    with pytest.raises(ValueError, match="p0"):
        capsule_clearance(np.zeros((2, 4)), np.ones((2, 4)), 0.01, obs)
    with pytest.raises(ValueError, match="radius"):
        capsule_clearance(a, b, -0.01, obs)
    with pytest.raises(ValueError, match="radius"):
        capsule_clearance(a, b, [0.01, 0.02, 0.03], obs)
    with pytest.raises(ValueError, match="cutoff"):
        capsule_clearance(a, b, 0.01, obs, cutoff=np.nan)
    with pytest.raises(TypeError, match="Obstacles"):
        capsule_clearance(a, b, 0.01, "table")
    with pytest.raises(ValueError, match="P0"):
        path_clearance(np.zeros((2, 3, 2)), np.zeros((2, 3, 2)), 0.01, obs)
    with pytest.raises(ValueError, match="R"):
        path_clearance(np.zeros((2, 3, 3)), np.zeros((2, 3, 3)), [0.1, np.nan, 0.1], obs)
    model = build_humanoid(1.75)
    with pytest.raises(ValueError, match="Q"):
        arm_capsules(model, "right", np.eye(4), np.zeros(6))
    with pytest.raises(ValueError, match="side"):
        arm_capsules(model, "middle", np.eye(4), np.zeros(7))
    with pytest.raises(ValueError, match="shoulder2world"):
        arm_capsules(model, "right", np.full((4, 4), np.nan), np.zeros(7))


def test_scene_packing_and_excludes():
    scene = Scene()
    t = scene.add_box((1.0, 0.7, 0.04), transform(t=(0.0, 0.6, 0.7)), name="table")
    g = scene.add_cylinder(0.035, 0.12, transform(t=(0.2, 0.5, 0.78)), name="glass")
    scene.add_capsule((0, 0, 0), (0, 0, -0.3), 0.04, name="ua", owner=("alice", "upper_arm_r"))
    scene.add_capsule((0, 0, 0), (0, 0, -0.3), 0.04, name="fa", owner=("alice", "forearm_r"))
    scene.add_capsule((0, 0, 0), (0, 0, -0.3), 0.04, name="bob", owner=("bob", "chest"))
    assert len(Obstacles.from_scene(scene)) == 5
    assert Obstacles.from_scene(scene, exclude_ids=[g]).ids.tolist() == [t, 3, 4, 5]
    assert Obstacles.from_scene(scene, exclude_owners=["alice"]).ids.tolist() == [t, g, 5]
    assert Obstacles.from_scene(scene, exclude_owners=[("alice", "forearm_r")]).ids.tolist() == [t, g, 3, 5]
    assert Obstacles.from_scene(scene, ids=[g]).ids.tolist() == [g]
    with pytest.raises(ValueError, match="not in the scene"):
        Obstacles.from_scene(scene, ids=[99])
    with pytest.raises(ValueError, match="exclude_owners"):
        Obstacles.from_scene(scene, exclude_owners=[3])
    obs = Obstacles.from_scene(scene)
    assert obs.kind.tolist() == [BOX, CYLINDER, CAPSULE, CAPSULE, CAPSULE]
    np.testing.assert_allclose(obs.params[0, :3], [0.5, 0.35, 0.02])
    np.testing.assert_allclose(obs.params[1, :2], [0.035, 0.06])
    sub = obs.subset([0, 1])
    assert sub.ids.tolist() == [t, g]
    assert obs.subset(obs.kind == CAPSULE).ids.tolist() == [3, 4, 5]
    with pytest.raises(ValueError):
        obs.params[0, 0] = 1.0  # read-only
    e = Obstacles.empty()
    assert len(e) == 0
    np.testing.assert_array_equal(capsule_clearance(np.zeros((2, 3)), np.ones((2, 3)), 0.01, e), [np.inf, np.inf])
    assert capsule_clearance(np.zeros(3), np.ones(3), 0.01, e, cutoff=0.2).tolist() == [0.2]
    assert capsule_distances(np.zeros(3), np.ones(3), 0.01, e).shape == (1, 0)


def test_clearance_is_the_minimum_over_pairs_and_respects_cutoff():
    rng = np.random.default_rng(5)
    scene = Scene()
    for _ in range(4):
        scene.add_box(rng.uniform(0.05, 0.3, 3), rand_pose(rng, 0.5))
        scene.add_cylinder(rng.uniform(0.02, 0.1), rng.uniform(0.05, 0.3), rand_pose(rng, 0.5))
        scene.add_sphere(rng.uniform(0.02, 0.1), rand_pose(rng, 0.5))
        scene.add_capsule(rng.uniform(-0.1, 0.1, 3), rng.uniform(-0.1, 0.1, 3), 0.03, rand_pose(rng, 0.5))
    obs = Obstacles.from_scene(scene)
    n = 300
    A = rng.uniform(-0.7, 0.7, (n, 3))
    B = A + rng.normal(size=(n, 3)) * 0.15
    R = rng.uniform(0.0, 0.05, n)
    D = capsule_distances(A, B, R, obs)
    np.testing.assert_allclose(capsule_clearance(A, B, R, obs), D.min(axis=1), atol=1e-12)
    for cutoff in (0.0, 0.05, 0.2):
        np.testing.assert_allclose(capsule_clearance(A, B, R, obs, cutoff=cutoff), np.minimum(D.min(axis=1), cutoff))
    c = closest_contacts(A, B, R, obs)
    np.testing.assert_array_equal(c.index, D.argmin(axis=1))
    np.testing.assert_allclose(c.distance, D.min(axis=1), atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(c.normal, axis=1), 1.0)
    # witness points: the signed distance along the normal, and the capsule point on its surface
    np.testing.assert_allclose(c.point_on_capsule - c.point_on_obstacle, c.distance[:, None] * c.normal, atol=1e-9)
    S = c.point_on_capsule + R[:, None] * c.normal  # back on the axis
    t = np.einsum("ij,ij->i", S - A, B - A) / np.einsum("ij,ij->i", B - A, B - A)
    np.testing.assert_allclose(A + t[:, None] * (B - A), S, atol=1e-9)
    # separated pairs: the obstacle point lies on that obstacle's surface (distance 0 to it)
    sep = c.distance > 1e-6
    for i in np.flatnonzero(sep)[:50]:
        q = c.point_on_obstacle[i]
        d = capsule_distances(q, q, 0.0, obs.subset([c.index[i]]))[0, 0]
        assert abs(d) < 1e-9
    # paths: (k, n) batches equal the flat query
    P0 = A[:240].reshape(20, 12, 3)
    P1 = B[:240].reshape(20, 12, 3)
    Rn = R[:12]
    want = capsule_clearance(P0.reshape(-1, 3), P1.reshape(-1, 3), np.tile(Rn, 20), obs, cutoff=0.1).reshape(20, 12)
    np.testing.assert_allclose(path_clearance(P0, P1, Rn, obs, cutoff=0.1), want)
    rows = np.flatnonzero((want < 0.02).any(axis=1))
    assert path_first_collision(P0, P1, Rn, obs, margin=0.02) == (rows[0] if len(rows) else -1)
    assert path_first_collision(P0, P1, Rn, obs, margin=-1.0) == -1


def test_invariants_continuity_rigid_motion_degenerate():
    rng = np.random.default_rng(6)
    # sliding a capsule through a box: continuous through zero, negative inside
    obs = one(BOX, np.eye(4), np.r_[0.1, 0.05, 0.2])
    xs = np.linspace(-0.4, 0.4, 801)
    A = np.column_stack([xs, np.full_like(xs, 0.01), np.full_like(xs, -0.05)])
    B = A + [0.0, 0.02, 0.1]
    d = capsule_clearance(A, B, 0.03, obs)
    assert np.abs(np.diff(d)).max() <= (xs[1] - xs[0]) * 1.0000001
    assert d.min() == pytest.approx(-0.07) and d.max() > 0.2  # depth: 0.05 - 0.01 out along y, plus r
    assert np.all(np.diff(np.sign(d))[: len(d) // 2] <= 0)  # out, then in
    # moving both by one rigid transform changes nothing
    scene = Scene()
    scene.add_box((0.2, 0.1, 0.3), rand_pose(rng))
    scene.add_cylinder(0.05, 0.2, rand_pose(rng))
    scene.add_sphere(0.07, rand_pose(rng))
    scene.add_capsule((0, 0, 0), (0.1, 0, 0), 0.04, rand_pose(rng))
    obs = Obstacles.from_scene(scene)
    A = rng.uniform(-0.3, 0.3, (200, 3))
    B = A + rng.normal(size=(200, 3)) * 0.1
    R = rng.uniform(0.0, 0.05, 200)
    D = capsule_distances(A, B, R, obs)
    G = rand_pose(rng, 2.0)
    moved = Scene()
    for o in scene.objects:
        if o.shape == "box":
            moved.add_box(o.params["extents"], G @ o.object2world)
        elif o.shape == "cylinder":
            moved.add_cylinder(o.params["radius"], o.params["height"], G @ o.object2world)
        elif o.shape == "sphere":
            moved.add_sphere(o.params["radius"], G @ o.object2world)
        else:
            moved.add_capsule(o.params["p0"], o.params["p1"], o.params["radius"], G @ o.object2world)
    Dg = capsule_distances(A @ G[:3, :3].T + G[:3, 3], B @ G[:3, :3].T + G[:3, 3], R, Obstacles.from_scene(moved))
    np.testing.assert_allclose(Dg, D, atol=1e-9)
    # with_poses is the same as packing the moved scene
    Dp = capsule_distances(
        A @ G[:3, :3].T + G[:3, 3],
        B @ G[:3, :3].T + G[:3, 3],
        R,
        obs.with_poses(np.array([G @ o.object2world for o in scene.objects])),
    )
    np.testing.assert_allclose(Dp, D, atol=1e-9)
    # a degenerate capsule (p0 == p1) is a sphere: the same as a point's distance minus r
    D0 = capsule_distances(A, A, R, obs)
    D00 = capsule_distances(A, A, 0.0, obs)
    np.testing.assert_allclose(D0, D00 - R[:, None], atol=1e-12)
    sph = capsule_distances(A, A, R, one(SPHERE, np.eye(4), np.r_[0.1]))[:, 0]
    np.testing.assert_allclose(sph, np.linalg.norm(A, axis=1) - 0.1 - R, atol=1e-12)


def test_body_capsules_as_obstacles():
    model = build_humanoid(1.75)
    F = forward_kinematics(model, model.zero())
    P0, P1, R = capsules_in_world(model, F)
    body = Obstacles.from_capsules(P0, P1, R)
    assert len(body) == len(model.capsules) and np.all(body.kind == CAPSULE)
    rng = np.random.default_rng(7)
    A = rng.uniform(-0.5, 0.5, (100, 3)) + [0, 0, 1.0]
    B = A + rng.normal(size=(100, 3)) * 0.1
    D = capsule_distances(A, B, 0.02, body)
    for i in range(0, 100, 7):
        for j in range(len(R)):
            bf = grid_min(lambda t: point_segment_distance(A[i] + t[:, None] * (B[i] - A[i]), P0[j], P1[j]))
            assert D[i, j] == pytest.approx(bf - 0.02 - R[j], abs=1e-9)
    both = Obstacles.concatenate([body, one(BOX, np.eye(4), np.r_[0.1, 0.1, 0.1])])
    assert len(both) == len(body) + 1
    np.testing.assert_allclose(capsule_distances(A, B, 0.02, both)[:, :-1], D)


def test_kinds_are_distinct_constants():
    assert sorted({BOX, SPHERE, CYLINDER, CAPSULE, MESH}) == [0, 1, 2, 3, 4]


# ------------------------------------------------------------------------------------- meshes
def torus_mesh():
    import trimesh

    return trimesh.creation.torus(0.15, 0.05, major_sections=24, minor_sections=12)


def box_sd(X, h):
    """Signed distance of points X (k, 3) to the axis-aligned box of half extents h (closed form)."""
    q = np.abs(X) - h
    return np.linalg.norm(np.maximum(q, 0.0), axis=1) + np.minimum(q.max(axis=1), 0.0)


def test_mesh_separation_matches_fcl():
    fcl = pytest.importorskip("fcl", reason="python-fcl is not installed (pip install python-fcl)")
    rng = np.random.default_rng(8)
    scene = Scene()
    T = rand_pose(rng)
    scene.add_mesh(torus_mesh(), T)
    obs = Obstacles.from_scene(scene)
    assert obs.kind.tolist() == [MESH] and obs.params[0, 6] == 1.0  # closed
    V = np.asarray(scene.objects[0].mesh.vertices)
    F = np.asarray(scene.objects[0].mesh.faces)
    bvh = fcl.BVHModel()
    bvh.beginModel(len(V), len(F))
    bvh.addSubModel(V * FCL_SCALE, F)
    bvh.endModel()
    fobj = fcl.CollisionObject(bvh, fcl.Transform(T[:3, :3], T[:3, 3] * FCL_SCALE))
    n_sep = 0
    for _ in range(280):
        a, b, r = random_capsule(rng, 0.3)
        mine = capsule_distances(a, b, r, obs)[0, 0]
        if mine <= 1e-5:
            continue
        n_sep += 1
        ref = fcl_distance(fcl, fcl_capsule(fcl, a, b, r), fobj)
        assert mine == pytest.approx(ref, abs=1e-6)
    assert n_sep >= 200


def test_mesh_inside_sign_and_depth():
    import trimesh

    rng = np.random.default_rng(9)
    # a torus: the sign of points away from the surface agrees with the analytic torus
    scene = Scene()
    T = rand_pose(rng)
    scene.add_mesh(torus_mesh(), T)
    obs = Obstacles.from_scene(scene)
    X = rng.uniform(-0.22, 0.22, (1500, 3))
    Xw = X @ T[:3, :3].T + T[:3, 3]
    d = capsule_distances(Xw, Xw, 0.0, obs)[:, 0]
    exact = np.hypot(np.hypot(X[:, 0], X[:, 1]) - 0.15, X[:, 2]) - 0.05
    far = np.abs(exact) > 3e-3  # the 24 x 12 tessellation is within 3 mm of the torus
    assert far.sum() > 1000 and (exact < 0).sum() > 100
    np.testing.assert_array_equal(np.sign(d[far]), np.sign(exact[far]))
    # a box mesh: the depth is the deepest axis point's (the exact box signed distance)
    h = np.array([0.15, 0.1, 0.05])
    scene = Scene()
    T = rand_pose(rng)
    scene.add_mesh(trimesh.creation.box(extents=2 * h), T)
    obs = Obstacles.from_scene(scene)
    n_in = 0
    for _ in range(200):
        a = rng.uniform(-0.2, 0.2, 3)
        b = a + rng.normal(size=3) * 0.1
        r = rng.uniform(0.0, 0.03)
        want = grid_min(lambda t: box_sd(a + t[:, None] * (b - a), h)) - r  # convex in t: exact
        got = capsule_distances(T[:3, :3] @ a + T[:3, 3], T[:3, :3] @ b + T[:3, 3], r, obs)[0, 0]
        if want < -r:
            n_in += 1
            assert want - 1e-9 <= got <= want + 1e-5  # sampled then refined: never too deep
        else:
            assert got == pytest.approx(want, abs=1e-7)  # apart or only the radius overlaps: exact
    assert n_in > 30


def test_open_mesh_is_a_surface():
    import trimesh

    h = np.array([0.1, 0.1, 0.1])
    box = trimesh.creation.box(extents=2 * h)
    top = np.flatnonzero(box.face_normals[:, 2] > 0.5)
    open_box = trimesh.Trimesh(box.vertices, np.delete(box.faces, top, axis=0), process=False)
    scene = Scene()
    scene.add_mesh(open_box)
    obs = Obstacles.from_scene(scene)
    assert obs.params[0, 6] == 0.0  # open
    # a point inside: its distance to the walls, unsigned
    assert capsule_distances(np.zeros(3), np.zeros(3), 0.01, obs)[0, 0] == pytest.approx(0.09)
    # crossing a wall: the axis touches the surface, so -r, never deeper
    d = capsule_distances([-0.3, 0.0, 0.0], [0.0, 0.0, 0.0], 0.02, obs)[0, 0]
    assert d == pytest.approx(-0.02)
    # through the open top: apart from the walls
    d = capsule_distances([0.0, 0.0, 0.0], [0.0, 0.0, 0.5], 0.02, obs)[0, 0]
    assert d == pytest.approx(0.08)


def test_mesh_in_a_mixed_scene_and_contacts():
    rng = np.random.default_rng(11)
    scene = Scene()
    scene.add_box((1.0, 0.7, 0.04), transform(t=(0.0, 0.6, 0.7)))
    scene.add_mesh(torus_mesh(), transform(t=(0.2, 0.6, 0.77)))
    obs = Obstacles.from_scene(scene)
    A = rng.uniform([-0.4, 0.3, 0.65], [0.4, 0.9, 1.0], (200, 3))
    B = A + rng.normal(size=(200, 3)) * 0.1
    D = capsule_distances(A, B, 0.02, obs)
    np.testing.assert_allclose(capsule_clearance(A, B, 0.02, obs), D.min(axis=1), atol=1e-12)
    np.testing.assert_allclose(capsule_clearance(A, B, 0.02, obs, cutoff=0.03), np.minimum(D.min(axis=1), 0.03))
    c = closest_contacts(A, B, 0.02, obs)
    np.testing.assert_allclose(c.point_on_capsule - c.point_on_obstacle, c.distance[:, None] * c.normal, atol=1e-9)
