"""The robot's motion to its next impact with its servos acting: the planar multibody dynamics.

:func:`dynamics.impact_prediction.predict_impact` carries the state now to the impact
kinematically: the pose with the wheels on their supports, the velocity projected onto the
motions they allow, the joints' rates a linear servo's free response. A joint turning at a few
rad/s a few milliseconds before the impact is driven by its servo (its target, the stiffness's
pull on the deflection, the torque limit), held by its gear friction and pushed by the body's
motion; and a wheel may leave its support on the way. :func:`approach` integrates the planar
model's equations of motion (:mod:`dynamics.model`: its mass matrix, Coriolis and centrifugal
terms and gravity) from the state now until the impacting wheel reaches its contact, with

- the simulation's servo law on each joint coordinate (:class:`ServoDrive`, every number one of
  the simulation parameters): ``clip(k dz(target - q) - c q', -tau_max, tau_max)`` with the dead
  zone ``dz``, the target moving towards the set-point at the no-load speed, the rotors'
  reflected inertia added to the joint's own and the gear friction a dry friction torque;
- the wheels' contacts unilateral, rigid and rolling with Coulomb friction (``contact.friction``);
  the wheels spin free (a coasting robot).

The time stepping is Moreau's, semi-implicit at the velocity level (steps of at most
:data:`STEP_S`, and at least :data:`MIN_STEPS` to the impact): the free velocity under gravity,
the Coriolis terms and the servos' torques,
then the impulses of the contacts (normal, friction) and of the joints' friction, solved
together (:mod:`dynamics.step_impulses`); the coordinates then move with the new velocity.
:func:`approach_impact` gives the state at the impact and its energy after it under the
servo model (:func:`dynamics.joint_impact.joint_impact`), as
:func:`~dynamics.impact_prediction.predict_impact` does.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from typing import Any, Sequence

import casadi as ca
import numpy as np

from .buffered import BufferedFunction
from .impact_flight import AIRBORNE_M, GRAVITY_M_S2, WHEELS, arc_pieces, line_pieces, nearest_floats, reach_test
from .impact_prediction import NextImpact, PredictedImpact
from .instant_indicators import WheelContact, contact_row, instant_indicators
from .joint_impact import PREDICTION_MODELS, SERVO_CLASS, SIDES, joint_impact
from .model import JOINT_COORDS, N_COORDS, generalized_forces, kinematics, mass_matrix
from .platform import JOINTS, PARAMETER_NAMES, Platform
from .step_impulses import step_impulses, step_rows
from .terrain_profile import TerrainProfile

#: Longest time step of the integration, s (the servos' period is about 0.1 s, a joint's
#: damping time a few tens of ms: a millisecond resolves both).
STEP_S = 1e-3
#: Steps at least over the time left to the impact: an impact a few milliseconds ahead is
#: resolved in finer steps (a joint's rate may change by hundreds of rad/s^2 where a wheel leaves the
#: terrain, and the state at the impact is all the prediction keeps).
MIN_STEPS = 8
#: A wheel within this of the terrain at the impact rests on it (the contact check's), m.
TOUCH_M = 1e-4
#: A wheel that left the terrain has landed within this of it, m (a step may close a gap exactly).
LANDED_M = 1e-6


@dataclasses.dataclass(frozen=True)
class ServoDrive:
    """The simulation's position servos on the lumped planar joints [RE, RS, FS, FE] (both sides' each).

    Attributes
    ----------
    stiffness_N_m_rad, damping_N_m_s, torque_N_m
        Stiffness, back-EMF damping and torque limit, shape (4,) each.
    friction_N_m
        The gears' dry friction torque (the simulation's ``frictionloss``), N m, (4,).
    armature_kg_m2
        The rotors' reflected inertia, kg m^2, (4,).
    deadband_rad
        The dead zone within which a servo drops its drive, rad.
    speed_rad_s
        The no-load speed the servo targets move towards their set-point at, rad/s.
    """

    stiffness_N_m_rad: np.ndarray
    damping_N_m_s: np.ndarray
    torque_N_m: np.ndarray
    friction_N_m: np.ndarray
    armature_kg_m2: np.ndarray
    deadband_rad: float
    speed_rad_s: float

    def with_rotors(self, M: np.ndarray) -> np.ndarray:
        """The mass matrix ``M`` (9, 9) with the rotors' reflected inertia on the joint coordinates (a copy)."""
        out = M.copy()
        joints = list(JOINT_COORDS)
        out[joints, joints] += self.armature_kg_m2
        return out

    def torque(self, target: np.ndarray, q: np.ndarray, qdot: np.ndarray) -> np.ndarray:
        """The servos' torques (N m, (4,)) at joints ``q`` (rad) turning at ``qdot`` (rad/s) towards ``target``."""
        error = target - q
        error = np.sign(error) * np.maximum(np.abs(error) - self.deadband_rad, 0.0)
        return np.clip(self.stiffness_N_m_rad * error - self.damping_N_m_s * qdot, -self.torque_N_m, self.torque_N_m)


@dataclasses.dataclass(frozen=True)
class ApproachModel:
    """What :func:`approach` needs of the simulation parameters: the servos (:class:`ServoDrive`) and the
    wheels' Coulomb friction coefficient on the terrain (``contact.friction``)."""

    drive: ServoDrive
    friction: float


def approach_model(params: Any) -> ApproachModel:
    """:class:`ApproachModel` of the simulation parameters ``params``."""
    return ApproachModel(servo_drive(params), float(params["contact.friction"]))


def servo_drive(params: Any) -> ServoDrive:
    """:class:`ServoDrive` of the simulation parameters ``params`` (``SIDES`` servos per joint coordinate)."""
    def each(name: str) -> np.ndarray:
        return np.array([SIDES * params[f"servo.{SERVO_CLASS[j]}_{name}"] for j in JOINTS])

    speed = params["servo.no_load_speed_rad_s"]
    torque = each("torque_N_m")
    return ServoDrive(each("stiffness_N_m_rad"), torque / speed, torque, params["servo.gear_friction_fraction"] * torque,
                      each("rotor_inertia_kg_m2"), params["servo.deadband_rad"], speed)


@functools.lru_cache(maxsize=1)
def _dynamics() -> BufferedFunction:
    """``f(g, g', p) -> (M[9x9], h[9], wheels[2x2], J_rear[2x9], J_front[2x9])``: the mass matrix
    (:func:`dynamics.model.mass_matrix`), the generalised force of gravity and of the velocity terms
    (``M g'' = h + Q``, :func:`dynamics.model.generalized_forces`), the wheel centres and their Jacobians.
    """
    g, gd, p = ca.SX.sym("g", N_COORDS), ca.SX.sym("gd", N_COORDS), ca.SX.sym("p", len(PARAMETER_NAMES))
    kin = kinematics(g, p)
    M, h = mass_matrix(g, p), generalized_forces(g, gd, p, GRAVITY_M_S2)
    wheels = ca.horzcat(kin.points["rear_wheel"], kin.points["front_wheel"])
    jac = [ca.jacobian(kin.points[f"{w}_wheel"], g) for w in WHEELS]
    # The parts' Jacobians are made once for M and once for h: common subexpressions merge them.
    return BufferedFunction(ca.Function("approach", [g, gd, p], [ca.densify(o) for o in (M, h, wheels, *jac)],
                                        {"cse": True}))


def prepare() -> None:
    """Build the cached CasADi Function now (a policy's construction pays for it, not a re-plan)."""
    _dynamics()(np.zeros(N_COORDS), np.zeros(N_COORDS), np.zeros(len(PARAMETER_NAMES)))


@dataclasses.dataclass(frozen=True)
class Approach:
    """The state the integration reaches the impact with.

    Attributes
    ----------
    g, v
        Coordinates and velocities (9,) when the impacting wheel reaches its contact.
    time_s
        Time from now to then, s.
    gaps_m, normals
        Each wheel's distance from the terrain's nearest piece then (rear, front), m, and that piece's
        outward normal, (2, 2) columns rear, front.
    airborne
        Whether each wheel (rear, front) left the terrain on the way.
    """

    g: np.ndarray
    v: np.ndarray
    time_s: float
    gaps_m: tuple[float, float]
    normals: np.ndarray
    airborne: tuple[bool, bool]


def approach(platform: Platform, g: Sequence[float], v: Sequence[float], impact: NextImpact, terrain: TerrainProfile,
             drive: ServoDrive, targets_rad: Sequence[float], setpoint_rad: Sequence[float], horizon_s: float,
             friction: float) -> Approach | None:
    """The motion from ``(g, v)`` (9,) until ``impact``'s wheel reaches its contact (module docstring), the
    servos' targets ``targets_rad`` (4,) moving towards ``setpoint_rad`` (4,); ``None`` if it does not
    within ``horizon_s`` (s) or a wheel that left the terrain lands first (an impact of its own). ``friction``
    is the wheels' Coulomb coefficient."""
    p = platform.vector()
    g, v = np.array(g, dtype=float), np.array(v, dtype=float)
    target, setpoint = np.array(targets_rad, dtype=float), np.asarray(setpoint_rad, dtype=float)
    hit = WHEELS.index(impact.wheel)
    radii = [platform.parameters[f"{w}.wheel.radius_m"] for w in WHEELS]
    reached = reach_test(impact.contact, radii[hit])
    lines, arcs = line_pieces(terrain), arc_pieces(terrain)
    fine = min(STEP_S, max(impact.time_left_s, 1e-4) / MIN_STEPS)
    airborne, warm = [False, False], {}
    f = _dynamics()
    # The last step's start: g, v, targets, its evaluation, depth, nearest terrain, impulse states, time, step.
    before = None
    t = 0.0
    while True:
        # Fine steps over twice the time the impact is predicted in, ordinary ones beyond: an impact
        # that comes later than predicted costs a few more steps, not hundreds (a re-plan's budget).
        dt = fine if t < 2.0 * impact.time_left_s else STEP_S
        evaluated = f(g, v, p)
        centres = evaluated[2]
        depth = reached(float(centres[0, hit]), float(centres[1, hit]))
        near = [nearest_floats(lines, arcs, float(centres[0, i]), float(centres[1, i]), radii[i]) for i in range(2)]
        if depth <= 0.0:
            if before is not None and before[4] > depth:
                # The contact is met within the last step: that step again, as far as the linear estimate of
                # the distance's zero (a joint's rate changes by tens of rad/s^2 where a wheel leaves the terrain).
                fraction = before[4] / (before[4] - depth)
                g, v, _ = _advance(drive, before[3], before[5], before[0], before[1], before[2], setpoint,
                                   fraction * before[8], radii, friction, dict(before[6]))
                t = before[7] + fraction * before[8]
            evaluated = f(g, v, p)
            centres = evaluated[2]
            near = [nearest_floats(lines, arcs, float(centres[0, i]), float(centres[1, i]), radii[i]) for i in range(2)]
            # The impacting wheel's rest: its support (the new contact's line is as near now: the impact's).
            rest = list(near)
            rest[hit] = (math.inf, 0.0, 1.0) if airborne[hit] else (0.0, *impact.contact.support_normal)
            v = _settled(drive, evaluated, rest, v, radii, friction)
            return Approach(g, v, t, (near[0][0], near[1][0]),
                            np.array([[near[0][1], near[1][1]], [near[0][2], near[1][2]]]), tuple(airborne))
        if t >= horizon_s * (1.0 - 1e-12):
            return None
        for i in range(2):
            if airborne[i] and near[i][0] <= LANDED_M:
                return None  # a landing: not this impact
            airborne[i] = airborne[i] or near[i][0] > AIRBORNE_M
        before = (g, v, target, evaluated, depth, near, dict(warm), t, dt)
        g, v, target = _advance(drive, evaluated, near, g, v, target, setpoint, dt, radii, friction, warm)
        t += dt


def _settled(drive: ServoDrive, evaluated: tuple, near: list[tuple], v: np.ndarray, radii: Sequence[float],
             friction: float) -> np.ndarray:
    """``v`` made consistent with the contacts at the pose it is reached at: a step's impulses keep the
    contacts at the pose the step starts from, the pose it ends at has turned (a milliradian of pitch: the
    resting wheels' normal velocities a millimetre per second off, which the impact's energy feels). The
    impulses of the contacts alone (the joints' friction has no time), the least change of ``v`` in the
    kinetic energy's metric."""
    M, _, _, J_rear, J_front = evaluated
    M = drive.with_rotors(M)
    rows, kinds = step_rows(near, radii, (J_rear, J_front), STEP_S, None)
    return step_impulses(M, v, rows, kinds, friction, {})


def _advance(drive: ServoDrive, evaluated: tuple, near: list[tuple], g: np.ndarray, v: np.ndarray, target: np.ndarray,
             setpoint: np.ndarray, dt: float, radii: Sequence[float], friction: float,
             warm: dict) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One step of ``dt`` (s) from ``(g, v)`` with the servos' ``target`` (module docstring): the new
    coordinates, velocities and targets. ``evaluated``: :func:`_dynamics` at ``(g, v)``; ``near``: each
    wheel's nearest terrain (:func:`dynamics.impact_flight.nearest_floats`); ``warm``: the impulses' states."""
    joints = list(JOINT_COORDS)
    M, h, _, J_rear, J_front = evaluated
    M = drive.with_rotors(M)
    # The targets move first, then the servos act on them (the simulation's order, ScheduledServo.command).
    target = target + np.clip(setpoint - target, -drive.speed_rad_s * dt, drive.speed_rad_s * dt)
    force = h.copy()
    force[joints] += drive.torque(target, g[joints], v[joints])
    rows, kinds = step_rows(near, radii, (J_rear, J_front), dt, drive.friction_N_m * dt)
    solved = np.linalg.solve(M, np.column_stack([force, rows.T]))  # one factorisation for both
    v_free = v + dt * solved[:, 0]
    v = step_impulses(M, v_free, rows, kinds, friction, warm, solved[:, 1:])
    return g + dt * v, v, target


def approach_impact(platform: Platform, g: Sequence[float], v: Sequence[float], impact: NextImpact,
                    terrain: TerrainProfile, model: ApproachModel, targets_rad: Sequence[float],
                    setpoint_rad: Sequence[float], joints: str = "servo",
                    friction_impulse_N_m_s: Sequence[float] | None = None) -> PredictedImpact | None:
    """The state :func:`approach` reaches ``impact`` with (within twice the time left, and 20 ms; ``model``
    the servos' and the wheels' friction) and its energy after the impact under the joint model ``joints``
    (``"servo"``: the joints free with their rotors, ``friction_impulse_N_m_s`` (4,), N m s, their gear
    friction's bound over it; ``"locked"``: T_a); ``None`` where :func:`approach` gives none.

    The contacts: the new one (the contact's normal; an edge's from the edge to the wheel centre), the
    impacting wheel's support (unless it left the terrain), and the other wheel's nearest piece if it lies
    within :data:`TOUCH_M`.
    """
    reached = approach(platform, g, v, impact, terrain, model.drive, targets_rad, setpoint_rad,
                       2.0 * impact.time_left_s + 0.02, model.friction)
    if reached is None:
        return None
    hit = WHEELS.index(impact.wheel)
    other = WHEELS[1 - hit]
    M, _, centres, J_rear, J_front = _dynamics()(reached.g, reached.v, platform.vector())
    normal = np.asarray(impact.contact.normal, dtype=float)
    if impact.contact.edge:
        d = centres[:, hit] - np.asarray(impact.contact.point_m, dtype=float)
        normal = d / float(np.linalg.norm(d))
    contacts = [WheelContact(f"{impact.wheel}_new", impact.wheel, tuple(float(x) for x in normal), new=True)]
    if not reached.airborne[hit]:
        contacts.append(WheelContact(f"{impact.wheel}_support", impact.wheel, tuple(impact.contact.support_normal)))
    if reached.gaps_m[1 - hit] <= TOUCH_M:
        contacts.append(WheelContact(f"{other}_support", other, tuple(float(x) for x in reached.normals[:, 1 - hit])))
    jac = {"rear": J_rear, "front": J_front}
    indicators = instant_indicators(platform, reached.g, reached.v, contacts, spins_locked=False, evaluated=(M, jac))
    if joints == "locked":
        after = indicators.Ta
    else:
        rows = np.array([contact_row(jac, c) for c in contacts])
        after = joint_impact(M, rows[:1], rows[1:], reached.v, PREDICTION_MODELS[joints], model.drive.armature_kg_m2,
                             friction_impulse_N_m_s)[0]
    return PredictedImpact(reached.g, reached.v, tuple(contacts), indicators, joints, after)
