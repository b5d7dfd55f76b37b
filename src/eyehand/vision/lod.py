"""The middle level of detail of the builtin renderer: coarse closed meshes of the primitives.

A sphere becomes an icosahedron (20 triangles instead of 80), a cylinder a hexagonal prism (20
instead of 48), a capsule a hexagonal prism with a pointed cap at each end (24 instead of 64);
boxes (12 triangles) and loaded meshes keep their full detail. The vertices lie slightly outside
the true surface (by ``SCALE``) so that the coarse silhouette covers about the same pixels as the
true one: the face centres then lie slightly inside it. Meshes are made once per distinct shape
(a crowd's bodies share a few dozen) and kept in a bounded cache; a scene's packed geometry
(:func:`render_geometry`) is built once per geometry version and shared by all its renderers.
"""

from __future__ import annotations

import threading
import weakref

import numpy as np

SCALE = 1.08
"""Coarse vertices are placed at this many radii (between an inscribed and a circumscribed
polygon, so the silhouette's area is about that of the true one)."""
SECTIONS = 6

_PHI = (1.0 + 5.0**0.5) / 2.0
_ICO_V = np.array(
    [
        [-1, _PHI, 0],
        [1, _PHI, 0],
        [-1, -_PHI, 0],
        [1, -_PHI, 0],
        [0, -1, _PHI],
        [0, 1, _PHI],
        [0, -1, -_PHI],
        [0, 1, -_PHI],
        [_PHI, 0, -1],
        [_PHI, 0, 1],
        [-_PHI, 0, -1],
        [-_PHI, 0, 1],
    ],
    dtype=np.float64,
)
_ICO_V /= np.linalg.norm(_ICO_V, axis=1, keepdims=True)
_ICO_F = np.array(
    [
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ],
    dtype=np.int64,
)

_CACHE: dict = {}
_CACHE_MAX = 4096


def _outward(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """Wind every face of a convex mesh outward (normal away from the vertex mean)."""
    c = V.mean(axis=0)
    a, b, d = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    n = np.cross(b - a, d - a)
    flip = np.einsum("ij,ij->i", n, (a + b + d) / 3.0 - c) < 0.0
    F = F.copy()
    F[flip, 1], F[flip, 2] = F[flip, 2], F[flip, 1].copy()
    return F


def _prism(p0, p1, r, tips: bool):
    """Hexagonal rings of radius ``SCALE r`` about p0 and p1 (plus a tip beyond each end)."""
    p0 = np.asarray(p0, dtype=np.float64)
    p1 = np.asarray(p1, dtype=np.float64)
    ax = p1 - p0
    length = float(np.linalg.norm(ax))
    ax = ax / length if length > 0.0 else np.array([0.0, 0.0, 1.0])
    u = np.cross(ax, [1.0, 0.0, 0.0] if abs(ax[0]) < 0.9 else [0.0, 1.0, 0.0])
    u /= np.linalg.norm(u)
    v = np.cross(ax, u)
    ang = 2.0 * np.pi * np.arange(SECTIONS) / SECTIONS
    ring = SCALE * r * (np.cos(ang)[:, None] * u + np.sin(ang)[:, None] * v)
    k = SECTIONS
    parts = [p0 + ring, p1 + ring]
    F = []
    for i in range(k):
        j = (i + 1) % k
        F += [[i, j, k + j], [i, k + j, k + i]]
    if tips:
        parts.append(np.stack([p0 - r * ax, p1 + r * ax]))
        t0, t1 = 2 * k, 2 * k + 1
        for i in range(k):
            j = (i + 1) % k
            F += [[t0, j, i], [t1, k + i, k + j]]
    else:
        for i in range(1, k - 1):
            F += [[0, i + 1, i], [k, k + i, k + i + 1]]
    V = np.concatenate(parts)
    return V, _outward(V, np.array(F, dtype=np.int64))


def coarse_mesh(shape: str, params: dict):
    """``(vertices (n, 3) float64, faces (m, 3) int64)`` of the coarse level of a primitive in
    its object frame (closed, outward winding), or None when the shape keeps its full detail."""
    if shape == "sphere":
        key: tuple = ("sphere", float(params["radius"]))
    elif shape == "cylinder":
        key = ("cylinder", float(params["radius"]), float(params["height"]))
    elif shape == "capsule":
        key = ("capsule", tuple(params["p0"]), tuple(params["p1"]), float(params["radius"]))
    else:
        return None
    out = _CACHE.get(key)
    if out is None:
        if shape == "sphere":
            out = (SCALE * key[1] * _ICO_V, _ICO_F)
        elif shape == "cylinder":
            h = 0.5 * key[2]
            out = _prism((0.0, 0.0, -h), (0.0, 0.0, h), key[1], tips=False)
        else:
            out = _prism(key[1], key[2], key[3], tips=True)
        for a in out:
            a.setflags(write=False)
        if len(_CACHE) < _CACHE_MAX:
            _CACHE[key] = out
    return out


def pack_coarse(objects, v_base: int, f_base: int):
    """The coarse level of every object in slot order (objects of one shape share one copy).

    Returns ``(V (n, 3), F (m, 3) int32 global indices, columns (N, 4) int64)``: per slot the
    vertex start, vertex count, face start and face count of its coarse mesh (all 0 for a box
    or a loaded mesh, drawn at full detail). ``v_base`` / ``f_base``: where the coarse rows start
    in the renderer's vertex and face arrays.
    """
    cols = np.zeros((len(objects), 4), dtype=np.int64)
    Vs = []
    Fs = []
    nv = v_base
    nf = f_base
    placed: dict[int, tuple[int, int]] = {}  # one copy per coarse mesh (the shapes' cache shares them)
    for s, o in enumerate(objects):
        cm = coarse_mesh(o.shape, o.params)
        if cm is None:
            continue
        V, F = cm
        at = placed.get(id(V))
        if at is None:
            at = placed[id(V)] = (nv, nf)
            Vs.append(V)
            Fs.append(F + nv)
            nv += len(V)
            nf += len(F)
        cols[s] = (at[0], len(V), at[1], len(F))
    V = np.concatenate(Vs) if Vs else np.zeros((0, 3))
    F = np.concatenate(Fs).astype(np.int32) if Fs else np.zeros((0, 3), np.int32)
    return V, F, cols


_GEOMETRY: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
_GEOMETRY_LOCK = threading.Lock()


def render_geometry(scene) -> dict:
    """The builtin renderer's geometry of ``scene``, built once per ``geometry_version`` and
    shared read-only by every renderer of the scene (each agent's eye, lod or not).

    Keys: ``V`` (Nv, 3) float64 object-frame vertices (the distinct full-detail meshes, then the
    distinct boxes' 8 corners, then the distinct coarse meshes: slots of one shape share rows);
    ``F`` (Nf, 3) int32 global vertex indices in the same order; ``slots`` (N, 12) int64 (see
    :func:`eyehand.vision.raster.render_kernel`);
    ``spheres`` (N, 7) object-frame bounding spheres (centre, radius), then how far from the
    centre each level's vertices reach (full detail, box, coarse mesh; at least the radius: the
    box's corners and the coarse vertices may lie outside the sphere); ``max_object_vertices``: the most vertices
    of one object at any level (the size of the renderer's per-object vertex scratch);
    ``version``: the geometry version it was built at. The arrays are read-only.
    """
    version = scene.geometry_version
    hit = _GEOMETRY.get(scene)
    if hit is not None and hit["version"] == version:
        return hit
    with _GEOMETRY_LOCK:  # the world's render threads may ask at once
        hit = _GEOMETRY.get(scene)
        if hit is None or hit["version"] != version:
            hit = _build_geometry(scene, version)
            _GEOMETRY[scene] = hit
    return hit


def _reach(V: np.ndarray, center: np.ndarray, start: np.ndarray, count: np.ndarray) -> np.ndarray:
    """(N,) the farthest of each slot's vertices ``V[start : start + count]`` from its sphere
    centre (0 for a slot without vertices at that level)."""
    out = np.zeros(len(start))
    has = count > 0
    if has.any():
        c = count[has]
        owner = np.repeat(np.flatnonzero(has), c)
        rows = np.arange(int(c.sum())) + np.repeat(start[has] - (np.cumsum(c) - c), c)
        d = np.linalg.norm(V[rows] - center[owner], axis=1)
        out[has] = np.maximum.reduceat(d, np.cumsum(c) - c)  # rows are grouped by slot
    return out


def _share_full(objects, pk):
    """The full-detail meshes, one copy per distinct mesh (a crowd's thousands of body segments
    have a dozen shapes: a few kilobytes that stay in cache instead of megabytes).

    Returns ``(V, F, v_start, f_start)``: the distinct meshes' vertices and faces (global
    indices) and each slot's start rows in them; the same values, in the same order, as the
    slot's own copy, so the same image.
    """
    PV, PF = pk["vertices"], pk["faces"]
    vs, vc, fs, fc = (np.asarray(pk[k], dtype=np.int64) for k in ("v_start", "v_count", "f_start", "f_count"))
    v_start = np.zeros(len(vs), dtype=np.int64)
    f_start = np.zeros(len(vs), dtype=np.int64)
    by_mesh: dict[int, tuple[int, int]] = {}  # id of an object's mesh -> its copy's starts
    by_bytes: dict[tuple[bytes, bytes], tuple[int, int]] = {}
    Vs, Fs = [], []
    nv = nf = 0
    for s, o in enumerate(objects):
        at = by_mesh.get(id(o.mesh))
        if at is None:
            a, n, b, m = int(vs[s]), int(vc[s]), int(fs[s]), int(fc[s])
            verts, faces = PV[a : a + n], PF[b : b + m] - a
            key = (verts.tobytes(), faces.tobytes())
            at = by_bytes.get(key)
            if at is None:
                at = by_bytes[key] = (nv, nf)
                Vs.append(verts)
                Fs.append(faces + nv)
                nv += n
                nf += m
            by_mesh[id(o.mesh)] = at
        v_start[s], f_start[s] = at
    V = np.concatenate(Vs) if Vs else np.zeros((0, 3))
    F = np.concatenate(Fs).astype(np.int32) if Fs else np.zeros((0, 3), np.int32)
    return V, F, v_start, f_start


def _share_boxes(pk, v_base: int, f_base: int):
    """The box level, one copy per distinct box (bit for bit equal corners): ``(V (8 k, 3),
    F (12 k, 3) global indices, v_start (N,), f_start (N,))``."""
    n = len(pk["ids"])
    LV = np.ascontiguousarray(pk["lod_vertices"]).reshape(n, 24)
    if n == 0:
        z = np.zeros(0, dtype=np.int64)
        return np.zeros((0, 3)), np.zeros((0, 3), np.int32), z, z
    seen: dict[bytes, int] = {}
    k = np.empty(n, dtype=np.int64)  # each slot's distinct box
    order: list[int] = []
    for s in range(n):
        key = LV[s].tobytes()
        j = seen.get(key)
        if j is None:
            j = seen[key] = len(order)
            order.append(s)
        k[s] = j
    V = LV[order].reshape(-1, 3)
    # every slot's 12 box faces are one pattern (indices 0..7 into its corners)
    F = np.asarray(pk["lod_faces"][:12], dtype=np.int64)[None] + 8 * np.arange(len(order))[:, None, None]
    return V, (F.reshape(-1, 3) + v_base).astype(np.int32), v_base + 8 * k, f_base + 12 * k


def _build_geometry(scene, version: int) -> dict:
    pk = scene.packed()
    nobj = len(pk["ids"])
    FV, FF, v_start, f_start = _share_full(scene.objects, pk)
    BV, BF, box_v, box_f = _share_boxes(pk, len(FV), len(FF))
    nv0, nf0 = len(FV) + len(BV), len(FF) + len(BF)
    MV, MF, mid = pack_coarse(scene.objects, nv0, nf0)
    slots = np.ascontiguousarray(
        np.column_stack(
            [
                v_start,
                pk["v_count"],
                f_start,
                pk["f_count"],
                pk["ids"],
                pk["closed"],
                box_v,
                box_f,
                mid,
            ]
        )
        .astype(np.int64)
        .reshape(-1, 12)
    )
    V = np.ascontiguousarray(np.concatenate([FV, BV, MV]))
    reach = np.column_stack(
        [
            _reach(V, pk["center"], slots[:, 0], slots[:, 1]),
            _reach(V, pk["center"], slots[:, 6], np.full(nobj, 8, dtype=np.int64)),
            _reach(V, pk["center"], mid[:, 0], mid[:, 1]),
        ]
    )
    spheres = np.ascontiguousarray(
        np.column_stack([pk["center"], pk["radius"], np.maximum(reach, np.asarray(pk["radius"])[:, None])]).reshape(
            -1, 7
        )
    )
    F = np.ascontiguousarray(np.concatenate([FF, BF, MF]), dtype=np.int32)
    planes = face_planes(V, F)
    most = max(int(pk["v_count"].max()) if nobj else 0, int(mid[:, 1].max()) if nobj else 0, 8)
    for a in (V, F, slots, spheres, planes):
        a.setflags(write=False)
    return {
        "V": V,
        "F": F,
        "slots": slots,
        "spheres": spheres,
        "planes": planes,
        "max_object_vertices": most,
        "version": version,
    }


def face_planes(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """(Nf, 4) each face's unit normal and offset ``n . a`` in the object frame, for occlusion
    culling's plane-distance check (:data:`eyehand.vision.raster.OCCLUSION_MARGIN`). A
    degenerate or needle face (sine of the angle between its two longest edges under 1e-6) gets a
    zero row, which never
    passes the check."""
    out = np.zeros((len(F), 4))
    if len(F):
        a, b, c = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
        n = np.cross(b - a, c - a)
        L = np.linalg.norm(n, axis=1)
        e = np.stack([np.linalg.norm(b - a, axis=1), np.linalg.norm(c - b, axis=1), np.linalg.norm(a - c, axis=1)], 1)
        e.sort(axis=1)
        ok = L > 1e-6 * e[:, 2] * e[:, 1]  # |n| = 2 area = l1 l2 sin(angle between the two longest edges)
        n[ok] /= L[ok, None]
        n[~ok] = 0.0
        out[:, :3] = n
        out[:, 3] = np.einsum("ij,ij->i", n, a)
    return np.ascontiguousarray(out)
