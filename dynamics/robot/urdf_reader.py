"""Reading a URDF into plain, immutable data: links, joints and every number by address.

Pinocchio parses the file first (:func:`pinocchio.buildModelFromXML`): a file it refuses
is refused here too, and the joints it finds must be the ones read here, so the
symbolic model and the Pinocchio reference describe one robot. The numbers are then
read from the XML itself, element by element, because the symbolic model keeps some of
them as design parameters and needs each one where the file states it (Pinocchio merges
links joined by fixed joints and keeps only the merged inertias).

Every number has an *address*, the name a robot card uses for it::

    link.<name>.mass                     kg
    link.<name>.com.x|y|z                m, inertial origin in the link frame
    link.<name>.com_rpy.roll|pitch|yaw   rad, orientation of the inertia axes
    link.<name>.inertia.ixx|ixy|ixz|iyy|iyz|izz   kg m^2, about the COM
    joint.<name>.origin.x|y|z            m, joint frame in the parent link frame
    joint.<name>.rpy.roll|pitch|yaw      rad
    joint.<name>.axis.x|y|z              unit axis in the joint frame

Every link must describe a rigid body, with the checks and ranges of
:mod:`dynamics.plausibility` that a platform file meets too: no mass (a frame, which then
has no inertia) or 1 g to 10 t; its COM, and every joint origin, within 10 m of the frame
it is given in; an inertia tensor whose principal moments are positive and obey the
triangle inequality, with radii of gyration from 0.1 mm to 10 m. The links together weigh
1 g to 10 t. An error names the link or joint.

``<limit>`` elements are read but not used: a robot card states the joint limits used
for optimisation, with their provenance. ``<collision>`` elements give each link's
collision shapes (:mod:`dynamics.robot.collision_shapes`); Pinocchio's model is built
without them (and without ``<visual>``), as it uses neither. Supported joint types: revolute, continuous,
prismatic and fixed; a tree has one root link and every other link exactly one parent.
"""

from __future__ import annotations

import dataclasses
import math
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Iterator

import numpy as np

from ..errors import RobotCardError
from ..plausibility import check_inertia_tensor, check_mass, check_offset
from .collision_shapes import CollisionShape, read_collisions, without_geometry

MOVABLE = ("revolute", "continuous", "prismatic")
SUPPORTED = (*MOVABLE, "fixed")
XYZ = ("x", "y", "z")
RPY = ("roll", "pitch", "yaw")
INERTIA = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
#: URDF files larger than this are refused, bytes.
MAX_URDF_BYTES = 5_000_000


@dataclasses.dataclass(frozen=True)
class UrdfLink:
    """A link's inertial data as the URDF states it (zero mass when it has none) and its
    collision shapes."""

    name: str
    mass: float
    com: tuple[float, float, float]
    com_rpy: tuple[float, float, float]
    inertia: tuple[float, float, float, float, float, float]
    collisions: tuple[CollisionShape, ...] = ()


@dataclasses.dataclass(frozen=True)
class UrdfJoint:
    """A joint as the URDF states it.

    Attributes
    ----------
    kind
        ``revolute``, ``continuous``, ``prismatic`` or ``fixed``.
    origin, rpy
        Child frame in the parent link frame: translation (m) and roll-pitch-yaw (rad).
    axis
        Unit joint axis in the joint (child) frame.
    mimic
        ``(leader, multiplier, offset)`` of a ``<mimic>`` element, else ``None``.
    """

    name: str
    kind: str
    parent: str
    child: str
    origin: tuple[float, float, float]
    rpy: tuple[float, float, float]
    axis: tuple[float, float, float]
    mimic: tuple[str, float, float] | None


@dataclasses.dataclass(frozen=True)
class Urdf:
    """A URDF tree.

    Attributes
    ----------
    name
        Robot name.
    text
        The URDF text.
    links, joints
        By name, in file order.
    root
        The link without a parent.
    order
        Links from the root outwards (every parent before its children).
    parent_joint
        The joint above each non-root link.
    notes
        What reading the collision shapes replaced or left out (meshes), one line each.
    """

    name: str
    text: str
    links: dict[str, UrdfLink]
    joints: dict[str, UrdfJoint]
    root: str
    order: tuple[str, ...]
    parent_joint: dict[str, str]
    notes: tuple[str, ...] = ()

    @property
    def shapes(self) -> tuple[CollisionShape, ...]:
        """Every link's collision shapes, links in file order."""
        return tuple(shape for link in self.links.values() for shape in link.collisions)

    def numbers(self) -> Iterator[tuple[str, float]]:
        """Every number of the description with its address."""
        for link in self.links.values():
            yield f"link.{link.name}.mass", link.mass
            yield from _named(f"link.{link.name}.com", XYZ, link.com)
            yield from _named(f"link.{link.name}.com_rpy", RPY, link.com_rpy)
            yield from _named(f"link.{link.name}.inertia", INERTIA, link.inertia)
        for joint in self.joints.values():
            yield from _named(f"joint.{joint.name}.origin", XYZ, joint.origin)
            yield from _named(f"joint.{joint.name}.rpy", RPY, joint.rpy)
            if joint.kind != "fixed":
                yield from _named(f"joint.{joint.name}.axis", XYZ, joint.axis)

    def number(self, address: str) -> float:
        """The number at ``address``; :class:`RobotCardError` if there is none."""
        for name, value in self.numbers():
            if name == address:
                return value
        raise RobotCardError(f"the URDF has no number at {address!r}; addresses look like link.<name>.mass, "
                             "link.<name>.com.x, joint.<name>.origin.x")

    def children(self, link: str) -> list[str]:
        """Joints whose parent is ``link``, in file order."""
        return [j.name for j in self.joints.values() if j.parent == link]


def _named(prefix: str, keys: tuple[str, ...], values: tuple[float, ...]) -> Iterator[tuple[str, float]]:
    for key, value in zip(keys, values):
        yield f"{prefix}.{key}", value


def read_urdf(text: str, origin: str = "<string>") -> Urdf:
    """Parse and check a URDF document (see the module docstring).

    Raises
    ------
    RobotCardError
        One line: the file does not parse (for Pinocchio or as XML), names a link or a
        joint twice, uses an unsupported joint type, is not a tree (a link with two parents: a kinematic loop), a number
        is missing or not finite, or describes no physical robot (a mass, an offset or an
        inertia, named by its link or joint, that :mod:`dynamics.plausibility` refuses).
    """
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise RobotCardError(f"URDF {origin!r} is not valid XML: {exc}") from None
    if root.tag != "robot":
        raise RobotCardError(f"URDF {origin!r} has root element <{root.tag}>; a URDF's root is <robot>")
    folder = Path(origin).parent if origin != "<string>" and Path(origin).is_file() else None
    links, notes = {}, []
    for element in root.findall("link"):
        link = _link(element, origin)
        # Refused here, before Pinocchio's parser sees the file: urdfdom writes its own lines
        # about a repeated link on stderr.
        if link.name in links:
            raise RobotCardError(f"URDF {origin!r} names link {link.name!r} twice; each link must be named once")
        shapes, link_notes = read_collisions(element, link.name, folder)
        links[link.name] = dataclasses.replace(link, collisions=tuple(shapes))
        notes += link_notes
    check_mass(f"URDF {origin!r}: the links' total mass", sum(link.mass for link in links.values()),
               error=RobotCardError)
    joints: dict[str, UrdfJoint] = {}
    for element in root.findall("joint"):
        joint = _joint(element, origin, links)
        if joint.name in joints:
            raise RobotCardError(f"URDF {origin!r} names joint {joint.name!r} twice")
        joints[joint.name] = joint
    parent_joint = _parents(joints, origin)
    roots = [name for name in links if name not in parent_joint]
    if len(roots) != 1:
        raise RobotCardError(f"URDF {origin!r} has {len(roots)} root links ({', '.join(roots) or 'none'}); "
                             "a robot tree has exactly one")
    order = _order(roots[0], links, joints, origin)
    movable = [name for name, j in joints.items() if j.kind != "fixed"]
    parsed = _pinocchio_joints(text, origin)
    if sorted(parsed) != sorted(movable):
        raise RobotCardError(f"URDF {origin!r}: Pinocchio reads the movable joints {sorted(parsed)}, this reader "
                             f"{sorted(movable)}; the file is ambiguous")
    return Urdf(root.get("name", ""), text, links, joints, roots[0], order, parent_joint, tuple(notes))


def _pinocchio_joints(text: str, origin: str) -> list[str]:
    """Pinocchio's parse of the file (free-flyer base): the names of its joints."""
    import pinocchio as pin

    try:
        model = pin.buildModelFromXML(without_geometry(text), pin.JointModelFreeFlyer())
    except (RuntimeError, ValueError) as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise RobotCardError(f"URDF {origin!r} does not parse: {first}") from None
    return [model.names[i] for i in range(2, model.njoints)]


def parse_floats(text: str | None, n: int, what: str, default: tuple[float, ...]) -> tuple[float, ...]:
    """The ``n`` finite numbers of a URDF attribute (``"0 0.1 0"``), in the attribute's units.

    Parameters
    ----------
    text
        The attribute's text; ``None`` when it is absent (then ``default``, ``n`` numbers).
    what
        The attribute's name in the error message (``"URDF link 'x' inertial mass"``).

    Raises
    ------
    RobotCardError
        When the text is not ``n`` finite numbers.
    """
    if text is None:
        return default
    parts = text.split()
    try:
        values = tuple(float(v) for v in parts)
    except ValueError:
        raise RobotCardError(f"{what} is {text!r}; it must be {n} numbers") from None
    if len(values) != n or not all(math.isfinite(v) for v in values):
        raise RobotCardError(f"{what} is {text!r}; it must be {n} finite numbers")
    return values


def _origin(element: ET.Element | None, what: str) -> tuple[tuple[float, ...], tuple[float, ...]]:
    if element is None:
        return (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
    return (parse_floats(element.get("xyz"), 3, f"{what} origin xyz", (0.0, 0.0, 0.0)),
            parse_floats(element.get("rpy"), 3, f"{what} origin rpy", (0.0, 0.0, 0.0)))


def _link(element: ET.Element, origin: str) -> UrdfLink:
    name = element.get("name")
    if not name:
        raise RobotCardError(f"URDF {origin!r} has a <link> without a name")
    inertial = element.find("inertial")
    if inertial is None:
        return UrdfLink(name, 0.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0,) * 6)
    what = f"URDF link {name!r} inertial"
    com, com_rpy = _origin(inertial.find("origin"), what)
    mass_el, inertia_el = inertial.find("mass"), inertial.find("inertia")
    mass = parse_floats(mass_el.get("value") if mass_el is not None else "0", 1, f"{what} mass", (0.0,))[0]
    check_mass(f"{what} mass", mass, massless=True, error=RobotCardError)
    for axis, value in zip(XYZ, com):
        check_offset(f"{what} origin {axis} (the COM)", value, RobotCardError)
    inertia = tuple(parse_floats(inertia_el.get(k, "0") if inertia_el is not None else "0", 1, f"{what} {k}", (0.0,))[0]
                    for k in INERTIA)
    check_inertia_tensor(f"URDF link {name!r} inertia", inertia_tensor(inertia), mass, RobotCardError)
    return UrdfLink(name, mass, com, com_rpy, inertia)


def inertia_tensor(inertia: tuple[float, ...]) -> np.ndarray:
    """The symmetric (3, 3) tensor of ``(ixx, ixy, ixz, iyy, iyz, izz)``, kg m^2."""
    ixx, ixy, ixz, iyy, iyz, izz = inertia
    return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])


def _joint(element: ET.Element, origin: str, links: dict[str, UrdfLink]) -> UrdfJoint:
    name, kind = element.get("name"), element.get("type")
    if not name:
        raise RobotCardError(f"URDF {origin!r} has a <joint> without a name")
    if kind not in SUPPORTED:
        raise RobotCardError(f"URDF joint {name!r} has type {kind!r}; supported: {', '.join(SUPPORTED)} "
                             "(the floating base is added by the toolkit)")
    ends = {}
    for end in ("parent", "child"):
        node = element.find(end)
        link = node.get("link") if node is not None else None
        if link not in links:
            raise RobotCardError(f"URDF joint {name!r} has {end} link {link!r}, which is not a link of the file")
        ends[end] = link
    xyz, rpy = _origin(element.find("origin"), f"URDF joint {name!r}")
    for axis_name, value in zip(XYZ, xyz):
        check_offset(f"URDF joint {name!r} origin {axis_name}", value, RobotCardError)
    axis_el = element.find("axis")
    axis = parse_floats(axis_el.get("xyz") if axis_el is not None else None, 3, f"URDF joint {name!r} axis",
                        (1.0, 0.0, 0.0))
    norm = float(np.linalg.norm(axis))
    if kind != "fixed" and norm < 1e-12:
        raise RobotCardError(f"URDF joint {name!r} has a zero axis; a movable joint needs a direction")
    mimic_el = element.find("mimic")
    mimic = None
    if mimic_el is not None:
        mimic = (mimic_el.get("joint", ""),
                 parse_floats(mimic_el.get("multiplier"), 1, f"URDF joint {name!r} mimic multiplier", (1.0,))[0],
                 parse_floats(mimic_el.get("offset"), 1, f"URDF joint {name!r} mimic offset", (0.0,))[0])
    unit = tuple(float(a / norm) for a in axis) if kind != "fixed" else axis
    return UrdfJoint(name, kind, ends["parent"], ends["child"], xyz, rpy, unit, mimic)


def _parents(joints: dict[str, UrdfJoint], origin: str) -> dict[str, str]:
    parent_joint: dict[str, str] = {}
    for joint in joints.values():
        if joint.child in parent_joint:
            raise RobotCardError(
                f"URDF {origin!r}: link {joint.child!r} is the child of joints {parent_joint[joint.child]!r} and "
                f"{joint.name!r}, a kinematic loop a tree cannot express; cut the loop at one joint and couple "
                "the joints in the card")
        parent_joint[joint.child] = joint.name
    return parent_joint


def _order(root: str, links: dict[str, UrdfLink], joints: dict[str, UrdfJoint], origin: str) -> tuple[str, ...]:
    order, queue = [], [root]
    while queue:
        link = queue.pop(0)
        order.append(link)
        queue += [j.child for j in joints.values() if j.parent == link]
    if len(order) != len(links):
        cut_off = sorted(set(links) - set(order))
        raise RobotCardError(f"URDF {origin!r}: links {', '.join(cut_off)} are not reachable from the root "
                             f"{root!r}; they form a kinematic loop a tree cannot express")
    return tuple(order)


def urdf_with_numbers(urdf: Urdf, changes: dict[str, float]) -> str:
    """The URDF text with the numbers at the given addresses replaced (others unchanged).

    Raises
    ------
    RobotCardError
        For an address that names no number of the file.
    """
    root = ET.fromstring(urdf.text)
    links = {e.get("name"): e for e in root.findall("link")}
    joints = {e.get("name"): e for e in root.findall("joint")}
    for address, value in changes.items():
        kind, name, *rest = address.split(".")
        element = (links if kind == "link" else joints if kind == "joint" else {}).get(name)
        if element is None or not rest:
            raise RobotCardError(f"address {address!r} names no link or joint of the URDF")
        _set_number(element, rest, float(value), address)
    return '<?xml version="1.0"?>\n' + ET.tostring(root, encoding="unicode")


def _child(element: ET.Element, tag: str) -> ET.Element:
    child = element.find(tag)
    return child if child is not None else ET.SubElement(element, tag)


def _set_number(element: ET.Element, path: list[str], value: float, address: str) -> None:
    field, key = path[0], path[1] if len(path) > 1 else ""
    if element.tag == "link":
        inertial = _child(element, "inertial")
        if field == "mass":
            _child(inertial, "mass").set("value", repr(value))
            return
        if field in ("com", "com_rpy") and key in (XYZ if field == "com" else RPY):
            _set_component(_child(inertial, "origin"), "xyz" if field == "com" else "rpy",
                           (XYZ if field == "com" else RPY).index(key), value)
            return
        if field == "inertia" and key in INERTIA:
            _child(inertial, "inertia").set(key, repr(value))
            return
    elif field in ("origin", "rpy") and key in (XYZ if field == "origin" else RPY):
        _set_component(_child(element, "origin"), "xyz" if field == "origin" else "rpy",
                       (XYZ if field == "origin" else RPY).index(key), value)
        return
    elif field == "axis" and key in XYZ:
        _set_component(_child(element, "axis"), "xyz", XYZ.index(key), value)
        return
    raise RobotCardError(f"address {address!r} names no number of the URDF")


def _set_component(element: ET.Element, attribute: str, index: int, value: float) -> None:
    default = "1 0 0" if element.tag == "axis" else "0 0 0"
    parts = (element.get(attribute) or default).split()
    parts[index] = repr(value)
    element.set(attribute, " ".join(parts))
