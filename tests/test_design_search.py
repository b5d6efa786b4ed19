"""The one design search (optim.design) on a design problem whose optimum is known in closed form.

Each "terrain" value of a design ``p`` is a concave quadratic with its peak elsewhere: the
mean of them peaks at the mean of the peaks, which the grid and compass search must find to
its tolerance; the worst of them is a ridge, on which the search must beat its grid and stop
where no axis move improves. Every design is evaluated once, designs with no optimum on some
terrain are never the best, and the search reports one :class:`DesignResult`.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from admissible_energy.optim.design import (DesignEvaluator, DesignResult, design_result, robust_value,
                                            search_design)

#: Peaks of the two terrains' values, in (upper, lower) m.
PEAKS = (np.array([0.07, 0.12]), np.array([0.09, 0.08]))
BOUNDS = ((0.057, 0.109), (0.057, 0.150))
TOLERANCE_M = 1e-5


@dataclasses.dataclass(frozen=True)
class _Optimum:
    value_J: float
    q_rad: np.ndarray


def _values(point) -> list[float]:
    return [1.0 - 100.0 * float(np.sum((np.asarray(point) - peak) ** 2)) for peak in PEAKS]


def _evaluator(objective: str, robust: str, calls: list, hole=None) -> DesignEvaluator:
    sign = 1.0 if objective == "max" else -1.0

    def optima(point, hint, best):
        calls.append(point)
        if hole is not None and np.allclose(point, hole):
            return None
        return [_Optimum(sign * v, np.zeros(4)) for v in _values(point)]

    return DesignEvaluator(optima, objective, robust, np.full(2, 1e-9))


@pytest.mark.parametrize("objective", ["max", "min"])
def test_the_mean_design_is_the_mean_of_the_peaks(objective: str) -> None:
    calls: list = []
    evaluator = _evaluator(objective, "mean", calls)
    search_design(evaluator, BOUNDS, 5, TOLERANCE_M)
    np.testing.assert_allclose(evaluator.best.point, (PEAKS[0] + PEAKS[1]) / 2, atol=2 * TOLERANCE_M)
    # Every design is evaluated once: the cache holds each point the optimiser was asked about.
    assert len(calls) == len(set(calls)) == len(evaluator.cache)


def test_the_worst_design_beats_its_grid_and_no_axis_move_improves_it() -> None:
    evaluator = _evaluator("max", "worst", [])
    search_design(evaluator, BOUNDS, 5, TOLERANCE_M)
    best = evaluator.best
    assert best.robust_value == pytest.approx(min(_values(best.point)), abs=1e-12)
    grid = [(u, l) for u in np.linspace(*BOUNDS[0], 5) for l in np.linspace(*BOUNDS[1], 5)]
    assert best.robust_value >= max(min(_values(p)) for p in grid)
    # The compass stops where no move along an axis by the tolerance improves the worst case.
    # (On this problem the worst case is a ridge oblique to the axes, whose top, 0.95 J at
    # (0.08, 0.10) m, a compass search does not reach: it guarantees only this.)
    for axis in range(2):
        for sign in (1.0, -1.0):
            trial = np.array(best.point)
            trial[axis] += sign * TOLERANCE_M
            assert min(_values(trial)) <= best.robust_value + 1e-10


def test_a_design_without_an_optimum_on_a_terrain_is_never_the_best() -> None:
    corner = (BOUNDS[0][0], BOUNDS[1][0])
    evaluator = _evaluator("max", "mean", [], hole=corner)
    assert evaluator(corner) is None
    assert evaluator.best is None and evaluator.cache[tuple(round(v / 1e-9) for v in corner)] is None


def test_the_result_compares_the_design_with_the_baseline() -> None:
    evaluator = _evaluator("max", "worst", [])
    search_design(evaluator, BOUNDS, 3, 1e-3)
    own = (0.1, 0.1)
    baseline = [_Optimum(v, np.zeros(4)) for v in _values(own)]
    result = design_result(evaluator, "Ta", ("upper", "lower"), BOUNDS, own, baseline, "grid+compass", 0.0,
                           [0.3, 0.5])
    assert isinstance(result, DesignResult) and result.terrains is None
    assert result.values == evaluator.best.point == result.lengths_m
    assert result.baseline_value_J == pytest.approx(robust_value(_values(own), "max", "worst"))
    assert result.improvement_J == pytest.approx(result.robust_value_J - result.baseline_value_J)
    assert result.improvement_pct == pytest.approx(100 * result.improvement_J / abs(result.baseline_value_J))
    np.testing.assert_allclose(result.baseline_values_J, _values(own))
    assert result.q_rad.shape == (2, 4) and result.evaluations == len(evaluator.cache)


def test_a_missing_baseline_optimum_leaves_the_comparison_undefined() -> None:
    evaluator = _evaluator("max", "mean", [])
    search_design(evaluator, BOUNDS, 2, 1e-2)
    result = design_result(evaluator, "Ta", ("a", "b"), BOUNDS, (0.1, 0.1), [None, None], "grid+compass", 0.0,
                           [0.3, 0.5])
    assert math.isnan(result.baseline_value_J) and math.isnan(result.improvement_pct)
    assert np.isnan(result.baseline_values_J).all() and np.isnan(result.baseline_q_rad).all()


def test_the_names_users_imported_before_the_one_design_search_still_resolve() -> None:
    from admissible_energy.optim import design, link_design, robot_design

    assert robot_design.RobotDesignResult is design.DesignResult
    from admissible_energy.optim.design import optimise_design, own_link_lengths

    assert optimise_design is link_design.optimise_design and own_link_lengths is link_design.own_link_lengths
    assert design.LOWER_BOUNDS_M == link_design.LOWER_BOUNDS_M
    with pytest.raises(AttributeError, match="no attribute 'nothing'"):
        design.nothing  # noqa: B018
