"""The model quantities the published data speak of, as CasADi Functions of ``(q, p, ...)``.

Built once per process (cached) and called with symbolic platform parameters when the
calibration NLP is assembled, so every datum reuses the same expressions:

- :func:`indicator_function`: T_a, the three LCP sign conditions and dT_a/dq of one
  active contact set, under one wheel-spin convention;
- :func:`constraint_function`: every feasibility constraint and its Jacobian in q;
- :func:`minimiser_function`: the distance of a configuration from the set of
  minimisers with only the slope active, and the floor T_a takes on that set.

The minimiser set. With the joints locked and only the slope contact active, the
vehicle meets the slope as one rigid body (mass ``m``, COM ``c``) hit at its front wheel
centre ``w`` along the slope normal ``n``. Let ``s = (w - c) x n``. With free wheel spins
the rigid body does not rotate before impact and T_c = (m v^2 sin^2 theta / 2) /
(1 + m s^2 / I_G): T_a is smallest, ``m v^2 cos^2 theta / 2`` plus the spin energy
``sum I_w (v / r)^2``, where ``s = 0``. With locked spins the projection (4.9)-(4.11)
gives the rigid body the spins' angular momentum ``L = -v sum 2 I_w / r``; maximising
T_c over ``s`` (Cauchy-Schwarz) puts the minimisers at ``s* = sum 2 I_w / r / (m sin
theta)`` and the floor at exactly ``m v^2 cos^2 theta / 2``. ``s - s*`` is a function of
the configuration, so the minimisers form a three-dimensional set of the four joint
angles (see :mod:`optim.nearest`).
"""

from __future__ import annotations

import functools

import casadi as ca

from admissible_energy.constraints import TerrainMargins, all_constraints
from admissible_energy.dynamics.model import contact_pose, slope_normal, symbolic_impact_data, total_mass, vehicle_com, world_points
from admissible_energy.dynamics.platform import LIMBS, PARAMETER_INDEX, PARAMETER_NAMES
from admissible_energy.dynamics.symbolic_indicators import symbolic_indicators

N_P = len(PARAMETER_NAMES)


def _par(p: ca.SX, name: str) -> ca.SX:
    return p[PARAMETER_INDEX[name]]


@functools.lru_cache(maxsize=16)
def indicator_function(spins_locked: bool, active: tuple[bool, bool], rolling: bool = True) -> ca.Function:
    """``(q[4], p, theta, speed) -> (Ta, signs[3], dTa_dq[4])`` for one active set.

    ``signs`` are the LCP sign conditions of the set (``>= 0`` where it is the solution):
    the slope impulse, then for front_ground and rear_ground the impulse if active, the
    post-impact normal velocity if not (N s and m/s).
    """
    q = ca.SX.sym("q", 4)
    p = ca.SX.sym("p", N_P)
    theta, speed = ca.SX.sym("theta"), ca.SX.sym("speed")
    M, A, v1 = symbolic_impact_data(q, p, theta, speed, rolling)
    g = contact_pose(q, p)
    sym = symbolic_indicators(M, A, v1, g, vehicle_com(g, p), theta, total_mass(p), active, ("Ta",), spins_locked)
    Ta = sym.values["Ta"]
    signs = ca.vertcat(*sym.sign_conditions.values())
    return ca.Function("calibration_indicator", [q, p, theta, speed], [Ta, signs, ca.gradient(Ta, q)])


@functools.lru_cache(maxsize=4)
def constraint_function(outline: tuple[tuple[float, float], ...], collision_m: float, link_radius_m: float
                        ) -> tuple[ca.Function, tuple[str, ...]]:
    """``(q[4], p, theta, stability_m) -> (values[k], jacobian[k x 4])`` of every
    feasibility constraint (``>= 0`` when met), and their names; ``collision_m`` and
    ``link_radius_m`` (m) the platform's clearance and links' capsule radius."""
    q = ca.SX.sym("q", 4)
    p = ca.SX.sym("p", N_P)
    theta, margin = ca.SX.sym("theta"), ca.SX.sym("stability_m")
    radii = (_par(p, "rear.wheel.radius_m"), _par(p, "front.wheel.radius_m"))
    values = all_constraints(world_points(q, p, list(outline)), theta, radii, TerrainMargins(margin, collision_m, link_radius_m),
                             len(outline))
    names = tuple(values)
    vec = ca.vertcat(*values.values())
    fn = ca.Function("calibration_constraints", [q, p, theta, margin], [vec, ca.jacobian(vec, q)])
    return fn, names


def spin_momentum_per_speed(p: ca.SX) -> ca.SX:
    """``sum 2 I_w / r`` over both lumped wheel pairs: the spins' angular momentum per
    unit approach speed (kg m), with the sign of a forward roll removed."""
    return sum(2 * _par(p, f"{limb}.wheel.inertia_kg_m2") / _par(p, f"{limb}.wheel.radius_m") for limb in LIMBS)


def spin_energy_per_speed2(p: ca.SX) -> ca.SX:
    """Kinetic energy of the rolling wheels' spins per squared approach speed (kg)."""
    return sum(_par(p, f"{limb}.wheel.inertia_kg_m2") / _par(p, f"{limb}.wheel.radius_m") ** 2 for limb in LIMBS)


@functools.lru_cache(maxsize=4)
def minimiser_function(spins_locked: bool) -> ca.Function:
    """``(q[4], p, theta, speed) -> (h, dh_dq[4], floor)``.

    ``h = s - s*`` (m) is zero on the slope-only minimiser set (module docstring) and
    ``floor`` (J) the T_a of that set.
    """
    q = ca.SX.sym("q", 4)
    p = ca.SX.sym("p", N_P)
    theta, speed = ca.SX.sym("theta"), ca.SX.sym("speed")
    g = contact_pose(q, p)
    pts = world_points(q, p, [])
    r = pts["front_wheel"] - vehicle_com(g, p)
    n = slope_normal(theta)
    s = r[0] * n[1] - r[1] * n[0]
    m = total_mass(p)
    rigid = 0.5 * m * speed**2 * ca.cos(theta) ** 2
    if spins_locked:
        h = s - spin_momentum_per_speed(p) / (m * ca.sin(theta))
        floor = rigid
    else:
        h = s
        floor = rigid + spin_energy_per_speed2(p) * speed**2
    return ca.Function("calibration_minimiser", [q, p, theta, speed], [h, ca.gradient(h, q), floor])
