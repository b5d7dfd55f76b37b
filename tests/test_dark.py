"""Reaching without sight: a memory reach, then a haptic search until touch finds the object or the
budget ends (docs/touch.md); the hand never goes through the table (the collision queries)."""

from __future__ import annotations

import numpy as np
import pytest

from eyehand.behaviour.haptic import palm_point, spiral_offsets
from eyehand.behaviour.params import BehaviourParams
from eyehand.body import shoulder2world
from eyehand.collision import Obstacles, arm_capsules, capsule_clearance
from eyehand.scenarios.loader import build_world, duration, load


def test_spiral_covers_the_disc_without_gaps():
    p = BehaviourParams()
    off = spiral_offsets(p.haptic_pitch_m, p.haptic_spacing_m, p.haptic_radius_m, 0.3)
    assert np.allclose(off[0], 0.0)
    r = np.linalg.norm(off, axis=1)
    assert r.max() <= p.haptic_radius_m + 1e-12 and np.all(np.diff(r) >= -1e-12)  # outward
    steps = np.linalg.norm(np.diff(off, axis=0), axis=1)
    assert steps.max() <= 1.3 * p.haptic_spacing_m
    # every place within the radius is within a hand's reach (3 cm hand + 3.5 cm glass) of the path
    g = np.stack(np.meshgrid(np.linspace(-0.14, 0.14, 29), np.linspace(-0.14, 0.14, 29)), -1).reshape(-1, 2)
    g = g[np.linalg.norm(g, axis=1) <= p.haptic_radius_m - 0.01]
    a, b = off[:-1], off[1:]
    ab = b - a
    u = np.clip(np.einsum("gij,ij->gi", g[:, None] - a[None], ab) / np.einsum("ij,ij->i", ab, ab), 0.0, 1.0)
    d = np.linalg.norm(g[:, None] - (a[None] + u[..., None] * ab[None]), axis=2).min(axis=1)
    assert d.max() < 0.065


def test_palm_point_stays_above_the_support():
    p = palm_point((0.2, 0.5, 0.73), (0.01, -0.02), object_z=0.73, support_top=0.72, hand_radius=0.03, clearance=0.015)
    np.testing.assert_allclose(p, [0.21, 0.48, 0.765])
    p = palm_point((0.2, 0.5, 0.78), (0.0, 0.0), object_z=0.78, support_top=0.72, hand_radius=0.03, clearance=0.015)
    assert p[2] == pytest.approx(0.78)
    with pytest.raises(ValueError, match="offset"):
        palm_point((0, 0, 0), (np.nan, 0.0), 0.0, 0.0, 0.03, 0.01)


def run_dark(seed: int, data=None):
    """bar-dark with ``seed``: (request, world, min clearance of alice's arms to the table (m),
    whether any look happened in the dark)."""
    data = load("bar-dark") if data is None else data
    w = build_world(data, seed=seed, record=False, score_events=False)
    alice = w.agents["alice"]
    table = w.object_named("table").object_id
    obs = Obstacles.from_scene(w.scene, ids=[table])  # the table never moves
    worst = np.inf
    n0 = None
    while w.time < duration(data) - 1e-9:
        w.step()
        if w.time > 1.0 + 1e-9:
            n0 = alice.state.n_renderings if n0 is None else n0
        for side in ("right", "left"):
            chain = alice.state.motor.chain(side)
            sh2w = shoulder2world(alice.model, alice.state.frames2world, side)
            P0, P1, R = arm_capsules(alice.model, side, sh2w, alice.q[chain.joint_indices])
            worst = min(worst, float(capsule_clearance(P0.reshape(-1, 3), P1.reshape(-1, 3), R, obs).min()))
        r = alice.requests[0] if alice.requests else None
        if r is not None and r.done:
            break
    return alice.requests[0], w, worst, alice.state.n_renderings - (n0 or 0)


def _check(r, w, worst, looks, budget):
    assert r.status in ("reached", "not_found"), (r.status, r.phases(), r.notes)
    assert looks == 0  # no look in the dark: nothing entered memory by sight
    assert worst >= -0.0011, worst  # the contact guard's tolerance: no penetration of the table
    if r.status == "reached":
        assert "found_by_touch" in r.notes
        touch = [e for e in w.agents["alice"].touches if e.object_id == w.object_named("glass").object_id]
        assert touch and touch[-1].time <= r.ended_at + 1e-9
        return touch[-1].time - r.requested_at
    starts = [t for t, ph in r.timeline if ph.value == "haptic_search"]
    assert starts and r.ended_at <= starts[0] + budget + 0.05
    return None


@pytest.mark.parametrize("seed", [0, 1])
def test_bar_dark_reach_ends_by_touch_or_budget(seed):
    r, w, worst, looks = run_dark(seed)
    t = _check(r, w, worst, looks, BehaviourParams().haptic_budget_s)
    assert t is not None  # the scene's glass is within the spiral: found


def test_glass_out_of_the_spiral_is_not_found_within_the_budget():
    data = load("bar-dark")
    for e in data["events"]:
        if e["do"] == "move":
            e["to"] = [-0.25, 0.75, 0.78]  # 50 cm away: beyond the search
    r, w, worst, looks = run_dark(0, data)
    assert r.status == "not_found"
    _check(r, w, worst, looks, BehaviourParams().haptic_budget_s)
    assert r.phases()[-2:] == ["haptic_search", "done"]


def test_bar_dark_over_20_seeds_median_time_to_touch():
    """About 14 s: every reach ends reached by touch or not_found within the budget, none through
    the table; the median time from the request to the touch is printed."""
    times, searched, worst_all = [], 0, np.inf
    for seed in range(20):
        r, w, worst, looks = run_dark(seed)
        t = _check(r, w, worst, looks, BehaviourParams().haptic_budget_s)
        searched += "haptic_search" in r.phases()
        worst_all = min(worst_all, worst)
        if t is not None:
            times.append(t)
    print(
        f"bar-dark, 20 seeds: {len(times)} reached by touch ({searched} of the 20 reaches went on to a haptic "
        f"search), median time to touch {np.median(times):.3f} s (request to touch; "
        f"range {min(times):.3f}-{max(times):.3f} s); least arm-table clearance {1000 * worst_all:.1f} mm"
    )
    assert len(times) >= 18


# --- the policy's rules without sight, as a table (no world) -----------------------------------

from worlds import TARGET, FakeMemory, FakeSenses, fake_body  # noqa: E402

from eyehand.behaviour import commands as C  # noqa: E402
from eyehand.behaviour import policy  # noqa: E402
from eyehand.behaviour.phases import Phase, ReachRequest  # noqa: E402
from eyehand.memory.base import Belief, Visibility  # noqa: E402


def _senses(t, known=True, **kw):
    base = dict(arm_plan=(0.5, 0.5), goal_foveal=False, plan_miss_m=None, vision_on=False)
    base.update(kw)
    b = Belief(TARGET, np.array([0.2, 0.5, -0.3]), 0.4, 0.6, np.array([0.0, 1.0, 0.0]), 50, Visibility.NOT_SEEN)
    return FakeSenses(t, FakeMemory({TARGET: b} if known else {}), fake_body(**base), percept_time=0.4)


def _state(phase, **kw):
    r = ReachRequest(agent="a", target="glass", target_id=TARGET, requested_at=0.2, hand="right")
    kw.setdefault("arm_started", True)
    return policy.ReachState(request=r, phase=phase, t_phase=0.5, hand="right", place_in_world=(0.2, 0.5, -0.3), **kw)


def test_dark_memory_reach_ends_in_a_haptic_search():
    st, cmds = policy.step(_state(Phase.MEMORY_REACH), _senses(1.1), P0)
    assert st.phase == Phase.HAPTIC_SEARCH
    feel = [c for c in cmds if isinstance(c, C.FeelAt)]
    assert len(feel) == 1 and feel[0].index == 0 and feel[0].offset == (0.0, 0.0)
    assert len(st.haptic_offsets) == len(spiral_offsets(P0.haptic_pitch_m, P0.haptic_spacing_m, P0.haptic_radius_m))
    # the arm still moving: wait
    st2, cmds2 = policy.step(_state(Phase.MEMORY_REACH), _senses(0.8), P0)
    assert st2.phase == Phase.MEMORY_REACH and cmds2 == ()


def test_touch_ends_the_search_reached_and_the_budget_not_found():
    offs = tuple((0.01 * i, 0.0) for i in range(5))
    s0 = _state(Phase.HAPTIC_SEARCH, haptic_offsets=offs, search_index=1)
    st, cmds = policy.step(s0, _senses(1.2, last_touch=(1.15, TARGET, "right"), arm_plan=(1.0, 0.5)), P0)
    assert st.request is None and [c.status for c in cmds if isinstance(c, C.Finish)] == ["reached"]
    assert any(isinstance(c, C.AddNote) and c.note == "found_by_touch" for c in cmds)
    # a touch of something else (the table) does not end it; the arm done: the next point
    st, cmds = policy.step(s0, _senses(1.6, last_touch=(1.15, 99, "right"), arm_plan=(1.0, 0.5)), P0)
    assert st.search_index == 2 and [c.index for c in cmds if isinstance(c, C.FeelAt)] == [2]
    st, cmds = policy.step(s0, _senses(0.5 + P0.haptic_budget_s, arm_plan=(1.0, 0.5)), P0)
    assert [c.status for c in cmds if isinstance(c, C.Finish)] == ["not_found"]
    assert any(isinstance(c, C.Retract) for c in cmds)


def test_target_forgotten_before_the_hand_starts_is_searched_for():
    s0 = _state(Phase.MEMORY_REACH, arm_started=False)
    st, cmds = policy.step(s0, _senses(1.0, known=False, vision_on=True, arm_plan=None), P0)
    assert st.phase == Phase.SEARCH and not any(isinstance(c, C.ReachFromMemory) for c in cmds)
    assert any(isinstance(c, C.AddNote) and c.note == "forgotten" for c in cmds)


P0 = BehaviourParams()
