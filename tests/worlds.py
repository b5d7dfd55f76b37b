"""Shared test worlds (imported by the test modules; ``conftest.py`` exposes them as fixtures)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

import eyehand
from eyehand.behaviour.senses import BodySense

TABLE = {"extents": (1.0, 0.7, 0.04), "position": (0.0, 0.62, 0.70)}
GLASS = (0.20, 0.58, 0.78)


def bar_world(seed: int = 0, glass=GLASS, record: bool = False, **agent_kw):
    """The bar table with a glass on it and Alice seated in front, looking down at it (-30 deg).
    Returns ``(world, alice)``; the scene already shows her gaze."""
    w = eyehand.World(seed=seed, record=record)
    w.add_object("table", "box", **TABLE)
    w.add_object("glass", "cylinder", radius=0.035, height=0.12, position=glass)
    a = w.add_agent("alice", posture_name="seated", **agent_kw)
    a.set_gaze_now(0.0, np.radians(-30))
    w.update_scene()
    return w, a


# --- a fake senses port for the pure reach policy (tests/test_reach_policy.py, tests/test_dark.py)
TARGET = 7


@dataclass
class FakeMemory:
    """The policy's view of memory: beliefs by id."""

    beliefs: dict = field(default_factory=dict)

    def believed(self, object_id):
        return self.beliefs.get(object_id)


@dataclass
class FakeSenses:
    """The senses port the pure reach policy reads (``seen``: the ids in view now)."""

    time: float = 1.0
    memory: FakeMemory = field(default_factory=FakeMemory)
    body: BodySense = None
    attention: str = "passive"
    percept_time: float | None = 0.9
    seen: set = field(default_factory=set)

    def seen_now(self, object_id):
        return object() if object_id in self.seen else None

    def object_id(self, name):
        return TARGET


def fake_body(**kw) -> BodySense:
    """A body sense at rest with its gaze settled (``kw`` overrides any field)."""
    base = dict(
        eye2world=np.eye(4),
        root2world=np.eye(4),
        dominant_hand="right",
        gaze_settled=True,
        gaze_settled_at=0.5,
        gaze_onset=0.3,
        gaze_landed_at=0.45,
        gaze_latency=0.2,
        gaze_in_chest=(0.0, 0.0),
        arm_plan=None,
        goal_status=None,
        goal_foveal=True,
        plan_miss_m=0.0,
        spine_planned=False,
        spine_plan_end=None,
    )
    base.update(kw)
    return BodySense(**base)
