"""Meshes a user brings: files (STL, OBJ, glTF) in one folder, the scenario in another, run from a
third; scale, orientation and colour apply; every shape is reached; bad input names value and file."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
import trimesh
from scipy.spatial.transform import Rotation

from eyehand import World
from eyehand.behaviour.grasp import object_half_width, palm_aim, true_grasp_point
from eyehand.scenarios import ScenarioError, build_world, duration, load
from eyehand.world.agent import GOAL_LIFT_STEP_M

TABLE_TOP_Z = 0.72  # the bar table: extents (1.0, 0.7, 0.04) centred at z = 0.70
SPOT = (0.20, 0.58)  # where bar-visible's glass stands: in front of alice's right shoulder


def _centred(m: trimesh.Trimesh) -> trimesh.Trimesh:
    m.apply_translation(-m.bounds.mean(axis=0))  # the file's origin at the middle of its box
    return m


def _l_block() -> trimesh.Trimesh:
    """An L in plan (12 x 10 cm, 4 cm wide arms), 5 cm tall: concave."""
    V2 = np.array([[0, 0], [0.12, 0], [0.12, 0.04], [0.04, 0.04], [0.04, 0.10], [0, 0.10]], float)
    F2 = np.array([[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 5]])
    return _centred(trimesh.creation.extrude_triangulation(V2, F2, 0.05))


def _cup() -> trimesh.Trimesh:
    """A cup 8 cm across, 10 cm tall, 6 mm walls: open top, a cavity inside."""
    profile = np.array([[0.0, 0.0], [0.04, 0.0], [0.04, 0.10], [0.034, 0.10], [0.034, 0.008], [0.0, 0.008]])
    return _centred(trimesh.creation.revolve(profile, sections=32))


# name: (file, mesh as stored, scenario keys, world-space extents expected once placed)
CASES = {
    # stored lying along x (10 x 6 x 6 cm at scale 1); scale then a quarter turn about y stand it up
    "box": (
        "box.stl",
        lambda: trimesh.creation.box(extents=(0.125, 0.06, 0.075)),
        {"scale": [0.8, 1.0, 0.8], "quaternion": [0.7071068, 0.0, 0.7071068, 0.0]},
        (0.06, 0.06, 0.10),
    ),
    # a cylinder stored with its axis along x; rpy pitch 90 deg stands it on the table
    "cylinder": (
        "cylinder.obj",
        lambda: trimesh.creation.cylinder(
            radius=0.0175,
            height=0.06,
            sections=24,
            transform=trimesh.transformations.rotation_matrix(np.pi / 2, (0, 1, 0)),
        ),
        {"scale": 2.0, "rpy_deg": [0.0, 90.0, 0.0]},
        (0.07, 0.07, 0.12),
    ),
    "torus": ("torus.glb", lambda: trimesh.creation.torus(0.04, 0.012), {"heading_deg": 30.0}, (0.104, 0.104, 0.024)),
    # a quarter turn clockwise puts the L's notch at its front right, in front of the right shoulder
    "l-block": ("l-block.obj", _l_block, {"rpy_deg": [0.0, 0.0, -90.0]}, (0.10, 0.12, 0.05)),
    "cup": ("cup.glb", _cup, {"scale": [1.0, 1.0, 1.0]}, (0.08, 0.08, 0.10)),
}


def _toml_value(v) -> str:
    if isinstance(v, str):
        return f'"{v}"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    return repr(v)


def scenario_text(path: str, keys: dict, height: float, reach: bool = True) -> str:
    lines = [
        "[world]",
        "duration = 4.0",
        "",
        "[[objects]]",
        'name = "table"',
        'shape = "box"',
        "extents = [1.0, 0.7, 0.04]",
        "position = [0.0, 0.62, 0.70]",
        "",
        "[[objects]]",
        'name = "thing"',
        'shape = "mesh"',
        f'path = "{path}"',
        f"position = [{SPOT[0]}, {SPOT[1]}, {TABLE_TOP_Z + height / 2}]",
        *(f"{k} = {_toml_value(v)}" for k, v in keys.items()),
        "",
        "[[agents]]",
        'name = "alice"',
        'posture = "seated"',
        "gaze_deg = [0.0, -30.0]",
        "",
    ]
    if reach:
        lines += ["[[events]]", "at = 0.5", 'do = "reach"', 'agent = "alice"', 'target = "thing"', ""]
    return "\n".join(lines)


@pytest.fixture(scope="module")
def folders(tmp_path_factory):
    """meshes/ (the files), scenarios/ (the TOML, using ../meshes/...), elsewhere/ (the cwd)."""
    root = tmp_path_factory.mktemp("user")
    meshes, scenarios, elsewhere = root / "meshes", root / "scenarios", root / "elsewhere"
    for d in (meshes, scenarios, elsewhere):
        d.mkdir()
    for name, (file, make, keys, ext) in CASES.items():
        m = make()
        if name == "cup":
            m.visual.face_colors = [200, 40, 30, 255]  # a file with its own colour
        m.export(meshes / file)
        (scenarios / f"{name}.toml").write_text(scenario_text(f"../meshes/{file}", keys, ext[2]))
    return root


@pytest.fixture
def in_elsewhere(folders, monkeypatch):
    monkeypatch.chdir(folders / "elsewhere")
    return folders


def _thing(w):
    return w.scene.by_name("thing")


@pytest.mark.parametrize("name", list(CASES))
def test_scale_and_orientation_apply(in_elsewhere, name):
    file, _, keys, ext = CASES[name]
    data = load(str(in_elsewhere / "scenarios" / f"{name}.toml"))
    assert data["objects"][1]["path"] == str((in_elsewhere / "meshes" / file).resolve())
    w = build_world(data, record=False)
    V = w.scene.world_vertices(_thing(w).object_id)
    centre = np.array([SPOT[0], SPOT[1], TABLE_TOP_Z + ext[2] / 2])
    np.testing.assert_allclose(V.max(axis=0) - V.min(axis=0), ext, atol=3e-4)  # tessellated round parts
    # exactly: the file's vertices, scaled in the object frame, turned by scipy's reading of the keys
    if "quaternion" in keys:
        R = Rotation.from_quat(keys["quaternion"], scalar_first=True)
    elif "rpy_deg" in keys:
        R = Rotation.from_euler("xyz", keys["rpy_deg"], degrees=True)  # lower case: extrinsic
    else:
        R = Rotation.from_euler("z", keys.get("heading_deg", 0.0), degrees=True)
    V_file = np.asarray(trimesh.load(in_elsewhere / "meshes" / file, force="mesh").vertices)
    W = R.apply(V_file * np.broadcast_to(keys.get("scale", 1.0), 3)) + centre
    np.testing.assert_allclose(V.min(axis=0), W.min(axis=0), atol=1e-9)
    np.testing.assert_allclose(V.max(axis=0), W.max(axis=0), atol=1e-9)


@pytest.mark.parametrize("name", list(CASES))
def test_user_mesh_is_reached_within_1cm(in_elsewhere, name):
    data = load(str(in_elsewhere / "scenarios" / f"{name}.toml"))
    w = build_world(data, record=False)
    w.run(duration(data))
    a = w.agent("alice")
    r = a.requests[-1]
    assert r.status.value == "reached", (name, r.phases())
    assert r.phases() == ["look", "visual_reach", "correction", "done"]
    _assert_at_the_grasp(w, a, r, name)


def _assert_at_the_grasp(w, a, r, name):
    """Within 1 cm of where the palm grasps, horizontally; vertically no lower, and no higher than
    the aim must rise for the hand (a capsule) to clear the table under a flat object."""
    obj = _thing(w) if "thing" in [o.name for o in w.scene.objects] else w.scene.by_name(r.target)
    sh = a.shoulder_in_world(r.hand)
    g = palm_aim(true_grasp_point(obj, w.scene.pose(obj.object_id), sh), sh, a.grasp_standoff)
    d = a.hand_point_in_world(r.hand) - g
    lift = max(0.0, a.hand_radius_m + 0.004 - (g[2] - TABLE_TOP_Z))  # the hand's underside on the top
    assert np.hypot(d[0], d[1]) < 0.01, (name, d)
    assert -0.01 < d[2] < lift + GOAL_LIFT_STEP_M + 0.01, (name, d, lift)


def _shoulder_and_grasp(w):
    a = w.agent("alice")
    obj = _thing(w)
    sh = a.shoulder_in_world("right")
    return obj, sh, true_grasp_point(obj, w.scene.pose(obj.object_id), sh)


@pytest.mark.parametrize("name", list(CASES))
def test_grasp_point_on_the_near_surface_at_mid_height(in_elsewhere, name):
    """On the surface, at mid-height, and no surface point of that height is nearer the shoulder."""
    data = load(str(in_elsewhere / "scenarios" / f"{name}.toml"))
    w = build_world(data, record=False)
    obj, sh, g = _shoulder_and_grasp(w)
    V = w.scene.world_vertices(obj.object_id)
    m = trimesh.Trimesh(V, obj.mesh.faces, process=False)
    assert abs(g[2] - TABLE_TOP_Z - CASES[name][3][2] / 2) < 1e-9
    on = trimesh.triangles.closest_point(m.triangles, np.repeat(g[None], len(m.faces), axis=0))
    assert np.linalg.norm(on - g, axis=1).min() < 1e-9  # on the surface
    P = trimesh.sample.sample_surface(m, 200_000, seed=0)[0]  # the surface, densely, near g's height
    P = P[np.abs(P[:, 2] - g[2]) < 5e-4]
    d = np.linalg.norm(P[:, :2] - sh[:2], axis=1)
    assert len(P) > 100 and np.linalg.norm(g[:2] - sh[:2]) <= d.min() + 1e-4


def test_torus_and_cup_grasped_on_the_outer_wall_not_the_hole(in_elsewhere):
    for name, r_outer in (("torus", 0.052), ("cup", 0.04)):
        w = build_world(load(str(in_elsewhere / "scenarios" / f"{name}.toml")), record=False)
        obj, sh, g = _shoulder_and_grasp(w)
        c = w.scene.pose(obj.object_id)[:3, 3]
        rho = np.linalg.norm(g[:2] - c[:2])
        assert r_outer * np.cos(np.pi / 32) - 1e-6 <= rho <= r_outer + 1e-6, (name, rho)
        toward = (sh[:2] - c[:2]) / np.linalg.norm(sh[:2] - c[:2])
        assert np.dot(g[:2] - c[:2], toward) > 0.9 * rho  # on the side facing the shoulder
        assert object_half_width(obj) == pytest.approx(r_outer, rel=0.02)


def test_l_block_grasped_at_its_notch_corner_not_in_the_air(in_elsewhere):
    """The L's notch (6 x 8 cm) is in front of the right shoulder: the nearest solid point is the
    notch's front corner; centre + half-width toward the shoulder would be in the notch's air."""
    w = build_world(load(str(in_elsewhere / "scenarios" / "l-block.toml")), record=False)
    obj, sh, g = _shoulder_and_grasp(w)
    assert SPOT[0] - 0.01 < sh[0] < SPOT[0] + 0.05 and sh[1] < SPOT[1] - 0.06  # facing the notch
    np.testing.assert_allclose(g, (SPOT[0] - 0.01, SPOT[1] - 0.06, TABLE_TOP_Z + 0.025), atol=1e-9)
    c = w.scene.pose(obj.object_id)[:3, 3]
    toward = np.r_[sh[:2] - c[:2], 0.0]
    naive = c + object_half_width(obj) * toward / np.linalg.norm(toward)
    m = trimesh.Trimesh(w.scene.world_vertices(obj.object_id), obj.mesh.faces, process=False)
    on = trimesh.triangles.closest_point(m.triangles, np.repeat(naive[None], len(m.faces), axis=0))
    assert np.linalg.norm(on - naive, axis=1).min() > 0.01


def test_half_width_follows_the_orientation(in_elsewhere):
    """The stored box is 10 x 6 cm in plan; stood up by the quaternion it is 6 x 6 cm."""
    w = build_world(load(str(in_elsewhere / "scenarios" / "box.toml")), record=False)
    assert object_half_width(_thing(w)) == pytest.approx(0.03, abs=1e-9)


def test_colour_key_and_file_colour(in_elsewhere):
    from eyehand.viewer.live import OBJECT_COLOR, object_colour

    cup = build_world(load(str(in_elsewhere / "scenarios" / "cup.toml")), record=False)
    assert _thing(cup).colour == pytest.approx((200 / 255, 40 / 255, 30 / 255))  # the file's own
    assert object_colour(_thing(cup)) == (200, 40, 30)
    text = (in_elsewhere / "scenarios" / "torus.toml").read_text()
    for given, want in (('"#33cc80"', (0x33 / 255, 0xCC / 255, 0x80 / 255)), ("[0.1, 0.5, 1.0]", (0.1, 0.5, 1.0))):
        p = in_elsewhere / "scenarios" / "torus-coloured.toml"
        p.write_text(text.replace('name = "thing"', f'name = "thing"\ncolour = {given}'))
        w = build_world(load(str(p)), record=False)
        assert _thing(w).colour == pytest.approx(want)
    assert object_colour(w.scene.by_name("table")) == OBJECT_COLOR  # none given, none in a box


def test_relative_path_is_not_taken_from_the_cwd(in_elsewhere):
    """A path that exists from the cwd but not from the scenario's folder is an error."""
    (in_elsewhere / "elsewhere" / "here.stl").write_bytes((in_elsewhere / "meshes" / "box.stl").read_bytes())
    p = in_elsewhere / "scenarios" / "cwd.toml"
    p.write_text(scenario_text("here.stl", {}, 0.1))
    assert Path("here.stl").is_file()
    with pytest.raises(ScenarioError, match=r"here\.stl.*does not exist"):
        load(str(p))


def _bad(folders, name, keys, path="../meshes/box.stl"):
    p = folders / "scenarios" / f"bad-{name}.toml"
    p.write_text(scenario_text(path, keys, 0.1, reach=False))
    with pytest.raises(ScenarioError) as exc:
        load(str(p))
    msg = str(exc.value)
    assert str(p) in msg, msg  # names the file
    return msg


@pytest.mark.parametrize(
    "keys, shows",
    [
        ({"scale": 0}, "scale = 0"),
        ({"scale": -1.5}, "scale = -1.5"),
        ({"scale": float("nan")}, "scale = nan"),
        ({"scale": [1.0, 0.0, 1.0]}, "scale = [1.0, 0.0, 1.0]"),
        ({"scale": [1.0, 2.0]}, "scale = [1.0, 2.0]"),
        ({"quaternion": [1.0, 1.0, 0.0, 0.0]}, "norm is 1.41421"),
        ({"quaternion": [float("nan"), 0.0, 0.0, 0.0]}, "quaternion = [nan, 0.0, 0.0, 0.0]"),
        ({"quaternion": [1.0, 0.0, 0.0]}, "quaternion = [1.0, 0.0, 0.0]"),
        ({"rpy_deg": [0.0, float("inf"), 0.0]}, "rpy_deg = [0.0, inf, 0.0]"),
        ({"quaternion": [1.0, 0.0, 0.0, 0.0], "rpy_deg": [0.0, 0.0, 0.0]}, "not quaternion and rpy_deg"),
        ({"heading_deg": 10.0, "rpy_deg": [0.0, 0.0, 0.0]}, "not heading_deg and rpy_deg"),
        ({"colour": "#12345"}, "colour = '#12345'"),
        ({"colour": "red"}, "colour = 'red'"),
        ({"colour": [1.5, 0.0, 0.0]}, "colour = [1.5, 0.0, 0.0]"),
        ({"colour": [0.1, 0.2]}, "colour = [0.1, 0.2]"),
    ],
)
def test_bad_keys_name_value_and_file(folders, keys, shows):
    msg = _bad(folders, "keys", keys)
    assert shows in msg, msg
    assert "(line " in msg, msg


def test_missing_mesh_file_names_path_and_file(folders):
    msg = _bad(folders, "missing", {}, path="../meshes/nope.stl")
    assert "path = '../meshes/nope.stl'" in msg and str(folders / "meshes" / "nope.stl") in msg, msg


def test_scale_on_a_primitive_and_mesh_without_path_are_errors(folders):
    p = folders / "scenarios" / "bad-prim.toml"
    p.write_text(
        scenario_text("../meshes/box.stl", {}, 0.1)
        .replace('path = "../meshes/box.stl"\n', "")
        .replace('shape = "box"\n', 'shape = "box"\nscale = 2.0\n', 1)
    )
    with pytest.raises(ScenarioError, match=r"scale = 2.0 .*shape = 'mesh' only"):
        load(str(p))
    p.write_text(scenario_text("../meshes/box.stl", {}, 0.1).replace('path = "../meshes/box.stl"\n', ""))
    with pytest.raises(ScenarioError, match="missing key 'path'"):
        load(str(p))


def test_api_checks_and_defaults(folders):
    box = str(folders / "meshes" / "box.stl")
    w = World(seed=0, record=False)
    with pytest.raises(ValueError, match="scale must be a positive"):
        w.add_object("a", "mesh", path=box, scale=0.0)
    with pytest.raises(ValueError, match="not quaternion and rpy_deg"):
        w.add_object("b", "mesh", path=box, quaternion=(1, 0, 0, 0), rpy_deg=(0, 0, 0))
    with pytest.raises(ValueError, match=r"mesh file .*nope\.stl' does not exist"):
        w.add_object("c", "mesh", path=str(folders / "meshes" / "nope.stl"))
    with pytest.raises(ValueError, match=r"colour = \(2, 0, 0\)"):
        w.add_object("d", "sphere", radius=0.1, colour=(2, 0, 0))
    assert len(w.scene) == 0  # nothing half-added
    # rpy is extrinsic x, then y, then z: R = Rz(yaw) Ry(pitch) Rx(roll)
    oid = w.add_object("e", "box", extents=(0.1, 0.2, 0.3), rpy_deg=(90.0, 0.0, 90.0))
    R = w.scene.pose(oid)[:3, :3]
    Rx = np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0]])
    Rz = np.array([[0, -1, 0], [1, 0, 0], [0, 0, 1]])
    np.testing.assert_allclose(R, Rz @ Rx, atol=1e-12)
    np.testing.assert_allclose(
        R,
        w.scene.pose(w.add_object("f", "box", extents=(0.1, 0.2, 0.3), quaternion=(0.5, 0.5, 0.5, 0.5)))[:3, :3],
        atol=1e-12,
    )
    assert os.fspath(Path(box)) == w.scene.get(w.add_object("g", "mesh", path=Path(box))).params["source"]


def test_torus_reached_from_memory(in_elsewhere):
    """bar-remembered with a torus for the glass: memory reach (centre + half-width), re-target."""
    from importlib import resources

    text = resources.files("eyehand.scenarios").joinpath("builtin/bar-remembered.toml").read_text()
    glass = 'shape = "cylinder"\nradius = 0.035\nheight = 0.12\nposition = [0.20, 0.58, 0.78]'
    assert glass in text
    p = in_elsewhere / "scenarios" / "torus-remembered.toml"
    p.write_text(
        text.replace(
            glass,
            f'shape = "mesh"\npath = "../meshes/torus.glb"\nposition = [{SPOT[0]}, {SPOT[1]}, {TABLE_TOP_Z + 0.012}]',
        )
    )
    data = load(str(p))
    w = build_world(data, record=False)
    w.run(duration(data))
    r = w.agent("alice").requests[-1]
    assert r.phases() == data["expect"]["alice"]["phases"]  # memory_reach, visual_reach, ...
    assert r.status.value == "reached"
    _assert_at_the_grasp(w, w.agent("alice"), r, "torus")
    assert r.retarget_distance > 0.01  # the memory reach was inaccurate, as it should be
