"""Obstacles: scene objects packed into flat arrays for the numba queries.

Parameter layout, ``params[j]`` (8 floats, object frame, metres):

========  ====================================================================
kind      params
========  ====================================================================
BOX       ``hx, hy, hz`` half extents (the scene's ``extents`` are full sizes)
SPHERE    ``radius``
CYLINDER  ``radius, half_height`` (axis: object z, centred on the origin)
CAPSULE   ``p0 (3), p1 (3), radius``
MESH      ``lo (3), hi (3)`` object-frame bounding box, ``closed`` (1.0 or 0.0)
========  ====================================================================

Unused entries are 0. A mesh's triangles are ``triangles[tri_start[j] : tri_start[j] + tri_count[j]]``
(object frame), each with a bounding sphere in ``tri_sphere`` (centre, radius).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from ..validate import check_finite_array
from .kernels import BOX, CAPSULE, CYLINDER, MESH, SPHERE

KIND_NAMES = {"box": BOX, "sphere": SPHERE, "cylinder": CYLINDER, "capsule": CAPSULE, "mesh": MESH}
N_PARAMS = 8


def rigid_inverse(T: np.ndarray) -> np.ndarray:
    """Inverse of rigid transforms (..., 4, 4)."""
    Rt = np.swapaxes(T[..., :3, :3], -1, -2)
    out = np.zeros(T.shape)
    out[..., :3, :3] = Rt
    out[..., :3, 3] = -np.einsum("...ij,...j->...i", Rt, T[..., :3, 3])
    out[..., 3, 3] = 1.0
    return out


def _local_sphere(kind: int, p: np.ndarray) -> tuple[np.ndarray, float]:
    """Bounding sphere (centre in the object frame, radius) from the parameters."""
    if kind == BOX:
        return np.zeros(3), float(np.linalg.norm(p[:3]))
    if kind == SPHERE:
        return np.zeros(3), float(p[0])
    if kind == CYLINDER:
        return np.zeros(3), float(np.hypot(p[0], p[1]))
    if kind == CAPSULE:
        return 0.5 * (p[0:3] + p[3:6]), float(0.5 * np.linalg.norm(p[3:6] - p[0:3]) + p[6])
    raise AssertionError(kind)


def pseudonormals(V: np.ndarray, F: np.ndarray) -> np.ndarray:
    """(f, 7, 3) per triangle: the angle-weighted pseudonormals of its vertices a, b, c, of its edges
    ab, bc, ca (the sum of the two faces' normals) and its face normal (Baerentzen & Aanaes 2005,
    "Signed distance computation using the angle weighted pseudonormal", IEEE TVCG 11(3))."""
    T = V[F]
    fn = np.cross(T[:, 1] - T[:, 0], T[:, 2] - T[:, 0])
    fn /= np.linalg.norm(fn, axis=1, keepdims=True)
    vn = np.zeros((len(V), 3))
    for k in range(3):
        e1 = T[:, (k + 1) % 3] - T[:, k]
        e2 = T[:, (k + 2) % 3] - T[:, k]
        c = np.einsum("ij,ij->i", e1, e2) / (np.linalg.norm(e1, axis=1) * np.linalg.norm(e2, axis=1))
        np.add.at(vn, F[:, k], np.arccos(np.clip(c, -1.0, 1.0))[:, None] * fn)
    nf = len(F)
    E = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
    key = np.minimum(E[:, 0], E[:, 1]).astype(np.int64) * len(V) + np.maximum(E[:, 0], E[:, 1])
    _, inv = np.unique(key, return_inverse=True)
    en = np.zeros((inv.max() + 1, 3))
    np.add.at(en, inv, np.tile(fn, (3, 1)))
    out = np.empty((nf, 7, 3))
    out[:, 0:3] = vn[F]
    for k in range(3):
        out[:, 3 + k] = en[inv[k * nf : (k + 1) * nf]]
    out[:, 6] = fn
    return out


def _ro(*arrays: np.ndarray) -> None:
    for a in arrays:
        a.setflags(write=False)


@dataclass(frozen=True, eq=False)
class Obstacles:
    """An immutable, packed set of ``m`` obstacles (see the module docstring for ``params``).

    Attributes
    ----------
    ids : (m,) int64 scene ids (0 for obstacles that are not scene objects)
    kind : (m,) int8, ``BOX``, ``SPHERE``, ``CYLINDER``, ``CAPSULE`` or ``MESH``
    world2object : (m, 4, 4) float64
    params : (m, 8) float64 shape parameters, object frame
    centre : (m, 3) world bounding-sphere centres; ``bound`` (m,) their radii
    tri_start, tri_count : (m,) int64 each obstacle's run of ``triangles`` (0 for primitives)
    triangles : (k, 3, 3) float64 mesh triangles, object frame
    tri_sphere : (k, 4) float64 each triangle's bounding sphere (centre, radius), object frame
    pseudo : (k, 7, 3) float64 each triangle's vertex, edge and face pseudonormals (the inside test
        of a closed mesh)
    local_centre : (m, 3) bounding-sphere centres in the object frame (to re-pose cheaply)
    """

    ids: np.ndarray
    kind: np.ndarray
    world2object: np.ndarray
    params: np.ndarray
    centre: np.ndarray
    bound: np.ndarray
    tri_start: np.ndarray
    tri_count: np.ndarray
    triangles: np.ndarray
    tri_sphere: np.ndarray
    local_centre: np.ndarray
    pseudo: np.ndarray

    def __post_init__(self) -> None:
        _ro(
            self.ids, self.kind, self.world2object, self.params, self.centre, self.bound, self.tri_start,
            self.tri_count, self.triangles, self.tri_sphere, self.local_centre, self.pseudo,
        )  # fmt: skip

    # ------------------------------------------------------------------------------ building
    @classmethod
    def empty(cls) -> Obstacles:
        """No obstacles: every query reports ``cutoff`` (inf by default)."""
        return cls._build([], [], [], [], [])

    @classmethod
    def _build(cls, ids, kinds, object2world, params, meshes) -> Obstacles:
        """``meshes``: per obstacle None or ``(vertices (v, 3), faces (f, 3))`` in the object frame."""
        m = len(ids)
        kind = np.asarray(kinds, dtype=np.int8).reshape(m)
        P = np.zeros((m, N_PARAMS))
        for j, p in enumerate(params):
            P[j, : len(p)] = p
        T = np.asarray(object2world, dtype=np.float64).reshape(m, 4, 4)
        counts = np.array([0 if t is None else len(t[1]) for t in meshes], dtype=np.int64).reshape(m)
        starts = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int64) if m else np.zeros(0, np.int64)
        tris = [np.asarray(t[0], dtype=np.float64)[np.asarray(t[1])] for t in meshes if t is not None]
        triangles = np.ascontiguousarray(np.concatenate(tris)) if tris else np.zeros((0, 3, 3))
        pns = [pseudonormals(np.asarray(t[0], dtype=np.float64), np.asarray(t[1])) for t in meshes if t is not None]
        pseudo = np.ascontiguousarray(np.concatenate(pns)) if pns else np.zeros((0, 7, 3))
        if len(triangles):
            tc = triangles.mean(axis=1)
            tr = np.sqrt(((triangles - tc[:, None, :]) ** 2).sum(axis=2)).max(axis=1)
            tri_sphere = np.ascontiguousarray(np.column_stack([tc, tr * (1.0 + 1e-12) + 1e-15]))
        else:
            tri_sphere = np.zeros((0, 4))
        local_c = np.zeros((m, 3))
        bound = np.zeros(m)
        for j in range(m):
            if kind[j] == MESH:
                t = np.asarray(meshes[j][0], dtype=np.float64)
                lo, hi = t.reshape(-1, 3).min(axis=0), t.reshape(-1, 3).max(axis=0)
                c = 0.5 * (lo + hi)
                local_c[j] = c
                bound[j] = float(np.sqrt(((t.reshape(-1, 3) - c) ** 2).sum(axis=1).max())) * (1.0 + 1e-12)
                P[j, 0:3] = lo
                P[j, 3:6] = hi
            else:
                local_c[j], bound[j] = _local_sphere(int(kind[j]), P[j])
        centre = np.einsum("nij,nj->ni", T[:, :3, :3], local_c) + T[:, :3, 3] if m else np.zeros((0, 3))
        return cls(
            ids=np.asarray(ids, dtype=np.int64).reshape(m),
            kind=kind,
            world2object=np.ascontiguousarray(rigid_inverse(T)),
            params=P,
            centre=np.ascontiguousarray(centre),
            bound=bound,
            tri_start=starts,
            tri_count=counts,
            triangles=triangles,
            tri_sphere=tri_sphere,
            local_centre=local_c,
            pseudo=pseudo,
        )

    @classmethod
    def from_scene(
        cls,
        scene,
        *,
        ids: Iterable[int] | None = None,
        exclude_ids: Iterable[int] = (),
        exclude_owners: Iterable = (),
    ) -> Obstacles:
        """The scene's objects at their current poses.

        Parameters
        ----------
        scene : eyehand.scene.Scene
        ids : iterable of int, optional
            Only these objects (in the scene's slot order); every object by default. An id not in
            the scene is a ``ValueError``.
        exclude_ids : iterable of int
            Objects left out (the target being grasped, say).
        exclude_owners : iterable
            Body segments left out: an agent name (``"alice"``: all of that agent's segments) or an
            ``(agent_name, segment_name)`` pair (``("alice", "hand_r")``).
        """
        if ids is not None:
            want = {int(i) for i in ids}
            missing = sorted(i for i in want if i not in scene)
            if missing:
                raise ValueError(f"ids not in the scene: {missing[:5]}")
        else:
            want = None
        drop = {int(i) for i in exclude_ids}
        agents: set[str] = set()
        pairs: set[tuple[str, str]] = set()
        for o in exclude_owners:
            if isinstance(o, str):
                agents.add(o)
            elif isinstance(o, tuple) and len(o) == 2 and all(isinstance(x, str) for x in o):
                pairs.add((o[0], o[1]))
            else:
                raise ValueError(f"exclude_owners entries must be an agent name or an (agent, segment) pair, got {o!r}")
        poses = scene.poses
        if want is not None:  # only the wanted slots (a few objects of a large scene), in slot order
            order = scene.ids
            items = [(int(s), scene.get(int(order[s]))) for s in np.flatnonzero(scene.slot_mask(want))]
        else:
            items = list(enumerate(scene.objects))
        sel_ids, kinds, Ts, params, meshes = [], [], [], [], []
        for slot, obj in items:
            oid = obj.object_id
            if (want is not None and oid not in want) or oid in drop:
                continue
            if obj.owner is not None and (obj.owner[0] in agents or tuple(obj.owner) in pairs):
                continue
            k = KIND_NAMES[obj.shape]
            pr = obj.params
            tri = None
            if k == BOX:
                p = [0.5 * float(v) for v in pr["extents"]]
            elif k == SPHERE:
                p = [float(pr["radius"])]
            elif k == CYLINDER:
                p = [float(pr["radius"]), 0.5 * float(pr["height"])]
            elif k == CAPSULE:
                p = [*map(float, pr["p0"]), *map(float, pr["p1"]), float(pr["radius"])]
            else:
                tri = (obj.mesh.vertices, obj.mesh.faces)
                p = [0.0] * 6 + [1.0 if obj.mesh.closed else 0.0]
            sel_ids.append(oid)
            kinds.append(k)
            Ts.append(poses[slot])
            params.append(p)
            meshes.append(tri)
        return cls._build(sel_ids, kinds, Ts, params, meshes)

    @classmethod
    def from_capsules(cls, p0, p1, radius, *, ids=None) -> Obstacles:
        """World-frame capsules as obstacles (another agent's body, say): ``p0``, ``p1`` (n, 3),
        ``radius`` (n,) or a scalar, ``ids`` (n,) optional (0 by default)."""
        from .queries import check_capsules

        A, B, R = check_capsules(p0, p1, radius)
        n = len(A)
        idv = np.zeros(n, np.int64) if ids is None else check_finite_array("ids", ids, (n,)).astype(np.int64)
        params = [np.r_[A[i], B[i], R[i]] for i in range(n)]
        return cls._build(idv, [CAPSULE] * n, np.broadcast_to(np.eye(4), (n, 4, 4)), params, [None] * n)

    @classmethod
    def concatenate(cls, parts: Iterable[Obstacles]) -> Obstacles:
        """One set holding every obstacle of ``parts``, in order."""
        parts = list(parts)
        if not parts:
            return cls.empty()
        offs = np.cumsum([0] + [len(p.triangles) for p in parts[:-1]])
        return cls(
            ids=np.concatenate([p.ids for p in parts]),
            kind=np.concatenate([p.kind for p in parts]),
            world2object=np.ascontiguousarray(np.concatenate([p.world2object for p in parts])),
            params=np.concatenate([p.params for p in parts]),
            centre=np.ascontiguousarray(np.concatenate([p.centre for p in parts])),
            bound=np.concatenate([p.bound for p in parts]),
            tri_start=np.concatenate([p.tri_start + o for p, o in zip(parts, offs)]),
            tri_count=np.concatenate([p.tri_count for p in parts]),
            triangles=np.ascontiguousarray(np.concatenate([p.triangles for p in parts])),
            tri_sphere=np.ascontiguousarray(np.concatenate([p.tri_sphere for p in parts])),
            local_centre=np.concatenate([p.local_centre for p in parts]),
            pseudo=np.ascontiguousarray(np.concatenate([p.pseudo for p in parts])),
        )

    # ------------------------------------------------------------------------------ views
    def subset(self, mask_or_indices) -> Obstacles:
        """The obstacles picked by a boolean mask (m,) or integer indices (triangles shared)."""
        sel = np.asarray(mask_or_indices)
        if sel.dtype == np.bool_:
            if sel.shape != (len(self),):
                raise ValueError(f"mask must have shape ({len(self)},), got {sel.shape}")
            idx = np.flatnonzero(sel)
        elif sel.dtype.kind in "iu" and sel.ndim <= 1:
            idx = sel.reshape(-1).astype(np.int64)
            if len(idx) and (idx.min() < -len(self) or idx.max() >= len(self)):
                raise ValueError(f"indices out of range 0..{len(self) - 1}: {idx.tolist()[:5]}")
        else:
            raise ValueError(f"mask_or_indices must be a boolean mask or integer indices, got {sel.dtype} {sel.shape}")
        return self.take(idx, self.world2object[idx], self.centre[idx])

    def take(self, idx: np.ndarray, world2object: np.ndarray, centre: np.ndarray) -> Obstacles:
        """The obstacles at integer indices ``idx`` (checked by the caller) with their
        ``world2object`` (k, 4, 4) and bounding-sphere ``centre`` (k, 3) given: a subset at poses
        already worked out (the world's per-tick queries re-pose only their candidates)."""
        return Obstacles._trusted(
            {
                "ids": self.ids[idx],
                "kind": self.kind[idx],
                "world2object": np.ascontiguousarray(world2object),
                "params": self.params[idx],
                "centre": np.ascontiguousarray(centre),
                "bound": self.bound[idx],
                "tri_start": self.tri_start[idx],
                "tri_count": self.tri_count[idx],
                "triangles": self.triangles,
                "tri_sphere": self.tri_sphere,
                "local_centre": self.local_centre[idx],
                "pseudo": self.pseudo,
            }
        )

    def reposed(self, world2object: np.ndarray, centre: np.ndarray) -> Obstacles:
        """The same obstacles with ``world2object`` (m, 4, 4) and ``centre`` (m, 3) worked out by
        the caller (as :meth:`take`: the values are trusted, and the arrays become read-only).

        Raises
        ------
        ValueError
            For arrays that are not float64 of those shapes.
        """
        m = len(self.ids)
        for name, a, shape in (("world2object", world2object, (m, 4, 4)), ("centre", centre, (m, 3))):
            if not isinstance(a, np.ndarray) or a.dtype != np.float64 or a.shape != shape:
                raise ValueError(
                    f"{name} must be a float64 array of shape {shape}, got "
                    f"{getattr(a, 'dtype', type(a).__name__)} {getattr(a, 'shape', '')}"
                )
        fields = {name: getattr(self, name) for name in _FIELDS}
        fields["world2object"] = np.ascontiguousarray(world2object)
        fields["centre"] = np.ascontiguousarray(centre)
        return Obstacles._trusted(fields)

    @classmethod
    def _trusted(cls, fields: dict) -> Obstacles:
        """An instance from its fields without the dataclass ``__init__`` (a frozen dataclass sets
        each field through ``object.__setattr__``: most of a per-tick query's cost); the arrays are
        made read-only as ``__post_init__`` does."""
        out = object.__new__(cls)
        out.__dict__.update(fields)
        for a in fields.values():
            if a.flags.writeable:
                a.setflags(write=False)
        return out

    def with_poses(self, object2world) -> Obstacles:
        """The same shapes at new poses ``object2world`` (m, 4, 4) (no geometry rebuilt)."""
        T = check_finite_array("object2world", object2world, (len(self), 4, 4))
        centre = np.einsum("nij,nj->ni", T[:, :3, :3], self.local_centre) + T[:, :3, 3] if len(self) else self.centre
        return Obstacles(
            ids=self.ids,
            kind=self.kind,
            world2object=np.ascontiguousarray(rigid_inverse(T)),
            params=self.params,
            centre=np.ascontiguousarray(centre),
            bound=self.bound,
            tri_start=self.tri_start,
            tri_count=self.tri_count,
            triangles=self.triangles,
            tri_sphere=self.tri_sphere,
            local_centre=self.local_centre,
            pseudo=self.pseudo,
        )

    def __len__(self) -> int:
        return len(self.kind)

    def __repr__(self) -> str:
        names = {v: k for k, v in KIND_NAMES.items()}
        counts: dict[str, int] = {}
        for k in self.kind.tolist():
            counts[names[k]] = counts.get(names[k], 0) + 1
        return f"Obstacles(m={len(self)}, {counts}, triangles={len(self.triangles)})"


_FIELDS = tuple(f.name for f in dataclasses.fields(Obstacles))  # what reposed() copies
