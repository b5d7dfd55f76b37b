"""What an agent believes: visual memory models (docs/model.md#memory, and beyond).

- :class:`IconicMemory`: the paper's memory, one egocentric observation per object, re-expressed
  from the agent's own motion;
- :class:`LayeredMemory`: iconic memory plus world-space short- and long-term memory with
  promotion heuristics, forgetting by age and capacity;
- :class:`MemoryModel`: the interface both implement (docs/memory.md shows how to write a third).
"""

from __future__ import annotations

from .base import (
    Belief,
    MemoryModel,
    UnknownObjectError,
    ViewQuery,
    Visibility,
    check_object_id,
    observations_from_points,
)
from .events import EventKind, EventLog, LazyEvents, MemoryEvent
from .iconic import IconicMemory
from .layered import LayeredMemory, LayerEntry, PromotionRules, Retention
from .uncertainty import PositionUncertainty, covariance_along, sample_along

__all__ = [
    "Belief",
    "EventKind",
    "EventLog",
    "IconicMemory",
    "LazyEvents",
    "LayerEntry",
    "LayeredMemory",
    "MemoryEvent",
    "MemoryModel",
    "PositionUncertainty",
    "PromotionRules",
    "Retention",
    "UnknownObjectError",
    "ViewQuery",
    "Visibility",
    "check_object_id",
    "covariance_along",
    "observations_from_points",
    "sample_along",
]
