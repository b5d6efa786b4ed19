"""The default search of a planar optimisation: screen the joint grid, polish its best points.

One compiled (or cached) mapped CasADi call evaluates the indicator and the terrain
constraints on a grid over the joint-limit box (:func:`optim.screening.screened`).
The best feasible grid points, at least one grid step apart, are polished in order, each
by the active-set NLP of the contact set consistent there, continued into a neighbouring
set only where the polish reaches that set's boundary (:func:`optim.polish.solve_from`).
With compiled solvers each polish first runs the projected Newton iteration of
:mod:`optim.newton` (one compiled call), kept where it ends at a local minimum of the NLP
(first- and second-order necessary conditions: the minima of min T_a are often not
isolated), then, where it ended violating one or two terrain constraints, the Newton
iteration on the KKT conditions with those constraints made equalities (where it ended
feasible at a saddle, with the nearest one; :mod:`optim.constrained_newton`); elsewhere
the SQP runs.
Where the SQP does not converge, the next screened point is polished before IPOPT runs.
The search stops as soon as :data:`AGREEING` polishes reach the same best value: the grid's
best basins are ranked by their grid values, and two of them ending at one optimum is
the sign that the better basins are exhausted. By default a planar search polishes at most
:data:`PLANAR_POLISHES` (3) points of a :data:`SEARCH_POINTS_PER_AXIS`^4 (4^4) grid: the sizing study
(``studies/benchmark/search_sizing.py``, ``results/search_sizing/``) finds every reference
optimum of the benchmark problems and the committed sweep with three (two miss one). The
solutions are verified by :func:`optim.solve.optimise`.

A 3-D optimisation (:func:`optim.robot_problem.optimise3d`, by default) screens its
joint space in one mapped call too (:mod:`optim.robot_screening`) and polishes the best
screened points by the same :func:`polish_until_agree`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

import numpy as np

from admissible_energy.dynamics.errors import InputError
from admissible_energy.dynamics.platform import Platform

from .polish import RETRY_POINTS, Solution, solve_from
from .screening import screened

if TYPE_CHECKING:
    from admissible_energy.dynamics.buffered import BufferedFunction

#: Most grid points polished (fewer where the polishes agree first).
POLISHES = 4
#: Grid points per joint of a planar search: 4^4 = 256 configurations, screened in 0.4
#: times the time of the multistart's 5^4 grid (the screen is most of a search's time).
SEARCH_POINTS_PER_AXIS = 4
#: Most grid points of a planar search polished: the sizing study
#: (``results/search_sizing/``) finds every reference optimum of its 262 problems with 3 at
#: 4 points per joint (2 miss 1, 1 misses 4; at 5 per joint 2 find all, 1 misses 3), so a
#: fourth polish only costs time. Two agreeing polishes stop it sooner, missing nothing more.
PLANAR_POLISHES = 3
#: Polishes that must reach the best value before the search stops.
AGREEING = 2
#: Finest grid: 13^4 = 28,561 configurations in one call.
MAX_PER_AXIS = 13
#: Two polishes agree when their values differ by at most this, relative above 1 J.
AGREE_TOLERANCE = 1e-6


@dataclasses.dataclass(frozen=True)
class SearchSettings:
    """Size of the search.

    Attributes
    ----------
    per_axis
        Grid points per joint (limits included): ``per_axis^4`` screened configurations.
    polishes
        Most grid points polished.
    agreeing
        Polishes reaching the best value after which the search stops (``polishes`` or
        more: never stop early).
    """

    per_axis: int = SEARCH_POINTS_PER_AXIS
    polishes: int = PLANAR_POLISHES
    agreeing: int = AGREEING

    def __post_init__(self) -> None:
        for name, low, high in (("per_axis", 2, MAX_PER_AXIS), ("polishes", 1, 100), ("agreeing", 1, 101)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not low <= value <= high:
                raise InputError(f"search {name} is {value!r}; it must be a whole number from {low} to {high}")


DEFAULT_SEARCH = SearchSettings()


def grid_search(platform: Platform, nlps: dict, P: np.ndarray, sense: float, indicator: str, bounds,
                solvers: Sequence[str], signs: BufferedFunction, reasons: list[str], jit: bool,
                settings: SearchSettings = DEFAULT_SEARCH) -> tuple[list[Solution], int]:
    """Screen the grid and polish its best feasible points until they agree.

    Returns
    -------
    tuple
        The successful (unverified) solves and the number of grid points polished (0 when
        the grid has no feasible point: the caller then falls back to its deterministic starts).
    """
    points, start_signs = screened(platform, P, sense, indicator, count=settings.polishes,
                                   per_axis=settings.per_axis, jit=jit, reserve=RETRY_POINTS)
    reserve = list(points[settings.polishes:])
    seen: set = set()

    def polish(index: int) -> list[Solution]:
        return solve_from(nlps, points[index], P, bounds, index, reasons, solvers, signs, seen, reserve, newton=True,
                          start_signs=start_signs[index])

    return polish_until_agree(range(min(settings.polishes, len(points))), polish, sense, settings.polishes,
                              settings.agreeing)


def polish_until_agree(order: Sequence[int], solve: Callable[[int], list], sense: float,
                       polishes: int = POLISHES, agreeing: int = AGREEING) -> tuple[list, int]:
    """Polish the starts in ``order`` until ``agreeing`` reach the same best value.

    Parameters
    ----------
    order
        Start indices, best first (a screening's order).
    solve
        ``solve(index) -> [converged solves]`` of one start (each with ``value``, J).
    sense
        ``+1`` to maximise, ``-1`` to minimise.
    polishes, agreeing
        Most starts polished; polishes reaching the best value (within
        :data:`AGREE_TOLERANCE`, relative above 1 J) after which it stops.

    Returns
    -------
    tuple
        Every converged solve (unverified) and the number of starts polished.
    """
    out: list = []
    best, agree, polished = -np.inf, 0, 0
    for index in order[:polishes]:
        found = solve(index)
        polished += 1
        out += found
        if not found:
            continue
        value = max(sense * s.value for s in found)
        tolerance = AGREE_TOLERANCE * max(1.0, abs(value))
        if value > best + tolerance:
            best, agree = value, 1
        elif value >= best - tolerance:
            agree += 1
        if agree >= agreeing:
            break
    return out, polished
