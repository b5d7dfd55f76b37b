"""The inspection eye's silhouette-cut test (``world.eyes.silhouette_cut``) against the array
expression it replaced, over seeded random id and depth images."""

import numpy as np

from eyehand.world.eyes import OCCLUDER_MARGIN_M, silhouette_cut


def _reference(ids, depth, object_id):
    """The former numpy formulation: shift the object's mask by each 4-neighbour offset."""
    mask = ids == object_id
    nearer = (ids != object_id) & (ids != 0)
    H, W = mask.shape
    for dj, di in ((0, 1), (0, -1), (1, 0), (-1, 0)):
        m2 = np.zeros_like(mask)
        src = (slice(max(dj, 0), H + min(dj, 0)), slice(max(di, 0), W + min(di, 0)))
        dst = (slice(max(-dj, 0), H + min(-dj, 0)), slice(max(-di, 0), W + min(-di, 0)))
        m2[dst] = mask[src]
        edge = m2 & nearer
        if np.any(edge):
            dn = np.zeros(depth.shape, dtype=np.float32)
            dn[dst] = depth[src]
            if np.any(depth[edge] < dn[edge] - OCCLUDER_MARGIN_M):
                return int(mask.sum()), True
    return int(mask.sum()), False


def test_silhouette_cut_matches_the_array_formulation():
    rng = np.random.default_rng(11)
    n_cut = 0
    for case in range(300):
        H, W = rng.integers(1, 24, size=2)
        ids = rng.integers(0, 4, size=(H, W)).astype(np.int32)
        depth = rng.uniform(0.3, 2.0, size=(H, W)).astype(np.float32)
        if case % 3 == 0:  # near ties at the margin
            depth = (1.0 + OCCLUDER_MARGIN_M * rng.integers(-2, 3, size=(H, W))).astype(np.float32)
        depth[ids == 0] = np.inf
        got = silhouette_cut(ids, depth, np.int32(2), np.float32(OCCLUDER_MARGIN_M))
        want = _reference(ids, depth, 2)
        assert (int(got[0]), bool(got[1])) == want, case
        n_cut += want[1]
    assert 30 < n_cut < 290  # both outcomes are exercised
