"""MJCF of a platform: the robot of the impact model, as MuJoCo simulates it.

The robot is the 3-D vehicle of the URDF export (:mod:`dynamics.urdf`): a floating base
``body`` with four limbs at ``y = +-track_width_m / 2``, each ``shoulder -> upper link ->
elbow -> lower link -> wheel``, every joint about ``0 -1 0`` (counter-clockwise in the
side view), the rear shoulder frame turned by pi about y, so that joint values equal the
planar model's angles. Masses, centres of mass and pitch inertias are the platform's,
per side; the other inertia axes take the URDF export's plausible values. Unlike a URDF
loaded into MuJoCo, the base floats (a free joint) and keeps its inertial.

What a simulator needs beyond the impact model comes from
:class:`dynamics.simulation.parameters.SimulationParameters`:

- collision shapes: wheel cylinders (the platform's radius, the estimated width), link
  capsules (the platform's ``link_radius_m``, the thickness the optimiser's clearance
  constraints keep off the terrain) and the body box (the outline's bounding box, the
  estimated width); only
  robot-terrain contacts collide, never the robot with itself;
- terrain: flat ground (``z = 0``) and a slope of ``angle_rad`` rising from
  ``slope_foot_x_m``, two planes whose half-spaces together are exactly that terrain;
  their contact parameters (time constant, damping ratio, impedance, friction) are set
  on the terrain with priority, so every contact uses them;
- joints: ``"rigid"`` builds the limbs welded at the configuration (no suspension joints
  at all: exactly the impact model's locked joints, with no stiffness or solver
  tolerance in between); ``"servo"`` gives every shoulder and elbow a hinge driven by a
  position servo of finite stiffness, back-EMF damping and torque limit, with its
  motor's rotor inertia reflected through the gearbox (armature) and the gearbox's
  friction (MuJoCo's dry joint friction, as stiff as the contacts); ``"free"``
  leaves the hinges unactuated (for model checks);
- drive: ``"coast"`` has no drive on the wheels (disengaged: free spins, no rotor);
  ``"thesis"`` adds a gearmotor per wheel, commanded by the speed controller of
  :mod:`dynamics.simulation.drive`, and the gearmotor's reflected rotor inertia to the
  wheel's spin inertia. The gearmotor's torque-speed line is the actuator itself:
  ``force = ctrl - b qdot`` (MuJoCo's affine bias), ``ctrl`` the voltage's share of the
  stall torque, limited to ``+-tau_max`` (``ctrlrange``; the supply fraction), ``b`` the
  back-EMF slope (:func:`dynamics.simulation.parameters.drive_envelope`), so any MuJoCo
  program driving the exported model stays inside the line as the toolkit's controller does.

Joint limits: every hinge carries the platform's joint limits as its ``range``, with
``limited="false"``. They are the optimisation's bounds (the thesis publishes no
mechanical stops, and Table 5.1's configurations lie on them), not hard stops: enforced,
a servo deflecting under load at a bound would meet a stop the robot may not have. The
servos' commands are not limited either (their dead zone commands between the joint and
its target, which may lie past a bound by the deflection).
"""

from __future__ import annotations

import dataclasses
import math
import xml.etree.ElementTree as ET

from ..platform import JOINTS, LIMBS, Platform
from ..urdf import LINK_AXIAL_FRACTION, SIDES, WHEEL_DIAMETRAL_FRACTION, body_inertias
from ..terrain_profile import TerrainProfile
from .parameters import SimulationParameters, drive_envelope, servo_damping_N_m_s
from .terrain_scene import TERRAIN_BODY, add_terrain

JOINT_MODELS = ("rigid", "servo", "free")
DRIVES = ("coast", "thesis")
#: The platform's joint name (:data:`dynamics.platform.JOINTS`) of each limb's hinge.
_JOINT_NAME = {("rear", "shoulder"): "RS", ("rear", "elbow"): "RE", ("front", "shoulder"): "FS",
               ("front", "elbow"): "FE"}
#: Robot geoms collide with terrain geoms only (MuJoCo's contype/conaffinity bits).
_ROBOT_BITS = {"contype": "1", "conaffinity": "0"}
_TERRAIN_BITS = {"contype": "0", "conaffinity": "1"}
#: Extent drawn of the terrain planes (collision is unbounded), m.
_TERRAIN_DRAW_M = 3.0
#: Quaternion turning a cylinder's z axis onto y: the wheel spins about the link's y axis.
_CYLINDER_ALONG_Y = (math.sqrt(0.5), -math.sqrt(0.5), 0.0, 0.0)


@dataclasses.dataclass(frozen=True)
class Scene:
    """One simulated set-up: configuration, terrain, joint and drive models.

    Attributes
    ----------
    q_rad
        Joint angles [RE, RS, FS, FE], rad: the welded configuration (rigid joints) or
        the servo targets (servo joints); shape (4,).
    angle_rad
        Slope angle, rad, in (0, pi/2).
    slope_foot_x_m
        World x of the foot of the slope, m.
    joints
        ``"rigid"``, ``"servo"`` or ``"free"`` (see the module docstring).
    drive
        ``"coast"`` or ``"thesis"``.
    slope_friction
        Friction coefficient of the slope; ``None`` for the parameters' (the ground
        always uses the parameters').
    terrain
        A terrain profile in place of the single slope plane (its pieces above the
        ground as boxes, :mod:`dynamics.simulation.terrain_scene`; the slope friction on
        all of them); ``None`` for the slope of ``angle_rad`` at ``slope_foot_x_m``.
    """

    q_rad: tuple[float, ...]
    angle_rad: float
    slope_foot_x_m: float = 0.0
    joints: str = "rigid"
    drive: str = "coast"
    slope_friction: float | None = None
    terrain: TerrainProfile | None = None


def _num(value: float) -> str:
    return repr(float(value))


def _vec(*values: float) -> str:
    return " ".join(_num(v) for v in values)


def _quat_y(angle: float) -> str:
    """Quaternion (w, x, y, z) of a rotation by ``angle`` (rad) about +y."""
    return _vec(math.cos(angle / 2.0), 0.0, math.sin(angle / 2.0), 0.0)


def mjcf_text(platform: Platform, params: SimulationParameters, scene: Scene) -> str:
    """MJCF document of the robot, the terrain and the actuators of ``scene``.

    Parameters
    ----------
    platform
        The robot.
    params
        Contact, integrator, geometry, drive and servo parameters.
    scene
        Configuration, slope and models.

    Returns
    -------
    str
        The MJCF document.
    """
    if scene.joints not in JOINT_MODELS:
        raise ValueError(f"joints must be one of {JOINT_MODELS}, got {scene.joints!r}")
    if scene.drive not in DRIVES:
        raise ValueError(f"drive must be one of {DRIVES}, got {scene.drive!r}")
    root, world = document(platform.name, params)
    _terrain(world, params, scene)
    world.append(_body(platform, params))
    body = world[-1]
    for limb in LIMBS:
        for side, sign in SIDES:
            body.append(_limb(platform, params, scene, limb, side, sign))
    _profile(world, params, scene)
    _actuators(root, params, scene)
    _sensors(root, scene)
    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="unicode") + "\n"


def document(model: str, params: SimulationParameters, **compiler: str) -> tuple[ET.Element, ET.Element]:
    """The ``<mujoco>`` root and its ``<worldbody>`` (lit) of a simulation's MJCF: the
    compiler (``compiler`` adds attributes), the integrator and solver options of
    ``params``, and the energy flag the bookkeeping reads. Shared by the planar platform and
    the robot cards (:mod:`dynamics.simulation.card_mjcf`)."""
    root = ET.Element("mujoco", model=model)
    ET.SubElement(root, "compiler", angle="radian", inertiafromgeom="false", fusestatic="false", **compiler)
    option = ET.SubElement(root, "option", timestep=_num(params["integrator.timestep_s"]), integrator="Euler",
                           cone="elliptic", solver="Newton", tolerance="1e-10", iterations="100")
    ET.SubElement(option, "flag", energy="enable")
    visual = ET.SubElement(root, "visual")
    ET.SubElement(visual, "headlight", ambient="0.35 0.35 0.35", diffuse="0.5 0.5 0.5")
    world = ET.SubElement(root, "worldbody")
    ET.SubElement(world, "light", directional="true", pos="0 -2 3", dir="0 0.6 -1", diffuse="0.6 0.6 0.6")
    return root, world


def _terrain(world: ET.Element, params: SimulationParameters, scene: Scene) -> None:
    """Ground and slope planes, carrying the contact parameters (priority over the robot's)."""
    contact = terrain_contact(params)
    mu = params["contact.friction"]
    slope_mu = mu if scene.slope_friction is None else scene.slope_friction
    size = ground_plane(world, params, contact, _TERRAIN_DRAW_M)
    if scene.terrain is not None:
        return  # the profile's boxes follow the robot (:func:`_profile`): the robot stays body 1
    # A plane's normal is its z axis: turned by -angle about y it is (-sin, 0, cos).
    ET.SubElement(world, "geom", name="slope", type="plane", size=size, pos=_vec(scene.slope_foot_x_m, 0.0, 0.0),
                  quat=_quat_y(-scene.angle_rad), friction=_vec(slope_mu, 0.0, 0.0), rgba="0.85 0.7 0.5 1", **contact)


def terrain_contact(params: SimulationParameters, bits: dict[str, str] | None = None) -> dict[str, str]:
    """Contact attributes of every terrain geom (priority over the robot's), with the
    collision ``bits`` (default: the planar scene's); shared with the robot cards."""
    return {
        "solref": _vec(params["contact.time_constant_s"], params["contact.damping_ratio"]),
        "solimp": _vec(params["contact.impedance"], params["contact.impedance"], 0.001, 0.5, 2.0),
        "condim": "3", "priority": "1", **(_TERRAIN_BITS if bits is None else bits),
    }


def ground_plane(world: ET.Element, params: SimulationParameters, contact: dict[str, str], extent_m: float) -> str:
    """Add the ground plane ``z = 0`` (friction ``contact.friction``, drawn ``extent_m`` wide) to
    ``world``; returns the planes' drawn size attribute, for the slope's."""
    size = _vec(extent_m, extent_m, 0.05)
    ET.SubElement(world, "geom", name="ground", type="plane", size=size,
                  friction=_vec(params["contact.friction"], 0.0, 0.0), rgba="0.75 0.75 0.7 1", **contact)
    return size


def _profile(world: ET.Element, params: SimulationParameters, scene: Scene) -> None:
    """The boxes of a terrain profile, after the robot (the stepper reads the robot as body 1)."""
    if scene.terrain is None:
        return
    mu = params["contact.friction"] if scene.slope_friction is None else scene.slope_friction
    add_terrain(world, scene.terrain, 2.0 * _TERRAIN_DRAW_M, terrain_contact(params), _vec(mu, 0.0, 0.0))


def _inertial(mass: float, pos: tuple[float, float, float], diag: tuple[float, float, float]) -> ET.Element:
    return ET.Element("inertial", pos=_vec(*pos), mass=_num(mass), diaginertia=_vec(*diag))


def _body(platform: Platform, params: SimulationParameters) -> ET.Element:
    """The floating base: free joint, the platform's body inertial, the collision box."""
    p = platform.parameters
    body = ET.Element("body", name="body", pos="0 0 0")
    ET.SubElement(body, "freejoint", name="root")
    body.append(_inertial(p["body.mass_kg"], (p["body.com_x_m"], 0.0, p["body.com_z_m"]), body_inertias(platform)))
    outline = platform.outline_m
    lo, hi = outline.min(axis=0), outline.max(axis=0)
    centre, half = (lo + hi) / 2.0, (hi - lo) / 2.0
    ET.SubElement(body, "geom", name="body_box", type="box", pos=_vec(centre[0], 0.0, centre[1]),
                  size=_vec(half[0], params["geometry.body_width_m"] / 2.0, half[1]), mass="0",
                  rgba="0.3 0.45 0.8 1", **_ROBOT_BITS)
    return body


def _limb(platform: Platform, params: SimulationParameters, scene: Scene, limb: str, side: str,
          sign: float) -> ET.Element:
    """One limb on one side: upper link, lower link and wheel, nested bodies."""
    p = platform.parameters
    q = dict(zip(JOINTS, scene.q_rad))
    shoulder_angle, elbow_angle = (q["RS"], q["RE"]) if limb == "rear" else (q["FS"], q["FE"])
    base_turn = math.pi if limb == "rear" else 0.0
    prefix = f"{limb}_{side}"
    rigid = scene.joints == "rigid"
    # Joints turn about -y: a joint value a is a turn by -a about +y.
    upper = ET.Element("body", name=f"{prefix}_upper_link",
                       pos=_vec(p[f"body.{limb}_shoulder_x_m"], sign * platform.track_width_m / 2.0,
                                p["body.shoulder_z_m"]),
                       quat=_quat_y(base_turn - shoulder_angle) if rigid else _quat_y(base_turn))
    lower = ET.Element("body", name=f"{prefix}_lower_link", pos=_vec(p[f"{limb}.upper.length_m"], 0.0, 0.0),
                       quat=_quat_y(-elbow_angle) if rigid else _quat_y(0.0))
    wheel = ET.Element("body", name=f"{prefix}_wheel_link", pos=_vec(p[f"{limb}.lower.length_m"], 0.0, 0.0))
    for link, seg, joint in ((upper, "upper", "shoulder"), (lower, "lower", "elbow")):
        limits = {"range": _vec(*platform.joint_limits_rad[_JOINT_NAME[limb, joint]]), "limited": "false"}
        if scene.joints == "servo":
            ET.SubElement(link, "joint", name=f"{prefix}_{joint}", type="hinge", axis="0 -1 0",
                          armature=_num(params[f"servo.{joint}_rotor_inertia_kg_m2"]),
                          frictionloss=_num(params["servo.gear_friction_fraction"] * params[f"servo.{joint}_torque_N_m"]),
                          solreffriction=_vec(params["contact.time_constant_s"], 1.0), **limits)
        elif scene.joints == "free":
            ET.SubElement(link, "joint", name=f"{prefix}_{joint}", type="hinge", axis="0 -1 0", **limits)
        iyy = p[f"{limb}.{seg}.inertia_kg_m2"]
        link.append(_inertial(p[f"{limb}.{seg}.mass_kg"], (p[f"{limb}.{seg}.com_m"], 0.0, 0.0),
                              (LINK_AXIAL_FRACTION * iyy, iyy, iyy)))
        ET.SubElement(link, "geom", name=f"{prefix}_{seg}_capsule", type="capsule",
                      fromto=_vec(0.0, 0.0, 0.0, p[f"{limb}.{seg}.length_m"], 0.0, 0.0),
                      size=_num(platform.link_radius_m), mass="0", rgba="0.9 0.55 0.2 1", **_ROBOT_BITS)
    ET.SubElement(wheel, "joint", name=f"{prefix}_wheel", type="hinge", axis="0 -1 0")
    # An engaged drive's rotor turns with the wheel, lumped into it as the platform's wheel
    # inertia is ("wheel plus rotor reflected through the gearbox"), so the simulated mass
    # matrix is the toolkit's for that platform. (MuJoCo's armature would instead drop the
    # rotor's coupling with the link's rotation, a term 1/gear ratio smaller.)
    iw = p[f"{limb}.wheel.inertia_kg_m2"] + (params["drive.rotor_inertia_kg_m2"] if scene.drive == "thesis" else 0.0)
    wheel.append(_inertial(p[f"{limb}.wheel.mass_kg"], (0.0, 0.0, 0.0),
                           (WHEEL_DIAMETRAL_FRACTION * iw, iw, WHEEL_DIAMETRAL_FRACTION * iw)))
    ET.SubElement(wheel, "geom", name=f"{prefix}_wheel", type="cylinder", quat=_vec(*_CYLINDER_ALONG_Y),
                  size=_vec(p[f"{limb}.wheel.radius_m"], params["wheel.width_m"] / 2.0), mass="0",
                  rgba="0.15 0.15 0.15 1", **_ROBOT_BITS)
    lower.append(wheel)
    upper.append(lower)
    return upper


def _actuators(root: ET.Element, params: SimulationParameters, scene: Scene) -> None:
    """Servos on the suspension joints (servo joints), torque motors on the wheels (thesis drive)."""
    if scene.joints != "servo" and scene.drive != "thesis":
        return
    act = ET.SubElement(root, "actuator")
    if scene.joints == "servo":
        for limb in LIMBS:
            for side, _ in SIDES:
                for joint in ("shoulder", "elbow"):
                    kp = params[f"servo.{joint}_stiffness_N_m_rad"]
                    kv = servo_damping_N_m_s(params, joint)
                    limit = params[f"servo.{joint}_torque_N_m"]
                    # force = kp (ctrl - q) - kv qdot, clamped to the stall torque.
                    ET.SubElement(act, "general", name=f"{limb}_{side}_{joint}_servo", joint=f"{limb}_{side}_{joint}",
                                  gaintype="fixed", gainprm=_num(kp), biastype="affine", biasprm=_vec(0.0, -kp, -kv),
                                  forcelimited="true", forcerange=_vec(-limit, limit), ctrllimited="false")
    if scene.drive == "thesis":
        tau_max, back_emf = drive_envelope(params)
        for limb in LIMBS:
            for side, _ in SIDES:
                # force = ctrl - b qdot, ctrl in [-tau_max, tau_max]: the torque-speed line.
                ET.SubElement(act, "general", name=f"{limb}_{side}_drive", joint=f"{limb}_{side}_wheel",
                              gaintype="fixed", gainprm="1", biastype="affine", biasprm=_vec(0.0, 0.0, -back_emf),
                              ctrllimited="true", ctrlrange=_vec(-tau_max, tau_max))


def other_geoms() -> tuple[str, ...]:
    """Robot collision geoms other than the wheels: the body box and the link capsules."""
    return ("body_box", *(f"{limb}_{side}_{seg}_capsule" for limb in LIMBS for side, _ in SIDES
                          for seg in ("upper", "lower")))


def _sensors(root: ET.Element, scene: Scene) -> None:
    """Net contact force of each wheel on the ground and on the slope (world frame), and
    whether any other robot geom touches either surface. With a terrain profile the
    "slope" is the whole terrain above the ground (the body of its boxes)."""
    sensors = ET.SubElement(root, "sensor")
    for surface in ("ground", "slope"):
        other = {"body2": TERRAIN_BODY} if surface == "slope" and scene.terrain is not None else {"geom2": surface}
        for limb in LIMBS:
            for side, _ in SIDES:
                ET.SubElement(sensors, "contact", name=f"{limb}_{side}_{surface}", geom1=f"{limb}_{side}_wheel",
                              **other, data="force", reduce="netforce", num="1")
        for geom in other_geoms():
            ET.SubElement(sensors, "contact", name=f"{geom}_{surface}", geom1=geom, **other, data="found",
                          num="1")
