"""Collision benchmark: one arm path check against a cluttered table, eyehand vs python-fcl.

    python benchmarks/bench_collision.py [--paths N] [--seed S] [--json]

A seated default humanoid (1.75 m) at a table (a box top at 0.72 m, its near edge 0.5 m ahead, six cylinders, two boxes and a
mesh mug). One query is one path check: 20 postures of the right arm along a straight joint-space
path from the seated rest posture to a random reach posture, times the three arm capsules (upper
arm, forearm, hand), each against the ten obstacles. Timed per query (median and p99, us):

- ``eyehand clearance``: ``path_clearance`` (k, 3) signed clearances, exact (no cutoff);
- ``eyehand clearance, cutoff 5 cm``: the same clipped at 5 cm (far obstacles culled);
- ``eyehand FK + clearance``: ``arm_capsules`` (numba FK of the 20 postures) plus the above;
- ``eyehand first collision``: ``path_first_collision`` at a 3 cm margin (stops at the first hit);
- ``fcl distance``: python-fcl computing the same per-capsule minimum distance: fcl objects built
  once, the three capsule transforms updated per posture, then one ``fcl.distance`` per pair;
- ``fcl collide``: python-fcl's boolean ``fcl.collide`` per pair (the cheap test; the clearance
  margin is not applied).

The capsule end points given to both are the same arrays (the FK is not timed for fcl).
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

N_POSTURES = 20
CUTOFF_M = 0.05
MARGIN_M = 0.03


def build_scene(seed: int):
    import trimesh

    from eyehand.scene import Scene
    from eyehand.transforms import transform

    rng = np.random.default_rng(seed)
    scene = Scene()
    scene.add_box((1.2, 0.8, 0.04), transform(t=(0.0, 0.9, 0.70)), name="table")  # top 0.72 m, edge y 0.5
    for k in range(6):
        r = rng.uniform(0.03, 0.045)
        h = rng.uniform(0.10, 0.28)
        xy = (-0.45 + 0.18 * k + rng.uniform(-0.03, 0.03), rng.uniform(0.6, 1.0))
        scene.add_cylinder(r, h, transform(t=(xy[0], xy[1], 0.72 + h / 2)), name=f"bottle_{k}")
    scene.add_box((0.12, 0.2, 0.15), transform(t=(0.15, 0.65, 0.72 + 0.075)), name="box_a")
    scene.add_box((0.25, 0.15, 0.06), transform(t=(-0.2, 0.7, 0.72 + 0.03)), name="box_b")
    mug = trimesh.creation.annulus(r_min=0.035, r_max=0.045, height=0.1, sections=24)
    scene.add_mesh(mug, transform(t=(0.3, 0.62, 0.77)), name="mug")
    return scene


def build_paths(n_paths: int, seed: int):
    from eyehand.body import build_humanoid, forward_kinematics, posture, shoulder2world
    from eyehand.body.postures import place

    model = build_humanoid(1.75)
    q = posture(model, "seated")
    F = forward_kinematics(model, q, place(model, (0.0, 0.0), 0.0, "seated"))
    S = shoulder2world(model, F, "right")
    chain = model.arm_chain("right")
    q0 = q[chain.joint_indices]
    rng = np.random.default_rng(seed)
    lo, hi = np.radians([-10, -20, -40, 0, -60, -40, -20]), np.radians([120, 60, 60, 130, 60, 40, 15])
    goals = rng.uniform(lo, hi, (n_paths, 7))
    s = np.linspace(0.0, 1.0, N_POSTURES)[:, None]
    Qs = [q0 + s * (g - q0) for g in goals]
    return model, S, Qs


def _stats(samples_ns) -> dict:
    us = np.asarray(samples_ns, dtype=np.float64) / 1e3
    return {"median_us": float(np.median(us)), "p99_us": float(np.percentile(us, 99)), "n": int(len(us))}


def _time(fn, items, repeats: int) -> dict:
    for it in items[:5]:
        fn(it)  # warm-up (numba compilation)
    out = []
    for _ in range(repeats):
        for it in items:
            t0 = time.perf_counter_ns()
            fn(it)
            out.append(time.perf_counter_ns() - t0)
    return _stats(out)


def run(n_paths: int = 200, seed: int = 0, repeats: int = 3) -> dict:
    from eyehand.collision import Obstacles, arm_capsules, path_clearance, path_first_collision

    scene = build_scene(seed)
    obs = Obstacles.from_scene(scene)
    model, S, Qs = build_paths(n_paths, seed)
    caps = [arm_capsules(model, "right", S, Q) for Q in Qs]
    R = caps[0][2]
    res: dict = {
        "obstacles": repr(obs),
        "postures_per_path": N_POSTURES,
        "capsules_per_posture": 3,
        "paths": n_paths,
        "results": {},
    }
    clear = np.array([path_clearance(P0, P1, R, obs) for P0, P1, _ in caps])
    res["colliding_paths"] = int((clear.min(axis=(1, 2)) < 0.0).sum())
    res["paths_within_margin"] = int((clear.min(axis=(1, 2)) < MARGIN_M).sum())
    r = res["results"]
    r["eyehand clearance"] = _time(lambda c: path_clearance(c[0], c[1], R, obs), caps, repeats)
    r["eyehand clearance, cutoff 5 cm"] = _time(
        lambda c: path_clearance(c[0], c[1], R, obs, cutoff=CUTOFF_M), caps, repeats
    )
    r["eyehand FK + clearance"] = _time(lambda Q: path_clearance(*arm_capsules(model, "right", S, Q), obs), Qs, repeats)
    r["eyehand first collision"] = _time(
        lambda c: path_first_collision(c[0], c[1], R, obs, margin=MARGIN_M), caps, repeats
    )
    try:
        import fcl
    except ImportError:
        res["fcl"] = "not installed (pip install python-fcl)"
        return res
    fobs = _fcl_obstacles(fcl, scene)
    # fcl capsules have a fixed length: one geometry per (capsule, length) is built once
    lengths = np.linalg.norm(caps[0][1][0] - caps[0][0][0], axis=1)
    fcaps = [fcl.CollisionObject(fcl.Capsule(float(R[i]), float(lengths[i])), fcl.Transform()) for i in range(3)]
    poses = [_capsule_transforms(fcl, P0, P1) for P0, P1, _ in caps]
    dreq = fcl.DistanceRequest()
    creq = fcl.CollisionRequest()

    def fcl_distance(pose):
        out = np.full((N_POSTURES, 3), np.inf)
        for k in range(N_POSTURES):
            for i in range(3):
                o = fcaps[i]
                o.setTransform(pose[k][i])
                for ob in fobs:
                    d = fcl.distance(o, ob, dreq, fcl.DistanceResult())
                    if d < out[k, i]:
                        out[k, i] = d
        return out

    def fcl_collide(pose):
        for k in range(N_POSTURES):
            for i in range(3):
                o = fcaps[i]
                o.setTransform(pose[k][i])
                for ob in fobs:
                    if fcl.collide(o, ob, creq, fcl.CollisionResult()):
                        return k
        return -1

    # the two agree on what they compute (fcl's GJK to its ~1e-6 tolerance, penetration aside)
    check = [fcl_distance(p) for p in poses[:20]]
    mine = clear[:20]
    sep = mine > 1e-4
    res["fcl_max_abs_diff_separated_m"] = float(np.abs(np.array(check)[sep] - mine[sep]).max())
    r["fcl distance"] = _time(fcl_distance, poses, 1)
    r["fcl collide"] = _time(fcl_collide, poses, 1)
    base = r["fcl distance"]["median_us"]
    for v in r.values():
        v["fcl_distance_over_this"] = base / v["median_us"]
    return res


def _fcl_obstacles(fcl, scene) -> list:
    out = []
    for o in scene.objects:
        T = o.object2world
        tf = fcl.Transform(T[:3, :3], T[:3, 3])
        p = o.params
        if o.shape == "box":
            g = fcl.Box(*p["extents"])
        elif o.shape == "cylinder":
            g = fcl.Cylinder(p["radius"], p["height"])
        elif o.shape == "sphere":
            g = fcl.Sphere(p["radius"])
        elif o.shape == "mesh":
            g = fcl.BVHModel()
            V, F = np.asarray(o.mesh.vertices), np.asarray(o.mesh.faces)
            g.beginModel(len(V), len(F))
            g.addSubModel(V, F)
            g.endModel()
        else:
            raise ValueError(f"shape {o.shape!r} not in the benchmark scene")
        out.append(fcl.CollisionObject(g, tf))
    return out


def _capsule_transforms(fcl, P0, P1) -> list:
    """Per posture, the three fcl transforms placing a z-axis capsule on each segment."""
    out = []
    for k in range(len(P0)):
        row = []
        for i in range(3):
            d = P1[k, i] - P0[k, i]
            z = d / np.linalg.norm(d)
            x = np.cross(z, [1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.cross(z, [0.0, 1.0, 0.0])
            x /= np.linalg.norm(x)
            row.append(fcl.Transform(np.column_stack([x, np.cross(z, x), z]), 0.5 * (P0[k, i] + P1[k, i])))
        out.append(row)
    return out


def format_table(res: dict) -> str:
    lines = [
        f"collision: {res['paths']} paths x {res['postures_per_path']} postures x 3 arm capsules vs {res['obstacles']}",
        f"  colliding paths {res['colliding_paths']}, within {MARGIN_M * 100:.0f} cm {res['paths_within_margin']}",
    ]
    if "fcl_max_abs_diff_separated_m" in res:
        lines.append(f"  max |fcl - eyehand| on separated pairs: {res['fcl_max_abs_diff_separated_m']:.2e} m")
    lines.append(f"  {'query':34s} {'median us':>10s} {'p99 us':>10s} {'fcl dist / this':>16s}")
    for name, v in res["results"].items():
        ratio = v.get("fcl_distance_over_this")
        rs = f"{ratio:16.1f}" if ratio is not None else f"{'':16s}"
        lines.append(f"  {name:34s} {v['median_us']:10.1f} {v['p99_us']:10.1f} {rs}")
    if isinstance(res.get("fcl"), str):
        lines.append(f"  fcl: {res['fcl']}")
    return "\n".join(lines)


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--paths", type=int, default=200)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", action="store_true", help="print the result as JSON")
    args = ap.parse_args(argv)
    res = run(n_paths=args.paths, seed=args.seed)
    print(json.dumps(res, indent=2) if args.json else format_table(res))
    return res


if __name__ == "__main__":
    main()
