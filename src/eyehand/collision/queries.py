"""Capsule queries against packed :class:`Obstacles`: clearance, all pairs, contacts, paths.

Signed distance everywhere: the separation of the two surfaces when apart (m), minus the
penetration depth when they overlap (docs/collision.md has the accuracy per shape).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..validate import check_finite_array, show_value
from . import kernels as K
from .arm import arm_capsules
from .obstacles import Obstacles


@dataclass(frozen=True)
class Contacts:
    """Per capsule, its nearest obstacle.

    Attributes
    ----------
    index : (n,) int64 obstacle index into the ``Obstacles`` (-1: none below the cutoff)
    obstacle_id : (n,) int64 the obstacle's scene id (-1 when none)
    distance : (n,) float64 signed distance, m (the cutoff when none)
    point_on_capsule, point_on_obstacle : (n, 3) world, m (NaN-free: the capsule axis start when none)
    normal : (n, 3) unit normal from the obstacle to the capsule (zeros when none): moving the
        capsule by ``-distance * normal`` makes a penetrating pair touch
    """

    index: np.ndarray
    obstacle_id: np.ndarray
    distance: np.ndarray
    point_on_capsule: np.ndarray
    point_on_obstacle: np.ndarray
    normal: np.ndarray


def check_obstacles(obstacles) -> Obstacles:
    if not isinstance(obstacles, Obstacles):
        raise TypeError(f"obstacles must be an eyehand.collision.Obstacles, got {type(obstacles).__name__}")
    return obstacles


def check_cutoff(cutoff) -> float:
    try:
        c = float(cutoff)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"cutoff must be a number (inf for none), got {show_value(cutoff)}") from exc
    if math.isnan(c) or c == -math.inf:
        raise ValueError(f"cutoff must be a finite number or inf, got {show_value(cutoff)}")
    return c


def _points(name: str, value) -> np.ndarray:
    """A float64 array, finite (a fast path for float64 arrays: the planner's inner loop)."""
    if isinstance(value, np.ndarray) and value.dtype == np.float64:
        if value.size == 0 or K.all_finite(value if value.flags.c_contiguous else np.ascontiguousarray(value)):
            return value
    return check_finite_array(name, value)


def _check_radius(radius, n: int, name: str = "radius") -> np.ndarray:
    R = _points(name, radius)
    if R.ndim == 0:
        R = np.full(n, float(R))
    elif R.shape != (n,):
        raise ValueError(f"{name} must be a scalar or have shape ({n},), got shape {R.shape}")
    if R.min(initial=0.0) < 0.0:
        raise ValueError(f"{name} must be non-negative, got {show_value(R[R < 0.0][:5].tolist())}")
    return np.ascontiguousarray(R)


def check_capsules(p0, p1, radius) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``p0``, ``p1`` as (n, 3) (a single (3,) point is one capsule) and ``radius`` as (n,)."""
    A = _points("p0", p0)
    B = _points("p1", p1)
    if A.ndim == 1 and A.shape == (3,):
        A = A[None, :]
    if B.ndim == 1 and B.shape == (3,):
        B = B[None, :]
    if A.ndim != 2 or A.shape[1] != 3:
        raise ValueError(f"p0 must have shape (n, 3) or (3,), got shape {np.shape(p0)}")
    if B.shape != A.shape:
        raise ValueError(f"p1 must have the shape of p0 {A.shape}, got shape {np.shape(p1)}")
    return np.ascontiguousarray(A), np.ascontiguousarray(B), _check_radius(radius, len(A))


def _args(obs: Obstacles) -> tuple:
    return (
        obs.kind,
        obs.world2object,
        obs.params,
        obs.centre,
        obs.bound,
        obs.tri_start,
        obs.tri_count,
        obs.triangles,
        obs.tri_sphere,
        obs.pseudo,
    )


def capsule_clearance(p0, p1, radius, obstacles: Obstacles, *, cutoff=np.inf) -> np.ndarray:
    """Signed distance of each capsule's surface to the nearest obstacle surface.

    Parameters
    ----------
    p0, p1 : (n, 3) or (3,) array_like
        Capsule axis end points, world, m.
    radius : float or (n,) array_like
        Capsule radii, m (>= 0; 0 is a segment).
    obstacles : Obstacles
    cutoff : float
        Obstacles whose bounding sphere lies farther than this are skipped; the result is
        ``min(clearance, cutoff)`` (``cutoff`` when nothing is nearer). Default inf.

    Returns
    -------
    (n,) float64: negative values are penetration depths.
    """
    A, B, R = check_capsules(p0, p1, radius)
    obs = check_obstacles(obstacles)
    c = check_cutoff(cutoff)
    out = np.empty(len(A))
    kind, w2o, params, centre, bound, ts, tc, tris, tsph, pn = _args(obs)
    K.clearance_kernel(A, B, R, kind, w2o, params, centre, bound, ts, tc, tris, tsph, pn, c, out)
    return out


def arm_clearance(model, side, shoulder2world, q7, obstacles: Obstacles) -> np.ndarray:
    """(3,) signed clearance of one arm's capsules (upper arm, forearm, hand) at posture ``q7``:
    :func:`eyehand.collision.arm_capsules` and :func:`capsule_clearance` in one call, without
    re-checking the capsules ``arm_capsules`` made (the contact guard's test, every tick of every
    moving arm)."""
    P0, P1, R = arm_capsules(model, side, shoulder2world, check_finite_array("q7", q7, (7,)))
    obs = check_obstacles(obstacles)
    out = np.empty(3)
    kind, w2o, params, centre, bound, ts, tc, tris, tsph, pn = _args(obs)
    K.clearance_kernel(P0, P1, R, kind, w2o, params, centre, bound, ts, tc, tris, tsph, pn, np.inf, out)
    return out


def capsule_distances(p0, p1, radius, obstacles: Obstacles) -> np.ndarray:
    """(n, m) signed distance of every capsule to every obstacle, m (no culling)."""
    A, B, R = check_capsules(p0, p1, radius)
    obs = check_obstacles(obstacles)
    out = np.empty((len(A), len(obs)))
    kind, w2o, params, _, _, ts, tc, tris, tsph, pn = _args(obs)
    K.all_pairs_kernel(A, B, R, kind, w2o, params, ts, tc, tris, tsph, pn, out)
    return out


def closest_contacts(p0, p1, radius, obstacles: Obstacles, *, cutoff=np.inf) -> Contacts:
    """Per capsule, the nearest obstacle (below ``cutoff``) with the witness points and normal."""
    A, B, R = check_capsules(p0, p1, radius)
    obs = check_obstacles(obstacles)
    c = check_cutoff(cutoff)
    n = len(A)
    sd = np.empty(n)
    j = np.empty(n, dtype=np.int64)
    t = np.empty(n)
    nrm = np.empty((n, 3))
    kind, w2o, params, centre, bound, ts, tc, tris, tsph, pn = _args(obs)
    K.nearest_kernel(A, B, R, kind, w2o, params, centre, bound, ts, tc, tris, tsph, pn, c, sd, j, t, nrm)
    S = A + t[:, None] * (B - A)  # witness on the axis
    p_cap = S - R[:, None] * nrm
    p_obs = S - (sd + R)[:, None] * nrm
    none = j < 0
    p_cap[none] = A[none]
    p_obs[none] = A[none]
    ids = np.where(none, -1, obs.ids[np.where(none, 0, j)] if len(obs) else -1)
    return Contacts(j, ids.astype(np.int64), sd, p_cap, p_obs, nrm)


def _check_path(P0, P1, R) -> tuple[np.ndarray, np.ndarray, np.ndarray, tuple[int, int]]:
    A = _points("P0", P0)
    B = _points("P1", P1)
    if A.ndim == 2 and A.shape[1] == 3:
        A = A[None]
    if B.ndim == 2 and B.shape[1] == 3:
        B = B[None]
    if A.ndim != 3 or A.shape[2] != 3:
        raise ValueError(f"P0 must have shape (k, n, 3), got shape {np.shape(P0)}")
    if B.shape != A.shape:
        raise ValueError(f"P1 must have the shape of P0 {A.shape}, got shape {np.shape(P1)}")
    k, n = A.shape[0], A.shape[1]
    Rn = _check_radius(R, n, "R")  # the kernels cycle through the n radii
    return np.ascontiguousarray(A.reshape(k * n, 3)), np.ascontiguousarray(B.reshape(k * n, 3)), Rn, (k, n)


def path_clearance(P0, P1, R, obstacles: Obstacles, *, cutoff=np.inf) -> np.ndarray:
    """Signed clearance of a batch of postures: ``P0``, ``P1`` (k, n, 3), ``R`` (n,) or a scalar
    -> (k, n) (each as :func:`capsule_clearance`)."""
    A, B, Rk, shape = _check_path(P0, P1, R)
    obs = check_obstacles(obstacles)
    c = check_cutoff(cutoff)
    out = np.empty(len(A))
    kind, w2o, params, centre, bound, ts, tc, tris, tsph, pn = _args(obs)
    K.clearance_kernel(A, B, Rk, kind, w2o, params, centre, bound, ts, tc, tris, tsph, pn, c, out)
    return out.reshape(shape)


def path_first_collision(P0, P1, R, obstacles: Obstacles, *, margin=0.0) -> int:
    """Index of the first posture (along axis 0 of ``P0``) with a capsule closer than ``margin``
    to an obstacle, -1 when the whole path is clear (stops at the first hit: the cheap test)."""
    A, B, Rk, (k, n) = _check_path(P0, P1, R)
    obs = check_obstacles(obstacles)
    mg = check_finite_array("margin", margin, ())
    kind, w2o, params, centre, bound, ts, tc, tris, tsph, pn = _args(obs)
    i = K.first_below_kernel(A, B, Rk, kind, w2o, params, centre, bound, ts, tc, tris, tsph, pn, float(mg))
    return -1 if i < 0 else int(i) // n
