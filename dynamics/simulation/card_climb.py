"""One simulated coasting climb of a robot card on a 3-D terrain, beside the 3-D model's T_a.

The robot rests at its contact pose (:func:`dynamics.robot.indicators3d.contact_pose`:
resting on flat ground, settled joints solved) with the slope ``protocol.coast_gap_m``
ahead of the wheel that meets it first; it settles on flat ground (contacts and servos),
then every body is given the model's pre-impact velocity ``v1`` (the approach speed along
+x, wheels rolling, joints at rest) and coasts into the slope with free wheel spins (the
drive disengaged). The energy just after impact is read at the end of the compression of
the wheels the slope meets first (their deepest mean approach into it) and compared with
the 3-D model's T_a with free spins for the same robot, configuration and terrain, at the
speed the simulated robot has at impact. The run then goes on to the highest point of
the climb (``until="top"``, the same ending as the planar climb's:
:mod:`dynamics.simulation.climb`) or stops just after impact (``until="impact"``, enough
for the impact check; the result's status is then ``impact-only``).

A balanced card (``[approach] balanced``: a robot on two wheels held up by its controller)
starts the same way, at the balanced pitch of its contact pose, and coasts into the slope:
the instant of impact needs no controller (a finite wheel torque imparts no impulse). The
simulation has no balance controller, so such a run always stops after the impact window
(``until="impact"``); asking for its top is bad input.

This is the planar climb's protocol for any card. What stays the planar module's own:
the thesis's speed-controlled drive (the gearmotor and its protocol, 5.4) and the
servo-deflected prediction, which are the thesis platform's; the card path coasts and
predicts at the contact pose.
"""

from __future__ import annotations

import dataclasses
import math
import time
from typing import Callable, Mapping

import mujoco
import numpy as np

from ..errors import InputError, PoseError, SimulationError
from ..plausibility import check_speed
from ..robot.card import RobotCard
from ..robot.indicators3d import Indicators3D, evaluate3d
from ..robot.pose import resolve_joints
from ..robot.terrain import Terrain
from . import events
from .card_mjcf import CardScene, check_scene
from .card_result import CardClimbResult, CardPrediction
from ..terrain_profile import TerrainProfile, build
from .card_robot import SURFACES, CardSimRobot, build_card_robot
from .card_schedule import CARD_MIN_RATE_HZ, card_frame, card_profile
from .climb import (FALL_STOP_M, MIN_CLIMB_S, NO_IMPACT_S, RECEDE_STEPS, REST_FRACTION, SETTLED_AFTER_S,
                    TUMBLE_STOP_M, check_growth, check_resolved)
from .energy import energy_book
from .parameters import SimulationParameters
from .schedule import ScheduledServo, Scheduler
from .start import settled_start
from .stepper import CHECK_EVERY, Recording, run
from .stop import rising
from .terrain_scene import contact_angle

JOINT_MODELS = ("rigid", "servo")
UNTIL = ("top", "impact")
#: Status of a run stopped just after the impact window (``until="impact"``).
IMPACT_ONLY = "impact-only"


def coasting_card(card: RobotCard) -> RobotCard:
    """The card as a coasting climb simulates it: wheel spins free at impact (the drive disengaged)."""
    return card.with_convention(spins_locked=False) if card.spins_locked else card


def simulate_card_climb(card: RobotCard, params: SimulationParameters, terrain: Terrain,
                        joints: Mapping[str, float] | None = None, speed_m_s: float | None = None,
                        joint_model: str = "rigid", p: np.ndarray | None = None, slope_friction: float | None = None,
                        until: str | None = None, keep_recording: bool = True, plateau_height_m: float | None = None,
                        scheduler: Scheduler | None = None, replan_rate_hz: float = CARD_MIN_RATE_HZ,
                        real_time: bool = True) -> CardClimbResult:
    """Simulate one coasting climb of a card (see the module docstring).

    Parameters
    ----------
    card
        The robot; its roles say which joints are locked, passive or coupled.
    params
        Simulation parameters (schema ``card``, or a platform's: :mod:`dynamics.simulation.parameters`).
    terrain
        The slope.
    joints
        Given joint values (rad; m for prismatic joints) by joint or group name; the
        card's defaults for the others.
    speed_m_s
        Approach speed, m/s (default: the card's).
    joint_model
        ``"rigid"`` (locked joints welded: the impact model's locks) or ``"servo"``.
    p
        Design parameter values (card order); ``None`` for the card's own.
    slope_friction
        Friction coefficient of the slope; ``None`` for the parameters'.
    until
        ``"top"`` (the highest point of the climb) or ``"impact"`` (just after impact);
        ``None``: ``"top"``, or ``"impact"`` for a balanced card (the only one it takes).
    keep_recording
        Keep the time series in the result.
    plateau_height_m
        The slope ends in a plateau this high, m (a slope under both sides, not yawed);
        ``None``: the slope goes on.
    scheduler, replan_rate_hz, real_time
        A set-point schedule of the servo joints (``joint_model="servo"``), re-planned at
        this rate, Hz (at least :data:`dynamics.simulation.card_schedule.CARD_MIN_RATE_HZ`),
        late re-plans dropped unless ``real_time`` is false
        (:class:`dynamics.simulation.schedule.ScheduledServo`); ``None``: the servos hold
        the contact pose's joints. The result's ``schedule`` records what it did.

    Raises
    ------
    InputError, PoseError
        Bad input (``until="top"`` for a balanced card; with servo joints also a joint
        value outside the card's limits, which the simulated joints keep), a
        configuration without a contact pose, or one whose
        other parts are in the terrain at the start or meet the slope before a wheel.
    SimulationError
        The simulation diverged or no wheel reached the slope; an
        :class:`dynamics.errors.UnresolvedError` if the timestep does not resolve the impact.
    """
    t_wall = time.perf_counter()
    if joint_model not in JOINT_MODELS:
        raise InputError(f"joints is {joint_model!r}; allowed: {', '.join(JOINT_MODELS)}")
    until = resolve_until(card, until)
    if scheduler is not None and joint_model != "servo":
        raise InputError(f"joints is {joint_model!r} with a set-point schedule; a schedule needs joints servo")
    card = coasting_card(card)
    if joint_model == "servo":
        # Servos hold the joints within their travel (MuJoCo's limits): a start beyond it has none.
        resolve_joints(card, joints, within_limits=True)
    speed = card.speed_m_s if speed_m_s is None else check_speed(speed_m_s)
    ind = evaluate3d(card, terrain, joints, speed, p)
    gap = params["protocol.coast_gap_m"]
    # The slope moved ahead by the gap along the travel (+x): n . (x - gap e_x) = d.
    offset = ind.pose.slope_offset_m + gap * float(terrain.normal[0])
    scene = CardScene(tuple(float(c) for c in ind.pose.config), terrain, offset, joint_model,
                      None if p is None else tuple(float(v) for v in p), slope_friction,
                      plateau_profile(terrain, offset, plateau_height_m, card))
    check_scene(card, scene)
    robot = build_card_robot(card, params, scene)
    data = _settled(robot)
    data.qvel[:] = robot.qvel(ind.pose.config, ind.v1)
    max_steps = int(math.ceil(params["protocol.max_time_s"] / robot.model.opt.timestep))
    servo = None if scheduler is None else ScheduledServo(robot, data, scheduler, replan_rate_hz, card_profile(robot),
                                                          real_time, card_frame(robot, data))
    rec = run(robot, data, max_steps, None, _stop_rule(robot, until), servo)
    result = _analyse(robot, rec, ind, until, time.perf_counter() - t_wall, keep_recording)
    return result if servo is None else dataclasses.replace(result, schedule=servo.log())


def plateau_profile(terrain: Terrain, offset_m: float, height_m: float | None,
                    card: RobotCard) -> TerrainProfile | None:
    """The slope ``n . x = offset`` ending in a plateau ``height_m`` high, m, as a profile; ``None`` without a height.

    Raises
    ------
    InputError
        A yawed or one-sided slope, or a plateau so low that a front wheel would meet its
        edge before the slope (:func:`dynamics.simulation.terrain_scene.contact_angle`).
    """
    if height_m is None:
        return None
    if not terrain.symmetric:
        raise InputError(f"a plateau takes a slope under both sides, not yawed; got the {terrain.describe()}")
    radius = max(w.radius_m for w in card.wheels)
    contact_angle("plateau", {"height_m": height_m}, terrain.angle_rad, radius)  # checks the height
    # The plane n . x = d, n = (-sin a, 0, cos a), meets the ground at x = -d / sin a.
    return build("plateau", {"angle_rad": terrain.angle_rad, "height_m": height_m,
                             "foot_x_m": -offset_m / math.sin(terrain.angle_rad)})


def resolve_until(card: RobotCard, until: str | None) -> str:
    """The ending of a run: ``until`` checked, or its default (``"impact"`` for a balanced card,
    ``"top"`` otherwise). Raises :class:`InputError`."""
    if until is None:
        return "impact" if card.balanced else "top"
    if until not in UNTIL:
        raise InputError(f"until is {until!r}; allowed: {', '.join(UNTIL)}")
    if until == "top" and card.balanced:
        raise InputError(f"until is 'top' for {card.name!r}, a balanced card ([approach] balanced); allowed: impact "
                         "(the simulation has no balance controller: a robot on two wheels is simulated through "
                         "its impact and stopped after it)")
    return until


def _settled(robot: CardSimRobot) -> mujoco.MjData:
    """The robot at rest at its contact pose, settled on flat ground (:mod:`dynamics.simulation.start`;
    a balanced robot, unstable at rest, for its contacts' few tens of milliseconds only)."""
    wheels = {robot.wheel_geom(w) for w in robot.wheel_names}
    return settled_start(robot, robot.qpos(np.asarray(robot.scene.config)), wheels,
                         lambda part: f"the configuration puts {part} of {robot.card.name!r}",
                         contacts_only=robot.card.balanced)


def _horizontal_uphill(terrain: Terrain) -> np.ndarray:
    return np.array([math.cos(terrain.yaw_rad), math.sin(terrain.yaw_rad), 0.0])


def _window_steps(robot: CardSimRobot, dt: float) -> int:
    return int(round(events.COMPRESSION_WINDOW * robot.params["contact.time_constant_s"] / dt))


def _stop_rule(robot: CardSimRobot, until: str) -> Callable[[Recording, int], bool]:
    """When a run has passed its highest point, come to rest, or reached no slope (checked every few steps)."""
    state: dict[str, float | None] = {"impact": None}
    uphill = _horizontal_uphill(robot.scene.terrain)

    def stop(rec: Recording, k: int) -> bool:
        if state["impact"] is None:
            recent = rec.sensordata[max(0, k - CHECK_EVERY) : k + 1]
            if np.abs(recent[:, robot.force_index[:, 1]]).max(initial=0.0) > events.FORCE_ZERO_N:
                state["impact"] = float(rec.t[k])
                return False
            # Another part of the robot reached the slope first, or nothing did in time.
            return bool(recent[:, robot.touch_index[:, 1]].max(initial=0.0) > 0.0 or rec.t[k] > NO_IMPACT_S)
        impact = state["impact"]
        if until == "impact":
            return bool(rec.t[k] > impact + (_window_steps(robot, rec.dt) + 2) * rec.dt + SETTLED_AFTER_S)
        if rec.t[k] < impact + MIN_CLIMB_S:
            return False
        z = rec.com[: k + 1, 2]
        impact_k = int(np.searchsorted(rec.t[: k + 1], impact))
        below = z[impact_k:].max() - z[k]
        back = k - RECEDE_STEPS
        receding = back >= impact_k and float(rec.com[k] @ uphill) < float(rec.com[back] @ uphill)
        # As the planar climb: at rest only once the centre of mass no longer rises (dynamics.simulation.stop).
        at_rest = rec.kinetic[k] < REST_FRACTION * rec.kinetic[impact_k] and not rising(rec, impact_k, k)
        return bool((below > FALL_STOP_M and receding) or below > TUMBLE_STOP_M or at_rest)

    return stop


def normal_forces(robot: CardSimRobot, rec: Recording) -> np.ndarray:
    """Normal contact force of each wheel on each surface, N, shape (n, nw, 2)."""
    normals = np.array([[0.0, 0.0, 1.0], robot.scene.terrain.normal])
    return np.abs(np.einsum("nwsk,sk->nws", rec.sensordata[:, robot.force_index], normals))


def slope_penetration(robot: CardSimRobot, rec: Recording, wheels: tuple[str, ...]) -> np.ndarray:
    """Mean penetration of ``wheels`` into the slope plane (their tyres' deepest points), m, shape (n,)."""
    index = robot.distance_index[[robot.wheel_names.index(w) for w in wheels]]
    return -rec.sensordata[:, index].mean(axis=1)


def other_contacts(robot: CardSimRobot, rec: Recording) -> tuple[str, ...]:
    """``<geom>_<surface>`` of robot geoms other than wheels that touched the terrain."""
    touched = rec.sensordata[:, robot.touch_index].max(axis=0, initial=0.0) > 0.0
    return tuple(f"{g}_{s}" for i, g in enumerate(robot.other_geoms) for j, s in enumerate(SURFACES) if touched[i, j])


def _analyse(robot: CardSimRobot, rec: Recording, ind: Indicators3D, until: str, wall_s: float,
             keep: bool) -> CardClimbResult:
    """Events, energies and the prediction of a recorded climb."""
    forces = normal_forces(robot, rec)
    on_slope = np.flatnonzero(forces[:, :, 1].max(axis=1) > events.FORCE_ZERO_N)
    if not len(on_slope):
        slope_parts = [c.removesuffix("_slope") for c in other_contacts(robot, rec) if c.endswith("_slope")]
        if slope_parts:
            raise PoseError(f"the configuration of {robot.card.name!r} meets the slope with {', '.join(slope_parts)} "
                            "before its wheels")
        raise SimulationError(f"no wheel of {robot.card.name!r} touched the slope within {rec.t[-1]:.2f} s of "
                              "simulated time")
    k0 = int(on_slope[0])
    kce = events.compression_end_index(slope_penetration(robot, rec, ind.pose.touching), k0,
                                       _window_steps(robot, rec.dt))
    check_resolved(robot, rec, k0, kce)
    book = energy_book(robot, rec)
    check_growth(book, rec, k0)
    k_top = k0 + int(np.argmax(rec.com[k0:, 2]))
    k_settled = min(len(rec) - 1, kce + int(round(SETTLED_AFTER_S / rec.dt)))
    mass = float(robot.model.body_mass.sum())
    gravity = float(np.linalg.norm(robot.model.opt.gravity))
    height = float(rec.com[k_top, 2] - rec.com[0, 2])
    servo = book.servo
    speed = float(rec.qvel[k0, 0])
    prediction = _prediction(ind, speed)
    E_after = float(book.mechanical[kce] - rec.potential[k0] - (servo[kce] - servo[k0]))
    unfinished = until == "top" and rec.t[-1] >= robot.params["protocol.max_time_s"] - 2 * rec.dt
    card = robot.card
    return CardClimbResult(
        robot=card.name, terrain=robot.scene.terrain,
        joints_deg={n: v if card.urdf.joints[n].kind == "prismatic" else math.degrees(v)
                    for n, v in ind.pose.joints.items()},
        roles={n: j.role for n, j in card.joints.items() if j.role in ("locked", "passive")},
        joint_model=robot.scene.joints, timestep_s=rec.dt, slope_offset_m=robot.scene.slope_offset_m,
        status=IMPACT_ONLY if until == "impact" else "unfinished" if unfinished else "ok",
        T_before_J=float(rec.kinetic[k0]), T_after_J=float(rec.kinetic[kce]), E_after_J=E_after,
        E_settled_J=float(book.mechanical[k_settled] - rec.potential[k0] - (servo[k_settled] - servo[k0])),
        error=E_after / prediction.Ta_J - 1.0, prediction=prediction,
        slope_wheels=tuple(w for i, w in enumerate(robot.wheel_names) if forces[kce, i, 1] > events.FORCE_ZERO_N),
        height_gain_m=height, U_g_J=mass * gravity * height, T_top_J=float(rec.kinetic[k_top]),
        other_contacts=other_contacts(robot, rec), energy_closure_J=float(np.max(np.abs(book.closure))),
        t_impact_s=float(rec.t[k0]), t_compression_end_s=float(rec.t[kce]), t_top_s=float(rec.t[k_top]),
        duration_s=float(rec.t[-1]), steps=len(rec), wall_s=wall_s, scene=robot.scene,
        recording=rec if keep else None,
    )


def _prediction(ind: Indicators3D, speed_m_s: float) -> CardPrediction:
    """The model's indicators at the simulated speed at impact (every energy scales with its square)."""
    if not (math.isfinite(speed_m_s) and speed_m_s > 0.0):
        raise SimulationError(f"the robot met the slope at a forward speed of {speed_m_s:g} m/s")
    scale = (speed_m_s / ind.speed_m_s) ** 2
    return CardPrediction(speed_m_s, scale * ind.T, scale * ind.Ta, scale * ind.Tc, scale * ind.Ta_com,
                          scale * ind.Ta_ul, scale * ind.T_post, ind.pose.touching, ind.active_contacts)


def time_series(robot: CardSimRobot, result: CardClimbResult) -> dict[str, np.ndarray]:
    """Named columns of a climb's recording, each shape (n,): time ``t_s``; centre of mass
    ``com_x_m, com_y_m, com_z_m``; kinetic energy, potential energy gained since the start
    and their sum ``T_J, U_J, E_J``; the bookkeeping's error ``closure_J``; the normal
    contact force of each wheel on each surface ``N_<wheel>_<surface>_N``; SI units."""
    rec = result.recording
    if rec is None:
        raise ValueError("the climb was simulated without keeping its recording")
    book = energy_book(robot, rec)
    columns = {"t_s": rec.t, "com_x_m": rec.com[:, 0], "com_y_m": rec.com[:, 1], "com_z_m": rec.com[:, 2],
               "T_J": rec.kinetic, "U_J": rec.potential - rec.potential[0],
               "E_J": book.mechanical - book.mechanical[0] + rec.kinetic[0], "closure_J": book.closure}
    forces = normal_forces(robot, rec)
    for i, wheel in enumerate(robot.wheel_names):
        for j, surface in enumerate(SURFACES):
            columns[f"N_{wheel}_{surface}_N"] = forces[:, i, j]
    return columns
