"""Grasp points: where on an object the hand goes (true geometry, and as the agent perceives it).

A reach ends at a grasp point on the object's surface, not at its centre: for an upright glass
(cylinder) its side at mid-height, on the side facing the reaching shoulder. The *true* point is
used only to score a reach; the agent plans from its *perceived* point:

- from an inspection image (a narrow, high-acuity view toward the object): the visible surface
  pixels of the object are back-projected with the depth buffer; the band at mid-height of their
  vertical extent is kept, and its point nearest the shoulder (horizontally) is the grasp point;
- from memory: the remembered position (box centre of an earlier look) moved horizontally toward
  the shoulder by the object's known half-width. It inherits the memory estimate's error.

For a mesh (any closed shape a user brings: convex, a torus, an L, a cup) the true point is the
same rule as the perceived one, on the exact geometry: the mesh is cut by the horizontal plane at
mid-height of its world-space extent (``trimesh.intersections.mesh_plane``) and the point of the
cut nearest the shoulder (horizontally) is kept. That point faces the shoulder and is never in a
hole: for a torus or a cup it lies on the outer wall. If the mid-height plane misses the mesh (parts
stacked with a gap between them), the nearest height that cuts it is used. The built-in primitives
keep their closed forms.
"""

from __future__ import annotations

import numpy as np

from ..validate import TINY


def _horizontal_unit(v) -> np.ndarray:
    h = np.array([v[0], v[1], 0.0])
    n = np.linalg.norm(h)
    return h / n if n > TINY else np.array([0.0, -1.0, 0.0])


def object_half_width(obj) -> float:
    """Horizontal half-width the agent knows an object by (its kind and how it stands, not its
    position): a mesh's mean half-extent along world x and y at its current orientation."""
    p = obj.params
    if obj.shape in ("cylinder", "sphere"):
        return float(p["radius"])
    if obj.shape == "box":
        return 0.5 * float(min(p["extents"][0], p["extents"][1]))
    if obj.shape == "capsule":
        return float(p["radius"])
    V = obj.mesh.vertices @ obj.object2world[:3, :3].T  # a tilted mesh: its horizontal extent
    return 0.25 * float(np.ptp(V[:, 0]) + np.ptp(V[:, 1]))


def _mesh_grasp_point(obj, object2world: np.ndarray, p_shoulder_in_world) -> np.ndarray:
    """Nearest point (horizontally) to the shoulder of the mesh's mid-height horizontal cut."""
    import trimesh

    R, c = object2world[:3, :3], object2world[:3, 3]
    V = obj.mesh.vertices @ R.T + c
    m = trimesh.Trimesh(V, obj.mesh.faces, process=False)
    z0, z1 = float(V[:, 2].min()), float(V[:, 2].max())
    zmid, h = 0.5 * (z0 + z1), z1 - z0
    q = np.asarray(p_shoulder_in_world, dtype=float)[:2]
    # mid-height first; then outward in 1/64 steps of the height (only a mesh with a gap needs it)
    for k in range(64):
        for z in (zmid,) if k == 0 else (zmid + k * h / 128.0, zmid - k * h / 128.0):
            S = trimesh.intersections.mesh_plane(m, (0.0, 0.0, 1.0), (0.0, 0.0, z))
            if len(S):
                a, b = S[:, 0, :2], S[:, 1, :2]
                ab = b - a
                L2 = np.einsum("ij,ij->i", ab, ab)
                t = np.clip(np.einsum("ij,ij->i", q - a, ab) / np.where(L2 > 0.0, L2, 1.0), 0.0, 1.0)
                P = a + t[:, None] * ab
                i = int(np.argmin(np.einsum("ij,ij->i", P - q, P - q)))
                return np.array([P[i, 0], P[i, 1], z])
    raise ValueError(f"object {obj.name!r}: no horizontal cut of its mesh between z = {z0:g} and {z1:g} m")


def true_grasp_point(obj, object2world: np.ndarray, p_shoulder_in_world) -> np.ndarray:
    """The object's grasp point in the world for a hand coming from ``p_shoulder_in_world``."""
    c = object2world[:3, 3]
    toward = _horizontal_unit(np.asarray(p_shoulder_in_world) - c)
    p = obj.params
    if obj.shape == "cylinder":
        return c + float(p["radius"]) * toward
    if obj.shape == "sphere":
        return c + float(p["radius"]) * toward
    if obj.shape == "box":
        # the ray from the centre toward the shoulder leaves the box through one of its faces
        R = object2world[:3, :3]
        d_local = R.T @ toward
        half = 0.5 * np.asarray(p["extents"], dtype=float)
        with np.errstate(divide="ignore"):
            s = np.min(np.where(np.abs(d_local) > 1e-12, half / np.abs(d_local), np.inf))
        return c + s * toward
    if obj.shape == "capsule":  # a body segment (not a reach target in the scenes; kept as it was)
        V = obj.mesh.vertices @ object2world[:3, :3].T + c
        zmid = 0.5 * (V[:, 2].min() + V[:, 2].max())
        band = V[np.abs(V[:, 2] - zmid) <= 0.25 * np.ptp(V[:, 2]) + 1e-9]  # m: roundoff slack so the band is closed
        d = np.linalg.norm((band - np.asarray(p_shoulder_in_world))[:, :2], axis=1)
        return band[int(np.argmin(d))].copy()
    return _mesh_grasp_point(obj, object2world, p_shoulder_in_world)


def perceived_grasp_point(P_surface_in_world: np.ndarray, p_shoulder_in_world) -> np.ndarray | None:
    """Grasp point from the visible surface points (n, 3) of one object, or None if too few."""
    P = np.asarray(P_surface_in_world, dtype=float)
    if P.shape[0] < 3:
        return None
    z0, z1 = P[:, 2].min(), P[:, 2].max()
    zmid = 0.5 * (z0 + z1)
    band = P[np.abs(P[:, 2] - zmid) <= max(0.004, 0.08 * (z1 - z0))]
    if band.shape[0] == 0:
        band = P
    d = np.linalg.norm((band - np.asarray(p_shoulder_in_world))[:, :2], axis=1)
    k = np.argsort(d)[: max(1, min(3, band.shape[0]))]  # a few nearest pixels: less quantisation noise
    out = band[k].mean(axis=0)
    out[2] = zmid
    return out


def cut_silhouette_grasp_point(
    P_surface_in_world: np.ndarray, p_eye_in_world, half_width: float, p_shoulder_in_world
) -> np.ndarray:
    """Grasp point from the visible surface (n >= 3, 3) of an object whose silhouette is cut by
    something nearer (usually the approaching hand): the centre of the visible surface pushed back
    horizontally along the line of sight by the half-width, moved toward the shoulder by it, at the
    visible surface's mid-height (the nearest-pixel rule of :func:`perceived_grasp_point` would
    follow the cut edge)."""
    P = np.asarray(P_surface_in_world, dtype=float)
    c = P.mean(axis=0)
    centre = c + half_width * _horizontal_unit(c - np.asarray(p_eye_in_world, dtype=float))
    g = remembered_grasp_point(centre, half_width, p_shoulder_in_world)
    g[2] = 0.5 * (P[:, 2].min() + P[:, 2].max())
    return g


def remembered_grasp_point(p_believed_in_world, half_width: float, p_shoulder_in_world) -> np.ndarray:
    """Grasp point from a remembered (box-centre) position and the object's known half-width."""
    c = np.asarray(p_believed_in_world, dtype=float)
    return c + half_width * _horizontal_unit(np.asarray(p_shoulder_in_world) - c)


def palm_aim(g_surface_in_world, p_shoulder_in_world, standoff: float) -> np.ndarray:
    """Where the palm point (on the hand's axis) goes to grasp at the surface point ``g``:
    ``standoff`` m out from the surface, horizontally toward the shoulder, so that the hand's skin,
    not its axis, meets the object (``Agent.grasp_standoff``)."""
    g = np.asarray(g_surface_in_world, dtype=float)
    return g + float(standoff) * _horizontal_unit(np.asarray(p_shoulder_in_world, dtype=float) - g)
