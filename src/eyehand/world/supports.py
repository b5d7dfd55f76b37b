"""Supports for a seated body: the seat under the pelvis and the table under the forearms.

An agent added seated looks for them in the scene (objects that are not body segments, by their
world bounding box): the seat's top sets the pelvis height and the table's top where the forearms
rest (:func:`eyehand.body.seated_posture`). Found once, when the agent is added.
"""

from __future__ import annotations

import weakref

import numpy as np

from ..body import BodyModel, capsules_in_world, forward_kinematics, seated_posture
from ..transforms import apply, heading2world

FOREARM_REST_Y_FRACTION = 0.20  # where the table must be under the forearms: this fraction of height in front
NEAR_OBJECTS_M = 2.0  # objects farther than this (centre, horizontally) cannot touch a resting arm
EDGE_CLEARANCE_M = 0.015  # hands resting by the table's edge keep this clear of the objects on it
REST_CLEARANCE_M = 0.08  # a resting arm keeps this clear of the objects on its table (a hand off the glass)
REST_ROTATIONS_RAD = tuple(np.radians([20.0, 30.0, 10.0, 40.0, 0.0, 50.0, 60.0]))  # preferred first
ARM_SEGMENTS = {s: (f"upper_arm_{s}", f"forearm_{s}", f"hand_{s}") for s in ("r", "l")}


_BOX_CACHE: weakref.WeakKeyDictionary = (
    weakref.WeakKeyDictionary()
)  # scene -> (slots seen, static, poses, boxes, removals)


def _boxes(scene) -> tuple[list, np.ndarray]:
    """(lo, hi, name, centre) world bounding boxes of the static objects (not body segments), and
    their centres' (x, y) as one (n, 2) array.

    Kept per scene while its static objects and their poses stay the same: a crowd seats one
    agent after another, and each adds only body segments (without the cache, seating n agents
    among n tables costs n^2 vertex transforms)."""
    ids = scene.ids
    hit = _BOX_CACHE.get(scene)
    if hit is not None and hit[4] == scene.removal_count:
        # objects were only added since (a crowd seating its agents): look at the new slots alone
        static = hit[1] + [(s, o) for s in range(hit[0], len(ids)) if (o := scene.get(int(ids[s]))).owner is None]
    else:
        static = [(slot, obj) for slot, obj in enumerate(scene.objects) if obj.owner is None]
    slots = np.array([slot for slot, _ in static], dtype=np.int64)
    poses = scene.poses[slots].tobytes()
    if hit is not None and hit[2] == poses and len(hit[1]) == len(static):
        boxes = hit[3]  # the same static objects at the same poses
    else:
        out = []
        for _, obj in static:
            V = scene.world_vertices(obj.object_id)
            out.append((V.min(axis=0), V.max(axis=0), obj.name, V.mean(axis=0)))
        boxes = (out, np.array([b[3][:2] for b in out]).reshape(-1, 2))
    _BOX_CACHE[scene] = (len(ids), static, poses, boxes, scene.removal_count)
    return boxes


def _top_under(boxes, points_xy: np.ndarray, z_lo: float, z_hi: float):
    """The highest top (z, name) among the boxes that cover every point (x, y) and whose top lies
    in [z_lo, z_hi]; None if none."""
    best = None
    for lo, hi, name, _ in boxes:
        inside = np.all((points_xy >= lo[:2]) & (points_xy <= hi[:2]))
        if inside and z_lo <= hi[2] <= z_hi and (best is None or hi[2] > best[0]):
            best = (float(hi[2]), name)
    return best


def fit_seated(scene, model: BodyModel, xy, heading: float):
    """``(q, root2world, seat_name, table_name)`` of a body seated at ``xy`` facing ``heading``
    (rad), fitted to the seat and table the scene has there (names None where none is found)."""
    d = model.dims
    all_boxes, centres_xy = _boxes(scene)
    near = np.linalg.norm(centres_xy - np.asarray(xy, dtype=float)[:2], axis=1) < NEAR_OBJECTS_M + 1.0
    boxes = [all_boxes[i] for i in np.flatnonzero(near)]
    body2world = heading2world((xy[0], xy[1], 0.0), heading)
    pelvis_xy = apply(body2world, np.zeros(3))[None, :2]
    seat = _top_under(boxes, pelvis_xy, 0.15 * model.height, d["hip_height"] - 0.01)
    seat_top = None if seat is None else seat[0]
    q0, root_z = seated_posture(model, seat_top=seat_top)
    shoulder_z = root_z + d["shoulder_height"] - d["hip_height"]
    sx, fy = d["shoulder_half_width"], FOREARM_REST_Y_FRACTION * model.height
    rest_xy = np.array([apply(body2world, np.array([s * sx, fy, 0.0]))[:2] for s in (1.0, -1.0)])
    table = _top_under(boxes, rest_xy, root_z, shoulder_z)
    q = q0
    root2world = heading2world((xy[0], xy[1], root_z), heading)
    if table is not None:
        q = _clear_rest_on_table(scene, boxes, model, seat_top, table, root2world)
        if q is None:
            q, table = q0, None
    return q, root2world, (None if seat is None else seat[1]), (None if table is None else table[1])


def _clear_rest_on_table(scene, boxes, model: BodyModel, seat_top, table, root2world):
    """Forearms on the table, each turned inward as little as keeps its arm ``REST_CLEARANCE_M``
    clear of what stands on the table (a glass where the hand would lie); None if the wrists would
    not lie over the table."""
    from ..collision import Obstacles, capsule_clearance  # the world layer's geometry queries

    root = root2world[:3, 3]
    others = [
        scene.by_name(name).object_id
        for _, _, name, c in boxes
        if name != table[1] and np.linalg.norm(c[:2] - root[:2]) < NEAR_OBJECTS_M
    ]
    obstacles = Obstacles.from_scene(scene, ids=others)
    caps = {s: [i for i, c in enumerate(model.capsules) if c.segment in ARM_SEGMENTS[s]] for s in ("r", "l")}
    # first choice: the hands on the table just past its near edge, elbows down by the trunk
    V = scene.world_vertices(scene.by_name(table[1]).object_id)
    edge = float((V @ root2world[:3, :3])[:, 1].min() - root2world[:3, :3][:, 1] @ root2world[:3, 3])
    q, _ = seated_posture(model, seat_top=seat_top, table_top=table[0], table_edge=edge)
    F = forward_kinematics(model, q, root2world)
    P0, P1, R = capsules_in_world(model, F)
    hands = [i for i, c in enumerate(model.capsules) if c.segment in ("hand_r", "hand_l")]
    mids = 0.5 * (P0[hands] + P1[hands])[:, :2]
    arm = caps["r"] + caps["l"]
    on_edge = abs(q[model.index("wrist_deviation_r")]) > 0.0
    if on_edge and _top_under(boxes, mids, table[0] - 1e-6, table[0] + 1e-6) is not None:
        if len(obstacles) == 0 or capsule_clearance(P0[arm], P1[arm], R[arm], obstacles).min() >= EDGE_CLEARANCE_M:
            return q
    chosen = []
    for k, s in enumerate(("r", "l")):
        for rot in REST_ROTATIONS_RAD:
            r2 = (rot, 0.0) if k == 0 else (0.0, rot)
            q, _ = seated_posture(model, seat_top=seat_top, table_top=table[0], shoulder_rotation=r2)
            F = forward_kinematics(model, q, root2world)
            wrist = F[model.segments[f"hand_{s}"]][:2, 3][None]
            if _top_under(boxes, wrist, table[0] - 1e-6, table[0] + 1e-6) is None:
                continue
            P0, P1, R = capsules_in_world(model, F)
            idx = caps[s]
            if len(obstacles) == 0 or capsule_clearance(P0[idx], P1[idx], R[idx], obstacles).min() >= REST_CLEARANCE_M:
                chosen.append(rot)
                break
        else:
            return None
    q, _ = seated_posture(model, seat_top=seat_top, table_top=table[0], shoulder_rotation=(chosen[0], chosen[1]))
    return q
