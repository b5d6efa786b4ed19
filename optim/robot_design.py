"""Design of any robot card: its design parameters with the joint angles, robust over terrains.

The card instance of the design search (:mod:`optim.design`, which the planar link-length
design, :mod:`optim.link_design`, runs too). Every ``[parameters]`` entry of a card
(:mod:`dynamics.robot.parameter_values`) can be a design parameter. The value of a design
``p`` on a terrain is the verified 3-D optimum over the joint angles
(:func:`optim.robot_problem.optimise3d`: multistart, per-contact-set exactness,
verification on Pinocchio's kinematics and the impact QP); the terrains' optima combine
``worst`` or ``mean``, and :func:`optim.design.search_design` searches ``p`` (grid, then
compass down to a tolerance per parameter, as a fraction of its range). The card's own
design is a candidate whenever it lies within the bounds, so a design is never reported
worse than the card's.
"""

from __future__ import annotations

import itertools
import time
from typing import Mapping, Sequence

import numpy as np

from admissible_energy.dynamics.errors import InputError, SolveError
from admissible_energy.dynamics.robot.card import RobotCard
from admissible_energy.dynamics.robot.parameter_values import check_parameter_value, parameter_vector
from admissible_energy.dynamics.robot.terrain import Terrain

from .design import ROBUST, SAME_DESIGN, DesignEvaluator, DesignResult, design_result, search_design
from .problems import DEFAULT_STARTS_3D
from .loop import OptimisationResult
from .robot_problem import optimise3d

__all__ = ["MAX_POINTS", "RobotDesignResult", "check_design_request", "optimise_robot_design"]

#: The card design's result as it was named before the one :class:`optim.design.DesignResult`
#: (the same class: every field it had, read the same way).
RobotDesignResult = DesignResult

#: Most grid points of a design search (the product over the parameters).
MAX_POINTS = 400


def _optima(card: RobotCard, terrains: Sequence[Terrain], names: Sequence[str], objective: str, indicator: str,
            n_starts: int, point: Sequence[float]) -> list[OptimisationResult | None]:
    """The verified optimum on every terrain at ``point`` (``None`` where there is none)."""
    p = parameter_vector(card, dict(zip(names, point)), "design parameter")
    out: list[OptimisationResult | None] = []
    for terrain in terrains:
        try:
            out.append(optimise3d(card, terrain, objective, indicator, n_starts=n_starts, p=p))
        except SolveError:
            out.append(None)
    return out


def optimise_robot_design(card: RobotCard, terrains: Sequence[Terrain], bounds: Mapping[str, tuple[float, float]],
                          objective: str = "max", indicator: str = "Ta", robust: str = "worst",
                          n_starts: int = DEFAULT_STARTS_3D, grid: int = 3, tolerance: float = 0.01
                          ) -> DesignResult:
    """Best values of a card's design parameters, with the joint angles, over terrains.

    Parameters
    ----------
    card
        The robot; its own parameter values are the baseline.
    terrains
        The slopes the design must meet (at least one).
    bounds
        ``{name: (min, max)}`` of every parameter searched, in its SI unit (each within
        the range :func:`dynamics.robot.parameter_values.check_parameter_value` allows);
        the others keep the card's values.
    objective, indicator, robust
        ``max``/``min``; ``Ta``, ``Ta_com`` or ``Ta_ul``; ``worst`` or ``mean`` over terrains.
    n_starts
        Starts of every configuration optimisation.
    grid
        Points per parameter of the initial grid (at least 2).
    tolerance
        Final step of the compass search, as a fraction of each parameter's range.

    Raises
    ------
    InputError
        For an invalid request.
    SolveError
        When no design within the bounds has a verified optimum on every terrain.
    """
    names, box = check_design_request(card, terrains, bounds, objective, robust, grid, tolerance)
    t0 = time.perf_counter()
    span = np.array([hi - lo for lo, hi in box])
    scale = np.where(span > 0, span, 1.0)

    def optima(point: tuple[float, ...], hint: object, best: object) -> list[OptimisationResult | None]:
        return _optima(card, terrains, names, objective, indicator, n_starts, point)

    evaluator = DesignEvaluator(optima, objective, robust, scale * SAME_DESIGN)
    own = tuple(float(card.parameters[[p.name for p in card.parameters].index(n)].value) for n in names)
    baseline = optima(own, None, None)
    if all(lo <= v <= hi for v, (lo, hi) in zip(own, box)):
        evaluator(own, results=baseline)
    search_design(evaluator, box, grid, tolerance * scale)
    if evaluator.best is None:
        raise SolveError(f"no design within {_shown(names, box)} has a verified {objective}imum of {indicator} on "
                         f"every terrain", status="Infeasible_Problem_Detected")
    return design_result(evaluator, indicator, names, box, own, baseline, "grid+compass", time.perf_counter() - t0,
                         [t.angle_rad for t in terrains], terrains)


def check_design_request(card: RobotCard, terrains: Sequence[Terrain], bounds: Mapping[str, tuple[float, float]], objective: str,
           robust: str, grid: int, tolerance: float) -> tuple[tuple[str, ...], tuple[tuple[float, float], ...]]:
    """The parameters searched, in card order, and their bounds; :class:`InputError` for a
    request :func:`optimise_robot_design` cannot search."""
    if objective not in ("max", "min") or robust not in ROBUST:
        raise InputError(f"objective {objective!r} / robust {robust!r}; allowed: max, min / {', '.join(ROBUST)}")
    if not terrains:
        raise InputError("a design needs at least one terrain")
    if not bounds:
        raise InputError(f"a design needs at least one design parameter; card {card.name!r} has: "
                         f"{', '.join(p.name for p in card.parameters) or 'none'}")
    if not (isinstance(grid, int) and grid >= 2) or grid ** len(bounds) > MAX_POINTS:
        raise InputError(f"design grid is {grid!r} points per parameter over {len(bounds)} parameters; it must be at "
                         f"least 2, and at most {MAX_POINTS} points in all")
    if not (isinstance(tolerance, float) and 0.0 < tolerance < 1.0):
        raise InputError(f"design tolerance is {tolerance!r}; it must be a fraction of the range in (0, 1)")
    box = []
    for name, (lo, hi) in bounds.items():
        lo = check_parameter_value(card, name, lo, "design bounds")
        hi = check_parameter_value(card, name, hi, "design bounds")
        if not lo < hi:
            raise InputError(f"design bounds of {name} are {lo:g}:{hi:g}; MIN must be below MAX")
        box.append((lo, hi))
    order = [p.name for p in card.parameters]
    names = tuple(sorted(bounds, key=order.index))
    box = [box[list(bounds).index(n)] for n in names]
    # Every design in the box must describe wheels that can spin so (m r^2 grows with
    # radius and mass, so the corners bound it).
    for corner in itertools.product(*box):
        parameter_vector(card, dict(zip(names, corner)), "design bounds")
    return names, tuple(box)


def _shown(names: Sequence[str], box: Sequence[tuple[float, float]]) -> str:
    return ", ".join(f"{n} {lo:g}:{hi:g}" for n, (lo, hi) in zip(names, box))
