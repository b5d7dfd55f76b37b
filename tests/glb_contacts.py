"""Penetration between bodies and objects, measured on an exported ``scene.glb`` alone.

Independent of eyehand's collision package and planner: it reads the glTF nodes, their meshes and
their animation tracks with pygltflib, and measures how deep one convex piece goes into another by
their triangles only. Each node mesh is split into connected pieces (a capsule, a box, a
cylinder), each piece's convex hull gives half-spaces, and a vertex of piece A lies ``depth`` inside
piece B when ``depth = min over B's planes of (d - n . x) > 0``. The pair's penetration is the
deepest vertex of either piece inside the other. The meshes are subdivided first so that no
edge is longer than ``EDGE_M``: a shape piercing another between two vertices is still seen, to
within the subdivision's spacing (and a piece right through a thin slab reads as its distance to
the nearer face, which is the depth to push it out). Node poses are in eyehand's world axes (the root node holds the Y-up turn).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pygltflib
import trimesh

EDGE_M = 0.01  # the longest triangle edge after subdivision: the measure's resolution


def _accessor(g, blob, index):
    acc = g.accessors[index]
    view = g.bufferViews[acc.bufferView]
    width = {"SCALAR": 1, "VEC3": 3, "VEC4": 4}[acc.type]
    dtype = {5126: np.float32, 5125: np.uint32, 5123: np.uint16}[acc.componentType]
    start = (view.byteOffset or 0) + (acc.byteOffset or 0)
    data = np.frombuffer(blob, dtype=dtype, count=acc.count * width, offset=start)
    return data.reshape(acc.count, width) if width > 1 else data


def _quat_xyzw_to_matrix(q):
    x, y, z, w = (float(v) for v in q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


@dataclass
class Piece:
    node: str
    vertices: np.ndarray  # (V, 3) local
    normals: np.ndarray  # (P, 3) local hull plane normals (outward)
    offsets: np.ndarray  # (P,) n . x <= d inside


@dataclass
class Track:
    times: np.ndarray
    translation: np.ndarray  # (T, 3)
    rotation: np.ndarray  # (T, 3, 3)


def load(path):
    """Pieces per node, and each node's pose track (a constant one for static nodes)."""
    g = pygltflib.GLTF2().load(str(path))
    blob = g.binary_blob()
    pieces: dict[str, list[Piece]] = {}
    for nd in g.nodes:
        if nd.mesh is None:
            continue
        for prim in g.meshes[nd.mesh].primitives:
            V = _accessor(g, blob, prim.attributes.POSITION).astype(np.float64)
            F = _accessor(g, blob, prim.indices).reshape(-1, 3).astype(np.int64)
            for part in trimesh.Trimesh(V, F, process=True).split(only_watertight=False):
                hull = part.convex_hull
                n = hull.face_normals
                d = np.einsum("ij,ij->i", n, hull.triangles[:, 0])
                # vertices every EDGE_M at most: a capsule's long faces carry none in the middle
                Vd, _ = trimesh.remesh.subdivide_to_size(part.vertices, part.faces, max_edge=EDGE_M)
                pieces.setdefault(nd.name, []).append(Piece(nd.name, np.unique(Vd, axis=0), n, d))
    tracks: dict[str, Track] = {}
    anim = g.animations[0] if g.animations else None
    times = None
    if anim is not None:
        for ch in anim.channels:
            smp = anim.samplers[ch.sampler]
            times = _accessor(g, blob, smp.input).astype(np.float64)
            data = _accessor(g, blob, smp.output).astype(np.float64)
            name = g.nodes[ch.target.node].name
            tr = tracks.setdefault(
                name, Track(times, np.zeros((len(times), 3)), np.tile(np.eye(3), (len(times), 1, 1)))
            )
            if ch.target.path == "translation":
                tr.translation = data
            elif ch.target.path == "rotation":
                tr.rotation = np.array([_quat_xyzw_to_matrix(q) for q in data])
    n_t = 1 if times is None else len(times)
    for nd in g.nodes:
        if nd.name in pieces and nd.name not in tracks:
            t = np.asarray(nd.translation or (0.0, 0.0, 0.0), dtype=np.float64)
            R = _quat_xyzw_to_matrix(nd.rotation or (0.0, 0.0, 0.0, 1.0))
            tracks[nd.name] = Track(
                np.zeros(n_t) if times is None else times, np.tile(t, (n_t, 1)), np.tile(R, (n_t, 1, 1))
            )
    return pieces, tracks


def _depth(points, R, t, piece: Piece) -> float:
    """Deepest of ``points`` (world) inside ``piece`` placed at (R, t); <= 0 when none is inside."""
    local = (points - t) @ R  # R^T (p - t)
    lo, hi = piece.vertices.min(axis=0), piece.vertices.max(axis=0)
    local = local[np.all((local > lo) & (local < hi), axis=1)]  # only these can be inside the hull
    if len(local) == 0:
        return 0.0
    inside = piece.offsets[None, :] - local @ piece.normals.T
    return float(inside.min(axis=1).max())


def worst_penetrations(path, body_prefixes, every=2, exclude=()):
    """The deepest penetration (m) of each (body piece, other piece) pair over the frames.

    ``body_prefixes``: agent names; nodes named ``<agent>_<segment>`` are that agent's segments.
    Pairs within one body are skipped, and pairs in ``exclude`` (node names, unordered). Returns
    a list of (depth, time, node_a, node_b), deepest first (only positive depths)."""
    pieces, tracks = load(path)
    owner = {}
    for name in pieces:
        for a in body_prefixes:
            if name.startswith(a + "_"):
                owner[name] = a
    names = sorted(pieces)
    excl = {frozenset(p) for p in exclude}
    n_t = len(next(iter(tracks.values())).times)
    worst: dict[tuple, tuple] = {}
    cache: dict[str, tuple] = {}  # node -> (R, t, its pieces in the world): static nodes are placed once
    for k in range(0, n_t, every):
        world = {}
        for name in names:
            tr = tracks[name]
            R, t = tr.rotation[k], tr.translation[k]
            if t[2] < -100.0:  # parked: absent at this sample
                continue
            hit = cache.get(name)
            if hit is not None and np.array_equal(hit[0], R) and np.array_equal(hit[1], t):
                world[name] = hit[2]
                continue
            placed = []
            for p in pieces[name]:
                W = p.vertices @ R.T + t
                placed.append((p, R, t, W, W.min(axis=0), W.max(axis=0)))
            world[name] = placed
            cache[name] = (R, t, placed)
        for i, a in enumerate(names):
            if a not in owner or a not in world:
                continue
            for b in names:
                if b == a or b not in world or owner.get(b) == owner[a] or frozenset((a, b)) in excl:
                    continue
                if b in owner and b < a:  # body-body pairs once
                    continue
                for pa, Ra, ta, Wa, lo_a, hi_a in world[a]:
                    for pb, Rb, tb, Wb, lo_b, hi_b in world[b]:
                        if np.any(lo_a > hi_b) or np.any(lo_b > hi_a):
                            continue
                        d = max(_depth(Wa, Rb, tb, pb), _depth(Wb, Ra, ta, pa))
                        key = (a, b)
                        if d > 0 and (key not in worst or d > worst[key][0]):
                            worst[key] = (d, float(tracks[a].times[k]), a, b)
    return sorted(worst.values(), reverse=True)
