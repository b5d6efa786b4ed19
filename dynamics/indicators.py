"""Admissible and constrained kinetic energy at the onset of contact (thesis 4.4).

With the active contact rows and the joint locks collected in ``A_act``, the
mass-orthogonal projectors (4.9)-(4.10)::

    P_c = M^-1 A_act^T (A_act M^-1 A_act^T)^+ A_act,    P_a = I - P_c

split the pre-impact velocity into admissible ``v_a = P_a v1`` and constrained
``v_c = P_c v1`` parts with ``T = T_a + T_c`` (4.11). The pseudo-inverse keeps the
projectors defined when active rows are dependent.

Indicators:

- ``T_a``: admissible kinetic energy, joints locked (the energy that survives impact).
- ``T_c``: constrained kinetic energy, lost in the impact.
- ``T_a-COM``: ``1/2 m v_ao^2``, ``v_ao`` the admissible velocity of the vehicle COM
  (from the body twist in ``v_a``) along the slope (4.12).
- ``T_a-ul``: as ``T_a`` with the joint locks dropped from ``A_act``, same contacts
  (the wheel spins keep the platform's convention).
- ``climb``: the predicted driven climb energy U_climb of :mod:`dynamics.climb_indicator`
  (geometry, traction and drive; not an impact quantity).
- ``T_post``: kinetic energy of the post-impact velocity of the impact problem, in which
  a lock keeps its rate. With free wheel spins it equals ``T_a``; with locked spins the
  spin rates survive the impact, so ``T_post`` exceeds ``T_a``, whose projector counts
  the spin energy in ``T_c``. A simulation's energy just after impact compares with
  ``T_post``.

Which joints are locked follows the platform's :class:`dynamics.platform.ImpactConvention`:
the suspension joints always, the wheel spins when ``spins_locked``. The active contacts
are those of the impact problem (locks keeping their rates), the thesis's LCP (4.7)-(4.8).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Sequence

import numpy as np

from .climb_indicator import numeric_climb
from .errors import InputError, PoseError
from .indicator_names import ImpactEnergies
from .impact import ImpactProblem, ImpactResult, psd_pinv, solve_cvxpy, solve_enumeration, solve_qp
from .model import CONTACTS, JOINT_COORDS, N_COORDS, SPIN_COORDS, model_functions
from .plausibility import check_angle, check_joint_value, check_speed
from .platform import JOINTS, Platform, require_platform

#: Lock rows of the suspension joints, shape (4, 9).
LOCK_ROWS = np.eye(N_COORDS)[list(JOINT_COORDS)]
#: Lock rows of the wheel spins, shape (2, 9).
SPIN_LOCK_ROWS = np.eye(N_COORDS)[list(SPIN_COORDS)]
#: Impact solvers: the QP (Clarabel), the same QP stated in cvxpy, the LCP active-set enumeration.
METHODS = {"qp": solve_qp, "cvxpy": solve_cvxpy, "enumeration": solve_enumeration}
#: The planar impact has two ground contacts: four active sets, which the enumeration tries
#: as fast as Clarabel solves the QP, exactly, and without loading scipy's sparse matrices
#: and Clarabel (a fifth of a second at start-up). The QP is the check.
DEFAULT_METHOD = "enumeration"


@dataclasses.dataclass(frozen=True, kw_only=True)
class Indicators(ImpactEnergies):
    """Energy indicators of one configuration meeting one slope (the energies and contacts
    every indicators result records: :class:`dynamics.indicator_names.ImpactEnergies`).

    Attributes
    ----------
    q_rad
        Joint angles [RE, RS, FS, FE], rad, shape (4,).
    angle_rad
        Slope angle, rad.
    speed_m_s
        Approach speed, m/s.
    T, Ta, Tc, Ta_com, Ta_ul
        Pre-impact, admissible, constrained, admissible-along-slope-at-COM and
        unlocked-admissible kinetic energies, J.
    T_post
        Kinetic energy of the post-impact velocity (locks keep their rates), J.
    climb
        Predicted driven climb energy U_climb (:mod:`dynamics.climb_indicator`, the
        built-in simulation parameters' drive, friction and fixed-time protocol), J.
    active_contacts
        Contacts carrying an impulse (``front_slope`` always).
    impulses_Ns
        Normal impulse per physical wheel at each contact, N s (half the lumped value).
    v1, va
        Pre-impact and admissible generalized velocities, shape (9,).
    """

    q_rad: np.ndarray
    angle_rad: float
    speed_m_s: float
    climb: float


def kinetic_energy(M: np.ndarray, v: np.ndarray) -> float:
    """``1/2 v^T M v``, J."""
    return 0.5 * float(v @ M @ v)


def projectors(M: np.ndarray, A_act: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Admissible and constrained projectors ``(P_a, P_c)``, each shape (n, n), eqs. (4.9)-(4.10)."""
    Minv_AT = np.linalg.solve(M, A_act.T)
    lead = A_act @ Minv_AT
    P_c = Minv_AT @ psd_pinv(lead) @ A_act
    return np.eye(M.shape[0]) - P_c, P_c


def admissible_energy(M: np.ndarray, A_act: np.ndarray, v1: np.ndarray) -> tuple[float, np.ndarray]:
    """``(T_a, v_a)`` for the active rows ``A_act``."""
    P_a, _ = projectors(M, A_act)
    va = P_a @ v1
    return kinetic_energy(M, va), va


def check_inputs(q_rad: Sequence[float], angle_rad: float, speed_m_s: float) -> np.ndarray:
    """Validate joint angles (each within one turn), slope angle and speed; return q as a
    float array. The joint limits are a platform's: an evaluation reports values outside them
    as infeasible (:func:`optim.feasibility.check_feasibility`).

    Raises
    ------
    InputError
        One line naming the bad value and what is allowed.
    """
    try:
        q = np.asarray(q_rad, dtype=float).ravel()
    except (TypeError, ValueError, OverflowError):
        raise InputError(f"joint angles must be 4 numbers [RE, RS, FS, FE] in rad, got {str(q_rad)[:60]!r}") from None
    if q.shape != (4,):
        raise InputError(f"joint angles must be 4 values [RE, RS, FS, FE], got {q.size}")
    if not np.all(np.isfinite(q)):
        raise InputError(f"joint angles must be finite numbers, got {q.tolist()}")
    for joint, value in zip(JOINTS, q):
        check_joint_value(f"joint {joint}", value)
    check_angle(angle_rad)
    check_speed(speed_m_s)
    return q


def as_number(name: str, value: float) -> float:
    """``value`` as a float, or an :class:`InputError` naming it (a bool is not a number, nor
    is text: ``float("0.5")`` would pass a string where a number of radians is meant)."""
    if isinstance(value, (bool, str, bytes)):
        raise InputError(f"{name} must be a number, got {value!r}")
    try:
        return float(value)
    except (TypeError, ValueError, OverflowError):
        raise InputError(f"{name} must be a number, got {str(value)[:40]!r}") from None


def check_pose(g: np.ndarray, wheels: np.ndarray, p: Platform, q: np.ndarray) -> None:
    """Reject configurations whose contact pose is undefined or whose wheels overlap."""
    gap = wheels[0, 1] - wheels[0, 0]
    radii = p.parameters["rear.wheel.radius_m"] + p.parameters["front.wheel.radius_m"]
    if not np.all(np.isfinite(g)):
        raise PoseError(f"configuration [{_q_text(q)}] has no contact pose with both wheel pairs on the ground")
    if not abs(g[2]) < math.pi / 2:
        raise PoseError(
            f"configuration [{_q_text(q)}] puts the front wheel behind (or above) the rear one in the body frame; "
            f"with both on the ground the body would pitch {math.degrees(g[2]):.4g} deg, beyond +-90 deg"
        )
    if gap < radii:
        raise PoseError(
            f"configuration [{_q_text(q)}] puts the front wheel {gap:.4f} m ahead of the rear one; "
            f"at least {radii:.4f} m (the sum of the radii) is needed so the wheels do not overlap"
        )


def _q_text(q: np.ndarray) -> str:
    """``RE=45, RS=45, ...`` (deg), for messages; built only when one is raised."""
    return ", ".join(f"{j}={math.degrees(v):.4g}" for j, v in zip(JOINTS, q))


def lock_rows(joints: bool = True, spins: bool = False) -> np.ndarray:
    """Lock rows of the suspension joints and (or) the wheel spins, shape (k, 9)."""
    return np.vstack([LOCK_ROWS[: 4 * joints], SPIN_LOCK_ROWS[: 2 * spins]])


def impact_problem(M: np.ndarray, A: np.ndarray, v1: np.ndarray, locked: bool = True,
                   spins_locked: bool = False) -> ImpactProblem:
    """The vehicle's impact problem: slope row made, ground rows unilateral, joints locked
    (``locked``), wheel spins locked (``spins_locked``)."""
    return ImpactProblem(M=M, A_eq=A[:1], A_ineq=A[1:], A_lock=lock_rows(locked, spins_locked), v1=v1)


def indicators_from_data(
    M: np.ndarray,
    A: np.ndarray,
    v1: np.ndarray,
    g: np.ndarray,
    com: np.ndarray,
    angle_rad: float,
    total_mass_kg: float,
    method: str = DEFAULT_METHOD,
    spins_locked: bool = False,
) -> tuple[dict[str, float], ImpactResult, np.ndarray]:
    """Indicators from the model data at the contact pose.

    Parameters
    ----------
    M, A, v1, g, com
        Mass matrix (9, 9), contact rows (3, 9), pre-impact velocity (9,), contact pose
        (9,) and vehicle COM (2,).
    angle_rad
        Slope angle, rad.
    total_mass_kg
        Vehicle mass, kg.
    method
        Impact solver (see :data:`METHODS`).
    spins_locked
        Whether the wheel spins are locked at impact.

    Returns
    -------
    energies
        ``T, Ta, Tc, Ta_com, Ta_ul, T_post`` in J.
    impact
        Solution of the locked-joint impact problem.
    va
        Admissible velocity, shape (9,).
    """
    if not isinstance(method, str) or method not in METHODS:
        raise InputError(f"impact method is {method!r}; allowed: {', '.join(METHODS)}")
    problem = impact_problem(M, A, v1, True, spins_locked)
    impact = METHODS[method](problem)
    contacts = np.vstack([A[:1], A[1:][impact.active_ineq]])
    T = kinetic_energy(M, v1)
    Ta, va = admissible_energy(M, np.vstack([contacts, problem.A_lock]), v1)
    Ta_ul, _ = admissible_energy(M, np.vstack([contacts, lock_rows(False, spins_locked)]), v1)
    energies = {"T": T, "Ta": Ta, "Tc": T - Ta, "Ta_com": com_energy(va, g, com, angle_rad, total_mass_kg),
                "Ta_ul": Ta_ul, "T_post": kinetic_energy(M, impact.v2)}
    return energies, impact, va


def com_energy(va: np.ndarray, g: np.ndarray, com: np.ndarray, angle_rad: float, total_mass_kg: float) -> float:
    """``T_a-COM = 1/2 m v_ao^2`` (4.12), J: ``v_ao`` the velocity along the slope of the
    vehicle COM ``com`` (2,), m, from the body twist in the admissible velocity ``va`` (9,)
    at the pose ``g`` (9,)."""
    xdot, zdot, pitch_rate = va[0], va[1], va[2]
    v_com = np.array([xdot - pitch_rate * (com[1] - g[1]), zdot + pitch_rate * (com[0] - g[0])])
    v_along = float(v_com @ np.array([math.cos(angle_rad), math.sin(angle_rad)]))
    return 0.5 * total_mass_kg * v_along**2


def make_indicators(q: np.ndarray, angle_rad: float, speed_m_s: float, energies: dict[str, float],
                    impact: ImpactResult, v1: np.ndarray, va: np.ndarray) -> Indicators:
    """The :class:`Indicators` of energies (J) and an impact solution: impulses per
    physical wheel (half the lumped value), the contacts that carry one."""
    impulses = np.concatenate([impact.impulse_eq, impact.impulse_ineq]) / 2.0
    active = ("front_slope",) + tuple(c for c, on in zip(CONTACTS[1:], impact.active_ineq) if on)
    return Indicators(q_rad=q, angle_rad=float(angle_rad), speed_m_s=speed_m_s, active_contacts=active,
                      impulses_Ns={c: float(v) for c, v in zip(CONTACTS, impulses)}, v1=v1, va=va, **energies)


def evaluate(
    platform: Platform,
    q_rad: Sequence[float],
    angle_rad: float,
    speed_m_s: float | None = None,
    method: str = DEFAULT_METHOD,
) -> Indicators:
    """Evaluate every indicator for a configuration meeting a slope.

    Parameters
    ----------
    platform
        Vehicle description.
    q_rad
        Joint angles [RE, RS, FS, FE], rad.
    angle_rad
        Slope angle, rad, in (0, pi/2).
    speed_m_s
        Approach speed, m/s; defaults to the platform's.
    method
        Impact solver: ``"enumeration"`` (LCP active sets, the default:
        :data:`DEFAULT_METHOD`), ``"qp"`` (Clarabel) or ``"cvxpy"`` (the same QP through
        cvxpy).

    Raises
    ------
    InputError
        For a bad value (a joint angle beyond one turn, an angle or speed out of range).
        Joint angles outside the platform's joint limits are evaluated:
        :func:`optim.feasibility.check_feasibility` reports them, as it reports a body in
        the terrain.
    PoseError, ImpactError
    """
    platform = require_platform(platform)
    speed = platform.speed_m_s if speed_m_s is None else as_number("speed", speed_m_s)
    angle_rad = as_number("obstacle angle", angle_rad)
    q = check_inputs(q_rad, angle_rad, speed)
    fn = model_functions(platform.wheels_rolling)
    M, A, v1, g, com, wheels = fn.impact_numeric(q, platform.vector(), angle_rad, speed)
    check_pose(g, wheels, platform, q)
    energies, impact, va = indicators_from_data(M, A, v1, g, com, angle_rad, platform.lumped_mass_kg(), method,
                                                platform.spins_locked)
    energies["climb"] = numeric_climb(wheels, com, angle_rad, platform.lumped_mass_kg(),
                                      platform.parameters["front.wheel.radius_m"])
    return make_indicators(q, angle_rad, speed, energies, impact, v1, va)
