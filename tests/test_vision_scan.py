"""Box scan, observations, distance biases, visibility states, percepts and place queries."""

import numpy as np
import pytest

from eyehand.scene import Scene
from eyehand.transforms import rot_axis_angle, spherical_from_cartesian, transform
from eyehand.vision import Camera, Scanner, make_renderer, perceive, scan, visibility
from eyehand.vision.scan import box_centers_in_view

EYE = np.eye(4)


def reference_boxes(ids, depth):
    """Independent numpy path for the scan statistics."""
    out = {}
    for oid in np.unique(ids):
        if oid == 0:
            continue
        jj, ii = np.nonzero(ids == oid)
        d = depth[ids == oid]
        out[int(oid)] = (len(jj), ii.min(), ii.max(), jj.min(), jj.max(), d.min(), d.max())
    return out


def test_scan_kernel_equals_numpy_reference(rng):
    for trial in range(5):
        ids = (rng.integers(0, 9, size=(37, 23)) * rng.integers(1, 2000)).astype(np.int32)
        ids[rng.random(ids.shape) < 0.3] = 0
        depth = rng.uniform(0.1, 5, size=ids.shape).astype(np.float32)
        depth[ids == 0] = np.inf
        oid, box, dep = Scanner(capacity=2).boxes(ids, depth)  # forces the table to grow
        ref = reference_boxes(ids, depth)
        assert oid.tolist() == sorted(ref)
        for k, i in enumerate(oid):
            assert tuple(box[k]) == ref[int(i)][:5]
            assert tuple(dep[k]) == pytest.approx(ref[int(i)][5:], rel=0, abs=0)


def test_scan_box_centre_and_min_pixels():
    cam = Camera(8, 6, 90, 60)
    ids = np.zeros((6, 8), np.int32)
    depth = np.full((6, 8), np.inf, np.float32)
    ids[1:3, 2:6] = 5  # rows 1..2, columns 2..5
    depth[1:3, 2:6] = np.array([[1.0, 1.5, 2.0, 2.0], [1.0, 1.0, 1.0, 3.0]], np.float32)
    ids[5, 7] = 9  # a speck
    depth[5, 7] = 4.0
    obs = scan(ids, depth, cam, time=2.5)
    assert list(obs) == [5]
    o = obs[5]
    assert o.pixel_count == 8 and o.time == 2.5 and o.object_id == 5
    p = cam.unproject(4.0, 2.0, 2.0)  # centre (u = (2 + 5 + 1) / 2, v = (1 + 2 + 1) / 2, d = 2)
    np.testing.assert_allclose(o.p_in_view(), p, atol=1e-12)
    np.testing.assert_allclose(spherical_from_cartesian(p), (o.distance, o.azimuth, o.elevation))
    assert list(scan(ids, depth, cam, 0.0, min_pixels=1)) == [5, 9]
    with pytest.raises(ValueError, match="min_pixels"):
        scan(ids, depth, cam, 0.0, min_pixels=0)
    with pytest.raises(ValueError, match="ids"):
        scan(ids.astype(np.int64), depth, cam, 0.0)


def random_view_scene(rng, n):
    s = Scene()
    for k in range(n):
        T = transform(
            rot_axis_angle(rng.normal(size=3), rng.uniform(0, np.pi)),
            (rng.uniform(-1.5, 1.5), rng.uniform(1.5, 4), rng.uniform(-1, 1)),
        )
        if k % 2:
            s.add_box(rng.uniform(0.1, 0.4, size=3), T)
        else:
            s.add_sphere(rng.uniform(0.1, 0.25), T)
    return s


def test_direction_within_one_pixel_of_visible_box_centre(rng):
    """Projection of the vertices gives the exact image box of a convex object; the observed
    direction is within one pixel's angle of the ray through that box's centre."""
    cam = Camera()
    r = make_renderer("builtin", cam)
    checked = 0
    for trial in range(8):
        s = random_view_scene(rng, 6)
        ids, depth = r.render(s, EYE)
        obs = scan(ids, depth, cam, 0.0)
        for o in s.objects:
            P = o.mesh.vertices @ o.object2world[:3, :3].T + o.object2world[:3, 3]
            uvd = cam.project(P)
            if not np.all(cam.in_view(P)) or o.object_id not in obs:
                continue
            # skip objects that overlap another in the image (occluded or occluding)
            box = (uvd[:, 0].min(), uvd[:, 0].max(), uvd[:, 1].min(), uvd[:, 1].max())
            sub = ids[int(box[2]) : int(np.ceil(box[3])), int(box[0]) : int(np.ceil(box[1]))]
            if np.any((sub != 0) & (sub != o.object_id)):
                continue
            d_true = cam.unproject(0.5 * (box[0] + box[1]), 0.5 * (box[2] + box[3]), 1.0)
            d_obs = obs[o.object_id].p_in_view()
            ang = np.arccos(np.clip(d_true @ d_obs / np.linalg.norm(d_true) / np.linalg.norm(d_obs), -1, 1))
            u_c, v_c = 0.5 * (box[0] + box[1]), 0.5 * (box[2] + box[3])
            assert ang <= 1.0 / min(cam.fx, cam.fy) + 1e-9, (trial, o.object_id, ang)
            checked += 1
            assert cam.pixel_angle(u_c, v_c) <= cam.pixel_angle()
    assert checked >= 10


def test_sphere_distance_error_below_radius(rng):
    cam = Camera()
    r = make_renderer("builtin", cam)
    errs = []
    for _ in range(20):
        rad = rng.uniform(0.03, 0.2)
        c = np.array([rng.uniform(-1, 1), rng.uniform(0.6, 3), rng.uniform(-0.8, 0.8)])
        if not cam.in_view(c)[0]:
            continue
        s = Scene()
        oid = s.add_sphere(rad, transform(t=c))
        obs = perceive(r, s, EYE, 0.0).observations[oid]
        err = np.linalg.norm(obs.p_in_view() - c)
        assert err < rad
        assert obs.distance < np.linalg.norm(c)  # front surface only: nearer
        errs.append(err)
    assert len(errs) >= 10


def test_oblique_box_depth_bias_is_nearer(rng):
    """Only front surfaces reach the depth buffer: the box-centre depth is nearer than the true
    centre, face-on and obliquely (corner toward the eye), and the bias changes with the view."""
    cam = Camera()
    r = make_renderer("builtin", cam)
    bias_face, bias_oblique = [], []
    for _ in range(10):
        c = np.array([rng.uniform(-0.5, 0.5), rng.uniform(1.0, 3.0), rng.uniform(-0.4, 0.4)])
        e = rng.uniform(0.15, 0.4, size=3)
        s = Scene()
        R = rot_axis_angle((0, 0, 1), np.radians(45)) @ rot_axis_angle((1, 0, 0), np.radians(35))
        b = s.add_box(e, transform(R, c))
        o = perceive(r, s, EYE, 0.0).observations[b]
        bias_oblique.append(o.p_in_view()[1] - c[1])
        s.set_pose(b, transform(t=c))
        o = perceive(r, s, EYE, 0.0).observations[b]
        bias_face.append(o.p_in_view()[1] - c[1])
    assert max(bias_oblique) < 0 and max(bias_face) < 0
    assert np.mean(np.abs(np.subtract(bias_oblique, bias_face))) > 0.01


def test_partial_occlusion_increases_position_error(rng):
    cam = Camera()
    r = make_renderer("builtin", cam)
    free, hidden = [], []
    for _ in range(12):
        c = np.array([rng.uniform(-0.6, 0.6), rng.uniform(1.5, 3), rng.uniform(-0.5, 0.5)])
        s = Scene()
        oid = s.add_box((0.3, 0.3, 0.3), transform(t=c))
        free.append(np.linalg.norm(perceive(r, s, EYE, 0.0).observations[oid].p_in_view() - c))
        # a wall in front covering the left half of the object (as seen from the eye)
        front = c * 0.6
        s.add_box((0.3 * 0.6, 0.02, 0.6), transform(t=front - (0.09, 0, 0)))
        p = perceive(r, s, EYE, 0.0)
        assert p.pixel_counts[oid] < 0.7 * perceive(r, Scene(), EYE, 0.0).pixel_counts.get(oid, 10**9)
        hidden.append(np.linalg.norm(p.observations[oid].p_in_view() - c))
    assert np.mean(hidden) > np.mean(free) * 1.5


def test_visibility_states_and_place_queries():
    s = Scene()
    seen = s.add_sphere(0.1, transform(t=(0.5, 2, 0)))
    behind = s.add_sphere(0.1, transform(t=(0, -2, 0)))
    wall = s.add_box((1, 0.05, 1), transform(t=(-0.5, 1.5, 0)))
    hidden = s.add_sphere(0.1, transform(t=(-0.5, 3, 0)))
    tiny = s.add_sphere(0.002, transform(t=(0.3, 8, 0.5)))
    gone = s.add_sphere(0.1, transform(t=(0.2, 1, 0.3)))
    s.remove(gone)
    r = make_renderer("builtin")
    p = perceive(r, s, EYE, time=4.0)
    assert set(p.observations) == {seen, wall}
    assert visibility(p, s, seen) == "visible"
    assert visibility(p, s, behind) == "outside_fov"
    assert visibility(p, s, hidden) == "occluded"
    assert visibility(p, s, tiny) == "too_small"
    assert visibility(p, s, gone) == "absent"
    # places: the remembered place of the hidden sphere is in view and covered by the wall
    assert p.place_in_view((-0.5, 3, 0)) and p.place_covered((-0.5, 3, 0))
    assert p.place_in_view((0.6, 3, -0.4)) and not p.place_covered((0.6, 3, -0.4))
    assert not p.place_in_view((0, -2, 0)) and not p.place_covered((0, -2, 0))
    assert p.place_covered((0.5, 2.5, 0)) and not p.place_covered((0.5, 2.5, 0), ignore_ids=[seen])
    np.testing.assert_allclose(p.p_in_view_from_world((1, 2, 3)), (1, 2, 3))
    assert p.id_at((0.5, 2, 0)) == seen
    assert p.time == 4.0 and p.elapsed_s > 0 and p.ids.shape == (128, 128)
    with pytest.raises(ValueError, match="p_in_view"):
        p.place_in_view((np.nan, 1, 0))


def test_percept_keeps_its_own_images_and_pose():
    s = Scene()
    a = s.add_sphere(0.2, transform(t=(0, 2, 0)))
    r = make_renderer("builtin")
    eye = np.eye(4)
    p1 = perceive(r, s, eye, 0.0)
    eye[0, 3] = 5.0
    s.set_pose(a, transform(t=(0, 2, 3)))
    p2 = perceive(r, s, np.eye(4), 1.0)
    assert a in p1.observations and a not in p2.observations
    assert p1.eye2world[0, 3] == 0.0 and p1.ids is not p2.ids
    with pytest.raises(ValueError, match="time"):
        perceive(r, s, np.eye(4), float("nan"))


def test_box_centres_helper_matches_observations(rng):
    cam = Camera()
    s = random_view_scene(rng, 8)
    r = make_renderer("builtin", cam)
    ids, depth = r.render(s, EYE)
    oid, box, dep = Scanner().boxes(ids, depth)
    P = box_centers_in_view(box, dep, cam)
    obs = scan(ids, depth, cam, 0.0, min_pixels=1)
    for k, i in enumerate(oid):
        np.testing.assert_allclose(obs[int(i)].p_in_view(), P[k], atol=1e-12)


def test_fast_observation_path_equals_the_constructor(rng):
    """observations_from_boxes builds Observations through slot setters for speed; they must
    equal (and hash like) ones made by the dataclass constructor from the same numbers."""
    from eyehand.vision.observation import Observation
    from eyehand.vision.scan import _FAST_NEW, observations_from_boxes, spherical_of_boxes

    assert _FAST_NEW is not None  # Observation is still a plain slotted dataclass
    cam = Camera()
    s = random_view_scene(rng, 10)
    ids, depth = make_renderer("builtin", cam).render(s, EYE)
    oid, box, dep = Scanner().boxes(ids, depth)
    obs = observations_from_boxes(oid, box, dep, cam, 3.0, min_pixels=1)
    sph = np.empty((len(oid), 3))
    spherical_of_boxes(box, dep, cam.fx, cam.fy, cam.cx, cam.cy, sph)
    for k, i in enumerate(oid.tolist()):
        ref = Observation(i, sph[k, 1], sph[k, 2], sph[k, 0], 3.0, int(box[k, 0]))
        assert type(obs[i]) is Observation and obs[i] == ref and hash(obs[i]) == hash(ref)


def reference_cuts(ids, depth, margin):
    """Pixel by pixel, plain Python: the (6,) cut statistics of every id (Scanner.boxes_and_cuts)."""
    H, W = ids.shape
    out = {}
    for y in range(H):
        for x in range(W):
            oid = int(ids[y, x])
            if oid == 0:
                continue
            c = out.setdefault(oid, [W, -1, H, -1, 0, 0])
            edge = cut = x in (0, W - 1) or y in (0, H - 1)
            front = float(depth[y, x]) - margin
            for dx, dy, k, val in ((-1, 0, 0, x), (1, 0, 1, x), (0, -1, 2, y), (0, 1, 3, y)):
                xx, yy = x + dx, y + dy
                if 0 <= xx < W and 0 <= yy < H and ids[yy, xx] != oid:
                    edge = True
                    if ids[yy, xx] != 0 and depth[yy, xx] < front:
                        cut = True
                        c[k] = min(c[k], val) if k in (0, 2) else max(c[k], val)
            c[4] += edge
            c[5] += edge and cut
    return out


def test_run_scan_equals_pixel_by_pixel_reference(rng):
    """The scan visits runs of one id per row; its box, depth and cut statistics equal a plain
    pixel-by-pixel pass on random images of blocks (long runs), specks and single-pixel rows."""
    for trial in range(12):
        H, W = int(rng.integers(1, 30)), int(rng.integers(1, 30))
        ids = np.zeros((H, W), np.int32)
        for _ in range(int(rng.integers(0, 12))):
            y0, x0 = int(rng.integers(0, H)), int(rng.integers(0, W))
            ids[y0 : y0 + int(rng.integers(1, 12)), x0 : x0 + int(rng.integers(1, 15))] = rng.integers(1, 7)
        specks = rng.random(ids.shape) < 0.05
        ids[specks] = rng.integers(0, 9, size=int(specks.sum()))
        depth = rng.uniform(0.5, 3.0, size=ids.shape).astype(np.float32)
        depth[ids == 0] = np.inf
        margin = [0.0, 0.01, 0.5][trial % 3]
        oid, box, dep, cut = Scanner(capacity=2).boxes_and_cuts(ids, depth, margin)
        ref_box, ref_cut = reference_boxes(ids, depth), reference_cuts(ids, depth, margin)
        assert oid.tolist() == sorted(ref_box) == sorted(ref_cut)
        for k, i in enumerate(oid.tolist()):
            assert tuple(box[k]) == ref_box[i][:5]
            assert (dep[k, 0], dep[k, 1]) == ref_box[i][5:]
            assert cut[k].tolist() == ref_cut[i]


def test_look_equals_the_separate_steps(rng):
    """Scanner.look (one numba call) gives the same arrays, bit for bit, as boxes_and_cuts then
    observation_table, and the same pixel counts as a dict of every id."""
    from eyehand.vision.scan import observation_table

    cam = Camera(40, 30, 100, 80)
    r = make_renderer("builtin", cam)
    for trial in range(4):
        s = random_view_scene(rng, 12)
        ids, depth = r.render(s, EYE)
        for mp in (1, 2, 5):
            table, counts = Scanner(capacity=2).look(ids, depth, cam, 1.5, mp)
            oid, box, dep, cut = Scanner().boxes_and_cuts(ids, depth)
            ref = observation_table(oid, box, dep, cam, 1.5, mp, cut=cut)
            for name in ("ids", "sph", "pixels", "box", "depth_range", "cut", "outline_seen", "sigma"):
                a, b = getattr(table, name), getattr(ref, name)
                assert a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == np.ascontiguousarray(b).tobytes()
            assert list(table) == list(ref) and [table[i] for i in table] == [ref[i] for i in ref]
            full = dict(zip(oid.tolist(), box[:, 0].tolist()))
            assert counts == full and dict(counts) == full and len(counts) == len(full)
            assert all(counts.get(i, 0) == full.get(i, 0) for i in range(0, 20))
            assert (99999 in counts) is False and counts.get(99999, 0) == 0


def test_perceive_pixel_counts_mapping():
    cam = Camera(16, 12, 90, 60)
    s = Scene()
    a = s.add_box((0.4, 0.4, 0.4), transform(np.eye(3), (0.0, 2.0, 0.0)))
    p = perceive(make_renderer("builtin", cam), s, EYE, 0.0)
    ids = p.ids
    assert p.pixel_counts[a] == int((ids == a).sum()) > 0 and p.pixel_counts.get(a + 1, 0) == 0
    assert list(p.pixel_counts.items()) == [(a, int((ids == a).sum()))]
    with pytest.raises(KeyError):
        p.pixel_counts[a + 1]


def test_look_rejects_bad_input_naming_it():
    cam = Camera(width=32, height=24)
    sc = Scanner()
    ids = np.zeros((24, 32), dtype=np.int32)
    depth = np.full((24, 32), np.inf, dtype=np.float32)
    with pytest.raises(ValueError, match="16 x 12 but the camera is 32 x 24"):
        sc.look(ids[:12, :16].copy(), depth[:12, :16].copy(), cam, 0.0)
    with pytest.raises(TypeError, match="camera must be an eyehand Camera"):
        sc.look(ids, depth, None, 0.0)
    for bad in (0, -1, 2.5, True):
        with pytest.raises(ValueError, match="min_pixels"):
            sc.look(ids, depth, cam, 0.0, min_pixels=bad)
    for bad in (float("nan"), float("inf"), "1.0", None):
        with pytest.raises(ValueError, match="time must be"):
            sc.look(ids, depth, cam, bad)
    table, counts = sc.look(ids, depth, cam, 1.5)
    assert len(table) == 0 and dict(counts) == {}
