"""Design of any robot card: its design parameters with the joint angles, robust over terrains.

Every ``[parameters]`` entry of a card (:mod:`dynamics.robot.parameter_values`) can be a
design variable. The value of a design ``p`` is the verified 3-D optimum over the joint
angles (:func:`optim.robot_problem.optimise3d`: multistart, per-contact-set exactness,
verification on Pinocchio's kinematics and the impact QP) on every terrain of the
request, combined as the planar link-length design combines its angles
(:class:`optim.design_search.DesignRequest`): ``worst`` (least favourable terrain) or
``mean``. That value is only piecewise smooth in ``p`` (each terrain has its own contact
sets, the worst case adds a min), so ``p`` is searched directly, as the planar design over
several angles is: a grid over the bounds plus the card's own values, then the compass
search shared with it (:func:`optim.design_search.compass`) from the best point, halving
its steps down to a tolerance per parameter. A global search up to the grid's
resolution, a local refinement below it; the card's own design is a candidate whenever
it lies within the bounds, so a design is never reported worse than the card's.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import time
from typing import Mapping, Sequence

import numpy as np

from admissible_energy.dynamics.errors import InputError, SolveError
from admissible_energy.dynamics.robot.card import RobotCard
from admissible_energy.dynamics.robot.parameter_values import check_parameter_value, parameter_vector
from admissible_energy.dynamics.robot.terrain import Terrain

from .design_search import compass, robust_value
from .problems import DEFAULT_STARTS_3D
from .robot_problem import OptimisationResult3D, optimise3d

__all__ = ["MAX_POINTS", "RobotDesignResult", "check_design_request", "optimise_robot_design"]

ROBUST = ("worst", "mean")
#: Most grid points of a design search (the product over the parameters).
MAX_POINTS = 400
#: Designs whose parameters agree to this, relative to each parameter's range, are one.
SAME_DESIGN = 1e-9


@dataclasses.dataclass(frozen=True)
class RobotDesignResult:
    """The best design found and its comparison with the card's own.

    Attributes
    ----------
    objective, indicator, robust
        ``max``/``min``; ``Ta``, ``Ta_com`` or ``Ta_ul``; ``worst`` or ``mean``.
    terrains
        The terrains the design is robust over.
    names
        The design parameters searched, in card order of the request.
    bounds
        ``(min, max)`` of each, in its SI unit.
    values
        Best value of each parameter.
    results
        The verified optimum over the joint angles on each terrain, for the best design.
    robust_value_J
        Their values combined by ``robust``, J.
    baseline_values
        The card's own value of each parameter.
    baseline_results
        The verified optimum on each terrain for the card's own design (``None`` where there is none).
    baseline_value_J
        Those combined by ``robust``, J (NaN if a terrain has no optimum).
    improvement_J
        How much better the design is than the card's, in the objective's sense, J.
    evaluations
        Distinct designs whose value was computed (one optimisation per terrain each).
    solve_time_s
        Wall time of the search, s.
    """

    objective: str
    indicator: str
    robust: str
    terrains: tuple[Terrain, ...]
    names: tuple[str, ...]
    bounds: tuple[tuple[float, float], ...]
    values: tuple[float, ...]
    results: tuple[OptimisationResult3D, ...]
    robust_value_J: float
    baseline_values: tuple[float, ...]
    baseline_results: tuple[OptimisationResult3D | None, ...]
    baseline_value_J: float
    improvement_J: float
    evaluations: int
    solve_time_s: float


@dataclasses.dataclass(frozen=True)
class _Evaluation:
    point: tuple[float, ...]
    results: tuple[OptimisationResult3D, ...]
    robust_value: float


class _Evaluator:
    """Robust values of designs, each computed once."""

    def __init__(self, card: RobotCard, terrains: Sequence[Terrain], names: Sequence[str], objective: str,
                 indicator: str, robust: str, n_starts: int, scale: np.ndarray) -> None:
        self.card, self.terrains, self.names = card, tuple(terrains), tuple(names)
        self.objective, self.indicator, self.robust, self.n_starts = objective, indicator, robust, n_starts
        self.sense = 1.0 if objective == "max" else -1.0
        self.scale = scale
        self.cache: dict[tuple[int, ...], _Evaluation | None] = {}
        self.best: _Evaluation | None = None

    def optima(self, point: Sequence[float]) -> list[OptimisationResult3D | None]:
        """The verified optimum on every terrain at ``point`` (``None`` where there is none)."""
        p = parameter_vector(self.card, dict(zip(self.names, point)), "design parameter")
        out: list[OptimisationResult3D | None] = []
        for terrain in self.terrains:
            try:
                out.append(optimise3d(self.card, terrain, self.objective, self.indicator, n_starts=self.n_starts, p=p))
            except SolveError:
                out.append(None)
        return out

    def combine(self, values: Sequence[float]) -> float:
        return robust_value(values, self.objective, self.robust)

    def __call__(self, point: tuple[float, ...], results: Sequence[OptimisationResult3D | None] | None = None
                 ) -> _Evaluation | None:
        key = tuple(round(v / (s * SAME_DESIGN)) for v, s in zip(point, self.scale))
        if key in self.cache:
            return self.cache[key]
        found = self.optima(point) if results is None else list(results)
        evaluation = None
        if all(r is not None for r in found):
            evaluation = _Evaluation(tuple(point), tuple(found), self.combine([r.value_J for r in found]))
            if self.best is None or self.sense * (evaluation.robust_value - self.best.robust_value) > 0.0:
                self.best = evaluation
        self.cache[key] = evaluation
        return evaluation


def optimise_robot_design(card: RobotCard, terrains: Sequence[Terrain], bounds: Mapping[str, tuple[float, float]],
                          objective: str = "max", indicator: str = "Ta", robust: str = "worst",
                          n_starts: int = DEFAULT_STARTS_3D, grid: int = 3, tolerance: float = 0.01
                          ) -> RobotDesignResult:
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
    evaluator = _Evaluator(card, terrains, names, objective, indicator, robust, n_starts, scale)
    own = tuple(float(card.parameters[[p.name for p in card.parameters].index(n)].value) for n in names)
    baseline = evaluator.optima(own)
    if all(lo <= v <= hi for v, (lo, hi) in zip(own, box)):
        evaluator(own, baseline)
    for point in itertools.product(*(np.linspace(lo, hi, grid) for lo, hi in box)):
        evaluator(tuple(float(v) for v in point))
    if evaluator.best is None:
        raise SolveError(f"no design within {_shown(names, box)} has a verified {objective}imum of {indicator} on "
                         f"every terrain", status="Infeasible_Problem_Detected")
    compass(evaluator.sense, box, evaluator, span / (grid - 1) / 2.0, tolerance * scale)
    best = evaluator.best
    base_value = evaluator.combine([r.value_J for r in baseline]) if all(baseline) else math.nan
    return RobotDesignResult(objective, indicator, robust, tuple(terrains), names, box, best.point, best.results,
                             best.robust_value, own, tuple(baseline), base_value,
                             evaluator.sense * (best.robust_value - base_value), len(evaluator.cache),
                             time.perf_counter() - t0)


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
