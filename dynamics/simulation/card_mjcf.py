"""MJCF of a robot card: its URDF tree as MuJoCo simulates it, on a 3-D terrain.

The robot is the card's URDF with the design parameters written in (every number
by its address, :func:`dynamics.robot.tree.numbers`, as the symbolic model and the
Pinocchio reference take them): a floating base (a free joint on the root link, which keeps its inertial), every
link a nested body at its joint's origin, with the URDF's inertial (mass, centre of
mass, full inertia tensor about it). Joints by their role in the card:

- ``locked``: welded at the configuration under ``"rigid"`` (no joint at all: the impact
  model's lock, with no stiffness or solver tolerance in between); under ``"servo"`` a
  hinge (a slide for a prismatic joint) held by a position servo of finite stiffness,
  back-EMF damping and torque limit, its rotor reflected through the gearbox as armature
  and the gearbox's dry friction (:func:`dynamics.simulation.parameters.servo_of`);
  under ``"free"`` unactuated;
- ``passive``: a free hinge (a differential, a rocker-bogie pivot);
- ``coupled``: a hinge tied to its leader by a MuJoCo joint equality ``q = ratio
  q_leader`` with the card's ratio, as stiff as the solver allows (welded with its leader
  when that one is welded);
- ``spin``: a free hinge, the wheel's axle (the coasting robot's drive is disengaged).

Joint limits: a joint with limits in the card (given joints) keeps them, one settled by
the resting pose its URDF ``<limit>`` where there is one; welded joints need none.

Collision shapes. A wheel is a cylinder of the card's radius and width along its spin
axis, centred on its disc centre. MuJoCo has no rounded cylinder, so a tyre radius
(``tyre_radius_m``, the edges rounded) is simulated with sharp edges: exact for a
sharp-edged tyre (every shipped robot) and wherever the tread, not an edge, touches
(the wheel's plane containing the terrain normal); on a yawed slope a rounded edge
touches up to ``rho (1 - cos)`` of its camber nearer the centre than the sharp one. The
other links carry their URDF collision shapes (boxes, cylinders, spheres, capsules;
meshes as their bounding boxes, :mod:`dynamics.robot.collision_shapes`), and the card's
collision points are spheres of :data:`POINT_RADIUS_M`. Robot geoms collide with the
terrain only, never with each other, and carry no mass (the inertials are the URDF's);
thin bones from each link's origin to its child joints are drawn for the viewer and
collide with nothing.

Terrain (:class:`dynamics.robot.terrain.Terrain`): the ground ``z = 0`` and the slope
plane ``n . x = d``, each a MuJoCo plane, whose half-spaces together are the terrain. A
one-sided slope is the same plane met only by the parts over its side: MuJoCo's
collision bits give it to the geoms whose centre lies over that side at the contact pose
(``y > 0`` for ``left``), the wheels by their disc centre as the impact model decides
which wheels the slope covers. The contact parameters (time constant, damping ratio,
impedance, friction) are the terrain's, with priority, so every contact uses them. A scene
with a terrain ``profile`` (a slope then a plateau, :mod:`dynamics.terrain_profile`; a
slope under both sides, not yawed) has the profile's boxes above the ground in place of
the slope plane (:mod:`dynamics.simulation.terrain_scene`), its first box the slope: the
contact sensors on the "slope" read the whole terrain body.
"""

from __future__ import annotations

import dataclasses
import math
import xml.etree.ElementTree as ET
from typing import Iterator

import mujoco
import numpy as np

from ..errors import InputError
from ..robot.card import RobotCard
from ..robot.collision_shapes import rpy_rotation_np
from ..robot.terrain import Terrain
from ..robot.tree import layout, numbers
from ..robot.urdf_reader import INERTIA, RPY, XYZ, Urdf, inertia_tensor
from ..terrain_profile import TerrainProfile
from .mjcf import document, ground_plane, terrain_contact
from .parameters import SimulationParameters, servo_of
from .terrain_scene import TERRAIN_BODY, add_terrain

JOINT_MODELS = ("rigid", "servo", "free")
#: Radius of the sphere standing for each of the card's collision points, m.
POINT_RADIUS_M = 5e-4
#: Collision bits: every robot geom meets the ground (and a slope under both sides); those
#: over a one-sided slope's side meet it too.
_GROUND_BIT, _SIDE_BIT = 1, 2
#: Extent drawn of the terrain planes (collision is unbounded), m.
_TERRAIN_DRAW_M = 4.0
#: Radius of the bones drawn between a link's origin and its child joints (no collision, no mass), m.
_BONE_RADIUS_M = 0.006
#: A wheel's distance from the slope is measured up to this, m (beyond it the sensor reads it).
_DISTANCE_CUTOFF_M = 10.0


@dataclasses.dataclass(frozen=True)
class CardScene:
    """One simulated set-up of a robot card.

    Attributes
    ----------
    config
        Configuration (6 + n,) in the layout of :mod:`dynamics.robot.tree`: the welded
        joint values (rigid joints), the servo targets and the initial pose.
    terrain
        The slope.
    slope_offset_m
        Offset ``d`` of the slope plane ``n . x = d``, m.
    joints
        ``"rigid"``, ``"servo"`` or ``"free"`` (see the module docstring).
    p
        Design parameter values (card order); ``None`` for the card's own.
    slope_friction
        Friction coefficient of the slope; ``None`` for the parameters'.
    profile
        A terrain profile whose first slope is ``terrain``'s plane (a slope then a plateau),
        in place of the unbounded slope; ``None``: the plane.
    """

    config: tuple[float, ...]
    terrain: Terrain
    slope_offset_m: float
    joints: str = "rigid"
    p: tuple[float, ...] | None = None
    slope_friction: float | None = None
    profile: TerrainProfile | None = None


def _num(value: float) -> str:
    return repr(float(value))


def _vec(values: Iterator[float] | np.ndarray | tuple[float, ...]) -> str:
    return " ".join(_num(v) for v in values)


def _quat(R: np.ndarray) -> np.ndarray:
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(R, dtype=float).ravel())
    return q


def _axis_rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    K = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    return np.eye(3) + math.sin(angle) * K + (1.0 - math.cos(angle)) * (K @ K)


def _z_onto(axis: np.ndarray) -> np.ndarray:
    """Quaternion turning a geom's z axis onto ``axis`` (unit, 3)."""
    q = np.zeros(4)
    mujoco.mju_quatZ2Vec(q, np.asarray(axis, dtype=float))
    return q


def urdf_limits(urdf: Urdf) -> dict[str, tuple[float, float]]:
    """``<limit lower upper>`` of every revolute and prismatic joint of the URDF that states them."""
    out = {}
    for element in ET.fromstring(urdf.text).findall("joint"):
        limit = element.find("limit")
        if element.get("type") not in ("revolute", "prismatic") or limit is None:
            continue
        try:
            lo, hi = float(limit.get("lower", "nan")), float(limit.get("upper", "nan"))
        except ValueError:
            continue
        if math.isfinite(lo) and math.isfinite(hi) and lo < hi:
            out[element.get("name")] = (lo, hi)
    return out


def welded(card: RobotCard, joint: str, joints: str) -> bool:
    """Whether ``joint`` is welded at its configuration value under the joint model ``joints``."""
    spec = card.joints[joint]
    if spec.role == "coupled":
        spec = card.joints[spec.leader]
    return joints == "rigid" and spec.role == "locked"


def check_scene(card: RobotCard, scene: CardScene) -> None:
    """Raise :class:`InputError` for a scene that does not fit the card."""
    if scene.joints not in JOINT_MODELS:
        raise InputError(f"joints is {scene.joints!r}; allowed: {', '.join(JOINT_MODELS)}")
    if len(scene.config) != layout(card).nv:
        raise InputError(f"the configuration has {len(scene.config)} values; {card.name!r} takes {layout(card).nv}")
    if scene.p is not None and len(scene.p) != len(card.parameters):
        raise InputError(f"the design has {len(scene.p)} parameters; {card.name!r} takes {len(card.parameters)}")
    friction = scene.slope_friction
    if friction is not None and not (math.isfinite(friction) and 0.0 <= friction <= 5.0):
        raise InputError(f"slope friction is {friction!r}; it must lie in [0, 5]")
    if scene.profile is not None and not scene.terrain.symmetric:
        raise InputError(f"a terrain profile takes a slope under both sides, not yawed; got the "
                         f"{scene.terrain.describe()}")


class _Builder:
    """Walks the URDF tree from the root, writing bodies and tracking their world frames
    at the scene's configuration (which decides a one-sided slope's collision bits)."""

    def __init__(self, card: RobotCard, params: SimulationParameters, scene: CardScene) -> None:
        self.card, self.params, self.scene = card, params, scene
        p = card.parameter_vector() if scene.p is None else np.asarray(scene.p, dtype=float)
        self.values = {k: float(v) for k, v in numbers(card, p).items()}
        self.layout = layout(card)
        self.config = np.asarray(scene.config, dtype=float)
        self.wheels = {w.link: w for w in card.wheels}
        self.limits = urdf_limits(card.urdf)
        self.equalities: list[tuple[str, str, float]] = []
        self.servos: list[tuple[str, Servo, float]] = []

    def angle(self, joint: str) -> float:
        index, ratio = self.layout.joint_coordinate[joint]
        return ratio * float(self.config[6 + index])

    def bits(self, centre_y: float) -> dict[str, str]:
        terrain = self.scene.terrain
        side = terrain.side != "both" and terrain.covers(centre_y)
        return {"contype": str(_GROUND_BIT | (_SIDE_BIT if side else 0)), "conaffinity": "0"}

    def body(self, link: str, R: np.ndarray, o: np.ndarray) -> ET.Element:
        """The body of ``link`` (whose world frame is ``R``, ``o``) and its subtree."""
        body = ET.Element("body", name=link)
        v = self.values
        mass = v[f"link.{link}.mass"]
        if mass > 0.0:
            I = inertia_tensor(tuple(v[f"link.{link}.inertia.{k}"] for k in INERTIA))
            axes = rpy_rotation_np(*(v[f"link.{link}.com_rpy.{k}"] for k in RPY))
            # MuJoCo's full inertia is in the body's axes: the URDF's inertial axes turned into them.
            I = axes @ I @ axes.T
            ET.SubElement(body, "inertial", pos=_vec(v[f"link.{link}.com.{k}"] for k in XYZ), mass=_num(mass),
                          fullinertia=_vec((I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2])))
        self.geoms(body, link, R, o)
        for name in self.card.urdf.children(link):
            body.append(self.child(name, R, o))
        return body

    def child(self, name: str, R_parent: np.ndarray, o_parent: np.ndarray) -> ET.Element:
        joint = self.card.urdf.joints[name]
        v = self.values
        pos = np.array([v[f"joint.{name}.origin.{k}"] for k in XYZ])
        R_rpy = rpy_rotation_np(*(v[f"joint.{name}.rpy.{k}"] for k in RPY))
        axis = np.array(joint.axis)
        R, o = R_parent @ R_rpy, o_parent + R_parent @ pos
        moving = joint.kind != "fixed" and not welded(self.card, name, self.scene.joints)
        motion = np.eye(3)
        if joint.kind != "fixed":
            value = self.angle(name)
            if joint.kind == "prismatic":
                shift = R_rpy @ axis * value
                o = o + R_parent @ shift
                if not moving:
                    pos = pos + shift
            else:
                motion = _axis_rotation(axis, value)
        R = R @ motion
        # A welded joint's motion at its configuration value is part of the body's frame.
        frame = R_rpy if moving else R_rpy @ motion
        body = self.body(joint.child, R, o)
        body.set("pos", _vec(pos))
        body.set("quat", _vec(_quat(frame)))
        if moving:
            body.insert(0, self.joint(name, axis))
        return body

    def joint(self, name: str, axis: np.ndarray) -> ET.Element:
        spec, kind = self.card.joints[name], self.card.urdf.joints[name].kind
        element = ET.Element("joint", name=name, type="slide" if kind == "prismatic" else "hinge", axis=_vec(axis))
        limits = spec.limits_rad or (self.limits.get(name) if spec.role != "spin" else None)
        if limits is not None:
            element.set("limited", "true")
            element.set("range", _vec(limits))
            element.set("solreflimit", _vec((self.params["contact.time_constant_s"], 1.0)))
        if spec.role == "coupled":
            self.equalities.append((name, spec.leader, spec.ratio))
        elif spec.role == "locked" and self.scene.joints == "servo":
            servo = servo_of(self.params, name)
            element.set("armature", _num(servo.armature))
            element.set("frictionloss", _num(servo.friction))
            element.set("solreffriction", _vec((self.params["contact.time_constant_s"], 1.0)))
            self.servos.append((name, servo, self.angle(name)))
        return element

    def geoms(self, body: ET.Element, link: str, R: np.ndarray, o: np.ndarray) -> None:
        wheel = self.wheels.get(link)
        if wheel is not None:
            axis = np.array(wheel.axis)
            centre = self.values[f"wheel.{wheel.name}.centre_offset"] * axis
            ET.SubElement(body, "geom", name=f"wheel_{wheel.name}", type="cylinder", pos=_vec(centre),
                          quat=_vec(_z_onto(axis)),
                          size=_vec((self.values[f"wheel.{wheel.name}.radius"], self.values[f"wheel.{wheel.name}.width"]
                                     / 2.0)),
                          mass="0", rgba="0.15 0.15 0.15 1", **self.bits(float((o + R @ centre)[1])))
            return
        for shape in self.card.urdf.links[link].collisions:
            size = {"box": [s / 2.0 for s in shape.size], "sphere": list(shape.size),
                    "cylinder": [shape.size[0], shape.size[1] / 2.0], "capsule": [shape.size[0], shape.size[1] / 2.0]}
            ET.SubElement(body, "geom", name=f"shape_{shape.name}", type=shape.kind, pos=_vec(shape.xyz),
                          quat=_vec(_quat(rpy_rotation_np(*shape.rpy))), size=_vec(size[shape.kind]), mass="0",
                          rgba="0.3 0.45 0.8 1", **self.bits(float((o + R @ np.array(shape.xyz))[1])))
        for k, name in enumerate(self.card.urdf.children(link)):
            # Drawn only: a bone from the link's origin to each child joint, so that the viewer shows the tree.
            end = np.array([self.values[f"joint.{name}.origin.{a}"] for a in XYZ])
            if float(np.linalg.norm(end)) > _BONE_RADIUS_M:
                ET.SubElement(body, "geom", name=f"visual_{link}_{k}", type="capsule", fromto=_vec((0.0, 0.0, 0.0, *end)),
                              size=_num(_BONE_RADIUS_M), mass="0", contype="0", conaffinity="0", group="2",
                              rgba="0.6 0.6 0.65 1")
        for k, point in enumerate(self.card.collision_points.get(link, ())):
            ET.SubElement(body, "geom", name=f"point_{link}_{k}", type="sphere", pos=_vec(point),
                          size=_num(POINT_RADIUS_M), mass="0", rgba="0.9 0.55 0.2 1",
                          **self.bits(float((o + R @ np.asarray(point))[1])))


def base_rotation(config: np.ndarray) -> np.ndarray:
    """World rotation (3, 3) of the base at a configuration: ``Rz(yaw) Ry(pitch) Rx(roll)``."""
    return rpy_rotation_np(*(float(c) for c in config[3:6]))


def card_mjcf_text(card: RobotCard, params: SimulationParameters, scene: CardScene) -> str:
    """MJCF document of the card's robot, the terrain and the servos of ``scene``.

    Raises
    ------
    InputError
        For a scene that does not fit the card (:func:`check_scene`).
    """
    check_scene(card, scene)
    root, world = document(card.name, params, autolimits="false")
    _terrain(world, params, scene)
    builder = _Builder(card, params, scene)
    config = np.asarray(scene.config, dtype=float)
    base = builder.body(card.urdf.root, base_rotation(config), config[0:3])
    ET.SubElement(base, "freejoint", name="root")
    base.insert(0, base[-1])
    base.remove(base[-1])
    world.append(base)
    if scene.profile is not None:  # after the robot: the stepper reads the robot as body 1
        mu = params["contact.friction"] if scene.slope_friction is None else scene.slope_friction
        bits = {"contype": "0", "conaffinity": str(_GROUND_BIT)}
        add_terrain(world, scene.profile, 2.0 * _TERRAIN_DRAW_M, terrain_contact(params, bits), _vec((mu, 0.0, 0.0)))
    time_constant = params["contact.time_constant_s"]
    if builder.equalities:
        equality = ET.SubElement(root, "equality")
        for follower, leader, ratio in builder.equalities:
            # q_follower = ratio q_leader, held as hard as MuJoCo's solver holds a contact.
            ET.SubElement(equality, "joint", name=f"couple_{follower}", joint1=follower, joint2=leader,
                          polycoef=_vec((0.0, ratio, 0.0, 0.0, 0.0)), solref=_vec((time_constant, 1.0)),
                          solimp=_vec((0.9999, 0.9999, 0.001, 0.5, 2.0)))
    if builder.servos:
        act = ET.SubElement(root, "actuator")
        for name, servo, _ in builder.servos:
            # force = kp (ctrl - q) - kv qdot, clamped to the stall torque.
            ET.SubElement(act, "general", name=f"servo_{name}", joint=name, gaintype="fixed",
                          gainprm=_num(servo.stiffness), biastype="affine",
                          biasprm=_vec((0.0, -servo.stiffness, -servo.damping)), forcelimited="true",
                          forcerange=_vec((-servo.torque, servo.torque)), ctrllimited="false")
    _sensors(root, card, card_geoms(ET.tostring(base, encoding="unicode")), scene.profile is not None)
    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="unicode") + "\n"


def card_geoms(body_xml: str) -> tuple[str, ...]:
    """Names of the robot's colliding geoms other than the wheels, in document order."""
    return tuple(g.get("name") for g in ET.fromstring(body_xml).iter("geom")
                 if not g.get("name").startswith(("wheel_", "visual_")))


def _terrain(world: ET.Element, params: SimulationParameters, scene: CardScene) -> None:
    """Ground and slope planes carrying the contact parameters; a one-sided slope drawn as a slab."""
    terrain = scene.terrain
    contact = terrain_contact(params, {"contype": "0"})
    mu = params["contact.friction"]
    slope_mu = mu if scene.slope_friction is None else scene.slope_friction
    size = ground_plane(world, params, {**contact, "conaffinity": str(_GROUND_BIT)}, _TERRAIN_DRAW_M)
    if scene.profile is not None:
        return  # the profile's boxes, added after the robot
    n = terrain.normal
    one_sided = terrain.side != "both"
    # The plane's point nearest the origin; its z axis is the normal.
    ET.SubElement(world, "geom", name="slope", type="plane", size=size, pos=_vec(scene.slope_offset_m * n),
                  quat=_vec(_z_onto(n)), friction=_vec((slope_mu, 0.0, 0.0)),
                  rgba="0.85 0.7 0.5 0" if one_sided else "0.85 0.7 0.5 1",
                  conaffinity=str(_SIDE_BIT if one_sided else _GROUND_BIT), **contact)
    if one_sided:
        sign = 1.0 if terrain.side == "left" else -1.0
        uphill = terrain.uphill
        across = np.cross(n, uphill)
        foot = scene.slope_offset_m * n  # a point of the slope on the ground line's side
        centre = foot + uphill * _TERRAIN_DRAW_M / 2 + np.array([0.0, sign * _TERRAIN_DRAW_M / 2, 0.0]) - 0.01 * n
        frame = np.column_stack([uphill, across, n])
        ET.SubElement(world, "geom", name="slope_drawn", type="box", pos=_vec(centre), quat=_vec(_quat(frame)),
                      size=_vec((_TERRAIN_DRAW_M / 2, _TERRAIN_DRAW_M / 2, 0.01)), contype="0", conaffinity="0",
                      rgba="0.85 0.7 0.5 1")


def _sensors(root: ET.Element, card: RobotCard, others: tuple[str, ...], profile: bool = False) -> None:
    """Net contact force of each wheel on the ground and on the slope (world frame), whether
    any other robot geom touches either surface, and each wheel's signed distance from the
    slope plane (negative: into it). With a profile the "slope" is its whole body of boxes."""
    sensors = ET.SubElement(root, "sensor")
    other = {"ground": {"geom2": "ground"}, "slope": {"body2": TERRAIN_BODY} if profile else {"geom2": "slope"}}

    for wheel in card.wheels:
        ET.SubElement(sensors, "distance", name=f"{wheel.name}_slope_distance", geom1=f"wheel_{wheel.name}",
                      geom2="slope", cutoff=_num(_DISTANCE_CUTOFF_M))
    for surface in ("ground", "slope"):
        for wheel in card.wheels:
            ET.SubElement(sensors, "contact", name=f"{wheel.name}_{surface}", geom1=f"wheel_{wheel.name}",
                          **other[surface], data="force", reduce="netforce", num="1")
        for geom in others:
            ET.SubElement(sensors, "contact", name=f"{geom}_{surface}", geom1=geom, **other[surface], data="found",
                          num="1")

