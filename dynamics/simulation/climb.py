"""One simulated climb: a robot on flat ground meets a slope, and what it does after impact.

Three protocols (their stop rules and outcomes: :mod:`dynamics.simulation.stop`):

- ``"coast"``: the robot rolls at the approach speed with the drive disengaged (free
  wheel spins, no rotor) and meets the slope; what it climbs measures the energy the
  impact left it. The run starts at rest on flat ground (contacts and servos settle),
  then every body is given the approach velocity with the wheels rolling, the front
  wheels ``protocol.coast_gap_m`` before the slope; it ends once the centre of mass has
  passed its highest point (rolled back or tumbled) or the robot has come to rest with
  its centre of mass no longer rising: U_g is measured at the true highest point.
- ``"thesis"``: the protocol of thesis 5.4, as published: from rest
  ``drive.start_distance_m`` before the slope, wheel speed control at
  ``drive.speed_command_rad_s`` within the gearmotor's torque-speed line for
  ``drive.run_time_s``, then a speed command of zero; it ends as a coasting climb does,
  after the stop. Its height measures the drive's fixed time as much as the robot.
- ``"until-stall"``: the robot's ability: as the thesis's protocol, but the speed command
  holds until the robot stalls, slips back, or reaches the top of a slope
  ``protocol.slope_length_m`` long; U_g is the highest point reached.

The result compares the simulation with the toolkit's prediction *for the same state*:
the indicators of :func:`dynamics.indicators.evaluate` at the joint angles and forward
speed the simulated robot has at impact, on the platform as simulated (the drive's rotor
inertia added to the wheels when the drive is engaged), with the wheel spins free and
locked. The prediction that matches a protocol is T_a with free spins for coasting and
T_post with locked spins (the spin rates survive the impact) for the speed-controlled
drive.
"""

from __future__ import annotations

import dataclasses
import math
import time
from typing import Mapping, Sequence

import mujoco
import numpy as np

from ..errors import InputError, PoseError, SimulationError, UnresolvedError
from ..indicators import as_number, check_inputs, evaluate
from ..model import model_functions
from ..platform import Platform
from ..terrain_profile import KINDS
from . import events
from .drive import ServoDeadband, SpeedController
from .energy import EnergyBook, energy_book
from .impact_check import slope_foot_x
from .mjcf import Scene
from .parameters import SimulationParameters
from .result import ClimbResult, Prediction, SecondImpact
from .robot import WHEELS, SimRobot, build_robot
from .schedule import ScheduledServo, Scheduler, terrain_of
# The start pose's settling, shared with the robot cards (RIGID_SETTLE_TIME_CONSTANTS, settle: imported from here).
from .start import RIGID_SETTLE_TIME_CONSTANTS, settle, settled_start  # noqa: F401
from .terrain_scene import contact_angle, placed_profile
from .stepper import AnyRobot, Recording, run
# The stop rule's constants, imported by the robot cards' climbs from here.
from .stop import (FALL_STOP_M, MIN_CLIMB_S, NO_IMPACT_S, RECEDE_STEPS, REST_FRACTION,  # noqa: F401
                   TUMBLE_STOP_M, StopRule)

DRIVES = ("coast", "thesis", "until-stall")
JOINT_MODELS = ("rigid", "servo")
#: Energy may grow without work by at most this fraction of the energy put in, plus :data:`GROWTH_FLOOR_J`.
GROWTH_FRACTION = 0.05
GROWTH_FLOOR_J = 0.01
#: The energy "after the contact transient" is read this long after the end of compression, s.
SETTLED_AFTER_S = 0.01
#: The end of compression must come at least this many steps after the impact step, and the
#: kinetic energy must have changed over them, for the impact to count as resolved. A
#: timestep too long for the contact (about half its time constant or more) puts both in
#: one step: T_after is T_before and the energy after impact is off by the whole loss.
#: One step is the least the measurement needs and all it may ask: with the built-in
#: parameters (0.5 ms steps, a 2 ms contact) compressions last 2-3 steps at 0.3-30 m/s and
#: 1 at 99 m/s (within 4 % of T_a); of the validation study's climbs all last 2-7 steps
#: but three slow ones of its impact part (0.6-0.7 m/s at impact), which last 1.
MIN_COMPRESSION_STEPS = 1
#: Relative change of the kinetic energy below which a compression changed nothing.
UNCHANGED_FRACTION = 1e-9


def simulated_platform(platform: Platform, params: SimulationParameters, drive: str) -> Platform:
    """The platform whose mass matrix the simulation has: wheels plus rotors when the drive is engaged."""
    if motor_model(drive) != "thesis" or params["drive.rotor_inertia_kg_m2"] == 0.0:
        return platform
    return platform.with_drive_rotors(params["drive.rotor_inertia_kg_m2"])


def check_setup(q_rad: Sequence[float], angle_rad: float, speed_m_s: float, drive: str, joints: str,
                slope_friction: float | None) -> np.ndarray:
    """Validate the inputs of a climb; returns q as an array. Raises :class:`InputError`."""
    q = check_inputs(q_rad, as_number("obstacle angle", angle_rad), as_number("speed", speed_m_s))
    if drive not in DRIVES:
        raise InputError(f"drive is {drive!r}; allowed: {', '.join(DRIVES)}")
    if joints not in JOINT_MODELS:
        raise InputError(f"joints is {joints!r}; allowed: {', '.join(JOINT_MODELS)}")
    if slope_friction is not None and not (math.isfinite(slope_friction) and 0.0 <= slope_friction <= 5.0):
        raise InputError(f"slope friction is {slope_friction!r}; it must lie in [0, 5]")
    return q


def simulate_climb(platform: Platform, params: SimulationParameters, q_rad: Sequence[float], angle_rad: float | None,
                   speed_m_s: float | None = None, drive: str = "coast", joints: str = "rigid",
                   slope_friction: float | None = None, keep_recording: bool = True, terrain: str = "slope",
                   terrain_sizes: Mapping[str, float] | None = None, scheduler: Scheduler | None = None,
                   replan_rate_hz: float = 100.0, real_time: bool = True) -> ClimbResult:
    """Simulate one climb (see the module docstring).

    Parameters
    ----------
    platform, params
        The robot and its simulation parameters.
    q_rad
        Joint angles [RE, RS, FS, FE], rad.
    angle_rad
        Slope angle, rad, in (0, pi/2).
    speed_m_s
        Approach speed of a coasting climb, m/s (default: the platform's); the thesis
        protocol reaches its own speed; driving until stall, the speed command is this
        speed on the front wheel radius (default: ``drive.speed_command_rad_s``).
    drive
        ``"coast"``, ``"thesis"`` or ``"until-stall"``.
    joints
        ``"rigid"`` (the impact model's locked joints) or ``"servo"``.
    slope_friction
        Friction coefficient of the slope; ``None`` for the parameters'.
    keep_recording
        Keep the time series in the result.
    terrain, terrain_sizes
        A terrain profile in place of the single slope (:data:`dynamics.terrain_profile.KINDS`)
        and its sizes: ``angle_rad`` is then its first slope's angle (``None`` for a step
        or an arc, whose sizes set the angle of the first contact:
        :func:`dynamics.simulation.terrain_scene.contact_angle`). The impact is analysed
        against the plane of that first contact; ``"slope"`` is today's single slope.
    scheduler, replan_rate_hz
        Servo set-points that change during the climb (servo joints only), re-planned at
        this rate, Hz (:mod:`dynamics.simulation.schedule`); ``None``: the servos hold
        ``q_rad``. The result's ``schedule`` records what it did.
    real_time
        With a schedule: a re-plan slower than its period keeps the previous set-point, as
        on the robot (``True``); ``False`` applies every re-plan, so the climb does not depend
        on how loaded the machine is (what a test of the schedule's physics needs).

    Raises
    ------
    InputError, PoseError
        Bad input, a configuration without a valid contact pose, or one whose links or
        body are in the terrain at the start or meet the slope before the front wheels.
    SimulationError
        The simulation diverged, or the robot never reached the slope; an
        :class:`UnresolvedError` if the timestep does not resolve the impact (see
        :data:`MIN_COMPRESSION_STEPS`).
    """
    t_wall = time.perf_counter()
    speed = platform.speed_m_s if speed_m_s is None else as_number("speed", speed_m_s)
    if terrain not in KINDS:
        raise InputError(f"terrain is {terrain!r}; allowed: {', '.join(KINDS)}")
    if terrain != "slope" or terrain_sizes:
        angle_rad = contact_angle(terrain, terrain_sizes, None if angle_rad is None else
                                  as_number("obstacle angle", angle_rad), platform.parameters["front.wheel.radius_m"])
    q = check_setup(q_rad, angle_rad, speed, drive, joints, slope_friction)
    if scheduler is not None and joints != "servo":
        raise InputError(f"joints is {joints!r} with a set-point schedule; a schedule needs joints servo")
    evaluate(platform, q, angle_rad, speed)  # rejects a configuration without a valid contact pose
    foot = slope_foot_x(platform, q, angle_rad) + start_offset_m(params, drive)
    robot = build_robot(platform, params, Scene(tuple(q), angle_rad, foot, joints, motor_model(drive),
                                                slope_friction, placed_profile(terrain, terrain_sizes, angle_rad,
                                                                               foot)))
    data = _settled(robot, q)
    if drive == "coast":
        _, _, v1, _, _, _ = model_functions(platform.wheels_rolling).impact_numeric(q, platform.vector(), angle_rad,
                                                                                    speed)
        data.qvel[:] = robot.qvel(np.array(v1))
    max_steps = int(math.ceil(params["protocol.max_time_s"] / robot.model.opt.timestep))
    stop = StopRule(robot, drive, foot)
    servo = (servo_deadband(robot) if scheduler is None
             else ScheduledServo(robot, data, scheduler, replan_rate_hz, terrain_of(robot, foot), real_time))
    rec = run(robot, data, max_steps, _controller(platform, params, drive, speed_m_s), stop, servo)
    result = _analyse(robot, rec, foot, time.perf_counter() - t_wall, keep_recording, drive, stop.outcome)
    return result if scheduler is None else dataclasses.replace(result, schedule=servo.log())


def start_offset_m(params: SimulationParameters, drive: str) -> float:
    """How far the front wheels start before the slope, m: ``protocol.coast_gap_m`` coasting
    (the robot is launched at the approach speed), ``drive.start_distance_m`` driven (from rest)."""
    return params["protocol.coast_gap_m"] if drive == "coast" else params["drive.start_distance_m"]


def servo_deadband(robot: SimRobot) -> ServoDeadband | None:
    """The servos' dead zone (``servo.deadband_rad``) during the run; ``None`` without servos or dead zone.
    (The robot settles with the servos' full stiffness.)"""
    width = robot.params["servo.deadband_rad"]
    if not len(robot.servo_actuators) or width == 0.0:
        return None
    joints = robot.model.actuator_trnid[robot.servo_actuators, 0]
    return ServoDeadband(robot.servo_targets, robot.model.jnt_qposadr[joints], width)


def motor_model(drive: str) -> str:
    """The MJCF's drive (:data:`dynamics.simulation.mjcf.DRIVES`) of a protocol: the gearmotors unless coasting."""
    return "coast" if drive == "coast" else "thesis"


def _controller(platform: Platform, params: SimulationParameters, drive: str,
                speed_m_s: float | None) -> SpeedController | None:
    """The wheel speed control of a protocol (none coasting; held at its command until stall)."""
    if drive == "coast":
        return None
    if drive == "thesis":
        return SpeedController(params, len(WHEELS))
    command = (params["drive.speed_command_rad_s"] if speed_m_s is None
               else speed_m_s / platform.parameters["front.wheel.radius_m"])
    return SpeedController(params, len(WHEELS), run_time_s=math.inf, command_rad_s=command)


def _settled(robot: SimRobot, q: np.ndarray) -> mujoco.MjData:
    """The robot at rest at its contact pose, settled on flat ground (:mod:`dynamics.simulation.start`)."""
    _, _, _, g, _, _ = model_functions(robot.platform.wheels_rolling).impact_numeric(
        q, robot.platform.vector(), robot.scene.angle_rad, 1.0)
    q_deg = ", ".join(f"{math.degrees(v):.4g}" for v in robot.scene.q_rad)
    wheels = {robot.model.geom(f"{w}_wheel").id for w in WHEELS}
    return settled_start(robot, robot.qpos(np.array(g)), wheels, lambda part: f"configuration [{q_deg}] puts {part}")


def _analyse(robot: SimRobot, rec: Recording, foot: float, wall_s: float, keep: bool, drive: str,
             outcome: str) -> ClimbResult:
    """Events, energies and the prediction of a recorded climb."""
    forces = events.normal_forces(robot, rec)
    k0 = events.impact_index(forces)
    if k0 is None:
        first = events.other_contacts(robot, rec)
        slope_parts = [c.removesuffix("_slope") for c in first if c.endswith("_slope")]
        if slope_parts:
            # A configuration whose links meet the slope before its wheels cannot do this experiment: bad input.
            q_deg = ", ".join(f"{math.degrees(v):.4g}" for v in robot.scene.q_rad)
            raise PoseError(f"configuration [{q_deg}] meets the slope with {', '.join(slope_parts)} before its "
                            "front wheels")
        raise SimulationError(f"the front wheels never touched the slope within {rec.t[-1]:.2f} s of simulated time")
    radius = robot.platform.parameters["front.wheel.radius_m"]
    window = int(round(events.COMPRESSION_WINDOW * robot.params["contact.time_constant_s"] / rec.dt))
    if robot.scene.terrain is None:
        penetration = events.slope_penetration(rec, robot.scene.angle_rad, foot, radius)
    else:  # an edge or a later piece is not the first contact's plane: the distance to the terrain itself
        penetration = events.profile_penetration(rec, robot.scene.terrain, radius)
    kce = events.compression_end_index(penetration, k0, window)
    check_resolved(robot, rec, k0, kce)
    book = energy_book(robot, rec)
    check_growth(book, rec, k0)
    work = book.drive + book.servo
    k_top = k0 + int(np.argmax(rec.com[k0:, 2]))
    k_settled = min(len(rec) - 1, kce + int(round(SETTLED_AFTER_S / rec.dt)))
    mass = float(robot.model.body_mass.sum())
    gravity = float(np.linalg.norm(robot.model.opt.gravity))
    height = float(rec.com[k_top, 2] - rec.com[0, 2])
    radii = np.array([robot.platform.parameters[f"{w.split('_')[0]}.wheel.radius_m"] for w in WHEELS])
    gap = (events.clearance(rec, robot.scene.angle_rad, foot, radii) if robot.scene.terrain is None
           else events.profile_clearance(rec, robot.scene.terrain, radii))
    landings = events.landings(forces, gap, kce + 1)
    unfinished = outcome == "unfinished"
    return ClimbResult(
        q_deg=tuple(math.degrees(v) for v in robot.scene.q_rad),
        angle_deg=math.degrees(robot.scene.angle_rad),
        drive=drive, outcome=outcome, joints=robot.scene.joints, timestep_s=rec.dt,
        slope_foot_x_m=robot.scene.slope_foot_x_m, slope_friction=robot.scene.slope_friction,
        status="unfinished" if unfinished else "ok",
        speed_m_s=float(rec.qvel[k0, 0]),
        T_before_J=float(rec.kinetic[k0]),
        T_after_J=float(rec.kinetic[kce]),
        E_after_J=float(book.mechanical[kce] - rec.potential[k0] - (work[kce] - work[k0])),
        E_settled_J=float(book.mechanical[k_settled] - rec.potential[k0] - (work[k_settled] - work[k0])),
        prediction=_prediction(robot, rec, k0),
        height_gain_m=height, U_g_J=mass * gravity * height,
        W_f_J=float(book.drive[k_top] - book.drive[kce]), W_f_run_J=float(book.drive[-1]),
        W_servo_J=float(book.servo[k_top] - book.servo[kce]),
        W_c_J=float(book.terrain[k_top] - book.terrain[kce]),
        W_joint_friction_J=float(book.joint_friction[k_top] - book.joint_friction[kce]),
        T_top_J=float(rec.kinetic[k_top]),
        contacts_separated=events.opened_at_impact(forces, k0, kce),
        rear_lift_m=events.lift_m(rec, k0),
        impulses_Ns=events.impulses(forces, k0, kce, rec.dt, events.zero_velocity_fraction(penetration, kce)),
        second_impacts=tuple(SecondImpact(x.wheel, x.surface, float(rec.t[x.index]),
                                          float(-(book.terrain[x.end_index] - book.terrain[x.index])))
                             for x in landings),
        other_contacts=events.other_contacts(robot, rec),
        energy_closure_J=float(np.max(np.abs(book.closure))),
        t_impact_s=float(rec.t[k0]), t_compression_end_s=float(rec.t[kce]), t_top_s=float(rec.t[k_top]),
        duration_s=float(rec.t[-1]), steps=len(rec), wall_s=wall_s,
        recording=rec if keep else None, terrain=robot.scene.terrain,
    )


def check_resolved(robot: AnyRobot, rec: Recording, k0: int, kce: int) -> None:
    """Raise :class:`UnresolvedError` if the compression from step ``k0`` to ``kce`` is too
    short to measure (see :data:`MIN_COMPRESSION_STEPS`)."""
    steps = kce - k0
    before, after = float(rec.kinetic[k0]), float(rec.kinetic[kce])
    unchanged = abs(before - after) <= UNCHANGED_FRACTION * abs(before)
    if steps >= MIN_COMPRESSION_STEPS and not unchanged:
        return
    time_constant = robot.params["contact.time_constant_s"]
    energy = "the kinetic energy did not change" if unchanged else f"T went from {before:.4g} to {after:.4g} J"
    lasted = f"{steps} step{'' if steps == 1 else 's'} of {rec.dt * 1e3:g} ms"
    raise UnresolvedError(
        f"the impact is not resolved: its compression lasted {lasted} (at least {MIN_COMPRESSION_STEPS} needed) "
        f"and {energy}; use a smaller timestep, for example --timestep "
        f"{time_constant / 4:g} (integrator.timestep_s in the simulation parameters; a quarter of "
        f"contact.time_constant_s = {time_constant * 1e3:g} ms)")


def check_growth(book: EnergyBook, rec: Recording, k0: int) -> None:
    """Raise :class:`SimulationError` if the energy grew beyond what the actuators put in."""
    growth = book.mechanical - book.mechanical[0] - book.drive - book.servo
    put_in = rec.kinetic[k0] + np.max(np.abs(book.drive)) + np.max(np.abs(book.servo))
    limit = GROWTH_FRACTION * put_in + GROWTH_FLOOR_J
    worst = int(np.argmax(growth))
    if growth[worst] > limit:
        raise SimulationError(f"simulation diverged: the energy grew by {growth[worst]:.4g} J without work by "
                              f"t = {rec.t[worst]:.4f} s (allowed {limit:.3g} J)")


def _prediction(robot: SimRobot, rec: Recording, k0: int) -> Prediction:
    """The toolkit's indicators for the simulated state at impact (see the module docstring)."""
    q = np.array(robot.scene.q_rad, dtype=float)
    by_coord: dict[int, list[float]] = {}
    for slot in robot.slots:
        if not slot.name.endswith("wheel"):
            by_coord.setdefault(slot.coord, []).append(rec.qpos[k0, slot.qpos])
    for coord, values in by_coord.items():
        q[coord - 3] = float(np.mean(values))
    platform = simulated_platform(robot.platform, robot.params, robot.scene.drive)
    speed = float(rec.qvel[k0, 0])
    free = evaluate(platform.replace(spins_locked=False), q, robot.scene.angle_rad, speed)
    locked = evaluate(platform.replace(spins_locked=True), q, robot.scene.angle_rad, speed)
    matching = free.Ta if robot.scene.drive == "coast" else locked.T_post
    _, rows, _, _, _, _ = model_functions(platform.wheels_rolling).impact_numeric(
        q, platform.vector(), robot.scene.angle_rad, speed)
    lift = np.asarray(rows)[1:] @ free.va
    return Prediction(
        q_deg=tuple(math.degrees(v) for v in q), speed_m_s=speed, T_J=free.T, Ta_J=free.Ta, Ta_com_J=free.Ta_com,
        Ta_ul_J=free.Ta_ul, Ta_locked_J=locked.Ta, T_post_locked_J=locked.T_post,
        matching="Ta (spins free)" if robot.scene.drive == "coast" else "T_post (spins locked)", matching_J=matching,
        active_contacts=free.active_contacts, impulses_Ns=dict(free.impulses_Ns),
        separation_speed_m_s={"front_ground": float(lift[0]), "rear_ground": float(lift[1])},
    )
