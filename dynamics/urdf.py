"""URDF export of a platform: the planar model's robot, in 3-D.

The exported robot is a floating base link ``body`` carrying four limbs, ``rear_left``,
``rear_right``, ``front_left`` and ``front_right``, mounted at ``y = +-track_width_m / 2``
(y to the left of the direction of travel, x forward, z up). Each limb is a chain::

    body --shoulder--> upper link --elbow--> lower link --wheel--> wheel link

with revolute shoulder and elbow joints and a continuous wheel joint, named
``<limb>_<side>_shoulder``, ``<limb>_<side>_elbow`` and ``<limb>_<side>_wheel``; the
links are ``<limb>_<side>_upper_link``, ``<limb>_<side>_lower_link`` and
``<limb>_<side>_wheel_link`` (the wheel link frame sits at the wheel centre).

Every joint axis is ``0 -1 0``: a positive rotation about -y turns x towards +z, which is
counter-clockwise in the side view, the sign convention of :mod:`dynamics.model`. The
joint values equal the planar model's angles exactly: the rear shoulder frame is turned
by pi about y, so that at zero angles the rear upper link points backwards (-x) and the
front one forwards (+x); each link extends along its own +x axis.

Masses and pitch inertias are the per-side platform values (the planar model lumps left
and right by doubling them). Inertias about the other axes do not enter planar motion;
they are given plausible values that satisfy the triangle inequalities.
"""

from __future__ import annotations

import dataclasses
import math
import xml.etree.ElementTree as ET

from .platform import LIMBS, Platform

SIDES = (("left", 1.0), ("right", -1.0))
JOINT_AXIS = "0 -1 0"

#: Axial inertia of a slender link (about its own x axis), as a fraction of its pitch inertia.
LINK_AXIAL_FRACTION = 0.1
#: Diametral inertia of a wheel (about x and z), as a fraction of its spin inertia; a thin
#: disc has 1/2, a wheel of finite width more.
WHEEL_DIAMETRAL_FRACTION = 0.6

# Actuator ratings are not part of a platform description; URDF requires the attributes.
_EFFORT_PLACEHOLDER = 0.0
_VELOCITY_PLACEHOLDER = 0.0


@dataclasses.dataclass(frozen=True)
class LinkPart:
    """One link's inertial values, as the URDF states them.

    Attributes
    ----------
    name
        Link name, e.g. ``"rear_left_upper_link"``.
    mass_kg
        Mass, kg.
    com_m
        Centre of mass in the link frame (x, y, z), m.
    principal_kg_m2
        Principal inertias about the centre of mass (Ixx, Iyy, Izz), kg m^2, along the link axes.
    """

    name: str
    mass_kg: float
    com_m: tuple[float, float, float]
    principal_kg_m2: tuple[float, float, float]


@dataclasses.dataclass(frozen=True)
class JointPart:
    """One joint of the URDF: its place in the tree and its placement.

    Attributes
    ----------
    name, kind, parent, child
        Joint name, URDF type (``"revolute"`` or ``"continuous"``), parent and child link.
    xyz_m
        Origin of the joint frame in the parent link frame, m.
    rpy_rad
        Roll, pitch and yaw of the joint frame in the parent link frame, rad.
    limits_rad
        Lower and upper joint limit, rad, or ``None`` for a continuous joint.
    """

    name: str
    kind: str
    parent: str
    child: str
    xyz_m: tuple[float, float, float]
    rpy_rad: tuple[float, float, float] = (0.0, 0.0, 0.0)
    limits_rad: tuple[float, float] | None = None


def robot_parts(platform: Platform) -> tuple[tuple[LinkPart, ...], tuple[JointPart, ...]]:
    """Links and joints of the platform's robot: every value the URDF derives from the platform.

    The body link comes first; then, limb by limb and side by side, the upper, lower and
    wheel links and the shoulder, elbow and wheel joints.
    """
    links, joints = [_body_link(platform)], []
    for limb in LIMBS:
        for side, sign in SIDES:
            limb_links, limb_joints = _limb_parts(platform, limb, side, sign)
            links += limb_links
            joints += limb_joints
    return tuple(links), tuple(joints)


def urdf_text(platform: Platform) -> str:
    """URDF description of the platform.

    Parameters
    ----------
    platform
        The platform to describe.

    Returns
    -------
    str
        The URDF document, with an XML declaration.
    """
    robot = ET.Element("robot", name=platform.name)
    robot.append(ET.Comment(" x forward, y left, z up; joint angles counter-clockwise in the side view (about -y) "))
    links, joints = robot_parts(platform)
    robot.append(_link(links[0]))
    # Each limb side's links, then its joints (3 of each), the order of the document.
    for k in range(len(joints) // 3):
        for link in links[1 + 3 * k: 4 + 3 * k]:
            robot.append(_link(link))
        for joint in joints[3 * k: 3 * k + 3]:
            robot.append(_joint(joint))
    ET.indent(robot, space="  ")
    return '<?xml version="1.0"?>\n' + ET.tostring(robot, encoding="unicode") + "\n"


def _num(value: float) -> str:
    """Shortest text that reads back as exactly the same double."""
    return repr(float(value))


def _vec(*values: float) -> str:
    return " ".join(_num(v) for v in values)


def _link(part: LinkPart) -> ET.Element:
    """Link element: mass, COM in the link frame, principal inertias about the COM."""
    link = ET.Element("link", name=part.name)
    inertial = ET.SubElement(link, "inertial")
    ET.SubElement(inertial, "origin", xyz=_vec(*part.com_m), rpy="0 0 0")
    ET.SubElement(inertial, "mass", value=_num(part.mass_kg))
    ixx, iyy, izz = part.principal_kg_m2
    ET.SubElement(
        inertial, "inertia",
        ixx=_num(ixx), ixy="0", ixz="0", iyy=_num(iyy), iyz="0", izz=_num(izz),
    )
    return link


def body_inertias(platform: Platform) -> tuple[float, float, float]:
    """Principal inertias (Ixx, Iyy, Izz) of the body about its COM, kg m^2 (the URDF's and the MJCF's).

    Iyy is the platform's pitch inertia. Ixx and Izz are those of a uniform box spanning
    the outline (x, z) and the track width (y), scaled so that its Iyy matches; a scaled
    box inertia is the inertia of a box, so the triangle inequalities hold.
    """
    iyy = platform.parameters["body.pitch_inertia_kg_m2"]
    outline = platform.outline_m
    length = float(outline[:, 0].max() - outline[:, 0].min())
    height = float(outline[:, 1].max() - outline[:, 1].min())
    width = platform.track_width_m
    pitch_sum = length**2 + height**2
    if pitch_sum <= 0.0:
        return iyy, iyy, iyy
    return iyy * (width**2 + height**2) / pitch_sum, iyy, iyy * (length**2 + width**2) / pitch_sum


def _body_link(platform: Platform) -> LinkPart:
    p = platform.parameters
    com = (p["body.com_x_m"], 0.0, p["body.com_z_m"])
    return LinkPart("body", p["body.mass_kg"], com, body_inertias(platform))


def _segment_link(platform: Platform, limb: str, seg: str, name: str) -> LinkPart:
    """A slender link along its +x axis, COM at ``com_m`` from its proximal joint."""
    p = platform.parameters
    iyy = p[f"{limb}.{seg}.inertia_kg_m2"]
    com = (p[f"{limb}.{seg}.com_m"], 0.0, 0.0)
    return LinkPart(name, p[f"{limb}.{seg}.mass_kg"], com, (LINK_AXIAL_FRACTION * iyy, iyy, iyy))


def _wheel_link(platform: Platform, limb: str, name: str) -> LinkPart:
    """A wheel spinning about y, COM at the wheel centre."""
    p = platform.parameters
    iyy = p[f"{limb}.wheel.inertia_kg_m2"]
    diametral = WHEEL_DIAMETRAL_FRACTION * iyy
    return LinkPart(name, p[f"{limb}.wheel.mass_kg"], (0.0, 0.0, 0.0), (diametral, iyy, diametral))


def _joint(part: JointPart) -> ET.Element:
    """A joint about -y of its frame, placed at ``xyz, rpy`` in the parent link frame."""
    joint = ET.Element("joint", name=part.name, type=part.kind)
    ET.SubElement(joint, "parent", link=part.parent)
    ET.SubElement(joint, "child", link=part.child)
    ET.SubElement(joint, "origin", xyz=_vec(*part.xyz_m), rpy=_vec(*part.rpy_rad))
    ET.SubElement(joint, "axis", xyz=JOINT_AXIS)
    if part.limits_rad is not None:
        ET.SubElement(
            joint, "limit",
            lower=_num(part.limits_rad[0]), upper=_num(part.limits_rad[1]),
            effort=_num(_EFFORT_PLACEHOLDER), velocity=_num(_VELOCITY_PLACEHOLDER),
        )
    return joint


def _limb_parts(platform: Platform, limb: str, side: str, sign: float) -> tuple[list[LinkPart], list[JointPart]]:
    """Links and joints of one limb on one side, from shoulder to wheel."""
    p = platform.parameters
    prefix = f"{limb}_{side}"
    shoulder_joint, elbow_joint = ("RS", "RE") if limb == "rear" else ("FS", "FE")
    # The rear upper link points backwards at zero shoulder angle: pi about y (equally
    # about -y) maps +x to -x and keeps the y axis, so the joint value is unchanged.
    shoulder_rpy = (0.0, math.pi, 0.0) if limb == "rear" else (0.0, 0.0, 0.0)
    shoulder_xyz = (p[f"body.{limb}_shoulder_x_m"], sign * platform.track_width_m / 2.0, p["body.shoulder_z_m"])
    upper, lower, wheel = f"{prefix}_upper_link", f"{prefix}_lower_link", f"{prefix}_wheel_link"
    links = [_segment_link(platform, limb, "upper", upper), _segment_link(platform, limb, "lower", lower),
             _wheel_link(platform, limb, wheel)]
    joints = [
        JointPart(f"{prefix}_shoulder", "revolute", "body", upper, shoulder_xyz, shoulder_rpy,
                  platform.joint_limits_rad[shoulder_joint]),
        JointPart(f"{prefix}_elbow", "revolute", upper, lower, (p[f"{limb}.upper.length_m"], 0.0, 0.0),
                  limits_rad=platform.joint_limits_rad[elbow_joint]),
        JointPart(f"{prefix}_wheel", "continuous", lower, wheel, (p[f"{limb}.lower.length_m"], 0.0, 0.0)),
    ]
    return links, joints
