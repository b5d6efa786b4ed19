"""The planar impact with the suspension joints locked, free, or free with their servos' rotors.

T_a (:mod:`dynamics.indicators`) locks the suspension joints over the impulse: each keeps
its rate. A joint held by a position servo is a spring, not a lock; whether the impulse
sees it locked or free depends on how fast the spring acts against the contact's time:

- ``"locked"``: the joints keep their rates (T_a's convention);
- ``"free"``: the joints are passive hinges over the impulse (no torque at all), the
  planar model's links alone resisting their motion (the 3-D card model's ``passive`` role);
- ``"free-rotor"``: passive hinges that carry the servos' motor rotors reflected through
  their gearboxes (MuJoCo's ``armature``): the joint's own inertia grows by that amount,
  ``M + diag(armature)`` over the joint coordinates. A servo's spring and torque act on
  the joint over the contact's milliseconds, but a spring whose period is much longer than
  the contact transmits little impulse in that time (:func:`spring_impulse_share`).

Each is the impact problem of :mod:`dynamics.impact` (slope rows made, ground rows
unilateral, the wheel spins free as a coasting robot's), solved by active-set enumeration;
the energy after it is the kinetic energy of the post-impact velocity, J. With free spins
and locked joints at rest it equals T_a; a locked joint already turning keeps its rate
here, where T_a's projection counts that rate as lost.
"""

from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np

from .errors import InputError
from .impact import ImpactProblem, ImpactResult, solve_enumeration
from .indicators import kinetic_energy, lock_rows
from .instant_indicators import WheelContact, contact_row, state_functions
from .model import JOINT_COORDS
from .platform import JOINTS, Platform

#: The joint conventions at impact (see the module docstring).
JOINT_MODELS = ("locked", "free", "free-rotor")
#: The joint models an impact prediction takes, by name, and the convention each is: ``"locked"``
#: (T_a's, rigid joints) and ``"servo"`` (servo joints: free over the impulse with their rotors).
PREDICTION_MODELS = {"locked": "locked", "servo": "free-rotor"}
#: Each joint's servo class in the simulation parameters (RE, RS, FS, FE).
SERVO_CLASS = {"RE": "elbow", "RS": "shoulder", "FS": "shoulder", "FE": "elbow"}
#: Servos per joint coordinate of the lumped planar model (left and right).
SIDES = 2


def servo_armature_kg_m2(params: Any) -> np.ndarray:
    """Reflected rotor inertia of each joint coordinate [RE, RS, FS, FE] of the lumped planar model, kg m^2:
    ``SIDES`` servos' ``servo.<class>_rotor_inertia_kg_m2`` of the simulation parameters ``params``
    (the simulation's armature: no number of its own)."""
    return np.array([SIDES * params[f"servo.{SERVO_CLASS[j]}_rotor_inertia_kg_m2"] for j in JOINTS])


def servo_gains(params: Any) -> tuple[np.ndarray, np.ndarray]:
    """Stiffness (N m/rad) and back-EMF damping (N m s, stall torque over no-load speed) of each joint
    coordinate [RE, RS, FS, FE] of the lumped planar model: ``SIDES`` servos' of the simulation
    parameters ``params`` (the simulation's position servos: no number of their own)."""
    stiffness = np.array([SIDES * params[f"servo.{SERVO_CLASS[j]}_stiffness_N_m_rad"] for j in JOINTS])
    damping = np.array([SIDES * params[f"servo.{SERVO_CLASS[j]}_torque_N_m"] / params["servo.no_load_speed_rad_s"]
                        for j in JOINTS])
    return stiffness, damping


def servo_rates_after(qdot_rad_s: Sequence[float], time_s: float, stiffness_N_m_rad: Sequence[float],
                      damping_N_m_s: Sequence[float], inertia_kg_m2: Sequence[float]) -> np.ndarray:
    """The joints' rates (rad/s, (4,)) ``time_s`` (s) after turning at ``qdot_rad_s`` (rad/s, (4,)) about
    their servos' rest: each joint a linear servo ``I e'' + c e' + k e = 0`` from ``e = 0``, ``e' = qdot``
    (``stiffness_N_m_rad`` k, ``damping_N_m_s`` c, ``inertia_kg_m2`` I, (4,) each; the torque limit and
    the gear friction left out, the joints' coupling through the body too)."""
    w0 = np.sqrt(np.asarray(stiffness_N_m_rad, dtype=float) / np.asarray(inertia_kg_m2, dtype=float))
    zeta = np.asarray(damping_N_m_s, dtype=float) / (2.0 * np.asarray(inertia_kg_m2, dtype=float) * w0)
    t = max(float(time_s), 0.0)
    out = np.empty(len(w0))
    for i, (w, z) in enumerate(zip(w0, zeta)):
        if z < 1.0:  # under-damped: a decaying oscillation
            wd = w * math.sqrt(1.0 - z * z)
            out[i] = math.exp(-z * w * t) * (math.cos(wd * t) - z * w / wd * math.sin(wd * t))
        else:  # critically or over-damped: the two real roots (their limit at z = 1)
            r = w * math.sqrt(max(z * z - 1.0, 1e-12))
            a, b = -z * w + r, -z * w - r
            out[i] = (a * math.exp(a * t) - b * math.exp(b * t)) / (a - b)
    return out * np.asarray(qdot_rad_s, dtype=float)


def joint_mass_matrix(M: np.ndarray, armature_kg_m2: Sequence[float]) -> np.ndarray:
    """``M`` (9, 9) with ``armature_kg_m2`` (4,) added to the diagonal of the joint coordinates
    [RE, RS, FS, FE] (kg m^2; of the lumped planar model: both sides' rotors)."""
    a = np.asarray(armature_kg_m2, dtype=float)
    if a.shape != (len(JOINT_COORDS),) or not np.all(np.isfinite(a)) or np.any(a < 0.0):
        raise InputError(f"armature_kg_m2 is {a.tolist()}; allowed: {len(JOINT_COORDS)} finite numbers >= 0 (kg m^2)")
    out = np.array(M, dtype=float, copy=True)
    out[list(JOINT_COORDS), list(JOINT_COORDS)] += a
    return out


def servo_friction_impulse_N_m_s(params: Any) -> np.ndarray:
    """The largest angular impulse the servos' dry gear friction exerts over an impact, per joint coordinate
    [RE, RS, FS, FE] of the lumped planar model, N m s: ``SIDES`` servos' friction torque
    (``servo.gear_friction_fraction`` of the stall torque, the simulation's ``frictionloss``) over the
    contact's time constant (``contact.time_constant_s``, the compression's duration). All the simulation
    parameters' numbers: none of its own."""
    torque = np.array([SIDES * params["servo.gear_friction_fraction"] * params[f"servo.{SERVO_CLASS[j]}_torque_N_m"]
                       for j in JOINTS])
    return torque * params["contact.time_constant_s"]


def joint_impact(M: np.ndarray, A_eq: np.ndarray, A_ineq: np.ndarray, v1: np.ndarray, joints: str,
                 armature_kg_m2: Sequence[float] | None = None,
                 friction_impulse_N_m_s: Sequence[float] | None = None) -> tuple[float, ImpactResult]:
    """The energy after an impact under the joint convention ``joints`` (:data:`JOINT_MODELS`).

    Parameters
    ----------
    M
        Planar mass matrix, shape (9, 9), kg and kg m^2 (without the servos' rotors).
    A_eq, A_ineq
        Rows of the contacts made at impact and of the unilateral contacts, shape (k, 9).
    v1
        Velocity before the impact, shape (9,), m/s and rad/s.
    joints
        ``"locked"``, ``"free"`` or ``"free-rotor"``.
    armature_kg_m2
        The joints' reflected rotor inertias (4,), kg m^2; needed for ``"free-rotor"`` only.
    friction_impulse_N_m_s
        With ``"free-rotor"``: the largest impulse the joints' dry friction exerts over the impact (4,),
        N m s (:func:`servo_friction_impulse_N_m_s`); a joint sticks (keeps its rate) while the impulse
        that holds it is within that, and slides against a friction impulse of that size otherwise
        (:func:`_with_friction`). ``None``: frictionless joints.

    Returns
    -------
    energy_J
        Kinetic energy after the impact, J, of the mass matrix the convention gives.
    result
        The impact problem's solution (post-impact velocity, impulses, active contacts).
    """
    if joints not in JOINT_MODELS:
        raise InputError(f"joints is {joints!r}; allowed: {', '.join(JOINT_MODELS)}")
    if joints == "free-rotor":
        if armature_kg_m2 is None:
            raise InputError("joints 'free-rotor' needs armature_kg_m2 (4 reflected rotor inertias, kg m^2)")
        M = joint_mass_matrix(M, armature_kg_m2)
    problem = ImpactProblem(M=M, A_eq=A_eq, A_ineq=A_ineq, A_lock=lock_rows(joints == "locked", False), v1=v1)
    result = solve_enumeration(problem)
    if joints == "free-rotor" and friction_impulse_N_m_s is not None and np.any(np.asarray(friction_impulse_N_m_s) > 0):
        result = _with_friction(problem, result, np.asarray(friction_impulse_N_m_s, dtype=float))
    return kinetic_energy(M, result.v2), result


#: Iterations of the friction's stick-slip states at most (each a solve; two or three settle them).
FRICTION_ITERATIONS = 8


def _with_friction(free: ImpactProblem, result: ImpactResult, bound: np.ndarray) -> ImpactResult:
    """The impact with Coulomb friction in the joints, impulses bounded by ``bound`` (4,), N m s.

    Each joint is sticking (locked: its rate kept, the lock's impulse within the bound) or sliding
    (a friction impulse of the bound's size against its rate after the impact; a joint turning before
    the impact slides on, its friction there over the contact's time as well). Starting from the
    frictionless joints' directions, a sliding joint whose rate turns against its friction sticks, a
    sticking joint whose lock needs more than the bound slides the way the lock held it; until no
    state changes, or a state comes back (a joint on the stick-slip boundary: the last solve kept).
    (A rigid impact has no time for a finite torque; the servo's gearbox friction
    acts over the contact's few milliseconds, which the bound carries.)
    """
    joints = list(JOINT_COORDS)
    rates = result.v2[joints]
    state = np.sign(np.where(np.abs(rates) > 1e-12, rates, 0.0))  # +1/-1 sliding, 0 sticking
    locks = lock_rows(True, False)
    seen: set[tuple[float, ...]] = set()
    for _ in range(FRICTION_ITERATIONS):
        seen.add(tuple(state))
        stick = [j for j in range(len(joints)) if state[j] == 0]
        impulse = np.zeros(len(free.v1))
        impulse[joints] = -state * bound
        v1 = free.v1 + np.linalg.solve(free.M, impulse)
        result = solve_enumeration(ImpactProblem(M=free.M, A_eq=free.A_eq, A_ineq=free.A_ineq, A_lock=locks[stick],
                                                 v1=v1))
        new = state.copy()
        moved = result.v2[joints]
        for j in range(len(joints)):
            if state[j] != 0 and np.sign(moved[j]) != state[j]:
                new[j] = 0.0
        for i, j in enumerate(stick):
            if abs(result.impulse_lock[i]) > bound[j]:
                new[j] = -np.sign(result.impulse_lock[i])
        # Settled, or back to a state already tried: a joint on the stick-slip boundary (its lock needing
        # just over the bound, its slide just reversing), whose rate is near zero either way.
        if np.array_equal(new, state) or tuple(new) in seen:
            break
        state = new
    return result


def spring_impulse_share(stiffness_N_m_rad: float, inertia_kg_m2: float, contact_time_s: float) -> float:
    """Share of a lock's impulse that a joint spring can carry over a contact, ``1 - cos(w t)``.

    A joint of inertia ``inertia_kg_m2`` on a spring ``stiffness_N_m_rad``, set moving by the
    impulse, turns as ``sin(w t)`` (``w = sqrt(k / I)``); the spring's impulse back over the
    contact time ``t`` is ``(1 - cos(w t))`` of what stopping it takes. Near 0: the joint acts
    free over the impulse; near 1: locked. Dimensionless.
    """
    if stiffness_N_m_rad < 0.0 or inertia_kg_m2 <= 0.0 or contact_time_s < 0.0:
        raise InputError(f"stiffness {stiffness_N_m_rad} N m/rad, inertia {inertia_kg_m2} kg m^2 and contact time "
                         f"{contact_time_s} s: allowed stiffness >= 0, inertia > 0, time >= 0")
    omega = math.sqrt(stiffness_N_m_rad / inertia_kg_m2)
    return 1.0 - math.cos(min(omega * contact_time_s, math.pi))


def state_energy_after(platform: Platform, g: Sequence[float], v: Sequence[float],
                       contacts: Sequence[WheelContact], joints: str,
                       armature_kg_m2: Sequence[float] | None = None,
                       friction_impulse_N_m_s: Sequence[float] | None = None) -> float:
    """:func:`joint_impact`'s energy after the impact (J) of the planar state ``g``, ``v`` (9,) meeting
    ``contacts`` (the new ones made, the others unilateral) under ``joints`` (:data:`JOINT_MODELS`)."""
    M, J_rear, J_front = (np.array(x) for x in state_functions()(np.asarray(g, dtype=float), platform.vector()))
    rows = np.array([contact_row({"rear": J_rear, "front": J_front}, c) for c in contacts]).reshape(-1, len(g))
    new = np.array([c.new for c in contacts], dtype=bool)
    return joint_impact(M, rows[new], rows[~new], np.asarray(v, dtype=float), joints, armature_kg_m2,
                        friction_impulse_N_m_s)[0]
