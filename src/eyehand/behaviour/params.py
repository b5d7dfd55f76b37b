"""Tunable parameters of the reach behaviour (times in s, distances in m, angles in deg)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..attention.levels import check_level
from ..types import Corrector
from ..validate import (
    check_choice,
    check_finite_array,
    check_nonnegative,
    check_positive,
)

SEARCH_STRATEGIES = ("sweep", "nearest_first")


@dataclass
class BehaviourParams:
    """Tunable parameters of the reach behaviour (times in s, distances in m, angles in deg)."""

    hand_delay: float = 0.15  # hand onset after gaze (saccade) onset (human data: 100-300 ms)
    corrector: Corrector = "ccd"  # "ccd" (the paper), "accurate" or "dls"
    correction_start: float = 0.75  # fraction of the movement time (Jeannerod's slow final phase)
    correction_duration: float = 0.2
    retarget_radius: float = 0.15
    fitts_a: float = 0.15
    fitts_b: float = 0.12
    min_duration: float = 0.3
    retract_width: float = 0.10  # the rest place's tolerance, m: a retraction's Fitts time
    # search: fixations (azimuth, elevation) of the chest frame, deg: two rows (the table and the
    # floor nearby; shelves above eye level) at 0 and +-60 deg; with the 120 x 90 deg eye they see
    # +-120 deg of azimuth (the +-90 of the method with margin) and -75..+65 deg of elevation
    search_fixations_deg: tuple = (
        (60.0, -30.0),
        (60.0, 20.0),
        (0.0, 20.0),
        (-60.0, 20.0),
        (-60.0, -30.0),
        (0.0, -30.0),
    )
    search_strategy: str = "sweep"  # the order of the fixations: eyehand.behaviour.search.STRATEGIES
    fixation_s: float = 0.25  # eyes on a search fixation (landing to next saccade onset), s
    saccadic_suppression: bool = True  # no percept enters memory while the eyes are in flight
    fovea_deg: float = 10.0  # the inspection look measures a grasp point within this of the line of sight
    motor_noise: float = 0.01  # SD of the joint command noise per rad of joint travel (Harris & Wolpert)
    lean_deg: float = 20.0
    lean_duration: float = 0.6
    palm_offset_fraction: float = 0.45  # palm centre along the hand, from the wrist
    sample_memory: bool = True  # draw the memory target from the memory's uncertainty
    attention_reach: str = "normal"
    attention_check: str = "active"
    # grasping (docs/grasping.md): Jeannerod 1984's grip, and the hold, drink and put-down moves
    grip_margin: float = 0.025  # peak aperture = perceived width + this, m
    grip_peak_fraction: float = 0.65  # of the movement time
    grasp_s: float = 0.12  # the fingers settle on the object, s
    lift_m: float = 0.06  # a picked-up object goes this far up, m
    carry_m: float = 0.08  # above the put-down place before lowering (the base clears the surface), m
    mouth_forward_m: float = 0.05  # the rim of a glass this far in front of the mouth, m
    drink_s: float = 1.0  # the glass held at the mouth, s
    release_s: float = 0.15  # the hand opens, s
    hold_duration: float = 0.6  # a lift, a lowering or a short carry takes at least this long, s
    # haptic search without sight (docs/touch.md): a spiral of palm points around the remembered place
    haptic_budget_s: float = 8.0  # from the start of the search to not_found, s
    haptic_pitch_m: float = 0.06  # between the spiral's turns (less than a hand's width + a glass's), m
    haptic_spacing_m: float = 0.05  # between the palm points along the spiral, m
    haptic_radius_m: float = 0.15  # the spiral's reach around the remembered place, m
    haptic_clearance_m: float = 0.015  # the hand's lowest point above the support's top, m

    def __post_init__(self) -> None:
        # a NaN or negative time here would leave a request waiting for ever: reject it now
        for name in ("hand_delay", "retarget_radius", "fitts_a", "fixation_s", "motor_noise"):
            setattr(self, name, check_nonnegative(name, getattr(self, name)))
        for name in ("grip_margin", "grasp_s", "lift_m", "carry_m", "mouth_forward_m", "drink_s", "release_s"):
            setattr(self, name, check_nonnegative(name, getattr(self, name)))
            if getattr(self, name) > 60.0:
                raise ValueError(f"{name} must be at most 60 (s or m), got {getattr(self, name)!r}")
        if self.grip_margin > 0.1 or self.lift_m > 0.5 or self.carry_m > 0.5 or self.mouth_forward_m > 0.3:
            raise ValueError(
                f"grip_margin (<= 0.1 m), lift_m, carry_m (<= 0.5 m) and mouth_forward_m (<= 0.3 m) must be "
                f"hand-sized, got {self.grip_margin!r}, {self.lift_m!r}, {self.carry_m!r}, {self.mouth_forward_m!r}"
            )
        for name in ("haptic_budget_s", "haptic_pitch_m", "haptic_spacing_m", "haptic_radius_m"):
            setattr(self, name, check_positive(name, getattr(self, name)))
            if getattr(self, name) > (600.0 if name == "haptic_budget_s" else 1.0):
                raise ValueError(f"{name} must be at most {600 if name == 'haptic_budget_s' else 1} (s or m)")
        self.haptic_clearance_m = check_nonnegative("haptic_clearance_m", self.haptic_clearance_m)
        if self.haptic_clearance_m > 0.2:
            raise ValueError(f"haptic_clearance_m must be at most 0.2 m, got {self.haptic_clearance_m!r}")
        for name in (
            "correction_duration",
            "fitts_b",
            "min_duration",
            "retract_width",
            "lean_duration",
            "hold_duration",
        ):
            setattr(self, name, check_positive(name, getattr(self, name)))
        for name in (
            "hand_delay",
            "fitts_a",
            "fitts_b",
            "fixation_s",
            "correction_duration",
            "min_duration",
            "lean_duration",
        ):
            if float(getattr(self, name)) > 60.0:  # a minute per phase at most (quintics overflow far beyond)
                raise ValueError(f"{name} must be at most 60 s, got {getattr(self, name)!r}")
        for name, lo, hi in (
            ("correction_start", 0.0, 1.0),
            ("grip_peak_fraction", 0.05, 0.95),
            ("palm_offset_fraction", 0.0, 1.0),
            ("lean_deg", -90.0, 90.0),
            ("fovea_deg", 0.0, 90.0),
            ("motor_noise", 0.0, 1.0),
        ):
            v = float(check_finite_array(name, getattr(self, name), ()))
            if not lo <= v <= hi:
                raise ValueError(f"{name} must be within [{lo:g}, {hi:g}], got {getattr(self, name)!r}")
            setattr(self, name, v)
        fx = check_finite_array("search_fixations_deg", self.search_fixations_deg, (-1, 2))
        if fx.shape[0] == 0:
            raise ValueError(f"search_fixations_deg must hold at least one fixation, got {self.search_fixations_deg!r}")
        if np.any(np.abs(fx[:, 1]) > 90.0) or np.any(np.abs(fx[:, 0]) > 180.0):
            raise ValueError(
                f"search_fixations_deg: azimuths within +-180 and elevations within +-90 deg, "
                f"got {self.search_fixations_deg!r}"
            )
        self.search_fixations_deg = tuple((float(a), float(e)) for a, e in fx)
        check_choice("search_strategy", self.search_strategy, SEARCH_STRATEGIES)
        check_choice("corrector", self.corrector, ("ccd", "accurate", "dls"))
        for name in ("sample_memory", "saccadic_suppression"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"{name} must be a bool, got {getattr(self, name)!r}")
        for name in ("attention_reach", "attention_check"):
            try:
                check_level(getattr(self, name))
            except ValueError as exc:
                raise ValueError(f"{name}: {exc}") from None

    def palm_in_hand(self, model) -> tuple:
        return (0.0, 0.0, -self.palm_offset_fraction * model.dims["hand"])
