"""Arm movements around obstacles: a posture-based planner after Rosenbaum et al. (2001).

``plan_arm_path`` keeps the direct joint-space minimum-jerk movement when it is clear of the
obstacles, else adds a smooth out-and-back bounce (``eyehand.motion.ViaTrajectory``), and offers
elbow-swivel alternatives (``swivel_goals``) for a goal posture in collision. The table-top
problems of the benchmark are in ``eyehand.planning.problems``. See docs/planning.md.
"""

from .params import DEFAULT_SWIVEL_ANGLES, PlannerParams
from .planner import STATUSES, ArmPath, RequirementChecker, plan_arm_path
from .swivel import swivel_goals

__all__ = [
    "DEFAULT_SWIVEL_ANGLES",
    "STATUSES",
    "ArmPath",
    "PlannerParams",
    "RequirementChecker",
    "plan_arm_path",
    "swivel_goals",
]
