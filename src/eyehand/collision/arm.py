"""Arm capsules in the world for a batch of arm postures (numba forward kinematics)."""

from __future__ import annotations

import numba
import numpy as np

from ..body.arm import arm_fk_kernel, check_chain
from ..body.model import SIDES
from ..validate import check_choice, check_finite_array, check_rigid_transform

ARM_SEGMENTS = ("upper_arm", "forearm", "hand")
"""The three arm capsules, in the order of ``arm_capsules``' second axis."""


@numba.njit(cache=True, nogil=True)
def arm_capsules_kernel(origins, axes, shoulder2world, frame, c0, c1, Q, P0, P1):
    """``P0``, ``P1`` (k, n, 3): capsule ``i`` is ``c0[i]``-``c1[i]`` in chain frame ``frame[i]``."""
    T = np.empty((8, 4, 4))
    S = shoulder2world
    for b in range(Q.shape[0]):
        arm_fk_kernel(origins, axes, Q[b], T)
        for i in range(frame.shape[0]):
            F = T[frame[i]]
            for r in range(3):
                # row r of S @ F
                m0 = S[r, 0] * F[0, 0] + S[r, 1] * F[1, 0] + S[r, 2] * F[2, 0]
                m1 = S[r, 0] * F[0, 1] + S[r, 1] * F[1, 1] + S[r, 2] * F[2, 1]
                m2 = S[r, 0] * F[0, 2] + S[r, 1] * F[1, 2] + S[r, 2] * F[2, 2]
                m3 = S[r, 0] * F[0, 3] + S[r, 1] * F[1, 3] + S[r, 2] * F[2, 3] + S[r, 3]
                P0[b, i, r] = m0 * c0[i, 0] + m1 * c0[i, 1] + m2 * c0[i, 2] + m3
                P1[b, i, r] = m0 * c1[i, 0] + m1 * c1[i, 1] + m2 * c1[i, 2] + m3


_GEOMETRY_CACHE: dict = {}


def arm_capsule_geometry(model, side) -> tuple:
    """``(chain, frame (3,), c0 (3, 3), c1 (3, 3), R (3,))``: the side's arm capsules in chain frames."""
    check_choice("side", side, SIDES)
    key = (id(model), side)
    hit = _GEOMETRY_CACHE.get(key)
    if hit is not None and hit[0] is model:
        return hit[1]
    chain = check_chain(model.arm_chain(side))
    s = "_r" if side == "right" else "_l"
    by_seg = {c.segment: c for c in model.capsules}
    frame = np.empty(3, np.int64)
    c0 = np.empty((3, 3))
    c1 = np.empty((3, 3))
    R = np.empty(3)
    body_to_chain = {int(j) + 1: k + 1 for k, j in enumerate(chain.joint_indices)}
    for i, name in enumerate(ARM_SEGMENTS):
        c = by_seg[name + s]
        frame[i] = body_to_chain[int(c.frame)]
        c0[i] = c.p0
        c1[i] = c.p1
        R[i] = c.radius
    for a in (frame, c0, c1, R):
        a.setflags(write=False)
    value = (chain, frame, c0, c1, R)
    if len(_GEOMETRY_CACHE) > 64:
        _GEOMETRY_CACHE.clear()
    _GEOMETRY_CACHE[key] = (model, value)
    return value


def arm_capsules(model, side, shoulder2world, Q) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """World capsules of one arm (upper arm, forearm, hand) for arm postures ``Q``.

    Parameters
    ----------
    model : BodyModel
    side : "right" or "left"
    shoulder2world : (4, 4) rigid transform (``eyehand.body.shoulder2world``)
    Q : (k, 7) or (7,) array_like
        Arm joint angles in ``model.arm_chain(side).joint_names`` order, rad.

    Returns
    -------
    P0, P1 : (k, 3, 3) float64 (or (3, 3) for a single posture)
        Axis end points, world, m: the same geometry as ``model.capsules`` for that side.
    R : (3,) float64 radii, m
    """
    chain, frame, c0, c1, R = arm_capsule_geometry(model, side)
    S = check_rigid_transform("shoulder2world", shoulder2world)
    Qa = check_finite_array("Q", Q)
    single = Qa.shape == (7,)
    if not single and not (Qa.ndim == 2 and Qa.shape[1] == 7):
        raise ValueError(f"Q must have shape (k, 7) or (7,), got shape {Qa.shape}")
    Q2 = np.ascontiguousarray(Qa.reshape(-1, 7))
    P0 = np.empty((len(Q2), 3, 3))
    P1 = np.empty((len(Q2), 3, 3))
    arm_capsules_kernel(chain.origins, chain.axes, np.ascontiguousarray(S), frame, c0, c1, Q2, P0, P1)
    if single:
        return P0[0], P1[0], R.copy()
    return P0, P1, R.copy()
