"""Screened starts: feasible, the best of their grid, at least a grid step apart, and
taken from a finer grid where the coarse one has too few feasible points."""

from __future__ import annotations

import math

import numpy as np
import pytest

from admissible_energy.dynamics.compiler import jit_available
from admissible_energy.dynamics.errors import AdmissibleError
from admissible_energy.dynamics.indicators import evaluate
from admissible_energy.dynamics.platform import JOINTS
from admissible_energy.optim.screening import FINE_POINTS_PER_AXIS, POINTS_PER_AXIS, SCREENED_STARTS, grid, screened_starts
from admissible_energy.optim.solve import nlp_parameters, reference_constraints


def _feasible_values(platform, q_grid: np.ndarray, theta: float) -> list[float]:
    """T_a of the feasible grid points, by the impact QP and the Pinocchio constraints."""
    out = []
    for q in q_grid:
        try:
            if min(reference_constraints(platform, q, theta).values()) >= 0.0:
                out.append(evaluate(platform, q, theta).Ta)
        except AdmissibleError:
            continue
    return out


def _starts(platform, theta: float, sense: float) -> np.ndarray:
    P = nlp_parameters(platform, theta, platform.speed_m_s, sense)
    return screened_starts(platform, P, sense)


@pytest.mark.parametrize("sense", [1.0, -1.0])
def test_best_feasible_grid_point_comes_first(platform, sense: float) -> None:
    theta = math.radians(35.0)
    starts = _starts(platform, theta, sense)
    assert len(starts) == SCREENED_STARTS
    values = _feasible_values(platform, grid(platform, POINTS_PER_AXIS), theta)
    first = evaluate(platform, starts[0], theta).Ta
    assert first == pytest.approx(max(values) if sense > 0 else min(values), abs=1e-9)
    step = np.array([np.diff(platform.joint_limits_rad[j])[0] / (POINTS_PER_AXIS - 1) for j in JOINTS])
    for i in range(len(starts)):
        for j in range(i):
            assert np.max(np.abs(starts[i] - starts[j]) / step) > 1.0


def test_small_feasible_region_uses_the_finer_grid(platform) -> None:
    """Near the steepest slope the platform can stand on, the feasible coarse-grid points
    are too few (neighbours give one start at most); the finer grid gives several, all
    feasible. The slope is found on the platform: the steepest whole degree up to 75 at
    which there are several screened starts, not all of them coarse-grid points."""
    coarse = grid(platform, POINTS_PER_AXIS)
    on_coarse = {tuple(np.round(q, 12)) for q in coarse}
    found = []
    for degrees in range(75, 40, -1):
        theta = math.radians(degrees)
        starts = _starts(platform, theta, -1.0)
        if len(starts) >= 2 and any(tuple(np.round(q, 12)) not in on_coarse for q in starts):
            found = starts
            break
    starts = found
    assert len(starts) >= 2, "no slope up to 75 deg needs the finer grid"
    fine = {tuple(np.round(q, 12)) for q in grid(platform, FINE_POINTS_PER_AXIS)}
    assert all(tuple(np.round(q, 12)) in fine for q in starts)
    assert any(tuple(np.round(q, 12)) not in on_coarse for q in starts)
    for q in starts:
        assert min(reference_constraints(platform, q, theta).values()) >= 0.0


@pytest.mark.parametrize("jit", [False, pytest.param(True, marks=pytest.mark.skipif(
    bool(jit_available()), reason="the CasADi shell JIT needs gcc"))])
def test_one_grid_call_gives_the_batch_indicator_and_the_nlps_terrain_constraints(platform, jit: bool) -> None:
    from admissible_energy.dynamics.batch import evaluate_batch
    from admissible_energy.dynamics.symbolic_indicators import ACTIVE_SETS
    from admissible_energy.optim.nlp import build_nlp
    from admissible_energy.optim.screening import screen_function

    theta = math.radians(40.0)
    q = grid(platform, 3)
    P = nlp_parameters(platform, theta, platform.speed_m_s, 1.0)
    values, g, ranked, _ = screen_function(len(platform.outline_m), len(q), "Ta", platform.convention, jit)(q.T, P)
    nlp = build_nlp("Ta", ACTIVE_SETS[0], len(platform.outline_m), False, platform.convention)
    terrain = [not name.startswith("lcp_") for name in nlp.constraint_names]
    expected = np.array([nlp.values(x, P)[1][terrain] for x in q]).T
    np.testing.assert_allclose(np.reshape(g, expected.shape, order="F"), expected, rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.ravel(values), evaluate_batch(platform, q, theta), rtol=1e-12, atol=1e-12)
    feasible = np.all(expected >= 0, axis=0)
    assert 0 < feasible.sum() < len(q), "the grid must hold feasible and infeasible points"
    # The ranking row: the value where feasible, NaN elsewhere (the search sorts on it).
    ranked = np.ravel(ranked)
    np.testing.assert_array_equal(np.isnan(ranked), ~(feasible & np.isfinite(np.ravel(values))))
    np.testing.assert_array_equal(ranked[feasible], np.ravel(values)[feasible])


@pytest.mark.parametrize("jit", [False, pytest.param(True, marks=pytest.mark.skipif(
    bool(jit_available()), reason="the CasADi shell JIT needs gcc"))])
@pytest.mark.parametrize("sense", [1.0, -1.0])
@pytest.mark.parametrize("angle_deg", [35.0, 68.0])
def test_the_screened_sign_conditions_are_the_sign_functions(platform, jit: bool, sense: float,
                                                             angle_deg: float) -> None:
    """The screen's sign row at each chosen point is what the sign Function gives there: the
    search starts each polish from the set it says is consistent. At 68 deg the coarse grid
    has fewer than three distinct feasible points: the points and rows are the finer grid's.
    The rows are copies: the next screen's call (another slope) leaves them as they were."""
    from admissible_energy.optim.nlp import sign_function
    from admissible_energy.optim.screening import screened

    P = nlp_parameters(platform, math.radians(angle_deg), platform.speed_m_s, sense)
    points, signs = screened(platform, P, sense, count=3, per_axis=4, jit=jit, reserve=4)
    assert np.array_equal(points, screened_starts(platform, P, sense, count=3, per_axis=4, jit=jit, reserve=4))
    assert signs.shape == (len(points), 4) and len(points) == 7
    coarse = {tuple(np.round(q, 12)) for q in grid(platform, 4)}
    assert any(tuple(np.round(q, 12)) not in coarse for q in points) == (angle_deg == 68.0)
    direct = sign_function(len(platform.outline_m), False, platform.convention)
    expected = np.array([direct(x, P)[0] for x in points])
    np.testing.assert_allclose(signs, expected, rtol=0, atol=1e-12)
    # Each point has a consistent set and the rows differ (not one row repeated).
    assert np.all(np.max(signs, axis=1) >= 0.0) and len({tuple(r) for r in np.round(signs, 9)}) > 1
    kept = signs.copy()
    screened(platform, nlp_parameters(platform, math.radians(10.0), platform.speed_m_s, sense), sense, count=3,
             per_axis=FINE_POINTS_PER_AXIS if angle_deg == 68.0 else 4, jit=jit, reserve=4)
    np.testing.assert_array_equal(signs, kept)


#: Entries of P set to what no platform holds, and what each leaves undefined: a margin's NaN
#: makes its constraints NaN (the other constraints stay defined), an unbounded speed the
#: indicator infinite or NaN (the constraints do not depend on it).
PLANTED = [("stability_m", math.nan, "g"), ("speed", 1e200, "value"), ("speed", math.nan, "value")]


@pytest.mark.parametrize("jit", [False, pytest.param(True, marks=pytest.mark.skipif(
    bool(jit_available()), reason="the CasADi shell JIT needs gcc"))])
@pytest.mark.parametrize(("entry", "planted", "undefined"), PLANTED, ids=[f"{e}={v}" for e, v, _ in PLANTED])
def test_an_undefined_constraint_or_value_ranks_the_point_infeasible(platform, jit: bool, entry: str,
                                                                     planted: float, undefined: str) -> None:
    """The ranking row is NaN wherever a constraint is NaN (CasADi's mmin skips a NaN: the
    comparison comes first) or the value is not finite, as numpy's rule on the same outputs
    says; planted through ``P``, compiled and on the virtual machine."""
    from admissible_energy.optim.nlp import nlp_parameter_layout
    from admissible_energy.optim.screening import grid_screen

    q = grid(platform, 3)
    P = nlp_parameters(platform, math.radians(35.0), platform.speed_m_s, 1.0)
    P[nlp_parameter_layout(len(platform.outline_m))[entry]] = planted
    values, g, ranked, _ = (np.array(a) for a in grid_screen(len(platform.outline_m), len(q), "Ta",
                                                              platform.convention, jit)(q, P))
    defined = ~np.isnan(g)
    # The plant took: rows of g undefined while points meet every defined one, or values not
    # finite at points meeting every constraint (else the test could not tell the rules apart).
    if undefined == "g":
        assert not defined.all()
        assert np.any(np.all(np.where(defined, g, 0.0) >= 0.0, axis=0)), "no point meets the defined constraints"
    else:
        assert defined.all() and np.any(np.all(g >= 0.0, axis=0) & ~np.isfinite(values))
    feasible = np.all(g >= 0.0, axis=0) & np.isfinite(values)
    np.testing.assert_array_equal(np.isnan(ranked), ~feasible)
    assert not feasible.any()


@pytest.mark.parametrize("sense", [1.0, -1.0])
def test_the_design_screen_is_the_batch_indicator_at_each_points_lengths(platform, sense: float) -> None:
    """Each screened design point's value is the batch indicator of the platform with its
    link lengths, and its sign row the design sign Function's: the design grid's lengths
    enter the model as the design NLP's do."""
    from admissible_energy.dynamics.batch import evaluate_batch
    from admissible_energy.optim.link_lengths import with_link_lengths
    from admissible_energy.optim.nlp import sign_function
    from admissible_energy.optim.screening import design_grid, design_screened, grid_screen

    theta, bounds = math.radians(35.0), ((0.06, 0.11), (0.07, 0.15))
    P = nlp_parameters(platform, theta, platform.speed_m_s, sense)
    points, signs = design_screened(platform, P, sense, "Ta", bounds, count=4, reserve=2)
    assert points.shape == (6, 6) and signs.shape == (6, 4)
    assert len({tuple(np.round(x[4:], 9)) for x in points}) > 1, "the best points must not share one length pair"
    x = design_grid(platform, bounds)
    values, _, ranked, _ = grid_screen(len(platform.outline_m), len(x), "Ta", platform.convention, False, True)(x, P)
    best = np.nanargmax(sense * ranked)
    np.testing.assert_array_equal(points[0], x[best])
    direct = sign_function(len(platform.outline_m), True, platform.convention)
    for point, row in zip(points, signs):
        upper, lower = point[4:]
        expected = evaluate_batch(with_link_lengths(platform, upper, lower), point[None, :4], theta)[0]
        at = int(np.flatnonzero(np.all(x == point, axis=1))[0])
        np.testing.assert_allclose(values[at], expected, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(row, direct(point, P)[0], rtol=0, atol=1e-12)


def test_the_grid_walk_on_any_grid_takes_the_planar_tables_points() -> None:
    """distinct_on_grid (index arithmetic, any grid) against _distinct (the planar search's
    table of neighbours) on random orders of the 4^4 grid; and on a 2-D grid by hand."""
    from admissible_energy.optim.screening import _distinct, distinct_on_grid

    rng = np.random.default_rng(7)
    for _ in range(30):
        order = rng.permutation(4 ** 4)[:rng.integers(1, 4 ** 4)]
        assert distinct_on_grid(order, (4,) * 4, 7) == _distinct(order, 4, 7)
    # 3 x 3: the centre blocks every other point; corner 0 blocks 1, 3, 4 but not 2.
    assert distinct_on_grid(np.array([4, 0, 8, 2]), (3, 3), 5) == [4]
    assert distinct_on_grid(np.array([0, 1, 3, 4, 2, 6, 8]), (3, 3), 5) == [0, 2, 6, 8]
