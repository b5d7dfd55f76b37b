"""The box scan (docs/model.md#synthetic-vision): per id, pixel count, image box and depth range.

For every id present in the id image the kernel collects the pixel count, the minimum and
maximum column ``x`` and row ``y``, and the minimum and maximum depth. The box centre::

    u_c = (x_min + x_max + 1) / 2,   v_c = (y_min + y_max + 1) / 2,   d_c = (d_min + d_max) / 2

(continuous image coordinates, so a one-pixel box is centred on that pixel's centre) is
unprojected along the ray through (u_c, v_c) to view-axis depth ``d_c`` and turned into
(azimuth, elevation, distance). Only front surfaces are in the depth buffer, so ``d_c`` is nearer
than the object's centre for a solid object, the more so the deeper its visible front is; a
partly hidden object has a truncated box, so its estimate is worse (both kept, as the paper asks).
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numba
import numpy as np

from ..validate import check_int
from .camera import Camera
from .observation import Observation

DEFAULT_MIN_PIXELS = 2
"""Ids covering fewer pixels are specks (border leaks, far objects) and give no observation."""

# Estimate quality (docs/vision.md#estimate-quality). A side of an object's image box is *cut*
# when the box touches the image border there, or when pixels of a nearer surface border the
# object's pixels within COVER_TOLERANCE_PX of that side: the true silhouette may go on behind.
BORDER_LEFT, BORDER_RIGHT, BORDER_TOP, BORDER_BOTTOM = 1, 2, 4, 8
COVER_LEFT, COVER_RIGHT, COVER_TOP, COVER_BOTTOM = 16, 32, 64, 128
CUT_X = BORDER_LEFT | BORDER_RIGHT | COVER_LEFT | COVER_RIGHT
CUT_Z = BORDER_TOP | BORDER_BOTTOM | COVER_TOP | COVER_BOTTOM
COVER_DEPTH_MARGIN_M = 0.01
"""A neighbour pixel covers the object when it is nearer by more than this (m): an object resting
on another (a glass on a table) touches it at nearly the same depth and does not cut it."""
COVER_TOLERANCE_PX = 1
EXTENT_FRACTION = 0.1
"""Design default: the box centre of a whole silhouette is off the object's centre by up to about
a tenth of its visible size (perspective, the front surface only), in every direction."""


@numba.njit(cache=True, nogil=True)
def scan_kernel(ids, depth, keys, tab, out_ids, out_box, out_depth, out_cut, margin):
    """Collect per-id statistics.

    Parameters
    ----------
    ids : (H, W) int32, 0 = background
    depth : (H, W) float32, metres along the view axis
    keys : (C,) int32 hash table keys, all 0 on entry and on return; C a power of two
    tab : (C,) int32 scratch (row of the id in the outputs)
    out_ids : (C // 2,) int32; out_box : (C // 2, 5) int64 (count, x_min, x_max, y_min, y_max);
    out_depth : (C // 2, 2) float64 (d_min, d_max)
    out_cut : (C // 2, 6) int64: the extreme columns/rows of the id's pixels whose neighbour is a
        nearer surface of another id (by more than ``margin`` m): (min x of those with the cover on
        their left, max x of those with it on their right, min y with it above, max y with it
        below; W or H or -1 when none), then the outline pixels (a 4-neighbour is another id or
        outside the image) and how many of them are cut (by the image border or a nearer surface)
    margin : float, metres

    Returns
    -------
    int
        Number of distinct ids n (rows 0..n-1 of the outputs, in raster order of first
        appearance), or -1 if the table is too small (call again with a larger one).
    """
    H, W = ids.shape
    C = keys.shape[0]
    mask = C - 1
    limit = C // 2
    n = 0
    last = 0
    row = -1
    overflow = False
    for y in range(H):
        for x in range(W):
            oid = ids[y, x]
            if oid == 0:
                continue
            if oid != last:
                h = (oid * 0x9E3779B1) & mask
                while True:
                    k = keys[h]
                    if k == oid:
                        row = tab[h]
                        break
                    if k == 0:
                        if n >= limit:
                            overflow = True
                            break
                        keys[h] = oid
                        tab[h] = n
                        row = n
                        out_ids[n] = oid
                        out_box[n, 0] = 0
                        out_box[n, 1] = x
                        out_box[n, 2] = x
                        out_box[n, 3] = y
                        out_box[n, 4] = y
                        out_depth[n, 0] = np.inf
                        out_depth[n, 1] = -np.inf
                        out_cut[n, 0] = W
                        out_cut[n, 1] = -1
                        out_cut[n, 2] = H
                        out_cut[n, 3] = -1
                        out_cut[n, 4] = 0
                        out_cut[n, 5] = 0
                        n += 1
                        break
                    h = (h + 1) & mask
                if overflow:
                    break
                last = oid
            d = depth[y, x]
            out_box[row, 0] += 1
            out_box[row, 1] = min(out_box[row, 1], x)
            out_box[row, 2] = max(out_box[row, 2], x)
            # rows are visited in order: y_min is the row of first appearance
            out_box[row, 4] = max(out_box[row, 4], y)
            out_depth[row, 0] = min(out_depth[row, 0], d)
            out_depth[row, 1] = max(out_depth[row, 1], d)
            # the outline: where a 4-neighbour is another id (most pixels are inside: 4 reads)
            edge = False
            cut = False
            if x == 0 or x == W - 1 or y == 0 or y == H - 1:
                edge = True
                cut = True
            front = d - margin
            if x > 0 and ids[y, x - 1] != oid:
                edge = True
                if ids[y, x - 1] != 0 and depth[y, x - 1] < front:
                    cut = True
                    out_cut[row, 0] = min(out_cut[row, 0], x)
            if x < W - 1 and ids[y, x + 1] != oid:
                edge = True
                if ids[y, x + 1] != 0 and depth[y, x + 1] < front:
                    cut = True
                    out_cut[row, 1] = max(out_cut[row, 1], x)
            if y > 0 and ids[y - 1, x] != oid:
                edge = True
                if ids[y - 1, x] != 0 and depth[y - 1, x] < front:
                    cut = True
                    out_cut[row, 2] = min(out_cut[row, 2], y)
            if y < H - 1 and ids[y + 1, x] != oid:
                edge = True
                if ids[y + 1, x] != 0 and depth[y + 1, x] < front:
                    cut = True
                    out_cut[row, 3] = max(out_cut[row, 3], y)
            if edge:
                out_cut[row, 4] += 1
                if cut:
                    out_cut[row, 5] += 1
        if overflow:
            break
    # leave the table empty for the next call (C int32 stores, about a microsecond)
    for h in range(C):
        keys[h] = 0
    return -1 if overflow else n


class Scanner:
    """Preallocated scratch for :func:`scan_kernel` (one per agent or renderer, reusable).

    ``capacity`` is the number of distinct ids handled without regrowing (it doubles on demand).
    """

    def __init__(self, capacity: int = 1024) -> None:
        self._alloc(int(capacity))

    def _alloc(self, capacity: int) -> None:
        c = 1
        while c < 2 * capacity:
            c *= 2
        self.keys = np.zeros(c, dtype=np.int32)
        self.tab = np.zeros(c, dtype=np.int32)
        self.out_ids = np.zeros(c // 2, dtype=np.int32)
        self.out_box = np.zeros((c // 2, 5), dtype=np.int64)
        self.out_depth = np.zeros((c // 2, 2), dtype=np.float64)
        self.out_cut = np.zeros((c // 2, 6), dtype=np.int64)
        self._prm = np.array([COVER_DEPTH_MARGIN_M, 1.0, 1.0, 0.0, 0.0, COVER_TOLERANCE_PX, EXTENT_FRACTION, 0.0])

    def boxes(self, ids: np.ndarray, depth: np.ndarray):
        """Per-id stats: ``(ids (n,), box (n, 5) [count, x_min, x_max, y_min, y_max],
        depth (n, 2) [d_min, d_max])``, sorted by id (views into scratch: copy to keep)."""
        return self.boxes_and_cuts(ids, depth)[:3]

    def boxes_and_cuts(self, ids: np.ndarray, depth: np.ndarray, margin: float = COVER_DEPTH_MARGIN_M):
        """As :meth:`boxes`, plus the (n, 6) cut statistics of :func:`scan_kernel`, same order."""
        _check_images(ids, depth)
        while True:
            n = scan_kernel(
                ids, depth, self.keys, self.tab, self.out_ids, self.out_box, self.out_depth, self.out_cut, float(margin)
            )
            if n >= 0:
                break
            self._alloc(len(self.out_ids) * 2)
        order = np.argsort(self.out_ids[:n], kind="stable")
        return (self.out_ids[:n][order], self.out_box[:n][order], self.out_depth[:n][order], self.out_cut[:n][order])

    def look(
        self, ids: np.ndarray, depth: np.ndarray, camera: Camera, time: float, min_pixels: int = DEFAULT_MIN_PIXELS
    ):
        """One look's :class:`ObservationTable` (with the estimate quality) and every id's
        :class:`PixelCounts`, from one numba call (the same numbers as :meth:`boxes_and_cuts`
        then :func:`observation_table`).

        Raises
        ------
        ValueError
            For images that are not (H, W) int32 / float32 of the camera's size, a non-finite
            ``time`` or ``min_pixels`` not an integer >= 1; TypeError for a ``camera`` that is not
            a :class:`Camera`.
        """
        _check_images(ids, depth)
        if not isinstance(camera, Camera):
            raise TypeError(f"camera must be an eyehand Camera, got {camera!r}")
        if ids.shape != (camera.height, camera.width):
            raise ValueError(
                f"the images are {ids.shape[1]} x {ids.shape[0]} but the camera is {camera.width} x {camera.height}"
            )
        min_pixels = _check_min_pixels(min_pixels)
        if isinstance(time, bool) or not isinstance(time, (int, float, np.integer, np.floating)):
            raise ValueError(f"time must be a finite number, got {time!r}")
        time = float(time)
        if not math.isfinite(time):
            raise ValueError(f"time must be finite, got {time!r}")
        prm = self._prm
        prm[1] = camera.fx
        prm[2] = camera.fy
        prm[3] = camera.cx
        prm[4] = camera.cy
        while True:
            n, all_ids, all_counts, oids, box, dep, sph, flags, seen, sigma = look_kernel(
                ids,
                depth,
                self.keys,
                self.tab,
                self.out_ids,
                self.out_box,
                self.out_depth,
                self.out_cut,
                prm,
                min_pixels,
            )
            if n >= 0:
                break
            self._alloc(len(self.out_ids) * 2)
        table = ObservationTable(
            oids,
            sph,
            box[:, 0],
            time,
            box=box,
            depth_range=dep,
            focal=(camera.fx, camera.fy),
            cut=flags,
            outline_seen=seen,
            sigma=sigma,
        )
        return table, PixelCounts(all_ids, all_counts)


def _check_images(ids, depth) -> None:
    if not isinstance(ids, np.ndarray) or ids.dtype != np.int32 or ids.ndim != 2:
        raise ValueError(
            f"ids must be an (H, W) int32 array, got {getattr(ids, 'dtype', type(ids))} {getattr(ids, 'shape', '')}"
        )
    if not isinstance(depth, np.ndarray) or depth.dtype != np.float32 or depth.shape != ids.shape:
        raise ValueError(
            f"depth must be a float32 array of shape {ids.shape}, got "
            f"{getattr(depth, 'dtype', type(depth))} {getattr(depth, 'shape', '')}"
        )


def box_centers_in_view(box: np.ndarray, dep: np.ndarray, camera: Camera) -> np.ndarray:
    """(n, 5) boxes and (n, 2) depth ranges -> (n, 3) box centres in the view frame, metres."""
    u_c = 0.5 * (box[:, 1] + box[:, 2] + 1.0)
    v_c = 0.5 * (box[:, 3] + box[:, 4] + 1.0)
    d_c = 0.5 * (dep[:, 0] + dep[:, 1])
    return camera.unproject(u_c, v_c, d_c)


@numba.njit(cache=True)
def spherical_of_boxes(box, dep, fx, fy, cx, cy, out):
    """Box centres -> (distance, azimuth, elevation) rows of ``out`` (n, 3), view frame."""
    for r in range(box.shape[0]):
        d = 0.5 * (dep[r, 0] + dep[r, 1])
        x = d * (0.5 * (box[r, 1] + box[r, 2] + 1.0) - cx) / fx
        z = d * (cy - 0.5 * (box[r, 3] + box[r, 4] + 1.0)) / fy
        h = math.hypot(x, d)
        out[r, 0] = math.sqrt(x * x + d * d + z * z)
        out[r, 1] = math.atan2(x, d)
        out[r, 2] = math.atan2(z, h)


@numba.njit(cache=True)
def quality_of_boxes(box, dep, cut, width, height, fx, fy, tol, k, flags, seen, sigma):
    """Estimate quality of each box: cut flags, outline seen, view-frame sigmas (rows of the
    outputs ``flags`` (n,) int64, ``seen`` (n,) float64, ``sigma`` (n, 3) float64 (x, y, z), m)."""
    for r in range(box.shape[0]):
        x0, x1, y0, y1 = box[r, 1], box[r, 2], box[r, 3], box[r, 4]
        f = 0
        if x0 == 0:
            f |= BORDER_LEFT
        if x1 == width - 1:
            f |= BORDER_RIGHT
        if y0 == 0:
            f |= BORDER_TOP
        if y1 == height - 1:
            f |= BORDER_BOTTOM
        if cut[r, 0] <= x0 + tol:
            f |= COVER_LEFT
        if cut[r, 1] >= x1 - tol:
            f |= COVER_RIGHT
        if cut[r, 2] <= y0 + tol:
            f |= COVER_TOP
        if cut[r, 3] >= y1 - tol:
            f |= COVER_BOTTOM
        flags[r] = f
        seen[r] = 1.0 - cut[r, 5] / cut[r, 4] if cut[r, 4] > 0 else 1.0
        d = 0.5 * (dep[r, 0] + dep[r, 1])
        w = (x1 - x0 + 1) * d / fx
        h = (y1 - y0 + 1) * d / fy
        span = dep[r, 1] - dep[r, 0]
        sx = 0.5 * d / fx + k * w
        sz = 0.5 * d / fy + k * h
        sy = k * max(w, h) + 0.5 * span
        # a cut side: the centre along that axis is known only to within the visible size (the
        # hidden part may be as large again); a cut also truncates the depth range
        if f & CUT_X:
            sx += w
        if f & CUT_Z:
            sz += h
        if f:
            sy += max(span, max(w, h))
        sigma[r, 0] = sx
        sigma[r, 1] = sy
        sigma[r, 2] = sz


@numba.njit(cache=True, nogil=True)
def look_kernel(ids, depth, keys, tab, out_ids, out_box, out_depth, out_cut, prm, min_pixels):
    """One look's scan and packaging in one call: :func:`scan_kernel`, the rows sorted by id,
    the speck filter, :func:`spherical_of_boxes` and :func:`quality_of_boxes` (the same
    arithmetic as the separate steps, so the same bits).

    ``prm`` (8,) float64: margin, fx, fy, cx, cy, cover tolerance (px), extent fraction, unused.
    Returns ``n`` (-1: the table is too small, the other outputs empty), then every id's
    ``all_ids`` (n,) int64 and ``all_counts`` (n,) int64 in increasing id order, then the rows of
    the ids of at least ``min_pixels`` pixels: ``oids`` (m,) int64, ``box`` (m, 5) int64,
    ``dep`` (m, 2) float64, ``sph`` (m, 3), ``flags`` (m,) int64, ``seen`` (m,), ``sigma`` (m, 3).
    """
    H, W = ids.shape
    n = scan_kernel(ids, depth, keys, tab, out_ids, out_box, out_depth, out_cut, prm[0])
    nn = max(n, 0)
    order = np.argsort(out_ids[:nn])  # ids are distinct: any sort gives the stable order
    all_ids = np.empty(nn, dtype=np.int64)
    all_counts = np.empty(nn, dtype=np.int64)
    m = 0
    for r in range(nn):
        q = order[r]
        all_ids[r] = out_ids[q]
        c = out_box[q, 0]
        all_counts[r] = c
        if c >= min_pixels:
            m += 1
    oids = np.empty(m, dtype=np.int64)
    box = np.empty((m, 5), dtype=np.int64)
    dep = np.empty((m, 2), dtype=np.float64)
    cut = np.empty((m, 6), dtype=np.int64)
    k = 0
    for r in range(nn):
        q = order[r]
        if out_box[q, 0] < min_pixels:
            continue
        oids[k] = out_ids[q]
        for c in range(5):
            box[k, c] = out_box[q, c]
        dep[k, 0] = out_depth[q, 0]
        dep[k, 1] = out_depth[q, 1]
        for c in range(6):
            cut[k, c] = out_cut[q, c]
        k += 1
    sph = np.empty((m, 3))
    flags = np.zeros(m, dtype=np.int64)
    seen = np.ones(m)
    sigma = np.zeros((m, 3))
    spherical_of_boxes(box, dep, prm[1], prm[2], prm[3], prm[4], sph)
    quality_of_boxes(box, dep, cut, W, H, prm[1], prm[2], np.int64(prm[5]), prm[6], flags, seen, sigma)
    return n, all_ids, all_counts, oids, box, dep, sph, flags, seen, sigma


class PixelCounts(Mapping):
    """Every id's pixel count in one look, read as a ``dict[int, int]`` (built on first use:
    most looks are never asked)."""

    __slots__ = ("_counts", "_dict", "_ids")

    def __init__(self, ids: np.ndarray, counts: np.ndarray) -> None:
        self._ids = ids
        self._counts = counts
        self._dict: dict[int, int] | None = None

    def _d(self) -> dict[int, int]:
        d = self._dict
        if d is None:
            d = self._dict = dict(zip(self._ids.tolist(), self._counts.tolist()))
        return d

    def __getitem__(self, object_id) -> int:
        return self._d()[object_id]

    def get(self, object_id, default=None):
        return self._d().get(object_id, default)

    def __contains__(self, object_id) -> bool:
        return object_id in self._d()

    def __iter__(self):
        return iter(self._d())

    def __len__(self) -> int:
        return len(self._ids)

    def __eq__(self, other) -> bool:
        return self._d() == other

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        return f"PixelCounts({self._d()!r})"


class ObservationTable(Mapping):
    """The observations of one look as arrays, read as a ``dict[int, Observation]``.

    ``ids`` (n,) int64, ``sph`` (n, 3) float64 rows of (distance, azimuth, elevation) in the view
    frame, ``pixels`` (n,) int64, ``time``; the estimate quality ``cut`` (n,) int64 flags (the
    ``BORDER_*`` / ``COVER_*`` bits), ``outline_seen`` (n,) and ``sigma`` (n, 3) view-frame
    standard deviations (x, y, z) of the box-centre estimate, m (None: not recorded, exact).
    ``Observation`` objects are built only for the ids asked for (a crowd look holds hundreds of
    body segments; memory reads the arrays).
    """

    __slots__ = (
        "_cache",
        "_row",
        "box",
        "cut",
        "depth_range",
        "focal",
        "ids",
        "outline_seen",
        "pixels",
        "sigma",
        "sph",
        "time",
    )

    def __init__(
        self,
        ids,
        sph,
        pixels,
        time: float,
        box=None,
        depth_range=None,
        focal=None,
        cut=None,
        outline_seen=None,
        sigma=None,
    ):
        self.ids = ids
        self.sph = sph
        self.pixels = pixels
        self.time = float(time)
        self.box = box  # (n, 5) int64: count, x_min, x_max, y_min, y_max (pixels), or None
        self.depth_range = depth_range  # (n, 2): d_min, d_max (m), or None
        self.focal = focal  # (fx, fy) pixels, or None
        self.cut = cut
        self.outline_seen = outline_seen
        self.sigma = sigma
        self._row: dict[int, int] | None = None
        self._cache: dict = {}

    def extent_m(self, object_id) -> tuple[float, float] | None:
        """The visible (width, height) of an object, m: its image box at the depth of its nearest
        pixel (what the agent's own eye says of its size; None when not seen or not recorded)."""
        if self.box is None or object_id not in self:
            return None
        r = self._rows()[object_id]
        b, d = self.box[r], float(self.depth_range[r, 0])
        fx, fy = self.focal
        return (float(b[2] - b[1] + 1) * d / fx, float(b[4] - b[3] + 1) * d / fy)

    def _rows(self) -> dict[int, int]:
        if self._row is None:
            self._row = {int(i): r for r, i in enumerate(self.ids.tolist())}
        return self._row

    def __getitem__(self, object_id) -> Observation:
        o = self._cache.get(object_id)
        if o is None:
            r = self._rows()[object_id]  # KeyError for an id not seen, as a dict
            s = self.sph[r]
            if self.cut is None:
                o = Observation(int(self.ids[r]), float(s[1]), float(s[2]), float(s[0]), self.time, int(self.pixels[r]))
            else:
                o = Observation(
                    int(self.ids[r]),
                    float(s[1]),
                    float(s[2]),
                    float(s[0]),
                    self.time,
                    int(self.pixels[r]),
                    int(self.cut[r]),
                    float(self.outline_seen[r]),
                    tuple(float(v) for v in self.sigma[r]),
                )
            self._cache[object_id] = o
        return o

    def get(self, object_id, default=None):
        try:
            return self[object_id]
        except (KeyError, TypeError):
            return default

    def __contains__(self, object_id) -> bool:
        try:
            return object_id in self._rows()
        except TypeError:
            return False

    def __iter__(self):
        return iter(self.ids.tolist())

    def __len__(self) -> int:
        return len(self.ids)

    def __repr__(self) -> str:
        return f"ObservationTable({len(self)} observations at t={self.time})"


def _quality(box, dep, cut, camera: Camera):
    n = len(box)
    flags = np.zeros(n, dtype=np.int64)
    seen = np.ones(n)
    sigma = np.zeros((n, 3))
    if n:
        quality_of_boxes(
            box,
            dep,
            cut,
            camera.width,
            camera.height,
            camera.fx,
            camera.fy,
            COVER_TOLERANCE_PX,
            EXTENT_FRACTION,
            flags,
            seen,
            sigma,
        )
    return flags, seen, sigma


def observation_table(
    oids, box, dep, camera: Camera, time: float, min_pixels: int = DEFAULT_MIN_PIXELS, cut=None
) -> ObservationTable:
    """Like :func:`observations_from_boxes`, as an :class:`ObservationTable` (lazy objects).
    With ``cut`` (the (n, 6) statistics of :meth:`Scanner.boxes_and_cuts`) it carries the
    estimate quality too."""
    keep = box[:, 0] >= min_pixels
    if not keep.all():
        oids, box, dep = oids[keep], box[keep], dep[keep]
        if cut is not None:
            cut = cut[keep]
    sph = np.empty((len(oids), 3))
    if len(oids):
        spherical_of_boxes(box, dep, camera.fx, camera.fy, camera.cx, camera.cy, sph)
    q = (None, None, None) if cut is None else _quality(box, dep, cut, camera)
    return ObservationTable(
        np.asarray(oids, dtype=np.int64),
        sph,
        np.asarray(box[:, 0], dtype=np.int64),
        time,
        box=box,
        depth_range=dep,
        focal=(camera.fx, camera.fy),
        cut=q[0],
        outline_seen=q[1],
        sigma=q[2],
    )


def observations_from_boxes(
    oids, box, dep, camera: Camera, time: float, min_pixels: int = DEFAULT_MIN_PIXELS, cut=None
) -> dict[int, Observation]:
    """Observations for the ids covering at least ``min_pixels`` pixels (same numbers as
    ``spherical_from_cartesian(box_centers_in_view(...))``, computed in one numba pass); with
    ``cut`` (from :meth:`Scanner.boxes_and_cuts`) they carry the estimate quality."""
    keep = box[:, 0] >= min_pixels
    if not keep.all():
        oids, box, dep = oids[keep], box[keep], dep[keep]
        if cut is not None:
            cut = cut[keep]
    if len(oids) == 0:
        return {}
    sph = np.empty((len(oids), 3))
    spherical_of_boxes(box, dep, camera.fx, camera.fy, camera.cx, camera.cy, sph)
    t = float(time)
    if cut is not None:
        flags, seen, sigma = _quality(box, dep, cut, camera)
        return {
            i: Observation(i, s[1], s[2], s[0], t, c, f, o, tuple(g))
            for i, s, c, f, o, g in zip(
                oids.tolist(), sph.tolist(), box[:, 0].tolist(), flags.tolist(), seen.tolist(), sigma.tolist()
            )
        }
    if _FAST_NEW:
        new, s0, s1, s2, s3, s4, s5, s6, s7, s8 = _FAST_NEW
        out = {}
        for i, s, c in zip(oids.tolist(), sph.tolist(), box[:, 0].tolist()):
            o = new(Observation)
            s0(o, i)
            s1(o, s[1])
            s2(o, s[2])
            s3(o, s[0])
            s4(o, t)
            s5(o, c)
            s6(o, 0)  # no quality recorded: the defaults
            s7(o, 1.0)
            s8(o, _EXACT)
            out[i] = o
        return out
    return {
        i: Observation(i, s[1], s[2], s[0], t, c) for i, s, c in zip(oids.tolist(), sph.tolist(), box[:, 0].tolist())
    }


def _fast_constructor():
    """Slot setters that build an Observation without the frozen-dataclass ``__init__``.

    The frozen ``__init__`` routes every field through ``object.__setattr__``; with dozens of
    observations per frame that is a third of the frame time. Used only while Observation is a
    plain slotted dataclass with exactly these fields and no ``__post_init__`` (checked here, so
    a future validating ``__post_init__`` switches this off and the normal constructor runs).
    """
    names = (
        "object_id",
        "azimuth",
        "elevation",
        "distance",
        "time",
        "pixel_count",
        "cut",
        "outline_seen",
        "sigma_in_view",
    )
    try:
        if getattr(Observation, "__slots__", None) != names or hasattr(Observation, "__post_init__"):
            return None
        setters = tuple(Observation.__dict__[n].__set__ for n in names)
    except (KeyError, AttributeError):
        return None
    return (object.__new__,) + setters


_FAST_NEW = _fast_constructor()


_EXACT = (0.0, 0.0, 0.0)


def _check_min_pixels(min_pixels) -> int:
    return check_int("min_pixels", min_pixels, minimum=1)


def scan(
    ids: np.ndarray,
    depth: np.ndarray,
    camera: Camera,
    time: float,
    min_pixels: int = DEFAULT_MIN_PIXELS,
    scanner: Scanner | None = None,
) -> dict[int, Observation]:
    """Scan an id image and its depth image into observations.

    Parameters
    ----------
    ids : (H, W) int32 id image (0 = background, row 0 = top)
    depth : (H, W) float32 view-axis depth, metres (+inf on background)
    camera : Camera that took the images (its size must match)
    time : float, seconds (simulation clock) stamped on every observation
    min_pixels : int >= 1, ids with fewer pixels are ignored (default 2)
    scanner : optional preallocated :class:`Scanner`

    Returns
    -------
    dict[int, Observation]
        Keyed by object id, in increasing id order.
    """
    mp = _check_min_pixels(min_pixels)
    if not isinstance(ids, np.ndarray) or ids.shape != camera.shape:
        raise ValueError(f"ids shape {getattr(ids, 'shape', None)} does not match the camera {camera.shape}")
    t = float(time)
    if not np.isfinite(t):
        raise ValueError(f"time must be finite, got {time!r}")
    oids, box, dep, cut = (scanner or Scanner()).boxes_and_cuts(ids, depth)
    return observations_from_boxes(oids, box, dep, camera, t, mp, cut=cut)
