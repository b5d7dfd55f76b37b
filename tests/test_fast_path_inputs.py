"""Bad input to this round's fast paths gets a clear error naming the bad value, and loses nothing."""

import numpy as np
import pytest

from eyehand.collision import Obstacles
from eyehand.memory import IconicMemory
from eyehand.memory.events import EventKind, make_event
from eyehand.scenarios import build_world, load
from eyehand.vision import Camera, make_renderer
from eyehand.vision.observation import Observation


def test_forget_held_refuses_ids_it_does_not_hold_and_drops_nothing():
    m = IconicMemory()
    m.observe([Observation(i, 0.1 * i, 0.0, 1.0 + i, 0.0) for i in range(1, 6)], 0.0)
    before = m.ids.tolist()
    for bad in ([9], [1000], [-3], [2, 9]):
        with pytest.raises(ValueError, match="not held"):
            m.forget_held(bad)
        assert m.ids.tolist() == before
    m.forget_held([2, 4])
    assert sorted(m.ids.tolist()) == [1, 3, 5]
    assert m.believed(2) is None and m.believed(5) is not None


def test_reposed_checks_shapes_and_dtype():
    obs = Obstacles.empty()
    with pytest.raises(ValueError, match="world2object"):
        obs.reposed(np.stack([np.eye(4)] * 3), np.zeros((3, 3)))
    with pytest.raises(ValueError, match="centre"):
        obs.reposed(np.zeros((0, 4, 4)), np.zeros((0, 3), dtype=np.float32))
    assert len(obs.reposed(np.zeros((0, 4, 4)), np.zeros((0, 3)))) == 0


def test_make_event_refuses_a_kind_that_is_not_an_event_kind():
    with pytest.raises(TypeError, match="EventKind"):
        make_event(0.0, "first_seen", 3, "a", "iconic", None, None)
    e = make_event(0.5, EventKind.FIRST_SEEN, 3, "a", "iconic", None, None)
    assert (e.time, e.kind, e.object_id) == (0.5, EventKind.FIRST_SEEN, 3)


@pytest.mark.parametrize("bad", [1, None, "yes"])
def test_make_renderer_occlusion_must_be_a_bool(bad):
    with pytest.raises(ValueError, match="occlusion"):
        make_renderer("builtin", Camera(), occlusion=bad)


def test_near_takes_any_iterable_of_ids_and_refuses_non_integers():
    w = build_world(load("bar-crowd", agents=4, seed=1), record=False, score_events=False, threads=1)
    a = next(iter(w.agents.values()))
    p = a.shoulder_in_world("right")
    every = w.geometry.near(p, a.name)
    assert len(every) > 1
    drop = int(every.ids[0])
    for ex in ((drop,), [drop], {drop}, (np.int64(drop),)):
        got = w.geometry.near(p, a.name, exclude_ids=ex)
        assert drop not in got.ids.tolist() and len(got) == len(every) - 1
        known = w.geometry.near(p, a.name, exclude_ids=ex, known_ids=set(every.ids.tolist()))
        assert drop not in known.ids.tolist()
    for bad in ((3.7,), ("5",), (True,)):
        with pytest.raises(ValueError, match="exclude_ids"):
            w.geometry.near(p, a.name, exclude_ids=bad)
