"""Goal alternatives: the elbow swivelled about the shoulder-wrist axis, the hand kept in place.

An arm of 7 joints placing a hand (6 degrees of freedom) has one redundant degree: the elbow can
turn on a circle about the shoulder-wrist axis while the wrist stays put. ``swivel_goals`` turns
the upper arm and forearm rigidly by an angle about that axis (the elbow flexion is unchanged),
then solves the three distal joints (pronation, wrist flexion, wrist deviation) so that the hand
keeps its orientation, hence the palm point too. Angles whose posture leaves the joint limits are
dropped.
"""

from __future__ import annotations

import numpy as np

from ..body import BodyModel, arm_forward_kinematics
from ..transforms import rot_axis_angle
from ..types import Side
from ..validate import check_choice, check_finite_array

_LIMIT_TOL = 1e-9  # rad: a decomposed angle on its limit up to roundoff is inside


def _axis_signs(axes: np.ndarray) -> np.ndarray:
    """The sign of each joint axis' one non-zero component (axes are +-x, +-y or +-z)."""
    return np.array([float(np.sign(a[np.argmax(np.abs(a))])) for a in axes])


def _euler_xyz(R: np.ndarray) -> list[tuple[float, float, float]]:
    """Both ``(a, b, c)`` with ``R = Rx(a) Ry(b) Rz(c)``."""
    sb = float(np.clip(R[0, 2], -1.0, 1.0))
    b = float(np.arcsin(sb))
    a = float(np.arctan2(-R[1, 2], R[2, 2]))
    c = float(np.arctan2(-R[0, 1], R[0, 0]))
    return [(a, b, c), (_wrap(a + np.pi), _wrap(np.pi - b), _wrap(c + np.pi))]


def _euler_zyx(R: np.ndarray) -> list[tuple[float, float, float]]:
    """Both ``(a, b, c)`` with ``R = Rz(a) Ry(b) Rx(c)``."""
    sb = float(np.clip(-R[2, 0], -1.0, 1.0))
    b = float(np.arcsin(sb))
    a = float(np.arctan2(R[1, 0], R[0, 0]))
    c = float(np.arctan2(R[2, 1], R[2, 2]))
    return [(a, b, c), (_wrap(a + np.pi), _wrap(np.pi - b), _wrap(c + np.pi))]


def _wrap(x: float) -> float:
    return float((x + np.pi) % (2.0 * np.pi) - np.pi)


def swivel_goals(model: BodyModel, side: Side, q_goal, angles) -> np.ndarray:
    """Goal postures with the elbow swivelled by ``angles``; see :func:`swivel_goals_with_angles`."""
    return swivel_goals_with_angles(model, side, q_goal, angles)[0]


def swivel_goals_with_angles(model: BodyModel, side: Side, q_goal, angles) -> tuple[np.ndarray, list[float]]:
    """Goal postures with the elbow swivelled by ``angles`` (rad) and the hand frame unchanged.

    Parameters
    ----------
    model : BodyModel
    side : {"right", "left"}
    q_goal : (7,) array_like
        Arm joint angles (rad, the chain's order), inside the limits.
    angles : array_like (n,)
        Swivel angles about the shoulder-to-wrist axis, rad (positive: counter-clockwise seen
        from the wrist toward the shoulder).

    Returns
    -------
    ``(postures, kept)``: (m, 7) float64 array, m <= n: the postures of the angles whose posture
    is inside the joint limits, in the order of ``angles``; each has the wrist position and the
    hand orientation of ``q_goal`` (to roundoff), so the palm point too. ``kept``: those m angles.
    """
    if not isinstance(model, BodyModel):
        raise TypeError(f"model must be an eyehand BodyModel, got {model!r}")
    check_choice("side", side, ("right", "left"))
    q = check_finite_array("q_goal", q_goal, (7,))
    ang = check_finite_array("angles", np.asarray(angles, dtype=np.float64).reshape(-1))
    chain = model.arm_chain(side)
    lo, hi = chain.lower, chain.upper
    sg = _axis_signs(chain.axes)
    F = arm_forward_kinematics(chain, q)
    wrist = F[6][:3, 3]  # the frame after pronation: its origin is the wrist
    n = np.linalg.norm(wrist)
    if n < 1e-9:
        return np.empty((0, 7)), []
    axis = wrist / n
    R_upper = F[3][:3, :3]  # after the three shoulder joints
    R_hand = F[7][:3, :3]
    Rx3 = rot_axis_angle(chain.axes[3], q[3])
    lo3, hi3 = (lo[:3] - _LIMIT_TOL).tolist(), (hi[:3] + _LIMIT_TOL).tolist()
    lo4, hi4 = (lo[4:] - _LIMIT_TOL).tolist(), (hi[4:] + _LIMIT_TOL).tolist()
    s0, s1, s2, _, s4, s5, s6 = sg.tolist()
    q0, q1, q2, _, q4, q5, q6 = q.tolist()
    out = []
    kept = []
    for phi in ang.tolist():
        R_sw = rot_axis_angle(axis, phi)
        Ru = R_sw @ R_upper
        best = None  # (distance from q_goal's joints, angles): plain floats, the same tests as arrays
        for a, b, c in _euler_xyz(Ru):
            x, y, z = a * s0, b * s1, c * s2
            if lo3[0] <= x <= hi3[0] and lo3[1] <= y <= hi3[1] and lo3[2] <= z <= hi3[2]:
                d = abs(x - q0) + abs(y - q1) + abs(z - q2)
                if best is None or d < best[0]:
                    best = (d, (x, y, z))
        if best is None:
            continue
        R_rel = (Ru @ Rx3).T @ R_hand
        best_w = None
        for a, b, c in _euler_zyx(R_rel):
            x, y, z = a * s4, b * s5, c * s6
            if lo4[0] <= x <= hi4[0] and lo4[1] <= y <= hi4[1] and lo4[2] <= z <= hi4[2]:
                d = abs(x - q4) + abs(y - q5) + abs(z - q6)
                if best_w is None or d < best_w[0]:
                    best_w = (d, (x, y, z))
        if best_w is None:
            continue
        out.append((*best[1], q[3], *best_w[1]))
        kept.append(phi)
    if not out:
        return np.empty((0, 7)), []
    return np.clip(np.array(out, dtype=np.float64), lo, hi), kept
