"""The compiled MuJoCo robot of a card scene, and the map between the 3-D model's coordinates and MuJoCo's.

The 3-D model (:mod:`dynamics.robot.tree`) takes a configuration ``[x, y, z, roll, pitch,
yaw, q_1 ... q_n]`` and velocities ``[v, w, qdot]`` (base origin velocity and angular
velocity, both in world axes; joint rates). MuJoCo's free joint takes the base position
and its quaternion, the linear velocity of the base origin in world axes and the angular
velocity in base axes, so ``qvel = S v`` with ``S`` the identity on the linear part,
``R^T`` on the angular part, and each present joint's rate ``ratio * qdot[index]`` (a
coupled joint its leader's times the ratio). Welded joints are no MuJoCo coordinates
(their rates are zero at impact anyway: they are locked).
"""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np

from ..errors import RobotCardError
from ..robot.card import RobotCard
from ..robot.tree import layout
from .card_mjcf import CardScene, base_rotation, card_mjcf_text
from .parameters import SimulationParameters
from .terrain_scene import TERRAIN_BODY
from .robot import StepIndices

SURFACES = ("ground", "slope")


@dataclasses.dataclass(frozen=True, eq=False)
class _CardIndices:
    """A card robot's own fields: the first of :class:`CardSimRobot`, documented there."""

    model: mujoco.MjModel
    card: RobotCard
    params: SimulationParameters
    scene: CardScene
    joints: dict[str, tuple[int, int]]
    wheel_names: tuple[str, ...]
    wheel_body_ids: np.ndarray
    wheel_dofs: np.ndarray
    joint_dofs: np.ndarray
    force_index: np.ndarray
    distance_index: np.ndarray
    other_geoms: tuple[str, ...]


@dataclasses.dataclass(frozen=True, eq=False)
class CardSimRobot(StepIndices, _CardIndices):
    """A robot card's scene as MuJoCo runs it, with the addresses of what a card's climb reads
    (the planar platform's is :class:`dynamics.simulation.robot.SimRobot`).

    Attributes
    ----------
    model
        MuJoCo's model of the scene.
    card, params, scene
        The card, simulation parameters and scene it was compiled from.
    joints
        Every MuJoCo joint but the root, by name: ``(qpos address, dof address)``.
    wheel_names
        The card's wheels, in card order.
    wheel_body_ids, wheel_dofs
        Body id and spin velocity address of each wheel, card order.
    joint_dofs
        Velocity addresses of the other joints (locked joints under servos, passive and
        coupled joints).
    force_index
        Addresses in ``sensordata`` of the net contact force (world frame) of each wheel
        on each surface, shape (nw, 2, 3).
    distance_index
        Addresses in ``sensordata`` of each wheel's signed distance from the slope plane
        (negative: into it), shape (nw,).
    other_geoms
        Robot geoms other than wheels, in the order of ``touch_index``.
    touch_index, terrain_geoms, friction_dofs, drive_actuators, servo_actuators, servo_targets
        What the stepper reads (:class:`dynamics.simulation.robot.StepIndices`); a card's
        climb has no wheel drives (it coasts), its joints with dry friction are the servo
        gearboxes'.
    """


    def qpos(self, config: np.ndarray) -> np.ndarray:
        """MuJoCo configuration (nq,) of a 3-D model configuration (6 + n,)."""
        config = np.asarray(config, dtype=float)
        q = np.zeros(self.model.nq)
        q[0:3] = config[0:3]
        mujoco.mju_mat2Quat(q[3:7], np.ascontiguousarray(base_rotation(config)).ravel())
        lay = layout(self.card)
        for name, (adr, _) in self.joints.items():
            index, ratio = lay.joint_coordinate[name]
            q[adr] = ratio * config[6 + index]
        return q

    def velocity_map(self, config: np.ndarray) -> np.ndarray:
        """``S`` (nv, 6 + n): MuJoCo velocities of the 3-D model's velocities at ``config``."""
        lay = layout(self.card)
        S = np.zeros((self.model.nv, lay.nv))
        S[0:3, 0:3] = np.eye(3)
        S[3:6, 3:6] = base_rotation(np.asarray(config, dtype=float)).T
        for name, (_, dof) in self.joints.items():
            index, ratio = lay.joint_coordinate[name]
            S[dof, 6 + index] += ratio
        return S

    def qvel(self, config: np.ndarray, v: np.ndarray) -> np.ndarray:
        """MuJoCo velocity (nv,) of the 3-D model's velocity ``v`` at ``config``."""
        return self.velocity_map(config) @ np.asarray(v, dtype=float)

    def wheel_geom(self, wheel: str) -> int:
        """Geom id of a wheel's cylinder."""
        return int(mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_GEOM, f"wheel_{wheel}"))


def _compiled(text: str, card: RobotCard) -> mujoco.MjModel:
    try:
        return mujoco.MjModel.from_xml_string(text)
    except ValueError as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise RobotCardError(f"MuJoCo cannot build {card.name!r}: {first}") from None


def build_card_robot(card: RobotCard, params: SimulationParameters, scene: CardScene) -> CardSimRobot:
    """Compile the MJCF of ``scene`` and index what a simulation reads.

    Raises
    ------
    InputError
        For a scene that does not fit the card; a :class:`RobotCardError` for a robot
        MuJoCo cannot build (a link moved by a joint without mass below it).
    """
    model = _compiled(card_mjcf_text(card, params, scene), card)
    obj = mujoco.mjtObj
    joints = {}
    for name in card.joints:
        jid = mujoco.mj_name2id(model, obj.mjOBJ_JOINT, name)
        if jid >= 0:
            joints[name] = (int(model.jnt_qposadr[jid]), int(model.jnt_dofadr[jid]))
    spins = {w.joint for w in card.wheels}
    wheel_dofs = np.array([joints[w.joint][1] for w in card.wheels], dtype=int)
    joint_dofs = np.array([dof for name, (_, dof) in joints.items() if name not in spins], dtype=int)
    bodies = np.array([mujoco.mj_name2id(model, obj.mjOBJ_BODY, w.link) for w in card.wheels], dtype=int)

    def adr(name: str) -> int:
        return int(model.sensor_adr[mujoco.mj_name2id(model, obj.mjOBJ_SENSOR, name)])

    force_index = np.array([[adr(f"{w.name}_{s}") + np.arange(3) for s in SURFACES] for w in card.wheels])
    distance_index = np.array([adr(f"{w.name}_slope_distance") for w in card.wheels], dtype=int)
    others = tuple(model.geom(i).name for i in range(model.ngeom) if model.geom_bodyid[i] != 0
                   and model.geom_contype[i] != 0 and not model.geom(i).name.startswith("wheel_"))
    touch_index = np.array([[adr(f"{g}_{s}") for s in SURFACES] for g in others], dtype=int).reshape(-1, 2)
    servo_names = [n for n in joints if mujoco.mj_name2id(model, obj.mjOBJ_ACTUATOR, f"servo_{n}") >= 0]
    servos = np.array([mujoco.mj_name2id(model, obj.mjOBJ_ACTUATOR, f"servo_{n}") for n in servo_names], dtype=int)
    lay = layout(card)
    targets = np.array([lay.joint_coordinate[n][1] * scene.config[6 + lay.joint_coordinate[n][0]]
                        for n in servo_names], dtype=float)
    return CardSimRobot(model, card, params, scene, joints, tuple(w.name for w in card.wheels), bodies, wheel_dofs,
                        joint_dofs, force_index, distance_index, others, touch_index,
                        _terrain_geoms(model), np.flatnonzero(model.dof_frictionloss > 0.0),
                        np.zeros(0, dtype=int), servos, targets)


def _terrain_geoms(model: mujoco.MjModel) -> frozenset[int]:
    """Ids of the terrain's geoms: the ground, the slope and a profile's other boxes (their body's)."""
    body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, TERRAIN_BODY)
    named = {model.geom(s).id for s in SURFACES}
    return frozenset(named | ({i for i in range(model.ngeom) if model.geom_bodyid[i] == body} if body >= 0 else set()))


def card_mjcf_with_keyframe(card: RobotCard, params: SimulationParameters, scene: CardScene) -> str:
    """The MJCF of ``scene`` with a keyframe ``contact_pose``: the robot resting on the ground
    at the scene's configuration, the servos (if any) commanded to it."""
    robot = build_card_robot(card, params, scene)
    ctrl = np.zeros(robot.model.nu)
    ctrl[robot.servo_actuators] = robot.servo_targets
    qpos = " ".join(repr(float(v)) for v in robot.qpos(np.asarray(scene.config)))
    key = f'  <keyframe>\n    <key name="contact_pose" qpos="{qpos}"'
    key += f' ctrl="{" ".join(repr(float(v)) for v in ctrl)}"/>' if robot.model.nu else "/>"
    return card_mjcf_text(card, params, scene).replace("</mujoco>", key + "\n  </keyframe>\n</mujoco>")


__all__ = ["CardSimRobot", "SURFACES", "build_card_robot", "card_mjcf_with_keyframe"]
