"""The one optimisation loop (optim.loop) that the planar and the 3-D optimisers run:
verification best first with reproducible ties, the search before the multistart, the
failure where nothing verifies; and both optimisers go through it."""

from __future__ import annotations

import dataclasses
import math

import pytest

from admissible_energy.dynamics.errors import SolveError
from admissible_energy.optim import loop
from admissible_energy.optim.loop import Rejection, Verdict, best_verified, run


@dataclasses.dataclass
class Sol:
    value: float
    order: tuple[int, int]
    good: bool = True


def _verify(sol: Sol):
    return sol if sol.good else Rejection(f"bad {sol.order}")


def test_the_best_verified_solution_wins_and_the_better_ones_are_named():
    sols = [Sol(1.0, (0, 1)), Sol(3.0, (1, 1), good=False), Sol(2.0, (2, 1))]
    verdict = best_verified(sols, +1.0, _verify)
    assert verdict.solution.value == 2.0
    assert [r.reason for r in verdict.rejections] == ["bad (1, 1)"]
    minimum = best_verified(sols, -1.0, _verify)
    assert minimum.solution.value == 1.0 and not minimum.rejections


def test_ties_go_to_the_earliest_start_and_set():
    sols = [Sol(2.0 + 1e-10, (3, 1)), Sol(2.0, (1, 2)), Sol(2.0 - 1e-10, (1, 1))]
    assert best_verified(sols, +1.0, _verify).solution.order == (1, 1)
    # Beyond the tie tolerance the better value wins whatever its order.
    sols = [Sol(2.0 + 1e-6, (3, 1)), Sol(2.0, (1, 1))]
    assert best_verified(sols, +1.0, _verify).solution.order == (3, 1)


class FakeProblem:
    sense = 1.0

    def __init__(self, searched, multistart):
        self._searched, self._multistart, self.calls = searched, multistart, []

    def search(self):
        self.calls.append("search")
        return self._searched

    def multistart(self, searched):
        self.calls.append("multistart")
        return self._multistart, 7

    def verify(self, sol):
        return _verify(sol)

    def result(self, verdict: Verdict, solutions, starts, elapsed_s, searched):
        return (verdict.solution.value, starts, searched)

    def failure(self, verdict, solutions, starts):
        return SolveError(f"nothing of {len(solutions)} from {starts} starts; {len(verdict.rejections)} rejected",
                          status="failed")


def test_a_verified_search_ends_it_before_the_multistart():
    problem = FakeProblem(([Sol(5.0, (0, 1))], 2), [Sol(9.0, (0, 1))])
    assert run(problem) == (5.0, 2, True)
    assert problem.calls == ["search"]


def test_a_search_without_a_verified_solution_falls_back_to_the_multistart():
    problem = FakeProblem(([Sol(5.0, (0, 1), good=False)], 2), [Sol(4.0, (1, 1))])
    assert run(problem) == (4.0, 7, False)
    assert problem.calls == ["search", "multistart"]
    assert run(FakeProblem(None, [Sol(4.0, (1, 1))])) == (4.0, 7, False)


def test_nothing_verified_raises_the_problems_failure():
    with pytest.raises(SolveError, match="nothing of 1 from 7 starts; 1 rejected"):
        run(FakeProblem(None, [Sol(4.0, (1, 1), good=False)]))


def test_the_planar_and_the_3d_optimisers_both_run_the_loop(monkeypatch):
    from admissible_energy.dynamics.platform import load_platform
    from admissible_energy.dynamics.robot.card import load_card
    from admissible_energy.dynamics.robot.terrain import Terrain
    from admissible_energy.optim import robot_problem as solve3d
    from admissible_energy.optim import solve

    seen = []
    real = loop.run

    def counted(problem):
        seen.append(type(problem).__name__)
        return real(problem)

    monkeypatch.setattr(solve, "run", counted)
    monkeypatch.setattr(solve3d, "run", counted)
    planar = solve.optimise(load_platform(), "max", math.radians(35))
    spatial = solve3d.optimise3d(load_card(), Terrain(math.radians(35)), "max", n_starts=2)
    assert seen == ["PlanarProblem", "RobotProblem"]
    assert isinstance(planar, loop.Optimum) and isinstance(spatial, loop.Optimum)


def test_the_shared_verification_checks():
    assert loop.worst_violation({"a": 0.2, "b": -0.03, "c": 0.0}) == (pytest.approx(0.03), "b")
    assert loop.worst_violation({"a": 0.2, "c": 0.1}) == (0.0, "c")
    assert loop.agrees(3.0 + 2e-6, 3.0, 1e-6)  # relative above 1 J
    assert not loop.agrees(3.0 + 4e-6, 3.0, 1e-6)
    assert not loop.agrees(0.5 + 2e-6, 0.5, 1e-6)  # absolute below
    assert not loop.agrees(float("nan"), 3.0, 1e-6)
    assert loop.binding({"x": 1e-7, "y": 0.1, "lcp_a": -1e-9}) == ("lcp_a", "x")
