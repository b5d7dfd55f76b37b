"""Rendering the due agents' eyes on two threads changes nothing: same seed, same summary.json."""

from __future__ import annotations

import json
import threading

import numpy as np
import pytest

from eyehand.scenarios import build_world, load


def _run(data, threads: int, seconds: float):
    before = set(threading.enumerate())  # other tests' worlds may still hold their worker threads
    w = build_world(data, record=False, threads=threads)
    assert w.threads == threads
    w.run(seconds)
    summary = json.dumps(w.summary(), sort_keys=True)
    poses = w.scene.poses.copy()
    renders = sum(a.n_renderings for a in w.agents.values())
    # the worker thread exists only once a tick had two or more agents due
    workers = [t for t in threading.enumerate() if t not in before and t.name.startswith("eyehand-vision")]
    assert bool(workers) == (threads > 1)
    w.close()
    return summary, poses, renders


def test_bar_scene_same_summary_with_one_and_two_threads():
    """bar-taken: three agents (seated, standing), an object taken away, a search."""
    data = load("bar-taken")
    one = _run(data, 1, 8.0)
    two = _run(data, 2, 8.0)
    assert one[0] == two[0]
    np.testing.assert_array_equal(one[1], two[1])
    assert one[2] == two[2] and one[2] > 50  # the agents did look, often (several due in a tick)


def test_crowd_same_summary_with_one_and_two_threads():
    data = load("bar-crowd", agents=24, seed=5)
    one = _run(data, 1, 1.5)
    two = _run(data, 2, 1.5)
    assert one[0] == two[0]
    np.testing.assert_array_equal(one[1], two[1])
    agents = json.loads(one[0])["agents"]
    assert len(agents) == 24 and all(a["renderings"] >= 2 for a in agents.values())


@pytest.mark.parametrize("bad", [0, -1, 1.5, True, "2"])
def test_bad_thread_count(bad):
    with pytest.raises(ValueError, match="threads"):
        build_world(load("bar-visible"), record=False, threads=bad)
