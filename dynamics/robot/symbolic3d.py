"""3-D indicators as smooth CasADi expressions, with the contact sets as parameters.

The planar closed forms (:mod:`dynamics.symbolic_indicators`) build one expression per
set of active contacts. A 3-D robot has a slope contact and a ground contact per wheel,
so 2^(2 nw) sets: too many expressions to build. Here the sets are *masks* (numbers used
as 0 or 1) that enter one expression. With ``L = A M_ff^-1 A^T`` the Delassus matrix of
all contact rows ``A`` in the free coordinates, ``b = A v`` the rows' approach
velocities and ``D`` the diagonal of the mask, the impulses solve::

    (D L D + I - D) lambda = -D b

whose solution is the impact's impulses on the masked rows and zero on the others (the
matrix is the masked rows' Delassus matrix padded with the identity). Switching sets
changes parameters, not expressions. The LCP's sign conditions are
``m lambda + (1 - m) (b + L lambda) >= 0`` per row: an impulse for an active row, the
post-impact normal velocity ``A v2 = b + L lambda`` for an inactive one. The energy lost
is ``T_c = -1/2 b^T D lambda``, so ``T_a = T(v) - T_c`` needs no velocity at all.

Rows are the slope contacts (one per wheel, masked by the first-contact set) then the
ground contacts (masked by the active ground set); a row outside the first-contact set
carries no condition and reads 1, a constant slack (a constant 0 >= 0 would pin an
interior-point solver). Locked coordinates are eliminated (as in
:mod:`dynamics.robot.indicators3d`); ``T_a`` projects ``v = M_ff^-1 (M v1)_f``, the
velocity whose momentum is that of ``v1``, which is ``v1_f`` when no locked coordinate
moves. Free wheel spins have no column in any contact row (:mod:`dynamics.robot.model3d`)
and no coupling among themselves, so they are eliminated too: the rest of the free
coordinates see the Schur complement ``M_bb - sum_s M_bs M_sb / M_ss`` (one rank-one
update per wheel), which keeps the linear solves at the size of the base and the
passive joints.
"""

from __future__ import annotations

import dataclasses
from typing import Sequence

import casadi as ca

from ..indicator_names import needed, with_derived
from ..symbolic_indicators import spd_solve


@dataclasses.dataclass
class MaskedImpact:
    """Indicators and sign conditions of a masked impact, SX.

    Attributes
    ----------
    values
        The requested indicators among ``Ta``, ``Ta_com``, ``Ta_ul`` and ``T``, J.
    conditions
        Per contact row, ``>= 0`` where the masks are the consistent sets.
    """

    values: dict[str, ca.SX]
    conditions: ca.SX


@dataclasses.dataclass
class _Reduced:
    """The free coordinates with the free spins eliminated: mass, rows, start velocity."""

    body: list[int]
    spins: list[int]
    M_eff: ca.SX
    A: ca.SX
    start: ca.SX


def _reduce(M: ca.SX, A: ca.SX, v1: ca.SX, free: Sequence[int], spins: Sequence[int], moving_locks: bool) -> _Reduced:
    """The reduced coordinates; ``start`` is the momentum start when ``moving_locks``, else ``v1``."""
    free_spins = [i for i in free if i in spins]
    body = [i for i in free if i not in free_spins]
    start = spd_solve(M[free, free], (M @ v1)[free]) if moving_locks else v1[free]
    start_body = start[[free.index(i) for i in body]]
    M_eff = M[body, body]
    for s in free_spins:
        coupling = M[body, s]
        M_eff = M_eff - coupling @ coupling.T / M[s, s]
    return _Reduced(body, free_spins, M_eff, A[:, body], start_body)


def _masked(red: _Reduced, mask: ca.SX, start: ca.SX | None = None) -> tuple[ca.SX, ca.SX, ca.SX, ca.SX]:
    """Delassus matrix L, approach velocities b, impulses and the lost energy T_c (from ``start``)."""
    start = red.start if start is None else start
    X = spd_solve(red.M_eff, red.A.T)
    L = red.A @ X
    b = red.A @ start
    D = ca.diag(mask)
    impulses = spd_solve(D @ L @ D + ca.SX.eye(L.shape[0]) - D, -(D @ b))
    return L, b, impulses, -0.5 * ca.dot(mask * b, impulses)


def _spins_follow(M: ca.SX, v1: ca.SX, red: _Reduced, va_body: ca.SX, moving_locks: bool) -> ca.SX:
    """The full admissible velocity: eliminated spins follow the body (their momentum balance with it)."""
    va = ca.SX.zeros(M.shape[0])
    va[red.body] = va_body
    for s in red.spins:
        base = 0 if moving_locks else v1[s]
        va[s] = base - (M[s, red.body] @ (va_body - red.start)) / M[s, s]
    return va


def masked_indicators(M: ca.SX, A: ca.SX, v1: ca.SX, mask: ca.SX, first: ca.SX, free: Sequence[int],
                      spins: Sequence[int], J_com: ca.SX, uphill: ca.SX, total_mass: ca.SX, moving_locks: bool,
                      free_unlocked: Sequence[int] | None = None,
                      wanted: Sequence[str] = ("Ta", "Ta_com", "T")) -> MaskedImpact:
    """Indicators for the contact rows ``A`` (k, nv) under the row ``mask`` (k,).

    Parameters
    ----------
    M, v1
        Mass matrix (nv, nv) and pre-impact velocity (nv,).
    A, mask
        Contact rows, slope then ground, and their mask (1: in the set).
    first
        Per row, 1 if the row carries conditions (ground rows, and the first-contact slope rows).
    free
        Free coordinates at impact (velocity indices).
    spins
        Velocity indices of the wheel spins (columns of ``A`` that are zero).
    J_com, uphill, total_mass
        COM Jacobian (3, nv), the slope's uphill fall line (3,), mass (kg) for T_a-COM.
    moving_locks
        Whether a locked coordinate has a pre-impact rate (locked wheel spins): the LCP's
        conditions then come from the impact in which locks keep their rates (free
        coordinates start from ``v1``), T_a from the momentum start.
    free_unlocked
        Free coordinates with the joints unlocked, for ``Ta_ul``.
    wanted
        Indicators to build, those of :data:`dynamics.indicator_names.DERIVED` among them.
    """
    wanted, asked = needed(wanted), wanted
    free = list(free)
    red = _reduce(M, A, v1, free, spins, moving_locks)
    impact_start = v1[red.body]
    L, b, impulses, _ = _masked(red, mask, impact_start)
    conditions = first * (mask * impulses + (1 - mask) * (b + L @ impulses)) + (1 - first)
    T = 0.5 * ca.dot(v1, M @ v1)
    T_start = T if not moving_locks else _start_energy(M, v1, free)
    projection = impulses if not moving_locks else _masked(red, mask)[2]
    T_c = -0.5 * ca.dot(mask * (red.A @ red.start), projection)
    values = {"T": T, "Ta": T_start - T_c}
    if "Ta_com" in wanted:
        va_body = red.start + spd_solve(red.M_eff, red.A.T @ projection)
        va = _spins_follow(M, v1, red, va_body, moving_locks)
        values["Ta_com"] = 0.5 * total_mass * ca.dot(J_com @ va, uphill) ** 2
    if "Ta_ul" in wanted and free_unlocked is not None:
        red_ul = _reduce(M, A, v1, list(free_unlocked), spins, moving_locks)
        T_start_ul = T if not moving_locks else _start_energy(M, v1, list(free_unlocked))
        values["Ta_ul"] = T_start_ul - _masked(red_ul, mask)[3]
    with_derived(values, asked)
    return MaskedImpact({k: v for k, v in values.items() if k in asked}, conditions)


def _start_energy(M: ca.SX, v1: ca.SX, free: list[int]) -> ca.SX:
    """Energy of ``M_ff^-1 (M v1)_f``: ``1/2 (M v1)_f^T M_ff^-1 (M v1)_f``."""
    momentum = (M @ v1)[free]
    return 0.5 * ca.dot(momentum, spd_solve(M[free, free], momentum))

