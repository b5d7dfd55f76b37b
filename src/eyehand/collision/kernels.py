"""Numba kernels: signed distance between a segment and one primitive, in the primitive's frame.

Every ``seg_*`` function takes the segment ``a``-``b`` as six scalars in the object frame and the
shape's parameters, and returns ``(sd, t, nx, ny, nz)``:

- ``sd`` the signed distance of the *segment* to the shape (m): the separation distance when
  apart, minus the penetration depth (the shortest translation that separates them) when they
  overlap. A capsule of radius ``r`` around the segment has signed distance ``sd - r`` exactly
  (the capsule is the segment swept by a ball, so its Minkowski difference with the shape is the
  segment's, grown by ``r``).
- ``t`` in [0, 1]: the witness point ``a + t (b - a)`` on the segment.
- ``n`` the unit normal from the shape to the segment: moving the segment by ``-sd n`` (when
  ``sd < 0``) separates them; when apart, ``n`` points from the shape's closest point to the
  segment's. The point on the shape is ``a + t (b - a) - sd n``.

The dispatcher :func:`seg_obstacle` maps a world segment into obstacle ``j``'s frame, calls the
right kernel and rotates the normal back to the world.
"""

from __future__ import annotations

import math

import numba
import numpy as np

BOX = 0
SPHERE = 1
CYLINDER = 2
CAPSULE = 3
MESH = 4

_EPS = 1e-300  # only guards divisions by an exact zero
TINY = 1e-12  # m: a distance below this counts as contact (the penetration branch takes over)
CYLINDER_ITERATIONS = 48  # bisection steps of the convex 1-D minimisation (t to 2^-48)
CIRCLE_SAMPLES = 24  # coarse samples of the cylinder's rim family of penetration directions
GOLDEN_ITERATIONS = 48
MESH_DEPTH_SAMPLES = 9  # axis points whose depth is sampled inside a closed mesh (then refined)
MESH_GOLDEN_ITERATIONS = 20  # golden-section steps refining the deepest axis point


@numba.njit(cache=True, nogil=True, inline="always")
def _clamp01(x):
    return 0.0 if x < 0.0 else (1.0 if x > 1.0 else x)


@numba.njit(cache=True, nogil=True)
def any_perpendicular(dx, dy, dz):
    """A unit vector perpendicular to ``d`` (any unit vector when ``d`` is zero)."""
    n = math.sqrt(dx * dx + dy * dy + dz * dz)
    if n < _EPS:
        return 1.0, 0.0, 0.0
    dx /= n
    dy /= n
    dz /= n
    # cross with the axis least aligned with d
    if abs(dx) <= abs(dy) and abs(dx) <= abs(dz):
        px, py, pz = 0.0, -dz, dy
    elif abs(dy) <= abs(dz):
        px, py, pz = dz, 0.0, -dx
    else:
        px, py, pz = -dy, dx, 0.0
    m = math.sqrt(px * px + py * py + pz * pz)
    return px / m, py / m, pz / m


@numba.njit(cache=True, nogil=True)
def segment_segment_params(ax, ay, az, bx, by, bz, cx, cy, cz, ex, ey, ez):
    """Parameters ``(s, t)`` of the closest points of segments a-b and c-e (Ericson 2005, 5.1.9)."""
    d1x, d1y, d1z = bx - ax, by - ay, bz - az
    d2x, d2y, d2z = ex - cx, ey - cy, ez - cz
    rx, ry, rz = ax - cx, ay - cy, az - cz
    a = d1x * d1x + d1y * d1y + d1z * d1z
    e = d2x * d2x + d2y * d2y + d2z * d2z
    f = d2x * rx + d2y * ry + d2z * rz
    if a <= _EPS and e <= _EPS:
        return 0.0, 0.0
    if a <= _EPS:
        return 0.0, _clamp01(f / e)
    c = d1x * rx + d1y * ry + d1z * rz
    if e <= _EPS:
        return _clamp01(-c / a), 0.0
    b = d1x * d2x + d1y * d2y + d1z * d2z
    denom = a * e - b * b
    s = _clamp01((b * f - c * e) / denom) if denom > 1e-14 * a * e else 0.0
    t = (b * s + f) / e
    if t < 0.0:
        t = 0.0
        s = _clamp01(-c / a)
    elif t > 1.0:
        t = 1.0
        s = _clamp01((b - c) / a)
    return s, t


@numba.njit(cache=True, nogil=True)
def point_segment_param(px, py, pz, ax, ay, az, bx, by, bz):
    dx, dy, dz = bx - ax, by - ay, bz - az
    dd = dx * dx + dy * dy + dz * dz
    if dd <= _EPS:
        return 0.0
    return _clamp01(((px - ax) * dx + (py - ay) * dy + (pz - az) * dz) / dd)


# ---------------------------------------------------------------------------------------- sphere
@numba.njit(cache=True, nogil=True)
def seg_sphere(ax, ay, az, bx, by, bz, radius):
    """Segment vs sphere of ``radius`` at the origin (exact)."""
    t = point_segment_param(0.0, 0.0, 0.0, ax, ay, az, bx, by, bz)
    sx, sy, sz = ax + t * (bx - ax), ay + t * (by - ay), az + t * (bz - az)
    d = math.sqrt(sx * sx + sy * sy + sz * sz)
    if d > TINY:
        return d - radius, t, sx / d, sy / d, sz / d
    nx, ny, nz = any_perpendicular(bx - ax, by - ay, bz - az)
    return d - radius, t, nx, ny, nz


# ---------------------------------------------------------------------------------------- capsule
@numba.njit(cache=True, nogil=True)
def seg_capsule(ax, ay, az, bx, by, bz, cx, cy, cz, ex, ey, ez, radius):
    """Segment vs capsule c-e of ``radius`` (exact)."""
    s, t = segment_segment_params(ax, ay, az, bx, by, bz, cx, cy, cz, ex, ey, ez)
    px, py, pz = ax + s * (bx - ax), ay + s * (by - ay), az + s * (bz - az)
    qx, qy, qz = cx + t * (ex - cx), cy + t * (ey - cy), cz + t * (ez - cz)
    vx, vy, vz = px - qx, py - qy, pz - qz
    d = math.sqrt(vx * vx + vy * vy + vz * vz)
    if d > TINY:
        return d - radius, s, vx / d, vy / d, vz / d
    # the axes cross: any direction perpendicular to both separates by the radius
    d1x, d1y, d1z = bx - ax, by - ay, bz - az
    d2x, d2y, d2z = ex - cx, ey - cy, ez - cz
    nx, ny, nz = d1y * d2z - d1z * d2y, d1z * d2x - d1x * d2z, d1x * d2y - d1y * d2x
    m = math.sqrt(nx * nx + ny * ny + nz * nz)
    if m > 1e-9 * math.sqrt((d1x * d1x + d1y * d1y + d1z * d1z) * (d2x * d2x + d2y * d2y + d2z * d2z)) and m > _EPS:
        return d - radius, s, nx / m, ny / m, nz / m
    if d1x * d1x + d1y * d1y + d1z * d1z > d2x * d2x + d2y * d2y + d2z * d2z:
        nx, ny, nz = any_perpendicular(d1x, d1y, d1z)
    else:
        nx, ny, nz = any_perpendicular(d2x, d2y, d2z)
    return d - radius, s, nx, ny, nz


# ---------------------------------------------------------------------------------------- box
@numba.njit(cache=True, nogil=True, inline="always")
def _box_excess2(x, h):
    if x > h:
        return (x - h) * (x - h)
    if x < -h:
        return (x + h) * (x + h)
    return 0.0


@numba.njit(cache=True, nogil=True)
def _box_dist2_at(ax, ay, az, dx, dy, dz, hx, hy, hz, t):
    return _box_excess2(ax + t * dx, hx) + _box_excess2(ay + t * dy, hy) + _box_excess2(az + t * dz, hz)


@numba.njit(cache=True, nogil=True)
def _box_piece_min(a, d, h, lo, hi, A, B):
    """Accumulate the quadratic ``A t^2 + B t`` of one axis' excess on the piece around ``mid``."""
    mid = 0.5 * (lo + hi)
    x = a + mid * d
    if x > h:
        A += d * d
        B += 2.0 * d * (a - h)
    elif x < -h:
        A += d * d
        B += 2.0 * d * (a + h)
    return A, B


@numba.njit(cache=True, nogil=True)
def seg_box_separation(ax, ay, az, bx, by, bz, hx, hy, hz):
    """Exact ``(dist^2, t)`` of segment a-b to the box of half extents ``h`` at the origin.

    The squared distance is a convex piecewise quadratic in ``t`` whose pieces end where a
    coordinate crosses a face plane: each piece is minimised in closed form, pieces in order,
    stopping once the function rises (convexity).
    """
    dx, dy, dz = bx - ax, by - ay, bz - az
    # breakpoints in (0, 1), insertion-sorted into a fixed set of scalars (no allocation)
    b0 = b1 = b2 = b3 = b4 = b5 = 2.0
    for k in range(6):
        if k < 2:
            a, d, h = ax, dx, hx
        elif k < 4:
            a, d, h = ay, dy, hy
        else:
            a, d, h = az, dz, hz
        if d == 0.0:
            continue
        v = ((h if k % 2 == 0 else -h) - a) / d
        if not (0.0 < v < 1.0):
            continue
        # insert v
        if v < b5:
            b5 = v
            if b5 < b4:
                b4, b5 = b5, b4
                if b4 < b3:
                    b3, b4 = b4, b3
                    if b3 < b2:
                        b2, b3 = b3, b2
                        if b2 < b1:
                            b1, b2 = b2, b1
                            if b1 < b0:
                                b0, b1 = b1, b0
    best = _box_dist2_at(ax, ay, az, dx, dy, dz, hx, hy, hz, 0.0)
    best_t = 0.0
    lo = 0.0
    for k in range(7):
        if k == 0:
            hi = b0
        elif k == 1:
            hi = b1
        elif k == 2:
            hi = b2
        elif k == 3:
            hi = b3
        elif k == 4:
            hi = b4
        elif k == 5:
            hi = b5
        else:
            hi = 1.0
        if hi > 1.0:
            hi = 1.0
        if hi > lo:
            A, B = 0.0, 0.0
            A, B = _box_piece_min(ax, dx, hx, lo, hi, A, B)
            A, B = _box_piece_min(ay, dy, hy, lo, hi, A, B)
            A, B = _box_piece_min(az, dz, hz, lo, hi, A, B)
            tt = hi
            if A > 0.0:
                tt = -B / (2.0 * A)
                tt = lo if tt < lo else (hi if tt > hi else tt)
            elif B > 0.0:
                tt = lo
            f = _box_dist2_at(ax, ay, az, dx, dy, dz, hx, hy, hz, tt)
            if f < best:
                best = f
                best_t = tt
            fe = _box_dist2_at(ax, ay, az, dx, dy, dz, hx, hy, hz, hi)
            if fe < best:
                best = fe
                best_t = hi
            elif fe > best and tt < hi:
                break  # convex: rising past the minimum
        lo = hi
        if lo >= 1.0:
            break
    return best, best_t


@numba.njit(cache=True, nogil=True, inline="always")
def _box_axis_shift(nx, ny, nz, ax, ay, az, bx, by, bz, hx, hy, hz):
    """How far the segment must move along unit ``n`` to clear the box (support functions)."""
    pa = nx * ax + ny * ay + nz * az
    pb = nx * bx + ny * by + nz * bz
    return hx * abs(nx) + hy * abs(ny) + hz * abs(nz) - min(pa, pb)


@numba.njit(cache=True, nogil=True)
def seg_box_penetration(ax, ay, az, bx, by, bz, hx, hy, hz):
    """Penetration depth and direction of an overlapping segment and box (separating axes).

    The Minkowski difference of a box and a segment is a zonotope whose faces are normal to the
    three box axes and to ``d x e_i``: the smallest support over those six axes (both signs) is
    the exact depth.
    """
    dx, dy, dz = bx - ax, by - ay, bz - az
    dn = math.sqrt(dx * dx + dy * dy + dz * dz)
    best = np.inf
    bnx, bny, bnz = 1.0, 0.0, 0.0
    for k in range(6):
        if k == 0:
            ux, uy, uz = 1.0, 0.0, 0.0
        elif k == 1:
            ux, uy, uz = 0.0, 1.0, 0.0
        elif k == 2:
            ux, uy, uz = 0.0, 0.0, 1.0
        else:
            if dn < _EPS:
                break
            # d x e_i
            if k == 3:
                ux, uy, uz = 0.0, dz, -dy
            elif k == 4:
                ux, uy, uz = -dz, 0.0, dx
            else:
                ux, uy, uz = dy, -dx, 0.0
            m = math.sqrt(ux * ux + uy * uy + uz * uz)
            if m < 1e-12 * dn:
                continue
            ux, uy, uz = ux / m, uy / m, uz / m
        for sgn in (1.0, -1.0):
            vx, vy, vz = sgn * ux, sgn * uy, sgn * uz
            s = _box_axis_shift(vx, vy, vz, ax, ay, az, bx, by, bz, hx, hy, hz)
            if s < best:
                best = s
                bnx, bny, bnz = vx, vy, vz
    # witness: the end deepest along -n (the middle when both are equally deep)
    pa = bnx * ax + bny * ay + bnz * az
    pb = bnx * bx + bny * by + bnz * bz
    if abs(pa - pb) <= 1e-12 * (1.0 + dn):
        t = point_segment_param(0.0, 0.0, 0.0, ax, ay, az, bx, by, bz)
    else:
        t = 0.0 if pa < pb else 1.0
    return -best, t, bnx, bny, bnz


@numba.njit(cache=True, nogil=True)
def seg_box(ax, ay, az, bx, by, bz, hx, hy, hz):
    """Segment vs box of half extents ``h`` centred on the origin, axis-aligned (exact)."""
    d2, t = seg_box_separation(ax, ay, az, bx, by, bz, hx, hy, hz)
    d = math.sqrt(d2)
    if d > TINY:
        sx, sy, sz = ax + t * (bx - ax), ay + t * (by - ay), az + t * (bz - az)
        qx = min(max(sx, -hx), hx)
        qy = min(max(sy, -hy), hy)
        qz = min(max(sz, -hz), hz)
        return d, t, (sx - qx) / d, (sy - qy) / d, (sz - qz) / d
    return seg_box_penetration(ax, ay, az, bx, by, bz, hx, hy, hz)


# ---------------------------------------------------------------------------------------- cylinder
@numba.njit(cache=True, nogil=True)
def point_cylinder_sd_slope(px, py, pz, dx, dy, dz, radius, half):
    """Signed distance of a point to the cylinder (axis z, centred) and its derivative along ``d``."""
    rho = math.sqrt(px * px + py * py)
    q0 = rho - radius
    q1 = abs(pz) - half
    sz = 1.0 if pz >= 0.0 else -1.0
    if rho > _EPS:
        rx, ry = px / rho, py / rho
    else:
        rx, ry = 0.0, 0.0
    if q0 > 0.0 and q1 > 0.0:
        d = math.sqrt(q0 * q0 + q1 * q1)
        g = (q0 * (rx * dx + ry * dy) + q1 * sz * dz) / d
        return d, g
    if q0 > q1:
        return q0, rx * dx + ry * dy
    return q1, sz * dz


@numba.njit(cache=True, nogil=True)
def _cyl_support_minus(nx, ny, nz, ax, ay, az, bx, by, bz, radius, half):
    pa = nx * ax + ny * ay + nz * az
    pb = nx * bx + ny * by + nz * bz
    return half * abs(nz) + radius * math.sqrt(max(nx * nx + ny * ny, 0.0)) - min(pa, pb)


@numba.njit(cache=True, nogil=True)
def seg_cylinder_penetration(ax, ay, az, bx, by, bz, radius, half):
    """Penetration depth of an overlapping segment and cylinder.

    The smallest support of the Minkowski difference over its face normals: the two cap normals,
    the horizontal directions (closed form: the 2-D distance of the axis to the segment's
    projection) and the great circle perpendicular to the segment (the rim swept along it), a
    1-D search (coarse samples, then golden section).
    """
    # caps
    best = half - min(az, bz)
    bnx, bny, bnz = 0.0, 0.0, 1.0
    s = half + max(az, bz)
    if s < best:
        best = s
        bnx, bny, bnz = 0.0, 0.0, -1.0
    # horizontal: R - distance of the origin to the segment's x-y projection
    t2 = point_segment_param(0.0, 0.0, 0.0, ax, ay, 0.0, bx, by, 0.0)
    px, py = ax + t2 * (bx - ax), ay + t2 * (by - ay)
    rho = math.sqrt(px * px + py * py)
    if rho > TINY:
        ux, uy = px / rho, py / rho
    else:
        ux, uy, _ = any_perpendicular(bx - ax, by - ay, 0.0)
        if abs(bx - ax) + abs(by - ay) == 0.0:
            ux, uy = 1.0, 0.0
    s = _cyl_support_minus(ux, uy, 0.0, ax, ay, az, bx, by, bz, radius, half)
    if s < best:
        best = s
        bnx, bny, bnz = ux, uy, 0.0
    # the great circle perpendicular to d
    dx, dy, dz = bx - ax, by - ay, bz - az
    dn = math.sqrt(dx * dx + dy * dy + dz * dz)
    if dn > 1e-12:
        e1x, e1y, e1z = any_perpendicular(dx, dy, dz)
        dx, dy, dz = dx / dn, dy / dn, dz / dn
        e2x, e2y, e2z = dy * e1z - dz * e1y, dz * e1x - dx * e1z, dx * e1y - dy * e1x
        step = 2.0 * math.pi / CIRCLE_SAMPLES
        cb = np.inf
        cphi = 0.0
        for k in range(CIRCLE_SAMPLES):
            phi = k * step
            c, sn = math.cos(phi), math.sin(phi)
            v = _cyl_support_minus(
                c * e1x + sn * e2x, c * e1y + sn * e2y, c * e1z + sn * e2z, ax, ay, az, bx, by, bz, radius, half
            )
            if v < cb:
                cb = v
                cphi = phi
        lo, hi = cphi - step, cphi + step
        gr = 0.5 * (math.sqrt(5.0) - 1.0)
        x1 = hi - gr * (hi - lo)
        x2 = lo + gr * (hi - lo)
        f1 = _cyl_support_minus(
            math.cos(x1) * e1x + math.sin(x1) * e2x,
            math.cos(x1) * e1y + math.sin(x1) * e2y,
            math.cos(x1) * e1z + math.sin(x1) * e2z,
            ax, ay, az, bx, by, bz, radius, half,
        )  # fmt: skip
        f2 = _cyl_support_minus(
            math.cos(x2) * e1x + math.sin(x2) * e2x,
            math.cos(x2) * e1y + math.sin(x2) * e2y,
            math.cos(x2) * e1z + math.sin(x2) * e2z,
            ax, ay, az, bx, by, bz, radius, half,
        )  # fmt: skip
        for _ in range(GOLDEN_ITERATIONS):
            if f1 < f2:
                hi = x2
                x2, f2 = x1, f1
                x1 = hi - gr * (hi - lo)
                f1 = _cyl_support_minus(
                    math.cos(x1) * e1x + math.sin(x1) * e2x,
                    math.cos(x1) * e1y + math.sin(x1) * e2y,
                    math.cos(x1) * e1z + math.sin(x1) * e2z,
                    ax, ay, az, bx, by, bz, radius, half,
                )  # fmt: skip
            else:
                lo = x1
                x1, f1 = x2, f2
                x2 = lo + gr * (hi - lo)
                f2 = _cyl_support_minus(
                    math.cos(x2) * e1x + math.sin(x2) * e2x,
                    math.cos(x2) * e1y + math.sin(x2) * e2y,
                    math.cos(x2) * e1z + math.sin(x2) * e2z,
                    ax, ay, az, bx, by, bz, radius, half,
                )  # fmt: skip
        phi = x1 if f1 < f2 else x2
        v = min(f1, f2, cb)
        if v < best:
            if cb <= min(f1, f2):
                phi = cphi
            best = v
            c, sn = math.cos(phi), math.sin(phi)
            bnx, bny, bnz = c * e1x + sn * e2x, c * e1y + sn * e2y, c * e1z + sn * e2z
    pa = bnx * ax + bny * ay + bnz * az
    pb = bnx * bx + bny * by + bnz * bz
    if abs(pa - pb) <= 1e-12 * (1.0 + dn):
        t = point_segment_param(0.0, 0.0, 0.0, ax, ay, az, bx, by, bz)
    else:
        t = 0.0 if pa < pb else 1.0
    return -best, t, bnx, bny, bnz


@numba.njit(cache=True, nogil=True)
def seg_cylinder(ax, ay, az, bx, by, bz, radius, half):
    """Segment vs cylinder (axis z, centred, ``half`` the height).

    Apart: the cylinder's signed distance along the segment is convex in ``t``; its minimum is
    found by bisection on the slope (``CYLINDER_ITERATIONS`` steps: ``t`` to 4e-15, the distance
    to far below a micrometre). Overlapping: :func:`seg_cylinder_penetration`.
    """
    dx, dy, dz = bx - ax, by - ay, bz - az
    lo, hi = 0.0, 1.0
    f0, g0 = point_cylinder_sd_slope(ax, ay, az, dx, dy, dz, radius, half)
    f1, g1 = point_cylinder_sd_slope(bx, by, bz, dx, dy, dz, radius, half)
    if g0 >= 0.0:
        t, f = 0.0, f0
    elif g1 <= 0.0:
        t, f = 1.0, f1
    else:
        for _ in range(CYLINDER_ITERATIONS):
            mid = 0.5 * (lo + hi)
            fm, gm = point_cylinder_sd_slope(ax + mid * dx, ay + mid * dy, az + mid * dz, dx, dy, dz, radius, half)
            if gm > 0.0:
                hi = mid
            else:
                lo = mid
        t = 0.5 * (lo + hi)
        f, _ = point_cylinder_sd_slope(ax + t * dx, ay + t * dy, az + t * dz, dx, dy, dz, radius, half)
        if f0 < f:
            t, f = 0.0, f0
        if f1 < f:
            t, f = 1.0, f1
    if f > TINY:
        sx, sy, sz = ax + t * dx, ay + t * dy, az + t * dz
        rho = math.sqrt(sx * sx + sy * sy)
        if rho > radius:
            qx, qy = sx * radius / rho, sy * radius / rho
        else:
            qx, qy = sx, sy
        qz = min(max(sz, -half), half)
        vx, vy, vz = sx - qx, sy - qy, sz - qz
        m = math.sqrt(vx * vx + vy * vy + vz * vz)
        return m, t, vx / m, vy / m, vz / m
    return seg_cylinder_penetration(ax, ay, az, bx, by, bz, radius, half)


# ---------------------------------------------------------------------------------------- mesh
@numba.njit(cache=True, nogil=True)
def point_triangle_closest(px, py, pz, ax, ay, az, bx, by, bz, cx, cy, cz):
    """Closest point of triangle a-b-c to p and its feature (Ericson 2005, 5.1.5): 0, 1, 2 the
    vertices a, b, c; 3, 4, 5 the edges ab, bc, ca; 6 the face."""
    abx, aby, abz = bx - ax, by - ay, bz - az
    acx, acy, acz = cx - ax, cy - ay, cz - az
    apx, apy, apz = px - ax, py - ay, pz - az
    d1 = abx * apx + aby * apy + abz * apz
    d2 = acx * apx + acy * apy + acz * apz
    if d1 <= 0.0 and d2 <= 0.0:
        return ax, ay, az, 0
    bpx, bpy, bpz = px - bx, py - by, pz - bz
    d3 = abx * bpx + aby * bpy + abz * bpz
    d4 = acx * bpx + acy * bpy + acz * bpz
    if d3 >= 0.0 and d4 <= d3:
        return bx, by, bz, 1
    vc = d1 * d4 - d3 * d2
    if vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:
        v = d1 / (d1 - d3)
        return ax + v * abx, ay + v * aby, az + v * abz, 3
    cpx, cpy, cpz = px - cx, py - cy, pz - cz
    d5 = abx * cpx + aby * cpy + abz * cpz
    d6 = acx * cpx + acy * cpy + acz * cpz
    if d6 >= 0.0 and d5 <= d6:
        return cx, cy, cz, 2
    vb = d5 * d2 - d1 * d6
    if vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:
        w = d2 / (d2 - d6)
        return ax + w * acx, ay + w * acy, az + w * acz, 5
    va = d3 * d6 - d5 * d4
    if va <= 0.0 and (d4 - d3) >= 0.0 and (d5 - d6) >= 0.0:
        w = (d4 - d3) / ((d4 - d3) + (d5 - d6))
        return bx + w * (cx - bx), by + w * (cy - by), bz + w * (cz - bz), 4
    den = va + vb + vc
    if den == 0.0:  # degenerate triangle (the scene drops zero-area faces)
        return ax, ay, az, 0
    v = vb / den
    w = vc / den
    return ax + abx * v + acx * w, ay + aby * v + acy * w, az + abz * v + acz * w, 6


@numba.njit(cache=True, nogil=True)
def seg_triangle(ax, ay, az, bx, by, bz, tri, f):
    """Exact ``(dist^2, t, q)`` of segment a-b to triangle ``tri`` (3, 3); 0 when it crosses."""
    v0x, v0y, v0z = tri[f, 0, 0], tri[f, 0, 1], tri[f, 0, 2]
    v1x, v1y, v1z = tri[f, 1, 0], tri[f, 1, 1], tri[f, 1, 2]
    v2x, v2y, v2z = tri[f, 2, 0], tri[f, 2, 1], tri[f, 2, 2]
    e1x, e1y, e1z = v1x - v0x, v1y - v0y, v1z - v0z
    e2x, e2y, e2z = v2x - v0x, v2y - v0y, v2z - v0z
    nx, ny, nz = e1y * e2z - e1z * e2y, e1z * e2x - e1x * e2z, e1x * e2y - e1y * e2x
    da = (ax - v0x) * nx + (ay - v0y) * ny + (az - v0z) * nz
    db = (bx - v0x) * nx + (by - v0y) * ny + (bz - v0z) * nz
    if da * db <= 0.0 and da != db:
        t = da / (da - db)
        px, py, pz = ax + t * (bx - ax), ay + t * (by - ay), az + t * (bz - az)
        # inside the triangle: the three edge tests agree with the normal
        c0 = ((v1y - v0y) * (pz - v0z) - (v1z - v0z) * (py - v0y)) * nx
        c0 += ((v1z - v0z) * (px - v0x) - (v1x - v0x) * (pz - v0z)) * ny
        c0 += ((v1x - v0x) * (py - v0y) - (v1y - v0y) * (px - v0x)) * nz
        c1 = ((v2y - v1y) * (pz - v1z) - (v2z - v1z) * (py - v1y)) * nx
        c1 += ((v2z - v1z) * (px - v1x) - (v2x - v1x) * (pz - v1z)) * ny
        c1 += ((v2x - v1x) * (py - v1y) - (v2y - v1y) * (px - v1x)) * nz
        c2 = ((v0y - v2y) * (pz - v2z) - (v0z - v2z) * (py - v2y)) * nx
        c2 += ((v0z - v2z) * (px - v2x) - (v0x - v2x) * (pz - v2z)) * ny
        c2 += ((v0x - v2x) * (py - v2y) - (v0y - v2y) * (px - v2x)) * nz
        if c0 >= 0.0 and c1 >= 0.0 and c2 >= 0.0:
            return 0.0, t, px, py, pz
    best = np.inf
    bt = 0.0
    bqx, bqy, bqz = v0x, v0y, v0z
    for k in range(2):
        px, py, pz = (ax, ay, az) if k == 0 else (bx, by, bz)
        qx, qy, qz, _ = point_triangle_closest(px, py, pz, v0x, v0y, v0z, v1x, v1y, v1z, v2x, v2y, v2z)
        d2 = (px - qx) ** 2 + (py - qy) ** 2 + (pz - qz) ** 2
        if d2 < best:
            best = d2
            bt = float(k)
            bqx, bqy, bqz = qx, qy, qz
    for k in range(3):
        if k == 0:
            cx, cy, cz, ex, ey, ez = v0x, v0y, v0z, v1x, v1y, v1z
        elif k == 1:
            cx, cy, cz, ex, ey, ez = v1x, v1y, v1z, v2x, v2y, v2z
        else:
            cx, cy, cz, ex, ey, ez = v2x, v2y, v2z, v0x, v0y, v0z
        s, u = segment_segment_params(ax, ay, az, bx, by, bz, cx, cy, cz, ex, ey, ez)
        px, py, pz = ax + s * (bx - ax), ay + s * (by - ay), az + s * (bz - az)
        qx, qy, qz = cx + u * (ex - cx), cy + u * (ey - cy), cz + u * (ez - cz)
        d2 = (px - qx) ** 2 + (py - qy) ** 2 + (pz - qz) ** 2
        if d2 < best:
            best = d2
            bt = s
            bqx, bqy, bqz = qx, qy, qz
    return best, bt, bqx, bqy, bqz


@numba.njit(cache=True, nogil=True)
def point_mesh_closest(px, py, pz, triangles, tri_sphere, start, count):
    """``(dist^2, q, triangle, feature)``: the closest point of the triangles to p (bounding
    spheres prune)."""
    best = np.inf
    bqx, bqy, bqz = px, py, pz
    bf = start
    bfeat = 6
    for f in range(start, start + count):
        cx, cy, cz = tri_sphere[f, 0] - px, tri_sphere[f, 1] - py, tri_sphere[f, 2] - pz
        lb = math.sqrt(cx * cx + cy * cy + cz * cz) - tri_sphere[f, 3]
        if lb > 0.0 and lb * lb >= best:
            continue
        tri = triangles
        fi = f
        qx, qy, qz, feat = point_triangle_closest(
            px,
            py,
            pz,
            tri[fi, 0, 0],
            tri[fi, 0, 1],
            tri[fi, 0, 2],
            tri[fi, 1, 0],
            tri[fi, 1, 1],
            tri[fi, 1, 2],
            tri[fi, 2, 0],
            tri[fi, 2, 1],
            tri[fi, 2, 2],
        )
        d2 = (px - qx) ** 2 + (py - qy) ** 2 + (pz - qz) ** 2
        if d2 < best:
            best = d2
            bqx, bqy, bqz = qx, qy, qz
            bf = f
            bfeat = feat
    return best, bqx, bqy, bqz, bf, bfeat


@numba.njit(cache=True, nogil=True, inline="always")
def _outside(px, py, pz, qx, qy, qz, pseudo, f, feat):
    """Whether p is outside a closed mesh, from its closest point q on triangle ``f`` (feature
    ``feat``): the sign of (p - q) . the feature's angle-weighted pseudonormal (Baerentzen & Aanaes 2005)."""
    return (px - qx) * pseudo[f, feat, 0] + (py - qy) * pseudo[f, feat, 1] + (pz - qz) * pseudo[f, feat, 2] >= 0.0


@numba.njit(cache=True, nogil=True)
def mesh_point_sd(px, py, pz, triangles, tri_sphere, pseudo, start, count):
    """Signed distance of a point to a closed mesh (negative inside) and its closest point."""
    d2, qx, qy, qz, f, feat = point_mesh_closest(px, py, pz, triangles, tri_sphere, start, count)
    d = math.sqrt(d2)
    if _outside(px, py, pz, qx, qy, qz, pseudo, f, feat):
        return d, qx, qy, qz
    return -d, qx, qy, qz


@numba.njit(cache=True, nogil=True)
def seg_mesh(ax, ay, az, bx, by, bz, triangles, tri_sphere, pseudo, start, count, closed, cap):
    """Segment vs triangle mesh (object frame).

    Apart: the exact distance to the triangle soup. A closed mesh also has an inside (the sign of
    the closest feature's pseudonormal); when the segment crosses its surface or lies inside,
    ``sd`` is the smallest signed distance of the axis points to the surface (the deepest
    point), found on ``MESH_DEPTH_SAMPLES`` evenly spaced points and refined by golden section.
    An open mesh is a surface only: crossing it gives 0, never less. ``cap`` (segment units) lets
    far triangles be skipped: a returned value above ``cap`` is a lower bound, not the distance.
    """
    dx, dy, dz = bx - ax, by - ay, bz - az
    best = np.inf
    bt = 0.0
    bqx, bqy, bqz = ax, ay, az
    bf = start
    crossed = False
    lim = cap
    for f in range(start, start + count):
        # lower bound from the triangle's bounding sphere
        u = point_segment_param(tri_sphere[f, 0], tri_sphere[f, 1], tri_sphere[f, 2], ax, ay, az, bx, by, bz)
        cx = ax + u * dx - tri_sphere[f, 0]
        cy = ay + u * dy - tri_sphere[f, 1]
        cz = az + u * dz - tri_sphere[f, 2]
        lb = math.sqrt(cx * cx + cy * cy + cz * cz) - tri_sphere[f, 3]
        if lb >= lim and lb > 0.0:
            continue
        d2, t, qx, qy, qz = seg_triangle(ax, ay, az, bx, by, bz, triangles, f)
        if d2 < best:
            best = d2
            bt = t
            bqx, bqy, bqz = qx, qy, qz
            bf = f
            lim = min(cap, math.sqrt(d2))
            if d2 == 0.0:
                crossed = True
                break
    inside = False
    if closed and not crossed:
        if best == np.inf:  # every triangle pruned: the end point decides (its closest feature)
            v, _, _, _ = mesh_point_sd(ax, ay, az, triangles, tri_sphere, pseudo, start, count)
            inside = v < 0.0
        else:
            # the whole segment is on one side: its closest point's side
            sx, sy, sz = ax + bt * dx, ay + bt * dy, az + bt * dz
            tri = triangles
            fi = bf
            qx, qy, qz, feat = point_triangle_closest(
                sx, sy, sz, tri[fi, 0, 0], tri[fi, 0, 1], tri[fi, 0, 2], tri[fi, 1, 0], tri[fi, 1, 1], tri[fi, 1, 2], tri[fi, 2, 0], tri[fi, 2, 1],
                tri[fi, 2, 2],
            )  # fmt: skip
            inside = not _outside(sx, sy, sz, qx, qy, qz, pseudo, bf, feat)
    if closed and (crossed or inside):
        # deepest axis point: samples, then golden section around the best one
        m = MESH_DEPTH_SAMPLES
        bsd = np.inf
        bi = 0
        for i in range(m):
            t = i / (m - 1)
            v, _, _, _ = mesh_point_sd(
                ax + t * dx, ay + t * dy, az + t * dz, triangles, tri_sphere, pseudo, start, count
            )
            if v < bsd:
                bsd = v
                bi = i
        lo_t = max(0.0, (bi - 1) / (m - 1))
        hi_t = min(1.0, (bi + 1) / (m - 1))
        gr = 0.5 * (math.sqrt(5.0) - 1.0)
        x1 = hi_t - gr * (hi_t - lo_t)
        x2 = lo_t + gr * (hi_t - lo_t)
        f1, _, _, _ = mesh_point_sd(
            ax + x1 * dx, ay + x1 * dy, az + x1 * dz, triangles, tri_sphere, pseudo, start, count
        )
        f2, _, _, _ = mesh_point_sd(
            ax + x2 * dx, ay + x2 * dy, az + x2 * dz, triangles, tri_sphere, pseudo, start, count
        )
        for _ in range(MESH_GOLDEN_ITERATIONS):
            if f1 < f2:
                hi_t = x2
                x2, f2 = x1, f1
                x1 = hi_t - gr * (hi_t - lo_t)
                f1, _, _, _ = mesh_point_sd(
                    ax + x1 * dx, ay + x1 * dy, az + x1 * dz, triangles, tri_sphere, pseudo, start, count
                )
            else:
                lo_t = x1
                x1, f1 = x2, f2
                x2 = lo_t + gr * (hi_t - lo_t)
                f2, _, _, _ = mesh_point_sd(
                    ax + x2 * dx, ay + x2 * dy, az + x2 * dz, triangles, tri_sphere, pseudo, start, count
                )
        tt = bi / (m - 1)
        if min(f1, f2) < bsd:
            bsd = min(f1, f2)
            tt = x1 if f1 < f2 else x2
        if bsd >= 0.0:  # crossing with every sample outside: the crossing point itself
            nx, ny, nz = _face_normal(triangles, bf)
            return 0.0, bt, nx, ny, nz
        px, py, pz = ax + tt * dx, ay + tt * dy, az + tt * dz
        v, qx, qy, qz = mesh_point_sd(px, py, pz, triangles, tri_sphere, pseudo, start, count)
        vx, vy, vz = qx - px, qy - py, qz - pz  # inside: toward the surface is out
        mm = math.sqrt(vx * vx + vy * vy + vz * vz)
        if mm > _EPS:
            return v, tt, vx / mm, vy / mm, vz / mm
        nx, ny, nz = _face_normal(triangles, bf)
        return v, tt, nx, ny, nz
    d = math.sqrt(best)
    sx, sy, sz = ax + bt * dx, ay + bt * dy, az + bt * dz
    if d > TINY:
        return d, bt, (sx - bqx) / d, (sy - bqy) / d, (sz - bqz) / d
    nx, ny, nz = _face_normal(triangles, bf)
    return d, bt, nx, ny, nz


@numba.njit(cache=True, nogil=True)
def _face_normal(triangles, f):
    """Unit normal of triangle ``f`` (the contact normal where the distance is zero)."""
    tri = triangles
    fi = f
    e1x, e1y, e1z = tri[fi, 1, 0] - tri[fi, 0, 0], tri[fi, 1, 1] - tri[fi, 0, 1], tri[fi, 1, 2] - tri[fi, 0, 2]
    e2x, e2y, e2z = tri[fi, 2, 0] - tri[fi, 0, 0], tri[fi, 2, 1] - tri[fi, 0, 1], tri[fi, 2, 2] - tri[fi, 0, 2]
    nx, ny, nz = e1y * e2z - e1z * e2y, e1z * e2x - e1x * e2z, e1x * e2y - e1y * e2x
    m = math.sqrt(nx * nx + ny * ny + nz * nz)
    if m < _EPS:
        return 0.0, 0.0, 1.0
    return nx / m, ny / m, nz / m


# ---------------------------------------------------------------------------------------- dispatch
@numba.njit(cache=True, nogil=True)
def seg_obstacle(
    ax, ay, az, bx, by, bz, j, kind, world2object, params, tri_start, tri_count, triangles, tri_sphere, pseudo, cap
):
    """Segment (world) vs obstacle ``j``: ``(sd, t, n_world)`` as the ``seg_*`` kernels."""
    M = world2object
    oax = M[j, 0, 0] * ax + M[j, 0, 1] * ay + M[j, 0, 2] * az + M[j, 0, 3]
    oay = M[j, 1, 0] * ax + M[j, 1, 1] * ay + M[j, 1, 2] * az + M[j, 1, 3]
    oaz = M[j, 2, 0] * ax + M[j, 2, 1] * ay + M[j, 2, 2] * az + M[j, 2, 3]
    obx = M[j, 0, 0] * bx + M[j, 0, 1] * by + M[j, 0, 2] * bz + M[j, 0, 3]
    oby = M[j, 1, 0] * bx + M[j, 1, 1] * by + M[j, 1, 2] * bz + M[j, 1, 3]
    obz = M[j, 2, 0] * bx + M[j, 2, 1] * by + M[j, 2, 2] * bz + M[j, 2, 3]
    p = params
    k = kind[j]
    if k == BOX:
        sd, t, nx, ny, nz = seg_box(oax, oay, oaz, obx, oby, obz, p[j, 0], p[j, 1], p[j, 2])
    elif k == SPHERE:
        sd, t, nx, ny, nz = seg_sphere(oax, oay, oaz, obx, oby, obz, p[j, 0])
    elif k == CYLINDER:
        sd, t, nx, ny, nz = seg_cylinder(oax, oay, oaz, obx, oby, obz, p[j, 0], p[j, 1])
    elif k == CAPSULE:
        sd, t, nx, ny, nz = seg_capsule(
            oax, oay, oaz, obx, oby, obz, p[j, 0], p[j, 1], p[j, 2], p[j, 3], p[j, 4], p[j, 5], p[j, 6]
        )
    else:
        # the mesh's bounding box (exact segment-box distance) prunes before the triangles
        hx, hy, hz = 0.5 * (p[j, 3] - p[j, 0]), 0.5 * (p[j, 4] - p[j, 1]), 0.5 * (p[j, 5] - p[j, 2])
        cx, cy, cz = 0.5 * (p[j, 3] + p[j, 0]), 0.5 * (p[j, 4] + p[j, 1]), 0.5 * (p[j, 5] + p[j, 2])
        d2, _ = seg_box_separation(oax - cx, oay - cy, oaz - cz, obx - cx, oby - cy, obz - cz, hx, hy, hz)
        if d2 > 0.0 and math.sqrt(d2) >= cap:
            return math.sqrt(d2), 0.0, 0.0, 0.0, 1.0  # a lower bound above the cap: enough
        sd, t, nx, ny, nz = seg_mesh(
            oax, oay, oaz, obx, oby, obz, triangles, tri_sphere, pseudo, tri_start[j], tri_count[j], p[j, 6] > 0.5, cap
        )
    # back to the world: n_world = R^T n (world2object's rotation is R)
    wx = M[j, 0, 0] * nx + M[j, 1, 0] * ny + M[j, 2, 0] * nz
    wy = M[j, 0, 1] * nx + M[j, 1, 1] * ny + M[j, 2, 1] * nz
    wz = M[j, 0, 2] * nx + M[j, 1, 2] * ny + M[j, 2, 2] * nz
    return sd, t, wx, wy, wz


@numba.njit(cache=True, nogil=True)
def _sphere_lower_bound(ax, ay, az, bx, by, bz, cx, cy, cz, bound):
    t = point_segment_param(cx, cy, cz, ax, ay, az, bx, by, bz)
    vx = ax + t * (bx - ax) - cx
    vy = ay + t * (by - ay) - cy
    vz = az + t * (bz - az) - cz
    return math.sqrt(vx * vx + vy * vy + vz * vz) - bound


@numba.njit(cache=True, nogil=True)
def nearest_kernel(
    P0, P1, R, kind, world2object, params, centre, bound, tri_start, tri_count, triangles, tri_sphere, pseudo, cutoff,
    out_sd, out_j, out_t, out_n,
):  # fmt: skip
    """Per capsule, the nearest obstacle below ``cutoff`` (branch and bound on bounding spheres)."""
    m = kind.shape[0]
    for i in range(P0.shape[0]):
        ax, ay, az = P0[i, 0], P0[i, 1], P0[i, 2]
        bx, by, bz = P1[i, 0], P1[i, 1], P1[i, 2]
        r = R[i % R.shape[0]]
        best = cutoff
        bj = -1
        bt = 0.0
        bnx, bny, bnz = 0.0, 0.0, 0.0
        for j in range(m):
            lb = _sphere_lower_bound(ax, ay, az, bx, by, bz, centre[j, 0], centre[j, 1], centre[j, 2], bound[j]) - r
            if lb >= best:
                continue
            sd, t, nx, ny, nz = seg_obstacle(
                ax, ay, az, bx, by, bz, j, kind, world2object, params, tri_start, tri_count, triangles, tri_sphere, pseudo,
                best + r,
            )  # fmt: skip
            sd -= r
            if sd < best:
                best = sd
                bj = j
                bt = t
                bnx, bny, bnz = nx, ny, nz
        out_sd[i] = best
        out_j[i] = bj
        out_t[i] = bt
        out_n[i, 0] = bnx
        out_n[i, 1] = bny
        out_n[i, 2] = bnz


@numba.njit(cache=True, nogil=True)
def clearance_kernel(
    P0, P1, R, kind, world2object, params, centre, bound, tri_start, tri_count, triangles, tri_sphere, pseudo, cutoff,
    out_sd,
):  # fmt: skip
    """Per capsule, min over obstacles of the signed distance, clipped at ``cutoff``.

    Branch and bound: obstacles are visited nearest bounding sphere first, and one whose sphere
    is no nearer than the best so far is skipped."""
    m = kind.shape[0]
    lbs = np.empty(m)
    for i in range(P0.shape[0]):
        ax, ay, az = P0[i, 0], P0[i, 1], P0[i, 2]
        bx, by, bz = P1[i, 0], P1[i, 1], P1[i, 2]
        r = R[i % R.shape[0]]
        best = cutoff
        for j in range(m):
            lbs[j] = _sphere_lower_bound(ax, ay, az, bx, by, bz, centre[j, 0], centre[j, 1], centre[j, 2], bound[j]) - r
        order = np.argsort(lbs)
        for jj in range(m):
            j = order[jj]
            if lbs[j] >= best:
                break
            sd, _, _, _, _ = seg_obstacle(
                ax, ay, az, bx, by, bz, j, kind, world2object, params, tri_start, tri_count, triangles, tri_sphere,
                pseudo, best + r,
            )  # fmt: skip
            sd -= r
            if sd < best:
                best = sd
        out_sd[i] = best


@numba.njit(cache=True, nogil=True)
def first_below_kernel(
    P0, P1, R, kind, world2object, params, centre, bound, tri_start, tri_count, triangles, tri_sphere, pseudo, margin
):  # fmt: skip
    """Index of the first capsule whose clearance is below ``margin`` (-1 when none): early exit."""
    m = kind.shape[0]
    for i in range(P0.shape[0]):
        ax, ay, az = P0[i, 0], P0[i, 1], P0[i, 2]
        bx, by, bz = P1[i, 0], P1[i, 1], P1[i, 2]
        r = R[i % R.shape[0]]
        for j in range(m):
            lb = _sphere_lower_bound(ax, ay, az, bx, by, bz, centre[j, 0], centre[j, 1], centre[j, 2], bound[j]) - r
            if lb >= margin:
                continue
            sd, _, _, _, _ = seg_obstacle(
                ax, ay, az, bx, by, bz, j, kind, world2object, params, tri_start, tri_count, triangles, tri_sphere, pseudo,
                margin + r,
            )  # fmt: skip
            if sd - r < margin:
                return i
    return -1


@numba.njit(cache=True, nogil=True)
def all_pairs_kernel(
    P0, P1, R, kind, world2object, params, tri_start, tri_count, triangles, tri_sphere, pseudo, out
):  # fmt: skip
    """(n, m) signed distances, every pair evaluated."""
    for i in range(P0.shape[0]):
        for j in range(kind.shape[0]):
            sd, _, _, _, _ = seg_obstacle(
                P0[i, 0], P0[i, 1], P0[i, 2], P1[i, 0], P1[i, 1], P1[i, 2], j, kind, world2object, params,
                tri_start, tri_count, triangles, tri_sphere, pseudo, np.inf,
            )  # fmt: skip
            out[i, j] = sd - R[i % R.shape[0]]


@numba.njit(cache=True, nogil=True)
def all_finite(a):
    """Whether every entry of a float64 array is finite (one pass, no temporaries)."""
    for v in a.ravel():
        if not math.isfinite(v):
            return False
    return True
