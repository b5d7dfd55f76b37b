"""URDF export of the humanoid: one link per body frame, one revolute joint per DOF.

The zero pose of eyehand has every link frame aligned with the body axes, so each joint origin is a
pure translation (``rpy = 0 0 0``) and the joint axes are eyehand's axes verbatim. The file loads in
Pinocchio, IKPy, PyBullet and ROS (``robot_state_publisher``); docs/exports.md says how.

Link names (:func:`urdf_link_names`): a frame that carries an anatomical segment is named after the
segment (``pelvis``, ``chest``, ``head``, ``eye_r``, ``upper_arm_r``, ``forearm_r``, ``hand_r``,
``thigh_r``, ``shank_r``, ``foot_r``, ...); the frames between the DOFs of one anatomical joint are
named ``<joint>_link`` (``shoulder_flexion_r_link``). URDF joints keep eyehand's joint names.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np

from ..transforms import rot_axis_cos_sin
from ..util.atomic import atomic_write_text
from .model import BodyModel

__all__ = [
    "DENSITY",
    "EFFORT_PLACEHOLDER",
    "VELOCITY_PLACEHOLDER",
    "capsule_inertia",
    "to_urdf",
    "urdf_link_names",
    "write_urdf",
]

EFFORT_PLACEHOLDER = 100.0
"""``<limit effort>`` of every joint, N m: a placeholder (URDF requires it), not a human torque."""
VELOCITY_PLACEHOLDER = 10.0
"""``<limit velocity>`` of every joint, rad/s: a placeholder of human order of magnitude."""
DENSITY = 1000.0
"""kg/m^3 used for the capsule links' inertials (about that of the human body)."""
VIRTUAL_LINK_MASS = 1e-3
"""kg of links without a capsule: a placeholder so that simulators that need a mass load them."""


def urdf_link_names(model: BodyModel) -> tuple[str, ...]:
    """URDF link name of every body frame, aligned with ``model.frame_names``."""
    _check_model(model)
    by_frame: dict[int, str] = {}
    for seg, frame in model.segments.items():
        by_frame.setdefault(int(frame), seg)  # first name wins if a frame carries two segments
    names = tuple(by_frame.get(k, f"{n}_link") for k, n in enumerate(model.frame_names))
    if names[0] != "pelvis":
        raise ValueError(f"the root frame must be the pelvis segment, got link name {names[0]!r}")
    return names


def capsule_inertia(p0, p1, radius: float, density: float = DENSITY) -> tuple[float, np.ndarray, np.ndarray]:
    """Mass (kg), centre (3,) and inertia (3, 3) about the centre of a solid capsule.

    The capsule is the set of points within ``radius`` (m) of the segment ``p0``-``p1`` (m, any
    frame); the inertia tensor is in that same frame, kg m^2.
    """
    p0 = np.asarray(p0, dtype=np.float64)
    p1 = np.asarray(p1, dtype=np.float64)
    r = float(radius)
    d = p1 - p0
    h = float(np.linalg.norm(d))
    m_cyl = density * math.pi * r * r * h
    m_hemi = density * 2.0 / 3.0 * math.pi * r**3
    i_axial = m_cyl * r * r / 2.0 + 2.0 * m_hemi * 0.4 * r * r
    # hemisphere about its own centroid (83/320 m r^2), shifted by h/2 + 3r/8 (parallel axes)
    i_trans = m_cyl * (r * r / 4.0 + h * h / 12.0) + 2.0 * m_hemi * (0.4 * r * r + h * h / 4.0 + 3.0 * h * r / 8.0)
    u = d / h if h > 0.0 else np.array([0.0, 0.0, 1.0])
    inertia = i_trans * np.eye(3) + (i_axial - i_trans) * np.outer(u, u)
    return m_cyl + 2.0 * m_hemi, 0.5 * (p0 + p1), inertia


def _combined_inertia(parts) -> tuple[float, np.ndarray, np.ndarray]:
    """Mass, centre and inertia about the centre of several rigid parts (parallel-axis theorem)."""
    m = float(sum(p[0] for p in parts))
    c = np.asarray(sum(p[0] * p[1] for p in parts), dtype=float) / m
    inertia = np.zeros((3, 3))
    for mi, ci, Ii in parts:
        r = ci - c
        inertia += Ii + mi * (float(r @ r) * np.eye(3) - np.outer(r, r))
    return m, c, inertia


def _rpy_from_matrix(R: np.ndarray) -> tuple[float, float, float]:
    """URDF roll-pitch-yaw (fixed axes x, y, z: ``R = Rz(yaw) Ry(pitch) Rx(roll)``)."""
    pitch = math.atan2(-R[2, 0], math.hypot(R[0, 0], R[1, 0]))
    if math.hypot(R[0, 0], R[1, 0]) < 1e-12:  # gimbal lock: put everything into roll
        return math.atan2(-R[1, 2], R[1, 1]), pitch, 0.0
    return math.atan2(R[2, 1], R[2, 2]), pitch, math.atan2(R[1, 0], R[0, 0])


def _z_to(u: np.ndarray) -> np.ndarray:
    """A rotation taking +z to the unit vector ``u`` (the cylinder axis)."""
    z = np.array([0.0, 0.0, 1.0])
    c = float(z @ u)
    if c > 1.0 - 1e-12:
        return np.eye(3)
    if c < -1.0 + 1e-12:
        return np.diag([1.0, -1.0, -1.0])
    k = np.cross(z, u)
    s = float(np.linalg.norm(k))
    return rot_axis_cos_sin(k / s, c, s)


def _num(x: float) -> str:
    x = float(x)
    if x.is_integer() and abs(x) < 1e15:
        return str(int(x))  # "0" (never "-0.0"), "1", "-1"
    return repr(x)  # shortest string that round-trips exactly: FK in any parser matches to 1e-15


def _vec(v) -> str:
    return " ".join(_num(c) for c in v)


def _origin(parent: ET.Element, xyz, rpy=(0.0, 0.0, 0.0)) -> None:
    ET.SubElement(parent, "origin", xyz=_vec(xyz), rpy=_vec(rpy))


def _capsule_shapes(link: ET.Element, tag: str, cap, material: bool) -> None:
    """A capsule as a cylinder plus two end spheres: URDF has no capsule every parser reads."""
    p0 = np.asarray(cap.p0, dtype=np.float64)
    p1 = np.asarray(cap.p1, dtype=np.float64)
    d = p1 - p0
    h = float(np.linalg.norm(d))
    shapes = []
    if h > 1e-12:
        shapes.append(
            (
                "cylinder",
                0.5 * (p0 + p1),
                _rpy_from_matrix(_z_to(d / h)),
                {"radius": _num(cap.radius), "length": _num(h)},
            )
        )
    shapes.append(("sphere", p0, (0.0, 0.0, 0.0), {"radius": _num(cap.radius)}))
    if h > 1e-12:
        shapes.append(("sphere", p1, (0.0, 0.0, 0.0), {"radius": _num(cap.radius)}))
    for i, (kind, xyz, rpy, attrs) in enumerate(shapes):
        el = ET.SubElement(link, tag, name=f"{cap.segment}_{kind}{i}")
        _origin(el, xyz, rpy)
        geom = ET.SubElement(el, "geometry")
        ET.SubElement(geom, kind, attrs)
        if material:
            ET.SubElement(el, "material", name="skin")


def _inertial(link: ET.Element, mass: float, com, inertia: np.ndarray) -> None:
    el = ET.SubElement(link, "inertial")
    _origin(el, com)
    ET.SubElement(el, "mass", value=_num(mass))
    I = inertia  # noqa: E741  (the inertia tensor is I)
    ET.SubElement(
        el,
        "inertia",
        ixx=_num(I[0, 0]),
        ixy=_num(I[0, 1]),
        ixz=_num(I[0, 2]),
        iyy=_num(I[1, 1]),
        iyz=_num(I[1, 2]),
        izz=_num(I[2, 2]),
    )


def _placeholder_inertial(link: ET.Element) -> None:
    # a 1 g, 1 cm sphere at the frame origin
    _inertial(link, VIRTUAL_LINK_MASS, (0.0, 0.0, 0.0), np.eye(3) * 0.4 * VIRTUAL_LINK_MASS * 1e-4)


def _check_model(model) -> None:
    if not isinstance(model, BodyModel):
        raise ValueError(f"model must be an eyehand BodyModel, got {type(model).__name__}")


def to_urdf(
    model: BodyModel, name: str = "eyehand_humanoid", *, fingertips: bool = True, cyclopean_eye: bool = True
) -> str:
    """The humanoid as a URDF document (str).

    Parameters
    ----------
    model : BodyModel
        The body (:func:`eyehand.body.build_humanoid`).
    name : str
        ``<robot name>``.
    fingertips : bool
        Add fixed links ``fingertip_r`` / ``fingertip_l`` on the hands at eyehand's fingertip point
        (``(0, 0, -hand length)`` in the hand frame).
    cyclopean_eye : bool
        Add a fixed link ``eye_cyclopean`` on the head midway between the eye centres. It has the
        head's axes, i.e. eyehand's view frame at zero eye angles (the eyes' rotation is in the
        ``eye_r`` / ``eye_l`` links).

    Returns
    -------
    str
        The URDF XML. The root link is ``pelvis`` (eyehand's body frame); lengths in metres, angles
        in radians. Each revolute joint has eyehand's origin (parent frame, zero pose), axis and
        limits; effort and velocity limits are the placeholders :data:`EFFORT_PLACEHOLDER` and
        :data:`VELOCITY_PLACEHOLDER`. Capsule links carry the capsule (a cylinder and two spheres)
        as visual and collision geometry and its solid inertial at :data:`DENSITY`; other links a
        1 g placeholder inertial.
    """
    _check_model(model)
    if not isinstance(name, str) or not name.strip():
        raise ValueError(f"name must be a non-empty string, got {name!r}")
    links = urdf_link_names(model)
    robot = ET.Element("robot", name=name)
    mat = ET.SubElement(robot, "material", name="skin")
    ET.SubElement(mat, "color", rgba="0.85 0.7 0.6 1")

    caps_by_frame: dict[int, list] = {}
    for cap in model.capsules:
        caps_by_frame.setdefault(int(cap.frame), []).append(cap)

    for k, link_name in enumerate(links):
        link = ET.SubElement(robot, "link", name=link_name)
        caps = caps_by_frame.get(k, [])
        if caps:
            _inertial(link, *_combined_inertia([capsule_inertia(c.p0, c.p1, c.radius) for c in caps]))
        else:
            _placeholder_inertial(link)
        for cap in caps:
            _capsule_shapes(link, "visual", cap, material=True)
        for cap in caps:
            _capsule_shapes(link, "collision", cap, material=False)

    for j, joint_name in enumerate(model.joint_names):
        joint = ET.SubElement(robot, "joint", name=joint_name, type="revolute")
        _origin(joint, model.joint_origin[j])
        ET.SubElement(joint, "parent", link=links[int(model.joint_parent[j])])
        ET.SubElement(joint, "child", link=links[j + 1])
        ET.SubElement(joint, "axis", xyz=_vec(model.joint_axis[j]))
        ET.SubElement(
            joint,
            "limit",
            lower=_num(model.lower[j]),
            upper=_num(model.upper[j]),
            effort=_num(EFFORT_PLACEHOLDER),
            velocity=_num(VELOCITY_PLACEHOLDER),
        )

    fixed = []
    if fingertips:
        for s in ("_r", "_l"):
            fixed.append(("fingertip" + s, "hand" + s, (0.0, 0.0, -model.dims["hand"])))
    if cyclopean_eye:
        # both eye chains hang on the head frame, so their origins average in the head frame
        chain_r = model.joint_parent[model.index("eye_yaw_r")]
        chain_l = model.joint_parent[model.index("eye_yaw_l")]
        if not (chain_r == chain_l == model.segments["head"]):
            raise ValueError("the eye joints must hang on the head frame for the cyclopean link")
        eye_r = model.joint_origin[model.index("eye_yaw_r")]
        eye_l = model.joint_origin[model.index("eye_yaw_l")]
        fixed.append(("eye_cyclopean", "head", 0.5 * (eye_r + eye_l)))
    for child, parent, xyz in fixed:
        link = ET.SubElement(robot, "link", name=child)
        _placeholder_inertial(link)
        joint = ET.SubElement(robot, "joint", name=child + "_joint", type="fixed")
        _origin(joint, xyz)
        ET.SubElement(joint, "parent", link=parent)
        ET.SubElement(joint, "child", link=child)

    ET.indent(robot, space="  ")
    header = (
        '<?xml version="1.0"?>\n'
        f"<!-- eyehand humanoid, height {model.height:.4f} m: metres, radians, z up, "
        "x right, y forward; see docs/exports.md -->\n"
    )
    return header + ET.tostring(robot, encoding="unicode") + "\n"


def write_urdf(model: BodyModel, path, name: str = "eyehand_humanoid", **kwargs):
    """Write :func:`to_urdf` to ``path`` atomically; returns the path (``pathlib.Path``)."""
    return atomic_write_text(path, to_urdf(model, name, **kwargs))
