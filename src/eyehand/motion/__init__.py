"""Motion over time: minimum-jerk trajectories, re-targeting, Fitts' law durations (docs/motion.md).

Numpy at import; the per-tick evaluation (``position_at``) loads its numba loops
(:mod:`eyehand.motion.kernels`) on first use, and the hand-path helper imports the body's numba
kinematics only when called.
"""

from .fitts import FITTS_A, FITTS_B, fitts_duration
from .hand import hand_path_in_world, path_speed
from .profiles import (
    MAX_SKEW,
    minimum_jerk,
    minimum_jerk_progress,
    quintic_coefficients,
)
from .trajectory import Trajectory, straight_line
from .via import ViaTrajectory

__all__ = [
    "FITTS_A",
    "FITTS_B",
    "MAX_SKEW",
    "Trajectory",
    "ViaTrajectory",
    "fitts_duration",
    "hand_path_in_world",
    "minimum_jerk",
    "minimum_jerk_progress",
    "path_speed",
    "quintic_coefficients",
    "straight_line",
]
