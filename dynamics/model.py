"""CasADi symbolic planar model of the symmetric vehicle at the onset of contact.

Generalized coordinates (n = 9), in this order::

    g = [x, z, pitch, RE, RS, FS, FE, spin_rear, spin_front]

``x, z`` (m) locate the body frame origin in the world, ``pitch`` (rad, counter-clockwise,
nose up) orients it; the joint angles (rad) follow the convention of
:mod:`dynamics.platform`; the spins (rad) are wheel rotations relative to their lower
links. Left and right limbs move together and are lumped.

Link directions in the world (angles from the world x axis)::

    rear upper   pitch + pi + RS        front upper  pitch + FS
    rear lower   rear upper + RE        front lower  front upper + FE
    rear wheel   rear lower + spin_r    front wheel  front lower + spin_f

The contact pose follows from the joint angles ``q = [RE, RS, FS, FE]``: both wheel pairs
rest on flat ground (wheel centres at their radius above z = 0), body origin at x = 0, and
a slope of angle ``theta`` rises ahead, touching the front wheels.

All functions here take and return CasADi SX (or numbers); :func:`model_functions`
packs them as compiled-once CasADi Functions of ``(q, p, theta, speed)``.
"""

from __future__ import annotations

import dataclasses
import functools
import math

import casadi as ca

from .buffered import BufferedFunction
from .platform import PARAMETER_INDEX, PARAMETER_NAMES

N_COORDS = 9
COORDINATES = ("x", "z", "pitch", "RE", "RS", "FS", "FE", "spin_rear", "spin_front")
JOINT_COORDS = (3, 4, 5, 6)
SPIN_COORDS = (7, 8)
CONTACTS = ("front_slope", "front_ground", "rear_ground")
#: Points checked for terrain clearance, besides the body outline corners.
JOINT_POINTS = ("rear_shoulder", "rear_elbow", "front_shoulder", "front_elbow")

Sym = ca.SX


def _par(p: Sym, name: str) -> Sym:
    return p[PARAMETER_INDEX[name]]


def _dir(angle: Sym) -> Sym:
    return ca.vertcat(ca.cos(angle), ca.sin(angle))


def _rot(angle: Sym, v: Sym) -> Sym:
    c, s = ca.cos(angle), ca.sin(angle)
    return ca.vertcat(c * v[0] - s * v[1], s * v[0] + c * v[1])


@dataclasses.dataclass
class Kinematics:
    """World positions (2-vectors) and absolute angles of every part, for coordinates g.

    Attributes
    ----------
    points
        Named world points, each a (2,) SX: joints, wheel centres, link and body COMs.
    angles
        Absolute angle (rad) of each rigid part: body, links, wheels.
    """

    points: dict[str, Sym]
    angles: dict[str, Sym]


def kinematics(g: Sym, p: Sym) -> Kinematics:
    """Forward kinematics of the lumped planar vehicle.

    Parameters
    ----------
    g
        Generalized coordinates, shape (9,).
    p
        Model parameters in :data:`dynamics.platform.PARAMETER_NAMES` order.
    """
    origin, pitch = g[0:2], g[2]
    joint = dict(zip(("RE", "RS", "FS", "FE"), (g[3], g[4], g[5], g[6])))
    pts: dict[str, Sym] = {"body_com": origin + _rot(pitch, ca.vertcat(_par(p, "body.com_x_m"), _par(p, "body.com_z_m")))}
    angles: dict[str, Sym] = {"body": pitch}
    shoulder_z = _par(p, "body.shoulder_z_m")
    limb_angles = {
        "rear": (pitch + math.pi + joint["RS"], joint["RE"], g[7]),
        "front": (pitch + joint["FS"], joint["FE"], g[8]),
    }
    for limb, (upper_angle, elbow, spin) in limb_angles.items():
        lower_angle = upper_angle + elbow
        shoulder = origin + _rot(pitch, ca.vertcat(_par(p, f"body.{limb}_shoulder_x_m"), shoulder_z))
        elbow_pt = shoulder + _par(p, f"{limb}.upper.length_m") * _dir(upper_angle)
        pts[f"{limb}_shoulder"] = shoulder
        pts[f"{limb}_elbow"] = elbow_pt
        pts[f"{limb}_wheel"] = elbow_pt + _par(p, f"{limb}.lower.length_m") * _dir(lower_angle)
        pts[f"{limb}_upper_com"] = shoulder + _par(p, f"{limb}.upper.com_m") * _dir(upper_angle)
        pts[f"{limb}_lower_com"] = elbow_pt + _par(p, f"{limb}.lower.com_m") * _dir(lower_angle)
        angles[f"{limb}_upper"] = upper_angle
        angles[f"{limb}_lower"] = lower_angle
        angles[f"{limb}_wheel"] = lower_angle + spin
    return Kinematics(pts, angles)


def _parts(p: Sym) -> list[tuple[str, str, Sym, Sym]]:
    """(point, angle, mass, inertia) of every rigid part, left and right lumped."""
    parts = [("body_com", "body", _par(p, "body.mass_kg"), _par(p, "body.pitch_inertia_kg_m2"))]
    for limb in ("rear", "front"):
        for seg in ("upper", "lower"):
            parts.append(
                (f"{limb}_{seg}_com", f"{limb}_{seg}", 2 * _par(p, f"{limb}.{seg}.mass_kg"),
                 2 * _par(p, f"{limb}.{seg}.inertia_kg_m2"))
            )
        parts.append(
            (f"{limb}_wheel", f"{limb}_wheel", 2 * _par(p, f"{limb}.wheel.mass_kg"),
             2 * _par(p, f"{limb}.wheel.inertia_kg_m2"))
        )
    return parts


def mass_matrix(g: Sym, p: Sym) -> Sym:
    """Generalized mass matrix M(g, p), shape (9, 9), kg and kg m^2 blocks.

    Built from the kinetic energy of every part: ``sum m J^T J + I j^T j``.
    """
    kin = kinematics(g, p)
    M = ca.SX.zeros(N_COORDS, N_COORDS)
    for point, angle, mass, inertia in _parts(p):
        J = ca.jacobian(kin.points[point], g)
        j = ca.jacobian(kin.angles[angle], g)
        M += mass * (J.T @ J) + inertia * (j.T @ j)
    return M


def generalized_forces(g: Sym, gd: Sym, p: Sym, gravity_m_s2: float) -> Sym:
    """Generalized force of gravity and of the velocity terms ``h(g, g', p)``, shape (9,), N and N m:
    the equations of motion are ``M g'' = h + Q`` (``Q`` the applied forces).

    Each part's angle is linear in ``g`` (:func:`kinematics`), so Lagrange's equations give
    ``h = -sum m J^T (J' g' + (0, g0))`` over the parts' centres of mass (``J' g'`` their
    velocity-dependent acceleration, two directional derivatives: cheaper than the mass matrix's
    derivative); the rotations add none.
    """
    kin = kinematics(g, p)
    h = ca.SX.zeros(N_COORDS)
    for point, _, mass, _ in _parts(p):
        J = ca.jacobian(kin.points[point], g)
        h -= mass * (J.T @ (ca.jtimes(J @ gd, g, gd) + ca.vertcat(0.0, gravity_m_s2)))
    return h


def total_mass(p: Sym) -> Sym:
    """Vehicle mass (kg) from the parameter vector, left and right limbs lumped."""
    return sum(mass for _, _, mass, _ in _parts(p))


def vehicle_com(g: Sym, p: Sym) -> Sym:
    """Centre of mass of the whole vehicle in the world, shape (2,), m."""
    kin = kinematics(g, p)
    total = 0
    moment = ca.SX.zeros(2)
    for point, _, mass, _ in _parts(p):
        total += mass
        moment += mass * kin.points[point]
    return moment / total


def wheel_centres(g: Sym, p: Sym) -> Sym:
    """Rear and front wheel centres as the columns of a (2, 2) matrix, m."""
    kin = kinematics(g, p)
    return ca.horzcat(kin.points["rear_wheel"], kin.points["front_wheel"])


def contact_pose(q: Sym, p: Sym) -> Sym:
    """Generalized coordinates at the onset of contact, shape (9,).

    Pitch and height put both wheel centres at their radius above flat ground; x = 0
    and zero wheel spins. Requires the front wheel ahead of the rear one.
    """
    g_body = ca.vertcat(0, 0, 0, q, 0, 0)
    kin = kinematics(g_body, p)
    rear, front = kin.points["rear_wheel"], kin.points["front_wheel"]
    d = front - rear
    r_rear, r_front = _par(p, "rear.wheel.radius_m"), _par(p, "front.wheel.radius_m")
    pitch = ca.asin((r_front - r_rear) / ca.norm_2(d)) - ca.atan2(d[1], d[0])
    z = r_rear - _rot(pitch, rear)[1]
    return ca.vertcat(0, z, pitch, q, 0, 0)


def slope_normal(theta: Sym) -> Sym:
    """Unit normal of a slope rising at ``theta`` (rad), pointing out of the terrain."""
    return ca.vertcat(-ca.sin(theta), ca.cos(theta))


def contact_rows(g: Sym, p: Sym, theta: Sym) -> Sym:
    """Contact-normal Jacobian rows, shape (3, 9), in :data:`CONTACTS` order.

    Each row maps generalized velocities to the normal velocity (m/s) of the wheel at
    that contact, positive away from the terrain. Wheel spin drops out of normal
    velocities: the contact point lies on the normal through the wheel centre.
    """
    kin = kinematics(g, p)
    up = ca.vertcat(0, 1)
    J_front = ca.jacobian(kin.points["front_wheel"], g)
    J_rear = ca.jacobian(kin.points["rear_wheel"], g)
    return ca.vertcat(slope_normal(theta).T @ J_front, up.T @ J_front, up.T @ J_rear)


def pre_impact_velocity(p: Sym, speed: Sym, rolling: bool = True) -> Sym:
    """Generalized velocity just before impact, shape (9,): body at ``speed`` (m/s) along
    +x, joints still, wheels rolling without slip (spin rate ``-speed / radius``)."""
    spin_r = -speed / _par(p, "rear.wheel.radius_m") if rolling else 0
    spin_f = -speed / _par(p, "front.wheel.radius_m") if rolling else 0
    return ca.vertcat(speed, 0, 0, 0, 0, 0, 0, spin_r, spin_f)


def world_points(q: Sym, p: Sym, outline: list[tuple[float, float]]) -> dict[str, Sym]:
    """Named world points at the contact pose: joints, wheel centres, COM and outline corners."""
    g = contact_pose(q, p)
    kin = kinematics(g, p)
    pts = dict(kin.points)
    pts["vehicle_com"] = vehicle_com(g, p)
    for i, (cx, cz) in enumerate(outline):
        pts[f"corner_{i}"] = g[0:2] + _rot(g[2], ca.vertcat(cx, cz))
    return pts


@dataclasses.dataclass(frozen=True)
class ModelFunctions:
    """Compiled CasADi Functions of the model at the contact pose.

    ``impact_data(q[4], p[np], theta, speed) -> (M[9x9], A[3x9], v1[9], g[9], com[2], wheels[2x2])``:
    mass matrix, contact rows, pre-impact velocity, contact pose, vehicle COM (m) and
    the rear and front wheel centres as columns (m). ``impact_numeric`` is the same
    Function called through numpy buffers (:mod:`dynamics.buffered`): numbers in, numpy
    arrays out, without per-call conversion.
    """

    impact_data: ca.Function
    impact_numeric: BufferedFunction


def symbolic_impact_data(q: Sym, p: Sym, theta: Sym, speed: Sym, rolling: bool = True) -> tuple[Sym, Sym, Sym]:
    """M, contact rows and pre-impact velocity at the contact pose, as SX of (q, p, theta, speed).

    Any argument may be an expression (or a number): the kinematics are differentiated in
    fresh symbols, then evaluated at the contact pose.
    """
    M_g, A_g = _pose_functions()
    g = contact_pose(q, p)
    return M_g(g, p), A_g(g, p, theta), pre_impact_velocity(p, speed, rolling)


@functools.lru_cache(maxsize=1)
def _pose_functions() -> tuple[ca.Function, ca.Function]:
    """Mass matrix and contact rows as Functions of (g, p) and (g, p, theta)."""
    g = ca.SX.sym("g", N_COORDS)
    p = ca.SX.sym("p", len(PARAMETER_NAMES))
    theta = ca.SX.sym("theta")
    return (
        ca.Function("M", [g, p], [mass_matrix(g, p)]),
        ca.Function("A", [g, p, theta], [contact_rows(g, p, theta)]),
    )


@functools.lru_cache(maxsize=2)
def model_functions(rolling: bool = True) -> ModelFunctions:
    """The model's CasADi Functions (once per process; from the disk cache of
    :func:`dynamics.jit.stored` when this code built them before)."""
    from .jit import stored

    impact = stored(f"impact_data_{'rolling' if rolling else 'sliding'}", "", lambda: _impact_function(rolling))
    return ModelFunctions(impact, BufferedFunction(impact))


def _impact_function(rolling: bool) -> ca.Function:
    """``impact_data(q, p, theta, speed) -> (M, A, v1, g, com, wheels)``, built symbolically."""
    q = ca.SX.sym("q", 4)
    p = ca.SX.sym("p", len(PARAMETER_NAMES))
    theta = ca.SX.sym("theta")
    speed = ca.SX.sym("speed")
    M, A, v1 = symbolic_impact_data(q, p, theta, speed, rolling)
    g = contact_pose(q, p)
    return ca.Function(
        "impact_data",
        [q, p, theta, speed],
        [M, A, v1, g, vehicle_com(g, p), wheel_centres(g, p)],
        ["q", "p", "theta", "speed"],
        ["M", "A", "v1", "g", "com", "wheels"],
    )
