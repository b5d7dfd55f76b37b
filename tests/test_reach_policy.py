"""The reach policy as a table: (phase, what the agent senses) -> (next phase, commands).

The policy is pure: these cases build a state and a fake senses port by hand, call
``policy.step`` and compare the next phase and the kinds (and key values) of the commands with
the rules of the method (docs/behaviour.md). No world, no renderer.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from worlds import TARGET, FakeMemory, FakeSenses
from worlds import fake_body as body

from eyehand.behaviour import commands as C
from eyehand.behaviour import policy
from eyehand.behaviour.params import BehaviourParams
from eyehand.behaviour.phases import Phase, ReachRequest, Status
from eyehand.memory.base import Belief, Visibility

P = BehaviourParams()


def belief(p=(0.2, 0.5, -0.3), visibility=Visibility.SEEN) -> Belief:
    return Belief(TARGET, np.asarray(p, float), 0.9, 0.6, np.array([0.0, 1.0, 0.0]), 50, visibility)


def senses(t=1.0, seen=False, known=True, visibility=Visibility.SEEN, p=(0.2, 0.5, -0.3), **body_kw):
    mem = FakeMemory({TARGET: belief(p, visibility)} if known else {})
    return FakeSenses(time=t, memory=mem, body=body(**body_kw), seen={TARGET} if seen else set())


def request(hand=None) -> ReachRequest:
    return ReachRequest(agent="a", target="glass", target_id=TARGET, requested_at=0.0, hand=hand)


FIXATIONS = tuple((float(np.radians(a)), float(np.radians(e))) for a, e in P.search_fixations_deg)


def running(phase, t_phase=0.5, hand="right", **kw) -> policy.ReachState:
    kw.setdefault("arm_started", phase not in (Phase.LOOK, Phase.SEARCH))
    kw.setdefault("fixations", FIXATIONS if phase == Phase.SEARCH else ())
    return policy.ReachState(
        request=request(hand), phase=phase, t_phase=t_phase, hand=hand, attention_before="normal", **kw
    )


def kinds(cmds) -> list[str]:
    return [type(c).__name__ for c in cmds]


def phases_entered(cmds) -> list[Phase]:
    return [c.phase for c in cmds if isinstance(c, C.EnterPhase)]


# --- taking up a request -----------------------------------------------------------------------
@pytest.mark.parametrize(
    "seen, known, first",
    [
        (True, True, Phase.LOOK),  # rule 1: in view
        (False, True, Phase.MEMORY_REACH),  # rule 2: remembered
        (False, False, Phase.SEARCH),  # rule 3: neither
    ],
)
def test_new_request_starts_by_rule(seen, known, first):
    st, _ = policy.submit(policy.ReachState(), request(), senses(seen=seen, known=known), P)
    st, cmds = policy.step(st, senses(seen=seen, known=known), P)
    assert st.phase == first and phases_entered(cmds) == [first]
    assert st.attention_before == "passive"  # what it restores at the end
    if first == Phase.LOOK:
        assert kinds(cmds) == ["SetHand", "EnterPhase", "SetAttention", "LookAtPoint"]
        assert cmds[2].level == P.attention_reach
        assert np.allclose(cmds[3].p_in_world, (0.2, 0.5, -0.3))  # eye2world = identity
    elif first == Phase.MEMORY_REACH:
        assert kinds(cmds) == ["SetHand", "EnterPhase", "SetAttention", "LookAtPoint"]  # the eye goes first
        assert cmds[2].level == P.attention_check and st.place_in_world == pytest.approx((0.2, 0.5, -0.3))
        assert not st.arm_started
    else:
        assert kinds(cmds) == ["SetHand", "EnterPhase", "SetAttention", "LookDirection"]
        assert cmds[2].level == "active"
        assert cmds[3].azimuth == pytest.approx(np.radians(P.search_fixations_deg[0][0]))
        assert cmds[3].elevation == pytest.approx(np.radians(P.search_fixations_deg[0][1]))


@pytest.mark.parametrize(
    "x, dominant, hand",
    [
        (0.20, "right", "right"),
        (-0.20, "right", "left"),
        (0.03, "left", "left"),
        (-0.03, "right", "right"),
    ],
)
def test_hand_is_the_side_of_the_target_or_the_dominant_one_near_the_midline(x, dominant, hand):
    s = senses(seen=True, p=(x, 0.5, -0.3), dominant_hand=dominant)
    st, _ = policy.submit(policy.ReachState(), request(), s, P)
    st, cmds = policy.step(st, s, P)
    assert cmds[0] == C.SetHand(st.request, hand) and st.hand == hand


def test_a_second_request_cancels_the_first_at_once():
    st = running(Phase.VISUAL_REACH)
    old = st.request
    new = request()
    st2, cmds = policy.submit(st, new, senses(arm_plan=(0.5, 0.6), spine_planned=True), P)
    assert kinds(cmds) == ["Finish", "Lean", "SetAttention", "Retract"]
    assert cmds[0] == C.Finish(old, Status.CANCELLED) and cmds[1].lateral == 0.0 and cmds[3] == C.Retract("right")
    assert cmds[2].level == "normal"  # back to the level before the reach
    assert st2.queued is new and st2.request is None


# --- the phase rules (one row each) ------------------------------------------------------------
CASES = [
    # (name, state, senses, next phase, command kinds)
    (
        "look: the hand waits hand_delay after the saccade's onset",
        running(Phase.LOOK, t_phase=0.5),
        senses(seen=True, gaze_onset=1.0 - P.hand_delay + 0.01),
        Phase.LOOK,
        [],
    ),
    (
        "look: then the visual reach",
        running(Phase.LOOK, t_phase=0.5),
        senses(seen=True, gaze_onset=1.0 - P.hand_delay),
        Phase.VISUAL_REACH,
        ["ReachVisually", "EnterPhase", "SetAttention"],
    ),
    (
        "memory reach: the hand waits for the gaze",
        running(Phase.MEMORY_REACH, place_in_world=(0.2, 0.5, -0.3), arm_started=False),
        senses(gaze_onset=1.0 - P.hand_delay + 0.01),
        Phase.MEMORY_REACH,
        [],
    ),
    (
        "memory reach: the hand goes hand_delay after the saccade's onset",
        running(Phase.MEMORY_REACH, place_in_world=(0.2, 0.5, -0.3), arm_started=False),
        senses(gaze_onset=1.0 - P.hand_delay, visibility=Visibility.ABSENT),
        Phase.MEMORY_REACH,
        ["ReachFromMemory"],
    ),
    (
        "memory reach: in view when the hand goes -> a visual reach",
        running(Phase.MEMORY_REACH, place_in_world=(0.2, 0.5, -0.3), arm_started=False),
        senses(seen=True, gaze_onset=0.5),
        Phase.VISUAL_REACH,
        ["ReachVisually", "EnterPhase", "SetAttention"],
    ),
    (
        "visual reach: correction from correction_start",
        running(Phase.VISUAL_REACH),
        senses(arm_plan=(1.0 - P.correction_start * 0.4, 0.4)),
        Phase.CORRECTION,
        ["EnterPhase", "ReachVisually"],
    ),
    (
        "visual reach: before correction_start",
        running(Phase.VISUAL_REACH),
        senses(arm_plan=(1.0 - P.correction_start * 0.4 + 0.01, 0.4)),
        Phase.VISUAL_REACH,
        [],
    ),
    (
        "correction: done at the movement's end",
        running(Phase.CORRECTION),
        senses(arm_plan=(0.6, 0.4), goal_status="reached", spine_planned=False),
        Phase.DONE,
        ["Finish", "SetAttention"],
    ),
    (
        "correction: re-aim while the goal is still peripheral",
        running(Phase.CORRECTION, t_phase=0.9),
        senses(seen=True, arm_plan=(0.6, 0.6), goal_foveal=False),
        Phase.CORRECTION,
        ["ReachVisually"],
    ),
    (
        "correction: no re-aim after the correction window",
        running(Phase.CORRECTION, t_phase=0.5),
        senses(seen=True, arm_plan=(0.6, 0.6), goal_foveal=False),
        Phase.CORRECTION,
        [],
    ),
    (
        "correction: the trunk turned under the shoulder -> aim again",
        running(Phase.CORRECTION, t_phase=0.9),
        senses(seen=True, arm_plan=(0.6, 0.6), plan_miss_m=0.02, goal_status="reached"),
        Phase.CORRECTION,
        ["ReachVisually"],
    ),
    (
        "correction: a foveal goal is kept",
        running(Phase.CORRECTION),
        senses(seen=True, arm_plan=(0.6, 0.6), goal_foveal=True),
        Phase.CORRECTION,
        [],
    ),
    (
        "correction: out of reach",
        running(Phase.CORRECTION),
        senses(arm_plan=(0.6, 0.4), goal_status="out_of_reach"),
        Phase.DONE,
        ["Finish", "SetAttention", "Retract"],
    ),
    (
        "visual reach: seen gone from its place",
        running(Phase.VISUAL_REACH),
        senses(visibility=Visibility.ABSENT, arm_plan=(0.9, 0.6)),
        Phase.RETRACT,
        ["AddNote", "EnterPhase", "Retract"],
    ),
    (
        "memory reach: seen near the remembered place -> re-target",
        running(Phase.MEMORY_REACH, place_in_world=(0.2, 0.5, -0.3)),
        senses(seen=True, p=(0.25, 0.5, -0.3)),
        Phase.VISUAL_REACH,
        ["ScoreRetarget", "ReachVisually", "EnterPhase", "SetAttention"],
    ),
    (
        "memory reach: seen far from it -> moved: the eyes go there, the hand follows (the paper's rule)",
        running(Phase.MEMORY_REACH, place_in_world=(0.2, 0.5, -0.3)),
        senses(seen=True, p=(0.2 + P.retarget_radius + 0.01, 0.5, -0.3)),
        Phase.MEMORY_REACH,
        ["AddNote", "ScoreRetarget", "LookAtPoint"],
    ),
    (
        "memory reach: moved to the other side -> the other hand",
        running(Phase.MEMORY_REACH, place_in_world=(0.2, 0.5, -0.3)),
        senses(seen=True, p=(-0.2, 0.5, -0.3)),
        Phase.MEMORY_REACH,
        ["AddNote", "ScoreRetarget", "Retract", "SetHand", "LookAtPoint"],
    ),
    (
        "memory reach: place in view, uncovered, not seen -> absent",
        running(Phase.MEMORY_REACH, place_in_world=(0.2, 0.5, -0.3)),
        senses(visibility=Visibility.ABSENT),
        Phase.RETRACT,
        ["AddNote", "EnterPhase", "Retract"],
    ),
    (
        "memory reach: place covered -> look around",
        running(Phase.MEMORY_REACH, place_in_world=(0.2, 0.5, -0.3)),
        senses(visibility=Visibility.OCCLUDED),
        Phase.LOOK_AROUND,
        ["AddNote", "Lean", "EnterPhase", "LookAtPoint"],
    ),
    (
        "memory reach: gaze not settled yet",
        running(Phase.MEMORY_REACH, place_in_world=(0.2, 0.5, -0.3)),
        senses(visibility=Visibility.ABSENT, gaze_settled=False),
        Phase.MEMORY_REACH,
        [],
    ),
    (
        "memory reach: no percept since the gaze settled",
        running(Phase.MEMORY_REACH, place_in_world=(0.2, 0.5, -0.3)),
        senses(visibility=Visibility.ABSENT, gaze_settled_at=0.95),
        Phase.MEMORY_REACH,
        [],
    ),
    (
        "look around: still leaning",
        running(Phase.LOOK_AROUND, place_in_world=(0.2, 0.5, -0.3), lean_sides=(1.0,)),
        senses(seen=True, spine_planned=True, spine_plan_end=1.2),
        Phase.LOOK_AROUND,
        [],
    ),
    (
        "look around: covered from the other side too",
        running(Phase.LOOK_AROUND, place_in_world=(0.2, 0.5, -0.3), lean_sides=(1.0,)),
        senses(visibility=Visibility.OCCLUDED, spine_planned=True, spine_plan_end=0.9),
        Phase.LOOK_AROUND,
        ["AddNote", "Lean", "EnterPhase", "LookAtPoint"],
    ),
    (
        "look around: covered from both sides -> reached by memory",
        running(Phase.LOOK_AROUND, place_in_world=(0.2, 0.5, -0.3), lean_sides=(1.0, -1.0)),
        senses(visibility=Visibility.OCCLUDED, spine_planned=True, spine_plan_end=0.9),
        Phase.CORRECTION,
        ["AddNote", "Lean", "EnterPhase"],
    ),
    (
        "retract: then search",
        running(Phase.RETRACT, after_retract="search"),
        senses(arm_plan=(0.2, 0.6)),
        Phase.SEARCH,
        ["EnterPhase", "SetAttention", "LookDirection"],
    ),
    (
        "retract: under way",
        running(Phase.RETRACT, after_retract="search"),
        senses(arm_plan=(0.5, 0.6)),
        Phase.RETRACT,
        [],
    ),
    (
        "search: found -> look",
        running(Phase.SEARCH, search_index=2),
        senses(seen=True),
        Phase.LOOK,
        ["SetHand", "EnterPhase", "SetAttention", "LookAtPoint"],
    ),
    (
        "search: eyes in flight",
        running(Phase.SEARCH, search_index=2, fixation_requested_at=0.8),
        senses(known=False, gaze_landed_at=None),
        Phase.SEARCH,
        [],
    ),
    (
        "search: a landing from before this fixation's request",
        running(Phase.SEARCH, search_index=2, fixation_requested_at=0.8),
        senses(known=False, gaze_landed_at=0.7),
        Phase.SEARCH,
        [],
    ),
    (
        "search: landed, the next saccade asked for one latency before fixation_s is over",
        running(Phase.SEARCH, search_index=2, fixation_requested_at=0.4),
        senses(known=False, gaze_landed_at=1.0 - P.fixation_s + 0.2),
        Phase.SEARCH,
        ["LookDirection"],
    ),
    (
        "search: landed, fixating",
        running(Phase.SEARCH, search_index=2, fixation_requested_at=0.4),
        senses(known=False, gaze_landed_at=1.0 - P.fixation_s + 0.2 + 0.02),
        Phase.SEARCH,
        [],
    ),
    (
        "search: sweep over -> not found after the last full fixation",
        running(Phase.SEARCH, search_index=len(P.search_fixations_deg) - 1, fixation_requested_at=0.4),
        senses(known=False, arm_plan=None, gaze_landed_at=1.0 - P.fixation_s),
        Phase.DONE,
        ["LookDirection", "Finish", "SetAttention"],
    ),
]


@pytest.mark.parametrize("name, state, sense, next_phase, cmd_kinds", CASES, ids=[c[0] for c in CASES])
def test_policy_table(name, state, sense, next_phase, cmd_kinds):
    before = replace(state)
    st, cmds = policy.step(state, sense, P)
    assert st.phase == next_phase, name
    assert kinds(cmds) == cmd_kinds, name
    assert state == before  # the input state is not changed (frozen, pure)
    if next_phase == Phase.DONE:
        assert st.request is None
        assert any(isinstance(c, C.SetAttention) and c.level == "normal" for c in cmds)  # restored


def test_search_found_keeps_a_requested_hand():
    st = running(Phase.SEARCH, search_index=2, hand_requested=True, hand="left")
    st2, cmds = policy.step(st, senses(seen=True, p=(0.3, 0.5, -0.3)), P)
    assert "SetHand" not in kinds(cmds) and st2.hand == "left"


def test_cancel_requested_finishes_cancelled():
    st = running(Phase.MEMORY_REACH, place_in_world=(0.2, 0.5, -0.3))
    st.request.cancel()
    st2, cmds = policy.step(st, senses(arm_plan=(0.5, 0.6)), P)
    assert cmds[0] == C.Finish(st.request, Status.CANCELLED) and st2.request is None
    assert kinds(cmds) == ["Finish", "SetAttention", "Retract"]


def test_idle_state_costs_nothing():
    st = policy.ReachState()
    assert policy.step(st, senses(), P) == (st, ())


@pytest.mark.parametrize("seed", range(20))
def test_random_senses_never_change_the_input_and_always_name_a_phase(seed):
    """Invariant over random cases: any phase x any sensing gives a valid next state."""
    rng = np.random.default_rng(seed)
    phases = [
        Phase.LOOK,
        Phase.VISUAL_REACH,
        Phase.CORRECTION,
        Phase.MEMORY_REACH,
        Phase.LOOK_AROUND,
        Phase.RETRACT,
        Phase.SEARCH,
    ]
    phase = phases[int(rng.integers(len(phases)))]
    vis = list(Visibility)[int(rng.integers(len(Visibility)))]
    st = running(
        phase,
        t_phase=float(rng.uniform(0, 1)),
        place_in_world=(0.2, 0.5, -0.3),
        after_retract="search",
        search_index=int(rng.integers(-1, 8)),
        arm_started=bool(rng.integers(2)),
        fixation_since=float(rng.uniform(0, 1)),
        fixation_requested_at=float(rng.uniform(0, 1)),
        lean_sides=tuple(float(x) for x in rng.choice([1.0, -1.0], rng.integers(0, 3))),
    )
    seen = bool(rng.integers(2))
    sense = senses(
        t=1.0,
        seen=seen,
        known=seen or bool(rng.integers(2)),  # seen implies remembered
        visibility=vis,
        p=tuple(rng.uniform(-0.5, 0.5, 3)),
        gaze_settled=bool(rng.integers(2)),
        arm_plan=(float(rng.uniform(0, 1)), 0.5),
        gaze_onset=float(rng.uniform(0, 1)),
        gaze_landed_at=[None, float(rng.uniform(0, 1))][rng.integers(2)],
        goal_status=str(rng.choice(["reached", "out_of_reach"])),
        spine_planned=bool(rng.integers(2)),
        spine_plan_end=float(rng.uniform(0.5, 1.5)),
    )
    before = replace(st)
    st2, cmds = policy.step(st, sense, P)
    assert st == before
    assert st2.phase in set(Phase)
    finishes = [c for c in cmds if isinstance(c, C.Finish)]
    assert len(finishes) <= 1 and (st2.request is None) == bool(finishes)
    for c in cmds:
        if isinstance(c, (C.LookAtPoint,)):
            assert np.all(np.isfinite(c.p_in_world))


def test_possibly_occluded_is_noted_once():
    st = running(Phase.LOOK_AROUND, place_in_world=(0.2, 0.5, -0.3), lean_sides=(1.0,))
    st.request.notes.append("possibly_occluded")
    _, cmds = policy.step(st, senses(visibility=Visibility.OCCLUDED, spine_planned=True, spine_plan_end=0.9), P)
    assert kinds(cmds) == ["Lean", "EnterPhase", "LookAtPoint"]
    assert cmds[0].lateral == pytest.approx(-np.radians(P.lean_deg))  # the other side now
