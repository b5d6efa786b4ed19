"""The 3-D search (``optimise3d(..., search=True)``): the order of the screened starts, the
stop once two polishes agree, and its optimum against the multistart's."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from admissible_energy.dynamics.errors import InputError
from admissible_energy.optim.search import POLISHES, polish_until_agree, screen_order

VALUES = [3.2, 3.9, np.nan, 3.5, 4.4, 3.7]
VIOLATIONS = [0.0, 0.0, 0.0, 0.0, 0.02, 1e-9]


@dataclasses.dataclass
class _Solve:
    value: float


def test_feasible_starts_come_first_best_value_first_then_the_least_violating():
    # 4.4 J violates its constraints: it goes after every feasible start; NaN last.
    assert screen_order(VALUES, VIOLATIONS, 1.0, 1e-6) == [1, 5, 3, 0, 4, 2]
    assert screen_order(VALUES, VIOLATIONS, -1.0, 1e-6) == [0, 3, 5, 1, 4, 2]


def test_the_best_screened_start_is_polished_first_and_the_search_stops_once_two_agree():
    polished = []

    def solve(i: int) -> list[_Solve]:
        polished.append(i)
        # Starts 1 and 3 reach the same optimum; 5 a worse one.
        return [_Solve({1: 4.0, 5: 3.8, 3: 4.0}.get(i, 3.0))]

    out, count = polish_until_agree(screen_order(VALUES, VIOLATIONS, 1.0, 1e-6), solve, 1.0)
    assert polished == [1, 5, 3] and count == 3
    assert max(s.value for s in out) == 4.0


def test_a_search_that_never_agrees_stops_at_its_most_polishes():
    out, count = polish_until_agree(list(range(10)), lambda i: [_Solve(float(i))], 1.0)
    assert count == POLISHES and len(out) == POLISHES


def test_a_failed_polish_neither_agrees_nor_resets_the_best():
    results = {0: [_Solve(2.0)], 1: [], 2: [_Solve(2.0)]}
    _, count = polish_until_agree([0, 1, 2, 3], lambda i: results.get(i, [_Solve(9.0)]), 1.0)
    assert count == 3


@pytest.fixture(scope="module")
def card():
    from admissible_energy.dynamics.robot.card import load_card

    return load_card()


def test_search_must_be_true_or_false(card):
    from admissible_energy.dynamics.robot.terrain import Terrain
    from admissible_energy.optim.robot_problem import optimise3d

    with pytest.raises(InputError, match="search is 'yes'; it must be true or false"):
        optimise3d(card, Terrain(math.radians(25.0), math.radians(45.0)), search="yes")


def test_the_search_finds_the_multistart_optimum_where_its_sizing_says_it_does(card):
    # 25 deg, yaw 45 and 35 deg, yaw 15: the benchmark problems the search (at most 4
    # polished) solves to the multistart's optimum (results/search3d/search3d_sizing.md);
    # on the other two it misses, which is why it is not the default.
    from admissible_energy.dynamics.robot.terrain import Terrain
    from admissible_energy.optim.robot_problem import optimise3d

    terrain = Terrain(math.radians(25.0), math.radians(45.0))
    searched = optimise3d(card, terrain, "max", search=True)
    multistart = optimise3d(card, terrain, "max")
    assert searched.searched and not multistart.searched
    assert searched.starts <= POLISHES < multistart.starts
    assert abs(searched.value_J - multistart.value_J) <= 1e-6
