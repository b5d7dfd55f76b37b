"""The gaze controller's per-tick kernel: the trunk and head rotations and the head position along
the pelvis-to-head chain (a numba twin of the plain-float loop it replaced, operation for
operation, so the results are the same bit for bit).

Kept apart from :mod:`eyehand.behaviour.gaze` so that importing the behaviour package does not
import numba; the controller imports this module when it is built."""

from __future__ import annotations

import math

import numba
import numpy as np

from ..body.kinematics import rodrigues_entries


@numba.njit(cache=True, nogil=True)
def head_pose_kernel(
    root2world: np.ndarray,
    q: np.ndarray,
    head: np.ndarray,
    chain: np.ndarray,
    origins: np.ndarray,
    axes: np.ndarray,
    trunk_pos: int,
    i_spine_yaw: int,
    i_neck_yaw: int,
    i_neck_pitch: int,
    R_trunk: np.ndarray,
    R_head: np.ndarray,
    p_head: np.ndarray,
) -> None:
    """Walk the chain from ``root2world`` (4, 4): joint ``chain[k]`` at ``origins[k]`` about
    ``axes[k]``, its angle from ``q`` except spine_yaw, neck_yaw and neck_pitch, which come from
    ``head`` (3,). Writes the rotation of the frame before ``trunk_pos`` into ``R_trunk`` (9,), the
    last frame's rotation into ``R_head`` (9,) and its origin into ``p_head`` (3,)."""
    r0, r1, r2 = root2world[0, 0], root2world[0, 1], root2world[0, 2]
    r3, r4, r5 = root2world[1, 0], root2world[1, 1], root2world[1, 2]
    r6, r7, r8 = root2world[2, 0], root2world[2, 1], root2world[2, 2]
    px, py, pz = root2world[0, 3], root2world[1, 3], root2world[2, 3]
    for k in range(len(chain)):
        if k == trunk_pos:
            R_trunk[0], R_trunk[1], R_trunk[2] = r0, r1, r2
            R_trunk[3], R_trunk[4], R_trunk[5] = r3, r4, r5
            R_trunk[6], R_trunk[7], R_trunk[8] = r6, r7, r8
        j = chain[k]
        if j == i_spine_yaw:
            a = head[0]
        elif j == i_neck_yaw:
            a = head[1]
        elif j == i_neck_pitch:
            a = head[2]
        else:
            a = q[j]
        ox, oy, oz = origins[k, 0], origins[k, 1], origins[k, 2]
        px += r0 * ox + r1 * oy + r2 * oz
        py += r3 * ox + r4 * oy + r5 * oz
        pz += r6 * ox + r7 * oy + r8 * oz
        m0, m1, m2, m3, m4, m5, m6, m7, m8 = rodrigues_entries(axes[k], math.cos(a), math.sin(a))
        n0 = r0 * m0 + r1 * m3 + r2 * m6
        n1 = r0 * m1 + r1 * m4 + r2 * m7
        n2 = r0 * m2 + r1 * m5 + r2 * m8
        n3 = r3 * m0 + r4 * m3 + r5 * m6
        n4 = r3 * m1 + r4 * m4 + r5 * m7
        n5 = r3 * m2 + r4 * m5 + r5 * m8
        n6 = r6 * m0 + r7 * m3 + r8 * m6
        n7 = r6 * m1 + r7 * m4 + r8 * m7
        n8 = r6 * m2 + r7 * m5 + r8 * m8
        r0, r1, r2, r3, r4, r5, r6, r7, r8 = n0, n1, n2, n3, n4, n5, n6, n7, n8
    R_head[0], R_head[1], R_head[2] = r0, r1, r2
    R_head[3], R_head[4], R_head[5] = r3, r4, r5
    R_head[6], R_head[7], R_head[8] = r6, r7, r8
    p_head[0], p_head[1], p_head[2] = px, py, pz
