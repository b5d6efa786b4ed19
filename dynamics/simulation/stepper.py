"""Stepping a MuJoCo robot and recording every step: states, energies, forces.

Before each step the state is recorded and the drive controller sets its torques from
the wheel rates; ``mj_step`` then computes positions, energies, forces and sensors at that
state and integrates, changing only the state and the time, so what it leaves in its
derived quantities belongs to the same row. Row ``k`` of a :class:`Recording` therefore
holds the state at the start of step ``k`` and the forces that act over that step; the
state they lead to is row ``k + 1``.
"""

from __future__ import annotations

import contextlib
import dataclasses
from typing import TYPE_CHECKING, Callable, Iterator, Union

import mujoco
import numpy as np

from ..errors import SimulationError
from .drive import ServoDeadband, SpeedController
from .robot import SimRobot

if TYPE_CHECKING:
    from .card_robot import CardSimRobot

#: A planar platform's robot or a robot card's: both index what :func:`run` records alike.
AnyRobot = Union[SimRobot, "CardSimRobot"]
#: Steps between checks for a diverged state.
CHECK_EVERY = 50


@dataclasses.dataclass
class Recording:
    """The time series of a simulated run, one row per step.

    Attributes
    ----------
    dt
        Timestep, s.
    t
        Time at the start of each step, s, shape (n,).
    qpos, qvel
        MuJoCo state at the start of each step, shapes (n, nq) and (n, nv).
    potential, kinetic
        Gravitational potential and kinetic energy of that state, J, shape (n,).
    com
        Robot centre of mass, m, shape (n, 3).
    wheels
        Wheel centres in the robot's wheel order (``wheel_body_ids``), m, shape (n, nw, 3).
    f_constraint, f_actuator
        Generalized contact and actuator forces acting over the step, shape (n, nv).
    f_friction
        Dry friction torque of each joint that has one (servo gearboxes), over the step,
        N m, shape (n, nf) (MuJoCo's friction rows, in joint order).
    sensordata
        MuJoCo's sensors over the step (contact forces and flags, see
        :class:`dynamics.simulation.robot.SimRobot`), shape (n, nsensordata).
    """

    dt: float
    t: np.ndarray
    qpos: np.ndarray
    qvel: np.ndarray
    potential: np.ndarray
    kinetic: np.ndarray
    com: np.ndarray
    wheels: np.ndarray
    f_constraint: np.ndarray
    f_actuator: np.ndarray
    f_friction: np.ndarray
    sensordata: np.ndarray

    def __len__(self) -> int:
        return len(self.t)

    def truncated(self, n: int) -> "Recording":
        """The first ``n`` rows."""
        return Recording(self.dt, *(getattr(self, f.name)[:n] for f in dataclasses.fields(self)[1:]))


def empty_recording(robot: AnyRobot, n: int) -> Recording:
    """A recording with room for ``n`` steps."""
    m = robot.model
    return Recording(m.opt.timestep, np.zeros(n), np.zeros((n, m.nq)), np.zeros((n, m.nv)), np.zeros(n), np.zeros(n),
                     np.zeros((n, 3)), np.zeros((n, len(robot.wheel_body_ids), 3)), np.zeros((n, m.nv)), np.zeros((n, m.nv)),
                     np.zeros((n, len(robot.friction_dofs))), np.zeros((n, m.nsensordata)))


def run(robot: AnyRobot, data: mujoco.MjData, max_steps: int, controller: SpeedController | None,
        stop: Callable[[Recording, int], bool] | None = None, servo: ServoDeadband | None = None) -> Recording:
    """Step from the current state, recording each step, until ``stop(rec, k)`` or ``max_steps``.

    Parameters
    ----------
    robot, data
        The model and its state (changed in place).
    max_steps
        Largest number of steps.
    controller
        Wheel speed controller, or ``None`` when no drive acts.
    stop
        Called every :data:`CHECK_EVERY` steps with the recording so far and the last
        step ``k``; ``True`` ends the run.
    servo
        Sets the servos' commands before every step (a dead zone), or ``None``: their
        targets, once.

    Raises
    ------
    SimulationError
        When the state becomes non-finite or MuJoCo reports an unstable acceleration.
    """
    with quiet_warnings():
        return _run(robot, data, max_steps, controller, stop, servo)


def _run(robot: AnyRobot, data: mujoco.MjData, max_steps: int, controller: SpeedController | None,
         stop: Callable[[Recording, int], bool] | None, servo: ServoDeadband | None) -> Recording:
    m = robot.model
    rec = empty_recording(robot, max_steps)
    bodies = robot.wheel_body_ids
    drives, dofs = robot.drive_actuators, robot.wheel_dofs
    nf = len(robot.friction_dofs)
    dt = m.opt.timestep
    if len(robot.servo_actuators):
        data.ctrl[robot.servo_actuators] = robot.servo_targets
    # Local names: the loop runs tens of thousands of times per climb.
    t, qpos, qvel, pot, kin, com, wheels = rec.t, rec.qpos, rec.qvel, rec.potential, rec.kinetic, rec.com, rec.wheels
    f_con, f_act, f_fric, sensors = rec.f_constraint, rec.f_actuator, rec.f_friction, rec.sensordata
    # MuJoCo's arrays are views of its memory: fetched once, read after every step.
    step, energy, xpos, d_qpos, d_qvel = mujoco.mj_step, data.energy, data.xpos, data.qpos, data.qvel
    subtree_com, d_con, d_act, d_sensors, d_ctrl = (data.subtree_com, data.qfrc_constraint, data.qfrc_actuator,
                                                     data.sensordata, data.ctrl)
    for k in range(max_steps):
        t[k] = data.time
        qpos[k] = d_qpos
        qvel[k] = d_qvel
        if controller is not None:
            # The actuator adds the back-EMF term to the command: the torque-speed line.
            d_ctrl[drives] = controller.voltage(data.time, d_qvel[dofs], dt)
        if servo is not None:
            d_ctrl[robot.servo_actuators] = servo.command(d_qpos)
        # mj_step computes everything at this state, then integrates only qpos, qvel and
        # time: what it leaves in energy, xpos, forces and sensors belongs to row k.
        step(m, data)
        pot[k] = energy[0]
        kin[k] = energy[1]
        com[k] = subtree_com[1]
        wheels[k] = xpos[bodies]
        f_con[k] = d_con
        f_act[k] = d_act
        if nf:
            if data.nf != nf:
                raise SimulationError(f"expected {nf} joint friction rows, MuJoCo has {data.nf}")
            f_fric[k] = data.efc_force[:nf]
        sensors[k] = d_sensors
        if k % CHECK_EVERY == 0:
            check_state(data, data.time)
            if stop is not None and stop(rec, k):
                return rec.truncated(k + 1)
    return rec


@contextlib.contextmanager
def quiet_warnings() -> Iterator[list[str]]:
    """Within the block MuJoCo's warnings are collected instead of printed on stdout
    (where they would break a command's JSON output); the data's warning counters,
    which :func:`check_state` reads, still count them."""
    previous = mujoco.get_mju_user_warning()
    caught: list[str] = []
    mujoco.set_mju_user_warning(caught.append)
    try:
        yield caught
    finally:
        mujoco.set_mju_user_warning(previous)


def check_state(data: mujoco.MjData, t: float) -> None:
    """Raise :class:`SimulationError` if the state is non-finite or MuJoCo reset it."""
    unstable = data.warning[mujoco.mjtWarning.mjWARN_BADQACC].number
    if unstable or not (np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel))):
        raise SimulationError(f"simulation diverged at t = {t:.4f} s: non-finite state or unstable acceleration "
                              "(a timestep too long for the contact or servo stiffness?)")
