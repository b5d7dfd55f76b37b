"""Collision geometry: signed distances between capsules (arms, bodies) and scene obstacles.

Obstacles are packed once (:meth:`Obstacles.from_scene`) into flat arrays; the queries are numba
kernels over them. Signed distance: the gap between the two surfaces when apart, minus the
penetration depth when they overlap (m). See docs/collision.md.

>>> from eyehand.collision import Obstacles, capsule_clearance
"""

from .arm import ARM_SEGMENTS, arm_capsule_geometry, arm_capsules
from .kernels import BOX, CAPSULE, CYLINDER, MESH, SPHERE
from .obstacles import KIND_NAMES, Obstacles, rigid_inverse
from .queries import (
    Contacts,
    arm_clearance,
    capsule_clearance,
    capsule_distances,
    closest_contacts,
    path_clearance,
    path_first_collision,
)

__all__ = [
    "ARM_SEGMENTS",
    "BOX",
    "CAPSULE",
    "CYLINDER",
    "KIND_NAMES",
    "MESH",
    "SPHERE",
    "Contacts",
    "Obstacles",
    "arm_capsule_geometry",
    "arm_clearance",
    "arm_capsules",
    "capsule_clearance",
    "capsule_distances",
    "closest_contacts",
    "path_clearance",
    "path_first_collision",
    "rigid_inverse",
]
