"""Time-varying servo set-points during a climb: the scheduler protocol and its servo drive.

A *scheduler* is any callable taking a :class:`ScheduleState` (the robot's state and the
terrain under its wheels at one instant) and returning the joint set-points in rad: the
planar platform's four ``[RE, RS, FS, FE]``, or a robot card's servo joints (its locked
joints under ``joints = servo``) in the order of its :class:`SetpointFrame`. It is passed
in from above (the optimiser's schedules live in :mod:`optim.schedulers`); the simulation
never imports them.

What differs between robots is a :class:`SetpointFrame`: the set-point's joints, which
servo takes which, the set-point at the start, the dead zone, the lowest re-planning rate
and how the state a scheduler sees is read. :func:`planar_frame` is the planar
platform's; a card's is :func:`dynamics.simulation.card_schedule.card_frame`. The drive
below is the same for both.

:class:`ScheduledServo` calls the scheduler at a fixed re-planning rate inside the climb
loop. Between re-plans the servo targets move towards the last set-point at no more than
the servos' no-load speed (``servo.no_load_speed_rad_s``) per step, and are applied
through the servo model itself (stiffness, back-EMF damping, torque limit, dead zone):
motion the servos cannot make costs torque they may not have. The servos' work is the
actuator work on the suspension joints, booked by :mod:`dynamics.simulation.energy`.

A re-plan whose wall time exceeds its period would not have finished on the robot: its
set-point is dropped (the previous one holds) and it is counted late.
"""

from __future__ import annotations

import dataclasses
import math
import time
from typing import TYPE_CHECKING, Callable, Protocol

import mujoco
import numpy as np

from ..errors import InputError, SimulationError
from ..terrain_profile import TerrainProfile, build
from .drive import ServoDeadband
from .robot import SimRobot

if TYPE_CHECKING:
    from .stepper import AnyRobot

#: Joint order of a set-point (the planar coordinates 3..6).
JOINT_ORDER = ("RE", "RS", "FS", "FE")
#: Lowest re-planning rate accepted for the planar platform, Hz.
MIN_RATE_HZ = 100.0
#: Points sampled across a wheel's width to find the terrain nearest to it.
NEAREST_SAMPLES = 41


@dataclasses.dataclass(frozen=True)
class ScheduleState:
    """What a scheduler sees at a re-plan.

    Attributes
    ----------
    t_s
        Time since the launch (coasting) or the start (driven), s.
    q_rad
        Measured joint angles of the set-point's joints, rad, shape (k,): the planar
        platform's [RE, RS, FS, FE] (mean of left and right), a card's servo joints.
    qdot_rad_s
        Their rates, rad/s, shape (k,).
    setpoint_rad
        The servo targets now (after rate limiting), rad, shape (k,).
    speed_m_s, pitch_rad
        Forward speed of the body, m/s, and its pitch (the planar coordinate ``g[2]``), rad.
    front_angle_rad, rear_angle_rad
        Angle of the terrain nearest each wheel pair, rad; their difference
        ``front - rear`` is the terrain angle relative to the vehicle under the front wheels.
    g, v
        The planar state (:mod:`dynamics.model` coordinates and velocities), shape (9,) each,
        for schedules that predict ahead; ``None`` where not computed.
    terrain
        The terrain profile the wheels meet; ``None`` where not given.
    """

    t_s: float
    q_rad: np.ndarray
    qdot_rad_s: np.ndarray
    setpoint_rad: np.ndarray
    speed_m_s: float
    pitch_rad: float
    front_angle_rad: float
    rear_angle_rad: float
    g: np.ndarray | None = None
    v: np.ndarray | None = None
    terrain: TerrainProfile | None = None

    @property
    def relative_angle_rad(self) -> float:
        """Terrain angle under the front wheels relative to that under the rear ones, rad."""
        return self.front_angle_rad - self.rear_angle_rad


class Scheduler(Protocol):
    """A set-point schedule: ``scheduler(state)`` returns the set-point, rad, shape (k,)."""

    def __call__(self, state: ScheduleState) -> np.ndarray: ...


@dataclasses.dataclass(frozen=True, eq=False)
class SetpointFrame:
    """What a robot's set-point is and how a scheduler sees its state.

    Attributes
    ----------
    names
        The set-point's joints, in its order (k of them).
    index
        Component of the set-point each servo actuator takes (``robot.servo_actuators``
        order), shape (n_servos,).
    start_rad
        The set-point the servos hold at the start, rad, shape (k,).
    deadband_rad
        Half-width of the servos' dead zone, rad (:class:`dynamics.simulation.drive.ServoDeadband`).
    min_rate_hz
        Lowest re-planning rate accepted, Hz.
    read
        ``read(data, setpoint_rad)``: the :class:`ScheduleState` of the current step, the
        servo targets now being ``setpoint_rad``.
    """

    names: tuple[str, ...]
    index: np.ndarray
    start_rad: np.ndarray
    deadband_rad: float
    min_rate_hz: float
    read: Callable[[mujoco.MjData, np.ndarray], ScheduleState]


@dataclasses.dataclass(frozen=True)
class ScheduleLog:
    """What the schedule did over a run.

    Attributes
    ----------
    rate_hz
        Re-planning rate, Hz.
    t_s
        Time of each re-plan, s, shape (m,).
    requested_rad
        Set-point each re-plan returned (the previous one for a late re-plan), rad, shape (m, 4).
    applied_rad
        Servo targets after rate limiting at each re-plan, rad, shape (m, 4).
    relative_angle_rad
        Relative terrain angle under the front wheels at each re-plan, rad, shape (m,).
    wall_s
        Wall time of each re-plan, s, shape (m,).
    late
        Re-plans that took longer than their period (their set-points were dropped).
    """

    rate_hz: float
    t_s: np.ndarray
    requested_rad: np.ndarray
    applied_rad: np.ndarray
    relative_angle_rad: np.ndarray
    wall_s: np.ndarray
    late: int

    def summary(self) -> dict[str, float | int]:
        """JSON-ready counts: re-plans, late ones, mean and largest wall time per re-plan (s)."""
        n = len(self.t_s)
        return {"rate_hz": self.rate_hz, "replans": n, "late": self.late,
                "wall_mean_s": float(np.mean(self.wall_s)) if n else 0.0,
                "wall_max_s": float(np.max(self.wall_s)) if n else 0.0}


class ScheduledServo(ServoDeadband):
    """The servos' dead-zone commands (:class:`ServoDeadband`) about targets a scheduler moves.

    Parameters
    ----------
    robot, data
        The robot (servo joints) and its state, read at each step.
    scheduler
        The schedule (see :class:`Scheduler`).
    rate_hz
        Re-planning rate, Hz, at least the frame's ``min_rate_hz``.
    terrain
        The terrain profile the wheels meet (a single slope as a profile).
    frame
        The robot's set-point frame; ``None``: the planar platform's (:func:`planar_frame`).
    real_time
        Drop a re-plan slower than its period (counted late; the previous set-point holds);
        ``False`` applies every re-plan (none is counted late), so that the climb is the same
        on a loaded machine as on an idle one.
    """

    def __init__(self, robot: AnyRobot, data: mujoco.MjData, scheduler: Scheduler, rate_hz: float,
                 terrain: TerrainProfile, real_time: bool = True, frame: SetpointFrame | None = None) -> None:
        if not len(robot.servo_actuators):
            raise InputError("a set-point schedule needs servo joints (joints = servo)")
        frame = planar_frame(robot, data, terrain) if frame is None else frame
        if not (math.isfinite(rate_hz) and rate_hz >= frame.min_rate_hz):
            raise InputError(f"re-planning rate is {rate_hz!r} Hz; it must be at least {frame.min_rate_hz:g} Hz")
        m = robot.model
        joints = m.actuator_trnid[robot.servo_actuators, 0]
        super().__init__(robot.servo_targets.copy(), m.jnt_qposadr[joints], frame.deadband_rad)
        self.robot, self.data, self.scheduler, self.terrain, self.frame = robot, data, scheduler, terrain, frame
        self.rate_hz = float(rate_hz)
        self.real_time = bool(real_time)
        self.dt = m.opt.timestep
        self.every = max(1, int(round(1.0 / (rate_hz * self.dt))))
        self.max_step = robot.params["servo.no_load_speed_rad_s"] * self.dt
        self.index = frame.index
        self.setpoint = np.array(frame.start_rad, dtype=float)
        self.planar = self.setpoint.copy()  # the targets now, in the set-point's joints
        self.steps, self.late = 0, 0
        self._log: list[tuple[float, np.ndarray, np.ndarray, float, float]] = []

    def command(self, qpos: np.ndarray) -> np.ndarray:
        """Servo commands (rad) of this step: re-plan if due, move the targets, add the dead zone."""
        if self.steps % self.every == 0:
            self._replan()
        self.steps += 1
        change = np.clip(self.setpoint - self.planar, -self.max_step, self.max_step)
        if np.any(change):  # a constant schedule leaves the targets bit for bit as the fixed climb's
            self.planar = self.planar + change
            self.targets = self.planar[self.index]
        if self.deadband == 0.0:
            return self.targets.copy()
        return super().command(qpos)

    def _replan(self) -> None:
        state = self.state()
        start = time.perf_counter()
        out = np.asarray(self.scheduler(state), dtype=float)
        wall = time.perf_counter() - start
        k = len(self.frame.names)
        if out.shape != (k,) or not np.all(np.isfinite(out)):
            raise SimulationError(f"the scheduler returned {out!r}; a set-point is {k} finite joint angles, rad "
                                  f"({', '.join(self.frame.names)})")
        if self.real_time and wall > 1.0 / self.rate_hz:
            self.late += 1  # would not have finished on the robot: the previous set-point holds
        else:
            self.setpoint = out
        self._log.append((state.t_s, self.setpoint.copy(), self.planar.copy(), state.relative_angle_rad, wall))

    def state(self) -> ScheduleState:
        """The :class:`ScheduleState` of the current step."""
        return self.frame.read(self.data, self.planar.copy())

    def log(self) -> ScheduleLog:
        """The record of the run so far."""
        t, req, app, rel, wall = (zip(*self._log) if self._log else ((),) * 5)
        k = len(self.frame.names)
        return ScheduleLog(self.rate_hz, np.array(t), np.array(req).reshape(-1, k), np.array(app).reshape(-1, k),
                           np.array(rel), np.array(wall), self.late)


def planar_frame(robot: SimRobot, data: mujoco.MjData, terrain: TerrainProfile) -> SetpointFrame:
    """The planar platform's set-point frame: [RE, RS, FS, FE], each servo of a side taking its
    joint's, the scene's configuration at the start, the servos' dead zone, :data:`MIN_RATE_HZ`."""

    def read(d: mujoco.MjData, setpoint: np.ndarray) -> ScheduleState:
        q, qdot = np.zeros(4), np.zeros(4)
        count = np.zeros(4)
        for slot in robot.slots:
            if 3 <= slot.coord <= 6:
                q[slot.coord - 3] += d.qpos[slot.qpos]
                qdot[slot.coord - 3] += d.qvel[slot.dof]
                count[slot.coord - 3] += 1
        w, x, y, z = d.qpos[3:7]
        pitch = -math.atan2(2.0 * (w * y - x * z), 1.0 - 2.0 * (y * y + z * z))  # about -y (robot.qpos)
        radius = robot.platform.parameters["front.wheel.radius_m"]
        ids = robot.wheel_body_ids
        front = nearest_angle(terrain, d.xpos[ids[2]], radius)  # WHEELS: rear pair, then front pair
        rear = nearest_angle(terrain, d.xpos[ids[0]], robot.platform.parameters["rear.wheel.radius_m"])
        from .second_impact import planar_state  # second_impact imports the climb, which imports this module

        g, v = planar_state(robot, d.qpos, d.qvel)
        return ScheduleState(float(d.time), q / count, qdot / count, setpoint, float(d.qvel[0]), pitch,
                             front, rear, g, v, terrain)

    return SetpointFrame(JOINT_ORDER, _actuator_joint_index(robot.model, robot.servo_actuators),
                         np.array(robot.scene.q_rad, dtype=float), robot.params["servo.deadband_rad"], MIN_RATE_HZ,
                         read)


def terrain_of(robot: SimRobot, foot_x_m: float) -> TerrainProfile:
    """The climb's terrain as a profile: the scene's, or its single slope from ``foot_x_m``."""
    if robot.scene.terrain is not None:
        return robot.scene.terrain
    return build("slope", {"angle_rad": robot.scene.angle_rad, "foot_x_m": foot_x_m})


def nearest_angle(terrain: TerrainProfile, centre: np.ndarray, radius_m: float) -> float:
    """Terrain angle at the surface point nearest a wheel centre (x, _, z), sampled within a radius, rad."""
    xs = centre[0] + np.linspace(-radius_m, radius_m, NEAREST_SAMPLES)
    heights = np.array([terrain.height(float(x)) for x in xs])
    best = int(np.argmin((xs - centre[0]) ** 2 + (heights - centre[2]) ** 2))
    return float(terrain.angle(float(xs[best])))


def _actuator_joint_index(model: mujoco.MjModel, actuators: np.ndarray) -> np.ndarray:
    """Index in [RE, RS, FS, FE] of each servo actuator's joint (names ``<limb>_<side>_<joint>_servo``)."""
    code = {("rear", "elbow"): 0, ("rear", "shoulder"): 1, ("front", "shoulder"): 2, ("front", "elbow"): 3}
    index = []
    for a in actuators:
        limb, _, joint, _ = model.actuator(int(a)).name.split("_")
        index.append(code[(limb, joint)])
    return np.array(index, dtype=int)
