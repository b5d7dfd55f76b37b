"""Hearing: sounds in the world, their level at an agent's ears, and where the agent hears them.

Pure functions and frozen values (docs/hearing.md#hearing-sounds-localisation-with-human-error-orienting): :mod:`.sound` (sound events, the inverse
square law, masking), :mod:`.localise` (the human localisation errors). The world keeps the
sounds and hands each agent what reaches its ears; the agent turns toward what captures its
attention and keeps what it heard in memory.
"""

from __future__ import annotations

from .localise import AuditoryObservation, HearingParams, heard_covariance, localise
from .sound import Sound, audible, level_at

__all__ = ["AuditoryObservation", "HearingParams", "Sound", "heard_covariance", "audible", "level_at", "localise"]
