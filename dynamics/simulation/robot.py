"""The compiled MuJoCo robot of a scene, and the map between planar and MuJoCo coordinates.

Planar coordinates are those of :mod:`dynamics.model`,
``g = [x, z, pitch, RE, RS, FS, FE, spin_rear, spin_front]``. A pose ``g`` maps to the
MuJoCo configuration: the free joint at ``(x, 0, z)`` turned by ``pitch`` about -y, left
and right joints both at the planar angle (rigid joints are not coordinates at all: the
limbs are welded at the scene's configuration). Left/right-symmetric planar motion is
the map ``S`` (nv x 9) from planar velocities to MuJoCo velocities: MuJoCo's free joint
takes the linear velocity of the body origin in the world frame, ``(xdot, 0, zdot)``,
and the angular velocity in the body frame, ``(0, -pitchdot, 0)``; left and right joints
both take the planar rate.
"""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np

from ..platform import LIMBS, Platform
from ..urdf import SIDES
from .mjcf import Scene, mjcf_text, other_geoms
from .parameters import SimulationParameters

N_PLANAR = 9
#: Planar coordinate of each limb joint, by limb and joint kind.
PLANAR_INDEX: dict[str, dict[str, int]] = {
    "rear": {"shoulder": 4, "elbow": 3, "wheel": 7},
    "front": {"shoulder": 5, "elbow": 6, "wheel": 8},
}
WHEELS: tuple[str, ...] = tuple(f"{limb}_{side}" for limb in LIMBS for side, _ in SIDES)
SURFACES = ("ground", "slope")


@dataclasses.dataclass(frozen=True)
class JointSlot:
    """A MuJoCo hinge of a limb and the planar coordinate it follows.

    Attributes
    ----------
    name
        Joint name, e.g. ``"rear_left_elbow"``.
    qpos, dof
        Its address in ``qpos`` and in ``qvel``.
    coord
        Index of the planar coordinate in g.
    """

    name: str
    qpos: int
    dof: int
    coord: int


@dataclasses.dataclass(frozen=True, eq=False)
class StepIndices:
    """What the stepper (:mod:`dynamics.simulation.stepper`) and the energy bookkeeping read
    of a compiled robot, the planar platform's (:class:`SimRobot`) or a card's
    (:class:`dynamics.simulation.card_robot.CardSimRobot`); each lists it first among its
    bases, so that these fields follow its own.

    Attributes
    ----------
    touch_index
        Addresses in ``sensordata`` of the contact flags of the robot geoms other than
        wheels on each surface, shape (k, 2).
    terrain_geoms
        Geom ids of the ground and the slope.
    friction_dofs
        Velocity addresses of the joints with dry friction, in MuJoCo's order of their
        friction rows (joint order).
    drive_actuators, servo_actuators
        Actuator ids of the wheel drives and of the servos.
    servo_targets
        Position target (rad; m for a prismatic joint) of each servo actuator, same order.
    """

    touch_index: np.ndarray
    terrain_geoms: frozenset[int]
    friction_dofs: np.ndarray
    drive_actuators: np.ndarray
    servo_actuators: np.ndarray
    servo_targets: np.ndarray


@dataclasses.dataclass(frozen=True, eq=False)
class _PlanarIndices:
    """The planar robot's own fields: the first of :class:`SimRobot`, documented there."""

    model: mujoco.MjModel
    platform: Platform
    params: SimulationParameters
    scene: Scene
    slots: tuple[JointSlot, ...]
    planar_coords: tuple[int, ...]
    wheel_bodies: dict[str, int]
    wheel_dofs: np.ndarray
    force_index: np.ndarray


@dataclasses.dataclass(frozen=True, eq=False)
class SimRobot(StepIndices, _PlanarIndices):
    """A compiled MuJoCo model of one scene and the indices a simulation reads.

    Attributes
    ----------
    model
        The compiled model.
    platform, params, scene
        What it was built from.
    slots
        Every limb hinge (both sides), with its planar coordinate.
    planar_coords
        Planar coordinates the model has: all nine, or ``x, z, pitch`` and the spins
        when the joints are rigid.
    wheel_bodies
        Body id of each wheel, by wheel name (:data:`WHEELS`).
    wheel_dofs
        Velocity address of each wheel spin, in :data:`WHEELS` order.
    force_index
        Addresses in ``sensordata`` of the net contact force (world frame) of each wheel on
        each surface, shape (4, 2, 3): wheel (:data:`WHEELS`), surface (:data:`SURFACES`), xyz.
    touch_index, terrain_geoms, friction_dofs, drive_actuators, servo_actuators, servo_targets
        What the stepper reads (:class:`StepIndices`); the other robot geoms of
        ``touch_index`` are :func:`dynamics.simulation.mjcf.other_geoms`, the drives in
        :data:`WHEELS` order.
    """


    @property
    def wheel_body_ids(self) -> np.ndarray:
        """Body id of each wheel, in :data:`WHEELS` order (what the stepper records)."""
        return np.array([self.wheel_bodies[w] for w in WHEELS])

    @property
    def joint_dofs(self) -> np.ndarray:
        """Velocity addresses of the suspension hinges (none with rigid joints)."""
        return np.array([s.dof for s in self.slots if not s.name.endswith("wheel")], dtype=int)

    def qpos(self, g: np.ndarray) -> np.ndarray:
        """MuJoCo configuration of the symmetric planar pose ``g`` (9,); shape (nq,)."""
        q = np.zeros(self.model.nq)
        half = 0.5 * float(g[2])
        q[0:7] = [g[0], 0.0, g[1], math.cos(half), 0.0, -math.sin(half), 0.0]
        for slot in self.slots:
            q[slot.qpos] = g[slot.coord]
        return q

    def motion_map(self) -> np.ndarray:
        """``S`` (nv, 9): MuJoCo velocity of a symmetric planar velocity, ``v = S gdot``."""
        S = np.zeros((self.model.nv, N_PLANAR))
        S[0, 0] = 1.0
        S[2, 1] = 1.0
        S[4, 2] = -1.0
        for slot in self.slots:
            S[slot.dof, slot.coord] = 1.0
        return S

    def qvel(self, gdot: np.ndarray) -> np.ndarray:
        """MuJoCo velocity of the symmetric planar velocity ``gdot`` (9,); shape (nv,)."""
        return self.motion_map() @ np.asarray(gdot, dtype=float)


def build_robot(platform: Platform, params: SimulationParameters, scene: Scene) -> SimRobot:
    """Compile the MJCF of ``scene`` and index what a simulation reads."""
    model = mujoco.MjModel.from_xml_string(mjcf_text(platform, params, scene))
    slots = []
    for limb, index in PLANAR_INDEX.items():
        for side, _ in SIDES:
            for kind, coord in index.items():
                jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, f"{limb}_{side}_{kind}")
                if jid >= 0:
                    slots.append(JointSlot(f"{limb}_{side}_{kind}", int(model.jnt_qposadr[jid]),
                                           int(model.jnt_dofadr[jid]), coord))
    coords = (0, 1, 2, *sorted({s.coord for s in slots}))
    wheel_bodies = {w: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"{w}_wheel_link") for w in WHEELS}
    wheel_dofs = np.array([model.jnt_dofadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, f"{w}_wheel")]
                           for w in WHEELS])
    def adr(name: str) -> int:
        return int(model.sensor_adr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, name)])

    force_index = np.array([[adr(f"{w}_{s}") + np.arange(3) for s in SURFACES] for w in WHEELS])
    touch_index = np.array([[adr(f"{g}_{s}") for s in SURFACES] for g in other_geoms()])
    drives = np.array([mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, f"{w}_drive") for w in WHEELS])
    drives = drives[drives >= 0]
    servo_names = [f"{w}_{j}" for w in WHEELS for j in ("shoulder", "elbow")]
    servos = np.array([mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, f"{n}_servo") for n in servo_names])
    targets = _servo_targets(scene, servo_names, servos >= 0)
    friction_dofs = np.flatnonzero(model.dof_frictionloss > 0.0)
    return SimRobot(model, platform, params, scene, tuple(slots), coords, wheel_bodies, wheel_dofs, force_index,
                    touch_index, _terrain_geoms(model), friction_dofs, drives,
                    servos[servos >= 0], targets)


def _terrain_geoms(model: mujoco.MjModel) -> frozenset[int]:
    """Ids of the terrain geoms: the ground and the slope, or every box of a terrain profile
    (``slope``, ``slope_2``...)."""
    names = [model.geom(i).name for i in range(model.ngeom)]
    return frozenset(i for i, n in enumerate(names) if n in SURFACES or n.startswith("slope_"))


def _servo_targets(scene: Scene, names: list[str], present: np.ndarray) -> np.ndarray:
    q = dict(zip(("RE", "RS", "FS", "FE"), scene.q_rad))
    by_joint = {"rear_shoulder": q["RS"], "rear_elbow": q["RE"], "front_shoulder": q["FS"], "front_elbow": q["FE"]}
    values = [by_joint[f"{n.split('_')[0]}_{n.split('_')[2]}"] for n in names]
    return np.array(values)[present]


def mjcf_with_keyframe(platform: Platform, params: SimulationParameters, scene: Scene) -> str:
    """The MJCF of ``scene`` with a keyframe ``contact_pose``: the robot at rest with both
    wheel pairs on the ground at x = 0, the servos (if any) commanded to the configuration."""
    from ..model import model_functions

    robot = build_robot(platform, params, scene)
    _, _, _, g, _, _ = model_functions(platform.wheels_rolling).impact_numeric(
        np.array(scene.q_rad), platform.vector(), scene.angle_rad, 1.0)
    ctrl = np.zeros(robot.model.nu)
    ctrl[robot.servo_actuators] = robot.servo_targets
    qpos = " ".join(repr(float(v)) for v in robot.qpos(np.array(g)))
    key = f'  <keyframe>\n    <key name="contact_pose" qpos="{qpos}"'
    key += f' ctrl="{" ".join(repr(float(v)) for v in ctrl)}"/>' if robot.model.nu else "/>"
    text = mjcf_text(platform, params, scene)
    return text.replace("</mujoco>", key + "\n  </keyframe>\n</mujoco>")
