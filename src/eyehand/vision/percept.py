"""The percept of one vision update, visibility states and place queries.

Visibility states (``VISIBILITY_STATES``), decided by :func:`visibility` for one object:

- ``"visible"``: at least ``min_pixels`` pixels of its id in the image (it has an observation);
- ``"outside_fov"``: none of its bounding points (mesh vertices and bounding-sphere centre) lies
  inside the view frustum (the image and near..far), and no pixel shows it;
- ``"occluded"``: some bounding points are in the field of view, but the depth buffer shows a
  nearer surface of another object at the pixels of at least half of them (and the object has
  fewer than ``min_pixels`` pixels);
- ``"too_small"``: in the field of view, not occluded, but covering fewer than ``min_pixels``
  pixels (too far or too thin for the pixel grid);
- ``"absent"``: the id is not in the scene (removed, or never there).

The object's bounding points are taken at its *current* pose and compared with the percept's
images, so ask right after the percept is made; for a remembered place use
:meth:`Percept.place_in_view` and :meth:`Percept.place_covered`, which need no scene.
"""

from __future__ import annotations

import time as _time
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from ..validate import check_nonnegative, check_point, check_rigid_transform
from .camera import Camera
from .observation import Observation
from .render import world2eye_from
from .scan import DEFAULT_MIN_PIXELS, Scanner, _check_min_pixels

VISIBILITY_STATES = ("visible", "outside_fov", "occluded", "too_small", "absent")


@dataclass(frozen=True, eq=False)
class Percept:
    """What one vision update gave an agent.

    Attributes
    ----------
    time : float
        Simulation time of the capture, seconds.
    eye2world : (4, 4) float64
        View frame at capture time.
    observations : Mapping[int, Observation]
        Ids with at least ``min_pixels`` pixels (an ``ObservationTable``: a read-only mapping
        backed by arrays, from :func:`perceive`).
    ids : (H, W) int32 id image (row 0 = top, 0 = background)
    depth : (H, W) float32 view-axis depth, metres, +inf on background
    camera : Camera
    pixel_counts : Mapping[int, int]
        Every id in the image, specks included (from :func:`perceive`: a read-only mapping
        built into a dict on first use).
    min_pixels : int
    exclude_ids : tuple of int
        Objects not rendered (the agent's own head).
    elapsed_s : float
        Wall-clock seconds of render + scan (``time.perf_counter``); not deterministic, keep it
        out of anything that must be.
    """

    time: float
    eye2world: np.ndarray
    observations: Mapping[int, Observation]
    ids: np.ndarray
    depth: np.ndarray
    camera: Camera
    pixel_counts: Mapping[int, int] = field(default_factory=dict)
    min_pixels: int = DEFAULT_MIN_PIXELS
    exclude_ids: tuple = ()
    elapsed_s: float = 0.0

    @property
    def world2eye(self) -> np.ndarray:
        return world2eye_from(self.eye2world)

    def p_in_view_from_world(self, p_in_world) -> np.ndarray:
        """A world point (3,) in this percept's view frame."""
        p = check_point("p_in_world", p_in_world)
        W = self.world2eye
        return W[:3, :3] @ p + W[:3, 3]

    def _pixel(self, p_in_view) -> tuple[int, int] | None:
        p = check_point("p_in_view", p_in_view)
        if not self.camera.in_view(p)[0]:
            return None
        u, v, _ = self.camera.project(p)
        i = min(int(np.floor(u)), self.camera.width - 1)
        j = min(int(np.floor(v)), self.camera.height - 1)
        return j, i

    def _pixels_of(self, P_in_view):
        """(n,) in-view mask and the (row, column) of the in-view points of (n, 3) view points."""
        P = np.asarray(P_in_view, dtype=np.float64).reshape(-1, 3)
        inside = self.camera.in_view(P)
        if not inside.any():
            return inside, None, None
        uvd = self.camera.project(P[inside])
        i = np.minimum(np.floor(uvd[:, 0]).astype(np.int64), self.camera.width - 1)
        j = np.minimum(np.floor(uvd[:, 1]).astype(np.int64), self.camera.height - 1)
        return inside, j, i

    def places_in_view(self, P_in_view) -> np.ndarray:
        """Batched :meth:`place_in_view`: (n, 3) view-frame points -> (n,) bool."""
        return self._pixels_of(P_in_view)[0]

    def places_covered(self, P_in_view, margin: float = 0.05) -> np.ndarray:
        """Batched :meth:`place_covered` (no ``ignore_ids``): (n, 3) -> (n,) bool."""
        m = check_nonnegative("margin", margin)
        P = np.asarray(P_in_view, dtype=np.float64).reshape(-1, 3)
        inside, j, i = self._pixels_of(P)
        out = np.zeros(len(P), dtype=bool)
        if j is not None:
            ids = self.ids[j, i]
            out[inside] = (ids != 0) & (self.depth[j, i] < P[inside, 1] - m)
        return out

    def place_in_view(self, p_in_view) -> bool:
        """True if the view-frame point (3,) lies inside the frustum (image, near..far)."""
        return self._pixel(p_in_view) is not None

    def depth_at(self, p_in_view) -> float:
        """Depth (metres, +inf for background) at the pixel into which ``p_in_view`` projects;
        NaN is never returned: a point outside the view raises ValueError."""
        px = self._pixel(p_in_view)
        if px is None:
            raise ValueError(f"p_in_view {np.asarray(p_in_view).tolist()} is not in view")
        return float(self.depth[px])

    def id_at(self, p_in_view) -> int:
        """Id at the pixel into which ``p_in_view`` projects (ValueError if not in view)."""
        px = self._pixel(p_in_view)
        if px is None:
            raise ValueError(f"p_in_view {np.asarray(p_in_view).tolist()} is not in view")
        return int(self.ids[px])

    def place_covered(self, p_in_view, margin: float = 0.05, ignore_ids=()) -> bool:
        """Is the view-frame point in view and hidden by a surface nearer than it?

        True when the pixel into which ``p_in_view`` projects shows an id not in ``ignore_ids``
        whose depth is less than the point's view-axis depth minus ``margin`` (metres; the margin
        keeps the remembered object's own front surface from counting as a cover). False when
        the point is out of view (it cannot be covered in an image that does not contain it).
        This is how "occluded" is told from "gone".
        """
        m = check_nonnegative("margin", margin)
        px = self._pixel(p_in_view)
        if px is None:
            return False
        oid = int(self.ids[px])
        if oid == 0 or oid in set(int(i) for i in ignore_ids):
            return False
        return float(self.depth[px]) < float(np.asarray(p_in_view, dtype=float)[1]) - m


def perceive(
    renderer,
    scene,
    eye2world,
    time: float,
    exclude_ids=(),
    min_pixels: int = DEFAULT_MIN_PIXELS,
    scanner: Scanner | None = None,
) -> Percept:
    """Render, scan and package one vision update.

    Parameters
    ----------
    renderer : a renderer from :func:`make_renderer`
    scene : Scene
    eye2world : (4, 4) view frame to world at capture time
    time : float, simulation seconds stamped on the observations
    exclude_ids : objects not drawn (e.g. the agent's own head segments)
    min_pixels : int >= 1, the speck filter
    scanner : optional reusable :class:`Scanner`
    """
    mp = _check_min_pixels(min_pixels)
    t = float(time)
    if not np.isfinite(t):
        raise ValueError(f"time must be finite, got {time!r}")
    T = check_rigid_transform("eye2world", eye2world).copy()
    excl = tuple(int(i) for i in exclude_ids)
    t0 = _time.perf_counter()
    ids, depth = renderer.render(scene, T, excl)
    obs, counts = (scanner or Scanner()).look(ids, depth, renderer.camera, t, mp)
    elapsed = _time.perf_counter() - t0
    return Percept(t, T, obs, ids, depth, renderer.camera, counts, mp, excl, elapsed)


def _bounding_points_in_view(percept: Percept, scene, object_id: int) -> np.ndarray:
    obj = scene.get(object_id)
    T = percept.world2eye @ obj.object2world
    P = np.vstack([obj.mesh.vertices, obj.mesh.center[None]])
    return P @ T[:3, :3].T + T[:3, 3]


def visibility(percept: Percept, scene, object_id: int, min_pixels: int | None = None) -> str:
    """Visibility state of one object in a percept (see the module docstring for the rules).

    Returns one of ``VISIBILITY_STATES``.
    """
    mp = percept.min_pixels if min_pixels is None else _check_min_pixels(min_pixels)
    try:
        oid = int(object_id)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"object_id must be an integer, got {object_id!r}") from exc
    if oid not in scene:
        return "absent"
    count = percept.pixel_counts.get(oid, 0)
    if count >= mp:
        return "visible"
    P = _bounding_points_in_view(percept, scene, oid)
    cam = percept.camera
    inside = cam.in_view(P)
    if not np.any(inside):
        return "too_small" if count > 0 else "outside_fov"
    uvd = cam.project(P[inside])
    i = np.minimum(np.floor(uvd[:, 0]).astype(np.int64), cam.width - 1)
    j = np.minimum(np.floor(uvd[:, 1]).astype(np.int64), cam.height - 1)
    d_img = percept.depth[j, i]
    other = percept.ids[j, i] != oid
    covered = other & (d_img < uvd[:, 2] * (1.0 - 1e-6))
    if np.count_nonzero(covered) * 2 >= len(covered):
        return "occluded"
    return "too_small"


def visibility_all(percept: Percept, scene, min_pixels: int | None = None) -> dict[int, str]:
    """Visibility state of every object in the scene, keyed by id."""
    return {int(o.object_id): visibility(percept, scene, o.object_id, min_pixels) for o in scene.objects}
