"""bar-obstacle: the arm goes round a box between the hand and the glass, through a via posture.

Checked in the running scene (plan statuses, contacts, and tick by tick against the true geometry)
and on the planner's own problem with the obstacles taken away.
"""

from __future__ import annotations

import copy

import numpy as np

from eyehand.body import shoulder2world
from eyehand.collision import Obstacles, arm_capsules, path_clearance
from eyehand.planning import plan_arm_path
from eyehand.scenarios import build_world, duration, load


def _run(data):
    w = build_world(data, record=False)
    a = w.agent("alice")
    problem = None
    worst = np.inf
    box = [o.object_id for o in w.scene.objects if o.name in ("box", "bottle")]
    while w.time < duration(data):
        w.step()
        p = a.state.motor.last_path
        if problem is None and p is not None:
            via = a.state.motor.last_via
            problem = (p.start.copy(), p.requested_goal.copy(), shoulder2world(a.model, a.frames2world, "right"), via)
        if box:
            obs = Obstacles.from_scene(w.scene, ids=box)
            P0, P1, R = arm_capsules(a.model, "right", shoulder2world(a.model, a.frames2world, "right"),
                                     a.q[a.state.motor.chain("right").joint_indices])  # fmt: skip
            worst = min(worst, float(path_clearance(P0[None], P1[None], R, obs).min()))
    return w, a, problem, worst


def test_bar_obstacle_reaches_round_the_box_through_a_via_posture():
    data = load("bar-obstacle")
    w, a, problem, worst = _run(data)
    r = a.requests[-1]
    assert r.status.value == "reached" and r.final_error < 0.01
    assert r.phases() == ["look", "visual_reach", "correction", "done"]
    assert a.arm_plans[0][2] == "via"  # the visual reach's movement
    assert not a.contacts  # no bump: the planned path kept clear
    assert worst > 0.0  # never touched the box or the bottle, at any tick

    # the planner's problem with the box and the bottle taken away (the table too): straight
    start, goal, sh2w, _ = problem
    assert plan_arm_path(a.model, "right", sh2w, start, goal, Obstacles.empty()).status == "straight"
    only = Obstacles.from_scene(w.scene, ids=[w.scene.by_name(n).object_id for n in ("box", "bottle")])
    with_box = plan_arm_path(a.model, "right", sh2w, start, goal, only)
    assert with_box.status == "via"  # the box alone makes the bounce


def test_without_the_box_the_bounce_is_smaller():
    """The same scene without the box and the bottle: the table alone asks only for a small lift
    of the hand resting on it, a smaller bounce than going round the box."""
    data = load("bar-obstacle")
    bare = copy.deepcopy(data)
    bare["objects"] = [o for o in bare["objects"] if o["name"] not in ("box", "bottle")]
    _, a_box, p_box, _ = _run(data)
    _, a_bare, p_bare, _ = _run(bare)
    assert a_bare.requests[-1].status.value == "reached" and not a_bare.contacts
    assert a_box.arm_plans[0][2] == "via"
    bounce = {k: 0.0 if p[3] is None else float(np.linalg.norm(p[3])) for k, p in (("box", p_box), ("bare", p_bare))}
    assert bounce["bare"] < bounce["box"], bounce
