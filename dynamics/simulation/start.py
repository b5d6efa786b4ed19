"""The start of a climb: the robot at rest at its contact pose, settled on flat ground.

One piece for the planar robot (:mod:`dynamics.simulation.climb`) and the robot cards
(:mod:`dynamics.simulation.card_climb`): the pose is checked clear of the terrain (only
the wheels may touch it), then the contacts and servos settle for
``protocol.settle_time_s`` and the clock is reset to 0.
"""

from __future__ import annotations

from typing import Callable

import mujoco
import numpy as np

from ..errors import PoseError
from .stepper import AnyRobot, check_state, quiet_warnings

#: A robot with rigid joints settles for at most this many contact time constants.
RIGID_SETTLE_TIME_CONSTANTS = 25
#: Parts other than the wheels may touch the terrain at the start pose by at most this much, m.
CLEARANCE_TOLERANCE_M = 1e-6


def settled_start(robot: AnyRobot, qpos: np.ndarray, wheel_geoms: set[int], puts: Callable[[str], str],
                  contacts_only: bool = False) -> mujoco.MjData:
    """The robot at ``qpos`` (nq,), checked clear of the terrain (:func:`check_clear`) and
    settled on flat ground (:func:`settle`)."""
    data = mujoco.MjData(robot.model)
    data.qpos[:] = qpos
    check_clear(robot, data, wheel_geoms, puts)
    return settle(robot, data, contacts_only)


def check_clear(robot: AnyRobot, data: mujoco.MjData, wheel_geoms: set[int], puts: Callable[[str], str]) -> None:
    """Raise :class:`PoseError` if a geom other than ``wheel_geoms`` is in the terrain at the
    pose of ``data``; ``puts(geom name)`` begins the message (``"configuration ... puts <geom>"``)."""
    mujoco.mj_forward(robot.model, data)
    for i in range(data.ncon):
        contact = data.contact[i]
        part = contact.geom2 if contact.geom1 in robot.terrain_geoms else contact.geom1
        if part not in wheel_geoms and contact.dist < -CLEARANCE_TOLERANCE_M:
            raise PoseError(f"{puts(robot.model.geom(part).name)} {-contact.dist * 1e3:.1f} mm into the terrain "
                            "when its wheels rest on the ground")


def settle(robot: AnyRobot, data: mujoco.MjData, contacts_only: bool = False) -> mujoco.MjData:
    """``data`` (the start pose, clear of the terrain) settled on flat ground for
    ``protocol.settle_time_s``, the servos holding their targets; its clock reset to 0.
    ``contacts_only`` (a balanced robot, which no controller holds up) settles only as long
    as rigid joints do, whatever the joint model."""
    m = robot.model
    if len(robot.servo_actuators):
        data.ctrl[robot.servo_actuators] = robot.servo_targets
    duration = robot.params["protocol.settle_time_s"]
    if robot.scene.joints == "rigid" or contacts_only:
        # Only the contacts (and any passive joint) settle: critically damped, they are at
        # rest after a few tens of time constants.
        duration = min(duration, RIGID_SETTLE_TIME_CONSTANTS * robot.params["contact.time_constant_s"])
    steps = int(round(duration / m.opt.timestep))
    if steps:
        with quiet_warnings():
            mujoco.mj_step(m, data, nstep=steps)
        check_state(data, data.time)
    data.time = 0.0
    return data
