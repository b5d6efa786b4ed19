"""Before IPOPT runs where the SQP fails from a start, the SQP is retried from the next
screened grid point (:func:`optim.polish.solve_set`); the screening keeps those points in
reserve without changing the starts it gives."""

from __future__ import annotations

import math

import numpy as np

from admissible_energy.dynamics.platform import load_platform


class _Solver:
    """An NLP whose SQP succeeds only from the points in ``good``; IPOPT always succeeds.
    Every call is logged as ``(active set, solvers, x)``."""

    constraint_names = ("stability",)

    def __init__(self, log: list, active, good: list[np.ndarray]) -> None:
        self.log, self.active, self.good = log, active, good

    def solve(self, x, P, lbx, ubx, solvers=None):
        from admissible_energy.optim.nlp import NLPSolve

        self.log.append((self.active, tuple(solvers), tuple(x)))
        ok = solvers[0] == "ipopt" or any(np.array_equal(x, g) for g in self.good)
        return NLPSolve(x, ok, solvers[0], "Solve_Succeeded" if ok else "Maximum_Iterations_Exceeded",
                        ((solvers[0], "x"),), 5, 0.0, -1.0, np.ones(1))


def _nlps(log: list, good: list[np.ndarray]) -> dict:
    from admissible_energy.dynamics.symbolic_indicators import ACTIVE_SETS

    return {a: _Solver(log, a, good) for a in ACTIVE_SETS}


def _signs(consistent: int):
    out = np.full(4, -1.0)
    out[consistent] = 1.0
    return lambda x, P: [out]


def test_a_failed_sqp_is_retried_from_the_next_screened_point_before_ipopt() -> None:
    from admissible_energy.dynamics.symbolic_indicators import ACTIVE_SETS
    from admissible_energy.optim.polish import solve_set as _solve_set

    log: list = []
    point, later = np.full(4, 0.5), np.full(4, 0.7)
    reserve = [point, later]
    active, run = _solve_set(_nlps(log, [point]), ACTIVE_SETS[0], np.zeros(4), np.zeros(3), (None, None),
                             ("sqpmethod", "ipopt"), _signs(2), reserve)
    assert run.success and run.solver == "sqpmethod" and active == ACTIVE_SETS[2]
    assert [entry[1] for entry in log] == [("sqpmethod",), ("sqpmethod",)]  # no IPOPT
    assert log[1][2] == tuple(point) and [list(r) for r in reserve] == [list(later)]


def test_ipopt_runs_from_the_start_where_the_retry_fails_too() -> None:
    from admissible_energy.dynamics.symbolic_indicators import ACTIVE_SETS
    from admissible_energy.optim.polish import solve_set as _solve_set

    log: list = []
    reserve = [np.full(4, 0.5)]
    active, run = _solve_set(_nlps(log, []), ACTIVE_SETS[1], np.zeros(4), np.zeros(3), (None, None),
                             ("sqpmethod", "ipopt"), _signs(0), reserve)
    assert run.success and run.solver == "ipopt" and active == ACTIVE_SETS[1]
    assert [entry[1] for entry in log] == [("sqpmethod",), ("sqpmethod",), ("ipopt",)]
    assert log[2][2] == (0.0,) * 4 and reserve == []


def test_without_a_reserve_the_solvers_run_in_turn_as_before() -> None:
    from admissible_energy.dynamics.symbolic_indicators import ACTIVE_SETS
    from admissible_energy.optim.polish import solve_set as _solve_set

    log: list = []
    _solve_set(_nlps(log, []), ACTIVE_SETS[0], np.zeros(4), np.zeros(3), (None, None), ("sqpmethod", "ipopt"),
               _signs(0), [])
    assert [entry[1] for entry in log] == [("sqpmethod", "ipopt")]


def test_the_reserve_does_not_change_the_screened_starts() -> None:
    from admissible_energy.optim.screening import screened_starts
    from admissible_energy.optim.solve import nlp_parameters

    platform = load_platform()
    for angle in (35.0, 65.0):
        P = nlp_parameters(platform, math.radians(angle), platform.speed_m_s, 1.0)
        plain = screened_starts(platform, P, 1.0)
        more = screened_starts(platform, P, 1.0, reserve=4)
        assert len(plain) < len(more) <= len(plain) + 4  # fewer where fewer grid points are feasible
        np.testing.assert_array_equal(more[:len(plain)], plain)


def test_at_65_deg_the_retry_replaces_the_ipopt_fallbacks_at_the_same_optimum() -> None:
    """From the default starts alone (no screened reserve) the SQP fails and IPOPT runs; in
    the multistart with the screening (``n_starts``) the reserve replaces every IPOPT run and
    the optimum is the same, and so it is in the grid search (the default), with no IPOPT either."""
    import pytest

    from admissible_energy.optim.solve import default_starts, optimise
    from admissible_energy.studies.benchmark.fallbacks import counting_solves

    platform = load_platform()
    with counting_solves() as plain:
        alone = optimise(platform, "max", math.radians(65.0), starts=default_starts(platform, 8))
    with counting_solves() as called:
        result = optimise(platform, "max", math.radians(65.0), n_starts=8)
    with counting_solves() as searched:
        found = optimise(platform, "max", math.radians(65.0))
    assert plain.fallbacks >= 1 and called.fallbacks == 0 and searched.fallbacks == 0
    assert result.value_J == alone.value_J
    assert found.searched and found.value_J == pytest.approx(alone.value_J, abs=1e-9)
