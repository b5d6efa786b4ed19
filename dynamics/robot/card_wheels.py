"""The wheels of a robot card: their tyres, and their geometry read where it is written.

A wheel is a tyre of outer radius ``R`` and width ``w`` whose edges are rounded to the
tyre radius ``rho`` (``0 <= rho <= w / 2``): ``rho = 0`` is a sharp-edged cylinder,
``rho = w / 2`` a torus whose tube is the tread, and the thin disc is the limit
``w -> 0``. It spins about its joint's axis, its *disc centre* (the middle of the tread,
on the axis) at ``centre_offset_m`` from the link's origin along that axis. The wheel's
link hangs from its spin joint directly or through fixed joints (a tyre fixed to a hub
fixed to a motor's rotor): the axis is then carried into the link's frame.

Where each number comes from:

- a ``<cylinder>`` collision shape on the wheel's link in the URDF gives the radius, the
  width (its length) and the disc centre (its origin); the cylinder must lie along the
  spin axis, centred on it. Its numbers take their provenance from the card's
  ``[provenance]`` patterns, at the addresses ``link.<link>.collision.radius``,
  ``.length`` and ``.origin.x|y|z``;
- otherwise the card's ``radius_m``, ``width_m`` and ``centre_offset_m`` (default 0: the
  link origin is the disc centre). Where both state a number, they must agree.

Many published URDFs put a wheel's frame on its axle joint with the disc further out
along the axis; when neither source places the disc and the link's centre of mass lies
off its origin along the axis by more than a tenth of the radius, the card carries a
warning (the disc is then taken centred on the link origin).

``camber_limit_deg`` (default :data:`DEFAULT_CAMBER_LIMIT_DEG`) bounds, in every 3-D
optimisation, the tilt of the wheel's plane from the vertical while the robot rests on
flat ground: a wheel driven far from upright rides on its sidewall.
"""

from __future__ import annotations

import dataclasses
import fnmatch
import functools
import math
import xml.etree.ElementTree as ET
from typing import TYPE_CHECKING

import numpy as np

from ..errors import RobotCardError
from ..plausibility import check_length, check_spin_inertia
from ..platform import Quantity
from .card_reader import CardReader
from .urdf_reader import Urdf, inertia_tensor, parse_floats

if TYPE_CHECKING:
    from .card import JointSpec

#: Camber limit of a wheel whose card states none, degrees from the vertical.
DEFAULT_CAMBER_LIMIT_DEG = 30.0
#: A collision cylinder lies along the spin axis and is centred on it to this (rad, m).
ALIGNMENT_TOLERANCE = 1e-6
#: Card and URDF agree on a wheel's radius, width and centre to this, m.
AGREEMENT_TOLERANCE = 1e-9
#: Camber ``|n . a|`` (the sine of the tilt from a plane's normal) over which a flat tread's
#: contact point moves from its mid-plane to the edge facing the plane (:mod:`dynamics.robot.model3d`).
FLAT_TREAD_CAMBER = 1e-3
#: A wheel link's COM further than this fraction of the radius from its origin along the axis is warned about.
COM_OFFSET_FRACTION = 0.1


@dataclasses.dataclass(frozen=True)
class Wheel:
    """A wheel: a tyre spinning about its link's joint axis (see the module docstring).

    Attributes
    ----------
    name, link, joint
        Card name, URDF link and spin joint (the first movable joint above the link).
    radius_m, tyre_radius_m, width_m
        Outer radius, the radius its edges are rounded to (0: sharp-edged cylinder,
        ``width_m / 2``: torus) and width, m.
    axis
        Unit spin axis in the link's frame: the joint's axis, turned by the fixed joints
        between the joint and the link.
    centre_offset_m
        Disc centre from the link origin along the spin axis, m.
    camber_limit_rad
        Largest tilt of the wheel's plane from the vertical at rest, in optimisations, rad.
    """

    name: str
    link: str
    joint: str
    radius_m: float
    tyre_radius_m: float
    width_m: float
    axis: tuple[float, float, float]
    centre_offset_m: float = 0.0
    camber_limit_rad: float = math.radians(DEFAULT_CAMBER_LIMIT_DEG)

    @functools.cached_property
    def shape(self) -> "Wheel":
        """The wheel without its camber limit: what the model's expressions depend on (the
        limit enters the optimisations as a number). Made once per wheel: every cache key of
        the card's models holds it."""
        return dataclasses.replace(self, camber_limit_rad=0.0)


@dataclasses.dataclass(frozen=True)
class CollisionCylinder:
    """A ``<cylinder>`` collision shape of a link: radius and length (m), centre (3,) and
    axis (3,) in the link frame."""

    radius_m: float
    length_m: float
    centre: np.ndarray
    axis: np.ndarray


def _rpy(roll: float, pitch: float, yaw: float) -> np.ndarray:
    cr, sr, cp, sp, cy, sy = (math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch), math.cos(yaw),
                              math.sin(yaw))
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def collision_cylinder(urdf: Urdf, link: str) -> CollisionCylinder | None:
    """The link's collision cylinder, or ``None`` if it has none.

    Raises
    ------
    RobotCardError
        For two cylinders on the link, or a cylinder whose numbers are not finite and positive.
    """
    element = next((e for e in ET.fromstring(urdf.text).findall("link") if e.get("name") == link), None)
    found = []
    for collision in element.findall("collision") if element is not None else ():
        shape = collision.find("geometry/cylinder")
        if shape is None:
            continue
        what = f"URDF link {link!r} collision cylinder"
        radius = parse_floats(shape.get("radius"), 1, f"{what} radius", (0.0,))[0]
        length = parse_floats(shape.get("length"), 1, f"{what} length", (0.0,))[0]
        if radius <= 0.0 or length <= 0.0:
            raise RobotCardError(f"{what} has radius {radius:g} m and length {length:g} m; both must be positive")
        origin = collision.find("origin")
        xyz = parse_floats(origin.get("xyz") if origin is not None else None, 3, f"{what} origin xyz", (0.0,) * 3)
        rpy = parse_floats(origin.get("rpy") if origin is not None else None, 3, f"{what} origin rpy", (0.0,) * 3)
        found.append(CollisionCylinder(radius, length, np.array(xyz), _rpy(*rpy)[:, 2]))
    if len(found) > 1:
        raise RobotCardError(f"URDF link {link!r} has {len(found)} collision cylinders; a wheel's link has at most "
                             "one (its tyre)")
    return found[0] if found else None


def spin_joint_above(urdf: Urdf, link: str) -> tuple[str | None, np.ndarray]:
    """The first movable joint above ``link`` (``None`` for the root) and the rotation (3, 3)
    of the link's frame in that joint's child frame (the fixed joints between them)."""
    turn = np.eye(3)
    joint = urdf.parent_joint.get(link)
    while joint is not None and urdf.joints[joint].kind == "fixed":
        turn = _rpy(*urdf.joints[joint].rpy) @ turn
        joint = urdf.parent_joint.get(urdf.joints[joint].parent)
    return joint, turn


def _provenance(patterns: tuple[tuple[str, str, str], ...], address: str, origin: str) -> tuple[str, str]:
    for pattern, provenance, source in patterns:
        if fnmatch.fnmatchcase(address, pattern):
            return provenance, source
    raise RobotCardError(f"card {origin!r}: URDF number {address!r} has no provenance; add a [provenance] pattern "
                         "that matches it")


def _merged(reader: CardReader, dotted: str, kind: str, urdf_value: float | None, address: str,
            patterns: tuple[tuple[str, str, str], ...], tolerance: float, provenance_at: str | None = None
            ) -> float | None:
    """The card's number at ``dotted`` or the URDF's at ``address``; where both exist they
    must agree to ``tolerance`` (m). A number read from the URDF is recorded with the
    provenance of its address."""
    card_value = reader.quantity(dotted, kind) if reader.has(dotted) else None
    if urdf_value is None:
        return card_value
    provenance, source = _provenance(patterns, provenance_at or address, reader.origin)
    if card_value is None:
        reader.quantities[dotted] = Quantity(urdf_value, provenance, f"URDF {address}: {source}")
        return urdf_value
    if abs(card_value - urdf_value) > tolerance:
        raise RobotCardError(f"card {reader.origin!r}: {dotted} is {card_value:g}, the URDF's collision cylinder "
                             f"({address}) says {urdf_value:g}; state it once, or make them agree")
    return card_value


def spin_moment(urdf: Urdf, link: str, axis: np.ndarray) -> float:
    """The inertia of wheel link ``link`` about the spin ``axis`` (unit, link frame) through its COM, kg m^2."""
    body = urdf.links[link]
    turn = _rpy(*body.com_rpy)
    tensor = turn @ inertia_tensor(body.inertia) @ turn.T
    return float(axis @ tensor @ axis)


def _check_spin_inertia(urdf: Urdf, link: str, name: str, axis: np.ndarray, radius_m: float) -> None:
    """The wheel link's inertia about the spin axis through its COM is at most ``m r^2``."""
    check_spin_inertia(f"URDF link {link!r} inertia about the spin axis of wheel {name!r}", spin_moment(urdf, link, axis),
                       urdf.links[link].mass, radius_m, RobotCardError)


def read_wheel(reader: CardReader, urdf: Urdf, joints: dict[str, "JointSpec"], name: str,
               patterns: tuple[tuple[str, str, str], ...]) -> tuple[Wheel, list[str]]:
    """A wheel of the card, and the warnings about it (see the module docstring)."""
    key = f"wheels.{name}"
    link = reader.text(f"{key}.link")
    if link not in urdf.links:
        raise RobotCardError(f"card {reader.origin!r}: {key}.link is {link!r}; the URDF has no such link")
    joint, turn = spin_joint_above(urdf, link)
    if joint is None or joints.get(joint) is None or joints[joint].role != "spin":
        role = joints[joint].role if joint in joints else "none (root link)"
        raise RobotCardError(f"card {reader.origin!r}: {key}.link {link!r} hangs from joint {joint!r} of role "
                             f"{role!r}; a wheel's link must hang from a joint of role 'spin' (directly or "
                             "through fixed joints)")
    if urdf.joints[joint].kind not in ("continuous", "revolute"):
        raise RobotCardError(f"card {reader.origin!r}: wheel joint {joint!r} is {urdf.joints[joint].kind}; "
                             "a wheel spins on a continuous or revolute joint")
    axis = turn.T @ np.array(urdf.joints[joint].axis)
    cylinder = collision_cylinder(urdf, link)
    along = None
    if cylinder is not None:
        along = float(cylinder.centre @ axis)
        tilt = float(np.linalg.norm(np.cross(cylinder.axis, axis)))
        off_axis = float(np.linalg.norm(cylinder.centre - along * axis))
        if tilt > ALIGNMENT_TOLERANCE or off_axis > ALIGNMENT_TOLERANCE:
            degrees = math.degrees(math.asin(min(tilt, 1.0)))
            raise RobotCardError(f"URDF link {link!r}: its collision cylinder is tilted {degrees:.3g} "
                                 f"deg from the spin axis of joint {joint!r} and its centre lies {off_axis:.3g} m off "
                                 "that axis; a wheel's cylinder lies along its spin axis, centred on it")
    address = f"link.{link}.collision"
    radius = _merged(reader, f"{key}.radius_m", "positive", None if cylinder is None else cylinder.radius_m,
                     f"{address}.radius", patterns, AGREEMENT_TOLERANCE)
    if radius is None:
        raise RobotCardError(f"card {reader.origin!r}: {key}.radius_m is missing; every wheel needs a radius (or a "
                             f"collision cylinder on link {link!r} in the URDF)")
    width = _merged(reader, f"{key}.width_m", "positive", None if cylinder is None else cylinder.length_m,
                    f"{address}.length", patterns, AGREEMENT_TOLERANCE)
    if width is None:
        raise RobotCardError(f"card {reader.origin!r}: {key}.width_m is missing; every wheel needs a width (or a "
                             f"collision cylinder on link {link!r} in the URDF)")
    radius = check_length(f"card {reader.origin!r}: {key}.radius_m", radius, RobotCardError)
    width = check_length(f"card {reader.origin!r}: {key}.width_m", width, RobotCardError)
    for k in ("x", "y", "z") if cylinder is not None else ():
        _provenance(patterns, f"{address}.origin.{k}", reader.origin)
    offset = _merged(reader, f"{key}.centre_offset_m", "number", along, f"{address}.origin", patterns,
                     AGREEMENT_TOLERANCE, f"{address}.origin.x")
    tyre = reader.quantity(f"{key}.tyre_radius_m", "nonnegative") if reader.has(f"{key}.tyre_radius_m") else 0.0
    if tyre >= radius or tyre > width / 2:
        raise RobotCardError(f"card {reader.origin!r}: {key}.tyre_radius_m is {tyre:g}; it must be below the radius "
                             f"{radius:g} m and at most half the width ({width / 2:g} m: a torus)")
    limit = math.radians(DEFAULT_CAMBER_LIMIT_DEG)
    if reader.has(f"{key}.camber_limit_deg"):
        degrees = reader.quantity(f"{key}.camber_limit_deg", "positive")
        if not degrees < 90.0:
            raise RobotCardError(f"card {reader.origin!r}: {key}.camber_limit_deg is {degrees:g}; it must lie in "
                                 "(0, 90) degrees from the vertical")
        limit = math.radians(degrees)
    _check_spin_inertia(urdf, link, name, axis, radius)
    warnings = []
    com_along = float(np.array(urdf.links[link].com) @ axis)
    if offset is None and abs(com_along) > COM_OFFSET_FRACTION * radius:
        warnings.append(f"wheel {name!r}: the centre of mass of link {link!r} lies {com_along:+.4g} m from its origin "
                        f"along the spin axis (more than a tenth of the radius {radius:g} m), and neither a collision "
                        f"cylinder nor {key}.centre_offset_m places the disc; it is taken centred on the link origin")
    return Wheel(name, link, joint, radius, tyre, width, tuple(float(a) for a in axis), offset or 0.0, limit), warnings
