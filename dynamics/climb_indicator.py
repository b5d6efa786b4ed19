"""A predicted driven climb: the height a speed-controlled robot reaches on a slope.

Driven at a wheel speed command, a robot's climb is not set by the energy the impact
leaves it (T_a): the speed controller restores the speed the impact removed within a
fraction of a second, and the drive's work is most of the potential energy gained. Two
things set the height instead: how far the wheels roll up the slope (the protocol) and
where traction gives out. This module predicts the height from the model's geometry,
mass and the drive's parameters, without simulation.

Kinematic height
----------------
With the joints locked the robot is one rigid body riding on its rear and front wheel
centres ``R``, ``F`` (distance ``d``, both wheels of radius ``r``). In the frame of the
wheelbase (``e`` from ``R`` to ``F``, ``n`` its normal, up) the centre of mass sits at
``a`` along ``e`` ahead of ``R`` and ``b`` along ``n``. The front wheel centre follows the
ground's offset line at height ``r``, then, from the kink ``K`` where it meets the slope's
offset line, that line; ``s`` is its distance up the slope from ``K``. While ``s <= d``
the rear wheel is still on the flat::

    dh(s) = a s sin(theta) / d + b (sqrt(d^2 - s^2 sin^2(theta)) / d - 1)

and once both wheels ride the slope (``s >= d``)::

    dh(s) = (s - d + a) sin(theta) - b (1 - cos(theta))

(continuous at ``s = d``). A robot whose centre of mass lies near its front wheel and low
rises most for the same roll.

How far the wheels roll
-----------------------
The thesis's protocol (5.4) drives from rest ``x_0`` = ``drive.start_distance_m`` before
the slope at ``v = omega_cmd r`` (``drive.speed_command_rad_s``) for ``drive.run_time_s`` =
``t_run``: the front wheel rolls ``L = v t_run - x_0`` up the slope (the speed-up from rest,
under 0.1 m, is neglected). Driven until stall the climb ends with the front wheels'
contact points ``protocol.slope_length_m`` up the slope, taken as ``L`` (the wheel centre's
roll differs from it by ``r tan(theta / 2)``, under 2 cm); for the built-in parameters
1.49 m and 1.5 m.

Where traction gives out, and how fast the motors climb
-------------------------------------------------------
Once both wheels ride the slope the quasi-static normal loads of the rear and front wheel
pairs follow from the moment balance about the rear contact (the weight's component along
the slope acts at the COM's height ``b + r`` above the slope)::

    N_f = m g (a cos(theta) - (b + r) sin(theta)) / d,   N_r = m g cos(theta) - N_f

(``N_f`` clipped to ``[0, m g cos(theta)]``). Each pair of gearmotors pushes, rolling at
wheel speed ``w``, with ``D(w) = 2 (tau_max - b_emf w) / r`` (the torque-speed line at the
supply fraction, :func:`dynamics.simulation.parameters.drive_envelope`), and the pair's
tyres pass at most ``mu N_pair``. Climbing needs ``min(mu N_r, D) + min(mu N_f, D) = m g
sin(theta) = G``:

- traction gives out if ``mu (N_r + N_f) < G`` (``tan(theta) > mu``), or the motors stall
  if the force a pair must give, ``D* = max(G / 2, G - mu min(N_r, N_f))`` (both pairs
  pushing alike, or the lightly loaded one at its traction limit and the other making up
  the rest), exceeds ``D(0) = 2 tau_max / r``. The robot then stops once its rear wheels
  reach the slope (``s = d``); the variant ``coast`` lets it roll on from ``v`` against the
  deficit ``G - mu (N_r + N_f)`` (kinetic friction still pushing) for ``m v^2 / (2 (G -
  mu (N_r + N_f)))``;
- otherwise it climbs at ``u = min(v, r (tau_max - D* r / 2) / b_emf)``: the speed command,
  or the speed on the torque line at which the motors give ``D*``. Driven for a fixed
  time, the front wheel rolls ``d + (L - d) u / v``; driven until stall, ``L``.

The predicted climb energy is ``U_climb = m g dh(s_end)``, J, with ``s_end`` where the
front wheel's roll ends (at most ``L``). The impact's T_a does not enter: the speed
controller restores the speed the impact removes. The least friction coefficient that keeps
a configuration climbing once both pairs ride the slope is ``tan(theta)`` for every
configuration; the configuration enters through where the climb then ends (``d``, ``a``,
``b``) and through the load left on its lighter pair, which caps what its motors can use.

Limits: the body is one rigid body on two wheel pairs of one radius (the front one's), the
normal loads are quasi-static, the rear-on-flat phase is taken as driven at speed, and the
braking after the drive stops is left out.
"""

from __future__ import annotations

import dataclasses
import functools
import math

from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

from .errors import InputError
from .model import total_mass, vehicle_com, wheel_centres

if TYPE_CHECKING:
    from .simulation.parameters import SimulationParameters

#: Standard gravity, m/s^2 (the simulation's gravity).
GRAVITY_M_S2 = 9.81


@dataclasses.dataclass(frozen=True)
class ClimbProtocol:
    """What the drive and the terrain give a driven climb.

    Attributes
    ----------
    friction
        Friction coefficient of the slope, dimensionless.
    roll_m
        Distance ``L`` the front wheel centre rolls up the slope at the speed command, m.
    speed_m_s
        Speed command on the wheel radius ``v``, m/s.
    wheel_radius_m
        Wheel radius ``r``, m.
    torque_max_N_m, back_emf_N_m_s
        Each gearmotor's torque at zero speed and the slope of its torque-speed line.
    timed
        Driven for a fixed time (the thesis's protocol) rather than until stall.
    coast
        Whether the robot rolls on against the traction deficit once traction gives out.
    """

    friction: float
    roll_m: float
    speed_m_s: float
    wheel_radius_m: float
    torque_max_N_m: float
    back_emf_N_m_s: float
    timed: bool = True
    coast: bool = False


def protocol_from_parameters(params: "SimulationParameters", wheel_radius_m: float, friction: float | None = None,
                             protocol: str = "thesis", coast: bool = False) -> ClimbProtocol:
    """The :class:`ClimbProtocol` of simulation parameters (see the module docstring).

    Parameters
    ----------
    params
        :class:`dynamics.simulation.parameters.SimulationParameters`.
    wheel_radius_m
        Front wheel radius, m.
    friction
        Slope friction coefficient; ``None`` for ``contact.friction``.
    protocol
        ``"thesis"`` (fixed run time) or ``"until-stall"`` (the slope's length).
    coast
        See :class:`ClimbProtocol`.
    """
    from .simulation.parameters import drive_envelope

    speed = params["drive.speed_command_rad_s"] * wheel_radius_m
    tau_max, back_emf = drive_envelope(params)
    if protocol == "thesis":
        roll = speed * params["drive.run_time_s"] - params["drive.start_distance_m"]
    elif protocol == "until-stall":
        roll = params["protocol.slope_length_m"]
    else:
        raise InputError(f"climb protocol is {protocol!r}; allowed: thesis, until-stall")
    mu = params["contact.friction"] if friction is None else float(friction)
    return ClimbProtocol(mu, max(roll, 0.0), speed, wheel_radius_m, tau_max, back_emf, protocol == "thesis", coast)


#: The built-in simulation parameters the ``climb`` indicator reads (``dynamics/descriptions/thesis_platform/thesis_simulation.toml``).
PROTOCOL_NAMES = ("contact.friction", "drive.speed_command_rad_s", "drive.run_time_s", "drive.start_distance_m",
                  "drive.stall_torque_N_m", "drive.free_speed_rad_s", "drive.supply_fraction")


@functools.lru_cache(maxsize=1)
def built_in_values() -> dict[str, float]:
    """The values of :data:`PROTOCOL_NAMES` in the built-in simulation parameters.

    Read from the file directly: importing :mod:`dynamics.simulation` would load MuJoCo,
    which an evaluation does not need. :mod:`dynamics.simulation.parameters` validates the
    same file (ranges, provenance) wherever it simulates.
    """
    import tomllib
    from importlib import resources

    text = resources.files("admissible_energy.dynamics.descriptions.thesis_platform").joinpath("thesis_simulation.toml").read_text()
    doc = tomllib.loads(text)
    return {name: float(doc[name.split(".")[0]][name.split(".")[1]]["value"]) for name in PROTOCOL_NAMES}


def default_protocol(wheel_radius_m: float | ca.SX) -> ClimbProtocol:
    """The protocol the ``climb`` indicator is defined with: the built-in simulation
    parameters (the thesis's drive and protocol, 5.4, and ``contact.friction``) in the
    thesis's fixed-time protocol.

    ``wheel_radius_m`` may be a CasADi expression (the NLPs' parameter vector holds it); the
    speed, roll and radius of the result are then expressions too.
    """
    values = built_in_values()
    speed = values["drive.speed_command_rad_s"] * wheel_radius_m
    # As dynamics.simulation.parameters.drive_envelope: the torque line at the supply fraction.
    stall = values["drive.stall_torque_N_m"]
    tau_max, back_emf = values["drive.supply_fraction"] * stall, stall / values["drive.free_speed_rad_s"]
    roll = speed * values["drive.run_time_s"] - values["drive.start_distance_m"]
    return ClimbProtocol(values["contact.friction"], roll, speed, wheel_radius_m, tau_max, back_emf, True, False)


def wheelbase_frame(rear: np.ndarray, front: np.ndarray, com: np.ndarray) -> tuple[float, float, float]:
    """``(d, a, b)``: wheelbase (m), COM along it ahead of the rear wheel centre (m) and above it (m).

    ``rear``, ``front``, ``com``: world points (x, z) at the contact pose on flat ground, shape (2,).
    """
    # Python floats: on two-vectors numpy's per-call cost is most of the time.
    (rx, rz), (fx, fz), (cx, cz) = (np.asarray(v, float).tolist() for v in (rear, front, com))
    d = math.hypot(fx - rx, fz - rz)
    ex, ez = (fx - rx) / d, (fz - rz) / d
    return d, (cx - rx) * ex + (cz - rz) * ez, (cz - rz) * ex - (cx - rx) * ez


def roll_end_m(d: float, a: float, b: float, angle_rad: float, mass_kg: float, protocol: ClimbProtocol) -> float:
    """``s_end``: where the front wheel's roll ends, m up the slope from the kink (module docstring)."""
    s, c = math.sin(angle_rad), math.cos(angle_rad)
    weight, r, mu = mass_kg * GRAVITY_M_S2, protocol.wheel_radius_m, protocol.friction
    front = min(max(weight * (a * c - (b + r) * s) / d, 0.0), weight * c)
    grip, light = mu * weight * c, mu * min(front, weight * c - front)
    need = max(weight * s / 2.0, weight * s - light)  # D*, per pair
    if grip < weight * s or need > 2.0 * protocol.torque_max_N_m / r:
        further = mass_kg * protocol.speed_m_s**2 / (2.0 * max(weight * s - grip, 1e-12)) if protocol.coast else 0.0
        return min(protocol.roll_m, d + further)
    if not protocol.timed or protocol.roll_m <= d:
        return protocol.roll_m
    u = min(protocol.speed_m_s, r * (protocol.torque_max_N_m - need * r / 2.0) / protocol.back_emf_N_m_s)
    return d + (protocol.roll_m - d) * u / protocol.speed_m_s


def climb_height(rear: np.ndarray, front: np.ndarray, com: np.ndarray, angle_rad: float, mass_kg: float,
                 protocol: ClimbProtocol) -> float:
    """Predicted COM height gain of a driven climb, m, by placing the rigid robot on the terrain.

    An independent construction of the module docstring's ``dh(s_end)``: the front wheel
    centre is put at ``s_end`` on its path, the rear one where the wheelbase reaches its own
    path (the flat, or the slope's offset line), and the COM carried along in the body frame.
    """
    d, a, b = wheelbase_frame(rear, front, com)
    s_end = roll_end_m(d, a, b, angle_rad, mass_kg, protocol)
    tx, tz = math.cos(angle_rad), math.sin(angle_rad)
    fx, fz = s_end * tx, s_end * tz  # the kink K at the origin; heights relative to the wheel centres' flat line
    rx, rz = (fx - d * tx, fz - d * tz) if s_end >= d else (fx - math.sqrt(d * d - fz ** 2), 0.0)
    ex, ez = (fx - rx) / d, (fz - rz) / d
    com_z = rz + a * ez + b * ex
    return com_z - b


def climb_energy(rear: np.ndarray, front: np.ndarray, com: np.ndarray, angle_rad: float, mass_kg: float,
                 protocol: ClimbProtocol) -> float:
    """``U_climb = m g dh(s_end)``, J (numeric)."""
    return mass_kg * GRAVITY_M_S2 * climb_height(rear, front, com, angle_rad, mass_kg, protocol)


def symbolic_climb_energy(wheels: ca.SX, com: ca.SX, theta: ca.SX, mass: ca.SX, protocol: ClimbProtocol) -> ca.SX:
    """``U_climb`` (J) as a CasADi expression, the closed form of the module docstring.

    Parameters
    ----------
    wheels
        Rear and front wheel centres as columns, (2, 2), m, at the contact pose.
    com
        Vehicle COM, (2,), m.
    theta, mass
        Slope angle (rad) and vehicle mass (kg).
    protocol
        Friction, roll, drive force, speed, wheel radius (numbers).
    """
    e = wheels[:, 1] - wheels[:, 0]
    d = ca.norm_2(e)
    e = e / d
    rel = com - wheels[:, 0]
    a = ca.dot(rel, e)
    b = ca.dot(rel, ca.vertcat(-e[1], e[0]))
    s, c = ca.sin(theta), ca.cos(theta)
    weight, r, mu, L, v = mass * GRAVITY_M_S2, protocol.wheel_radius_m, protocol.friction, protocol.roll_m, \
        protocol.speed_m_s
    front = ca.fmin(ca.fmax(weight * (a * c - (b + r) * s) / d, 0.0), weight * c)
    grip, light = mu * weight * c, mu * ca.fmin(front, weight * c - front)
    need = ca.fmax(weight * s / 2.0, weight * s - light)
    fails = ca.logic_or(grip < weight * s, need > 2.0 * protocol.torque_max_N_m / r)
    further = mass * v**2 / (2.0 * ca.fmax(weight * s - grip, 1e-12)) if protocol.coast else 0.0
    u = ca.fmin(v, r * (protocol.torque_max_N_m - need * r / 2.0) / protocol.back_emf_N_m_s)
    climbing = d + (L - d) * u / v if protocol.timed else L
    s_end = ca.if_else(fails, ca.fmin(L, d + further), ca.if_else(L <= d, L, climbing))
    on_flat = a * s_end * s / d + b * (ca.sqrt(ca.fmax(d**2 - (s_end * s) ** 2, 0.0)) / d - 1.0)
    on_slope = (s_end - d + a) * s - b * (1.0 - c)
    return weight * ca.if_else(s_end >= d, on_slope, on_flat)


def symbolic_climb(g: ca.SX, p: ca.SX, theta: ca.SX) -> ca.SX:
    """The ``climb`` indicator (J) at the contact pose ``g`` (9,) of parameters ``p``, slope ``theta``
    (rad): :func:`symbolic_climb_energy` under :func:`default_protocol`."""
    from .platform import PARAMETER_INDEX

    protocol = default_protocol(p[PARAMETER_INDEX["front.wheel.radius_m"]])
    return symbolic_climb_energy(wheel_centres(g, p), vehicle_com(g, p), theta, total_mass(p), protocol)


def numeric_climb(wheels: np.ndarray, com: np.ndarray, angle_rad: float, mass_kg: float,
                  wheel_radius_m: float) -> float:
    """The ``climb`` indicator (J), numerically (:func:`climb_energy` under :func:`default_protocol`).

    ``wheels``: rear and front wheel centres as columns, (2, 2), m; ``com`` (2,), m.
    """
    wheels = np.asarray(wheels, dtype=float)
    return climb_energy(wheels[:, 0], wheels[:, 1], np.asarray(com, dtype=float).ravel(), angle_rad, mass_kg,
                        default_protocol(wheel_radius_m))
