"""``WorldGeometry.near`` (the contact guard's and the planner's obstacle query) against a brute
force over the whole scene: the same obstacles, bit for bit the same poses."""

import numpy as np

from eyehand.collision import Obstacles
from eyehand.scenarios import build_world, load
from eyehand.world.contacts import NEAR_M


def _brute(scene, p, agent_name, exclude=()):
    allobs = Obstacles.from_scene(scene).with_poses(scene.poses)
    own = np.array([o.owner is not None and o.owner[0] == agent_name for o in scene.objects])
    d = np.linalg.norm(allobs.centre - p, axis=1) - allobs.bound
    keep = (d < NEAR_M) & ~own & ~np.isin(allobs.ids, list(exclude))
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
            glass = w.object_named(f"glass{agents.index(a)}").object_id
            for exclude in ((), (glass,)):
                got = w.geometry.near(p, a.name, exclude_ids=exclude)
                want = _brute(w.scene, p, a.name, exclude)
                assert got.ids.tolist() == want.ids.tolist()
                assert np.array_equal(got.world2object, want.world2object)
                assert np.array_equal(got.centre, want.centre)
                assert np.array_equal(got.params, want.params)
                checked += len(got)
    assert checked > 100  # the queries found tables, chairs, glasses and neighbours
