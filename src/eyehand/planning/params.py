"""Planner parameters (docs/planning.md#parameters-plannerparams-frozen-validated)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..validate import check_finite_array, check_int, check_positive

DEFAULT_SWIVEL_ANGLES = tuple(float(np.radians(a)) for a in (-20.0, 20.0, -40.0, 40.0, -60.0, 60.0))
"""Elbow swivel angles tried for a colliding goal posture, rad (nearest first)."""


@dataclass(frozen=True)
class PlannerParams:
    """How the posture-based planner searches (all lengths m, angles rad, times s).

    Attributes
    ----------
    clearance_m : float
        Margin kept between the arm's capsules and every obstacle along the path (default 0.03: a
        few centimetres, Rosenbaum et al.'s kind of design-default margin). The start and goal
        postures may be closer (a hand at the glass on the table): see ``approach_slope``.
    step_fraction : float
        Largest displacement of any point of the arm between two checked postures, as a fraction
        of ``clearance_m`` (default 0.5). Samples are checked against ``clearance_m`` plus half
        that step, so the continuous path keeps ``clearance_m`` between them.
    approach_slope : float
        Near the ends the required clearance of a capsule is its own clearance at the start (or
        goal), if smaller than the margin, plus ``approach_slope`` times how far its point nearest
        the obstacles has moved from there (default 0.5): an arm resting on the table must leave
        it at least that steeply, a hand at the glass arrive so (docs/planning.md#the-requirement).
    max_iterations : int
        Candidate paths evaluated at most per pass (the straight ones included), default 120.
    time_budget_s : float or None
        Wall-clock budget of one plan, s (default None: the iteration budget alone bounds it).
    swivel_angles : tuple of float
        Elbow swivel angles tried, in order, for a goal posture in collision (rad).
    clearance_weight : float
        Cost of a candidate = ``|via|`` (rad) ``- clearance_weight * min(clearance, 2 clearance_m)``;
        rad per m (default 2: 1 cm of extra clearance is worth 0.02 rad less bounce). Kept for
        compatibility: the search returns its first clear bounce, so nothing is compared now.
    max_step_rad : float
        Largest change of the bounce per push iteration, rad (default 0.6).
    relaxed_fractions : tuple of float
        When no path keeps ``clearance_m``, the search is run again with the margin and the
        ``approach_slope`` times each of these in turn (default ``(0.5, 0.25)``: 1.5 cm and 0.25,
        then 7.5 mm and 0.125); each pass has its own ``max_iterations``. The margin a returned
        path keeps is ``ArmPath.margin_m``. ``()``: the full margin only.
    """

    clearance_m: float = 0.03
    step_fraction: float = 0.5
    approach_slope: float = 0.5
    max_iterations: int = 120
    time_budget_s: float | None = None
    swivel_angles: tuple = DEFAULT_SWIVEL_ANGLES
    clearance_weight: float = 2.0
    max_step_rad: float = 0.6
    relaxed_fractions: tuple = (0.5, 0.25)

    def __post_init__(self):
        check_positive("clearance_m", self.clearance_m)
        if self.clearance_m > 0.5:
            raise ValueError(f"clearance_m must be at most 0.5 m, got {self.clearance_m!r}")
        f = check_positive("step_fraction", self.step_fraction)
        if f > 1.0:
            raise ValueError(f"step_fraction must be in (0, 1], got {self.step_fraction!r}")
        a = check_positive("approach_slope", self.approach_slope)
        if a > 1.0:
            raise ValueError(f"approach_slope must be in (0, 1], got {self.approach_slope!r}")
        check_int("max_iterations", self.max_iterations, minimum=1, maximum=100_000)
        if self.time_budget_s is not None:
            check_positive("time_budget_s", self.time_budget_s)
        ang = check_finite_array("swivel_angles", np.asarray(self.swivel_angles, dtype=np.float64).reshape(-1))
        if np.any(np.abs(ang) > np.pi):
            raise ValueError(f"swivel_angles must be in [-pi, pi] rad, got {self.swivel_angles!r}")
        object.__setattr__(self, "swivel_angles", tuple(float(x) for x in ang))
        w = float(check_finite_array("clearance_weight", self.clearance_weight, ()))
        if w < 0.0:
            raise ValueError(f"clearance_weight must be >= 0, got {self.clearance_weight!r}")
        check_positive("max_step_rad", self.max_step_rad)
        fr = check_finite_array("relaxed_fractions", np.asarray(self.relaxed_fractions, dtype=np.float64).reshape(-1))
        if np.any(fr <= 0.0) or np.any(fr >= 1.0) or np.any(np.diff(fr) >= 0.0):
            raise ValueError(f"relaxed_fractions must be decreasing and in (0, 1), got {self.relaxed_fractions!r}")
        object.__setattr__(self, "relaxed_fractions", tuple(float(x) for x in fr))

    @property
    def step_m(self) -> float:
        """Largest arm displacement between two checked postures, m."""
        return self.step_fraction * self.clearance_m
