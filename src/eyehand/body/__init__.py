"""The body: the parametric humanoid, its joint table, forward kinematics, postures, URDF."""

from .arm import arm_end_in_shoulder, arm_forward_kinematics, tip_in_hand
from .joints import JointSpec
from .kinematics import (
    capsules_in_world,
    eye2world,
    eye2world_bodies,
    fingertip_in_world,
    forward_kinematics,
    forward_kinematics_batch,
    forward_kinematics_bodies,
    point_in_world,
    shoulder2world,
    wrist_in_world,
)
from .model import ArmChain, BodyModel, BodyState, Capsule, build_humanoid
from .postures import pelvis_drop, place, posture, root_height, seated_posture
from .urdf import to_urdf, write_urdf

__all__ = [
    "ArmChain",
    "BodyModel",
    "arm_end_in_shoulder",
    "arm_forward_kinematics",
    "tip_in_hand",
    "BodyState",
    "Capsule",
    "JointSpec",
    "build_humanoid",
    "capsules_in_world",
    "eye2world",
    "eye2world_bodies",
    "fingertip_in_world",
    "forward_kinematics",
    "forward_kinematics_batch",
    "forward_kinematics_bodies",
    "place",
    "point_in_world",
    "posture",
    "pelvis_drop",
    "seated_posture",
    "root_height",
    "shoulder2world",
    "wrist_in_world",
    "to_urdf",
    "write_urdf",
]
