"""Vision benchmark: one agent frame (render + scan to observations) per backend.

Scene: 50 seeded primitives (boxes, spheres, cylinders, capsules) around two humanoids (the
body model's capsules when ``eyehand.body.build_humanoid`` is available), seen from the first
humanoid's cyclopean eye at 128 x 128 with its own head excluded. Backends: ``builtin``, ``gl``
(moderngl on whatever EGL gives, llvmpipe here), PyBullet's TinyRenderer (``getCameraImage``,
DIRECT mode, segmentation + depth) and MuJoCo's ``Renderer`` (segmentation and depth passes,
``MUJOCO_GL=egl``); peers get the same triangles (PyBullet) or the same primitives (MuJoCo) and
their output goes through the same scan. Setup is timed apart from the steady state; each
backend reports the median and p99 of ``n_frames`` frames.
"""

from __future__ import annotations

import os
import time
from typing import Any

import numpy as np

PRIMITIVES = ("box", "sphere", "cylinder", "capsule")


def _humanoid_parts():
    """Per humanoid: list of (segment, frame index, p0, p1, radius) and a frames function."""
    try:
        from eyehand.body import build_humanoid, forward_kinematics
        from eyehand.body import eye2world as body_eye2world
    except ImportError:
        return None
    model = build_humanoid()
    caps = [(c.segment, c.frame, np.asarray(c.p0), np.asarray(c.p1), c.radius) for c in model.capsules]

    def frames(root2world):
        return forward_kinematics(model, np.zeros(model.n_dof), root2world)

    def eye(frames2world):
        return body_eye2world(model, frames2world)

    return caps, frames, eye


def _fallback_humanoid():
    """~15 capsules in the body frame, for when eyehand.body is not there."""
    caps = [
        ("pelvis", (-0.07, 0, 0.95), (0.07, 0, 0.95), 0.11),
        ("chest", (0, 0, 1.1), (0, 0, 1.35), 0.125),
        ("head", (0, 0.015, 1.55), (0, 0.015, 1.62), 0.09),
    ]
    for side, sx in (("r", 1.0), ("l", -1.0)):
        caps += [
            (f"upper_arm_{side}", (sx * 0.2, 0, 1.42), (sx * 0.2, 0, 1.1), 0.045),
            (f"forearm_{side}", (sx * 0.2, 0, 1.1), (sx * 0.2, 0, 0.85), 0.035),
            (f"hand_{side}", (sx * 0.2, 0, 0.83), (sx * 0.2, 0, 0.7), 0.03),
            (f"thigh_{side}", (sx * 0.09, 0, 0.9), (sx * 0.09, 0, 0.48), 0.07),
            (f"shank_{side}", (sx * 0.09, 0, 0.48), (sx * 0.09, 0, 0.06), 0.05),
            (f"foot_{side}", (sx * 0.09, -0.03, 0.04), (sx * 0.09, 0.2, 0.04), 0.03),
        ]
    return caps


def build_scene(n_objects: int = 50, seed: int = 0, humanoids: bool = True):
    """The benchmark scene.

    Returns
    -------
    scene : Scene
    eye2world : (4, 4) the first humanoid's view frame (a fixed eye when ``humanoids`` is False)
    exclude : tuple of ids not rendered by that agent (its head)
    spec : list of dicts (shape, params, object2world) for the peer renderers
    """
    from eyehand.scene import Scene
    from eyehand.transforms import heading2world, rot_axis_angle, transform

    rng = np.random.default_rng(seed)
    scene = Scene()
    spec = []
    for k in range(n_objects):
        shape = PRIMITIVES[k % 4]
        axis = rng.normal(size=3)
        T = transform(
            rot_axis_angle(axis, rng.uniform(0, np.pi)), (rng.uniform(-3, 3), rng.uniform(-1.5, 5), rng.uniform(0, 2))
        )
        size = rng.uniform(0.05, 0.25)
        if shape == "box":
            ext = rng.uniform(0.05, 0.4, size=3)
            oid = scene.add_box(ext, T)
        elif shape == "sphere":
            oid = scene.add_sphere(size, T)
        elif shape == "cylinder":
            oid = scene.add_cylinder(size, 2 * size + 0.05, T)
        else:
            oid = scene.add_capsule((0, 0, -size), (0, 0, size), 0.5 * size, T)
        spec.append({"id": oid, "shape": shape, "object2world": T})
    eye = transform(t=(0.0, 0.0, 1.6))
    exclude: tuple[int, ...] = ()
    if humanoids:
        parts = _humanoid_parts()
        roots = [heading2world((0.0, 0.0, 0.0), 0.0), heading2world((0.4, 1.5, 0.0), np.pi)]
        for a, root in enumerate(roots):
            agent = f"agent{a}"
            if parts is not None:
                caps, frames_of, eye_of = parts
                F = frames_of(root)
                for seg, fr, p0, p1, r in caps:
                    oid = scene.add_capsule(p0, p1, r, F[fr], name=f"{agent}/{seg}", owner=(agent, seg))
                    spec.append({"id": oid, "shape": "capsule", "object2world": F[fr]})
                    if a == 0 and seg == "head":
                        exclude = (oid,)
                if a == 0:
                    eye = eye_of(F)
            else:
                for seg, p0, p1, r in _fallback_humanoid():
                    oid = scene.add_capsule(p0, p1, r, root, name=f"{agent}/{seg}", owner=(agent, seg))
                    spec.append({"id": oid, "shape": "capsule", "object2world": root})
                    if a == 0 and seg == "head":
                        exclude = (oid,)
                if a == 0:
                    eye = root @ transform(t=(0.0, 0.09, 1.6))
    return scene, eye, exclude, spec


def _stats(times_s) -> dict:
    t = np.asarray(times_s) * 1e3
    return {"median_ms": float(np.median(t)), "p99_ms": float(np.percentile(t, 99)), "frames": int(len(t))}


def _time_builtin(scene, eye, exclude, camera, n_frames, kind="builtin", lod=False):
    from eyehand.vision import Scanner, make_renderer
    from eyehand.vision.scan import observations_from_boxes

    t0 = time.perf_counter()
    r = make_renderer(kind, camera, lod=lod)
    sc = Scanner()
    ids = np.empty(camera.shape, np.int32)
    dep = np.empty(camera.shape, np.float32)
    r.render(scene, eye, exclude, out=(ids, dep))  # compile / warm up
    sc.boxes(ids, dep)
    setup = time.perf_counter() - t0
    times = []
    nobs = 0
    for k in range(n_frames):
        t = time.perf_counter()
        r.render(scene, eye, exclude, out=(ids, dep))
        obs = observations_from_boxes(*sc.boxes(ids, dep), camera, float(k))
        times.append(time.perf_counter() - t)
        nobs = len(obs)
    r.close()
    out = _stats(times)
    out.update(setup_s=setup, observations=nobs)
    return out


def _time_pybullet(scene, eye, exclude, camera, n_frames):
    import pybullet as p

    from eyehand.vision import Scanner
    from eyehand.vision.scan import observations_from_boxes

    t0 = time.perf_counter()
    cid = p.connect(p.DIRECT)
    try:
        body_to_id = {}
        for o in scene.objects:
            if o.object_id in exclude:
                continue
            T = o.object2world
            V, F = o.mesh.vertices, o.mesh.faces
            vis = p.createVisualShape(p.GEOM_MESH, vertices=V.tolist(), indices=F.ravel().tolist(), physicsClientId=cid)
            q = _quat_xyzw(T[:3, :3])
            b = p.createMultiBody(
                baseMass=0,
                baseVisualShapeIndex=vis,
                basePosition=T[:3, 3].tolist(),
                baseOrientation=q,
                physicsClientId=cid,
            )
            body_to_id[b] = o.object_id
        lut = np.zeros(max(body_to_id) + 2, dtype=np.int32)
        for b, oid in body_to_id.items():
            lut[b + 1] = oid
        pos = eye[:3, 3]
        view = p.computeViewMatrix(pos.tolist(), (pos + eye[:3, 1]).tolist(), eye[:3, 2].tolist())
        aspect = camera.tan_half_h / camera.tan_half_v
        proj = p.computeProjectionMatrixFOV(camera.fov_v_deg, aspect, camera.near, camera.far)
        n, f = camera.near, camera.far
        sc = Scanner()

        def frame(k):
            _, _, _, zbuf, seg = p.getCameraImage(
                camera.width, camera.height, view, proj, renderer=p.ER_TINY_RENDERER, physicsClientId=cid
            )
            seg = np.asarray(seg, dtype=np.int32).reshape(camera.shape)
            zb = np.asarray(zbuf, dtype=np.float64).reshape(camera.shape)
            ids = lut[np.clip(seg, -1, len(lut) - 2) + 1]
            dep = (f * n / (f - (f - n) * zb)).astype(np.float32)
            dep[ids == 0] = np.inf
            return observations_from_boxes(*sc.boxes(ids, dep), camera, float(k))

        frame(0)
        setup = time.perf_counter() - t0
        times = []
        for k in range(n_frames):
            t = time.perf_counter()
            obs = frame(k)
            times.append(time.perf_counter() - t)
        out = _stats(times)
        out.update(setup_s=setup, observations=len(obs))
        return out
    finally:
        p.disconnect(physicsClientId=cid)


def _quat_xyzw(R):
    w = np.sqrt(max(0.0, 1.0 + R[0, 0] + R[1, 1] + R[2, 2])) / 2.0
    x = np.sqrt(max(0.0, 1.0 + R[0, 0] - R[1, 1] - R[2, 2])) / 2.0
    y = np.sqrt(max(0.0, 1.0 - R[0, 0] + R[1, 1] - R[2, 2])) / 2.0
    z = np.sqrt(max(0.0, 1.0 - R[0, 0] - R[1, 1] + R[2, 2])) / 2.0
    x = np.copysign(x, R[2, 1] - R[1, 2])
    y = np.copysign(y, R[0, 2] - R[2, 0])
    z = np.copysign(z, R[1, 0] - R[0, 1])
    return [float(x), float(y), float(z), float(w)]


def _mujoco_xml(scene, exclude, eye, camera):
    geoms = []
    for o in scene.objects:
        if o.object_id in exclude:
            continue
        T = o.object2world
        x, y, z, w = _quat_xyzw(T[:3, :3])
        pos = " ".join(f"{v:.9g}" for v in T[:3, 3])
        quat = f"{w:.9g} {x:.9g} {y:.9g} {z:.9g}"
        prm = o.params
        if o.shape == "box":
            size = " ".join(f"{0.5 * v:.9g}" for v in prm["extents"])
            geoms.append(f'<geom type="box" size="{size}" pos="{pos}" quat="{quat}"/>')
        elif o.shape == "sphere":
            geoms.append(f'<geom type="sphere" size="{prm["radius"]:.9g}" pos="{pos}"/>')
        elif o.shape == "cylinder":
            geoms.append(
                f'<geom type="cylinder" size="{prm["radius"]:.9g} '
                f'{0.5 * prm["height"]:.9g}" pos="{pos}" quat="{quat}"/>'
            )
        else:
            a = T[:3, :3] @ np.asarray(prm["p0"]) + T[:3, 3]
            b = T[:3, :3] @ np.asarray(prm["p1"]) + T[:3, 3]
            ft = " ".join(f"{v:.9g}" for v in (*a, *b))
            geoms.append(f'<geom type="capsule" size="{prm["radius"]:.9g}" fromto="{ft}"/>')
    # MuJoCo cameras look along -z with y up: columns (x, z_view, -y_view)
    R = np.column_stack([eye[:3, 0], eye[:3, 2], -eye[:3, 1]])
    x, y, z, w = _quat_xyzw(R)
    cam = (
        f'<camera name="eye" pos="{" ".join(f"{v:.9g}" for v in eye[:3, 3])}" '
        f'quat="{w:.9g} {x:.9g} {y:.9g} {z:.9g}" fovy="{camera.fov_v_deg}"/>'
    )
    return (
        f'<mujoco><visual><global offwidth="{camera.width}" offheight="{camera.height}"/>'
        f'<map znear="{camera.near / 10:.6g}" zfar="{camera.far / 10:.6g}"/></visual>'
        f'<statistic extent="10"/><worldbody>{cam}{"".join(geoms)}</worldbody></mujoco>'
    )


def _time_mujoco(scene, eye, exclude, camera, n_frames):
    os.environ.setdefault("MUJOCO_GL", "egl")
    import mujoco

    from eyehand.vision import Scanner
    from eyehand.vision.scan import observations_from_boxes

    t0 = time.perf_counter()
    model = mujoco.MjModel.from_xml_string(_mujoco_xml(scene, exclude, eye, camera))
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    geom_to_id = np.zeros(model.ngeom + 1, dtype=np.int32)
    k = 0
    for o in scene.objects:
        if o.object_id in exclude:
            continue
        geom_to_id[k + 1] = o.object_id
        k += 1
    r = mujoco.Renderer(model, camera.height, camera.width)
    sc = Scanner()
    seg = np.empty((camera.height, camera.width, 2), dtype=np.int32)
    dep = np.empty((camera.height, camera.width), dtype=np.float32)

    def frame(k):
        r.update_scene(data, camera="eye")
        r.enable_segmentation_rendering()
        r.render(out=seg)
        r.disable_segmentation_rendering()
        r.enable_depth_rendering()
        r.render(out=dep)
        r.disable_depth_rendering()
        ids = geom_to_id[seg[:, :, 0] + 1]
        d = dep.copy()  # MuJoCo depth is distance along the optical axis, metres
        d[ids == 0] = np.inf
        return observations_from_boxes(*sc.boxes(ids, d), camera, float(k))

    try:
        frame(0)
        setup = time.perf_counter() - t0
        times = []
        for k in range(n_frames):
            t = time.perf_counter()
            obs = frame(k)
            times.append(time.perf_counter() - t)
        out = _stats(times)
        out.update(setup_s=setup, observations=len(obs), note="square pixels (fovy only): 90 x 90 deg")
        return out
    finally:
        r.close()


def _guard(fn, *args):
    try:
        return fn(*args)
    except Exception as exc:  # a peer that cannot start is reported, not fatal
        return {"unavailable": f"{type(exc).__name__}: {exc}"}


def run(
    n_frames: int = 200,
    json: bool = False,
    backends=("builtin", "builtin-lod", "gl", "pybullet", "mujoco"),
    scaling: bool = True,
    seed: int = 0,
) -> dict:
    """Run the benchmark; returns the result dict (``json`` is accepted for the CLI: the dict is
    JSON-serialisable either way, the CLI decides how to print it).

    Keys: ``backends`` {name: {median_ms, p99_ms, frames, setup_s, observations} or
    {unavailable}} (``builtin-lod``: the builtin backend with level of detail, as the world's
    peripheral eye), ``scene`` (objects, triangles, resolution), ``ratios`` (peer / builtin),
    ``scaling`` {``objects``: rows (full detail, then ``lod_median_ms``, ``lod_p99_ms``),
    ``resolution``: rows} with the builtin backend.
    """
    from eyehand.vision import Camera

    camera = Camera()
    scene, eye, exclude, _ = build_scene(50, seed)
    tri = int(sum(len(o.mesh.faces) for o in scene.objects))
    res: dict[str, Any] = {
        "scene": {
            "objects": len(scene),
            "triangles": tri,
            "resolution": [camera.width, camera.height],
            "fov_deg": [camera.fov_h_deg, camera.fov_v_deg],
        },
        "backends": {},
    }
    fns = {
        "builtin": lambda: _time_builtin(scene, eye, exclude, camera, n_frames),
        # the world's peripheral eye: level of detail by projected size (docs/vision.md)
        "builtin-lod": lambda: _time_builtin(scene, eye, exclude, camera, n_frames, lod=True),
        "gl": lambda: _time_builtin(scene, eye, exclude, camera, n_frames, "gl"),
        "pybullet": lambda: _time_pybullet(scene, eye, exclude, camera, max(20, n_frames // 5)),
        "mujoco": lambda: _time_mujoco(scene, eye, exclude, camera, max(20, n_frames // 5)),
    }
    for name in backends:
        res["backends"][name] = _guard(fns[name])
    base = res["backends"].get("builtin", {}).get("median_ms")
    if base:
        res["ratios"] = {k: v["median_ms"] / base for k, v in res["backends"].items() if "median_ms" in v}
    if scaling:
        rows_o = []
        for n in (10, 100, 1000):
            sc, e, ex, _ = build_scene(n, seed)
            r = _time_builtin(sc, e, ex, camera, max(20, n_frames // 4))
            rl = _time_builtin(sc, e, ex, camera, max(20, n_frames // 4), lod=True)
            rows_o.append(
                {
                    "objects": len(sc),
                    "triangles": int(sum(len(o.mesh.faces) for o in sc.objects)),
                    "median_ms": r["median_ms"],
                    "p99_ms": r["p99_ms"],
                    "lod_median_ms": rl["median_ms"],
                    "lod_p99_ms": rl["p99_ms"],
                }
            )
        rows_r = []
        for w in (64, 128, 256, 512):
            cam = Camera(w, w)
            r = _time_builtin(scene, eye, exclude, cam, max(20, n_frames // 4))
            rows_r.append({"resolution": w, "pixels": w * w, "median_ms": r["median_ms"], "p99_ms": r["p99_ms"]})
        res["scaling"] = {"objects": rows_o, "resolution": rows_r}
    return res


def format_table(res: dict) -> str:
    """The result as a plain-text table."""
    s = res["scene"]
    lines = [
        f"vision frame (render + scan), {s['resolution'][0]}x{s['resolution'][1]}, "
        f"{s['objects']} objects, {s['triangles']} triangles",
        f"{'backend':<10} {'median ms':>10} {'p99 ms':>10} {'x builtin':>10} {'setup s':>8}",
    ]
    for k, v in res["backends"].items():
        if "median_ms" in v:
            ratio = res.get("ratios", {}).get(k, float("nan"))
            lines.append(f"{k:<10} {v['median_ms']:>10.3f} {v['p99_ms']:>10.3f} {ratio:>10.1f} {v['setup_s']:>8.2f}")
        else:
            lines.append(f"{k:<10} unavailable: {v['unavailable']}")
    if "scaling" in res:
        lines.append("scaling (builtin): objects")
        for r in res["scaling"]["objects"]:
            lines.append(
                f"  {r['objects']:>5} objects {r['triangles']:>6} tris  "
                f"median {r['median_ms']:.3f} ms  p99 {r['p99_ms']:.3f} ms  "
                f"lod median {r['lod_median_ms']:.3f} ms  p99 {r['lod_p99_ms']:.3f} ms"
            )
        lines.append("scaling (builtin): resolution")
        for r in res["scaling"]["resolution"]:
            lines.append(f"  {r['resolution']:>4} px  median {r['median_ms']:.3f} ms  p99 {r['p99_ms']:.3f} ms")
    return "\n".join(lines)
