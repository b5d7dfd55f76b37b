"""Culling and level of detail of the builtin renderer against the full-detail render.

Grid culling is exact (the same image as testing every object); level of detail (far objects as
their bounding box, the smallest not drawn) keeps at least 99% of the ids that have
``AGREEMENT_MIN_PIXELS`` pixels at full detail, with their image boxes' centres close.
"""

from __future__ import annotations

import numpy as np
import pytest

from eyehand.scenarios import build_world, load
from eyehand.transforms import rot_x, rot_z, transform
from eyehand.vision import Camera, make_renderer, raster


@pytest.fixture(scope="module")
def crowd_scene():
    w = build_world(load("bar-crowd", agents=1000, seed=0), record=False, threads=1)
    return w.scene


def _views(rng, n, span):
    """Random eyes in the crowd at seated to standing eye height, any heading, pitch -40..10 deg."""
    out = []
    for _ in range(n):
        p = (rng.uniform(-2, span + 2), rng.uniform(-2, span + 2), rng.uniform(1.1, 1.7))
        R = rot_z(rng.uniform(-np.pi, np.pi)) @ rot_x(np.radians(rng.uniform(-40, 10)))
        out.append(transform(R, p))
    return out


def _boxes(ids):
    """id -> (pixel count, box centre u, v) for every id in the image."""
    out = {}
    jj, ii = np.nonzero(ids)
    v = ids[jj, ii]
    for oid in np.unique(v):
        m = v == oid
        out[int(oid)] = (int(m.sum()), 0.5 * (ii[m].min() + ii[m].max() + 1), 0.5 * (jj[m].min() + jj[m].max() + 1))
    return out


def test_lod_agrees_with_full_detail_on_ids_and_boxes(crowd_scene):
    scene = crowd_scene
    cam = Camera()
    full = make_renderer("builtin", cam, lod=False, occlusion=False)  # the counts below: level of detail only
    lod = make_renderer("builtin", cam, lod=True, occlusion=False)
    rng = np.random.default_rng(17)
    kept = total = 0
    shifts = []
    coarse = culled = drawn_full = extra = n_lod = 0
    for eye in _views(rng, 200, 77.5):
        a = _boxes(full.render(scene, eye)[0].copy())
        drawn_full += full.objects_drawn
        b = _boxes(lod.render(scene, eye)[0])
        coarse += lod.objects_coarse
        culled += full.objects_drawn - lod.objects_drawn
        for oid, (n, u, v) in a.items():
            if n < raster.AGREEMENT_MIN_PIXELS:
                continue
            total += 1
            if oid in b and b[oid][0] >= 2:  # seen, and enough pixels for an observation
                kept += 1
                shifts.append(np.hypot(b[oid][1] - u, b[oid][2] - v))
        # ids that appear only because an occluder in front of them was culled or boxed
        big = [oid for oid, (n, _, _) in b.items() if n >= raster.AGREEMENT_MIN_PIXELS]
        extra += sum(oid not in a for oid in big)
        n_lod += len(big)
    shifts = np.asarray(shifts)
    assert total > 5000  # the views do see the crowd
    assert coarse > 10000 and culled > 100000  # and level of detail did work
    assert kept / total >= 0.99, (kept, total)
    assert extra / n_lod <= 0.01, (extra, n_lod)
    print(
        f"kept {kept}/{total}, extra {extra}/{n_lod}, centre shift px p50/p99/max "
        f"{np.percentile(shifts, [50, 99, 100])}, coarse {coarse}, culled {culled} of {drawn_full}"
    )
    assert np.median(shifts) == 0.0 and np.percentile(shifts, 99) <= 2.0, np.percentile(shifts, [50, 99, 100])


def test_grid_culling_is_exact(crowd_scene, monkeypatch):
    """Without level of detail the grid changes nothing: the same image as one cell holding all."""
    scene = crowd_scene
    cam = Camera()
    r = make_renderer("builtin", cam, lod=False)
    rng = np.random.default_rng(3)
    views = _views(rng, 12, 77.5)
    grid = [tuple(a.copy() for a in r.render(scene, e)) for e in views]
    ix = dict(scene.spatial_index())
    n = len(scene)
    one = dict(
        ix,
        cells=np.array([[0.0, 0.0, 0.0, 1e9, ix["spheres"][:, 3].max()]]),
        cell_start=np.array([0, n], dtype=np.int64),
        members=np.arange(n, dtype=np.int64),
    )
    monkeypatch.setattr(type(scene), "spatial_index", lambda self: one)
    for e, (ids, dep) in zip(views, grid):
        ids1, dep1 = r.render(scene, e)
        np.testing.assert_array_equal(ids1, ids)
        np.testing.assert_array_equal(dep1, dep)
    assert (grid[0][0] > 0).sum() > 1000


def test_near_objects_are_drawn_at_full_detail():
    """Objects projecting above LOD_MID_PX are drawn at full detail, one between LOD_PX and
    LOD_MID_PX with its coarse mesh (same id, about the same box), one under CULL_PX not at all."""
    from eyehand.scene import Scene

    s = Scene()
    cam = Camera()
    arm = s.add_capsule((0, 0, 0), (0, 0, -0.25), 0.035, transform(t=(0.1, 0.6, 0.1)))
    near = s.add_sphere(0.15, transform(t=(0.4, 1.2, 0.0)))
    # about 1.3 px of radius, centred on a pixel centre: culled; about 3 px: the coarse mesh
    far = s.add_sphere(0.1, transform(t=(0.5 * 5.0 / cam.fx, 5.0, -0.5 * 5.0 / cam.fy)))
    mid = s.add_sphere(0.15, transform(t=(-0.3, 3.0, 0.0)))
    a = make_renderer("builtin", cam, lod=False).render(s, np.eye(4))[0]
    r = make_renderer("builtin", cam, lod=True)
    b = r.render(s, np.eye(4))[0]
    assert far in a and far not in b and mid in b and arm in b and near in b
    changed = (a == far) | (a == mid) | (b == mid)
    np.testing.assert_array_equal(a[~changed], b[~changed])
    assert r.objects_drawn == 3 and r.objects_coarse == 0 and r.objects_mid == 1
    box_a, box_b = _boxes(a)[mid], _boxes(b)[mid]
    assert abs(box_a[1] - box_b[1]) <= 0.5 and abs(box_a[2] - box_b[2]) <= 0.5
    assert 0.7 <= box_b[0] / box_a[0] <= 1.3  # about the same pixels


def test_coarse_meshes_are_closed_outward_and_near_the_surface():
    from eyehand.vision.lod import SCALE, coarse_mesh

    for shape, params in (
        ("sphere", {"radius": 0.2}),
        ("cylinder", {"radius": 0.1, "height": 0.3}),
        ("capsule", {"p0": (0.0, 0.1, 0.0), "p1": (0.2, 0.3, -0.1), "radius": 0.05}),
    ):
        V, F = coarse_mesh(shape, params)
        # closed: every edge is shared by exactly two faces, in opposite directions
        edges = {(int(F[k, i]), int(F[k, (i + 1) % 3])) for k in range(len(F)) for i in range(3)}
        assert len(edges) == 3 * len(F) and all((b, a) in edges for a, b in edges)
        c = V.mean(axis=0)
        n = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
        assert np.all(np.einsum("ij,ij->i", n, V[F].mean(axis=1) - c) > 0)  # outward
        r = params["radius"]
        if shape == "sphere":
            np.testing.assert_allclose(np.linalg.norm(V, axis=1), SCALE * r)
    assert coarse_mesh("box", {"extents": (1, 1, 1)}) is None


def test_lod_flag_must_be_a_bool():
    with pytest.raises(ValueError, match="lod must be True or False, got 'yes'"):
        make_renderer("builtin", Camera(), lod="yes")


def test_index_follows_poses():
    from eyehand.scene import Scene

    s = Scene()
    a = s.add_box((0.2, 0.2, 0.2), transform(t=(0, 2, 0)))
    r = make_renderer("builtin", Camera(), lod=False)
    assert a in r.render(s, np.eye(4))[0]
    s.set_pose(a, transform(t=(0, -2, 0)))  # behind the eye: the index must see the move
    assert a not in r.render(s, np.eye(4))[0]
    s.set_poses(np.array([a]), transform(t=(0.5, 3, 0))[None])
    assert a in r.render(s, np.eye(4))[0]
    assert s.spatial_index()["version"] == s.pose_version


def test_level_reach_bounds_every_vertex(crowd_scene):
    """render_geometry's per-level reach (spheres[:, 4:7]) is the farthest vertex of that level
    from the sphere centre (at least the radius): the renderer skips clipping on it."""
    from eyehand.vision.lod import render_geometry

    g = render_geometry(crowd_scene)
    V, slots, sph = g["V"], g["slots"], g["spheres"]
    assert sph.shape == (len(slots), 7)
    rng = np.random.default_rng(5)
    for s in rng.choice(len(slots), 300, replace=False).tolist() + [0, len(slots) - 1]:
        for col, (v0, vn) in zip((4, 5, 6), ((slots[s, 0], slots[s, 1]), (slots[s, 6], 8), (slots[s, 8], slots[s, 9]))):
            d = np.linalg.norm(V[v0 : v0 + vn] - sph[s, :3], axis=1)
            far = max(float(d.max()) if vn else 0.0, float(sph[s, 3]))
            assert sph[s, col] == far
    assert (sph[:, 5] > sph[:, 3]).any()  # box corners do reach beyond the sphere


def test_clip_free_path_draws_the_same_image(crowd_scene):
    """Objects whose drawn level lies wholly inside near..far and the guard band skip outcodes and
    clipping; with that path switched off (reach set huge) every image is the same, bit for bit,
    with and without level of detail, including views from inside the crowd (near-plane clipping)."""
    rng = np.random.default_rng(11)
    views = _views(rng, 16, 77.5)
    for lod in (True, False):
        fast = make_renderer("builtin", Camera(), lod=lod)
        slow = make_renderer("builtin", Camera(), lod=lod)
        slow.render(crowd_scene, views[0])
        sph = slow._spheres.copy()
        sph[:, 4:7] = 1e12
        slow._spheres = sph
        # a mutant that claims every level reaches no further than its centre takes the clip-free
        # path for objects that do cross the near plane: its images must differ somewhere, or the
        # path under test would never be taken
        wrong = make_renderer("builtin", Camera(), lod=lod)
        wrong.render(crowd_scene, views[0])
        sph0 = wrong._spheres.copy()
        sph0[:, 4:7] = 0.0  # the reach only: culling by the sphere is unchanged
        wrong._spheres = sph0
        drawn = differ = 0
        for e in views:
            a, b = fast.render(crowd_scene, e)
            c, d = slow.render(crowd_scene, e)
            assert a.tobytes() == c.tobytes() and b.tobytes() == d.tobytes()
            drawn += fast.objects_drawn
            differ += wrong.render(crowd_scene, e)[0].tobytes() != a.tobytes()
        assert drawn > 16 * 50
        assert differ > 0


def test_shared_meshes_equal_each_slots_own_copy(crowd_scene):
    """render_geometry keeps one copy per distinct mesh, box and coarse mesh; every slot's rows
    there are its own packed vertices and faces (relative to its first vertex) and its own coarse
    mesh, bit for bit."""
    from eyehand.vision.lod import coarse_mesh, render_geometry

    g, pk = render_geometry(crowd_scene), crowd_scene.packed()
    n_coarse = 0
    V, F, slots = g["V"], g["F"], g["slots"]
    assert len(V) < len(pk["vertices"]) // 100  # a crowd's segments share a few dozen meshes
    rng = np.random.default_rng(2)
    for s in rng.choice(len(slots), 400, replace=False).tolist() + [0, len(slots) - 1]:
        a, n, b, m = (int(pk[k][s]) for k in ("v_start", "v_count", "f_start", "f_count"))
        v0, f0 = slots[s, 0], slots[s, 2]
        assert slots[s, 1] == n and slots[s, 3] == m
        assert V[v0 : v0 + n].tobytes() == pk["vertices"][a : a + n].tobytes()
        np.testing.assert_array_equal(F[f0 : f0 + m].astype(np.int64) - v0, pk["faces"][b : b + m].astype(np.int64) - a)
        v0, f0 = slots[s, 6], slots[s, 7]
        assert V[v0 : v0 + 8].tobytes() == pk["lod_vertices"][8 * s : 8 * s + 8].tobytes()
        np.testing.assert_array_equal(
            F[f0 : f0 + 12].astype(np.int64) - v0, pk["lod_faces"][12 * s : 12 * s + 12].astype(np.int64) - 8 * s
        )
        obj = crowd_scene.objects[s]  # the coarse level: the object's own coarse mesh (none for a box)
        cm = coarse_mesh(obj.shape, obj.params)
        v0, n, f0, m = (int(x) for x in slots[s, 8:12])
        if cm is None:
            assert n == 0 and m == 0
            continue
        assert (n, m) == (len(cm[0]), len(cm[1]))
        assert V[v0 : v0 + n].tobytes() == np.asarray(cm[0], dtype=np.float64).tobytes()
        np.testing.assert_array_equal(F[f0 : f0 + m].astype(np.int64) - v0, np.asarray(cm[1], dtype=np.int64))
        n_coarse += 1
    assert n_coarse > 50  # body segments (capsules) have a coarse level
