"""The design search: named design parameters with the joint angles, robust over terrains.

A design is a point ``p`` of named parameters within bounds (the planar platform's upper
and lower link lengths, :mod:`optim.link_design`; any ``[parameters]`` entry of a robot
card, :mod:`optim.robot_design`). Its value on one terrain is the verified optimum over
the joint angles (the configuration optimisation of the model: multistart, per-contact-set
exactness, independent verification); over several terrains those optima combine
``worst`` (least favourable terrain) or ``mean`` (:func:`robust_value`).

That robust value is only piecewise smooth in ``p`` (each terrain has its own contact sets;
the worst case adds a min), so ``p`` is searched directly (:func:`search_design`): a grid
over the bounds (plus the model's seeds), then a compass search (:func:`compass`) from
the best point, halving its steps down to a tolerance per parameter. A global search up
to the grid's resolution, a local refinement below it; the compass moves along one
parameter at a time, so on a worst case whose ridge runs oblique to the parameters it
stops where no such move improves, short of the ridge's top (tests/test_design_search.py). The model's own design is a
candidate whenever it lies within the bounds, so a design is never reported worse than
the baseline it is compared with. :class:`DesignEvaluator` computes each design's value
once; :func:`design_result` reports the best as the one :class:`DesignResult`.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from typing import Any, Callable, Sequence

import numpy as np

from admissible_energy.dynamics.errors import InputError

from .loop import OptimisationResult

__all__ = ["DesignEvaluation", "DesignEvaluator", "DesignResult", "IMPROVEMENT_TOLERANCE_J", "ROBUST", "compass",
           "check_robust", "design_result", "robust_value", "search_design"]

#: How several terrains' optima combine.
ROBUST = ("worst", "mean")
#: A move of the compass search must improve the robust value by more than this, J.
IMPROVEMENT_TOLERANCE_J = 1e-10
#: Points closer than this (in each parameter's resolution) are the same design.
SAME_DESIGN = 1e-9


@dataclasses.dataclass(frozen=True)
class DesignResult:
    """The best design found and its comparison with the model's own design.

    One type for the planar link-length design (:func:`optim.link_design.optimise_design`)
    and the design of a robot card (:func:`optim.robot_design.optimise_robot_design`).

    Attributes
    ----------
    objective, indicator, robust
        ``"max"``/``"min"``; ``"Ta"``, ``"Ta_com"`` or ``"Ta_ul"``; ``"worst"`` (least
        favourable terrain: the minimum when maximising, the maximum when minimising) or
        ``"mean"``.
    names
        The design parameters searched, in the model's order (planar: ``("upper", "lower")``,
        the link lengths shared by both limbs).
    bounds
        ``(min, max)`` of each, in its SI unit (m for lengths).
    values
        Best value of each parameter.
    results
        The verified optimum over the joint angles on each terrain, for the best design.
    robust_value_J
        Their values combined by ``robust``, J.
    baseline_values
        The model's own value of each parameter (planar: the rear limb's lengths if the limbs differ).
    baseline_results
        The verified optimum on each terrain for the model's own design (``None`` where there is none).
    baseline_value_J
        Those combined by ``robust``, J (NaN if a terrain has no optimum).
    improvement_J
        How much better the design is than the baseline in the objective's sense
        (``robust_value_J - baseline_value_J`` when maximising, the opposite when minimising), J.
    improvement_pct
        ``improvement_J`` as a percentage of ``|baseline_value_J|`` (NaN where that is 0 or NaN).
    method
        ``"grid+compass"``, or ``"design-nlp"`` (planar, one angle: the configuration NLP
        with the lengths as decision variables).
    evaluations
        Distinct designs whose value was computed (one optimisation per terrain each).
    solve_time_s
        Wall time of the whole search, s.
    angles_rad
        Slope angle of each terrain, rad, shape (k,).
    terrains
        The 3-D terrains (slope, yaw, side) of a card design; ``None`` in the planar model,
        whose terrains are the slopes ``angles_rad``.
    """

    objective: str
    indicator: str
    robust: str
    names: tuple[str, ...]
    bounds: tuple[tuple[float, float], ...]
    values: tuple[float, ...]
    results: tuple[OptimisationResult, ...]
    robust_value_J: float
    baseline_values: tuple[float, ...]
    baseline_results: tuple[OptimisationResult | None, ...]
    baseline_value_J: float
    improvement_J: float
    improvement_pct: float
    method: str
    evaluations: int
    solve_time_s: float
    angles_rad: np.ndarray
    terrains: tuple[Any, ...] | None = None

    @property
    def lengths_m(self) -> tuple[float, ...]:
        """Planar: the best ``(upper, lower)`` link lengths, m (``values``)."""
        return self.values

    @property
    def baseline_lengths_m(self) -> tuple[float, ...]:
        """Planar: the platform's own ``(upper, lower)`` lengths, m (``baseline_values``)."""
        return self.baseline_values

    @property
    def values_J(self) -> np.ndarray:
        """Verified optimum on each terrain for the best design, J, shape (k,)."""
        return np.array([r.value_J for r in self.results])

    @property
    def baseline_values_J(self) -> np.ndarray:
        """Verified optimum on each terrain for the own design, J, shape (k,) (NaN where none)."""
        return np.array([r.value_J if r is not None else np.nan for r in self.baseline_results])

    @property
    def q_rad(self) -> np.ndarray:
        """Planar: optimal joint angles [RE, RS, FS, FE] on each terrain for the best design, rad, shape (k, 4)."""
        return np.array([r.q_rad for r in self.results])

    @property
    def baseline_q_rad(self) -> np.ndarray:
        """Planar: optimal joint angles for the own design, rad, shape (k, 4) (NaN where none)."""
        size = len(self.results[0].q_rad)
        return np.array([r.q_rad if r is not None else np.full(size, np.nan) for r in self.baseline_results])


def check_robust(robust: str) -> None:
    """:class:`InputError` unless ``robust`` is one of :data:`ROBUST`."""
    if robust not in ROBUST:
        raise InputError(f"robust is {robust!r}; allowed: {', '.join(ROBUST)}")


def robust_value(values: Sequence[float], objective: str, robust: str) -> float:
    """Values of one design on several terrains combined: their ``mean``, or the ``worst``
    (the least when maximising, the greatest when minimising), J."""
    values = np.asarray(values, dtype=float)
    if robust == "mean":
        return float(np.mean(values))
    return float(np.min(values) if objective == "max" else np.max(values))


@dataclasses.dataclass(frozen=True)
class DesignEvaluation:
    """A design evaluated on every terrain: its point, the verified optima, their robust value (J)."""

    point: tuple[float, ...]
    results: tuple[OptimisationResult, ...]
    robust_value: float


#: ``optima(point, hint, best)``: the verified optimum on every terrain at ``point``, or
#: ``None`` where a terrain has none; ``hint`` is the caller's warm start (or ``None``),
#: ``best`` the incumbent :class:`DesignEvaluation` (or ``None``).
Optima = Callable[[tuple[float, ...], Any, "DesignEvaluation | None"], "Sequence[Any] | None"]


class DesignEvaluator:
    """Robust values of designs, each computed once; keeps the best in ``best``.

    Parameters
    ----------
    optima
        The model's optimisation of one design on every terrain (:data:`Optima`).
    objective, robust
        ``max``/``min`` and ``worst``/``mean``.
    resolution
        Per parameter, the step below which two points are one design (SI unit), shape (n,).
    """

    def __init__(self, optima: Optima, objective: str, robust: str, resolution: np.ndarray) -> None:
        self.optima, self.objective, self.robust = optima, objective, robust
        self.sense = 1.0 if objective == "max" else -1.0
        self.resolution = np.asarray(resolution, dtype=float)
        self.cache: dict[tuple[int, ...], DesignEvaluation | None] = {}
        self.best: DesignEvaluation | None = None

    def combine(self, values: Sequence[float]) -> float:
        """Robust value of per-terrain values, J."""
        return robust_value(values, self.objective, self.robust)

    def __call__(self, point: Sequence[float], hint: Any = None, results: Sequence[Any] | None = None
                 ) -> DesignEvaluation | None:
        """The evaluation of ``point`` (``None`` where a terrain has no verified optimum);
        ``results``: its optima, already computed."""
        point = tuple(float(v) for v in point)
        key = tuple(round(v / r) for v, r in zip(point, self.resolution))
        if key in self.cache:
            return self.cache[key]
        found = self.optima(point, hint, self.best) if results is None else list(results)
        evaluation = None
        if found is not None and all(r is not None for r in found):
            evaluation = DesignEvaluation(point, tuple(found), self.combine([r.value_J for r in found]))
            if self.best is None or self.sense * (evaluation.robust_value - self.best.robust_value) > 0.0:
                self.best = evaluation
        self.cache[key] = evaluation
        return evaluation


def search_design(evaluator: DesignEvaluator, bounds: Sequence[tuple[float, float]], grid: int,
                  tolerance: float | np.ndarray, seeds: Callable[[], None] | None = None) -> None:
    """Grid over ``bounds`` (``grid`` points per parameter), the model's ``seeds`` (which
    call ``evaluator`` themselves), then :func:`compass` from the best point with steps of
    half a grid cell, down to ``tolerance`` (a number or one per parameter, SI units).
    Nothing is refined when no point has a verified optimum (``evaluator.best`` stays ``None``)."""
    for point in itertools.product(*(np.linspace(lo, hi, grid) for lo, hi in bounds)):
        evaluator(point)
    if seeds is not None:
        seeds()
    if evaluator.best is None:
        return
    span = np.array([hi - lo for lo, hi in bounds])
    compass(evaluator.sense, bounds, evaluator, span / (grid - 1) / 2.0, tolerance)


def compass(sense: float, bounds: Sequence[tuple[float, float]], evaluator: DesignEvaluator, step: np.ndarray,
            tolerance: float | np.ndarray) -> None:
    """Compass search on the robust value within ``bounds``, from the incumbent.

    ``evaluator(point)`` returns an evaluation with ``point`` and ``robust_value`` (or
    ``None`` where the design has no verified optimum) and keeps the best in
    ``evaluator.best``; ``sense`` is +1 when maximising, -1 when minimising. Each axis
    moves by its ``step`` both ways; a sweep of the axes that improves nothing halves the
    steps, until every step is below ``tolerance`` (a number, or one per axis, in the
    axes' units).
    """
    lo = np.array([b[0] for b in bounds])
    hi = np.array([b[1] for b in bounds])
    while np.any(step >= tolerance):
        centre = evaluator.best
        here = np.array(centre.point)
        moved = False
        for axis in range(len(here)):
            for sign in (1.0, -1.0):
                trial = here.copy()
                trial[axis] = np.clip(trial[axis] + sign * step[axis], lo[axis], hi[axis])
                # A move clipped back onto the incumbent is no move.
                if np.allclose(trial, here, rtol=0.0, atol=SAME_DESIGN):
                    continue
                ev = evaluator(trial)
                gain = None if ev is None else sense * (ev.robust_value - centre.robust_value)
                if gain is not None and gain > IMPROVEMENT_TOLERANCE_J:
                    moved = True
        if not moved:
            step = step / 2.0


def design_result(evaluator: DesignEvaluator, indicator: str, names: Sequence[str],
                  bounds: Sequence[tuple[float, float]], baseline_values: Sequence[float],
                  baseline_results: Sequence[Any], method: str, elapsed_s: float, angles_rad: Sequence[float],
                  terrains: Sequence[Any] | None = None) -> DesignResult:
    """The :class:`DesignResult` of a finished search (``evaluator.best`` is not ``None``)."""
    best = evaluator.best
    base_value = (evaluator.combine([r.value_J for r in baseline_results])
                  if all(r is not None for r in baseline_results) else math.nan)
    improvement = evaluator.sense * (best.robust_value - base_value)
    pct = 100.0 * improvement / abs(base_value) if math.isfinite(base_value) and base_value != 0.0 else math.nan
    return DesignResult(
        objective=evaluator.objective, indicator=indicator, robust=evaluator.robust, names=tuple(names),
        bounds=tuple(tuple(b) for b in bounds), values=best.point, results=best.results,
        robust_value_J=best.robust_value, baseline_values=tuple(baseline_values),
        baseline_results=tuple(baseline_results), baseline_value_J=base_value, improvement_J=improvement,
        improvement_pct=pct, method=method, evaluations=len(evaluator.cache), solve_time_s=elapsed_s,
        angles_rad=np.array(angles_rad, dtype=float), terrains=None if terrains is None else tuple(terrains))


#: Names this module held before the link-length design moved to :mod:`optim.link_design`.
_MOVED = ("LOWER_BOUNDS_M", "MAX_DESIGN_GRID", "UPPER_BOUNDS_M", "optimise_design", "own_link_lengths",
          "with_link_lengths")


def __getattr__(name: str) -> Any:
    """The link-length design's names, still readable from here (imported on first use:
    :mod:`optim.link_design` imports this module)."""
    if name in _MOVED:
        from . import link_design

        return getattr(link_design, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
