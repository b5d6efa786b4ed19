"""Impact and indicators of any robot card in 3-D, per physical wheel (thesis Chapter 4).

The impact problem is that of :mod:`dynamics.impact` (a QP whose KKT conditions are the
LCP (4.7)-(4.8), solved by Clarabel, by cvxpy, or by enumerating active sets):

- the wheels touching the slope at first contact must stop along its normal (``A_eq``);
- the ground contact of every wheel the robot rests on is unilateral (``A_ineq``); a
  wheel off the ground (:mod:`dynamics.robot.rest`) has no ground contact;
- locked joints keep their pre-impact rates: the card's ``locked`` joints (a coupled
  joint with its leader), and the wheel spins when ``[impact] wheel_spins`` is
  ``locked``; ``passive`` joints are free. Locked coordinates are eliminated rather than
  held by lock rows (:func:`impact_problem`): the same problem, better conditioned (wheel
  spin and link inertias are 1e5 times smaller than the body's).

Indicators, as :mod:`dynamics.indicators` defines them for the planar model, from the
projectors (4.9)-(4.10) with ``A_act`` the active contacts and the locks: ``T``, ``T_a``,
``T_c`` (the energy of ``P_c v1``, which equals ``T - T_a`` because the projectors are
M-orthogonal), ``T_a-COM = 1/2 m v_ao^2`` with ``v_ao`` the admissible velocity of the
robot's centre of mass along the slope's fall line (uphill), ``T_a-ul`` (same contacts,
locks of the joints dropped, spins per the convention) and ``T_post`` (energy of the
post-impact velocity, locks keeping their rates). With the joints locked the COM moves
with the body, so ``v_ao`` is the planar model's body-twist COM velocity.

Uniqueness. The impulses are unique when the rows of the contacts carrying them are
independent. Where they are not (a rigid body on four ground contacts, three contacts on a
line), the velocities and energies still are, but the impulses form a family; the QP
reports its minimum-norm member, and ``impulses_unique`` says so, with the rank
deficiency (rows less rank, the rank taken in the metric of the free mass matrix,
singular values below :data:`RANK_TOLERANCE` of the largest counting as zero).
"""

from __future__ import annotations

import dataclasses
from typing import Mapping

import numpy as np

from ..errors import InputError
from ..impact import ImpactProblem, ImpactResult, psd_pinv
from ..indicator_names import ImpactEnergies
from ..indicators import METHODS, kinetic_energy
from ..plausibility import check_speed
from .card import RobotCard
from .functions3d import robot_functions
from .pose import ContactPose, check_wheel_overlap, first_contact, given_joints, resolve_joints
from .rest import resting_pose
from .terrain import Terrain
from .tree import layout

#: Singular values of the active contact rows (free-mass metric) below this fraction of the largest count as zero.
RANK_TOLERANCE = 1e-6


@dataclasses.dataclass(frozen=True, kw_only=True)
class Indicators3D(ImpactEnergies):
    """Energy indicators of one robot configuration meeting one slope, per physical wheel
    (the energies and contacts every indicators result records:
    :class:`dynamics.indicator_names.ImpactEnergies`).

    Attributes
    ----------
    robot
        Robot name.
    terrain
        The slope.
    speed_m_s
        Approach speed, m/s.
    pose
        The contact pose (configuration, joint values, slope offset, wheels touching).
    T, Ta, Tc, Ta_com, Ta_ul, T_post
        Energies, J (see the module docstring).
    contacts
        Every candidate contact, ``<wheel>/slope`` (made at impact) then ``<wheel>/ground``
        of each wheel on the ground.
    active_contacts
        Contacts carrying an impulse (every slope contact made, and the active ground ones).
    impulses_Ns
        Normal impulse of every candidate contact, N s (the minimum-norm ones where they
        are not unique).
    v1, va
        Pre-impact and admissible generalized velocities, (nv,).
    impulses_unique
        Whether the active contacts' rows are independent (the impulses then unique).
    rank_deficiency
        Number of active contacts less the rank of their rows (0 when unique).
    """

    robot: str
    terrain: Terrain
    speed_m_s: float
    pose: ContactPose
    contacts: tuple[str, ...]
    impulses_unique: bool = True
    rank_deficiency: int = 0


@dataclasses.dataclass(frozen=True)
class ImpactData3D:
    """Numeric model data at a contact pose (as :func:`dynamics.robot.functions3d.robot_functions` gives it)."""

    M: np.ndarray
    A_ground: np.ndarray
    A_slope: np.ndarray
    v1: np.ndarray
    com: np.ndarray
    J_com: np.ndarray
    total_mass_kg: float


def free_coordinates(card: RobotCard, joints_locked: bool = True) -> list[int]:
    """Velocity indices that stay free at impact: the base, passive joints, spins when free
    (and every joint when ``joints_locked`` is False, as T_a-ul needs)."""
    lay = layout(card)
    locked = set()
    for name, spec in card.joints.items():
        if (joints_locked and spec.role == "locked") or (card.spins_locked and spec.role == "spin"):
            locked.add(lay.velocity_index(name))
    return [i for i in range(lay.nv) if i not in locked]


def contact_pose(card: RobotCard, terrain: Terrain, joints: Mapping[str, float] | None = None,
                 p: np.ndarray | None = None, speed_m_s: float = 1.0) -> tuple[ContactPose, ImpactData3D]:
    """The contact pose and the model's numeric data there."""
    p = card.parameter_vector() if p is None else np.asarray(p, dtype=float)
    values = resolve_joints(card, joints)
    rest = resting_pose(card, values, p)
    config = rest.config
    out = robot_functions(card).impact(config, p, terrain.normal, speed_m_s)
    M, A_ground, A_slope, h_slope, v1, com, J_com, centres, axes = out
    check_wheel_overlap(card, centres, axes, values)
    offset, touching, clearance = first_contact(card, terrain, h_slope, centres)
    pose = ContactPose(config, given_joints(card, config), offset, touching, clearance, rest.supporting)
    mass = float(robot_functions(card).total_mass(p)[0][0])
    return pose, ImpactData3D(M, A_ground, A_slope, v1, com, J_com, mass)


def impact_problem(card: RobotCard, pose: ContactPose, data: ImpactData3D, joints_locked: bool = True) -> ImpactProblem:
    """The impact problem at a contact pose, in the free coordinates (see the module docstring).

    A lock keeps its coordinate's pre-impact rate; the contact rows have no component
    along the spins (:mod:`dynamics.robot.model3d`) and the joints' rates are zero, so the
    locked coordinates drop out and the problem is the free coordinates' own.
    """
    free = free_coordinates(card, joints_locked)
    touching = [i for i, w in enumerate(card.wheels) if w.name in pose.touching]
    return ImpactProblem(M=data.M[np.ix_(free, free)], A_eq=data.A_slope[np.ix_(touching, free)],
                         A_ineq=data.A_ground[np.ix_(supporting_rows(card, pose), free)],
                         A_lock=np.zeros((0, len(free))), v1=data.v1[free])


def supporting_rows(card: RobotCard, pose: ContactPose) -> list[int]:
    """Indices (card order) of the wheels on the ground, whose ground contacts enter the impact."""
    return [i for i, w in enumerate(card.wheels) if w.name in pose.supporting]


def rank_deficiency(M: np.ndarray, rows: np.ndarray, free: list[int]) -> int:
    """Number of ``rows`` (k, nv) less their rank in the free coordinates' mass metric
    (singular values of ``rows_f L^-T``, ``M_ff = L L^T``, below :data:`RANK_TOLERANCE` of
    the largest are zero): how many impulses the impact leaves undetermined."""
    if len(rows) == 0:
        return 0
    chol = np.linalg.cholesky(M[np.ix_(free, free)])
    scaled = np.linalg.solve(chol, rows[:, free].T)
    sigma = np.linalg.svd(scaled, compute_uv=False)
    return int(len(rows) - np.sum(sigma > RANK_TOLERANCE * sigma[0]))


def admissible_velocity(M: np.ndarray, v1: np.ndarray, rows: np.ndarray, free: list[int]) -> np.ndarray:
    """``P_a v1`` (nv,) for the contact ``rows`` and the locks of every coordinate not in ``free``.

    In the free coordinates this is the M_ff-projection of the velocity whose momentum is
    that of ``v1``, ``M_ff^-1 (M v1)_f``, onto the rows' null space; locked rates are 0.
    """
    M_ff, A_f = M[np.ix_(free, free)], rows[:, free]
    # P_a start = start - M_ff^-1 A_f^T G^+ A_f start (G = A_f M_ff^-1 A_f^T, eqs. (4.9)-(4.10)),
    # applied to the vector rather than formed: one solve for the momentum and the rows.
    solved = np.linalg.solve(M_ff, np.column_stack([(M @ v1)[free], A_f.T]))
    start, Minv_AT = solved[:, 0], solved[:, 1:]
    va = np.zeros_like(v1)
    va[free] = start - Minv_AT @ (psd_pinv(A_f @ Minv_AT) @ (A_f @ start)) if len(A_f) else start
    return va


def active_rows(card: RobotCard, pose: ContactPose, data: ImpactData3D, impact: ImpactResult) -> np.ndarray:
    """Rows (k, nv) of the contacts carrying an impulse: the slope's, then the active ground ones."""
    touching = [i for i, w in enumerate(card.wheels) if w.name in pose.touching]
    ground = data.A_ground[supporting_rows(card, pose)]
    return np.vstack([data.A_slope[touching], ground[impact.active_ineq]])


def indicators_from_data(card: RobotCard, terrain: Terrain, pose: ContactPose, data: ImpactData3D,
                         method: str = "qp") -> tuple[dict[str, float], ImpactResult, np.ndarray, np.ndarray]:
    """Energies, the impact solution, the post-impact and the admissible velocities at a contact pose."""
    if method not in METHODS:
        raise InputError(f"impact method is {method!r}; allowed: {', '.join(METHODS)}")
    free = free_coordinates(card)
    problem = impact_problem(card, pose, data)
    impact = METHODS[method](problem)
    v2 = data.v1.copy()
    v2[free] = impact.v2
    contacts = active_rows(card, pose, data, impact)
    va = admissible_velocity(data.M, data.v1, contacts, free)
    va_ul = admissible_velocity(data.M, data.v1, contacts, free_coordinates(card, joints_locked=False))
    v_along = float((data.J_com @ va) @ terrain.uphill)
    # T_c from the constrained part itself, so T = T_a + T_c checks the projectors' M-orthogonality.
    energies = {"T": kinetic_energy(data.M, data.v1), "Ta": kinetic_energy(data.M, va),
                "Tc": kinetic_energy(data.M, data.v1 - va), "Ta_com": 0.5 * data.total_mass_kg * v_along**2,
                "Ta_ul": kinetic_energy(data.M, va_ul), "T_post": kinetic_energy(data.M, v2)}
    return energies, impact, v2, va


def evaluate3d(card: RobotCard, terrain: Terrain, joints: Mapping[str, float] | None = None,
               speed_m_s: float | None = None, p: np.ndarray | None = None, method: str = "qp") -> Indicators3D:
    """Every indicator of a robot configuration meeting a slope.

    Parameters
    ----------
    card
        The robot (its joint roles say what is locked at impact).
    terrain
        The slope.
    joints
        Given joint values (rad; m for prismatic joints) by joint or group name, each
        within the card's limits (:func:`dynamics.robot.pose.resolve_joints`); the
        card's defaults for the others.
    speed_m_s
        Approach speed, m/s; defaults to the card's.
    p
        Design parameter values (card order); defaults to the card's.
    method
        Impact solver: ``qp``, ``cvxpy`` or ``enumeration``.

    Raises
    ------
    InputError
        For a bad value, and for a joint value outside the card's limits, as
        :func:`dynamics.indicators.evaluate` refuses one outside a platform's.
    PoseError, ImpactError
    """
    speed = card.speed_m_s if speed_m_s is None else check_speed(speed_m_s)
    pose, data = contact_pose(card, terrain, joints, p, speed)
    energies, impact, _, va = indicators_from_data(card, terrain, pose, data, method)
    names = [f"{w}/slope" for w in pose.touching] + [f"{w}/ground" for w in pose.supporting]
    impulses = np.concatenate([impact.impulse_eq, impact.impulse_ineq])
    active = tuple(n for n, on in zip(names, [True] * len(pose.touching) + list(impact.active_ineq)) if on)
    deficiency = rank_deficiency(data.M, active_rows(card, pose, data, impact), free_coordinates(card))
    return Indicators3D(robot=card.name, terrain=terrain, speed_m_s=speed, pose=pose, contacts=tuple(names),
                        active_contacts=active, impulses_Ns={n: float(v) for n, v in zip(names, impulses)},
                        v1=data.v1, va=va, impulses_unique=deficiency == 0, rank_deficiency=deficiency, **energies)
