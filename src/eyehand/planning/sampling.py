"""Where a path is checked: normalised times with a bounded arm displacement between them (numba).

A point of the arm moves at most ``sum_j L_j |dq_j/dtau| dtau`` between two postures, with ``L_j``
the largest distance from joint ``j`` to any point of the capsule axes beyond it (every point
distal to a revolute joint moves on a circle about its axis, of radius at most that distance). The
kernel bounds ``|dq_j/dtau|`` on a fine grid of ``tau`` (the grid values plus a Lipschitz
remainder from a bound on ``|d^2q/dtau^2|``), and places check times so that no point of any
capsule axis moves more than ``step`` between two consecutive ones (docs/planning.md#sampling-no-capsule-skips-through-an-obstacle).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from ..motion.via import BUMP_MAX_ACCEL

GRID = 256  # intervals of the displacement bound's grid over tau in [0, 1]


@numba.njit(cache=True, nogil=True, inline="always")
def bump_and_slope(tau):
    """bump(tau) and its tau-derivative (see eyehand.motion.via)."""
    if tau <= 0.0 or tau >= 1.0:
        return 0.0, 0.0
    if tau <= 0.5:
        u, s = 2.0 * tau, 1.0
    else:
        u, s = 2.0 - 2.0 * tau, -1.0
    u2 = u * u
    return u2 * u * (20.0 - 25.0 * u + 8.0 * u2) / 3.0, 2.0 * s * u2 * (20.0 - 100.0 / 3.0 * u + 40.0 / 3.0 * u2)


@numba.njit(cache=True, nogil=True)
def check_times(b, via, L, step, accel_bump):
    """Normalised check times (m,) from 0 to 1 with at most ``step`` (m) of arm motion between two.

    ``b`` (6, 7) are the direct quintic's coefficients in tau, ``via`` (7,) the bounce, ``L`` (7,)
    the lever arms (m), ``accel_bump`` the bound on ``|bump''|``.
    """
    n = b.shape[1]
    h = 1.0 / GRID
    m2 = np.empty(n)
    for j in range(n):
        m2[j] = (2.0 * abs(b[2, j]) + 6.0 * abs(b[3, j]) + 12.0 * abs(b[4, j]) + 20.0 * abs(b[5, j])) + abs(
            via[j]
        ) * accel_bump
    speed = np.empty((GRID + 1, n))
    for i in range(GRID + 1):
        t = i * h
        _, db = bump_and_slope(t)
        for j in range(n):
            v = b[1, j] + t * (2.0 * b[2, j] + t * (3.0 * b[3, j] + t * (4.0 * b[4, j] + t * 5.0 * b[5, j])))
            speed[i, j] = abs(v + via[j] * db)
    D = np.empty(GRID)
    for i in range(GRID):
        d = 0.0
        for j in range(n):
            d += L[j] * (0.5 * (speed[i, j] + speed[i + 1, j]) + 0.5 * m2[j] * h)
        D[i] = d * h
    # two passes: count, then fill
    out = np.empty(1)
    for fill in range(2):
        k = 0
        if fill == 1:
            out[0] = 0.0
        k = 1
        acc = 0.0
        for i in range(GRID):
            a = i * h
            if acc + D[i] <= step:
                acc += D[i]
                continue
            if acc > 0.0:
                if fill == 1:
                    out[k] = a
                k += 1
            if D[i] > step:
                pieces = int(math.ceil(D[i] / step))
                for p in range(1, pieces):
                    if fill == 1:
                        out[k] = a + h * p / pieces
                    k += 1
                acc = D[i] / pieces
            else:
                acc = D[i]
        if fill == 1:
            out[k] = 1.0
        k += 1
        if fill == 0:
            out = np.empty(k)
    return out


@numba.njit(cache=True, nogil=True)
def path_postures(b, via, taus, out):
    """Postures ``out`` (m, 7) of the direct quintic ``b`` plus ``via * bump`` at ``taus`` (m,)."""
    n = b.shape[1]
    for i in range(taus.shape[0]):
        t = taus[i]
        bb, _ = bump_and_slope(t)
        for j in range(n):
            q = ((((b[5, j] * t + b[4, j]) * t + b[3, j]) * t + b[2, j]) * t + b[1, j]) * t + b[0, j]
            out[i, j] = q + via[j] * bb


def lever_arms(upper_arm: float, forearm: float, seg0, seg1, joint_points) -> np.ndarray:
    """``L_j`` (7,), m: the largest distance from each arm joint to a capsule-axis point beyond it.

    ``seg0, seg1`` are the three capsule axes' end points (3, 3) (upper arm, forearm, hand) in the
    zero posture and ``joint_points`` the shoulder, elbow and wrist there (3, 3). Distances inside
    one rigid link are fixed; across a joint the triangle inequality bounds them, so the values
    hold for every posture.
    """
    sh, el, wr = (np.asarray(p, dtype=np.float64) for p in joint_points)
    s0, s1 = np.asarray(seg0, dtype=np.float64), np.asarray(seg1, dtype=np.float64)

    def far(k, p):
        return max(float(np.linalg.norm(s0[k] - p)), float(np.linalg.norm(s1[k] - p)))

    l_wrist = far(2, wr)
    l_elbow = max(far(1, el), far(2, el), forearm + l_wrist)
    l_shoulder = max(far(0, sh), upper_arm + far(1, el), upper_arm + l_elbow)
    return np.array([l_shoulder] * 3 + [l_elbow] * 2 + [l_wrist] * 2)


__all__ = ["BUMP_MAX_ACCEL", "GRID", "check_times", "lever_arms", "path_postures"]
