"""Renderer backends behind one interface, and the factory that picks one.

Every backend renders the same pass of a :class:`~eyehand.scene.Scene` from an ``eye2world``
view frame (x right, y line of sight, z up) and returns

- ``ids``: (H, W) int32, object id per pixel, 0 = background, row 0 = top of the image;
- ``depth``: (H, W) float32, metres along the view axis (view-frame y, linear, not a z-buffer
  value), ``+inf`` on background.

Backends: ``"builtin"`` (default; numba rasteriser, no system library, identical everywhere)
and ``"gl"`` (moderngl, headless EGL; the ``gl`` extra plus libegl1/libgl1). Choose with
``make_renderer(kind=...)`` or the ``EYEHAND_RENDERER`` environment variable; an explicit
argument wins over the variable; there is no silent fallback from one to the other.
"""

from __future__ import annotations

import os

import numpy as np

from ..validate import check_rigid_transform
from .camera import Camera
from .lod import render_geometry

RENDERER_KINDS = ("builtin", "gl")
ENV_VAR = "EYEHAND_RENDERER"
QUEUE_TRIANGLES = 16384
"""Screen triangles a builtin renderer's queue holds at first; a frame that queues more is drawn
again with a queue twice as long (kept), so the queue grows with the views, not the scene."""


class RendererUnavailable(RuntimeError):
    """A backend cannot start on this machine; the message names what to install."""


def world2eye_from(eye2world: np.ndarray) -> np.ndarray:
    R = eye2world[:3, :3]
    W = np.eye(4)
    W[:3, :3] = R.T
    W[:3, 3] = -R.T @ eye2world[:3, 3]
    return W


def _check_out(out, camera: Camera):
    if out is None:
        return (np.empty(camera.shape, dtype=np.int32), np.empty(camera.shape, dtype=np.float32))
    ids, depth = out
    for name, a, dt in (("out[0] (ids)", ids, np.int32), ("out[1] (depth)", depth, np.float32)):
        if not isinstance(a, np.ndarray) or a.dtype != dt or a.shape != camera.shape or not a.flags.c_contiguous:
            raise ValueError(
                f"{name} must be a C-contiguous {np.dtype(dt)} array of shape "
                f"{camera.shape}, got {getattr(a, 'dtype', type(a))} "
                f"{getattr(a, 'shape', '')}"
            )
    return ids, depth


class BuiltinRenderer:
    """The numba rasteriser (see :mod:`eyehand.vision.raster` for the exact rules).

    One object per render thread: scratch buffers (one object's vertices, a triangle queue that
    grows with the views) are preallocated and reused; the scene's packed geometry is built once per geometry
    version and shared by every renderer (:func:`eyehand.vision.lod.render_geometry`);
    ``render(..., out=)`` writes into caller arrays so a steady-state frame allocates nothing large.
    """

    kind = "builtin"

    def __init__(self, camera: Camera | None = None, lod: bool = False, occlusion: bool = True) -> None:
        from . import raster  # numba kernels load with the backend

        self._raster = raster
        self.camera = Camera() if camera is None else camera
        if not isinstance(self.camera, Camera):
            raise ValueError(f"camera must be a Camera, got {camera!r}")  # noqa: TRY004 (project rule)
        if not isinstance(lod, bool):
            raise ValueError(f"lod must be True or False, got {lod!r}")  # noqa: TRY004 (project rule)
        self.lod = lod
        """Level of detail: small objects coarse, far ones as boxes, sub-pixel ones not drawn
        (see raster.LOD_MID_PX, LOD_PX, CULL_PX)."""
        if not isinstance(occlusion, bool):
            raise ValueError(f"occlusion must be True or False, got {occlusion!r}")  # noqa: TRY004 (project rule)
        self.occlusion = occlusion
        """Exact occlusion culling: objects certainly hidden behind what is already drawn are
        skipped (the same image bit for bit; raster.OCCLUSION_MARGIN). False: none skipped. Read
        when the renderer is made."""
        c = self.camera
        self._cam = np.array(
            [
                c.fx,
                c.fy,
                c.cx,
                c.cy,
                c.near,
                c.far,
                raster.LOD_PX if lod else 0.0,
                raster.CULL_PX if lod else 0.0,
                raster.LOD_MID_PX if lod else 0.0,
                1.0 if occlusion else 0.0,
                raster.OCCLUSION_MARGIN,
                raster.FLUSH_TRIANGLES,
            ]
        )
        self._counts = np.zeros(4, dtype=np.int64)
        self.objects_hidden = 0
        """Objects skipped in the last frame as certainly hidden (occlusion culling)."""
        self._poly = np.zeros((2, 16, 3))
        self._w2e = np.eye(4)
        self._nv = -1
        self._TI: np.ndarray | None = None  # triangle queue scratch, made by _prepare
        self._TF: np.ndarray | None = None
        self._version = None
        self._scene = None
        self.objects_drawn = 0
        """Objects drawn in the last frame (survivors of frustum, size and occlusion culling: the
        objects skipped as hidden are counted in ``objects_hidden``, not here)."""
        self.objects_coarse = 0
        """Of those, objects drawn as their bounding box (level of detail)."""
        self.objects_mid = 0
        """Of those, objects drawn with their coarse mesh (level of detail)."""

    def _prepare(self, scene) -> None:
        g = render_geometry(scene)
        self._V = g["V"]
        self._F = g["F"]
        self._slots = g["slots"]
        self._spheres = g["spheres"]
        self._planes = g["planes"]
        nv = max(int(g["max_object_vertices"]), 16)
        if nv > self._nv:
            self._PF = np.zeros((nv, 6))
            self._PI = np.zeros((nv, 3), dtype=np.int64)
            self._nv = nv
        if self._TI is None:
            self._TI = np.zeros((QUEUE_TRIANGLES, 7), dtype=np.int64)
            self._TF = np.zeros((QUEUE_TRIANGLES, 9))
        self._marks = np.zeros((len(g["slots"]) + 63) // 64, dtype=np.int64)
        self._version = g["version"]
        self._scene = scene
        self._excluded = None
        self._excl = np.zeros(0, dtype=np.int64)
        self._excl_cache: dict[tuple, np.ndarray] = {}  # exclusion -> slots, this geometry version

    def render(self, scene, eye2world, exclude_ids=(), out=None):
        """Render ``scene`` from ``eye2world`` (4, 4); return ``(ids, depth)``.

        Parameters
        ----------
        scene : Scene
        eye2world : (4, 4) float64 view frame to world
        exclude_ids : iterable of int, objects not drawn (e.g. the agent's own head)
        out : optional ``(ids (H, W) int32, depth (H, W) float32)`` to write into

        Returns
        -------
        ids : (H, W) int32, 0 = background, row 0 = top
        depth : (H, W) float32, metres along the view axis, +inf on background
        """
        T = np.asarray(eye2world, dtype=np.float64)
        if T.shape != (4, 4):
            raise ValueError(f"eye2world must have shape (4, 4), got {T.shape}")
        bad = self._raster.world2eye_checked(T, self._w2e)
        if bad:
            check_rigid_transform("eye2world", T)  # raises with the message
            raise ValueError(f"eye2world must be a rigid transform, got {T.tolist()}")
        ids, depth = _check_out(out, self.camera)
        if scene is not self._scene or scene.geometry_version != self._version:
            self._prepare(scene)
        excl = exclude_ids if type(exclude_ids) is tuple else tuple(exclude_ids)
        if excl != self._excluded:
            slots = self._excl_cache.get(excl)
            if slots is None:
                slots = np.flatnonzero(scene.slot_mask(excl)).astype(np.int64)
                if len(self._excl_cache) < 4096:  # one per agent's head, kept per geometry version
                    self._excl_cache[excl] = slots
            self._excl = slots
            self._excluded = excl
        ix = scene.spatial_index()
        while True:
            n = self._raster.render_kernel(
                self._V,
                self._F,
                self._slots,
                self._spheres,
                scene.poses,
                self._w2e,
                self._cam,
                ids,
                depth,
                self._PF,
                self._PI,
                self._poly,
                self._TI,
                self._TF,
                ix["cells"],
                ix["cell_start"],
                ix["members"],
                ix["spheres"],
                self._marks,
                self._excl,
                self._counts,
                self._planes,
            )
            if n >= 0:
                break
            self._marks[:] = 0  # the kernel stopped half way through the candidates
            self._TI = np.zeros((2 * len(self._TI), 7), dtype=np.int64)  # grown for good
            self._TF = np.zeros((len(self._TI), 9))
        self.objects_drawn = n
        self.objects_coarse = int(self._counts[1])
        self.objects_mid = int(self._counts[2])
        self.objects_hidden = int(self._counts[3])
        return ids, depth

    def close(self) -> None:
        pass


def make_renderer(kind: str | None = None, camera: Camera | None = None, lod: bool = False, occlusion: bool = True):
    """A renderer of the chosen backend.

    Parameters
    ----------
    kind : ``"builtin"``, ``"gl"`` or None (then ``$EYEHAND_RENDERER``, else ``"builtin"``)
    camera : Camera (default ``Camera()``: 128 x 128, 120 x 90 deg)
    lod : level of detail and size culling of the builtin backend (small objects drawn with a
        coarse mesh, smaller ones as their bounding box, sub-pixel ones not at all; see
        :mod:`eyehand.vision.raster` and :mod:`eyehand.vision.lod`). Off by default: every
        object in the frustum at full detail, the exact rules. The world's
        peripheral eye turns it on. The gl backend always draws full detail.
    occlusion : exact occlusion culling of the builtin backend (the same image; default on;
        False draws every candidate). The gl backend's depth test needs none.

    Raises
    ------
    ValueError
        For an unknown kind (from the argument or the environment variable).
    RendererUnavailable
        When ``"gl"`` is asked for and no context can be made; the message names the package.
    """
    source = "kind"
    if kind is None:
        kind = os.environ.get(ENV_VAR, "").strip() or "builtin"
        source = f"${ENV_VAR}" if os.environ.get(ENV_VAR, "").strip() else "kind"
    if kind not in RENDERER_KINDS:
        raise ValueError(f"{source} must be one of {RENDERER_KINDS}, got {kind!r}")
    camera = Camera() if camera is None else camera
    if not isinstance(occlusion, bool):
        raise ValueError(f"occlusion must be True or False, got {occlusion!r}")  # noqa: TRY004 (project rule)
    if kind == "builtin":
        return BuiltinRenderer(camera, lod=lod, occlusion=occlusion)
    from .gl import GLRenderer

    return GLRenderer(camera)
