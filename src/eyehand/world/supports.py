"""Supports for a seated body: the seat under the pelvis and the table under the forearms.

An agent added seated looks for them in the scene (objects that are not body segments, by their
world bounding box): the seat's top sets the pelvis height and the table's top where the forearms
rest (:func:`eyehand.body.seated_posture`). Found once, when the agent is added.
"""

from __future__ import annotations

import numpy as np

from ..body import BodyModel, forward_kinematics, seated_posture
from ..transforms import apply, heading2world

FOREARM_REST_Y_FRACTION = 0.20  # where the table must be under the forearms: this fraction of height in front


def _top_under(scene, points_xy: np.ndarray, z_lo: float, z_hi: float, exclude_owner=None):
    """The highest top (z, name) among static objects whose world box covers every point (x, y)
    and whose top lies in [z_lo, z_hi]; None if none."""
    best = None
    for obj in scene.objects:
        if obj.owner is not None:
            continue
        V = scene.world_vertices(obj.object_id)
        lo, hi = V.min(axis=0), V.max(axis=0)
        inside = np.all((points_xy >= lo[:2]) & (points_xy <= hi[:2]))
        if inside and z_lo <= hi[2] <= z_hi and (best is None or hi[2] > best[0]):
            best = (float(hi[2]), obj.name)
    return best


def fit_seated(scene, model: BodyModel, xy, heading: float):
    """``(q, root2world, seat_name, table_name)`` of a body seated at ``xy`` facing ``heading``
    (rad), fitted to the seat and table the scene has there (names None where none is found)."""
    d = model.dims
    body2world = heading2world((xy[0], xy[1], 0.0), heading)
    pelvis_xy = apply(body2world, np.zeros(3))[None, :2]
    seat = _top_under(scene, pelvis_xy, 0.15 * model.height, d["hip_height"] - 0.01)
    seat_top = None if seat is None else seat[0]
    q0, root_z = seated_posture(model, seat_top=seat_top)
    shoulder_z = root_z + d["shoulder_height"] - d["hip_height"]
    sx, fy = d["shoulder_half_width"], FOREARM_REST_Y_FRACTION * model.height
    rest_xy = np.array([apply(body2world, np.array([s * sx, fy, 0.0]))[:2] for s in (1.0, -1.0)])
    table = _top_under(scene, rest_xy, root_z, shoulder_z)
    q = q0
    if table is not None:
        q, root_z = seated_posture(model, seat_top=seat_top, table_top=table[0])
    root2world = heading2world((xy[0], xy[1], root_z), heading)
    if table is not None:  # keep it only if the wrists really lie over the table
        F = forward_kinematics(model, q, root2world)
        wrists = np.array([F[model.segments[f"hand_{s}"]][:2, 3] for s in ("r", "l")])
        if _top_under(scene, wrists, table[0] - 1e-6, table[0] + 1e-6) is None:
            q, table = q0, None
    return q, root2world, (None if seat is None else seat[1]), (None if table is None else table[1])
