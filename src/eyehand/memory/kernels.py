"""Numba kernels of the iconic store: one call per look for the seen objects, one for the unseen,
one per view motion (docs/memory.md#cost).

The arithmetic follows the numpy expressions it replaced operation by operation, so that a run is
the same bit for bit: a (k, 3) @ (3, 3) product as the BLAS kernel computes it (two fused
multiply-adds per entry, ``_mm3``; a one-row product in another order), numpy's order for
``einsum("ij,ij->i")`` (``_dot_e``), plain left-to-right sums where numpy sums left to right, and
``0.0 + x`` where numpy accumulates into zeros (no negative zero comes out). Row layout and codes as in
:mod:`eyehand.memory.iconic`.
"""

from __future__ import annotations

import math

import llvmlite.ir as llvm_ir  # type: ignore[import-untyped]  # numba's own dependency
import numba
import numpy as np
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

# observation flags returned by integrate()
F_FIRST = 1  # first_seen
F_AGAIN = 2  # seen_again
F_MOVED = 4  # moved
F_PARTIAL = 8  # partial (an object entering the cut state, or first seen cut)
F_LOST = 16  # lost (unseen rows)
F_OCCLUDED = 32  # occluded (unseen rows)
F_ABSENT = 64  # expected_but_absent (unseen rows)

# status codes: the order of eyehand.memory.base.Visibility (checked in iconic.py)
SEEN, OUT, OCC, ABS, NOT, PART = 0, 1, 2, 3, 4, 5
OWN = -1


@intrinsic
def _fma(typingctx, a, b, c):
    """a * b + c with one rounding (what the BLAS kernels use)."""
    sig = types.float64(types.float64, types.float64, types.float64)

    def codegen(context, builder, signature, args):
        fnty = llvm_ir.FunctionType(llvm_ir.DoubleType(), [llvm_ir.DoubleType()] * 3)
        fn = cgutils.get_or_insert_function(builder.module, fnty, "llvm.fma.f64")
        return builder.call(fn, args)

    return sig, codegen


@numba.njit(cache=True, nogil=True, inline="always")
def _mm3(x0, x1, x2, A, a):
    """Entry ``a`` of the row (x0, x1, x2) @ A, A (3, 3): as numpy's matmul computes it."""
    return 0.0 + _fma(x2, A[2, a], _fma(x1, A[1, a], x0 * A[0, a]))


@numba.njit(cache=True, nogil=True, inline="always")
def _mm3t(x0, x1, x2, A, a, one):
    """Entry ``a`` of the row (x0, x1, x2) @ A.T; ``one``: the product was of a single row (numpy
    then takes another BLAS path, which sums in another order)."""
    if one:
        return 0.0 + _fma(x2, A[a, 2], _fma(x0, A[a, 0], x1 * A[a, 1]))
    return 0.0 + _fma(x2, A[a, 2], _fma(x1, A[a, 1], x0 * A[a, 0]))


@numba.njit(cache=True, nogil=True, inline="always")
def _dot_e(a0, a1, a2, b0, b1, b2):
    """numpy's einsum("ij,ij->i") for one row of three."""
    return 0.0 + ((a0 * b0 + a2 * b2) + a1 * b1)


@numba.njit(cache=True, nogil=True, inline="always")
def _apply_row(T, p0, p1, p2, out, r, one):
    """out[r] = apply(T, p): p @ T[:3, :3].T + T[:3, 3] (``one``: as for a single point)."""
    out[r, 0] = _mm3t(p0, p1, p2, T, 0, one) + T[0, 3]
    out[r, 1] = _mm3t(p0, p1, p2, T, 1, one) + T[1, 3]
    out[r, 2] = _mm3t(p0, p1, p2, T, 2, one) + T[2, 3]


@numba.njit(cache=True, nogil=True, inline="always")
def _sandwich(M, S, out):
    """out = M @ S @ M.T summed as numpy's einsum("ik,nkl,jl->nij") sums one row."""
    for i in range(3):
        for j in range(3):
            s = 0.0
            for k in range(3):
                a = M[i, k]
                for m in range(3):
                    s += a * S[k, m] * M[j, m]
            out[i, j] = s


@numba.njit(cache=True, nogil=True)
def _refine(M, P, S, z, var, ratio, extra, P_out, S_out, one, Sv):
    """One row of the refinement rule: along each view axis (the columns of M) where
    ``var * ratio < S_axis + extra`` the new estimate ``z`` and its variance replace the place
    ``P`` and that row and column of its covariance ``S``; the other components are kept.
    ``Sv`` (3, 3) is scratch; ``S_out`` may not be ``S``."""
    _sandwich(M.T, S, Sv)  # M.T @ S @ M, numpy's einsum("ki,nkl,lj->nij") order
    t0 = var[0] * ratio < Sv[0, 0] + extra
    t1 = var[1] * ratio < Sv[1, 1] + extra
    t2 = var[2] * ratio < Sv[2, 2] + extra
    d0, d1, d2 = z[0] - P[0], z[1] - P[1], z[2] - P[2]
    w0 = _mm3(d0, d1, d2, M, 0) * (1.0 if t0 else 0.0)
    w1 = _mm3(d0, d1, d2, M, 1) * (1.0 if t1 else 0.0)
    w2 = _mm3(d0, d1, d2, M, 2) * (1.0 if t2 else 0.0)
    for a in range(3):
        P_out[a] = P[a] + _mm3t(w0, w1, w2, M, a, one)
    take = (t0, t1, t2)
    for i in range(3):
        ti = take[i]
        vt = var[i] * (1.0 if ti else 0.0)
        for j in range(3):
            keep = (not ti) and (not take[j])
            Sv[i, j] = Sv[i, j] * (1.0 if keep else 0.0) + vt * (1.0 if i == j else 0.0)
    _sandwich(M, Sv, S_out)


@numba.njit(cache=True, nogil=True)
def integrate(
    ids,
    item_lut,
    sph,
    times,
    pix,
    cut,
    sig,
    lut,
    st_ids,
    st_item,
    st_P_anchor,
    st_P_view,
    st_P_ref,
    st_U_anchor,
    st_time,
    st_dist,
    st_pix,
    st_status,
    st_S_ref,
    st_S_est,
    st_ref_cut,
    n,
    V2A,
    A2V,
    unc,
    moved_min,
    moved_nsig,
    refine_ratio,
    rows_out,
    flags_out,
    disp_out,
):
    """Store one look's observations (k of them) in the rows; the store has room for n + k rows.

    ``sph`` (k, 3): the observations' (distance, azimuth, elevation), made into view-frame points
    as ``transforms.cartesian_from_spherical`` makes them; ``item_lut``: id -> item id (every id
    resolved). ``unc`` = (sigma0_depth, k_depth, exponent, lateral_ratio, reference_distance,
    scale_with_distance). Observations of the own body (item ``OWN``) are skipped
    (``rows_out`` -1). Fills ``rows_out`` (k,), ``flags_out`` (k,) (F_* bits) and ``disp_out``
    (k,) (the displacement of a moved one). Returns the new row count.

    Pass 1 decides from the old state (moved, which refinements); pass 2 writes. The number of
    rows in each of numpy's batched products is counted first, since a one-row product sums in
    another order (``_mm3t``).
    """
    k = len(ids)
    items = np.empty(k, dtype=np.int64)
    for j in range(k):
        items[j] = item_lut[ids[j]]
    M = V2A[:3, :3]
    sigma0, k_depth, expo, lat_ratio, ref_d, scale_on = unc[0], unc[1], unc[2], unc[3], unc[4], unc[5]
    k_eff = 0
    for j in range(k):
        if items[j] != OWN:
            k_eff += 1
    one = k_eff == 1
    Z = np.empty((k, 3))
    U = np.empty((k, 3))
    VAR = np.empty((k, 3))
    S_new = np.zeros((k, 3, 3))
    SD2 = np.empty(k)
    MOVED = np.zeros(k, dtype=np.bool_)
    n_ref = 0  # rows whose settled place a cut view refines (one batch in numpy)
    n_part = 0  # rows whose belief a cut view refines
    for j in range(k):
        flags_out[j] = 0
        disp_out[j] = 0.0
        rows_out[j] = -1
        if items[j] == OWN:
            continue
        oid = ids[j]
        dj, chi, psi = sph[j, 0], sph[j, 1], sph[j, 2]
        c_psi = math.cos(psi)  # cartesian_from_spherical, the same operations
        p0 = dj * c_psi * math.sin(chi)
        p1 = dj * c_psi * math.cos(chi)
        p2 = dj * math.sin(psi)
        _apply_row(V2A, p0, p1, p2, Z, j, one)
        u0, u1, u2 = p0 / dj, p1 / dj, p2 / dj
        for a in range(3):
            U[j, a] = _mm3t(u0, u1, u2, M, a, one)
        vmax = -1.0
        for a in range(3):
            v = sig[j, a] * sig[j, a]
            VAR[j, a] = v
            if v > vmax:
                vmax = v
        c_j = cut[j]
        obj = items[j] == oid
        if obj and (c_j != 0 or vmax > 0.0):
            for i in range(3):
                for m in range(3):
                    s = 0.0
                    for a in range(3):
                        s += M[i, a] * VAR[j, a] * M[m, a]
                    S_new[j, i, m] = s
        r = lut[oid]
        rows_out[j] = r
        if r < 0:
            continue
        prev = st_status[r]
        d0, d1, d2 = Z[j, 0] - st_P_ref[r, 0], Z[j, 1] - st_P_ref[r, 1], Z[j, 2] - st_P_ref[r, 2]
        dn = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        age = times[j] - st_time[r]
        if age < 0.0:
            age = 0.0
        if expo == 0.5:  # numpy's power takes these exponents as sqrt, square, identity
            ta = math.sqrt(age)
        elif expo == 2.0:
            ta = age * age
        elif expo == 1.0:
            ta = age
        else:
            ta = age**expo
        scale = st_dist[r] / ref_d if scale_on != 0.0 else 1.0
        sd = scale * (sigma0 + k_depth * ta)
        sl = sd / lat_ratio
        SD2[j] = sd * sd
        if dn > 0.0:
            h0, h1, h2 = d0 / dn, d1 / dn, d2 / dn
            c = _dot_e(h0, h1, h2, st_U_anchor[r, 0], st_U_anchor[r, 1], st_U_anchor[r, 2])
        else:
            h0, h1, h2 = 0.0, 0.0, 0.0
            c = 1.0
        var_along = sd * sd * c * c + sl * sl * (1.0 - c * c)
        if obj:
            quad = 0.0
            h = (h0, h1, h2)
            for i in range(3):
                for m in range(3):
                    quad += h[i] * st_S_ref[r, i, m] * h[m]
            w0 = _mm3(h0, h1, h2, M, 0)
            w1 = _mm3(h0, h1, h2, M, 1)
            w2 = _mm3(h0, h1, h2, M, 2)
            var_along = var_along + (quad + _dot_e(w0 * w0, w1 * w1, w2 * w2, VAR[j, 0], VAR[j, 1], VAR[j, 2]))
        thr = moved_nsig * math.sqrt(var_along)
        if moved_min > thr:
            thr = moved_min
        moved = dn > thr
        MOVED[j] = moved
        fl = 0
        if prev != SEEN and prev != PART:
            fl |= F_AGAIN
        if moved:
            fl |= F_MOVED
            disp_out[j] = dn
        if c_j != 0 and prev != PART and obj:
            fl |= F_PARTIAL
        flags_out[j] = fl
        if obj and not moved:
            if st_ref_cut[r]:
                n_ref += 1
            if c_j != 0:
                n_part += 1
    P_b = np.empty(3)
    S_b = np.empty((3, 3))
    Sv = np.empty((3, 3))
    for j in range(k):
        if items[j] == OWN:
            continue
        oid = ids[j]
        c_j = cut[j]
        r = rows_out[j]
        obj = items[j] == oid
        P_new0, P_new1, P_new2 = Z[j, 0], Z[j, 1], Z[j, 2]
        if r >= 0:
            if obj and not MOVED[j]:
                if st_ref_cut[r]:
                    _refine(M, st_P_ref[r], st_S_ref[r], Z[j], VAR[j], refine_ratio, 0.0, P_b, S_b, n_ref == 1, Sv)
                    st_P_ref[r, :] = P_b
                    st_S_ref[r, :, :] = S_b
                    st_ref_cut[r] = c_j != 0
                if c_j != 0:
                    _refine(
                        M,
                        st_P_anchor[r],
                        st_S_est[r],
                        Z[j],
                        VAR[j],
                        1.0 / refine_ratio,
                        SD2[j],
                        P_b,
                        S_b,
                        n_part == 1,
                        Sv,
                    )
                    P_new0, P_new1, P_new2 = P_b[0], P_b[1], P_b[2]
                    S_new[j, :, :] = S_b
            if MOVED[j]:
                st_P_ref[r, :] = Z[j]
                st_S_ref[r, :, :] = S_new[j]
                st_ref_cut[r] = c_j != 0
        else:
            r = n
            n += 1
            rows_out[j] = r
            st_ids[r] = oid
            st_item[r] = items[j]
            st_P_ref[r, :] = Z[j]
            st_S_ref[r, :, :] = S_new[j]
            st_ref_cut[r] = c_j != 0
            lut[oid] = r
            fl = F_FIRST
            if c_j != 0 and obj:
                fl |= F_PARTIAL
            flags_out[j] = fl
        st_P_anchor[r, 0] = P_new0
        st_P_anchor[r, 1] = P_new1
        st_P_anchor[r, 2] = P_new2
        _apply_row(A2V, P_new0, P_new1, P_new2, st_P_view, r, one)
        st_S_est[r, :, :] = S_new[j]
        st_U_anchor[r, :] = U[j]
        st_time[r] = times[j]
        st_dist[r] = sph[j, 0]
        st_pix[r] = pix[j]
        st_status[r] = PART if c_j != 0 else SEEN
    return n


@numba.njit(cache=True, nogil=True)
def unknown_items(ids, item_lut):
    """``(top, unknown)``: the largest id, and the ids (in order) with no item in ``item_lut`` yet
    (0 there, or beyond its end)."""
    n = len(item_lut)
    top = 0
    m = 0
    for i in ids:
        if i > top:
            top = i
        if i >= n or item_lut[i] == 0:
            m += 1
    out = np.empty(m, dtype=np.int64)
    m = 0
    for i in ids:
        if i >= n or item_lut[i] == 0:
            out[m] = i
            m += 1
    return top, out


@numba.njit(cache=True, nogil=True)
def unseen_rows(n, seen_rows):
    """The rows of 0..n-1 not in ``seen_rows``, ascending."""
    mark = np.ones(n, dtype=np.bool_)
    for r in seen_rows:
        mark[r] = False
    m = 0
    for r in range(n):
        if mark[r]:
            m += 1
    out = np.empty(m, dtype=np.int64)
    m = 0
    for r in range(n):
        if mark[r]:
            out[m] = r
            m += 1
    return out


@numba.njit(cache=True, nogil=True)
def classify_unseen(rows, in_view, covered, has_view, st_status, st_pix, min_absent_pixels, flags_out):
    """Set the status of the unseen ``rows`` from the view query (``has_view`` False: NOT for all)
    and fill ``flags_out`` with F_LOST / F_OCCLUDED / F_ABSENT."""
    for j in range(len(rows)):
        r = rows[j]
        prev = st_status[r]
        if not has_view:
            new = NOT
        elif not in_view[j]:
            new = OUT
        elif covered[j]:
            new = OCC
        else:
            p = st_pix[r]
            # an object last seen with only a few pixels can drop out of a look by pixel
            # quantisation alone: not seeing it then is no evidence that it is gone
            new = ABS if (p == 0 or p >= min_absent_pixels) else NOT
        st_status[r] = new
        fl = 0
        if prev == SEEN or prev == PART:
            fl |= F_LOST
        if new == OCC and prev != OCC:
            fl |= F_OCCLUDED
        elif new == ABS and prev != ABS:
            fl |= F_ABSENT
        flags_out[j] = fl


@numba.njit(cache=True, nogil=True)
def seen_in_cones(st_status, st_ids, st_items, st_P_view, n, cos_look, cos_scene, has_scene):
    """The rows seen at the last look (SEEN or PARTIAL), storage order: their ids, items, and
    whether each lies within the look cone / the scene cone of the line of sight (view +y),
    ``P_y >= cos(cone) * |P|``."""
    m = 0
    for r in range(n):
        if st_status[r] == SEEN or st_status[r] == PART:
            m += 1
    ids = np.empty(m, dtype=np.int64)
    items = np.empty(m, dtype=np.int64)
    looked = np.empty(m, dtype=np.bool_)
    scene = np.zeros(m, dtype=np.bool_)
    m = 0
    for r in range(n):
        if st_status[r] == SEEN or st_status[r] == PART:
            x, y, z = st_P_view[r, 0], st_P_view[r, 1], st_P_view[r, 2]
            norm = math.sqrt(x * x + y * y + z * z)
            ids[m] = st_ids[r]
            items[m] = st_items[r]
            looked[m] = y >= cos_look * norm
            if has_scene:
                scene[m] = y >= cos_scene * norm
            m += 1
    return ids, items, looked, scene


@numba.njit(cache=True, nogil=True)
def seen_items_in_cones(st_status, st_ids, st_items, st_P_view, n, cos_look, cos_scene, has_scene, outside_lut):
    """What a layered memory needs of the last look, as ``seen_in_cones`` finds it, without
    duplicates: the seen items, those within the look cone and those within the scene cone (each
    ascending, unique), and the seen ids marked in ``outside_lut`` (storage order), whose marks are
    cleared (seen: in the iconic layer again)."""
    ids, items, looked, scene = seen_in_cones(st_status, st_ids, st_items, st_P_view, n, cos_look, cos_scene, has_scene)
    m = len(ids)
    nl = len(outside_lut)
    c = 0
    for q in range(m):
        i = ids[q]
        if i < nl and outside_lut[i] != 0:
            c += 1
    back = np.empty(c, dtype=np.int64)
    c = 0
    for q in range(m):
        i = ids[q]
        if i < nl and outside_lut[i] != 0:
            back[c] = i
            outside_lut[i] = 0
            c += 1
    return np.unique(items), np.unique(items[looked]), np.unique(items[scene]), back


@numba.njit(cache=True, nogil=True)
def leaving_iconic(ids, times, outside_sorted, t, max_age, capacity):
    """Rows that leave the iconic layer at ``t``: those in it (id not in ``outside_sorted``, an
    ascending array) seen more than ``max_age`` s ago (``max_age`` < 0: no limit), then beyond
    ``capacity`` (< 0: no limit) the least recently seen (among equal times the larger id goes).
    Returns the rows, ascending."""
    n = len(ids)
    inside = np.ones(n, dtype=np.bool_)
    if len(outside_sorted):
        for r in range(n):
            i = np.searchsorted(outside_sorted, ids[r])
            if i < len(outside_sorted) and outside_sorted[i] == ids[r]:
                inside[r] = False
    keep = inside.copy()
    if max_age >= 0.0:
        for r in range(n):
            if not ((t - times[r]) <= max_age):
                keep[r] = False
    if capacity >= 0:
        m = 0
        for r in range(n):
            if keep[r]:
                m += 1
        if m > capacity:
            alive = np.empty(m, dtype=np.int64)
            m = 0
            for r in range(n):
                if keep[r]:
                    alive[m] = r
                    m += 1
            # np.lexsort((ids, -times)): most recent first, then the smaller id
            o1 = np.argsort(ids[alive], kind="mergesort")
            a1 = alive[o1]
            o2 = np.argsort(-times[a1], kind="mergesort")
            order = a1[o2]
            for q in range(capacity, m):
                keep[order[q]] = False
    c = 0
    for r in range(n):
        if inside[r] and not keep[r]:
            c += 1
    out = np.empty(c, dtype=np.int64)
    c = 0
    for r in range(n):
        if inside[r] and not keep[r]:
            out[c] = r
            c += 1
    return out


@numba.njit(cache=True, nogil=True)
def leaving_iconic_lut(ids, times, outside_lut, t, max_age, capacity):
    """Rows that leave the iconic layer at ``t`` (see :func:`leaving_iconic`), the ids outside it
    given as an id-indexed mark array (``outside_lut[id]`` nonzero; ids beyond its end are inside)."""
    n = len(ids)
    inside = np.ones(n, dtype=np.bool_)
    nl = len(outside_lut)
    for r in range(n):
        i = ids[r]
        if i < nl and outside_lut[i] != 0:
            inside[r] = False
    keep = inside.copy()
    if max_age >= 0.0:
        for r in range(n):
            if not ((t - times[r]) <= max_age):
                keep[r] = False
    if capacity >= 0:
        m = 0
        for r in range(n):
            if keep[r]:
                m += 1
        if m > capacity:
            alive = np.empty(m, dtype=np.int64)
            m = 0
            for r in range(n):
                if keep[r]:
                    alive[m] = r
                    m += 1
            # np.lexsort((ids, -times)): most recent first, then the smaller id
            o1 = np.argsort(ids[alive], kind="mergesort")
            a1 = alive[o1]
            o2 = np.argsort(-times[a1], kind="mergesort")
            order = a1[o2]
            for q in range(capacity, m):
                keep[order[q]] = False
    c = 0
    for r in range(n):
        if inside[r] and not keep[r]:
            c += 1
    out = np.empty(c, dtype=np.int64)
    c = 0
    for r in range(n):
        if inside[r] and not keep[r]:
            out[c] = r
            c += 1
    return out


@numba.njit(cache=True, nogil=True)
def losing_rows(ids, items, outside_lut, left_rows, dropped_sorted):
    """The rows (ascending) outside the iconic layer (``outside_lut[id]`` nonzero) that are in
    ``left_rows`` or whose item is in ``dropped_sorted`` (ascending): the candidates to forget."""
    n = len(ids)
    mark = np.zeros(n, dtype=np.bool_)
    for r in left_rows:
        mark[r] = True
    nl, nd = len(outside_lut), len(dropped_sorted)
    c = 0
    for r in range(n):
        i = ids[r]
        if not (i < nl and outside_lut[i] != 0):
            mark[r] = False
            continue
        if not mark[r] and nd:
            q = np.searchsorted(dropped_sorted, items[r])
            mark[r] = q < nd and dropped_sorted[q] == items[r]
        if mark[r]:
            c += 1
    out = np.empty(c, dtype=np.int64)
    c = 0
    for r in range(n):
        if mark[r]:
            out[c] = r
            c += 1
    return out


@numba.njit(cache=True, nogil=True)
def mark_ids(lut, ids, value):
    """lut[id] = value for the ids (those beyond its end skipped)."""
    n = len(lut)
    for i in ids:
        if i < n:
            lut[i] = value


@numba.njit(cache=True, nogil=True)
def pose_close(A, B, atol):
    """max |A - B| <= atol over the (4, 4) entries."""
    d = 0.0
    for i in range(4):
        for j in range(4):
            e = abs(A[i, j] - B[i, j])
            if e > d:
                d = e
    return d <= atol


@numba.njit(cache=True, nogil=True)
def set_pose(T, V2A, A2V, P_anchor, P_view, n):
    """V2A = T, A2V = its rigid inverse (as transforms.invert computes it), and the rows
    re-expressed: P_view[:n] = apply(A2V, P_anchor[:n])."""
    for i in range(4):
        for j in range(4):
            V2A[i, j] = T[i, j]
    for i in range(3):
        for j in range(3):
            A2V[i, j] = T[j, i]
        A2V[3, i] = 0.0
    A2V[3, 3] = 1.0
    t0, t1, t2 = T[0, 3], T[1, 3], T[2, 3]
    for a in range(3):  # -R.T @ t, as the BLAS matrix-vector product sums it
        A2V[a, 3] = 0.0 + _fma(-T[2, a], t2, _fma(-T[1, a], t1, -T[0, a] * t0))
    one = n == 1
    for r in range(n):
        _apply_row(A2V, P_anchor[r, 0], P_anchor[r, 1], P_anchor[r, 2], P_view, r, one)


@numba.njit(cache=True, nogil=True)
def query_image(rows, P_view, id_img, depth_img, cam, margin, in_view_out, covered_out):
    """A vision percept's place queries for the rows' places, as ``Percept.places_in_view`` and
    ``Percept.places_covered`` answer them: in the frustum (near..far, within the half-angle
    tangents), and, for those in it, a nearer surface (an id, a depth less than the place's minus
    ``margin``) at the pixel the place projects to. ``cam`` = (cx, cy, fx, fy, width, height,
    near, far, tan_half_h, tan_half_v)."""
    cx, cy, fx, fy = cam[0], cam[1], cam[2], cam[3]
    width, height = int(cam[4]), int(cam[5])
    near, far, tan_h, tan_v = cam[6], cam[7], cam[8], cam[9]
    for q in range(len(rows)):
        r = rows[q]
        x, y, z = P_view[r, 0], P_view[r, 1], P_view[r, 2]
        ok = (y >= near) and (y <= far) and (abs(x) <= y * tan_h) and (abs(z) <= y * tan_v)
        in_view_out[q] = ok
        covered_out[q] = False
        if ok:
            i = min(int(math.floor(cx + fx * x / y)), width - 1)
            j = min(int(math.floor(cy - fy * z / y)), height - 1)
            covered_out[q] = id_img[j, i] != 0 and depth_img[j, i] < y - margin


@numba.njit(cache=True, nogil=True)
def unseen_look(n, seen_rows, P_view, id_img, depth_img, cam, margin, st_status, st_pix, st_ids, min_absent_pixels):
    """``unseen_rows``, ``query_image`` on a vision percept's images and ``classify_unseen`` in one
    call: returns the unseen rows (ascending), their F_* flags and their ids."""
    rows = unseen_rows(n, seen_rows)
    m = len(rows)
    in_view = np.empty(m, dtype=np.bool_)
    covered = np.empty(m, dtype=np.bool_)
    query_image(rows, P_view, id_img, depth_img, cam, margin, in_view, covered)
    flags = np.empty(m, dtype=np.int64)
    classify_unseen(rows, in_view, covered, True, st_status, st_pix, min_absent_pixels, flags)
    ids = np.empty(m, dtype=np.int64)
    for q in range(m):
        ids[q] = st_ids[rows[q]]
    return rows, flags, ids


F_FORGOT = 128  # forgotten (by the store's own limits)


@numba.njit(cache=True, nogil=True)
def gather_events(f_seen, ids_seen, disp_seen, f_unseen, ids_unseen, f_forgot, ids_forgot, bit_order, seg, mute):
    """A look's events from its flags, in delivery order: by id, then kind (``bit_order[b]``, the
    KIND_ORDER of flag bit ``1 << b``), ties in the order gathered (seen rows, unseen rows,
    forgotten rows; within a row by bit). ``F_OCCLUDED`` excludes ``F_ABSENT``.

    Returns ``(kind_order, ids, disp, keep)`` (m,) each: ``disp`` the flagged row's displacement
    for every event of a seen row (NaN otherwise); ``keep`` False for the events about body
    segments (``seg[id]`` nonzero) when ``mute``.
    """
    cap = 8 * (len(f_seen) + len(f_unseen) + len(f_forgot))
    key = np.empty(cap, dtype=np.int64)
    kind = np.empty(cap, dtype=np.int64)
    oid = np.empty(cap, dtype=np.int64)
    disp = np.empty(cap, dtype=np.float64)
    m = 0
    for part in range(3):
        fl = f_seen if part == 0 else (f_unseen if part == 1 else f_forgot)
        ids = ids_seen if part == 0 else (ids_unseen if part == 1 else ids_forgot)
        for j in range(len(fl)):
            f = fl[j]
            if f == 0:
                continue
            i = ids[j]
            for b in range(8):
                bit = 1 << b
                if (f & bit) == 0:
                    continue
                if bit == F_ABSENT and (f & F_OCCLUDED) != 0:
                    continue
                key[m] = i * 16 + bit_order[b]
                kind[m] = bit_order[b]
                oid[m] = i
                disp[m] = disp_seen[j] if part == 0 else np.nan
                m += 1
    order = np.argsort(key[:m], kind="mergesort")
    k_out = np.empty(m, dtype=np.int64)
    i_out = np.empty(m, dtype=np.int64)
    d_out = np.empty(m, dtype=np.float64)
    keep = np.empty(m, dtype=np.bool_)
    for q in range(m):
        s = order[q]
        k_out[q] = kind[s]
        i = oid[s]
        i_out[q] = i
        d_out[q] = disp[s]
        keep[q] = not (mute and i < len(seg) and seg[i] != 0)
    return k_out, i_out, d_out, keep


@numba.njit(cache=True, nogil=True)
def compact_rows(rows, n, ids, P_anchor, P_view, P_ref, U_anchor, time, dist, pix, status, S_ref, S_est, item, ref_cut):
    """Drop ``rows`` from the first ``n`` rows of the store's arrays, the others moved up in order
    (as ``arr[:m] = arr[:n][keep]``). Returns the new count ``m``."""
    keep = np.ones(n, dtype=np.bool_)
    for r in rows:
        keep[r] = False
    m = 0
    for r in range(n):
        if not keep[r]:
            continue
        if m != r:
            ids[m] = ids[r]
            time[m] = time[r]
            dist[m] = dist[r]
            pix[m] = pix[r]
            status[m] = status[r]
            item[m] = item[r]
            ref_cut[m] = ref_cut[r]
            for a in range(3):
                P_anchor[m, a] = P_anchor[r, a]
                P_view[m, a] = P_view[r, a]
                P_ref[m, a] = P_ref[r, a]
                U_anchor[m, a] = U_anchor[r, a]
                for b in range(3):
                    S_ref[m, a, b] = S_ref[r, a, b]
                    S_est[m, a, b] = S_est[r, a, b]
        m += 1
    return m


@numba.njit(cache=True, nogil=True)
def compact_rows_lut(
    rows, n, lut, ids, P_anchor, P_view, P_ref, U_anchor, time, dist, pix, status, S_ref, S_est, item, ref_cut
):
    """``compact_rows`` (``rows`` not empty) and the id -> row lookup kept: the removed ids -1, the
    rows from the first removed one on at their new places. Returns the new count."""
    r0 = rows[0]
    for r in rows:
        lut[ids[r]] = -1
        if r < r0:
            r0 = r
    m = compact_rows(
        rows, n, ids, P_anchor, P_view, P_ref, U_anchor, time, dist, pix, status, S_ref, S_est, item, ref_cut
    )
    for r in range(r0, m):
        lut[ids[r]] = r
    return m


@numba.njit(cache=True, nogil=True)
def rigid_ok(T, tol):
    """The test of ``validate.check_rigid_transform`` on a float64 (4, 4) array, the same
    arithmetic: finite, last row (0, 0, 0, 1), rows of the rotation orthonormal within ``tol``,
    determinant > 0."""
    for i in range(4):
        for j in range(4):
            if not math.isfinite(T[i, j]):
                return False
    if not (T[3, 0] == 0.0 and T[3, 1] == 0.0 and T[3, 2] == 0.0 and T[3, 3] == 1.0):
        return False
    a, b, c = T[0, 0], T[0, 1], T[0, 2]
    d, e, f = T[1, 0], T[1, 1], T[1, 2]
    g, h, i = T[2, 0], T[2, 1], T[2, 2]
    if (
        abs(a * a + b * b + c * c - 1.0) > tol
        or abs(d * d + e * e + f * f - 1.0) > tol
        or abs(g * g + h * h + i * i - 1.0) > tol
        or abs(a * d + b * e + c * f) > tol
        or abs(a * g + b * h + c * i) > tol
        or abs(d * g + e * h + f * i) > tol
    ):
        return False
    return a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g) > 0.0
