"""The thesis platform in 3-D with its suspension differential: URDF and robot card.

Built from a platform description (:mod:`dynamics.platform`) and its URDF export
(:mod:`dynamics.urdf`): each side's front and rear limbs hang from a side frame (the
*rocker*, ``left_rocker`` and ``right_rocker``) that pivots on the main differential
shaft, a lateral axis through the body; the differential makes the two sides turn in
opposite directions (``differential_right = -differential_left``, a URDF ``<mimic>`` and a
``coupled`` joint in the card). With the differential at zero the robot is the export's
robot exactly: the body keeps the export's inertial less what the rockers carry, so body
and rockers together have the calibrated body's mass, COM and inertia.

What is not published is estimated here, each with its source in the card: the shaft
position (midway between the shoulders, at the shoulders' height) and the rockers'
inertial (two shoulder servos and a side bracket). The shipped files
``dynamics/descriptions/thesis_platform/`` are this module's output for the built-in
calibrated platform (``admissible thesis-card`` regenerates them).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np

from ..errors import PlatformError
from ..platform import Platform
from ..urdf import urdf_text

SIDES = (("left", 1.0), ("right", -1.0))
#: Rocker (side frame) mass per side, kg: two shoulder servos and a bracket.
ROCKER_MASS_KG = 0.3
ROCKER_MASS_SOURCE = ("two shoulder smart servos of the 60 rpm class able to hold 3.2 Nm each (0.12 kg each) "
                      "and a 0.06 kg side bracket; carried by the differential, taken out of the body's mass")
#: Shoulder servo mass, kg (part of the rocker), at each shoulder axis.
SERVO_MASS_KG = 0.12
#: Differential shaft position in the body frame: x (m) midway between the shoulders.
SHAFT_X_M = 0.0
SHAFT_SOURCE = "not published: midway between the shoulder axes, at their height (estimated)"
#: Differential travel written in the URDF (unused by the toolkit: the pose solves it), rad.
DIFFERENTIAL_LIMIT_RAD = math.radians(30.0)
CARD_GROUPS = {"RE": ("rear", "elbow"), "RS": ("rear", "shoulder"), "FS": ("front", "shoulder"),
               "FE": ("front", "elbow")}


def _num(value: float) -> str:
    return repr(float(value))


def _vec(values: np.ndarray) -> str:
    return " ".join(_num(v) for v in values)


def _rocker_inertia(platform: Platform) -> tuple[np.ndarray, np.ndarray]:
    """COM (3,) in the rocker frame and inertia (3, 3) about it: servos at the shoulders, bracket between."""
    p = platform.parameters
    xs = [p["body.rear_shoulder_x_m"] - SHAFT_X_M, p["body.front_shoulder_x_m"] - SHAFT_X_M]
    bracket = ROCKER_MASS_KG - 2 * SERVO_MASS_KG
    length = xs[1] - xs[0]
    com_x = SERVO_MASS_KG * sum(xs) / ROCKER_MASS_KG + bracket * (xs[0] + length / 2) / ROCKER_MASS_KG
    com = np.array([com_x, 0.0, 0.0])
    spread = sum(SERVO_MASS_KG * (x - com_x) ** 2 for x in xs) + bracket * (length**2 / 12 + (xs[0] + length / 2 - com_x) ** 2)
    axial = 1e-4
    return com, np.diag([axial, spread + axial, spread + axial])


def _inertia_matrix(element: ET.Element) -> np.ndarray:
    i = {k: float(element.get(k)) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")}
    return np.array([[i["ixx"], i["ixy"], i["ixz"]], [i["ixy"], i["iyy"], i["iyz"]], [i["ixz"], i["iyz"], i["izz"]]])


def _shift(inertia: np.ndarray, mass: float, d: np.ndarray) -> np.ndarray:
    """Inertia about a point displaced by ``d`` from the COM (parallel axis theorem)."""
    return inertia + mass * (d @ d * np.eye(3) - np.outer(d, d))


def _body_residual(body: ET.Element, shafts: list[np.ndarray], rocker_com: np.ndarray,
                   rocker_inertia: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """Mass, COM and inertia about the COM the body keeps once the rockers are taken out."""
    inertial = body.find("inertial")
    mass = float(inertial.find("mass").get("value"))
    com = np.array([float(v) for v in inertial.find("origin").get("xyz").split()])
    total = _inertia_matrix(inertial.find("inertia"))
    rest_mass = mass - ROCKER_MASS_KG * len(shafts)
    rocker_coms = [s + rocker_com for s in shafts]
    rest_com = (mass * com - ROCKER_MASS_KG * sum(rocker_coms)) / rest_mass
    about_com = total - sum(_shift(rocker_inertia, ROCKER_MASS_KG, c - com) for c in rocker_coms)
    rest = about_com - rest_mass * ((rest_com - com) @ (rest_com - com) * np.eye(3)
                                    - np.outer(rest_com - com, rest_com - com))
    if rest_mass <= 0 or np.linalg.eigvalsh(rest).min() <= 0:
        kept = np.linalg.eigvalsh(rest).min() if rest_mass > 0 else rest_mass
        what = (f"its mass {mass:g} kg" if rest_mass <= 0 else
                f"its inertia (the body would keep a principal moment of {kept:.3g} kg m^2)")
        raise PlatformError(f"platform body.mass_kg and body.pitch_inertia_kg_m2: the two rockers of the 3-D card "
                            f"({len(shafts)} x {ROCKER_MASS_KG:g} kg, shoulder servos at the shoulder axes) exceed "
                            f"{what}; the 3-D card needs a body that carries them")
    return rest_mass, rest_com, rest


def _inertial(mass: float, com: np.ndarray, inertia: np.ndarray) -> ET.Element:
    element = ET.Element("inertial")
    ET.SubElement(element, "origin", xyz=_vec(com), rpy="0 0 0")
    ET.SubElement(element, "mass", value=_num(mass))
    ET.SubElement(element, "inertia", ixx=_num(inertia[0, 0]), ixy=_num(inertia[0, 1]), ixz=_num(inertia[0, 2]),
                  iyy=_num(inertia[1, 1]), iyz=_num(inertia[1, 2]), izz=_num(inertia[2, 2]))
    return element


def thesis_urdf(platform: Platform) -> str:
    """URDF of the platform with its suspension differential (see the module docstring).

    Raises
    ------
    PlatformError
        If the body cannot carry the rockers (lighter than them, or with less inertia
        than they take out of it).
    """
    robot = ET.fromstring(urdf_text(platform))
    robot.set("name", f"{platform.name}, with its suspension differential")
    p = platform.parameters
    shafts = [np.array([SHAFT_X_M, sign * platform.track_width_m / 2, p["body.shoulder_z_m"]]) for _, sign in SIDES]
    rocker_com, rocker_inertia = _rocker_inertia(platform)
    body = robot.find("link[@name='body']")
    mass, com, inertia = _body_residual(body, shafts, rocker_com, rocker_inertia)
    body.remove(body.find("inertial"))
    body.append(_inertial(mass, com, inertia))
    for (side, _), shaft in zip(SIDES, shafts):
        rocker = ET.SubElement(robot, "link", name=f"{side}_rocker")
        rocker.append(_inertial(ROCKER_MASS_KG, rocker_com, rocker_inertia))
        joint = ET.SubElement(robot, "joint", name=f"differential_{side}", type="revolute")
        ET.SubElement(joint, "parent", link="body")
        ET.SubElement(joint, "child", link=f"{side}_rocker")
        ET.SubElement(joint, "origin", xyz=_vec(shaft), rpy="0 0 0")
        ET.SubElement(joint, "axis", xyz="0 -1 0")
        ET.SubElement(joint, "limit", lower=_num(-DIFFERENTIAL_LIMIT_RAD), upper=_num(DIFFERENTIAL_LIMIT_RAD),
                      effort="0.0", velocity="0.0")
        if side == "right":
            ET.SubElement(joint, "mimic", joint="differential_left", multiplier="-1.0", offset="0.0")
        for limb in ("rear", "front"):
            shoulder = robot.find(f"joint[@name='{limb}_{side}_shoulder']")
            shoulder.find("parent").set("link", f"{side}_rocker")
            origin = shoulder.find("origin")
            xyz = np.array([float(v) for v in origin.get("xyz").split()]) - shaft
            origin.set("xyz", _vec(xyz))
    ET.indent(robot, space="  ")
    return '<?xml version="1.0"?>\n' + ET.tostring(robot, encoding="unicode") + "\n"
