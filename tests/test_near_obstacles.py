"""``WorldGeometry.near`` (the contact guard's and the planner's obstacle query) against a brute
force over the whole scene: the same obstacles, byte for byte the same poses (the crowd's
axis-aligned furniture has exact zeros, whose sign the sums must keep)."""

import numpy as np

from eyehand.collision import Obstacles
from eyehand.scenarios import build_world, load
from eyehand.world.contacts import NEAR_M


def _brute(scene, p, agent_name, exclude=(), known=None):
    allobs = Obstacles.from_scene(scene).with_poses(scene.poses)
    owner = [o.owner for o in scene.objects]
    own = np.array([o is not None and o[0] == agent_name for o in owner])
    body = np.array([o is not None for o in owner])
    d = np.linalg.norm(allobs.centre - p, axis=1) - allobs.bound
    keep = (d < NEAR_M) & ~own & ~np.isin(allobs.ids, list(exclude))
    if known is not None:
        keep &= body | np.isin(allobs.ids, list(known))
    return allobs.subset(np.flatnonzero(keep))


def test_near_is_the_brute_force_subset_bit_for_bit():
    w = build_world(load("bar-crowd", agents=9, seed=3), record=False, score_events=False, threads=1)
    rng = np.random.default_rng(5)
    agents = list(w.agents.values())
    checked = 0
    for _ in range(6):
        w.run(0.4)  # bodies move between queries: cached candidate sets are re-posed
        for a in agents:
            p = a.shoulder_in_world("right")
            p = p + rng.normal(0.0, 0.1, 3)
            i = agents.index(a)
            glass = w.object_named(f"glass{i}").object_id
            known = {glass, w.object_named(f"table{i}").object_id}  # the chair is not known
            for exclude, kn in (((), None), ((glass,), None), ((), known)):
                got = w.geometry.near(p, a.name, exclude_ids=exclude, known_ids=kn)
                want = _brute(w.scene, p, a.name, exclude, kn)
                assert got.ids.tolist() == want.ids.tolist()
                assert got.world2object.tobytes() == want.world2object.tobytes()
                assert got.centre.tobytes() == want.centre.tobytes()
                assert got.params.tobytes() == want.params.tobytes()
                checked += len(got)
    assert checked > 100  # the queries found tables, chairs, glasses and neighbours


def test_obstacle_poses_are_byte_for_byte_the_einsums():
    """Signed rotations by quarter turns, zero and minus-zero translations and centres: the kernel
    keeps the einsums' order and its 0.0 start, so every byte (the sign of each zero) matches."""
    from itertools import permutations

    from eyehand.collision import rigid_inverse
    from eyehand.world.contacts import near_kept

    rng = np.random.default_rng(2)
    perms = [np.eye(3)[list(p)] for p in permutations(range(3))]
    n = 400
    T = np.zeros((n, 4, 4))
    for k in range(n):
        R = perms[k % 6] * rng.choice([-1.0, 1.0], size=3)[:, None]
        T[k, :3, :3] = R if np.linalg.det(R) > 0 else -R
        T[k, :3, 3] = rng.choice([0.0, -0.0, 0.5, -1.25], size=3)
        T[k, 3, 3] = 1.0
    local = rng.choice([0.0, -0.0, 0.1, -0.3], size=(n, 3))
    idx = rng.permutation(n)[:300].astype(np.int64)
    w2o, centre = np.empty((len(idx), 4, 4)), np.empty((len(idx), 3))
    keep = np.empty(len(idx), dtype=np.int64)  # every row kept: no radius, no exclusion
    n = near_kept(
        T, idx, local, np.zeros(len(idx)), idx, np.zeros(0, dtype=np.int64), np.zeros(3), np.inf, keep, w2o, centre
    )
    assert n == len(idx) and (keep == np.arange(len(idx))).all()
    want_centre = np.einsum("nij,nj->ni", T[idx, :3, :3], local[idx]) + T[idx, :3, 3]
    assert w2o.tobytes() == rigid_inverse(T[idx]).tobytes()
    assert centre.tobytes() == want_centre.tobytes()


def test_repeated_guard_queries_are_reposed_not_aliased():
    """An arm's guard asks every tick from about the same place: the second query keeps the same
    obstacles at the new poses (byte for byte the brute force), and the first answer is unchanged."""
    w = build_world(load("bar-crowd", agents=9, seed=3), record=False, score_events=False, threads=1)
    w.run(0.3)
    agents = list(w.agents.values())
    hits = 0
    for a in agents:
        p = a.shoulder_in_world("right")
        first = w.geometry.near(p, a.name)
        kept = first.world2object.tobytes(), first.centre.tobytes()
        if len(first) == 0:
            continue
        ids = first.ids[:1].copy()  # one of the kept obstacles moves a little: kept, at a new pose
        step = np.eye(4)
        step[0, 3] = 0.01
        w.scene.set_poses(ids, np.stack([w.scene.get(int(i)).object2world for i in ids]) @ step)
        second = w.geometry.near(p, a.name)
        want = _brute(w.scene, p, a.name)
        assert second.ids.tolist() == want.ids.tolist()
        assert second.world2object.tobytes() == want.world2object.tobytes()
        assert second.centre.tobytes() == want.centre.tobytes()
        assert (first.world2object.tobytes(), first.centre.tobytes()) == kept
        assert not second.world2object.flags.writeable and not second.centre.flags.writeable
        hits += first.ids.tolist() == second.ids.tolist()
    assert hits >= 5  # most repeated queries kept the same obstacles
