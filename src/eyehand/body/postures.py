"""Named postures: joint vectors for standing and seated bodies, and root placement."""

from __future__ import annotations

import numpy as np

from ..transforms import heading2world
from ..types import PostureName
from ..validate import check_finite_array
from .model import BodyModel

POSTURES = ("standing", "seated")
EDGE_SETBACK_M = 0.02  # a resting wrist this far short of the table's edge (hands on, forearms off)
SUPPORT_GAP_M = 0.002  # resting segments lie this far above their support (no contact jitter in checks)


def posture(model: BodyModel, name: PostureName = "standing") -> np.ndarray:
    """Joint vector of a named posture (rad): ``standing`` (arms relaxed at the sides) or
    ``seated`` (thighs horizontal, shanks vertical, forearms resting forward as on a table)."""
    if name not in POSTURES:
        raise ValueError(f"unknown posture {name!r}; known: {POSTURES}")
    q = model.zero()
    d = np.radians
    for s in ("_r", "_l"):
        q[model.index("elbow_flexion" + s)] = d(10.0)
        q[model.index("shoulder_abduction" + s)] = d(4.0)
        if name == "seated":
            q[model.index("hip_flexion" + s)] = d(90.0)
            q[model.index("knee_flexion" + s)] = d(90.0)
            # forearms resting on a table top at about 0.42 H, hands near its edge
            q[model.index("shoulder_flexion" + s)] = d(10.0)
            q[model.index("elbow_flexion" + s)] = d(90.0)
            q[model.index("shoulder_rotation" + s)] = d(25.0)
    return model.clamp(q)


def root_height(model: BodyModel, name: PostureName = "standing") -> float:
    """Height of the pelvis origin above the floor for a posture (feet on the floor)."""
    if name not in POSTURES:
        raise ValueError(f"unknown posture {name!r}; known: {POSTURES}")
    d = model.dims
    return d["hip_height"] if name == "standing" else d["knee_height"]


def place(
    model: BodyModel, xy, heading: float = 0.0, posture_name: PostureName = "standing", floor: float = 0.0
) -> np.ndarray:
    """``root2world`` for a body of a posture standing/seated at world ``xy`` turned by ``heading``
    (rad, counter-clockwise about world z; 0 faces world +y)."""
    xy = check_finite_array("xy", xy, (2,))
    heading = float(check_finite_array("heading", heading, ()))
    return heading2world((xy[0], xy[1], floor + root_height(model, posture_name)), heading)


def pelvis_drop(model: BodyModel) -> float:
    """How far the lowest point of the seated body (the pelvis capsule's bottom) lies below the
    pelvis origin, m: a seat's top must be this far below the root."""
    cap = next(c for c in model.capsules if c.segment == "pelvis")
    return cap.radius - min(cap.p0[2], cap.p1[2])


def _capsule_radius(model: BodyModel, segment: str) -> float:
    return next(c.radius for c in model.capsules if c.segment == segment)


def seated_posture(
    model: BodyModel,
    *,
    seat_top: float | None = None,
    table_top: float | None = None,
    shoulder_rotation: tuple[float, float] = (0.0, 0.0),
    table_edge: float | None = None,
):
    """A seated posture fitted to a chair and a table: ``(q, root_z)``.

    ``seat_top`` is the seat's height above the floor (m; default: the height that puts the pelvis
    origin at knee height, thighs horizontal and shanks vertical). The pelvis rests on it
    (``root_z = seat_top + pelvis_drop + SUPPORT_GAP_M``); the knees bend so the feet reach the floor
    (more than 90 degrees under a low seat; a high stool leaves them hanging at 90).

    ``table_top`` (m above the floor, or None) is the top of a table in front. With ``table_edge``
    (m, how far in front of the shoulders its near edge is) the hands rest on the table just past
    the edge, flat, the forearms sloping down to elbows that hang by the trunk (the usual way to
    sit at a table). Without it, or where that does not fit, the forearms lie on
    it, horizontal, their underside ``SUPPORT_GAP_M`` above the top (the upper arms tilt forward
    until the elbows come up to it; on a table lower than the hanging elbows, the forearms slope
    down onto it). Without a table, or with one above what the elbows can reach, the forearms rest
    on the thighs. ``shoulder_rotation`` (rad, right and left; positive turns the forearm inward)
    swings a forearm on the table about its upper arm while it stays horizontal (the elbow flexion
    follows: ``tan e = cos a / (cos r sin a)``); 0 keeps the hands shoulder-width apart.
    """
    d = model.dims
    drop = pelvis_drop(model)
    if seat_top is None:
        root_z = d["knee_height"]
    else:
        seat_top = float(check_finite_array("seat_top", seat_top, ()))
        if not 0.0 < seat_top < d["hip_height"]:
            raise ValueError(
                f"seat_top must be above the floor and below the hip height {d['hip_height']:.3f} m, got {seat_top!r}"
            )
        root_z = seat_top + drop + SUPPORT_GAP_M
    q = model.zero()
    shank = d["knee_height"] - d["ankle_height"]
    # thighs horizontal at root_z; the ankle must come down to ankle height
    c = np.clip((root_z - d["ankle_height"]) / shank, -1.0, 1.0)
    knee = np.pi / 2.0 + np.arccos(c)  # shank tilted back under the seat when the seat is low
    r_fore = _capsule_radius(model, "forearm_r")
    shoulder_z = root_z + d["shoulder_height"] - d["hip_height"]
    Lu, Lf = d["upper_arm"], d["forearm"]
    arm = None
    pitch = 0.0  # wrist deviation that lays the hand flat when the forearm slopes
    if table_top is not None and table_edge is not None:
        edge = _hands_on_edge(model, shoulder_z, float(table_top), float(table_edge))
        if edge is not None:
            arm, pitch = edge[:2], edge[2]
    if arm is None and table_top is not None:
        table_top = float(check_finite_array("table_top", table_top, ()))
        # the forearm's axis height: its underside, and the (thicker) upper arm's end at the elbow, clear the top
        z_fore = table_top + max(r_fore, _capsule_radius(model, "upper_arm_r")) + SUPPORT_GAP_M
        drop_elbow = shoulder_z - z_fore
        if 0.0 < drop_elbow <= Lu:  # elbows come up to the table: forearm horizontal on it
            a = np.arccos(drop_elbow / Lu)
            arm = (a, np.pi / 2.0 - a)
        # a table lower than the hanging elbows would need a bent trunk: the forearms go to the thighs
    if arm is None:  # forearms on the thighs (hanging upper arms, forearms sloping down to them)
        z_fore = root_z + _capsule_radius(model, "thigh_r") + r_fore + SUPPORT_GAP_M
        drop_elbow = shoulder_z - z_fore
        if drop_elbow > Lu:
            arm = (0.0, np.arccos(min((drop_elbow - Lu) / Lf, 1.0)))
        else:
            a = np.arccos(max(drop_elbow, 0.0) / Lu)
            arm = (a, np.pi / 2.0 - a)
    for s, rot in zip(("_r", "_l"), shoulder_rotation):
        rot = float(check_finite_array("shoulder_rotation", rot, ()))
        q[model.index("hip_flexion" + s)] = np.pi / 2.0
        q[model.index("knee_flexion" + s)] = knee
        q[model.index("ankle_flexion" + s)] = knee - np.pi / 2.0  # feet flat on the floor
        q[model.index("shoulder_flexion" + s)] = arm[0]
        a = arm[0]
        # a horizontal forearm after the rotation r about the tilted upper arm (the on-table case)
        flat = a != 0.0 and pitch == 0.0  # a forearm lying on the top (not the hands-on-edge posture)
        e = float(np.arctan2(np.cos(a), np.cos(rot) * np.sin(a))) if flat else arm[1]
        q[model.index("shoulder_rotation" + s)] = rot if flat else 0.0
        q[model.index("elbow_flexion" + s)] = e
        q[model.index("wrist_deviation" + s)] = pitch
    return model.clamp(q), float(root_z)


def _hands_on_edge(model: BodyModel, shoulder_z: float, top: float, edge: float):
    """Shoulder flexion, elbow flexion and wrist deviation (rad) that put the wrists just past a
    table's near edge (``edge`` m in front of the shoulders, ``top`` m high) with the hands flat on
    the top and the forearms clear of the edge; None if the arm cannot (an edge too far or too high)."""
    d = model.dims
    Lu, Lf = d["upper_arm"], d["forearm"]
    r_f, r_h = _capsule_radius(model, "forearm_r"), _capsule_radius(model, "hand_r")
    y_w = edge - EDGE_SETBACK_M  # the wrist just short of the edge: the hand lies on the table, the forearm clear
    for lift in np.arange(0.0, 0.06, 0.004):
        z_w = top + r_h + SUPPORT_GAP_M + lift
        dy, dz = y_w, z_w - shoulder_z  # wrist from the shoulder, sagittal plane
        L = float(np.hypot(dy, dz))
        if L >= Lu + Lf or L <= abs(Lu - Lf):
            return None
        # two-link planar IK, elbow down and back: angles from the downward vertical
        c_e = (L * L - Lu * Lu - Lf * Lf) / (2.0 * Lu * Lf)
        inner = float(np.arccos(np.clip(c_e, -1.0, 1.0)))  # elbow flexion
        to_w = float(np.arctan2(dy, -dz))  # direction of the wrist from straight down
        a = to_w - float(np.arctan2(Lf * np.sin(inner), Lu + Lf * np.cos(inner)))
        ey, ez = Lu * np.sin(a), shoulder_z - Lu * np.cos(a)
        # the forearm's clearance over the edge corner
        wy, wz = ey + Lf * np.sin(a + inner), ez - Lf * np.cos(a + inner)
        t = np.clip(((edge - ey) * (wy - ey) + (top - ez) * (wz - ez)) / (Lf * Lf), 0.0, 1.0)
        gap = float(np.hypot(ey + t * (wy - ey) - edge, ez + t * (wz - ez) - top)) - r_f
        above = ez + t * (wz - ez) > top
        if a < -0.2 or not above or gap < SUPPORT_GAP_M:
            continue
        slope = a + inner - np.pi / 2.0  # forearm rise above the horizontal
        return float(a), float(inner), float(-slope)
    return None
