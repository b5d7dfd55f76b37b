"""The scene: objects with unique ids, names, shapes and poses that change at any time.

State is kept packed for the renderers: one float64 (N, 4, 4) array of poses in slot order and,
rebuilt lazily after an add or remove, concatenated local-frame triangles. ``set_poses`` writes
a batch of poses straight into the packed array, which is what the world loop does every tick
for the body segments of all agents.
"""

from __future__ import annotations

import os
import threading
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..validate import check_int, check_rigid_transform, rigid_transform_mask
from . import shapes
from .codec import MAX_ID
from .placement import check_colour, check_scale
from .shapes import Tessellation

GRID_CELL_M = 4.0
"""Side of the spatial index's x-y cells, metres (doubled until the grid has at most about four
cells per object, so a sparse scene never allocates a huge grid)."""

# The coarse level of detail of every object: its object-frame bounding box. Corner k is
# lo + (k >> 2 & 1, k >> 1 & 1, k & 1) * (hi - lo); faces wound counter-clockwise seen from
# outside (trimesh.creation.box's topology, written out so that importing the scene stays light).
_BOX_CORNERS = np.array([[(k >> 2) & 1, (k >> 1) & 1, k & 1] for k in range(8)], dtype=np.float64)
_BOX_FACES = np.array(
    [
        [1, 3, 0],
        [4, 1, 0],
        [0, 3, 2],
        [2, 4, 0],
        [1, 7, 3],
        [5, 1, 4],
        [5, 7, 1],
        [3, 7, 2],
        [6, 4, 2],
        [2, 7, 6],
        [6, 5, 4],
        [7, 5, 6],
    ],
    dtype=np.int32,
)


@dataclass(eq=False)
class SceneObject:
    """One object. Geometry is fixed; the pose lives in the scene (``object2world``).

    Attributes
    ----------
    object_id : int
        Unique, 1..MAX_ID (0 is the background).
    name : str
        Unique in the scene.
    shape : str
        ``"box"``, ``"sphere"``, ``"cylinder"``, ``"capsule"`` or ``"mesh"``.
    params : dict
        Shape parameters (metres): extents, radius, height, p0/p1, source.
    mesh : Tessellation
        Triangles in the object frame.
    owner : tuple or None
        ``(agent_name, segment_name)`` for a body segment, else None.
    colour : (r, g, b) floats in [0, 1], or None
        How the viewer paints it: the colour given when it was added, else a mesh file's own
        colour, else None (the viewer's default). Vision never sees it (it renders ids).
    """

    object_id: int
    name: str
    shape: str
    params: dict
    mesh: Tessellation
    owner: tuple | None = None
    _scene: Any = field(default=None, repr=False)
    colour: tuple | None = None

    @property
    def object2world(self) -> np.ndarray:
        """Current pose (4, 4) float64 (a copy)."""
        return self._scene.pose(self.object_id)


class Scene:
    """A set of objects with unique ids (1..MAX_ID) and poses.

    Examples
    --------
    >>> from eyehand.transforms import transform
    >>> scene = Scene()
    >>> glass = scene.add_cylinder(0.035, 0.12, transform(t=(0, 0.5, 0.8)), name="glass")
    """

    def __init__(self) -> None:
        self._objects: dict[int, SceneObject] = {}
        self._names: dict[str, int] = {}
        self._order: list[int] = []  # slot -> id
        self._slot: dict[int, int] = {}
        self._pose_buf = np.zeros((16, 4, 4))  # capacity doubles: adding n objects is O(n)
        self._poses = self._pose_buf[:0]
        self._id_buf = np.zeros(16, dtype=np.int32)  # ids in slot order, grown like the poses
        self._slot_lut = np.full(1, -1, dtype=np.int64)  # id -> slot for batch updates (-1: none)
        self._top = 0  # the largest id in the scene (0: empty)
        self._packed: dict | None = None
        self.geometry_version = 0
        """Incremented on every add or remove (renderers cache packed geometry on it)."""
        self.pose_version = 0
        """Incremented on every pose change, add or remove (the spatial index is cached on it)."""
        self.removal_count = 0
        """Incremented on every remove: while it stays, the slots only grew (objects appended)."""
        self._index: dict | None = None
        self._index_lock = threading.Lock()  # render threads may ask for the index at once

    # ---------------------------------------------------------------- adding and removing
    def _next_id(self) -> int:
        nxt = self._top + 1
        if nxt > MAX_ID:
            raise ValueError(
                f"no free object id: the next id {nxt} exceeds the codec's MAX_ID "
                f"{MAX_ID}; pass object_id explicitly or remove objects"
            )
        return nxt

    def _add(
        self, shape: str, params: dict, tess: Tessellation, object2world, name, object_id, owner, colour=None
    ) -> int:
        if object_id is None:
            oid = self._next_id()
        else:
            oid = check_int("object_id", object_id)
            if oid <= 0 or oid > MAX_ID:
                raise ValueError(f"object_id must be in 1..{MAX_ID} (0 is the background), got {oid}")
            if oid in self._objects:
                raise ValueError(f"object_id {oid} is already used by {self._objects[oid].name!r}")
        T = np.eye(4) if object2world is None else check_rigid_transform("object2world", object2world)
        rgb = check_colour(colour) if colour is not None else tess.colour
        nm = f"{shape}_{oid}" if name is None else str(name)
        if nm in self._names:
            raise ValueError(f"name {nm!r} is already used by object {self._names[nm]}")
        if owner is not None:
            owner = tuple(owner)
        obj = SceneObject(oid, nm, shape, params, tess, owner, self, rgb)
        self._objects[oid] = obj
        self._names[nm] = oid
        self._slot[oid] = len(self._order)
        self._order.append(oid)
        n = len(self._poses)
        if n == len(self._pose_buf):
            buf = np.zeros((2 * n, 4, 4))
            buf[:n] = self._poses
            self._pose_buf = buf
        self._pose_buf[n] = T
        self._poses = self._pose_buf[: n + 1]
        if n == len(self._id_buf):
            ib = np.zeros(2 * n, dtype=np.int32)
            ib[:n] = self._id_buf
            self._id_buf = ib
        self._id_buf[n] = oid
        self._top = max(self._top, oid)
        lut = self._slot_lut
        if oid >= len(lut):  # capacity doubles: adding n objects is O(n)
            lut = np.full(max(2 * len(lut), oid + 1), -1, dtype=np.int64)
            lut[: len(self._slot_lut)] = self._slot_lut
            self._slot_lut = lut
        lut[oid] = n
        self._changed()
        return oid

    def add_box(self, extents, object2world=None, *, name=None, object_id=None, owner=None, colour=None) -> int:
        """Box with ``extents`` (3,) metres, centred on the object origin. Returns the id.

        Every ``add_*`` takes ``colour`` (``"#rrggbb"`` or three floats in [0, 1]) for the viewer.
        """
        t = shapes.box(extents)
        return self._add(
            "box", {"extents": tuple(map(float, np.asarray(extents)))}, t, object2world, name, object_id, owner, colour
        )

    def add_sphere(self, radius, object2world=None, *, name=None, object_id=None, owner=None, colour=None) -> int:
        """Sphere (icosphere, 80 triangles) centred on the object origin. Returns the id."""
        t = shapes.sphere(radius)
        return self._add("sphere", {"radius": float(radius)}, t, object2world, name, object_id, owner, colour)

    def add_cylinder(
        self, radius, height, object2world=None, *, name=None, object_id=None, owner=None, colour=None
    ) -> int:
        """Cylinder along local z, centred on the object origin. Returns the id."""
        t = shapes.cylinder(radius, height)
        return self._add(
            "cylinder",
            {"radius": float(radius), "height": float(height)},
            t,
            object2world,
            name,
            object_id,
            owner,
            colour,
        )

    def add_capsule(
        self, p0, p1, radius, object2world=None, *, name=None, object_id=None, owner=None, colour=None
    ) -> int:
        """Capsule between ``p0`` and ``p1`` (3,) in the object frame. Returns the id.

        A body segment is added with its link frame as the object frame (p0, p1 from the body
        model) and ``owner=(agent_name, segment_name)``; ``set_poses`` then moves it by FK.
        """
        t = shapes.capsule(p0, p1, radius)
        params = {"p0": tuple(map(float, p0)), "p1": tuple(map(float, p1)), "radius": float(radius)}
        return self._add("capsule", params, t, object2world, name, object_id, owner, colour)

    def add_mesh(
        self, source, object2world=None, *, name=None, object_id=None, owner=None, scale=None, colour=None
    ) -> int:
        """Triangle mesh from a path (OBJ, STL, PLY, glTF) or a ``trimesh.Trimesh``.

        A relative path is taken from the current directory (the scenario loader resolves it
        against the scenario file's folder first). ``scale``: a positive factor, or three (per
        object axis), applied to the vertices in the object frame; the pose then places them.
        """
        t = shapes.mesh(source, scale=scale)
        src = os.fspath(source) if isinstance(source, (str, os.PathLike)) else type(source).__name__
        params: dict[str, object] = {"source": str(src)}
        if scale is not None:
            params["scale"] = tuple(float(v) for v in check_scale(scale))
        return self._add("mesh", params, t, object2world, name, object_id, owner, colour)

    def remove(self, object_id: int) -> None:
        """Remove an object (it disappears from every later rendering)."""
        oid = self._check_id(object_id)
        obj = self._objects.pop(oid)
        self.removal_count += 1
        del self._names[obj.name]
        slot = self._slot.pop(oid)
        self._order.pop(slot)
        n = len(self._poses)
        self._pose_buf[slot : n - 1] = self._pose_buf[slot + 1 : n]
        self._poses = self._pose_buf[: n - 1]
        self._id_buf[slot : n - 1] = self._id_buf[slot + 1 : n].copy()
        self._slot = {i: s for s, i in enumerate(self._order)}
        if oid == self._top:
            self._top = max(self._objects) if self._objects else 0
        lut = np.full(self._top + 1, -1, dtype=np.int64)
        if self._order:
            lut[np.asarray(self._order)] = np.arange(len(self._order))
        self._slot_lut = lut
        self._changed()

    def _changed(self) -> None:
        self._packed = None
        self.geometry_version += 1
        self.pose_version += 1

    # ---------------------------------------------------------------- poses
    def _check_id(self, object_id) -> int:
        try:
            oid = int(object_id)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"object_id must be an integer, got {object_id!r}") from exc
        if oid not in self._objects:
            raise ValueError(f"object_id {object_id!r} is not in the scene")
        return oid

    def set_pose(self, object_id: int, object2world) -> None:
        """Set one object's pose (4, 4) rigid transform."""
        oid = self._check_id(object_id)
        self._poses[self._slot[oid]] = check_rigid_transform("object2world", object2world)
        self.pose_version += 1

    def set_poses(self, ids, object2world) -> None:
        """Batch pose update: ``ids`` (n,) ints, ``object2world`` (n, 4, 4) float64.

        Vectorised (no per-object Python work): validates finiteness and rigidity of the whole
        batch, then scatters into the packed pose array.
        """
        idx = np.asarray(ids)
        if idx.ndim != 1 or idx.dtype.kind not in "iu":
            raise ValueError(f"ids must be a 1-D integer array, got {idx.dtype} {idx.shape}")
        T = np.asarray(object2world, dtype=np.float64)
        if T.shape != (len(idx), 4, 4):
            raise ValueError(f"object2world must have shape ({len(idx)}, 4, 4), got {T.shape}")
        if not np.all(np.isfinite(T)):
            bad = np.unique(np.nonzero(~np.isfinite(T))[0])
            raise ValueError(f"object2world must be finite, got NaN/inf for ids {idx[bad][:5].tolist()}")
        bad = ~rigid_transform_mask(T)
        if np.any(bad):
            raise ValueError(f"object2world must be rigid transforms; bad for ids {idx[bad][:5].tolist()}")
        ok = (idx > 0) & (idx < len(self._slot_lut))
        slots = np.where(ok, self._slot_lut[np.where(ok, idx, 0)], -1)
        if np.any(slots < 0):
            raise ValueError(f"ids not in the scene: {idx[slots < 0][:5].tolist()}")
        self._poses[slots] = T
        self.pose_version += 1

    def pose(self, object_id: int) -> np.ndarray:
        """Current ``object2world`` (4, 4) of one object (a copy)."""
        return self._poses[self._slot[self._check_id(object_id)]].copy()

    # ---------------------------------------------------------------- queries
    def get(self, object_id: int) -> SceneObject:
        return self._objects[self._check_id(object_id)]

    def by_name(self, name: str) -> SceneObject:
        if name not in self._names:
            raise ValueError(f"no object named {name!r}")
        return self._objects[self._names[name]]

    def by_owner(self, agent_name: str) -> list[SceneObject]:
        """Body-segment objects of one agent."""
        return [o for o in self._objects.values() if o.owner and o.owner[0] == agent_name]

    @property
    def objects(self) -> list[SceneObject]:
        """All objects in slot (insertion) order."""
        return [self._objects[i] for i in self._order]

    @property
    def ids(self) -> np.ndarray:
        """(N,) int32 ids in slot order (a copy: kept as an array, no per-call conversion of the slot list)."""
        return self._id_buf[: len(self._order)].copy()

    def __len__(self) -> int:
        return len(self._order)

    def __contains__(self, object_id) -> bool:
        try:
            return int(object_id) in self._objects
        except (TypeError, ValueError):
            return False

    @property
    def poses(self) -> np.ndarray:
        """(N, 4, 4) float64 poses in slot order (the live array: do not write into it)."""
        return self._poses

    def packed(self) -> dict:
        """Concatenated geometry for the renderers, rebuilt after an add or remove.

        Keys: ``vertices`` (Nv, 3) float64 object frames; ``faces`` (Nf, 3) int32 global vertex
        indices; per slot ``v_start``, ``v_count``, ``f_start``, ``f_count`` (N,) int64, ``ids``
        (N,) int32, ``closed`` (N,) bool, ``center`` (N, 3) float64 object frame, ``radius`` (N,);
        the coarse level of detail, each object's object-frame bounding box: ``lod_vertices``
        (8 N, 3) float64 (slot s owns rows 8 s .. 8 s + 7) and ``lod_faces`` (12 N, 3) int32
        indices into ``lod_vertices`` (closed, outward winding).
        """
        if self._packed is None:
            objs = self.objects
            vc = np.array([len(o.mesh.vertices) for o in objs], dtype=np.int64)
            fc = np.array([len(o.mesh.faces) for o in objs], dtype=np.int64)
            vs = np.concatenate([[0], np.cumsum(vc)[:-1]]).astype(np.int64) if objs else vc
            fs = np.concatenate([[0], np.cumsum(fc)[:-1]]).astype(np.int64) if objs else fc
            V = np.concatenate([o.mesh.vertices for o in objs]) if objs else np.zeros((0, 3))
            F = (
                np.concatenate([o.mesh.faces + s for o, s in zip(objs, vs)]).astype(np.int32)
                if objs
                else np.zeros((0, 3), np.int32)
            )
            self._packed = {
                "vertices": np.ascontiguousarray(V, dtype=np.float64),
                "faces": np.ascontiguousarray(F),
                "v_start": vs,
                "v_count": vc,
                "f_start": fs,
                "f_count": fc,
                "ids": self.ids,
                "closed": np.array([o.mesh.closed for o in objs], dtype=np.bool_),
                "center": (np.array([o.mesh.center for o in objs], dtype=np.float64) if objs else np.zeros((0, 3))),
                "radius": np.array([o.mesh.radius for o in objs], dtype=np.float64),
            }
            n = len(objs)
            if n:
                lo = np.minimum.reduceat(V, vs, axis=0)
                hi = np.maximum.reduceat(V, vs, axis=0)
            else:
                lo = hi = np.zeros((0, 3))
            LV = lo[:, None, :] + _BOX_CORNERS[None, :, :] * (hi - lo)[:, None, :]
            LF = _BOX_FACES[None, :, :] + 8 * np.arange(n, dtype=np.int32)[:, None, None]
            self._packed["lod_vertices"] = np.ascontiguousarray(LV.reshape(-1, 3))
            self._packed["lod_faces"] = np.ascontiguousarray(LF.reshape(-1, 3), dtype=np.int32)
        return self._packed

    def spatial_index(self) -> dict:
        """World-space bounding spheres binned in a uniform x-y grid, for culling whole cells.

        Rebuilt (one vectorised pass) on the first call after a pose change, an add or a remove,
        so every rendering of one tick shares it. Keys: ``cells`` (K, 5) float64 per non-empty
        cell: centre (3) and radius of a sphere holding every member's bounding sphere, and the
        largest member radius; ``cell_start`` (K + 1,) int64; ``members`` (N,) int64 slots, cell
        by cell, ascending within a cell; ``spheres`` (N, 4) world-frame bounding spheres in slot
        order. Cells are per size class (radii within a factor 2). An object larger than half a
        cell (a floor) is a cell of its own. ``version`` is the ``pose_version`` it was built at.
        """
        ix = self._index
        if ix is not None and ix["version"] == self.pose_version:
            return ix
        with self._index_lock:
            ix = self._index
            if ix is None or ix["version"] != self.pose_version:
                ix = self._build_index()
                self._index = ix
        return ix

    def _build_index(self) -> dict:
        pk = self.packed()
        version = self.pose_version
        P = self._poses
        n = len(P)
        rad = pk["radius"]
        C = np.einsum("nij,nj->ni", P[:, :3, :3], pk["center"]) + P[:, :3, 3] if n else np.zeros((0, 3))
        cell = GRID_CELL_M
        big = rad > 0.5 * cell
        if n:
            lo = C[:, :2].min(axis=0)
            span = C[:, :2].max(axis=0) - lo
            while np.prod(np.floor(span / cell) + 1) > 4 * n + 64:
                cell *= 2.0
            big = rad > 0.5 * cell
            ncx = int(span[0] // cell) + 1
            ncy = int(span[1] // cell) + 1
            key = ((C[:, 1] - lo[1]) // cell).astype(np.int64) * ncx + ((C[:, 0] - lo[0]) // cell).astype(np.int64)
            # one cell per size class (radius within a factor 2): a cell of small objects (body
            # segments) is culled by its projected size without a table's radius holding it back
            size_class = np.clip(np.floor(np.log2(np.maximum(rad, 1e-9) / (0.5 * cell))) + 8, 0, 8)
            key = key + size_class.astype(np.int64) * (ncx * ncy)
            key[big] = -1 - np.nonzero(big)[0]  # each big object alone, ahead of the grid cells
        else:
            key = np.zeros(0, dtype=np.int64)
        members = np.argsort(key, kind="stable").astype(np.int64)
        ks = key[members]
        first = np.flatnonzero(np.r_[True, ks[1:] != ks[:-1]]) if n else np.zeros(0, np.int64)
        cell_start = np.r_[first, n].astype(np.int64)
        Cm, rm = C[members], rad[members]
        blo = np.minimum.reduceat(Cm - rm[:, None], first, axis=0) if n else np.zeros((0, 3))
        bhi = np.maximum.reduceat(Cm + rm[:, None], first, axis=0) if n else np.zeros((0, 3))
        cells = np.empty((len(first), 5))
        cells[:, :3] = 0.5 * (blo + bhi)
        cells[:, 3] = 0.5 * np.linalg.norm(bhi - blo, axis=1) if n else 0.0
        cells[:, 4] = np.maximum.reduceat(rm, first) if n else 0.0
        spheres = np.ascontiguousarray(np.column_stack([C, rad]).reshape(-1, 4))
        return {
            "cells": cells,
            "cell_start": cell_start,
            "members": members,
            "version": version,
            "cell_m": cell,
            "spheres": spheres,
        }

    def slot_mask(self, ids: Iterable[int]) -> np.ndarray:
        """(N,) bool, True for the slots of the given ids (ids not in the scene are ignored)."""
        m = np.zeros(len(self._order), dtype=np.bool_)
        for i in ids:
            s = self._slot.get(int(i))
            if s is not None:
                m[s] = True
        return m

    def world_vertices(self, object_id: int) -> np.ndarray:
        """(V, 3) vertices of one object in the world frame at its current pose."""
        obj = self.get(object_id)
        T = self._poses[self._slot[obj.object_id]]
        return obj.mesh.vertices @ T[:3, :3].T + T[:3, 3]
