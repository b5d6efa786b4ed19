"""The 3-D search (``optimise3d``'s default): the stop once two polishes agree, the screen
(:mod:`optim.robot_screening`, with the configurations of left and right tied) against the
exact evaluation, and the search's optimum against the multistart's."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from admissible_energy.dynamics.errors import AdmissibleError, InputError
from admissible_energy.optim.search import POLISHES, polish_until_agree


@dataclasses.dataclass
class _Solve:
    value: float


def test_the_search_stops_once_two_polishes_agree():
    polished = []

    def solve(i: int) -> list[_Solve]:
        polished.append(i)
        # Starts 1 and 3 reach the same optimum; 5 a worse one.
        return [_Solve({1: 4.0, 5: 3.8, 3: 4.0}.get(i, 3.0))]

    out, count = polish_until_agree([1, 5, 3, 0, 4, 2], solve, 1.0)
    assert polished == [1, 5, 3] and count == 3
    assert max(s.value for s in out) == 4.0


def test_a_search_that_never_agrees_stops_at_its_most_polishes():
    out, count = polish_until_agree(list(range(10)), lambda i: [_Solve(float(i))], 1.0)
    assert count == POLISHES and len(out) == POLISHES


def test_a_failed_polish_neither_agrees_nor_resets_the_best():
    results = {0: [_Solve(2.0)], 1: [], 2: [_Solve(2.0)]}
    _, count = polish_until_agree([0, 1, 2, 3], lambda i: results.get(i, [_Solve(9.0)]), 1.0)
    assert count == 3


def test_the_screen_holds_the_grid_or_the_vertices_and_fills_the_budget():
    from admissible_energy.optim.robot_screening import screen_points

    lo, hi = np.array([-1.0, 0.0, 2.0, 0.5]), np.array([1.0, 1.0, 3.0, 0.7])
    grid = screen_points(lo, hi, 100)
    # The multistart's 16 starts, then the 3^4 grid.
    assert grid.shape == (16 + 81, 4) and np.allclose(grid.min(axis=0), lo) and np.allclose(grid.max(axis=0), hi)
    assert np.allclose(grid[0], (lo + hi) / 2) and len({tuple(v) for v in grid[16:]}) == 81
    lo8, hi8 = np.zeros(8), np.ones(8)
    mixed = screen_points(lo8, hi8, 384)
    assert mixed.shape == (384, 8) and np.allclose(mixed[0], 0.5)
    vertices = {tuple(v) for v in mixed[16:16 + 256]}
    assert len(vertices) == 256 and all(set(v) <= {0.0, 1.0} for v in vertices)
    assert np.all((mixed >= lo8) & (mixed <= hi8))


def test_the_best_distinct_points_are_apart_and_best_first():
    from admissible_energy.optim.robot_screening import Screen, best_distinct

    q = np.array([[0.0, 0.0], [0.1, 0.0], [1.0, 1.0], [0.5, 0.5], [0.9, 1.0]])
    value = np.array([5.0, 4.9, 4.0, 6.0, 3.0])
    feasible = np.array([True, True, True, False, True])
    violation = np.array([0.0, 0.0, 0.0, 0.01, 0.0])
    scr = Screen(q, np.zeros((5, 3)), value, np.zeros((5, 2)), np.zeros((5, 4)), feasible, violation)
    # 1 lies within a quarter of the box of 0, 4 of 2; 3, infeasible, comes after the feasible.
    assert best_distinct(scr, 1.0, 5, np.zeros(2), np.ones(2), 0.25) == [0, 2, 3]
    assert best_distinct(scr, -1.0, 5, np.zeros(2), np.ones(2), 0.25) == [4, 1, 3]
    assert best_distinct(scr, 1.0, 2, np.zeros(2), np.ones(2), 0.25) == [0, 2]


@pytest.fixture(scope="module")
def card():
    from admissible_energy.dynamics.robot.card import load_card

    return load_card()


def _screened(card, terrain, symmetric: bool):
    from admissible_energy.optim.robot_geometry import geometry
    from admissible_energy.optim.robot_nlp import build_nlp3d, parameter_layout
    from admissible_energy.optim.robot_problem import RobotProblem
    from admissible_energy.optim.robot_screening import screen, screen_points
    from admissible_energy.optim.contact_sets import ContactSets

    nlp = build_nlp3d(card, "Ta", symmetric)
    problem = RobotProblem(card, nlp, geometry(card), terrain, card.speed_m_s, 1.0, card.parameter_vector(), "Ta",
                           symmetric)
    var, nw = nlp.variables, len(card.wheels)
    base = ContactSets(np.eye(len(nlp.slope_wheels))[0], np.zeros(nw), np.ones(nw), np.ones(nw))
    q = screen_points(var.lower[: var.n_joint], var.upper[: var.n_joint], 384)
    return problem, screen(nlp, parameter_layout(card, problem.geo, len(nlp.slope_wheels)), problem.parameters(base),
                           q, 1e-6)


@pytest.mark.parametrize("symmetric", [False, True])
def test_the_screen_is_the_exact_evaluation_at_its_points(card, symmetric: bool):
    """Pose, first contact, active ground set, T_a and feasibility of the mapped call
    against Gauss-Newton, the impact QP and Pinocchio's kinematics, every 9th point."""
    from admissible_energy.dynamics.robot.indicators3d import evaluate3d
    from admissible_energy.dynamics.robot.terrain import Terrain
    from admissible_energy.optim.feasibility import reference_constraints3d
    from admissible_energy.optim.contact_sets import sets_of

    terrain = Terrain(math.radians(35.0), math.radians(30.0))
    problem, scr = _screened(card, terrain, symmetric)
    assert scr.feasible.sum() >= len(scr.q) // 2
    compared = 0
    for i in range(0, len(scr.q), 9):
        try:
            ind = evaluate3d(card, terrain, problem.joints(scr.q[i]))
        except AdmissibleError:
            assert not scr.feasible[i]
            continue
        sets = sets_of(problem.ctx, ind, problem.p)
        feasible = min(reference_constraints3d(card, problem.geo, ind, problem.p).values()) >= -1e-6
        assert scr.feasible[i] == feasible, i
        assert np.allclose(scr.pose[i][:3], ind.pose.config[2:5], atol=1e-9)
        assert scr.value[i] == pytest.approx(ind.Ta, abs=1e-9)
        assert np.array_equal(scr.first[i], sets.first) and np.array_equal(scr.ground[i], sets.ground), i
        compared += 1
    assert compared >= 8


def test_search_must_be_true_or_false(card):
    from admissible_energy.dynamics.robot.terrain import Terrain
    from admissible_energy.optim.robot_problem import optimise3d

    with pytest.raises(InputError, match="search is 'yes'; it must be true or false"):
        optimise3d(card, Terrain(math.radians(25.0), math.radians(45.0)), search="yes")


def test_the_search_finds_an_optimum_the_multistart_misses(card):
    # 35 deg, yaw 30: the 16 starts end at 3.7556 J, the screen's best points at 3.8387 J
    # (results/search3d/search3d_sizing.md), both verified.
    from admissible_energy.dynamics.robot.terrain import Terrain
    from admissible_energy.optim.robot_problem import POLISHES_3D, optimise3d
    from admissible_energy.optim.robot_screening import TIED_POLISHES

    terrain = Terrain(math.radians(35.0), math.radians(30.0))
    searched = optimise3d(card, terrain, "max")
    multistart = optimise3d(card, terrain, "max", search=False)
    assert searched.searched and not multistart.searched
    assert searched.starts <= POLISHES_3D + TIED_POLISHES < multistart.starts
    assert searched.value_J > multistart.value_J + 0.05
    assert searched.value_J == pytest.approx(searched.indicators.Ta, abs=1e-9)


def test_the_tied_grid_sets_each_group_alike(card):
    from admissible_energy.optim.robot_nlp import variables
    from admissible_energy.optim.robot_screening import tied_points, with_tied

    apart, tied = variables(card, False), variables(card, True)
    q = tied_points(card, apart)
    assert q.shape == (81, 8)
    for members in tied.members:
        columns = [apart.names.index(j) for j in members]
        assert np.all(q[:, columns] == q[:, columns[:1]])
    lo, hi = apart.lower[:8], apart.upper[:8]
    assert np.all((q >= lo - 1e-15) & (q <= hi + 1e-15)) and len({tuple(v) for v in q}) == 81
    assert any(np.allclose(v, lo, atol=1e-12) for v in q) and any(np.allclose(v, hi, atol=1e-12) for v in q)
    # Tied already (the groups' variables) or grouped nowhere: nothing more to screen.
    assert tied_points(card, tied).shape == (0, 4) and tied_points(card, apart, budget=80).shape == (0, 8)
    assert with_tied(q[:10], q[5:20]).shape == (20, 8)


def test_the_search_reaches_the_tied_basin_on_a_one_sided_slope(card, monkeypatch):
    # The differential unlocked, 35 deg, the slope under the left wheels: the multistart's
    # optimum (3.8327 J) lies next to the joint limits' vertex with every leg folded, left
    # and right alike, which only its start from the tied optimum reaches; without the tied
    # configurations polished the screen held nothing near it and the search ended at 3.8266 J.
    from admissible_energy.dynamics.robot.terrain import Terrain
    from admissible_energy.optim import robot_screening
    from admissible_energy.optim.robot_problem import POLISHES_3D, optimise3d

    free, terrain = card.with_roles({"differential_left": "passive"}), Terrain(math.radians(35.0), 0.0, "left")
    searched = optimise3d(free, terrain, "max")
    multistart = optimise3d(free, terrain, "max", search=False)
    assert searched.searched and searched.value_J >= multistart.value_J - 1e-6
    assert searched.value_J == pytest.approx(3.8327, abs=1e-4)
    assert searched.starts == POLISHES_3D + robot_screening.TIED_POLISHES
    monkeypatch.setattr(robot_screening, "TIED_POLISHES", 0)
    untied = optimise3d(free, terrain, "max")
    assert untied.searched and untied.value_J < searched.value_J - 0.005


def test_the_sizing_report_counts_a_search_short_of_a_reference():
    from admissible_energy.studies.benchmark.search3d_sizing import SETTINGS, _named, label, report

    def row(problem, multistart, grid, values):
        return {"problem": problem, "multistart": [multistart, 1.0, 16], "grid": grid,
                "searches": {label(s): [v, 0.1, 8] for s, v in zip(SETTINGS, values)}}

    short = [3.8327] + [3.8266] * (len(SETTINGS) - 1)
    rows = [row(["thesis_platform", None, 35.0, 0.0, "left", "max", "differential_left=passive"], 3.8327, math.nan,
                short),
            # A minimum: the grid's lower value is the reference, and the search reaches it.
            row(["rocker_bogie", 5.0, 20.0, 0.0, "both", "min", ""], 2.5, 2.4, [2.4] * len(SETTINGS))]
    text = report(rows, (1.0, 2.0))
    assert f"| {label(SETTINGS[0])} | 0 of 2 |" in text and f"| {label(SETTINGS[1])} | 1 of 2 |" in text
    assert "miss: ['thesis_platform', None, 35.0, 0.0, 'left', 'max', 'differential_left=passive']: 3.826600" in text
    # Raw rows of the first form: six problem fields, the searches listed in order.
    old = _named({"problem": ["upkie", 5.0, 20.0, 0.0, "both", "max"], "multistart": [1.0, 1.0, 16], "grid": 1.0,
                  "searches": [[1.0, 0.1, 8], [2.0, 0.1, 6], [3.0, 0.1, 8], [4.0, 0.1, 10]]})
    assert old["problem"][-1] == "" and old["searches"]["384/6"] == [2.0, 0.1, 6]
