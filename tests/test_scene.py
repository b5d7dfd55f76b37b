"""Scene: ids, names, shapes, poses, batch updates, packing, the codec fixture, bad input."""

import json
from pathlib import Path

import numpy as np
import pytest
import trimesh

from eyehand.scene import MAX_ID, Scene, decode_colors, encode_ids
from eyehand.transforms import rot_axis_angle, transform

FIXTURE = json.loads((Path(__file__).parent / "data" / "codec_fixture.json").read_text())


def random_pose(rng):
    return transform(rot_axis_angle(rng.normal(size=3), rng.uniform(0, np.pi)), rng.uniform(-2, 2, size=3))


# ---------------------------------------------------------------- codec
def test_codec_matches_fixture_both_ways():
    ids = np.array([p[0] for p in FIXTURE["pairs"]])
    rgb = np.array([p[1] for p in FIXTURE["pairs"]], dtype=np.uint8)
    np.testing.assert_array_equal(encode_ids(ids), rgb)
    np.testing.assert_array_equal(decode_colors(rgb), ids)
    rgba = np.concatenate([rgb, np.full((len(rgb), 1), 255, np.uint8)], axis=1)
    np.testing.assert_array_equal(decode_colors(rgba), ids)


def test_codec_round_trip_random_ids(rng):
    ids = rng.integers(0, MAX_ID + 1, size=(37, 11))
    np.testing.assert_array_equal(decode_colors(encode_ids(ids)), ids)
    assert MAX_ID == 2**24 - 1


@pytest.mark.parametrize("bad", [-1, MAX_ID + 1])
def test_codec_rejects_unencodable_ids(bad):
    with pytest.raises(ValueError, match=str(bad)):
        encode_ids(np.array([bad]))


# ---------------------------------------------------------------- objects
def test_ids_names_get_remove():
    s = Scene()
    a = s.add_box((1, 2, 3), name="table")
    b = s.add_sphere(0.1)
    c = s.add_cylinder(0.04, 0.12, transform(t=(0, 1, 0.8)), name="glass")
    d = s.add_capsule((0, 0, 0), (0, 0, -0.3), 0.05, owner=("alice", "forearm_r"))
    assert (a, b, c, d) == (1, 2, 3, 4)
    assert s.by_name("glass").object_id == c
    assert s.get(b).name == "sphere_2"
    assert s.get(d).owner == ("alice", "forearm_r")
    assert [o.object_id for o in s.by_owner("alice")] == [d]
    np.testing.assert_allclose(s.get(c).object2world[:3, 3], (0, 1, 0.8))
    s.remove(b)
    assert b not in s and len(s) == 3
    assert [o.object_id for o in s.objects] == [a, c, d]
    with pytest.raises(ValueError, match="2"):
        s.get(b)
    e = s.add_sphere(0.2, object_id=77)
    assert e == 77 and s.add_box((1, 1, 1)) == 78


@pytest.mark.parametrize("bad", [0, -3, MAX_ID + 1])
def test_bad_ids_are_rejected(bad):
    with pytest.raises(ValueError, match=str(bad)):
        Scene().add_box((1, 1, 1), object_id=bad)


def test_duplicate_id_and_name_rejected():
    s = Scene()
    s.add_box((1, 1, 1), object_id=5, name="a")
    with pytest.raises(ValueError, match="5"):
        s.add_box((1, 1, 1), object_id=5)
    with pytest.raises(ValueError, match="'a'"):
        s.add_box((1, 1, 1), name="a")


def test_more_objects_than_the_codec_can_encode():
    s = Scene()
    s.add_sphere(0.1, object_id=MAX_ID)
    with pytest.raises(ValueError, match=str(MAX_ID)):
        s.add_sphere(0.1)


@pytest.mark.parametrize(
    "faces,verts",
    [
        (np.zeros((0, 3), int), np.eye(3)),  # no faces
        (np.array([[0, 1, 2]]), np.array([[0, 0, 0], [1, 1, 1], [2, 2, 2.0]])),  # zero area
        (np.array([[0, 1, 2]]), np.array([[0, 0, 0], [1, 0, 0], [0, np.nan, 0]])),  # NaN vertex
        (np.array([[0, 1, 5]]), np.eye(3)),  # bad index
    ],
)
def test_degenerate_mesh_rejected(faces, verts):
    m = trimesh.Trimesh(verts, faces, process=False)
    with pytest.raises(ValueError, match="mesh"):
        Scene().add_mesh(m)


@pytest.mark.parametrize("args", [((0, 1, 1),), ((1, -1, 1),)])
def test_bad_box_extents(args):
    with pytest.raises(ValueError, match="extents"):
        Scene().add_box(*args)


def test_bad_radius_named():
    with pytest.raises(ValueError, match="radius"):
        Scene().add_sphere(0.0)
    with pytest.raises(ValueError, match="height"):
        Scene().add_cylinder(0.1, -1.0)


def test_nan_pose_rejected_single_and_batch():
    s = Scene()
    a = s.add_box((1, 1, 1))
    T = np.eye(4)
    T[0, 3] = np.nan
    with pytest.raises(ValueError, match="object2world"):
        s.set_pose(a, T)
    with pytest.raises(ValueError, match="object2world"):
        s.add_box((1, 1, 1), T)
    with pytest.raises(ValueError, match="object2world"):
        s.set_poses([a], T[None])
    sheared = np.eye(4)
    sheared[0, 1] = 0.3
    with pytest.raises(ValueError, match="rigid"):
        s.set_poses([a], sheared[None])
    with pytest.raises(ValueError, match="99"):
        s.set_poses([99], np.eye(4)[None])


def test_batch_pose_update_equals_loop(rng):
    s1, s2 = Scene(), Scene()
    ids = [s1.add_capsule((0, 0, 0), (0, 0, -0.3), 0.04) for _ in range(30)]
    for _ in range(30):
        s2.add_capsule((0, 0, 0), (0, 0, -0.3), 0.04)
    poses = np.array([random_pose(rng) for _ in ids])
    order = rng.permutation(len(ids))
    s1.set_poses(np.asarray(ids)[order], poses[order])
    for i, T in zip(ids, poses):
        s2.set_pose(i, T)
    np.testing.assert_array_equal(s1.poses, s2.poses)
    np.testing.assert_array_equal(s1.pose(ids[4]), poses[4])


def test_shapes_tessellation(rng):
    s = Scene()
    p0, p1, r = np.array([0.1, 0.0, 0.05]), np.array([0.1, 0.3, -0.2]), 0.04
    c = s.add_capsule(p0, p1, r)
    V = s.get(c).mesh.vertices
    # every vertex lies on the capsule surface: distance r from the segment
    d = p1 - p0
    t = np.clip((V - p0) @ d / (d @ d), 0, 1)
    dist = np.linalg.norm(V - (p0 + t[:, None] * d), axis=1)
    np.testing.assert_allclose(dist, r, atol=1e-9)
    assert 50 <= len(s.get(c).mesh.faces) <= 100
    for oid in (c, s.add_sphere(0.3), s.add_box((0.2, 0.5, 0.1)), s.add_cylinder(0.1, 0.4)):
        m = s.get(oid).mesh
        assert m.closed
        assert np.all(np.linalg.norm(m.vertices - m.center, axis=1) <= m.radius + 1e-12)
        # outward winding: positive signed volume
        assert trimesh.Trimesh(m.vertices, m.faces, process=False).volume > 0


@pytest.mark.parametrize("ext", ["obj", "stl", "ply", "glb"])
def test_mesh_files_load(tmp_path, ext):
    src = trimesh.creation.box(extents=(0.2, 0.3, 0.4))
    path = tmp_path / f"box.{ext}"
    src.export(path)
    s = Scene()
    oid = s.add_mesh(str(path), transform(t=(1, 2, 3)))
    m = s.get(oid).mesh
    np.testing.assert_allclose(m.vertices.max(axis=0) - m.vertices.min(axis=0), (0.2, 0.3, 0.4), atol=1e-6)
    assert m.closed
    np.testing.assert_allclose(s.world_vertices(oid).mean(axis=0), (1, 2, 3), atol=1e-6)


def test_unreadable_mesh_file(tmp_path):
    p = tmp_path / "junk.obj"
    p.write_text("this is not a mesh\n")
    with pytest.raises(ValueError, match="junk.obj"):
        Scene().add_mesh(str(p))


def test_packed_geometry_follows_adds_and_removes():
    s = Scene()
    a = s.add_box((1, 1, 1))
    b = s.add_sphere(0.5)
    v0 = s.geometry_version
    pk = s.packed()
    assert pk["f_count"].tolist() == [12, 80]
    assert pk["faces"][12:].min() == pk["v_start"][1]
    s.remove(a)
    assert s.geometry_version > v0
    pk = s.packed()
    assert pk["ids"].tolist() == [b] and pk["faces"].min() == 0


def test_scene_import_stays_light():
    """``import eyehand.scene`` loads neither numba nor GL nor trimesh (they load where used)."""
    import subprocess
    import sys

    code = (
        "import sys, eyehand, eyehand.scene; "
        "bad = [m for m in ('numba', 'moderngl', 'trimesh', 'viser') if m in sys.modules]; "
        "print(bad); sys.exit(1 if bad else 0)"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr


def test_ids_slots_and_removal_count_follow_random_adds_and_removes():
    """``ids`` (kept as an array), the slot lookup of ``set_poses`` and ``removal_count`` against the
    object list over 2000 seeded adds and removes."""
    from eyehand.scene import Scene
    from eyehand.transforms import transform

    rng = np.random.default_rng(0)
    sc = Scene()
    removed = 0
    for k in range(2000):
        if len(sc) and rng.random() < 0.3:
            sc.remove(int(rng.choice(sc.ids)))
            removed += 1
        else:
            free = int(rng.integers(1, 5000))
            sc.add_sphere(0.1, object_id=free if rng.random() < 0.2 and free not in sc else None)
        want = np.array([o.object_id for o in sc.objects], dtype=np.int32)
        assert np.array_equal(sc.ids, want) and sc.removal_count == removed
        if k % 97 == 0 and len(sc):
            pick = rng.choice(want, size=min(5, len(want)), replace=False)
            T = np.stack([transform(t=(float(i), 0.0, 0.0)) for i in range(len(pick))])
            sc.set_poses(pick, T)
            for i, oid in enumerate(pick):
                assert sc.pose(int(oid))[0, 3] == float(i)
