"""The next impact of a rolling robot, predicted from its state now: when, where, and its T_a.

A robot rolling on a terrain profile (:mod:`dynamics.terrain_profile`) meets its next
impact where one of its wheels reaches the profile's *next contact ahead* (a concave
corner between two lines, or a step's edge): the rear wheels reaching a slope's foot, the
front wheels reaching a second slope, a wheel meeting a step's edge. From the planar
state ``(g, v)`` now (:mod:`dynamics.model` coordinates) this module predicts, for a joint
configuration ``q`` the robot would hold by then:

- *which* impact comes first and *when*: the wheel whose contact centre lies ahead, at the
  horizontal speed its centre has now (the time left, s);
- *where*: the pose ``(x, z, pitch)`` with the impacting wheel's centre at the contact
  centre and the other wheel resting on the piece under it (Newton on three equations);
- *how fast*: the velocity now projected (mass-matrix orthogonally, joints locked) onto the
  motions the two resting contacts allow at that pose, scaled to the kinetic energy now
  less the potential energy the rise costs (rolling losses neglected), plus, if the joints
  are given rates at the impact, the least-energy motion that turns them so with the resting
  contacts kept (:func:`joint_motion`; its energy taken from the same budget);
- its *T_a*: :func:`dynamics.instant_indicators.instant_indicators` of that state with the
  new contact's normal (the impact) and the two resting contacts (unilateral);
- its *energy after the impact* under a joint model (:data:`dynamics.joint_impact.PREDICTION_MODELS`):
  ``"locked"``, T_a itself (rigid joints); ``"servo"``, the joints free over the impulse carrying
  their servos' reflected rotor inertia (:func:`dynamics.joint_impact.joint_impact`'s
  ``"free-rotor"``; the inertias are the simulation parameters', :func:`~dynamics.joint_impact.servo_armature_kg_m2`,
  and, given their bound, the servos' gear friction over the contact's time,
  :func:`~dynamics.joint_impact.servo_friction_impulse_N_m_s`),
  the model of servo-jointed impacts (``results/scheduling/impact_models.md``).

Limits: the speed now is taken as the mean speed to the impact (the time left is an
estimate; gravity slows a robot going up), a wheel resting on a piece shorter than
the motion to the impact is not followed across it beyond three piece changes, and,
without ``fly``, the other wheel is put on its support even when it is off it now (front
wheels flying over a slope's top: the pose, and so the rise and T, are then those of a
robot resting there). With ``fly`` (:func:`next_impact`; the impact-ahead policy's default)
the motion to the impact is followed where a wheel may leave the terrain
(:mod:`dynamics.impact_flight`: a rigid body, its joints locked at their angles now): the
impact is predicted with the wheel in the air (the flight's pitch and velocity), or the
wheel's landing is the impact predicted, or none lies within :data:`FLIGHT_HORIZON_S`.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from typing import Sequence

import casadi as ca
import numpy as np

from .buffered import BufferedFunction
from .errors import ImpactError, InputError
from .indicators import admissible_energy, kinetic_energy, lock_rows
from .instant_indicators import InstantIndicators, WheelContact, contact_row, instant_indicators, state_functions
from .impact_flight import GRAVITY_M_S2, WHEELS, Body, Flight, crest_ahead, follow
from .joint_impact import PREDICTION_MODELS, joint_impact
from .model import JOINT_COORDS, N_COORDS, vehicle_com, wheel_centres
from .platform import PARAMETER_NAMES, Platform
from .terrain_profile import Contact, Piece, TerrainProfile, normal_of

#: A contact whose centre lies less than this ahead of the wheel's is taken as already made, m.
AHEAD_M = 1e-3
#: The longest flight followed to an impact or a landing, s.
FLIGHT_HORIZON_S = 0.3
#: Newton iterations and tolerance of the pose solve (m, rad).
NEWTON_STEPS, NEWTON_TOL = 30, 1e-10


@dataclasses.dataclass(frozen=True)
class NextImpact:
    """The impact ahead of a state.

    Attributes
    ----------
    wheel
        ``"rear"`` or ``"front"``: the wheel pair that meets the contact.
    contact
        The terrain's contact (:class:`dynamics.terrain_profile.Contact`).
    time_left_s
        Estimated time to the impact at the wheel centre's horizontal speed now, s (or, with
        ``flight``, the flight's time to it).
    flight
        The robot's motion to the impact where a wheel may leave the terrain on the way
        (:func:`dynamics.impact_flight.follow`); ``None``: both wheels kept on their supports.
    landing
        Whether the impact is a wheel that left the terrain landing (``contact``: where it meets it).
    """

    wheel: str
    contact: Contact
    time_left_s: float
    flight: Flight | None = None
    landing: bool = False


@dataclasses.dataclass(frozen=True)
class PredictedImpact:
    """The predicted state at an impact and its indicators.

    Attributes
    ----------
    g, v
        Predicted coordinates and velocities just before the impact, shape (9,) each.
    contacts
        The new contact, then the two resting ones.
    indicators
        :func:`~dynamics.instant_indicators.instant_indicators` of that state (``Ta``, J).
    joints
        The joint model of :attr:`energy_after_J` (:data:`dynamics.joint_impact.PREDICTION_MODELS`).
    energy_after_J
        Predicted kinetic energy after the impact under ``joints``, J (``"locked"``: ``Ta``).
    """

    g: np.ndarray
    v: np.ndarray
    contacts: tuple[WheelContact, ...]
    indicators: InstantIndicators
    joints: str
    energy_after_J: float

    @property
    def Ta(self) -> float:
        """Predicted admissible kinetic energy of the impact, J."""
        return self.indicators.Ta


@functools.lru_cache(maxsize=1)
def _function() -> BufferedFunction:
    """``f(g, p) -> (wheels[2x2], com[2], M[9x9], J_rear[2x9], J_front[2x9])`` in one call, through
    numpy buffers (:class:`dynamics.buffered.BufferedFunction`: an ordinary CasADi call's conversions
    cost about a hundred times these small expressions' evaluation)."""
    g = ca.SX.sym("g", N_COORDS)
    p = ca.SX.sym("p", len(PARAMETER_NAMES))
    outputs = [wheel_centres(g, p), vehicle_com(g, p), *state_functions()(g, p)]
    return BufferedFunction(ca.Function("points", [g, p], [ca.densify(o) for o in outputs]))


def _evaluate(g: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, dict[str, np.ndarray]]:
    """Wheel centres (2, 2), COM (2,), mass matrix (9, 9) and wheel-centre Jacobians (2, 9) by wheel."""
    wheels, com, M, J_rear, J_front = _function()(g, p)
    return wheels, com.ravel(), M, {"rear": J_rear, "front": J_front}


def prepare() -> None:
    """Build the cached CasADi Function of the prediction and this thread's buffers now (a policy's
    construction, not its first re-plan, then pays the few tens of ms it takes)."""
    _function()(np.zeros(N_COORDS), np.zeros(len(PARAMETER_NAMES)))


def joint_inertias(platform: Platform, g: Sequence[float]) -> np.ndarray:
    """Each joint's own inertia [RE, RS, FS, FE] at coordinates ``g`` (9,): the joint block's diagonal
    of the planar mass matrix, kg m^2, (4,)."""
    M = _evaluate(np.asarray(g, dtype=float), platform.vector())[2]
    return np.diag(M)[list(JOINT_COORDS)].copy()


def radii(platform: Platform) -> dict[str, float]:
    """Wheel radius of each pair, m."""
    return {w: platform.parameters[f"{w}.wheel.radius_m"] for w in WHEELS}


def next_impact(platform: Platform, g: Sequence[float], v: Sequence[float],
                terrain: TerrainProfile, fly: bool = False) -> NextImpact | None:
    """The first impact ahead of state ``(g, v)`` on ``terrain``; ``None`` if no wheel
    moving forward has a contact ahead.

    With ``fly``, where a wheel is off the terrain now or a convex crest lies within reach
    (:func:`dynamics.impact_flight.crest_ahead`), the robot's motion is followed
    (:func:`dynamics.impact_flight.follow`, over :data:`FLIGHT_HORIZON_S` at most): the impact
    ahead then carries that flight, or is a wheel's landing met first; ``None`` if neither
    happens within the horizon.
    """
    g, v = np.asarray(g, dtype=float), np.asarray(v, dtype=float)
    p = platform.vector()
    centres, _, _, jac = _evaluate(g, p)
    speeds = {w: float((jac[w] @ v)[0]) for w in WHEELS}
    best: NextImpact | None = None
    for i, wheel in enumerate(WHEELS):
        x = float(centres[0, i])
        contact = terrain.next_contact(x + AHEAD_M, radii(platform)[wheel])
        if contact is None or speeds[wheel] <= 0.0:
            continue
        left = (float(contact.centre_m[0]) - x) / speeds[wheel]
        if best is None or left < best.time_left_s:
            best = NextImpact(wheel, contact, left)
    r = np.array([radii(platform)[w] for w in WHEELS])
    horizon = FLIGHT_HORIZON_S if best is None else min(FLIGHT_HORIZON_S, 2.0 * best.time_left_s + 0.05)
    hit = best.wheel if best is not None else "rear"
    aim = best.contact if best is not None else _nowhere()
    # How far each wheel goes before the impact: the impacting one to its contact.
    reach = [float(aim.centre_m[0] - centres[0, i]) if w == hit else max(speeds[w], 0.0) * horizon
             for i, w in enumerate(WHEELS)]
    if not fly or not crest_ahead(terrain, centres, r, reach):
        return best
    body, com, pitch, com_v, pitch_v = rigid_body(platform, g, v)
    flight = follow(body, terrain, com, pitch, com_v, pitch_v, hit, aim, horizon)
    if flight.event == "grounded":
        return best
    if flight.event == "horizon":
        return None
    if flight.event == "landing":
        return NextImpact(flight.wheel, flight.landing, flight.time_s, flight, landing=True)
    return NextImpact(best.wheel, best.contact, flight.time_s, flight)


def _nowhere() -> Contact:
    """A contact no wheel reaches (no impact ahead: only a landing can end the flight)."""
    far = np.array([math.inf, math.inf])
    return Contact(far, np.array([0.0, 1.0]), 0.0, far, np.array([0.0, 1.0]), True)


def rigid_body(platform: Platform, g: np.ndarray, v: np.ndarray) -> tuple[Body, np.ndarray, float, np.ndarray, float]:
    """The robot at ``(g, v)`` as a rigid body (joints locked at their angles, wheels spinning free:
    :class:`dynamics.impact_flight.Body`), and its centre of mass (2,), pitch, their rates (the joints'
    own rates left out)."""
    p = platform.vector()
    centres, com, M, _ = _evaluate(g, p)
    body, spin = [0, 1, 2], [7, 8]
    eff = M[np.ix_(body, body)] - M[np.ix_(body, spin)] @ np.linalg.solve(M[np.ix_(spin, spin)], M[np.ix_(spin, body)])
    d = 1e-6
    up, down = g.copy(), g.copy()
    up[2] += d
    down[2] -= d
    (wheels_up, com_up, _, _), (wheels_down, com_down, _, _) = _evaluate(up, p), _evaluate(down, p)
    dcom = (com_up - com_down) / (2 * d)
    dwheel = (wheels_up[:, 1] - wheels_down[:, 1]) / (2 * d)
    offsets = centres - com[:, None]
    sense = 1.0 if float(dwheel @ np.array([-offsets[1, 1], offsets[0, 1]])) >= 0.0 else -1.0
    mass = float(M[0, 0])
    out = Body(mass, float(eff[2, 2] - mass * float(dcom @ dcom)), offsets, float(g[2]),
               np.array([radii(platform)[w] for w in WHEELS]), sense)
    return out, com, float(g[2]), v[:2] + dcom * v[2], float(v[2])


def flight_state(platform: Platform, g_now: np.ndarray, v_now: np.ndarray,
                 flight: Flight) -> tuple[np.ndarray, np.ndarray]:
    """Planar coordinates and velocities (9,) at ``flight``'s event: its centre of mass and pitch, the
    joints at their angles now and at rest, the wheel spins as now."""
    p = platform.vector()
    g = np.array(g_now, dtype=float)
    g[2] = flight.pitch_rad
    g[0:2] += flight.com_m - _evaluate(g, p)[1]
    d = 1e-6
    up, down = g.copy(), g.copy()
    up[2] += d
    down[2] -= d
    dcom = (_evaluate(up, p)[1] - _evaluate(down, p)[1]) / (2 * d)
    v = np.zeros(len(g))
    v[2] = flight.pitch_rate_rad_s
    v[0:2] = flight.com_velocity_m_s - dcom * flight.pitch_rate_rad_s
    v[7:9] = np.asarray(v_now, dtype=float)[7:9]
    return g, v


def _support_row(piece: Piece, centre: np.ndarray, r: float) -> tuple[float, np.ndarray]:
    """Residual (m) and its gradient in the centre (2,) of a wheel of radius ``r`` resting on ``piece``."""
    if piece.kind == "arc":
        c = np.array(piece.centre())
        d = centre - c
        dist = float(np.linalg.norm(d))
        return (piece.radius_m - r) - dist, -d / dist
    n = normal_of(piece.angle0_rad)
    on = np.array([piece.x1_m, piece.z1_m]) if math.isinf(piece.x0_m) else np.array([piece.x0_m, piece.z0_m])
    return float((centre - on) @ n) - r, n


def _support_normal(piece: Piece, centre: np.ndarray) -> np.ndarray:
    if piece.kind == "arc":
        d = np.array(piece.centre()) - centre
        return d / float(np.linalg.norm(d))
    return normal_of(piece.angle0_rad)


def impact_pose(platform: Platform, g_now: np.ndarray, q_rad: np.ndarray, impact: NextImpact,
                terrain: TerrainProfile) -> tuple[np.ndarray, Piece]:
    """Coordinates (9,) at the impact with joints ``q_rad`` and the piece the other wheel rests on.

    Raises
    ------
    ImpactError
        If the pose equations have no solution near the state now.
    """
    p = platform.vector()
    hit = WHEELS.index(impact.wheel)
    other = 1 - hit
    r_other = radii(platform)[WHEELS[other]]
    g = np.array(g_now, dtype=float)
    g[3:7] = q_rad
    # Start from the state translated so that the impacting wheel sits on its contact centre.
    g[0:2] += impact.contact.centre_m - _evaluate(g, p)[0][:, hit]
    piece = terrain.piece_at(float(_evaluate(g, p)[0][0, other]))
    for _ in range(3):
        g = _newton(g, p, hit, impact.contact.centre_m, piece, r_other)
        x_other = float(_evaluate(g, p)[0][0, other])
        found = terrain.piece_at(x_other)
        if found == piece or found.vertical:
            return g, piece
        piece = found
    return g, piece


def _newton(g: np.ndarray, p: np.ndarray, hit: int, target: np.ndarray, piece: Piece, r: float) -> np.ndarray:
    g = g.copy()
    for _ in range(NEWTON_STEPS):
        centres, _, _, jac = _evaluate(g, p)
        res_other, grad = _support_row(piece, centres[:, 1 - hit], r)
        F = np.concatenate([centres[:, hit] - target, [res_other]])
        if float(np.max(np.abs(F))) < NEWTON_TOL:
            return g
        J = np.vstack([jac[WHEELS[hit]][:, :3], grad @ jac[WHEELS[1 - hit]][:, :3]])
        try:
            g[:3] -= np.linalg.solve(J, F)
        except np.linalg.LinAlgError:
            break  # singular: the two wheel constraints do not fix the pose
    raise ImpactError(f"no pose puts the {WHEELS[hit]} wheel on the contact at {target.round(4).tolist()} m "
                      "with the other wheel on its support")


def joint_motion(M: np.ndarray, rows: np.ndarray, qdot_rad_s: np.ndarray) -> np.ndarray:
    """The least-kinetic-energy velocity (9,) with the joints [RE, RS, FS, FE] turning at ``qdot_rad_s``
    (rad/s, (4,)) and the resting contacts ``rows`` (k, 9) kept (their normal velocities zero).

    It is ``M``-orthogonal to every velocity with the joints at rest that keeps the contacts (its
    ``M v`` lies in the span of the constraint rows), so the kinetic energies of the two add.
    """
    if not np.any(qdot_rad_s):
        return np.zeros(len(M))
    C = np.vstack([rows, lock_rows(True, False)])
    kkt = np.block([[M, C.T], [C, np.zeros((len(C), len(C)))]])
    rhs = np.concatenate([np.zeros(len(M)), np.zeros(len(rows)), qdot_rad_s])
    return np.linalg.lstsq(kkt, rhs, rcond=None)[0][: len(M)]


def check_joints(joints: str, armature_kg_m2: Sequence[float] | None) -> str:
    """``joints`` if it is one of :data:`dynamics.joint_impact.PREDICTION_MODELS` with what it needs
    (``"servo"``: the four armatures, kg m^2); else a one-line :class:`InputError`."""
    if joints not in PREDICTION_MODELS:
        raise InputError(f"impact prediction joints is {joints!r}; allowed: {', '.join(PREDICTION_MODELS)}")
    if joints == "servo" and armature_kg_m2 is None:
        raise InputError("impact prediction joints 'servo' needs armature_kg_m2 (the four joints' reflected rotor "
                         "inertias, kg m^2: dynamics.joint_impact.servo_armature_kg_m2 of the simulation parameters)")
    return joints


def predict_impact(platform: Platform, g_now: Sequence[float], v_now: Sequence[float], q_rad: Sequence[float],
                   impact: NextImpact, terrain: TerrainProfile, spins_locked: bool = False, joints: str = "locked",
                   armature_kg_m2: Sequence[float] | None = None,
                   qdot_rad_s: Sequence[float] | None = None,
                   friction_impulse_N_m_s: Sequence[float] | None = None) -> PredictedImpact:
    """The state at ``impact`` with joints at ``q_rad`` (rad, (4,)) turning at ``qdot_rad_s`` (rad/s, (4,);
    ``None``: at rest), its T_a and its energy after the impact under the joint model ``joints``
    (``"locked"`` or ``"servo"``, the latter with the joints' reflected rotor inertias ``armature_kg_m2``
    (4,), kg m^2, and the joints' dry friction impulse bound ``friction_impulse_N_m_s`` (4,), N m s, or
    ``None``: :func:`dynamics.joint_impact.joint_impact`; see the module docstring).

    Raises
    ------
    InputError
        An unknown joint model, or ``"servo"`` without the armatures.
    ImpactError
        No pose, no energy left to reach the impact, or no consistent impact solution.
    """
    check_joints(joints, armature_kg_m2)
    if joints == "servo" and spins_locked:
        raise InputError("impact prediction joints 'servo' takes the wheels spinning free (spins_locked False)")
    p = platform.vector()
    g_now, v_now = np.asarray(g_now, dtype=float), np.asarray(v_now, dtype=float)
    hit = WHEELS.index(impact.wheel)
    q, source = np.asarray(q_rad, dtype=float), v_now
    flying = impact.flight is not None and not impact.landing and WHEELS[1 - hit] in impact.flight.airborne
    if impact.flight is not None:  # the velocity the flight reaches the impact with
        g_flight, source = flight_state(platform, g_now, v_now, impact.flight)
    if flying:  # the other wheel in the air: the flight's pitch, the impacting wheel on its contact
        g = g_flight.copy()
        g[list(JOINT_COORDS)] = q
        g[0:2] += impact.contact.centre_m - _evaluate(g, p)[0][:, hit]
    else:
        g, piece = impact_pose(platform, g_now, q, impact, terrain)
    centres, com, M, jac = _evaluate(g, p)
    _, com_now, M_now, _ = _evaluate(g_now, p)
    contacts = (WheelContact(f"{impact.wheel}_new", impact.wheel, tuple(impact.contact.normal), new=True),)
    if not impact.landing:  # a landing wheel rests on nothing before it lands
        contacts += (WheelContact(f"{impact.wheel}_support", impact.wheel, tuple(impact.contact.support_normal)),)
    if not flying:
        contacts += (WheelContact(f"{WHEELS[1 - hit]}_support", WHEELS[1 - hit],
                                  tuple(_support_normal(piece, centres[:, 1 - hit]))),)
    rows = np.array([np.asarray(c.normal) @ jac[c.wheel] for c in contacts[1:]])
    _, v = admissible_energy(M, np.vstack([rows, lock_rows(True, False)]), source)
    turning = joint_motion(M, rows, np.zeros(4) if qdot_rad_s is None else np.asarray(qdot_rad_s, dtype=float))
    mass = float(M[0, 0])
    rise = float(com[1] - com_now[1])
    # The joints' motion takes its share of the energy left; the rest moves the robot as a rigid body.
    energy = kinetic_energy(M_now, v_now) - mass * GRAVITY_M_S2 * rise - kinetic_energy(M, turning)
    moving = kinetic_energy(M, v)
    if energy <= 0.0 or moving <= 0.0:
        raise ImpactError(f"the robot has no kinetic energy left at the {impact.wheel} wheels' impact "
                          f"({energy:.3g} J predicted)")
    v = v * math.sqrt(energy / moving) + turning
    indicators = instant_indicators(platform, g, v, contacts, spins_locked=spins_locked, evaluated=(M, jac))
    if joints == "locked":
        after = indicators.Ta
    else:
        # The joints free over the impulse with their rotors; the wheels spin free as a coasting robot's.
        # (The pose's mass matrix and wheel Jacobians, evaluated above: no second evaluation per re-plan.)
        rows = np.array([contact_row(jac, c) for c in contacts])
        after = joint_impact(M, rows[:1], rows[1:], v, PREDICTION_MODELS[joints], armature_kg_m2,
                             friction_impulse_N_m_s)[0]
    return PredictedImpact(g, v, contacts, indicators, joints, after)

