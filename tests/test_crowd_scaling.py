"""A crowd's vision cost does not grow with the crowd, and threads do not change the run."""

from __future__ import annotations

import json

import numpy as np

from eyehand.scenarios import build_world, load


def _summary(n_agents, threads, seconds):
    w = build_world(load("bar-crowd", agents=n_agents, seed=3), record=False, threads=threads)
    w.run(seconds)
    s = json.dumps(w.summary(), sort_keys=True)
    w.close()
    return s


def test_same_seed_same_summary_with_one_and_two_threads():
    one = _summary(40, 1, 2.0)
    two = _summary(40, 2, 2.0)
    assert one == two
    agents = json.loads(one)["agents"]
    assert len(agents) == 40 and all(a["renderings"] >= 5 for a in agents.values())
    assert any(a["requests"] for a in agents.values())  # reaches did start


def _drawn_per_view(n_agents):
    w = build_world(load("bar-crowd", agents=n_agents, seed=0), record=False, threads=1)
    r = w.eyes.renderer
    drawn = []
    for a in list(w.agents.values())[:: max(1, n_agents // 40)]:
        r.render(w.scene, a.state.eye2world, (a.head_id,))
        drawn.append(r.objects_drawn + r.objects_hidden)  # a hidden object's vertices were transformed too
    return float(np.mean(drawn)), len(w.scene)


def test_objects_drawn_per_view_is_flat_from_100_to_1000_agents():
    """The work of one rendering (objects drawn) grows at most 2.5x for 10x the crowd; before
    culling by size it grew like the crowd (every body in the frustum)."""
    d100, n100 = _drawn_per_view(100)
    d1000, n1000 = _drawn_per_view(1000)
    assert n1000 > 9 * n100
    assert d1000 <= 2.5 * d100, (d100, d1000)
    assert d100 > 100  # the views do see the crowd
