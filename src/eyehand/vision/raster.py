"""The builtin renderer: a numba triangle rasteriser writing an id image and a depth image.

Rules (identical on every machine, deterministic):

- Screen positions are snapped to fixed point with 8 sub-pixel bits; coverage is decided by
  integer edge functions evaluated at pixel centres ``(i + 0.5, j + 0.5)`` with the top-left fill
  rule, so triangles sharing an edge neither leave cracks nor cover a pixel twice.
- Depth is ``1 / y`` interpolated linearly in screen space (perspective-correct), tested nearest
  wins; the depth written is the view-axis distance ``y`` in metres (float32). Background pixels
  keep id 0 and depth ``+inf``.
- Objects whose bounding sphere is outside the frustum are skipped (whole cells of the scene's
  spatial index at once); objects whose sphere is fully inside skip all per-triangle clipping
  tests. Candidates are drawn in slot order, so culling never changes which of two surfaces at
  the same depth wins.
- Level of detail (``lod=True``; the world's peripheral eye uses it): an object projecting under
  ``LOD_MID_PX`` pixels is drawn with its coarse mesh (:mod:`eyehand.vision.lod`), one under
  ``LOD_PX`` as its bounding box, one under ``CULL_PX`` not at all.
- Back faces of closed (watertight) meshes are
  culled. Triangles crossing the near plane (or a guard band 8x the image around it) are clipped
  in view space (Sutherland-Hodgman), not dropped. Pixels beyond ``far`` are discarded.
"""

from __future__ import annotations

import math

import numba
import numpy as np

SUB_BITS = 8
SUB = 1 << SUB_BITS
LOD_MID_PX = 6.0
"""Level of detail: an object whose bounding sphere projects to a radius under this many pixels
(and at least ``LOD_PX``) is drawn with its coarse mesh (:mod:`eyehand.vision.lod`: an
icosahedron for a sphere, hexagonal prisms for cylinders and capsules; boxes and loaded meshes
keep their full detail)."""
LOD_PX = 2.0
"""Level of detail: an object whose bounding sphere projects to a radius under this many pixels
is drawn as its object-frame bounding box (12 triangles). docs/vision.md gives the agreement."""
CULL_PX = 1.5
"""An object whose bounding sphere projects to a radius under this many pixels is not drawn: it
covers a few pixel centres at most (the bound is conservative: docs/vision.md gives the
agreement with full detail, measured on ids of at least ``AGREEMENT_MIN_PIXELS``)."""
AGREEMENT_MIN_PIXELS = 6
"""Ids with at least this many pixels at full detail are the ones level of detail must keep
(tests/test_lod.py: at least 99% of them over 200 views of a 1000-agent crowd)."""
SPAN_MIN_WIDTH = 8
"""Triangles whose pixel box is at least this wide are traversed by covered spans per row."""
GUARD = 8.0  # guard band, in half-image widths beyond the image centre
FLUSH_TRIANGLES = 256
"""Occlusion culling: the queue is rasterised (in order) and emptied whenever this many triangles
wait, so the later objects are tested against the image drawn so far."""
OCCLUSION_MARGIN = 1e-5
"""Occlusion culling's relative depth margin (float32 rounding is 6e-8). The rule, exact: the
objects are drawn in slot order as without culling, and an object is skipped only when none of
its fragments can be the final one at its pixel. Why that holds:

- the image drawn so far holds fragments that the un-culled frame draws too; stored depths only
  decrease and a losing fragment lies behind the stored depth up to one float32 step, so the
  final depth of the un-culled frame at a pixel is at most the depth there now times
  ``1 + 2.4e-7``;
- an object whose level drawn needs no clipping (every vertex beyond ``near`` and inside the
  guard band) covers only pixel centres within 1/512 px (the fixed-point snap) of its unsnapped
  triangles, so inside its vertices' image box grown by that; over a triangle ``1/y`` is at most
  its vertices' largest, ``1/y_min``; off the triangle (by the snap) it grows at most by
  ``(1/fx + 1/fy) / (512 c)``, ``c`` the distance from the eye to the face's plane (the gradient
  of ``1/y`` over the image is ``(n_x / fx, -n_z / fy) / c``): each face's ``c`` is checked
  against twice what the room left allows;
- so if ``1/y_min + 2 (1/fx + 1/fy) / (512 c_min) < 1 / (D (1 + margin))``, ``D`` the largest
  depth drawn so far over that pixel box (background: +inf, never hides), no fragment of the
  object is final; skipping objects none of whose fragments is final leaves the image bit for
  bit (a fragment that won and was overwritten later leaves the same state: every fragment that
  lost to it loses without it too, or is overwritten in turn).

The rounding of the rasteriser's plane set-up (relative 1e-16 times the triangle's condition,
which the plane-distance check and the mesh faces' shape keep small) and of the test itself lies
far below the margin; a degenerate or needle face (zero normal row) never passes the check."""

# outcode bits
_NEAR = 1
_GX_P = 2
_GX_N = 4
_GZ_P = 8
_GZ_N = 16
_CLIPMASK = 31
_X_P = 32
_X_N = 64
_Z_P = 128
_Z_N = 256
_FAR = 512
_REJECTMASK = _NEAR | _X_P | _X_N | _Z_P | _Z_N | _FAR


@numba.njit(cache=True, inline="always")
def _outcode(x, y, z, near, far, tx, tz, gx, gz):
    c = 0
    if y < near:
        c |= _NEAR
    if y > far:
        c |= _FAR
    if x > tx * y:
        c |= _X_P
    if x < -tx * y:
        c |= _X_N
    if z > tz * y:
        c |= _Z_P
    if z < -tz * y:
        c |= _Z_N
    if x > gx * y:
        c |= _GX_P
    if x < -gx * y:
        c |= _GX_N
    if z > gz * y:
        c |= _GZ_P
    if z < -gz * y:
        c |= _GZ_N
    return c


@numba.njit(cache=True, inline="always")
def _edge_span(r, sx, lo, hi):
    """The offsets k in lo..hi where one edge's integer function r + sx k stays >= 0."""
    if sx > 0:
        lo = max(lo, -(r // sx))
    elif sx < 0:
        hi = min(hi, r // -sx)
    elif r < 0:
        hi = -1
    return lo, hi


@numba.njit(cache=True, inline="always")
def _raster_tri(X0, Y0, X1, Y1, X2, Y2, u0, v0, iy0, u1, v1, iy1, u2, v2, iy2, oid, W, H, ids, depth, iz_far, iz_near):
    """Rasterise one projected triangle.

    Coverage from the fixed-point positions ``X, Y`` (integer edge functions, top-left rule);
    depth from the unsnapped float positions ``u, v`` and ``1/y`` per vertex, so snapping never
    tilts the depth plane. ``1/y`` is evaluated at each pixel centre from the plane equation (not
    accumulated along the row), so a pixel's value does not depend on how the triangle is
    traversed: narrow boxes test every pixel centre branch-free, wide ones compute each row's
    covered span from the edge functions in integers (exact: the same pixels) and visit only it.
    """
    area = (X1 - X0) * (Y2 - Y0) - (Y1 - Y0) * (X2 - X0)
    if area == 0:
        return
    if area > 0:
        # a back face (front faces of an outward-wound mesh project with negative area, v points
        # down); _emit already dropped the culled ones, so this one is drawn: flip its winding
        X1, Y1, X2, Y2 = X2, Y2, X1, Y1
    xmin = min(X0, X1, X2)
    xmax = max(X0, X1, X2)
    ymin = min(Y0, Y1, Y2)
    ymax = max(Y0, Y1, Y2)
    half = SUB >> 1
    i0 = (xmin - half + SUB - 1) >> SUB_BITS
    i1 = (xmax - half) >> SUB_BITS
    j0 = (ymin - half + SUB - 1) >> SUB_BITS
    j1 = (ymax - half) >> SUB_BITS
    i0 = max(i0, 0)
    j0 = max(j0, 0)
    i1 = min(i1, W - 1)
    j1 = min(j1, H - 1)
    if i0 > i1 or j0 > j1:
        return
    # (0, 1, 2) now has negative signed area: E_ab(p) = (b - a) x (p - a) is negative inside;
    # use E' = -E, positive inside. Edge 0: v1 -> v2, edge 1: v2 -> v0, edge 2: v0 -> v1.
    dx0 = X2 - X1
    dy0 = Y2 - Y1
    dx1 = X0 - X2
    dy1 = Y0 - Y2
    dx2 = X1 - X0
    dy2 = Y1 - Y0
    # gradient of E' is (dy, -dx). Top-left rule with v down: a left edge has the interior on
    # its +u side (dy > 0); a top edge is horizontal with the interior below (dy == 0, dx < 0).
    # Other edges do not own their pixel centres: bias 1 turns E' >= 0 into E' > 0.
    b0 = 0 if (dy0 > 0 or (dy0 == 0 and dx0 < 0)) else 1
    b1 = 0 if (dy1 > 0 or (dy1 == 0 and dx1 < 0)) else 1
    b2 = 0 if (dy2 > 0 or (dy2 == 0 and dx2 < 0)) else 1
    px = (i0 << SUB_BITS) + half
    py = (j0 << SUB_BITS) + half
    r0 = dy0 * (px - X1) - dx0 * (py - Y1) - b0
    r1 = dy1 * (px - X2) - dx1 * (py - Y2) - b1
    r2 = dy2 * (px - X0) - dx2 * (py - Y0) - b2
    sx0 = dy0 * SUB
    sx1 = dy1 * SUB
    sx2 = dy2 * SUB
    sy0 = -dx0 * SUB
    sy1 = -dx1 * SUB
    sy2 = -dx2 * SUB
    # 1/y is affine in (u, v) over a planar triangle: iz = iy0 + A (u - u0) + B (v - v0)
    du1 = u1 - u0
    dv1 = v1 - v0
    du2 = u2 - u0
    dv2 = v2 - v0
    den = du1 * dv2 - dv1 * du2
    if abs(den) > 1e-12:
        inv_den = 1.0 / den
        A = ((iy1 - iy0) * dv2 - (iy2 - iy0) * dv1) * inv_den
        B = ((iy2 - iy0) * du1 - (iy1 - iy0) * du2) * inv_den
    else:
        A = 0.0
        B = 0.0
    # iz at pixel centre (i, j) = c0 + B j + A i, one rounding order for every traversal
    c0 = iy0 + A * (0.5 - u0) + B * (0.5 - v0)
    if i0 == i1 and j0 == j1:
        # one pixel centre in the box (common for far, small triangles): no loops to mispredict
        iz = (c0 + B * j0) + A * i0
        if (r0 | r1 | r2) >= 0 and iz * depth[j0, i0] > 1.0 and iz_far <= iz <= iz_near:
            ids[j0, i0] = oid
            depth[j0, i0] = 1.0 / iz
        return
    last = i1 - i0
    if last < SPAN_MIN_WIDTH:
        for j in range(j0, j1 + 1):
            e0 = r0
            e1 = r1
            e2 = r2
            cj = c0 + B * j
            # Branch-free row: small triangles enter and leave the coverage test every row, and a
            # mispredicted branch per pixel costs more than computing and selecting both outcomes.
            # "Nearer than the stored depth d" is iz * d > 1 (d = +inf on background passes).
            for i in range(i0, i1 + 1):
                iz = cj + A * i
                d = depth[j, i]
                win = ((e0 | e1 | e2) >= 0) & (iz * d > 1.0) & (iz >= iz_far) & (iz <= iz_near)
                ids[j, i] = oid if win else ids[j, i]
                depth[j, i] = np.float32(1.0 / iz) if win else d
                e0 += sx0
                e1 += sx1
                e2 += sx2
            r0 += sy0
            r1 += sy1
            r2 += sy2
        return
    for j in range(j0, j1 + 1):
        # the pixel offsets k in 0..last with r + s k >= 0 for all three edges (integers: exact)
        lo, hi = _edge_span(r0, sx0, 0, last)
        lo, hi = _edge_span(r1, sx1, lo, hi)
        lo, hi = _edge_span(r2, sx2, lo, hi)
        cj = c0 + B * j
        for i in range(i0 + lo, i0 + hi + 1):
            iz = cj + A * i
            d = depth[j, i]
            win = (iz * d > 1.0) & (iz >= iz_far) & (iz <= iz_near)
            ids[j, i] = oid if win else ids[j, i]
            depth[j, i] = np.float32(1.0 / iz) if win else d
        r0 += sy0
        r1 += sy1
        r2 += sy2


@numba.njit(cache=True, nogil=True)
def raster_queue(TI, TF, m, ids, depth, iz_far, iz_near):
    """Rasterise the first ``m`` queued triangles (see :func:`_emit`)."""
    H, W = ids.shape
    for t in range(m):
        _raster_tri(
            TI[t, 0],
            TI[t, 1],
            TI[t, 2],
            TI[t, 3],
            TI[t, 4],
            TI[t, 5],
            TF[t, 0],
            TF[t, 1],
            TF[t, 2],
            TF[t, 3],
            TF[t, 4],
            TF[t, 5],
            TF[t, 6],
            TF[t, 7],
            TF[t, 8],
            np.int32(TI[t, 6]),
            W,
            H,
            ids,
            depth,
            iz_far,
            iz_near,
        )


@numba.njit(cache=True, inline="always")
def _emit(TI, TF, m, X0, Y0, X1, Y1, X2, Y2, u0, v0, iy0, u1, v1, iy1, u2, v2, iy2, cull, oid, W, H):
    """Queue a projected triangle unless it is a culled back face, degenerate, or covers no
    pixel centre; returns the new queue length, or -1 when the queue is full."""
    area = (X1 - X0) * (Y2 - Y0) - (Y1 - Y0) * (X2 - X0)
    if area == 0 or (cull and area > 0):
        return m
    # the pixel centres in the bounding box, clamped to the image; none -> nothing to draw
    half = SUB >> 1
    i0 = max((min(X0, X1, X2) - half + SUB - 1) >> SUB_BITS, 0)
    i1 = min((max(X0, X1, X2) - half) >> SUB_BITS, W - 1)
    j0 = max((min(Y0, Y1, Y2) - half + SUB - 1) >> SUB_BITS, 0)
    j1 = min((max(Y0, Y1, Y2) - half) >> SUB_BITS, H - 1)
    if i0 > i1 or j0 > j1:
        return m
    if m >= TI.shape[0]:
        return -1
    TI[m, 0] = X0
    TI[m, 1] = Y0
    TI[m, 2] = X1
    TI[m, 3] = Y1
    TI[m, 4] = X2
    TI[m, 5] = Y2
    TI[m, 6] = oid
    TF[m, 0] = u0
    TF[m, 1] = v0
    TF[m, 2] = iy0
    TF[m, 3] = u1
    TF[m, 4] = v1
    TF[m, 5] = iy1
    TF[m, 6] = u2
    TF[m, 7] = v2
    TF[m, 8] = iy2
    return m + 1


@numba.njit(cache=True, inline="always")
def _fix(a):
    return np.int64(math.floor(a * SUB + 0.5))


@numba.njit(cache=True)
def _clip_plane(src, n, dst, a, b, c, d):
    """Keep the part of polygon src[:n] (view xyz) with a*x + b*y + c*z + d >= 0."""
    m = 0
    for k in range(n):
        k2 = k + 1 if k + 1 < n else 0
        sa = a * src[k, 0] + b * src[k, 1] + c * src[k, 2] + d
        sb = a * src[k2, 0] + b * src[k2, 1] + c * src[k2, 2] + d
        if sa >= 0.0:
            dst[m, 0] = src[k, 0]
            dst[m, 1] = src[k, 1]
            dst[m, 2] = src[k, 2]
            m += 1
        if (sa >= 0.0) != (sb >= 0.0):
            t = sa / (sa - sb)
            dst[m, 0] = src[k, 0] + t * (src[k2, 0] - src[k, 0])
            dst[m, 1] = src[k, 1] + t * (src[k2, 1] - src[k, 1])
            dst[m, 2] = src[k, 2] + t * (src[k2, 2] - src[k, 2])
            m += 1
    return m


@numba.njit(cache=True, nogil=True)
def _hidden(
    umin,
    umax,
    vmin,
    vmax,
    ymin,
    fx,
    fy,
    W,
    H,
    depth,
    margin,
    planes,
    f0,
    fn,
    m00,
    m01,
    m02,
    m03,
    m10,
    m11,
    m12,
    m13,
    m20,
    m21,
    m22,
    m23,
    ox,
    oy,
    oz,
    reach,
):
    """Whether an object is certainly hidden by the image drawn so far (the rule:
    :data:`OCCLUSION_MARGIN`): its vertices' image box ``u``, ``v`` and nearest depth ``ymin``, its
    faces ``f0 .. f0 + fn``, object -> eye ``m``, its sphere centre ``o`` and level's reach."""
    # the pixel centres (i + 0.5, j + 0.5) a fragment may have: within 1/512 px of the vertices'
    # box (0.004 px covers the snap and the rounding of these bounds)
    i0 = int(math.ceil(max(umin, -8.0) - 0.504))
    i1 = int(math.floor(min(umax, W + 8.0) - 0.496))
    j0 = int(math.ceil(max(vmin, -8.0) - 0.504))
    j1 = int(math.floor(min(vmax, H + 8.0) - 0.496))
    i0 = max(i0, 0)
    j0 = max(j0, 0)
    i1 = min(i1, W - 1)
    j1 = min(j1, H - 1)
    if i0 > i1 or j0 > j1:
        return False  # no pixel centre: nothing to gain
    limit = ymin / (1.0 + margin)
    dmax = 0.0
    for j in range(j0, j1 + 1):
        for i in range(i0, i1 + 1):
            d = depth[j, i]
            if not d < limit:  # +inf (background) never hides
                return False
            dmax = d if d > dmax else dmax
    room = 1.0 / (dmax * (1.0 + margin)) - 1.0 / ymin
    if not room > 0.0:
        return False
    creq = 2.0 * (1.0 / fx + 1.0 / fy) / (512.0 * room)
    # the eye in the object frame (object -> eye is rigid within 1e-6 per entry: the slack covers it)
    ex = -(m00 * m03 + m10 * m13 + m20 * m23)
    ey = -(m01 * m03 + m11 * m13 + m21 * m23)
    ez = -(m02 * m03 + m12 * m13 + m22 * m23)
    slack = (
        1e-5 * (math.sqrt(m03 * m03 + m13 * m13 + m23 * m23) + math.sqrt(ox * ox + oy * oy + oz * oz) + reach) + 1e-9
    )
    for f in range(f0, f0 + fn):
        c = planes[f, 0] * ex + planes[f, 1] * ey + planes[f, 2] * ez - planes[f, 3]
        if not abs(c) - slack >= creq:
            return False
    return True


@numba.njit(cache=True, nogil=True)  # nogil: agents' views render in parallel threads
def render_kernel(
    V,
    F,
    slots,
    spheres,
    poses,
    world2eye,
    cam,
    ids,
    depth,
    PF,
    PI,
    poly,
    TI,
    TF,
    cells,
    cell_start,
    members,
    wspheres,
    marks,
    excl,
    counts,
    planes,
):
    """Render all objects into ``ids`` (H, W) int32 and ``depth`` (H, W) float32.

    Parameters (few, because numba's dispatch cost grows with the argument count)
    ----------
    V : (Nv, 3) float64 object-frame vertices of every level (slots of one shape may share rows);
    F : (Nf, 3) int32 global vertex indices (a slot's faces index only its level's vertex rows)
    slots : (N, 12) int64 per slot: v_start, v_count, f_start, f_count, id, closed,
        box v_start, box f_start (the box level: 8 vertices, 12 faces), then v_start, v_count,
        f_start, f_count of the coarse mesh
    spheres : (N, 7) float64 bounding-sphere centre (object frame) and radius, then the reach of
        each level's vertices from the centre (full detail, box, coarse mesh: at least the radius)
    poses : (N, 4, 4) object2world; world2eye : (4, 4)
    cam : (12,) float64 fx, fy, cx, cy, near, far, lod_px, cull_px, mid_px (0 turns a rule off),
        then occlusion culling (1 on, 0 off), its relative margin (:data:`OCCLUSION_MARGIN`) and
        the queue length that is rasterised before the next test (:data:`FLUSH_TRIANGLES`)
    PF : (n, 6) float64 scratch (view xyz, 1/y, u, v) of one object's vertices (n: the most of
    any object at any level); PI : (n, 3) int64 scratch (fixed-point u, v, outcode);
    poly : (2, 16, 3) float64 scratch; TI (q, 7) int64, TF (q, 9) float64: the triangle queue
    cells, cell_start, members, wspheres : the scene's spatial index (``Scene.spatial_index``)
    marks : (ceil(N / 64),) int64 zeros (scratch bitmap of candidate slots; left zeroed)
    excl : (k,) int64 slots not drawn
    counts : (4,) int64 out: objects drawn at full detail, as their box, as their coarse mesh,
        then the objects skipped as certainly hidden (occlusion culling; not counted as drawn)
    planes : (Nf, 4) float64 each face's object-frame unit normal and offset ``n . a`` (a zero
        row for a degenerate face): occlusion culling's plane-distance check

    Returns the number of objects drawn, or -1 if the triangle queue was too small (the caller
    grows it and calls again).

    Three phases: cull the index's cells against the frustum (and, with ``cull_px``, cells whose
    objects all project smaller than that) into a bitmap of candidate slots; transform, cull and
    clip the candidates *in slot order* (so the image is the same as drawing every object: ties
    in depth go to the earlier slot as before) into a queue of screen triangles; rasterise the
    queue in one tight loop (which compiles to much faster code than rasterising inside the
    object loop). Level of detail: an object whose bounding sphere projects to a radius under
    ``mid_px`` pixels is drawn with its coarse mesh (if it has one), under ``lod_px`` pixels as
    its object-frame bounding box, under ``cull_px`` not at all (its conservative bound leaves it
    a few pixels at most).
    """
    fx = cam[0]
    fy = cam[1]
    cx = cam[2]
    cy = cam[3]
    near = cam[4]
    far = cam[5]
    lod_px = cam[6]
    cull_px = cam[7]
    mid_px = cam[8]
    occ = cam[9] != 0.0
    occ_margin = cam[10]
    flush_at = np.int64(cam[11])
    hidden = 0
    fmax = max(fx, fy)
    poly_a = poly[0]
    poly_b = poly[1]
    H, W = ids.shape
    for j in range(H):
        for i in range(W):
            ids[j, i] = 0
            depth[j, i] = np.inf
    tx = cx / fx
    tz = cy / fy
    gx = tx * GUARD
    gz = tz * GUARD
    iz_far = 1.0 / far
    iz_near = 1.0 / near * (1.0 + 1e-12)
    nx = 1.0 / math.sqrt(1.0 + tx * tx)
    nz = 1.0 / math.sqrt(1.0 + tz * tz)
    ngx = 1.0 / math.sqrt(1.0 + gx * gx)
    ngz = 1.0 / math.sqrt(1.0 + gz * gz)
    w00 = world2eye[0, 0]
    w01 = world2eye[0, 1]
    w02 = world2eye[0, 2]
    w03 = world2eye[0, 3]
    w10 = world2eye[1, 0]
    w11 = world2eye[1, 1]
    w12 = world2eye[1, 2]
    w13 = world2eye[1, 3]
    w20 = world2eye[2, 0]
    w21 = world2eye[2, 1]
    w22 = world2eye[2, 2]
    w23 = world2eye[2, 3]
    drawn = 0
    coarse = 0
    mid = 0
    m = 0
    # phase 1: cells -> candidate bitmap
    for k in range(cells.shape[0]):
        ex = cells[k, 0]
        qx = w00 * ex + w01 * cells[k, 1] + w02 * cells[k, 2] + w03
        qy = w10 * ex + w11 * cells[k, 1] + w12 * cells[k, 2] + w13
        qz = w20 * ex + w21 * cells[k, 1] + w22 * cells[k, 2] + w23
        R = cells[k, 3] * 1.000001 + 1e-9
        if (
            (qx - tx * qy) * nx > R
            or (-qx - tx * qy) * nx > R
            or (qz - tz * qy) * nz > R
            or (-qz - tz * qy) * nz > R
            or near - qy > R
            or qy - far > R
        ):
            continue
        if cull_px > 0.0:
            rmax = cells[k, 4]
            ylo = qy - R
            if ylo - rmax > 0.0:
                bound = fmax * rmax * (math.sqrt(qx * qx + qy * qy + qz * qz) + R) / (ylo * (ylo - rmax))
                if bound < cull_px:
                    continue
        for q in range(cell_start[k], cell_start[k + 1]):
            s = members[q]
            marks[s >> 6] |= np.int64(1) << (s & 63)
    for e in range(excl.shape[0]):  # excluded slots are no candidates
        s = excl[e]
        marks[s >> 6] &= ~(np.int64(1) << (s & 63))
    # phase 2: candidates in slot order
    nslots = slots.shape[0]
    for w in range(marks.shape[0]):
        bits = marks[w]
        if bits == 0:
            continue
        marks[w] = 0
        for bit in range(64):
            if not (bits >> bit) & 1:
                continue
            s = w * 64 + bit
            if s >= nslots:
                break
            # cheap test on the world-frame sphere (9 products, not the 48 of object -> eye):
            # rejects only what is out by a margin, the exact test below decides the rest
            wx = wspheres[s, 0]
            wy = wspheres[s, 1]
            wz = wspheres[s, 2]
            ccx = w00 * wx + w01 * wy + w02 * wz + w03
            ccy = w10 * wx + w11 * wy + w12 * wz + w13
            ccz = w20 * wx + w21 * wy + w22 * wz + w23
            rad = wspheres[s, 3] * 1.00001 + 1e-9
            if (
                (ccx - tx * ccy) * nx > rad
                or (-ccx - tx * ccy) * nx > rad
                or (ccz - tz * ccy) * nz > rad
                or (-ccz - tz * ccy) * nz > rad
                or near - ccy > rad
                or ccy - far > rad
            ):
                continue
            use_box = False
            use_mid = False
            if lod_px > 0.0 or cull_px > 0.0 or mid_px > 0.0:
                yl = ccy - rad
                if yl > 0.0:
                    # bound on the projected half-size: |du| <= fx r |(x, y)| / (y (y - r))
                    su = fx * rad * math.sqrt(ccx * ccx + ccy * ccy) / (ccy * yl)
                    sv = fy * rad * math.sqrt(ccz * ccz + ccy * ccy) / (ccy * yl)
                    rpx = max(su, sv)
                    if rpx < cull_px:
                        continue
                    use_box = rpx < lod_px
                    use_mid = not use_box and rpx < mid_px
            # object -> eye
            # in scalars the compiler keeps in registers (an array's loads are repeated per vertex
            # for fear of aliasing); the same sums in the same order, so the same bits
            m00 = 0.0 + w00 * poses[s, 0, 0] + w01 * poses[s, 1, 0] + w02 * poses[s, 2, 0] + w03 * poses[s, 3, 0]
            m01 = 0.0 + w00 * poses[s, 0, 1] + w01 * poses[s, 1, 1] + w02 * poses[s, 2, 1] + w03 * poses[s, 3, 1]
            m02 = 0.0 + w00 * poses[s, 0, 2] + w01 * poses[s, 1, 2] + w02 * poses[s, 2, 2] + w03 * poses[s, 3, 2]
            m03 = 0.0 + w00 * poses[s, 0, 3] + w01 * poses[s, 1, 3] + w02 * poses[s, 2, 3] + w03 * poses[s, 3, 3]
            m10 = 0.0 + w10 * poses[s, 0, 0] + w11 * poses[s, 1, 0] + w12 * poses[s, 2, 0] + w13 * poses[s, 3, 0]
            m11 = 0.0 + w10 * poses[s, 0, 1] + w11 * poses[s, 1, 1] + w12 * poses[s, 2, 1] + w13 * poses[s, 3, 1]
            m12 = 0.0 + w10 * poses[s, 0, 2] + w11 * poses[s, 1, 2] + w12 * poses[s, 2, 2] + w13 * poses[s, 3, 2]
            m13 = 0.0 + w10 * poses[s, 0, 3] + w11 * poses[s, 1, 3] + w12 * poses[s, 2, 3] + w13 * poses[s, 3, 3]
            m20 = 0.0 + w20 * poses[s, 0, 0] + w21 * poses[s, 1, 0] + w22 * poses[s, 2, 0] + w23 * poses[s, 3, 0]
            m21 = 0.0 + w20 * poses[s, 0, 1] + w21 * poses[s, 1, 1] + w22 * poses[s, 2, 1] + w23 * poses[s, 3, 1]
            m22 = 0.0 + w20 * poses[s, 0, 2] + w21 * poses[s, 1, 2] + w22 * poses[s, 2, 2] + w23 * poses[s, 3, 2]
            m23 = 0.0 + w20 * poses[s, 0, 3] + w21 * poses[s, 1, 3] + w22 * poses[s, 2, 3] + w23 * poses[s, 3, 3]
            ccx = m00 * spheres[s, 0] + m01 * spheres[s, 1] + m02 * spheres[s, 2] + m03
            ccy = m10 * spheres[s, 0] + m11 * spheres[s, 1] + m12 * spheres[s, 2] + m13
            ccz = m20 * spheres[s, 0] + m21 * spheres[s, 1] + m22 * spheres[s, 2] + m23
            rad = spheres[s, 3] * 1.000001
            # signed distances to the frustum planes (positive = outside)
            dR = (ccx - tx * ccy) * nx
            dL = (-ccx - tx * ccy) * nx
            dT = (ccz - tz * ccy) * nz
            dB = (-ccz - tz * ccy) * nz
            dN = near - ccy
            dF = ccy - far
            if dR > rad or dL > rad or dT > rad or dB > rad or dN > rad or dF > rad:
                continue
            drawn += 1
            # wholly inside the frustum: no outcodes (the box and coarse levels reach beyond the sphere:
            # they are tested with their own reach below)
            inside = (
                dR < -rad
                and dL < -rad
                and dT < -rad
                and dB < -rad
                and dN < -rad
                and dF < -rad
                and not use_box
                and not use_mid
            )
            oid = np.int32(slots[s, 4])
            cull = slots[s, 5] != 0
            v0 = slots[s, 0]
            vn = slots[s, 1]
            f0 = slots[s, 2]
            fn = slots[s, 3]
            reach = spheres[s, 4]
            if use_box:
                reach = spheres[s, 5]
                coarse += 1
                cull = True
                v0 = slots[s, 6]
                vn = 8
                f0 = slots[s, 7]
                fn = 12
            elif use_mid and slots[s, 9] > 0:
                mid += 1
                v0 = slots[s, 8]
                vn = slots[s, 9]
                f0 = slots[s, 10]
                fn = slots[s, 11]
                reach = spheres[s, 6]
            if not inside:
                # every vertex of the level drawn lies beyond near, before far and inside the guard
                # band: no face is clipped, so no outcodes; a face wholly beside the image has an
                # empty pixel box, which _emit drops as the outcode test did
                rr = reach * 1.00001 + 1e-9  # headroom over the rigid-pose tolerance (1e-6 per entry)
                inside = (
                    dN < -rr
                    and dF < -rr
                    and (ccx - gx * ccy) * ngx < -rr
                    and (-ccx - gx * ccy) * ngx < -rr
                    and (ccz - gz * ccy) * ngz < -rr
                    and (-ccz - gz * ccy) * ngz < -rr
                )
            if occ and m >= flush_at:
                # occlusion culling tests against the image drawn so far: draw the queue (in
                # order) and start it again
                raster_queue(TI, TF, m, ids, depth, iz_far, iz_near)
                m = 0
            test = occ and inside
            if test:
                # worth testing only where the pixel under the centre already shows a surface in
                # front of the centre (a heuristic: it only decides whether to test)
                ic = int(math.floor(min(max(cx + fx * ccx / ccy, -1.0), W + 1.0)))
                jc = int(math.floor(min(max(cy - fy * ccz / ccy, -1.0), H + 1.0)))
                test = 0 <= ic < W and 0 <= jc < H and depth[jc, ic] < ccy
            umin = np.inf
            umax = -np.inf
            vmin = np.inf
            vmax = -np.inf
            ymin = np.inf
            for v in range(vn):  # PF, PI rows: the object's own vertices (its faces index only them)
                gv = v0 + v
                x = m00 * V[gv, 0] + m01 * V[gv, 1] + m02 * V[gv, 2] + m03
                y = m10 * V[gv, 0] + m11 * V[gv, 1] + m12 * V[gv, 2] + m13
                z = m20 * V[gv, 0] + m21 * V[gv, 1] + m22 * V[gv, 2] + m23
                PF[v, 0] = x
                PF[v, 1] = y
                PF[v, 2] = z
                if inside:
                    PI[v, 2] = 0
                else:
                    PI[v, 2] = _outcode(x, y, z, near, far, tx, tz, gx, gz)
                if y > 0.0:
                    iy = 1.0 / y
                    PF[v, 3] = iy
                    uu = cx + fx * x * iy
                    vv = cy - fy * z * iy
                    PF[v, 4] = uu
                    PF[v, 5] = vv
                    PI[v, 0] = _fix(uu)
                    PI[v, 1] = _fix(vv)
                    if test:
                        umin = min(umin, uu)
                        umax = max(umax, uu)
                        vmin = min(vmin, vv)
                        vmax = max(vmax, vv)
                        ymin = min(ymin, y)
            if test and ymin > near:
                if _hidden(
                    umin,
                    umax,
                    vmin,
                    vmax,
                    ymin,
                    fx,
                    fy,
                    W,
                    H,
                    depth,
                    occ_margin,
                    planes,
                    f0,
                    fn,
                    m00,
                    m01,
                    m02,
                    m03,
                    m10,
                    m11,
                    m12,
                    m13,
                    m20,
                    m21,
                    m22,
                    m23,
                    spheres[s, 0],
                    spheres[s, 1],
                    spheres[s, 2],
                    reach,
                ):
                    hidden += 1
                    drawn -= 1
                    if use_box:
                        coarse -= 1
                    elif use_mid and slots[s, 9] > 0:
                        mid -= 1
                    continue
            for f in range(f0, f0 + fn):
                a = F[f, 0] - v0
                b = F[f, 1] - v0
                c = F[f, 2] - v0
                if not inside:
                    oa = PI[a, 2]
                    ob = PI[b, 2]
                    oc = PI[c, 2]
                    if (oa & ob & oc) & _REJECTMASK:
                        continue
                    if (oa | ob | oc) & _CLIPMASK:
                        # clip in view space against the near plane and the guard band
                        for q in range(3):
                            vv = a if q == 0 else (b if q == 1 else c)
                            poly_a[q, 0] = PF[vv, 0]
                            poly_a[q, 1] = PF[vv, 1]
                            poly_a[q, 2] = PF[vv, 2]
                        n = 3
                        n = _clip_plane(poly_a, n, poly_b, 0.0, 1.0, 0.0, -near)
                        n = _clip_plane(poly_b, n, poly_a, -1.0, gx, 0.0, 0.0)
                        n = _clip_plane(poly_a, n, poly_b, 1.0, gx, 0.0, 0.0)
                        n = _clip_plane(poly_b, n, poly_a, 0.0, gz, -1.0, 0.0)
                        n = _clip_plane(poly_a, n, poly_b, 0.0, gz, 1.0, 0.0)
                        if n < 3:
                            continue
                        # back-face decision on the whole (planar) polygon is that of its fan parts
                        iyq = 1.0 / poly_b[0, 1]
                        ua = cx + fx * poly_b[0, 0] * iyq
                        va = cy - fy * poly_b[0, 2] * iyq
                        for q in range(1, n - 1):
                            iy1 = 1.0 / poly_b[q, 1]
                            iy2 = 1.0 / poly_b[q + 1, 1]
                            u1 = cx + fx * poly_b[q, 0] * iy1
                            v1 = cy - fy * poly_b[q, 2] * iy1
                            u2 = cx + fx * poly_b[q + 1, 0] * iy2
                            v2 = cy - fy * poly_b[q + 1, 2] * iy2
                            m = _emit(
                                TI,
                                TF,
                                m,
                                _fix(ua),
                                _fix(va),
                                _fix(u1),
                                _fix(v1),
                                _fix(u2),
                                _fix(v2),
                                ua,
                                va,
                                iyq,
                                u1,
                                v1,
                                iy1,
                                u2,
                                v2,
                                iy2,
                                cull,
                                oid,
                                W,
                                H,
                            )
                            if m < 0:
                                return -1
                        continue
                m = _emit(
                    TI,
                    TF,
                    m,
                    PI[a, 0],
                    PI[a, 1],
                    PI[b, 0],
                    PI[b, 1],
                    PI[c, 0],
                    PI[c, 1],
                    PF[a, 4],
                    PF[a, 5],
                    PF[a, 3],
                    PF[b, 4],
                    PF[b, 5],
                    PF[b, 3],
                    PF[c, 4],
                    PF[c, 5],
                    PF[c, 3],
                    cull,
                    oid,
                    W,
                    H,
                )
                if m < 0:
                    return -1
    raster_queue(TI, TF, m, ids, depth, iz_far, iz_near)
    counts[0] = drawn - coarse - mid
    counts[1] = coarse
    counts[2] = mid
    counts[3] = hidden
    return drawn


@numba.njit(cache=True)
def world2eye_checked(eye2world, out):
    """Check ``eye2world`` (finite, rigid within 1e-6) and write its inverse into ``out``.

    Returns 0 if good, 1 if not finite, 2 if not a rigid transform (the caller raises).
    """
    for r in range(4):
        for c in range(4):
            if not math.isfinite(eye2world[r, c]):
                return 1
    for r in range(3):
        for c in range(3):
            acc = 0.0
            for k in range(3):
                acc += eye2world[r, k] * eye2world[c, k]
            if abs(acc - (1.0 if r == c else 0.0)) > 1e-6:
                return 2
    R = eye2world
    det = (
        R[0, 0] * (R[1, 1] * R[2, 2] - R[1, 2] * R[2, 1])
        - R[0, 1] * (R[1, 0] * R[2, 2] - R[1, 2] * R[2, 0])
        + R[0, 2] * (R[1, 0] * R[2, 1] - R[1, 1] * R[2, 0])
    )
    if det <= 0.0 or R[3, 0] != 0.0 or R[3, 1] != 0.0 or R[3, 2] != 0.0 or R[3, 3] != 1.0:
        return 2
    for r in range(3):
        for c in range(3):
            out[r, c] = R[c, r]
        out[r, 3] = -(R[0, r] * R[0, 3] + R[1, r] * R[1, 3] + R[2, r] * R[2, 3])
    out[3, 0] = 0.0
    out[3, 1] = 0.0
    out[3, 2] = 0.0
    out[3, 3] = 1.0
    return 0
