"""Task objects (issue 14): the objects an agent's task names are kept in LTM from the first sight.

Memory level (LayeredMemory.mark_task), the scenario level (the ``task`` key and the targets of the
scripted requests) and a world run in which a task object outlives the iconic and STM decay while
the same object without the mark is forgotten.
"""

from __future__ import annotations

import numpy as np
import pytest

from eyehand.memory import IconicMemory, LayeredMemory, observations_from_points
from eyehand.memory.events import EventKind
from eyehand.memory.layered import PromotionRules
from eyehand.scenarios import build_world, load
from eyehand.scenarios.loader import ScenarioError, task_objects

AHEAD = np.array([[0.0, 1.0, 0.0]])  # on the line of sight: looked at (STM)
SIDE = np.array([[1.0, 1.0, 0.0]])  # 45 deg off it: outside the look cone


def _promoted(events, layer):
    return [(e.object_id, e.reason) for e in events if e.kind is EventKind.PROMOTED and e.layer == layer]


def test_task_object_enters_ltm_at_first_sight_only_with_the_mark():
    # scene memory off: without the mark an object off the look cone enters no world layer
    mem = LayeredMemory(rules=PromotionRules(scene_cone=None))
    assert mem.mark_task([1], 0.0) == []  # not remembered yet: marked for later
    assert mem.task_objects == frozenset({1})
    ev = mem.observe(observations_from_points([1, 2], np.vstack([SIDE, 2 * SIDE]), 0.0), 0.0)
    assert _promoted(ev, "ltm") == [(1, "task")]
    assert _promoted(ev, "stm") == []  # named by the task, not held in working memory
    assert mem.layers_of(1) == ("iconic", "ltm") and mem.layers_of(2) == ("iconic",)
    # seen again while held: no second promotion
    ev = mem.observe(observations_from_points([1, 2], np.vstack([SIDE, 2 * SIDE]), 0.1), 0.1)
    assert _promoted(ev, "ltm") == []


def test_task_object_outlives_the_stm_decay_a_looked_at_one_does_not():
    mem = LayeredMemory(rules=PromotionRules(scene_cone=None))
    mem.mark_task([1], 0.0)
    # both on the line of sight once: both promoted to STM (1 into LTM too), then never seen again
    ev = mem.observe(observations_from_points([1, 2], np.vstack([AHEAD, 1.5 * AHEAD]), 0.0), 0.0)
    assert sorted(i for i, _ in _promoted(ev, "stm")) == [1, 2]
    assert _promoted(ev, "ltm") == [(1, "looked_at+task")]
    for t in np.arange(1.0, 61.0, 1.0):  # a minute of looks that see nothing
        mem.observe({}, float(t))
    assert mem.believed(2) is None  # iconic 10 s, STM 20 s after the last refresh: gone
    b = mem.believed(1)
    assert b is not None and b.source == "ltm"
    np.testing.assert_allclose(b.p_in_view, AHEAD[0], atol=1e-12)  # where it was seen
    forgotten = [e for e in mem.events if e.kind is EventKind.FORGOTTEN]
    assert [(e.object_id, e.layer) for e in forgotten] == [(2, "stm")]


def test_mark_task_on_a_remembered_object_promotes_it_now():
    mem = LayeredMemory(rules=PromotionRules(scene_cone=None))
    mem.observe(observations_from_points([3, 4], np.vstack([SIDE, 2 * SIDE]), 0.0), 0.0)
    got = []
    mem.subscribe(got.append)
    assert mem.mark_task([4, 5, 4], 0.5) == [4]  # 5 is not remembered; repeats count once
    assert _promoted(got, "ltm") == [(4, "task")]
    assert mem.layers_of(4) == ("iconic", "ltm") and mem.task_objects == frozenset({4, 5})
    with pytest.raises(ValueError, match="object_id"):
        mem.mark_task([0], 1.0)
    with pytest.raises(ValueError, match="time must not go back"):
        mem.mark_task([3], 0.1)


def test_without_reach_to_ltm_a_task_object_goes_to_stm():
    mem = LayeredMemory(rules=PromotionRules(scene_cone=None, reach_to_ltm=False))
    mem.mark_task([1], 0.0)
    ev = mem.observe(observations_from_points([1], SIDE, 0.0), 0.0)
    assert _promoted(ev, "stm") == [(1, "task")] and _promoted(ev, "ltm") == []


def test_iconic_memory_accepts_and_ignores_task_marks():
    mem = IconicMemory()
    mem.observe(observations_from_points([1], SIDE, 0.0), 0.0)
    assert mem.mark_task([1], 0.0) == []
    with pytest.raises(ValueError):
        mem.mark_task(["cup"], 0.0)


SIDE_SCENE = """
description = "a cup at the side of the view, seen for a second, then out of view"
[world]
duration = 14.0
[[objects]]
name = "table"
shape = "box"
extents = [1.6, 0.7, 0.04]
position = [0.0, 0.62, 0.70]
[[objects]]
name = "cup"
shape = "cylinder"
radius = 0.04
height = 0.12
position = [0.62, 0.55, 0.78]
[[agents]]
name = "alice"
posture = "seated"
gaze_deg = [0.0, -10.0]
{task}
[[events]]
at = 1.0
do = "look"
agent = "alice"
direction_deg = [-75.0, 0.0]
"""


def _side_world(tmp_path, task: str):
    path = tmp_path / "side.toml"
    path.write_text(SIDE_SCENE.format(task=task))
    return build_world(load(str(path)))


def test_world_task_object_kept_past_the_iconic_decay_the_same_object_unmarked_forgotten(tmp_path):
    # the cup is 50 deg off the line of sight (outside the 30 deg scene cone) until alice looks
    # away at 1 s; 10 s later the iconic layer lets it go
    runs = {}
    for label, task in (("task", 'task = ["cup"]'), ("plain", "")):
        w = _side_world(tmp_path, task)
        a, cup = w.agent("alice"), w.object_named("cup").object_id
        w.run(14.0)
        runs[label] = ([e for e in a.events if e[2] == "cup"], a.memory.layers_of(cup))
    ev, layers = runs["task"]
    assert layers == ("ltm",)
    assert (0.0, "promoted", "cup") in ev and not any(k == "forgotten" for _, k, _ in ev)
    ev, layers = runs["plain"]
    assert layers == ()
    assert [k for _, k, _ in ev][-1] == "forgotten" and not any(k == "promoted" for _, k, _ in ev)


def test_scripted_request_targets_are_task_objects():
    data = load("bar-remembered")
    assert task_objects(data) == {"alice": ["glass"]}
    w = build_world(data)
    alice, glass = w.agent("alice"), w.object_named("glass").object_id
    assert alice.memory.task_objects == frozenset({glass})
    assert w.agent("bob").memory.task_objects == frozenset()
    got = []
    alice.memory.subscribe(got.append)
    w.run(0.2)
    assert any(e.object_id == glass and e.layer == "ltm" and "task" in (e.reason or "") for e in got)


def test_task_objects_from_the_script_and_the_key_in_order_without_repeats():
    data = {
        "objects": [{"name": n} for n in ("cup", "plate", "tray")],
        "agents": [{"name": "a", "task": ["tray", "cup"]}, {"name": "b"}],
        "events": [
            {"at": 1.0, "do": "pick_up", "agent": "a", "target": "cup"},
            {"at": 2.0, "do": "put_down", "agent": "a", "place": "plate"},
            {"at": 2.0, "do": "put_down", "agent": "b", "place": [0.0, 0.5, 0.8]},
            {"at": 3.0, "do": "reach", "agent": "b", "target": "added_later"},
        ],
    }
    assert task_objects(data) == {"a": ["tray", "cup", "plate"]}


@pytest.mark.parametrize("task, match", [('"cup"', "list of object names"), ('["mug"]', "unknown object 'mug'")])
def test_bad_task_key_names_the_problem(tmp_path, task, match):
    path = tmp_path / "bad.toml"
    path.write_text(SIDE_SCENE.format(task=f"task = {task}"))
    with pytest.raises(ScenarioError, match=match):
        load(str(path))
