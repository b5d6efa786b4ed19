"""A robot card's set-point frame: its servo joints as the schedule's set-point.

Under ``joints = servo`` a card's locked joints are held by position servos
(:mod:`dynamics.simulation.card_mjcf`); those joints, in the order of the scene's servo
actuators, are the set-point a scheduler returns (:mod:`dynamics.simulation.schedule`).
The state a scheduler sees: those joints' angles and rates, the base's forward speed and
pitch, and the terrain angle nearest the front wheels relative to that nearest the rear
ones (the wheels foremost and rearmost along the travel at the start, within
:data:`AXLE_TOLERANCE_M`), on the climb's terrain as a profile (the card's slope under both
sides, not yawed, from its foot; or the scene's profile). A card's servos have no dead zone
(the card schema has none). The 3-D optimiser re-plans far slower than the planar one, so
the lowest rate accepted is :data:`CARD_MIN_RATE_HZ`.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from ..errors import InputError, SimulationError
from ..robot.card import RobotCard
from ..terrain_profile import TerrainProfile, build
from .card_robot import CardSimRobot
from .schedule import ScheduleState, SetpointFrame, nearest_angle

#: Lowest re-planning rate accepted for a card, Hz.
CARD_MIN_RATE_HZ = 1.0
#: Wheels within this of the foremost (rearmost) wheel's x at the start are the front (rear) ones, m.
AXLE_TOLERANCE_M = 0.01


def servo_joints(card: RobotCard) -> tuple[str, ...]:
    """The joints a card's servos hold under ``joints = servo``: its locked joints, card order
    (a coupled joint follows its leader by a joint equality, no servo of its own)."""
    return tuple(n for n, spec in card.joints.items() if spec.role == "locked")


def card_profile(robot: CardSimRobot) -> TerrainProfile:
    """The card scene's terrain as a profile: its own, or its slope plane from the foot.

    Raises
    ------
    InputError
        For a yawed or one-sided slope (a profile is a side view).
    """
    scene = robot.scene
    if scene.profile is not None:
        return scene.profile
    terrain = scene.terrain
    if not terrain.symmetric:
        raise InputError(f"a set-point schedule of a card takes a slope under both sides, not yawed; got the "
                         f"{terrain.describe()}")
    # The plane n . x = d with n = (-sin a, 0, cos a) meets the ground z = 0 at x = -d / sin a.
    foot = -scene.slope_offset_m / math.sin(terrain.angle_rad)
    return build("slope", {"angle_rad": terrain.angle_rad, "foot_x_m": foot})


def card_frame(robot: CardSimRobot, data: mujoco.MjData) -> SetpointFrame:
    """The set-point frame of a card scene with servo joints, its front and rear wheels
    read from ``data`` (the state at the start)."""
    if not len(robot.servo_actuators):
        raise InputError("a set-point schedule needs servo joints (joints = servo)")
    model = robot.model
    names = tuple(model.actuator(int(a)).name.removeprefix("servo_") for a in robot.servo_actuators)
    if names != servo_joints(robot.card):  # the order the schedules of optim.schedulers return for a card
        raise SimulationError(f"the scene's servos hold {names}; the card's locked joints are "
                              f"{servo_joints(robot.card)}")
    qpos = np.array([robot.joints[n][0] for n in names], dtype=int)
    dofs = np.array([robot.joints[n][1] for n in names], dtype=int)
    terrain = card_profile(robot)
    x = data.xpos[robot.wheel_body_ids, 0]
    front = np.flatnonzero(x >= x.max() - AXLE_TOLERANCE_M)
    rear = np.flatnonzero(x <= x.min() + AXLE_TOLERANCE_M)
    radii = np.array([w.radius_m for w in robot.card.wheels])
    ids = robot.wheel_body_ids

    def mean_angle(d: mujoco.MjData, wheels: np.ndarray) -> float:
        return float(np.mean([nearest_angle(terrain, d.xpos[ids[i]], radii[i]) for i in wheels]))

    def read(d: mujoco.MjData, setpoint: np.ndarray) -> ScheduleState:
        w, qx, qy, qz = d.qpos[3:7]
        # Pitch of the base about +y (positive nose down; Z-Y-X angles of its quaternion).
        pitch = math.asin(max(-1.0, min(1.0, 2.0 * (w * qy - qz * qx))))
        return ScheduleState(float(d.time), d.qpos[qpos].copy(), d.qvel[dofs].copy(), setpoint, float(d.qvel[0]),
                             pitch, mean_angle(d, front), mean_angle(d, rear), None, None, terrain)

    return SetpointFrame(names, np.arange(len(names)), robot.servo_targets.copy(), 0.0, CARD_MIN_RATE_HZ, read)
