"""The memory kernels (eyehand.memory.kernels) against the numpy code they replaced.

``NumpyIconic`` is an IconicMemory whose look integration, unseen classification and view motion
are the numpy expressions of the previous implementation (kept here as the reference). Over seeded
random looks (random poses and the identity, one-observation looks, cut boxes, estimate sigmas,
moved objects, bodies and the own body, random view queries) both give the same events and the
same store; on the machine the goldens come from the floats agree bit for bit (the kernels follow
numpy's order of operations), here to 1e-12 m so that another BLAS build does not fail the test.
``seen_in_cones`` and ``leaving_iconic`` (no BLAS in them) are checked against the numpy
expressions they replaced for exact equality, over seeded random stores (ties, cone edges, stale
rows beyond the count, every status).
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from eyehand.memory import IconicMemory, LayeredMemory, Retention, iconic
from eyehand.memory.events import EventKind, EventLog, LazyEvents, MemoryEvent
from eyehand.transforms import apply, cartesian_from_spherical, invert
from eyehand.validate import check_rigid_transform
from eyehand.vision.observation import Observation

FIELDS = (
    "_ids",
    "_P_anchor",
    "_P_view",
    "_P_ref",
    "_U_anchor",
    "_time",
    "_dist",
    "_pix",
    "_status",
    "_S_ref",
    "_S_est",
    "_item",
    "_ref_cut",
)


class NumpyIconic(IconicMemory):
    """The previous numpy implementation of the per-look update (the reference)."""

    def _integrate(self, observations: list[Observation], t: float, events: list) -> np.ndarray:
        """Store the seen objects; first_seen / seen_again / moved / partial. Returns their rows."""
        k = len(observations)
        if k == 0:
            return np.zeros(0, dtype=np.int64)
        ids, sph, times, pix, cut, sig = iconic.observation_arrays(observations)  # the same inputs
        items = self._items_of(ids)
        mine = items == iconic._OWN
        if mine.any():  # the agent's own body is never an item of its memory
            keep = ~mine
            ids, sph, pix, times, cut, sig, items = (
                ids[keep],
                sph[keep],
                pix[keep],
                times[keep],
                cut[keep],
                sig[keep],
                items[keep],
            )
            k = len(ids)
            if k == 0:
                return np.zeros(0, dtype=np.int64)
        P_view = cartesian_from_spherical(sph)
        M = self._view2anchor[:3, :3]
        P_anchor = apply(self._view2anchor, P_view)
        U_anchor = (P_view / sph[:, :1]) @ M.T
        var = sig * sig  # (k, 3) variances of the new estimates along the view axes
        top = int(ids.max())
        if top >= len(self._lut):
            lut = np.full(max(2 * len(self._lut), top + 1), -1, dtype=np.int64)
            lut[: len(self._lut)] = self._lut
            self._lut = lut
        rows = self._lut[ids]
        old = rows >= 0
        status = np.where(cut != 0, iconic._PART, iconic._SEEN).astype(np.int8)
        obj = items == ids  # objects (not body segments): quality terms and the partial event
        P_new = P_anchor.copy()  # the belief after this look (refined, not replaced, where cut)
        S_new = np.zeros((k, 3, 3))
        # body segments move with their bodies all the time: the paper's rule (last look replaces,
        # age sigma only) is kept for them, and a crowd look of hundreds of them stays cheap
        q_all = np.nonzero(obj & (cut != 0) | obj & (var.max(axis=1) > 0.0))[0] if k else np.zeros(0, np.int64)
        if len(q_all):
            S_new[q_all] = _rotate(M, var[q_all])

        if old.any():
            r = rows[old]
            prev_status = self._status[r]
            z = P_anchor[old]
            disp = z - self._P_ref[r]
            dn = np.linalg.norm(disp, axis=1)
            age = np.maximum(times[old] - self._time[r], 0.0)
            sd, sl = self.uncertainty.sigmas(age, self._dist[r])
            with np.errstate(invalid="ignore", divide="ignore"):
                dhat = np.where(dn[:, None] > 0.0, disp / dn[:, None], 0.0)
            c = np.where(dn > 0.0, np.einsum("ij,ij->i", dhat, self._U_anchor[r]), 1.0)
            var_along = sd * sd * c * c + sl * sl * (1.0 - c * c)
            # objects: + the settled place's estimate quality + the new estimate's
            q = np.nonzero(obj[old])[0]
            if len(q):
                dq = dhat[q]
                var_along[q] += np.einsum("ni,nij,nj->n", dq, self._S_ref[r[q]], dq) + np.einsum(
                    "ni,ni->n", (dq @ M) ** 2, var[old][q]
                )
            moved = dn > np.maximum(self.moved_min_distance, self.moved_n_sigma * np.sqrt(var_along))
            again = (prev_status != iconic._SEEN) & (prev_status != iconic._PART)
            ids_old = ids[old]
            entering = (status[old] == iconic._PART) & (prev_status != iconic._PART) & obj[old]
            for j in np.nonzero(again | moved | entering)[0]:  # only the objects with news
                if again[j]:
                    events.append(self._event(t, EventKind.SEEN_AGAIN, ids_old[j]))
                if moved[j]:
                    events.append(self._event(t, EventKind.MOVED, ids_old[j], displacement=float(dn[j])))
                if entering[j]:
                    events.append(self._event(t, EventKind.PARTIAL, ids_old[j]))
            still = q[~moved[q]] if len(q) else q
            cut_old = cut[old]
            # settled place: refined along the view axes where the new estimate is much better
            # (only a place settled from a cut view can gain that much)
            ref_cut = still[self._ref_cut[r[still]]] if len(still) else still
            if len(ref_cut):
                rs = r[ref_cut]
                self._P_ref[rs], self._S_ref[rs] = _refine(
                    M, self._P_ref[rs], self._S_ref[rs], z[ref_cut], var[old][ref_cut], iconic._REFINE_RATIO, 0.0
                )
                self._ref_cut[rs] = cut_old[ref_cut] != 0
            # belief: a cut view gives its estimate along the axes where it is about as good as the
            # belief (with its age) and keeps the belief along the axes it cut; a whole view replaces
            part = still[cut_old[still] != 0] if len(still) else still
            if len(part):
                rs = r[part]
                Pb, Sb = _refine(
                    M,
                    self._P_anchor[rs],
                    self._S_est[rs],
                    z[part],
                    var[old][part],
                    1.0 / iconic._REFINE_RATIO,
                    (sd * sd)[part],
                )
                idx = np.nonzero(old)[0][part]
                P_new[idx], S_new[idx] = Pb, Sb
            rm = r[moved]
            self._P_ref[rm] = z[moved]
            self._S_ref[rm] = S_new[np.nonzero(old)[0][moved]]
            self._ref_cut[rm] = cut_old[moved] != 0

        new = ~old
        if new.any():
            m = int(new.sum())
            if self._n + m > len(self._ids):
                self._alloc(max(2 * len(self._ids), self._n + m))
            r_new = np.arange(self._n, self._n + m)
            rows[new] = r_new
            self._ids[r_new] = ids[new]
            self._item[r_new] = items[new]
            self._P_ref[r_new] = P_anchor[new]
            self._S_ref[r_new] = S_new[new]
            self._ref_cut[r_new] = cut[new] != 0
            self._lut[ids[new]] = r_new
            self._n += m
            for oid, st, o in zip(ids[new].tolist(), status[new].tolist(), obj[new].tolist()):
                events.append(self._event(t, EventKind.FIRST_SEEN, oid))
                if st == iconic._PART and o:
                    events.append(self._event(t, EventKind.PARTIAL, oid))

        self._P_anchor[rows] = P_new
        self._P_view[rows] = apply(self._anchor2view, P_new)
        self._S_est[rows] = S_new
        self._U_anchor[rows] = U_anchor
        self._time[rows] = times
        self._dist[rows] = sph[:, 0]
        self._pix[rows] = pix
        self._status[rows] = status
        return rows

    def _classify_unseen(self, seen_rows: np.ndarray, t: float, view, events: list) -> None:
        n = self._n
        unseen = np.ones(n, dtype=bool)
        unseen[seen_rows] = False
        r = np.nonzero(unseen)[0]
        if len(r) == 0:
            return
        prev = self._status[r].copy()
        if view is None:
            new = np.full(len(r), iconic._NOT, dtype=np.int8)
        else:
            P = self._P_view[r]
            in_view = iconic._batched(view, "places_in_view", "place_in_view", P)
            covered = np.zeros(len(r), dtype=bool)
            if in_view.any():
                covered[in_view] = iconic._batched(view, "places_covered", "place_covered", P[in_view])
            # an object last seen with only a few pixels can drop out of a look by pixel
            # quantisation alone: not seeing it then is no evidence that it is gone
            big = (self._pix[r] == 0) | (self._pix[r] >= iconic.MIN_ABSENT_PIXELS)  # 0: not from an image
            new = np.where(
                in_view, np.where(covered, iconic._OCC, np.where(big, iconic._ABS, iconic._NOT)), iconic._OUT
            ).astype(np.int8)
        self._status[r] = new
        was_seen = (prev == iconic._SEEN) | (prev == iconic._PART)
        for j in np.nonzero(was_seen | ((new != prev) & ((new == iconic._OCC) | (new == iconic._ABS))))[0]:
            oid = self._ids[r[j]]
            if was_seen[j]:
                events.append(self._event(t, EventKind.LOST, oid))
            if new[j] == iconic._OCC and prev[j] != iconic._OCC:
                events.append(self._event(t, EventKind.OCCLUDED, oid))
            elif new[j] == iconic._ABS and prev[j] != iconic._ABS:
                events.append(self._event(t, EventKind.EXPECTED_BUT_ABSENT, oid))

    def _set_pose(self, T: np.ndarray) -> None:
        self._view2anchor = T.copy()
        self._anchor2view = invert(T)
        n = self._n
        if n:
            self._P_view[:n] = apply(self._anchor2view, self._P_anchor[:n])

    def on_view_moved(self, old_eye2world: np.ndarray, new_eye2world: np.ndarray) -> None:
        """The view frame moved from ``old_eye2world`` to ``new_eye2world`` (the agent's own motion).

        When ``old_eye2world`` is the pose memory already tracks (to 1e-9), the new pose is taken as
        is (exact, nothing accumulates); otherwise the relative motion is composed onto the tracked
        pose.
        """
        old = check_rigid_transform("old_eye2world", old_eye2world)
        new = check_rigid_transform("new_eye2world", new_eye2world)
        if np.abs(old - self._view2anchor).max() <= iconic._POSE_MATCH_ATOL:
            self._set_pose(new)
        else:
            self._set_pose(self._view2anchor @ invert(old) @ new)


def _rotate(M: np.ndarray, var: np.ndarray) -> np.ndarray:
    """(n, 3) variances along the view axes -> (n, 3, 3) covariances in the anchor frame."""
    return np.einsum("ik,nk,jk->nij", M, var, M)


def _refine(M, P, S, z, var, ratio, extra):
    """Take the new estimates ``z`` (n, 3) (variances ``var`` (n, 3) along the view axes, whose
    anchor-frame directions are the columns of ``M``) into the places ``P`` (n, 3) with covariance
    ``S`` (n, 3, 3): along each view axis where ``var * ratio < S_axis + extra`` the component
    of ``z`` replaces that of ``P`` (and its variance that row and column of ``S``); the other
    components are kept. Returns the new (P, S)."""
    S_v = np.einsum("ki,nkl,lj->nij", M, S, M)  # S in the view axes
    take = var * ratio < np.diagonal(S_v, axis1=1, axis2=2) + np.asarray(extra).reshape(-1, 1)
    e = (z - P) @ M  # the difference in view components
    P2 = P + (e * take) @ M.T
    keep = ~take
    S2 = S_v * (keep[:, :, None] & keep[:, None, :])
    S2 += np.einsum("ni,ij->nij", var * take, np.eye(3))
    return P2, np.einsum("ik,nkl,jl->nij", M, S2, M)


class RandomView:
    """A seeded random view query (in view / covered), the same answers for both memories."""

    def __init__(self, seed: int) -> None:
        self.seed = seed

    def _draw(self, P, salt: int) -> np.ndarray:
        h = np.abs(np.round(np.asarray(P, dtype=float) * 1e4).astype(np.int64)).sum(axis=1)
        return (h * 2654435761 + self.seed * 97 + salt) % 5 < 3

    def places_in_view(self, P):
        return self._draw(P, 1)

    def places_covered(self, P):
        return self._draw(P, 2)

    def place_in_view(self, p):
        return bool(self.places_in_view(np.asarray(p)[None])[0])

    def place_covered(self, p):
        return bool(self.places_covered(np.asarray(p)[None])[0])


def _pose(rng) -> np.ndarray:
    if rng.random() < 0.25:
        return np.eye(4)
    T = np.eye(4)
    T[:3, :3] = Rotation.from_rotvec(rng.normal(0.0, 0.6, 3)).as_matrix()
    T[:3, 3] = rng.normal(0.0, 1.0, 3)
    return check_rigid_transform("T", T)


def _bodies(oid):
    # ids 40..44: the agent's own body; 50..59: another body (item 50); the rest objects
    if 40 <= oid < 45:
        return ("me", oid)
    if 50 <= oid < 60:
        return ("bob", 50)
    return None


def _looks(seed: int, n_looks: int = 60):
    """(time, eye2world, observations, view) per look, and head motions between looks."""
    rng = np.random.default_rng(seed)
    places = {oid: rng.normal(0.0, 1.5, 3) + (0.0, 2.0, 0.0) for oid in list(range(1, 13)) + list(range(40, 60))}
    t = 0.0
    pose = _pose(rng)
    out = []
    for _ in range(n_looks):
        t += float(rng.choice([0.0, 0.05, 0.2, 1.0]))
        moves = [pose]
        for _ in range(int(rng.integers(0, 3))):
            moves.append(moves[-1] @ _pose(rng) if rng.random() < 0.5 else _pose(rng))
        pose = moves[-1]
        for oid in places:
            if rng.random() < 0.08:  # it moves (sometimes far)
                places[oid] = places[oid] + rng.normal(0.0, rng.choice([0.02, 0.3]), 3)
        k = int(rng.choice([0, 1, 1, 2, 5, 20, 32]))
        seen = rng.choice(sorted(places), size=min(k, len(places)), replace=False)
        W2E = invert(pose)
        obs = []
        for oid in seen:
            p = apply(W2E, places[int(oid)]) + rng.normal(0.0, 0.005, 3)
            r = float(np.linalg.norm(p))
            cut = int(rng.choice([0, 0, 1, 3, 16]))
            sig = tuple(float(s) for s in (rng.uniform(0.0, 0.08, 3) if rng.random() < 0.7 else np.zeros(3)))
            obs.append(
                Observation(
                    int(oid),
                    float(np.arctan2(p[0], p[1])),
                    float(np.arctan2(p[2], np.hypot(p[0], p[1]))),
                    r,
                    t,
                    int(rng.choice([0, 3, 40, 400])),
                    cut,
                    0.7 if cut else 1.0,
                    sig,
                )
            )
        view = RandomView(int(rng.integers(1 << 30))) if rng.random() < 0.8 else None
        out.append((t, moves, obs, view))
    return out


def _key(events):
    return [(e.time, e.kind, e.object_id, e.layer, e.displacement) for e in events]


def _assert_same(a: IconicMemory, b: IconicMemory) -> None:
    assert a._n == b._n and a._row == b._row
    n = a._n
    for name in FIELDS:
        x, y = getattr(a, name)[:n], getattr(b, name)[:n]
        if x.dtype == np.float64:
            np.testing.assert_allclose(x, y, rtol=0.0, atol=1e-12, err_msg=name)
        else:
            np.testing.assert_array_equal(x, y, err_msg=name)
    np.testing.assert_allclose(a._anchor2view, b._anchor2view, rtol=0.0, atol=1e-15)


@pytest.mark.parametrize("seed", range(12))
def test_kernels_match_the_numpy_reference_over_random_looks(seed):
    kw = dict(agent="me", bodies=_bodies, moved_min_distance=0.05)
    new, ref = IconicMemory(**kw), NumpyIconic(**kw)
    n_events = 0
    for t, moves, obs, view in _looks(seed):
        for m in (new, ref):
            for old_pose, new_pose in zip(moves[:-1], moves[1:]):
                m.on_view_moved(old_pose if seed % 2 else m.view_pose, new_pose)
        e1 = new.observe(obs, t, eye2world=moves[-1], view=view)
        e2 = ref.observe(obs, t, eye2world=moves[-1], view=view)
        assert _key(e1) == _key(e2)
        n_events += len(e1)
        _assert_same(new, ref)
    assert n_events > 50
    kinds = {e.kind for e in new.events}
    assert {EventKind.MOVED, EventKind.PARTIAL, EventKind.LOST, EventKind.SEEN_AGAIN} <= kinds


def test_layered_memory_on_the_kernels_matches_the_numpy_store():
    a, b = LayeredMemory(agent="me", bodies=_bodies), LayeredMemory(agent="me", bodies=_bodies)
    b.store.__class__ = NumpyIconic  # same state layout, the numpy per-look update
    for t, moves, obs, view in _looks(99, 80):
        e1 = a.observe(obs, t, eye2world=moves[-1], view=view)
        e2 = b.observe(obs, t, eye2world=moves[-1], view=view)
        assert _key(e1) == _key(e2) and [e.reason for e in e1] == [e.reason for e in e2]
        assert a.stm.keys() == b.stm.keys() and a.ltm.keys() == b.ltm.keys()
        _assert_same(a.store, b.store)
    assert not any(40 <= i < 45 for i in a.known_ids())  # the own body is never held


def test_image_query_kernel_answers_as_the_percept():
    from eyehand.memory import kernels
    from eyehand.scenarios import build_world, load

    w = build_world(load("bar-visible"))
    w.run(0.5)
    p = w.agent("alice").state.percept
    c = p.camera
    rng = np.random.default_rng(4)
    y = rng.uniform(-0.5, 1.2 * c.far, 4000)
    P = np.column_stack(
        [rng.uniform(-1.2, 1.2, 4000) * c.tan_half_h * y, y, rng.uniform(-1.2, 1.2, 4000) * c.tan_half_v * y]
    )
    P[:500, 0] = P[:500, 1] * c.tan_half_h * rng.choice([-1.0, 1.0], 500)  # on the frustum's sides
    P[500:1000, 1] = rng.uniform(0.3, 3.0, 500)  # near: where the table and the glass are
    rows = np.arange(len(P), dtype=np.int64)
    in_view, covered = np.empty(len(P), dtype=bool), np.empty(len(P), dtype=bool)
    cam = (c.cx, c.cy, c.fx, c.fy, float(c.width), float(c.height), c.near, c.far, c.tan_half_h, c.tan_half_v)
    kernels.query_image(rows, P, p.ids, p.depth, cam, 0.05, in_view, covered)
    np.testing.assert_array_equal(in_view, p.places_in_view(P))
    np.testing.assert_array_equal(covered, p.places_covered(P))
    assert 100 < in_view.sum() < len(P) and covered.sum() > 20


def _seen_in_cones_numpy(status, ids, items, P_view, n, look_cone, scene_cone):
    """The numpy expressions ``seen_in_cones`` replaced (LayeredMemory's look-cone test)."""
    seen = (status[:n] == iconic._SEEN) | (status[:n] == iconic._PART)
    P = P_view[:n][seen]
    norm = np.linalg.norm(P, axis=1)
    looked = P[:, 1] >= np.cos(look_cone) * norm
    in_scene = P[:, 1] >= np.cos(scene_cone) * norm if scene_cone is not None else np.zeros(len(P), dtype=bool)
    return ids[:n][seen], items[:n][seen], looked, in_scene


def _leaving_iconic_numpy(ids, times, outside, t, max_age, capacity):
    """The numpy expressions ``leaving_iconic`` replaced (LayeredMemory's iconic-layer limits)."""
    if outside:
        in_iconic = ~np.isin(ids, np.fromiter(outside, dtype=np.int64, count=len(outside)))
    else:
        in_iconic = np.ones(len(ids), dtype=bool)
    keep = in_iconic.copy()
    if max_age is not None:
        keep &= (t - times) <= max_age
    if capacity is not None and int(keep.sum()) > capacity:
        alive = np.nonzero(keep)[0]
        order = np.lexsort((ids[alive], -times[alive]))
        keep[alive[order[capacity:]]] = False
    return np.nonzero(in_iconic & ~keep)[0]


@pytest.mark.parametrize("seed", range(8))
def test_seen_in_cones_kernel_matches_numpy_exactly(seed):
    from eyehand.memory import kernels

    rng = np.random.default_rng(1000 + seed)
    for _ in range(40):
        cap = int(rng.integers(1, 300))
        n = int(rng.integers(0, cap + 1))  # rows beyond n are stale: never read
        status = rng.integers(0, 6, cap).astype(np.int8)
        ids = rng.permutation(np.arange(1, 5 * cap + 1))[:cap].astype(np.int64)
        items = np.where(rng.random(cap) < 0.3, rng.integers(1, 50, cap), ids).astype(np.int64)
        P = rng.normal(0.0, 2.0, (cap, 3))
        P[rng.random(cap) < 0.05] = 0.0  # at the eye: within every cone
        edge = rng.random(cap) < 0.1  # exactly on a cone (up to the rounding both share)
        ang = float(rng.choice([0.1, 0.35, np.pi / 4, 1.2]))
        P[edge] = np.column_stack(
            [np.sin(ang) * np.ones(edge.sum()), np.cos(ang) * np.ones(edge.sum()), 0.0 * P[edge, 2]]
        )
        look = float(rng.choice([ang, rng.uniform(0.01, np.pi)]))
        scene = None if rng.random() < 0.3 else float(rng.choice([ang, rng.uniform(0.01, np.pi)]))
        got = kernels.seen_in_cones(
            status,
            ids,
            items,
            P,
            n,
            float(np.cos(look)),
            float(np.cos(scene)) if scene is not None else 0.0,
            scene is not None,
        )
        want = _seen_in_cones_numpy(status, ids, items, P, n, look, scene)
        for g, w, dt in zip(got, want, (np.int64, np.int64, np.bool_, np.bool_)):
            assert g.dtype == dt
            np.testing.assert_array_equal(g, w)


def test_seen_in_cones_of_a_store_matches_numpy_over_random_looks():
    m = IconicMemory(agent="me", bodies=_bodies, moved_min_distance=0.05)
    n_looked = 0
    for t, moves, obs, view in _looks(7, 80):
        m.observe(obs, t, eye2world=moves[-1], view=view)
        for look, scene in ((0.35, 1.0), (0.2, None), (np.pi, 0.05)):
            got = m.seen_in_cones(look, scene)
            st = m._status[: m._n]
            want = _seen_in_cones_numpy(st, m.ids, m.items, m.P_in_view, m._n, look, scene)
            for g, w in zip(got, want):
                np.testing.assert_array_equal(g, w)
            np.testing.assert_array_equal(got[0], m.ids[m.seen_mask])
            n_looked += int(got[2].sum())
    assert n_looked > 100


@pytest.mark.parametrize("seed", range(8))
def test_leaving_iconic_kernel_matches_numpy_exactly(seed):
    from eyehand.memory import kernels

    rng = np.random.default_rng(2000 + seed)
    n_left = 0
    for _ in range(60):
        n = int(rng.integers(0, 200))
        ids = rng.permutation(np.arange(1, 3 * n + 2))[:n].astype(np.int64)  # storage order, not sorted
        # few distinct times: ties in recency, broken by the id
        times = rng.choice(np.round(rng.uniform(0.0, 10.0, 6), 2), n) if n else np.zeros(0)
        outside = set(ids[rng.random(n) < 0.3].tolist()) if rng.random() < 0.7 else set()
        t = float(rng.choice([10.0, 12.5, float(times.max()) if n else 0.0]))
        max_age = None if rng.random() < 0.3 else float(rng.choice([0.0, 1.0, 2.5, 50.0, t - times[0] if n else 1.0]))
        capacity = None if rng.random() < 0.3 else int(rng.integers(0, max(n, 1) + 5))
        got = kernels.leaving_iconic(
            ids,
            times,
            np.array(sorted(outside), dtype=np.int64),
            t,
            -1.0 if max_age is None else max_age,
            -1 if capacity is None else capacity,
        )
        want = _leaving_iconic_numpy(ids, times, outside, t, max_age, capacity)
        assert got.dtype == np.int64
        np.testing.assert_array_equal(got, want)
        assert not set(ids[got].tolist()) & outside  # only rows still in the layer leave it
        n_left += len(got)
    assert n_left > 100


def _segment(oid: int) -> bool:
    return _bodies(oid) is not None


@pytest.mark.parametrize("layered", [False, True])
@pytest.mark.parametrize("seed", range(6))
def test_muted_segment_events_same_returned_events_and_a_late_subscriber_gets_all(seed, layered):
    """A log whose sink drops segment events (``drops_segments``): the memory does not send them
    (the sink gets the others, in order), ``observe`` still returns every event, equal and in the
    same order as a memory whose log keeps all; a subscriber added half way gets every event from
    then on, and the stores stay the same."""
    sent: list = []
    log = EventLog(sink=sent.append, keep=False)
    log.drops_segments = True
    if layered:
        kw = dict(agent="me", bodies=_bodies, iconic=Retention(0.5, 8), stm=Retention(2.0, 2), ltm=Retention(5.0, 4))
        new, ref = LayeredMemory(events=log, **kw), LayeredMemory(**kw)
    else:
        kw = dict(agent="me", bodies=_bodies, moved_min_distance=0.05, max_age=0.5, capacity=8)
        new, ref = IconicMemory(events=log, **kw), IconicMemory(**kw)
    looks = _looks(seed)
    heard: list = []
    lazy = 0
    muted = 0
    for i, (t, moves, obs, view) in enumerate(looks):
        if i == len(looks) // 2:
            new.subscribe(heard.append)
        for m in (new, ref):
            for old_pose, new_pose in zip(moves[:-1], moves[1:]):
                m.on_view_moved(old_pose, new_pose)
        del sent[:]
        n_ref = len(ref.events)
        e1 = new.observe(obs, t, eye2world=moves[-1], view=view)
        e2 = ref.observe(obs, t, eye2world=moves[-1], view=view)
        lazy += isinstance(e1, LazyEvents)
        assert len(e1) == len(e2) and bool(e1) == bool(e2)
        assert list(e1) == e2 and _key(e1) == _key(e2)
        everything = list(ref.events)[n_ref:]  # what a keeping log got at this look
        assert everything == e2
        if i < len(looks) // 2:
            assert sent == [e for e in everything if not _segment(e.object_id)]
            muted += len(everything) - len(sent)
        else:
            assert sent == everything
        _assert_same(new.store if layered else new, ref.store if layered else ref)
    assert heard == list(ref.events)[-len(heard) :] and len(heard) > 20
    assert lazy > 3 and muted > 20
    kinds = {e.kind for e in ref.events if _segment(e.object_id)}
    assert {EventKind.FIRST_SEEN, EventKind.LOST} <= kinds


def test_lazy_events_acts_as_the_list():
    made = [MemoryEvent(1.0, EventKind.LOST, 3), MemoryEvent(1.0, EventKind.FIRST_SEEN, 5)]
    calls = []

    def make():
        calls.append(1)
        return list(made)

    z = LazyEvents(2, make)
    assert len(z) == 2 and bool(z) and not calls  # no events made for len / truth
    assert z == made and z[1] == made[1] and list(z) == made and calls == [1]
    extra = [MemoryEvent(2.0, EventKind.MOVED, 7, displacement=0.3)]
    assert z + extra == made + extra and extra + z == extra + made and len(z + extra) == 3
    assert list(reversed(z)) == made[::-1] and z.index(made[1]) == 1 and made[0] in z
    assert (z == tuple(made)) is (made == tuple(made)) is False  # compares like a list
    with pytest.raises(TypeError):
        hash(z)


def test_rigid_ok_kernel_answers_as_check_rigid_transform():
    """Over seeded random poses near and across the tolerance (noise 1e-8..1e-4 on the rotation),
    reflections, bad last rows and non-finite entries: the kernel accepts exactly what the validator
    accepts, and ``iconic.rigid`` returns the same array or raises the same error."""
    from eyehand.memory import kernels
    from eyehand.validate import ROTATION_ATOL

    rng = np.random.default_rng(7)
    agree = {True: 0, False: 0}
    for _ in range(3000):
        T = _pose(rng)
        T[:3, :3] += rng.normal(0.0, 10.0 ** rng.uniform(-8, -4), (3, 3)) * (rng.random() < 0.7)
        u = rng.random()
        if u < 0.05:
            T[:3, :3] = -T[:3, :3]
        elif u < 0.1:
            T[3, int(rng.integers(4))] += rng.choice([1e-12, 1.0, -0.0])
        elif u < 0.13:
            T[int(rng.integers(4)), int(rng.integers(4))] = rng.choice([np.nan, np.inf, -np.inf])
        try:
            check_rigid_transform("T", T)
            ok = True
        except ValueError:
            ok = False
        assert bool(kernels.rigid_ok(T, ROTATION_ATOL)) == ok
        if ok:
            assert iconic.rigid("T", T) is T
        else:
            with pytest.raises(ValueError, match="T"):
                iconic.rigid("T", T)
        agree[ok] += 1
    assert min(agree.values()) > 300


COLUMNS = (
    "_ids", "_P_anchor", "_P_view", "_P_ref", "_U_anchor", "_time", "_dist", "_pix", "_status", "_S_ref",
    "_S_est", "_item", "_ref_cut",
)  # fmt: skip


def test_row_removal_is_the_boolean_mask_and_keeps_the_lookup():
    """``IconicMemory._remove_rows`` (one kernel call) against ``column[:n][keep]`` for every
    column the store allocates, over seeded stores and removals (duplicate rows included); the
    id -> row lookup points at exactly the rows left."""
    rng = np.random.default_rng(21)
    fresh = IconicMemory(bodies=_bodies)
    cap = fresh._ids.shape[:1]
    alloc = {k for k, v in vars(fresh).items() if isinstance(v, np.ndarray) and v.shape[:1] == cap}
    assert alloc == set(COLUMNS)  # a column added to the store must be added here (and to the kernel)
    for case in range(40):
        m = IconicMemory(bodies=_bodies)
        for t, moves, obs, view in _looks(case, 12):
            m.observe(obs, t, moves[-1], view=view)
        n = m._n
        if n < 2:
            continue
        rows = rng.integers(0, n, size=int(rng.integers(1, n + 1)))
        keep = np.ones(n, dtype=bool)
        keep[rows] = False
        want = {c: getattr(m, c)[:n][keep].copy() for c in COLUMNS}
        gone = m._ids[:n][~keep].tolist()
        m._remove_rows(rows)
        k = m._n
        assert k == int(keep.sum())
        for c in COLUMNS:
            assert getattr(m, c)[:k].tobytes() == want[c].tobytes(), c
        assert np.array_equal(m._lut[m._ids[:k]], np.arange(k))
        assert int((m._lut >= 0).sum()) == k
        assert all(m._lut[i] == -1 for i in gone)
