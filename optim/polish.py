"""Polish one start: the active-set NLP consistent there, then continuation across contact changes.

From a start, the smooth NLP (:mod:`optim.nlp`) of the active contact set whose LCP sign
conditions hold at the start is solved (SQP, IPOPT where the SQP does not converge; before
IPOPT, the SQP from the next screened grid point in reserve). The grid search first tries
the active-set Newton polish (:mod:`optim.newton`): where only joint limits bind at the
optimum it ends there in one compiled call; where it ends violating one or two terrain
constraints, the Newton iteration on the KKT conditions with those made equalities
(:mod:`optim.constrained_newton`, one more compiled call); else the SQP runs as before. Where the solution reaches
the boundary of its set (a sign condition binds), the neighbouring set is solved from
there, so an optimum across a change of active set is still found. The solutions are not
verified here (:func:`optim.solve.optimise` does that).
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from admissible_energy.dynamics.symbolic_indicators import ACTIVE_SETS, GROUND_CONTACTS, active_set_name

from .constrained_newton import polish as newton_polish

if TYPE_CHECKING:
    from admissible_energy.dynamics.buffered import BufferedFunction

#: A constraint with at most this much slack (m, rad or N s) is reported as binding.
BINDING_TOLERANCE = 1e-6


@dataclasses.dataclass(frozen=True)
class Solution:
    """A successful NLP solve, not yet verified."""

    q: np.ndarray
    value: float
    g: np.ndarray
    active: tuple[bool, bool]
    status: str
    solver: str
    order: tuple[int, int]


def consistent_sets(nlps: dict, x0: np.ndarray, P: np.ndarray, signs: BufferedFunction,
                    smallest: np.ndarray | None = None) -> list[tuple[bool, bool]]:
    """Active sets whose LCP sign conditions hold at ``x0`` (the first such; all sets if none
    does), from ``smallest``, ``signs(x0, P)`` where already known (a screened point's)."""
    if smallest is None:
        smallest = signs(x0, P)[0]
    found = [active for active, s in zip(ACTIVE_SETS, smallest) if s >= 0.0 and active in nlps]
    return found[:1] or list(nlps)


def neighbours(active: tuple[bool, bool], names: Sequence[str], g: np.ndarray) -> list[tuple[bool, bool]]:
    """Active sets across the LCP sign conditions that bind at a solution.

    A binding impulse condition means that contact is about to release, a binding
    velocity condition that it is about to engage: the optimum may lie beyond, in the
    set with that contact flipped.
    """
    out = []
    for i, k in _sign_entries(tuple(names)):
        if g[i] <= BINDING_TOLERANCE:
            out.append(tuple(not on if j == k else on for j, on in enumerate(active)))
    return out


@functools.lru_cache(maxsize=32)
def _sign_entries(names: tuple[str, ...]) -> tuple[tuple[int, int], ...]:
    """``(index in g, index in GROUND_CONTACTS)`` of every ground contact's LCP sign condition."""
    out = []
    for i, name in enumerate(names):
        contact = name.removeprefix("lcp_impulse_").removeprefix("lcp_velocity_")
        if name.startswith("lcp_") and contact in GROUND_CONTACTS:
            out.append((i, GROUND_CONTACTS.index(contact)))
    return tuple(out)


#: Continuation points closer than this (rad, per joint) count as the same point.
SAME_POINT_DECIMALS = 7


#: Screened points in reserve: retries of a failed SQP before IPOPT (never compiled, slower).
RETRY_POINTS = 4


def solve_set(nlps: dict, active: tuple[bool, bool], x: np.ndarray, P: np.ndarray, bounds,
               solvers: Sequence[str], signs: BufferedFunction, reserve: list[np.ndarray] | None,
               newton: bool = False):
    """``(active set, solve)`` of ``active`` from ``x``; with ``newton`` (and compiled
    solvers), first the Newton polishes (:func:`optim.constrained_newton.polish`), kept
    where they end at a local minimum of the NLP; where the first solver fails and a screened point is
    in ``reserve``, that solver from the next point (its consistent set) before the others
    from ``x``."""
    if newton and nlps[active].jit:
        run = newton_polish(nlps[active], x, P, *bounds)
        if run is not None:
            return active, run
    if len(solvers) < 2 or not reserve:
        return active, nlps[active].solve(x, P, *bounds, solvers=solvers)
    run = nlps[active].solve(x, P, *bounds, solvers=solvers[:1])
    if run.success:
        return active, run
    point = reserve.pop(0)
    other = consistent_sets(nlps, point, P, signs)[0]
    retry = nlps[other].solve(point, P, *bounds, solvers=solvers[:1])
    return (other, retry) if retry.success else (active, nlps[active].solve(x, P, *bounds, solvers=solvers[1:]))


def solve_from(nlps: dict, x0: np.ndarray, P: np.ndarray, bounds, index: int, reasons: list[str],
                solvers: Sequence[str], signs: BufferedFunction, seen: set,
                reserve: list[np.ndarray] | None = None, newton: bool = False,
                start_signs: np.ndarray | None = None) -> list[Solution]:
    """Solve from one start: the active set consistent at the start, then, by continuation,
    each neighbouring set whose boundary the solution reached. A continuation that another
    start already made (same set from the same point, in ``seen``) is not solved again.
    Screened points in ``reserve`` replace the start where the SQP fails; with ``newton``
    each set is first polished by the active-set Newton iteration (:func:`solve_set`).
    ``start_signs``: ``signs(x0, P)`` where the screen computed it."""
    queue = [(a, x0) for a in consistent_sets(nlps, x0, P, signs, start_signs)]
    tried: set[tuple[bool, bool]] = set()
    out: list[Solution] = []
    while queue:
        active, x = queue.pop(0)
        if active in tried:
            continue
        tried.add(active)
        if x is not x0:
            key = (active, tuple(np.round(x, SAME_POINT_DECIMALS)))
            if key in seen:
                continue
            seen.add(key)
        active, run = solve_set(nlps, active, x, P, bounds, solvers, signs, reserve, newton)
        nlp = nlps[active]
        if not run.success:
            reasons.append(f"{active_set_name(active)}: {run.status}")
            continue
        # The solver's own objective and constraints at its solution: -sense * indicator.
        value, g, q = -P[2] * run.objective, run.g, run.x
        out.append(Solution(q, float(value), g, active, run.status, run.solver, (index, len(tried))))
        queue += [(n, q) for n in neighbours(active, nlp.constraint_names, g)]
    return out
