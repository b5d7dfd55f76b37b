"""One numba kernel per candidate path: postures, arm capsules, clearance, the ramped requirement.

:func:`evaluate_path` walks the check times of one candidate (the direct quintic plus
``via * bump``), computes the three arm capsules in the world at each one (forward kinematics of
the chain) and their clearance to the obstacles, and compares it with the requirement: the margin
``c_s`` in the middle, lower near the ends where it grows with the capsule's displacement from its
own start (or goal) placement (docs/planning.md#the-requirement). A capsule whose clearance
exceeds ``c_s`` by ``k`` steps needs no check for the next ``k`` samples (no capsule-axis point
moves more than one step between two samples, and clearance is 1-Lipschitz in that motion).

:func:`point_jacobian` gives the analytic point Jacobian ``dp/dq_j = a_j x (p - o_j)`` of a point
carried by one of the arm's frames (the push direction of the via search is ``J^T n``).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from ..body.arm import arm_fk_kernel
from ..collision.kernels import CYLINDER, seg_obstacle, segment_segment_params
from .sampling import bump_and_slope

WINDOWS = 8  # time windows of the per-candidate broad phase


@numba.njit(cache=True, nogil=True, inline="always")
def bump_value(tau):
    """``bump(tau)`` (eyehand.motion.via) for one float."""
    if tau <= 0.0 or tau >= 1.0:
        return 0.0
    u = 2.0 * tau if tau <= 0.5 else 2.0 - 2.0 * tau
    return u * u * u * (20.0 - 25.0 * u + 8.0 * u * u) / 3.0


@numba.njit(cache=True, nogil=True, inline="always")
def _capsules(T, S, frame, c0, c1, P0, P1):
    """World capsule axes ``P0``, ``P1`` (3, 3) from the chain frames ``T`` and shoulder2world ``S``."""
    for i in range(3):
        F = T[frame[i]]
        for r in range(3):
            m0 = S[r, 0] * F[0, 0] + S[r, 1] * F[1, 0] + S[r, 2] * F[2, 0]
            m1 = S[r, 0] * F[0, 1] + S[r, 1] * F[1, 1] + S[r, 2] * F[2, 1]
            m2 = S[r, 0] * F[0, 2] + S[r, 1] * F[1, 2] + S[r, 2] * F[2, 2]
            m3 = S[r, 0] * F[0, 3] + S[r, 1] * F[1, 3] + S[r, 2] * F[2, 3] + S[r, 3]
            P0[i, r] = m0 * c0[i, 0] + m1 * c0[i, 1] + m2 * c0[i, 2] + m3
            P1[i, r] = m0 * c1[i, 0] + m1 * c1[i, 1] + m2 * c1[i, 2] + m3


@numba.njit(cache=True, nogil=True)
def capsule_clearance_one(
    ax, ay, az, bx, by, bz, r, kind, w2o, params, centre, bound, tri_start, tri_count, triangles, tri_sphere, pseudo, cap
):  # fmt: skip
    """``(clearance, t)`` of one capsule to the obstacles: ``min(clearance, cap)`` (bounding-sphere
    culling) and the axis parameter of its witness point (0 when nothing is nearer than ``cap``)."""
    best = cap
    bt = 0.0
    dx, dy, dz = bx - ax, by - ay, bz - az
    dd = dx * dx + dy * dy + dz * dz
    for j in range(kind.shape[0]):
        cx, cy, cz = centre[j, 0] - ax, centre[j, 1] - ay, centre[j, 2] - az
        t = 0.0
        if dd > 0.0:
            t = min(1.0, max(0.0, (cx * dx + cy * dy + cz * dz) / dd))
        vx, vy, vz = cx - t * dx, cy - t * dy, cz - t * dz
        if math.sqrt(vx * vx + vy * vy + vz * vz) - bound[j] - r >= best:
            continue
        sd, t_w, _, _, _ = seg_obstacle(
            ax, ay, az, bx, by, bz, j, kind, w2o, params, tri_start, tri_count, triangles, tri_sphere, pseudo, best + r
        )  # fmt: skip
        sd -= r
        if sd < best:
            best = sd
            bt = t_w
    return best, bt


@numba.njit(cache=True, nogil=True, inline="always")
def _lower_bound(ax, ay, az, bx, by, bz, j, kind, w2o, params, centre, bound):
    """A lower bound on the distance of segment a-b to obstacle ``j``: its bounding sphere, and for
    a cylinder its axis segment less the radius (the cylinder lies in that capsule)."""
    dx, dy, dz = bx - ax, by - ay, bz - az
    dd = dx * dx + dy * dy + dz * dz
    cx, cy, cz = centre[j, 0] - ax, centre[j, 1] - ay, centre[j, 2] - az
    t = 0.0
    if dd > 0.0:
        t = min(1.0, max(0.0, (cx * dx + cy * dy + cz * dz) / dd))
    vx, vy, vz = cx - t * dx, cy - t * dy, cz - t * dz
    lb = math.sqrt(vx * vx + vy * vy + vz * vz) - bound[j]
    if kind[j] == CYLINDER:
        M = w2o
        oax = M[j, 0, 0] * ax + M[j, 0, 1] * ay + M[j, 0, 2] * az + M[j, 0, 3]
        oay = M[j, 1, 0] * ax + M[j, 1, 1] * ay + M[j, 1, 2] * az + M[j, 1, 3]
        oaz = M[j, 2, 0] * ax + M[j, 2, 1] * ay + M[j, 2, 2] * az + M[j, 2, 3]
        obx = M[j, 0, 0] * bx + M[j, 0, 1] * by + M[j, 0, 2] * bz + M[j, 0, 3]
        oby = M[j, 1, 0] * bx + M[j, 1, 1] * by + M[j, 1, 2] * bz + M[j, 1, 3]
        obz = M[j, 2, 0] * bx + M[j, 2, 1] * by + M[j, 2, 2] * bz + M[j, 2, 3]
        h = params[j, 1]
        s, u = segment_segment_params(oax, oay, oaz, obx, oby, obz, 0.0, 0.0, -h, 0.0, 0.0, h)
        px = oax + s * (obx - oax)
        py = oay + s * (oby - oay)
        pz = oaz + s * (obz - oaz) - (-h + 2.0 * h * u)
        lc = math.sqrt(px * px + py * py + pz * pz) - params[j, 0]
        if lc > lb:
            lb = lc
    return lb


@numba.njit(cache=True, nogil=True)
def clearance_subset(
    ax, ay, az, bx, by, bz, r, idx, n_idx, kind, w2o, params, centre, bound, tri_start, tri_count, triangles,
    tri_sphere, pseudo, cap, lbs,
):  # fmt: skip
    """:func:`capsule_clearance_one` over the obstacles ``idx[:n_idx]`` only (the per-plan broad
    phase), with the cylinders' axis bound as well as the bounding spheres; the obstacle of the
    smallest bound is queried first, so that the cap falls at once. ``lbs`` (>= n_idx,) scratch."""
    best = cap
    bt = 0.0
    k0 = -1
    lo = cap
    for k in range(n_idx):
        lb = _lower_bound(ax, ay, az, bx, by, bz, idx[k], kind, w2o, params, centre, bound) - r
        lbs[k] = lb
        if lb < lo:
            lo = lb
            k0 = k
    if k0 < 0:
        return best, bt
    k = k0
    for _ in range(n_idx + 1):
        if lbs[k] < best:
            j = idx[k]
            sd, t_w, _, _, _ = seg_obstacle(
                ax, ay, az, bx, by, bz, j, kind, w2o, params, tri_start, tri_count, triangles, tri_sphere, pseudo,
                best + r,
            )  # fmt: skip
            sd -= r
            if sd < best:
                best = sd
                bt = t_w
        k = 0 if k == k0 else k + 1
        if k == k0:
            k += 1
        if k >= n_idx:
            break
    return best, bt


@numba.njit(cache=True, nogil=True)
def posture_clearances(
    Q, origins, axes, S, frame, c0, c1, R,
    kind, w2o, params, centre, bound, tri_start, tri_count, triangles, tri_sphere, pseudo, cap, P0, P1, out,
):  # fmt: skip
    """The arm capsules ``P0``, ``P1`` (k, 3, 3) at the postures ``Q`` (k, 7) and their clearance
    ``out`` (k, 3) to the obstacles, capped at ``cap``."""
    T = np.empty((8, 4, 4))
    for k in range(Q.shape[0]):
        arm_fk_kernel(origins, axes, Q[k], T)
        _capsules(T, S, frame, c0, c1, P0[k], P1[k])
        for i in range(3):
            d, _ = capsule_clearance_one(
                P0[k, i, 0], P0[k, i, 1], P0[k, i, 2], P1[k, i, 0], P1[k, i, 1], P1[k, i, 2], R[i],
                kind, w2o, params, centre, bound, tri_start, tri_count, triangles, tri_sphere, pseudo, cap,
            )  # fmt: skip
            out[k, i] = d


@numba.njit(cache=True, nogil=True)
def posture_slack(
    q, origins, axes, S, frame, c0, c1, R,
    kind, w2o, params, centre, bound, tri_start, tri_count, triangles, tri_sphere, pseudo,
    c, half, slope, base_a, base_g, PA0, PA1, PG0, PG1, cap, out,
):  # fmt: skip
    """``out`` (3,): per arm capsule at posture ``q``, clearance minus the continuous requirement
    ``max(0, min(c, base_a - half + slope d_a, base_g - half + slope d_g))`` (the rule every point of an
    eyehand path keeps, docs/planning.md#the-requirement; the benchmark's OMPL validity checker)."""
    T = np.empty((8, 4, 4))
    P0 = np.empty((3, 3))
    P1 = np.empty((3, 3))
    arm_fk_kernel(origins, axes, q, T)
    _capsules(T, S, frame, c0, c1, P0, P1)
    for i in range(3):
        d, tw = capsule_clearance_one(
            P0[i, 0], P0[i, 1], P0[i, 2], P1[i, 0], P1[i, 1], P1[i, 2], R[i],
            kind, w2o, params, centre, bound, tri_start, tri_count, triangles, tri_sphere, pseudo, cap,
        )  # fmt: skip
        da = 0.0
        dg = 0.0
        for r in range(3):
            p = P0[i, r] + tw * (P1[i, r] - P0[i, r])
            ea = p - (PA0[i, r] + tw * (PA1[i, r] - PA0[i, r]))
            eg = p - (PG0[i, r] + tw * (PG1[i, r] - PG0[i, r]))
            da += ea * ea
            dg += eg * eg
        req = min(c, base_a[i] - half + slope * math.sqrt(da), base_g[i] - half + slope * math.sqrt(dg))
        out[i] = d - max(0.0, req)


@numba.njit(cache=True, nogil=True)
def motion_bounds(b, via, Lc, accel_bump, out):
    """``out`` (3, GRID + 1): per arm capsule, a bound on how far any point of its axis has moved
    from the start by each grid time ``tau = g / GRID`` along the quintic ``b`` plus ``via * bump``.

    ``Lc`` (3, 7) are the capsules' lever arms (0 for a joint that does not move the capsule): a
    point moves at most ``sum_j Lc[i, j] |dq_j/dtau| dtau``. ``|dq_j/dtau|`` is bounded on each grid
    cell by the mean of its end values plus half a cell times a bound on ``|d^2 q_j / dtau^2|``.
    """
    grid = out.shape[1] - 1
    h = 1.0 / grid
    m2 = np.empty(7)
    for j in range(7):
        m2[j] = 2.0 * abs(b[2, j]) + 6.0 * abs(b[3, j]) + 12.0 * abs(b[4, j]) + 20.0 * abs(b[5, j])
        m2[j] += abs(via[j]) * accel_bump
    prev = np.empty(7)
    cur = np.empty(7)
    for g in range(grid + 1):
        t = g * h
        _, db = bump_and_slope(t)
        for j in range(7):
            v = b[1, j] + t * (2.0 * b[2, j] + t * (3.0 * b[3, j] + t * (4.0 * b[4, j] + t * 5.0 * b[5, j])))
            cur[j] = abs(v + via[j] * db)
        for i in range(3):
            if g == 0:
                out[i, 0] = 0.0
                continue
            d = 0.0
            for j in range(7):
                d += Lc[i, j] * (0.5 * (prev[j] + cur[j]) + 0.5 * m2[j] * h)
            out[i, g] = out[i, g - 1] + d * h
        for j in range(7):
            prev[j] = cur[j]


@numba.njit(cache=True, nogil=True)
def evaluate_path(
    b, via, Lc, accel_bump, origins, axes, S, frame, c0, c1, R,
    kind, w2o, params, centre, bound, tri_start, tri_count, triangles, tri_sphere, pseudo,
    c_s, step, slope, clr_a, clr_g, base_a, base_g, PA0, PA1, PG0, PG1, cap, D, q_worst, early,
):  # fmt: skip
    """Check one candidate path: the direct quintic ``b`` (6, 7) (coefficients in tau) plus ``via``
    (7,) times ``bump``.

    ``origins``, ``axes`` the chain, ``S`` shoulder2world, ``frame``/``c0``/``c1``/``R`` the arm
    capsules in chain frames, ``Lc`` (3, 7) their lever arms, ``D`` (3, GRID + 1) scratch for their
    motion bounds (:func:`motion_bounds`). The sample-level requirement of capsule ``i`` is
    ``min(c_s, base_a[i] + slope * d_a, base_g[i] + slope * d_g)``, ``d_a`` (``d_g``) the
    displacement of its witness point (the axis point nearest the obstacles) from where that
    material point is on the start (goal) capsule ``PA0/PA1`` (``PG0/PG1``); ``clr_a``, ``clr_g``
    (3,) are the end postures' own clearances. Each capsule is walked along its own motion bound
    ``s``: a check at ``s`` with clearance ``d`` and requirement ``r`` covers ``|s' - s| <= d - r +
    step / 2`` (divided by ``1 + slope`` where the requirement still ramps), so the continuous path
    keeps the requirement less half a step; the next check is placed where the covers meet.
    Clearances are computed up to ``cap``.

    Returns ``(worst_slack, worst_tau, worst_capsule, min_clearance, n_evaluated)``: the smallest
    clearance minus requirement over the checks (>= 0: the candidate is clear), where it is, the
    smallest clearance seen (capped) and how many capsule clearances were computed. ``q_worst``
    (7,) receives the posture of the worst check.
    """
    grid = D.shape[1] - 1
    motion_bounds(b, via, Lc, accel_bump, D)
    n_obs = kind.shape[0]
    # broad phase per capsule and time window: the obstacles it may come within cap of there
    T = np.empty((8, 4, 4))
    P0 = np.empty((3, 3))
    P1 = np.empty((3, 3))
    q = np.empty(7)
    idx = np.empty((3, WINDOWS, max(n_obs, 1)), np.int64)
    n_idx = np.zeros((3, WINDOWS), np.int64)
    for w in range(WINDOWS):
        g0 = (w * grid) // WINDOWS
        g1 = ((w + 1) * grid) // WINDOWS
        t = g0 / grid
        bb = bump_value(t)
        for j in range(7):
            q[j] = ((((b[5, j] * t + b[4, j]) * t + b[3, j]) * t + b[2, j]) * t + b[1, j]) * t + b[0, j] + via[j] * bb
        arm_fk_kernel(origins, axes, q, T)
        _capsules(T, S, frame, c0, c1, P0, P1)
        for i in range(3):
            reach = D[i, g1] - D[i, g0] + R[i] + cap
            for j in range(n_obs):
                lb = _lower_bound(P0[i, 0], P0[i, 1], P0[i, 2], P1[i, 0], P1[i, 1], P1[i, 2], j, kind, w2o, params,
                                  centre, bound)  # fmt: skip
                if lb < reach:
                    idx[i, w, n_idx[i, w]] = j
                    n_idx[i, w] += 1
    lbs = np.empty(max(n_obs, 1))
    half = 0.5 * step
    worst = np.inf
    wt = 0.5
    wi = -1
    mc = cap
    n_eval = 0
    for ii in range(3):
        i = 2 - ii  # the hand first: it comes nearest most often
        if early and worst < 0.0:
            break  # a failed candidate: its first violated stretch is enough to push on
        total = D[i, grid]
        if total <= 0.0:
            continue
        ra = (clr_a[i] - base_a[i] + half) / (1.0 + slope)
        rg = (clr_g[i] - base_g[i] + half) / (1.0 + slope)
        s = ra + half / (1.0 + slope)
        g = 0
        while s < total - rg:
            while g < grid - 1 and D[i, g + 1] < s:
                g += 1
            cell = D[i, g + 1] - D[i, g]
            f = 0.0 if cell <= 0.0 else min(1.0, max(0.0, (s - D[i, g]) / cell))
            t = (g + f) / grid
            wn = min(WINDOWS - 1, (g * WINDOWS) // grid)
            bb = bump_value(t)
            for j in range(7):
                q[j] = ((((b[5, j] * t + b[4, j]) * t + b[3, j]) * t + b[2, j]) * t + b[1, j]) * t + b[0, j]
                q[j] += via[j] * bb
            arm_fk_kernel(origins, axes, q, T)
            _capsules(T, S, frame, c0, c1, P0, P1)
            d, tw = clearance_subset(
                P0[i, 0], P0[i, 1], P0[i, 2], P1[i, 0], P1[i, 1], P1[i, 2], R[i], idx[i, wn], n_idx[i, wn],
                kind, w2o, params, centre, bound, tri_start, tri_count, triangles, tri_sphere, pseudo, cap, lbs,
            )  # fmt: skip
            n_eval += 1
            req = c_s
            if d < c_s:  # the witness point's displacement from its place at the start and at the goal
                da = 0.0
                dg = 0.0
                for r in range(3):
                    p = P0[i, r] + tw * (P1[i, r] - P0[i, r])
                    ea = p - (PA0[i, r] + tw * (PA1[i, r] - PA0[i, r]))
                    eg = p - (PG0[i, r] + tw * (PG1[i, r] - PG0[i, r]))
                    da += ea * ea
                    dg += eg * eg
                req = min(c_s, base_a[i] + slope * math.sqrt(da), base_g[i] + slope * math.sqrt(dg))
            if d < mc:
                mc = d
            sl = d - req
            if sl < worst:
                worst = sl
                wt = t
                wi = i
                for j in range(7):
                    q_worst[j] = q[j]
            if sl < 0.0:
                s += step - sl if early else step  # (a failed candidate only needs its depth roughly)
            elif early and worst < 0.0:
                break  # past the violated stretch
            elif req < c_s:
                s += (sl + step) / (1.0 + slope)
            else:
                s += sl + step
    return worst, wt, wi, mc, n_eval


@numba.njit(cache=True, nogil=True)
def point_jacobian(origins, axes, S, q, frame_index, p, out):
    """``out`` (3, 7): d p / d q of the world point ``p`` carried by chain frame ``frame_index``
    (joints ``0 .. frame_index - 1`` move it): ``a_j x (p - o_j)``, world axis ``a_j`` through ``o_j``."""
    T = np.empty((8, 4, 4))
    arm_fk_kernel(origins, axes, q, T)
    for j in range(7):
        for r in range(3):
            out[r, j] = 0.0
        if j >= frame_index:
            continue
        F = T[j + 1]
        # joint j's axis in the shoulder frame (the rotation about it leaves it unchanged), then world
        ax = F[0, 0] * axes[j, 0] + F[0, 1] * axes[j, 1] + F[0, 2] * axes[j, 2]
        ay = F[1, 0] * axes[j, 0] + F[1, 1] * axes[j, 1] + F[1, 2] * axes[j, 2]
        az = F[2, 0] * axes[j, 0] + F[2, 1] * axes[j, 1] + F[2, 2] * axes[j, 2]
        wx = S[0, 0] * ax + S[0, 1] * ay + S[0, 2] * az
        wy = S[1, 0] * ax + S[1, 1] * ay + S[1, 2] * az
        wz = S[2, 0] * ax + S[2, 1] * ay + S[2, 2] * az
        ox = S[0, 0] * F[0, 3] + S[0, 1] * F[1, 3] + S[0, 2] * F[2, 3] + S[0, 3]
        oy = S[1, 0] * F[0, 3] + S[1, 1] * F[1, 3] + S[1, 2] * F[2, 3] + S[1, 3]
        oz = S[2, 0] * F[0, 3] + S[2, 1] * F[1, 3] + S[2, 2] * F[2, 3] + S[2, 3]
        rx, ry, rz = p[0] - ox, p[1] - oy, p[2] - oz
        out[0, j] = wy * rz - wz * ry
        out[1, j] = wz * rx - wx * rz
        out[2, j] = wx * ry - wy * rx


@numba.njit(cache=True, nogil=True)
def least_norm_step(A, c, n, via, max_step, out):
    """The smallest bounce ``v`` with ``A[k] . v >= c[k]`` for the rows ``k < n`` (an active set on
    the violated rows, least norm ``A_a^T (A_a A_a^T)^-1 c_a``), moved at most ``max_step`` from
    ``via``, into ``out``; returns False when it does not move."""
    active = np.zeros(n, np.bool_)
    for j in range(7):
        out[j] = via[j]
    for _ in range(n):
        grew = False
        for k in range(n):
            if not active[k]:
                a = 0.0
                for j in range(7):
                    a += A[k, j] * out[j]
                if a < c[k] - 1e-9:
                    active[k] = True
                    grew = True
        if not grew:
            break
        m = 0
        for k in range(n):
            if active[k]:
                m += 1
        Aa = np.empty((m, 7))
        ca = np.empty(m)
        r = 0
        for k in range(n):
            if active[k]:
                Aa[r] = A[k]
                ca[r] = c[k]
                r += 1
        M = Aa @ Aa.T + 1e-9 * np.eye(m)
        lam = np.linalg.solve(M, ca)
        for j in range(7):
            v = 0.0
            for r in range(m):
                v += Aa[r, j] * lam[r]
            out[j] = v
    d2 = 0.0
    for j in range(7):
        d2 += (out[j] - via[j]) ** 2
    dn = math.sqrt(d2)
    if dn < 1e-9:
        return False
    if dn > max_step:
        f = max_step / dn
        for j in range(7):
            out[j] = via[j] + (out[j] - via[j]) * f
    return True


def capsule_levers(origins, frame, c0, c1) -> np.ndarray:
    """(3, 7) lever arms, m: for arm capsule ``i`` and joint ``j`` a bound on the distance from the
    joint to any point of the capsule's axis, valid in every posture (0 for the joints beyond the
    capsule's frame, which do not move it).

    Joint ``k`` sits at the origin of chain frame ``k + 1``; the next joint is ``origins[k + 1]``
    from it in that frame, a fixed distance, so the triangle inequality along the chain bounds the
    distance from joint ``j`` to a point fixed in frame ``f``.
    """
    L = np.zeros((3, 7))
    link = np.linalg.norm(np.asarray(origins, dtype=np.float64), axis=1)
    for i in range(3):
        f = int(frame[i])
        far = max(float(np.linalg.norm(c0[i])), float(np.linalg.norm(c1[i])))
        for j in range(min(f, 7)):
            L[i, j] = float(np.sum(link[j + 1 : f])) + far
    return L


@numba.njit(cache=True, nogil=True)
def push_directions(
    q, origins, axes, S, frame, c0, c1, R,
    kind, w2o, params, centre, bound, tri_start, tri_count, triangles, tri_sphere, pseudo,
    threshold, worst_capsule, push, lift, slope, base_a, base_g, PA0, PA1, PG0, PG1,
):  # fmt: skip
    """Joint-space directions at posture ``q`` (7,) that raise the clearance, into ``push``, ``lift``.

    ``push = sum_i w_i J_i^T n_i`` over the capsules nearer than ``threshold`` (``w_i`` their deficit,
    the ``worst_capsule`` at least 1e-3): ``n_i`` the unit normal from the nearest obstacle, ``J_i``
    the Jacobian of the capsule's witness point on its surface. ``lift = J^T z`` of the hand's end.
    Where the worst capsule's requirement still ramps (``base + slope d``, d its witness point's
    displacement from the start or goal placement, docs/planning.md#the-requirement) its row is
    ``J^T (n - slope e)``, ``e`` the unit displacement: moving that point further from its end
    placement raises the requirement too. Returns the unweighted squared norm of the worst
    capsule's row (the linear gain of a push along it).
    """
    T = np.empty((8, 4, 4))
    P0 = np.empty((3, 3))
    P1 = np.empty((3, 3))
    J = np.empty((3, 7))
    p = np.empty(3)
    arm_fk_kernel(origins, axes, q, T)
    _capsules(T, S, frame, c0, c1, P0, P1)
    for j in range(7):
        push[j] = 0.0
    gain = 0.0
    for i in range(3):
        ax, ay, az = P0[i, 0], P0[i, 1], P0[i, 2]
        bx, by, bz = P1[i, 0], P1[i, 1], P1[i, 2]
        r = R[i]
        best = threshold + 0.05
        bt, nx, ny, nz = 0.0, 0.0, 0.0, 0.0
        found = False
        for j in range(kind.shape[0]):
            sd, t, mx, my, mz = seg_obstacle(
                ax, ay, az, bx, by, bz, j, kind, w2o, params, tri_start, tri_count, triangles, tri_sphere, pseudo,
                best + r,
            )  # fmt: skip
            sd -= r
            if sd < best:
                best, bt, nx, ny, nz = sd, t, mx, my, mz
                found = True
        if not found:
            continue
        w = threshold - best
        if i == worst_capsule:
            w = max(w, 1e-3)
        if w <= 0.0:
            continue
        p[0] = ax + bt * (bx - ax) - r * nx
        p[1] = ay + bt * (by - ay) - r * ny
        p[2] = az + bt * (bz - az) - r * nz
        point_jacobian(origins, axes, S, q, frame[i], p, J)
        ex, ey, ez = 0.0, 0.0, 0.0
        if i == worst_capsule:  # the ramped requirement's own gradient
            wx, wy, wz = ax + bt * (bx - ax), ay + bt * (by - ay), az + bt * (bz - az)
            eax = wx - (PA0[i, 0] + bt * (PA1[i, 0] - PA0[i, 0]))
            eay = wy - (PA0[i, 1] + bt * (PA1[i, 1] - PA0[i, 1]))
            eaz = wz - (PA0[i, 2] + bt * (PA1[i, 2] - PA0[i, 2]))
            egx = wx - (PG0[i, 0] + bt * (PG1[i, 0] - PG0[i, 0]))
            egy = wy - (PG0[i, 1] + bt * (PG1[i, 1] - PG0[i, 1]))
            egz = wz - (PG0[i, 2] + bt * (PG1[i, 2] - PG0[i, 2]))
            da = math.sqrt(eax * eax + eay * eay + eaz * eaz)
            dg = math.sqrt(egx * egx + egy * egy + egz * egz)
            ra = base_a[i] + slope * da
            rg = base_g[i] + slope * dg
            if ra <= rg and ra < threshold and da > 1e-9:
                ex, ey, ez = slope * eax / da, slope * eay / da, slope * eaz / da
            elif rg < ra and rg < threshold and dg > 1e-9:
                ex, ey, ez = slope * egx / dg, slope * egy / dg, slope * egz / dg
        g2 = 0.0
        for j in range(7):
            g = J[0, j] * (nx - ex) + J[1, j] * (ny - ey) + J[2, j] * (nz - ez)
            push[j] += w * g
            g2 += g * g
        if i == worst_capsule:
            gain = g2
    point_jacobian(origins, axes, S, q, frame[2], P1[2], J)
    for j in range(7):
        lift[j] = J[2, j]
    return gain


__all__ = [
    "bump_value",
    "capsule_clearance_one",
    "capsule_levers",
    "clearance_subset",
    "posture_clearances",
    "posture_slack",
    "evaluate_path",
    "least_norm_step",
    "motion_bounds",
    "point_jacobian",
    "push_directions",
]
