"""Forward kinematics of the whole body (numba), and the frames built from it.

``frames2world`` is an (n_frames, 4, 4) array: ``frames2world[k]`` maps points in frame ``k`` to
the world. Frame ``k + 1`` is the child of joint ``k``; frame 0 is the pelvis.
"""

from __future__ import annotations

import numba
import numpy as np

from ..types import Side
from ..validate import check_finite_array, check_rigid_transform
from .model import SIDES, BodyModel, check_q


@numba.njit(cache=True, inline="always")
def rodrigues_entries(axis, c, s):
    """The 9 entries (row-major) of ``Rot(axis, angle)`` from its cosine ``c`` and sine ``s``.

    The jitted twin of ``eyehand.transforms.rot_axis_cos_sin`` (numba cannot call that numpy
    version in nopython mode, and the kernels want scalars, not an allocated matrix); ``axis``
    (3,) is unit length. Shared by ``compose_revolute`` and the reach kernels.
    """
    ax, ay, az = axis[0], axis[1], axis[2]
    t = 1.0 - c
    r00 = c + ax * ax * t
    r01 = ax * ay * t - az * s
    r02 = ax * az * t + ay * s
    r10 = ay * ax * t + az * s
    r11 = c + ay * ay * t
    r12 = ay * az * t - ax * s
    r20 = az * ax * t - ay * s
    r21 = az * ay * t + ax * s
    r22 = c + az * az * t
    return r00, r01, r02, r10, r11, r12, r20, r21, r22


@numba.njit(cache=True, inline="always")
def compose_revolute(P, origin, axis, q, C):
    """``C = P @ Trans(origin) @ Rot(axis, q)``: the frame after one revolute joint (4, 4).

    ``P`` is the parent frame, ``origin`` (3,) the joint position and ``axis`` (3,) its unit axis,
    both in ``P``. Shared by the body FK and the arm-chain kernels of ``eyehand.body.arm``.
    """
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = rodrigues_entries(axis, np.cos(q), np.sin(q))
    ox, oy, oz = origin[0], origin[1], origin[2]
    for i in range(3):
        p0, p1, p2 = P[i, 0], P[i, 1], P[i, 2]
        C[i, 0] = p0 * r00 + p1 * r10 + p2 * r20
        C[i, 1] = p0 * r01 + p1 * r11 + p2 * r21
        C[i, 2] = p0 * r02 + p1 * r12 + p2 * r22
        C[i, 3] = p0 * ox + p1 * oy + p2 * oz + P[i, 3]
    C[3, 0] = 0.0
    C[3, 1] = 0.0
    C[3, 2] = 0.0
    C[3, 3] = 1.0


@numba.njit(cache=True)
def _fk_kernel(parent, origin, axis, q, root2world, out):
    out[0] = root2world
    for j in range(q.shape[0]):
        compose_revolute(out[parent[j]], origin[j], axis[j], q[j], out[j + 1])


@numba.njit(cache=True)
def _fk_batch_kernel(parent, origin, axis, Q, roots, out):
    for b in range(Q.shape[0]):
        _fk_kernel(parent, origin, axis, Q[b], roots[b], out[b])


@numba.njit(cache=True, nogil=True)
def _fk_bodies_kernel(parent, origins, axis, Q, roots, out):
    for b in range(Q.shape[0]):
        _fk_kernel(parent, origins[b], axis, Q[b], roots[b], out[b])


def forward_kinematics_bodies(parent, axis, origins, Q, roots2world, out=None) -> np.ndarray:
    """FK of ``n`` bodies of one topology (the same ``parent`` (J,) and ``axis`` (J, 3), as every
    ``build_humanoid`` body has) with their own joint ``origins`` (n, J, 3) (their sizes), joint
    angles ``Q`` (n, J) and placements ``roots2world`` (n, 4, 4), in one kernel call:
    (n, J + 1, 4, 4), each body's frames as :func:`forward_kinematics` gives them, bit for bit.
    The world poses all of a tick's moving bodies with it."""
    n, J = len(Q), len(parent)
    Qa = check_finite_array("Q", Q, (n, J))
    R = check_finite_array("roots2world", roots2world, (n, 4, 4))
    origins_a = check_finite_array("origins", origins, (n, J, 3))
    if out is None:
        out = np.empty((n, J + 1, 4, 4))
    _fk_bodies_kernel(parent, origins_a, axis, Qa, R, out)
    return out


def eye2world_bodies(eye_r: int, eye_l: int, frames2world: np.ndarray) -> np.ndarray:
    """:func:`eye2world` of a batch of bodies' frames (n, F, 4, 4) (frame indices ``eye_r``,
    ``eye_l``): (n, 4, 4), the same arithmetic element by element."""
    E = frames2world[:, eye_r].copy()
    E[:, :3, 3] = 0.5 * (frames2world[:, eye_r, :3, 3] + frames2world[:, eye_l, :3, 3])
    Rr, Rl = frames2world[:, eye_r, :3, :3], frames2world[:, eye_l, :3, :3]
    for i in np.flatnonzero(np.abs(Rr - Rl).max(axis=(1, 2)) > 1e-9):  # vergence: as eye2world
        U, _, Vt = np.linalg.svd(Rr[i] + Rl[i])
        E[i, :3, :3] = U @ Vt
    return E


def forward_kinematics(model: BodyModel, q, root2world=None, out=None) -> np.ndarray:
    """World transforms of every frame for joint angles ``q`` (n_dof,) rad.

    Returns ``frames2world`` (n_frames, 4, 4) float64; ``out`` may be a preallocated array.
    """
    q = check_q(model, q)
    root2world = np.eye(4) if root2world is None else check_rigid_transform("root2world", root2world)
    if out is None:
        out = np.empty((model.n_frames, 4, 4))
    _fk_kernel(model.joint_parent, model.joint_origin, model.joint_axis, q, root2world, out)
    return out


def forward_kinematics_batch(model: BodyModel, Q, roots2world, out=None) -> np.ndarray:
    """Batched FK: ``Q`` (n, n_dof), ``roots2world`` (n, 4, 4) -> (n, n_frames, 4, 4)."""
    Q = check_finite_array("Q", Q, (-1, model.n_dof))
    roots = check_finite_array("roots2world", roots2world, (Q.shape[0], 4, 4))
    if out is None:
        out = np.empty((Q.shape[0], model.n_frames, 4, 4))
    _fk_batch_kernel(model.joint_parent, model.joint_origin, model.joint_axis, Q, roots, out)
    return out


def eye2world(model: BodyModel, frames2world: np.ndarray) -> np.ndarray:
    """The cyclopean view frame: midway between the eyes, oriented by the mean of the two eyes.

    The eyes are driven together by the gaze controller (same yaw and pitch, no vergence), so the
    mean rotation is either eye's rotation; position is the midpoint of the two eye centres.
    """
    segs = model.segments
    return eye2world_bodies(segs["eye_r"], segs["eye_l"], frames2world[None])[0]


def shoulder2world(model: BodyModel, frames2world: np.ndarray, side: Side) -> np.ndarray:
    """The shoulder frame of one arm: chest axes at the shoulder joint centre."""
    if side not in SIDES:
        raise ValueError(f"side must be 'right' or 'left', got {side!r}")
    chest2world = frames2world[model.segments["chest"]]
    T = chest2world.copy()
    T[:3, 3] = chest2world[:3, :3] @ model.shoulder_in_chest(side) + chest2world[:3, 3]
    return T


def point_in_world(
    model: BodyModel, frames2world: np.ndarray, segment: str, p_in_segment=(0.0, 0.0, 0.0)
) -> np.ndarray:
    """A point fixed in a segment (or joint frame), mapped to the world."""
    T = frames2world[model.frame(segment)]
    return T[:3, :3] @ np.asarray(p_in_segment, dtype=np.float64) + T[:3, 3]


def wrist_in_world(model: BodyModel, frames2world: np.ndarray, side: Side) -> np.ndarray:
    return point_in_world(model, frames2world, "hand_r" if side == "right" else "hand_l")


def fingertip_in_world(model: BodyModel, frames2world: np.ndarray, side: Side) -> np.ndarray:
    seg = "hand_r" if side == "right" else "hand_l"
    return point_in_world(model, frames2world, seg, (0.0, 0.0, -model.dims["hand"]))


def capsules_in_world(model: BodyModel, frames2world: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """End points (n_caps, 3) x2 and radii (n_caps,) of every capsule, in the world."""
    n = len(model.capsules)
    P0 = np.empty((n, 3))
    P1 = np.empty((n, 3))
    rad = np.empty(n)
    for i, c in enumerate(model.capsules):
        T = frames2world[c.frame]
        P0[i] = T[:3, :3] @ np.asarray(c.p0) + T[:3, 3]
        P1[i] = T[:3, :3] @ np.asarray(c.p1) + T[:3, 3]
        rad[i] = c.radius
    return P0, P1, rad
