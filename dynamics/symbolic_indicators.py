"""Indicators as smooth CasADi expressions, for one fixed set of active contacts.

T_a is piecewise smooth in the configuration: smooth while the set of ground contacts
that carry an impulse stays the same, continuous across a change of set. For a fixed set
``S`` the impact is an equality-constrained problem with a closed-form solution, so T_a,
T_a-COM and T_a-ul are smooth expressions of (q, p, theta, speed), and the LCP's sign
conditions (impulses of the contacts in ``S`` non-negative, normal velocities of the
others non-negative) are smooth constraints that say where ``S`` is the right set.

Locking a coordinate is done by dropping it, which keeps the linear solves at 5 x 5 (or
3 x 3 with the wheel spins locked too). Two velocities come out of one factorisation:

- the post-impact velocity of the impact problem, in which a lock keeps its rate: the
  free coordinates start from their own pre-impact rates (the contact rows have no
  component along the spins, and the joint rates are zero), and the impulses and the
  LCP's sign conditions are those of this problem;
- the admissible velocity ``P_a v1`` of the projectors (4.9)-(4.10), in which a lock row
  of ``A_act`` brings its rate to zero: the free coordinates start from
  ``M_ff^-1 (M v1)_f``, the momentum of the whole pre-impact motion. With zero rates on
  every locked coordinate (free wheel spins) both starts are the same.

The solves use an LDL^T factorisation (M is symmetric positive definite, so
no pivoting is needed): the expression and its Hessian come out about half the size of
CasADi's generic symbolic QR solve, which is what the NLP solvers evaluate every
iteration.
"""

from __future__ import annotations

import dataclasses
import itertools
from typing import Sequence

import casadi as ca

from .indicator_names import needed, with_derived
from .model import CONTACTS, JOINT_COORDS, N_COORDS, SPIN_COORDS


def free_coordinates(joints_locked: bool = True, spins_locked: bool = False) -> list[int]:
    """Indices of the coordinates that stay free at impact."""
    locked = (JOINT_COORDS if joints_locked else ()) + (SPIN_COORDS if spins_locked else ())
    return [i for i in range(N_COORDS) if i not in locked]


GROUND_CONTACTS = CONTACTS[1:]
#: Candidate sets of active ground contacts, as masks over GROUND_CONTACTS.
ACTIVE_SETS: tuple[tuple[bool, bool], ...] = tuple(itertools.product((False, True), repeat=2))


def active_set_name(active: tuple[bool, ...]) -> str:
    """Human-readable name of a set of active contacts, e.g. ``front_slope+rear_ground``."""
    return "+".join(["front_slope", *(c for c, on in zip(GROUND_CONTACTS, active) if on)])


@dataclasses.dataclass
class SymbolicIndicators:
    """Indicators and LCP sign conditions for one active set, as SX.

    Attributes
    ----------
    values
        ``{"Ta", "Ta_com", "Ta_ul", "T"}``, J.
    sign_conditions
        Named expressions ``>= 0`` where the active set is consistent: impulses (N s) of
        the active contacts, post-impact normal velocities (m/s) of the inactive ones.
    """

    values: dict[str, ca.SX]
    sign_conditions: dict[str, ca.SX]


def spd_solve(M: ca.SX, B: ca.SX) -> ca.SX:
    """``M^-1 B`` for a symmetric positive definite ``M`` (n, n), by CasADi's symbolic
    LDL^T (ordering from the sparsity pattern only, no numeric pivoting, which positive
    definiteness makes unnecessary).

    Parameters
    ----------
    M
        Symmetric positive definite matrix, shape (n, n); only its upper triangle is read.
    B
        Right-hand sides, shape (n, k).
    """
    D, LT, order = ca.ldl(M)
    return ca.ldl_solve(B, D, LT, order)


def _locked_share(M: ca.SX, v1: ca.SX, v2_f: ca.SX, free: list[int]) -> ca.SX:
    """Kinetic energy of ``[v2_f; v1_locked]`` minus that of ``v2_f`` alone, J."""
    locked = [i for i in range(M.shape[0]) if i not in free]
    if not locked:
        return ca.SX(0)
    v_l = v1[locked]
    return ca.dot(v2_f, M[free, locked] @ v_l) + 0.5 * ca.dot(v_l, M[locked, locked] @ v_l)


def _equality_impact(M: ca.SX, A_S: ca.SX, v1: ca.SX) -> tuple[ca.SX, ca.SX]:
    """Post-impact velocity and impulses with rows ``A_S`` brought to zero velocity."""
    X = spd_solve(M, A_S.T)
    lead = A_S @ X
    impulses = spd_solve(lead, -(A_S @ v1))
    return v1 + X @ impulses, impulses


def _momentum_start(M: ca.SX, v1: ca.SX, free: list[int], spins_locked: bool) -> ca.SX:
    """Free-coordinate velocity whose momentum is that of ``v1``: ``M_ff^-1 (M v1)_f``.

    Only locked coordinates with a non-zero pre-impact rate (the wheel spins, when
    locked) make it differ from ``v1_f``; otherwise ``v1_f`` is returned as is.
    """
    if not spins_locked:
        return v1[free]
    return spd_solve(M[free, free], (M @ v1)[free])


def symbolic_indicators(
    M: ca.SX, A: ca.SX, v1: ca.SX, g: ca.SX, com: ca.SX, theta: ca.SX, total_mass: ca.SX,
    active: tuple[bool, bool], wanted: Sequence[str] = ("Ta", "Ta_com", "Ta_ul", "T"),
    spins_locked: bool = False,
) -> SymbolicIndicators:
    """Indicators of the vehicle for the ground contacts ``active`` (see module docstring).

    Parameters
    ----------
    M, A, v1, g, com
        Mass matrix (9, 9), contact rows (3, 9), pre-impact velocity (9,), contact pose
        (9,) and vehicle COM (2,), as from :func:`dynamics.model.symbolic_impact_data`.
    theta
        Slope angle, rad.
    total_mass
        Vehicle mass, kg.
    active
        Which of ``front_ground``, ``rear_ground`` carry an impulse.
    wanted
        Indicators to build (``values`` holds these only), those of
        :data:`dynamics.indicator_names.DERIVED` among them: building T_a-ul's 9 x 9
        solve takes longer than the rest together. ``"T_post"`` is the kinetic energy of
        the post-impact velocity (see the module docstring).
    spins_locked
        Whether the wheel spins are locked at impact.
    """
    rows = [0] + [i + 1 for i, on in enumerate(active) if on]
    free = free_coordinates(True, spins_locked)
    M_f, A_f, v1_f = M[free, free], A[:, free], v1[free]
    X = spd_solve(M_f, A_f[rows, :].T)
    lead = A_f[rows, :] @ X
    impulses = spd_solve(lead, -(A_f[rows, :] @ v1_f))
    v2_f = v1_f + X @ impulses
    start = _momentum_start(M, v1, free, spins_locked)
    va_f = v2_f if not spins_locked else start + X @ spd_solve(lead, -(A_f[rows, :] @ start))
    Ta = 0.5 * ca.dot(va_f, M_f @ va_f)
    # va_f starts with [xdot, zdot, pitch rate]; the COM moves with the body twist.
    xdot, zdot, rate = va_f[0], va_f[1], va_f[2]
    v_com = ca.vertcat(xdot - rate * (com[1] - g[1]), zdot + rate * (com[0] - g[0]))
    v_along = ca.dot(v_com, ca.vertcat(ca.cos(theta), ca.sin(theta)))
    signs: dict[str, ca.SX] = {"lcp_impulse_front_slope": impulses[0]}
    k = 1
    for name, on, row in zip(GROUND_CONTACTS, active, (1, 2)):
        if on:
            signs[f"lcp_impulse_{name}"] = impulses[k]
            k += 1
        else:
            signs[f"lcp_velocity_{name}"] = A_f[row, :] @ v2_f
    wanted, asked = needed(wanted), wanted
    values = {"Ta": Ta, "Ta_com": 0.5 * total_mass * v_along**2, "T": 0.5 * ca.dot(v1, M @ v1)}
    if "T_post" in wanted:
        # Locked coordinates keep their pre-impact rates: the spins' share is added back.
        values["T_post"] = 0.5 * ca.dot(v2_f, M_f @ v2_f) + _locked_share(M, v1, v2_f, free)
    if "Ta_ul" in wanted:
        free_ul = free_coordinates(False, spins_locked)
        M_u, A_u = M[free_ul, free_ul], A[rows, :][:, free_ul]
        va_ul, _ = _equality_impact(M_u, A_u, _momentum_start(M, v1, free_ul, spins_locked))
        values["Ta_ul"] = 0.5 * ca.dot(va_ul, M_u @ va_ul)
    with_derived(values, asked)
    return SymbolicIndicators({k: v for k, v in values.items() if k in asked}, signs)
