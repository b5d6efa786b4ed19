"""The multistart search finds the optimum, and the verification rejects what it must.

- Brute force: at slopes from 20 to 70 deg, for both objectives, no point of a 9^4 grid
  over the joint limits that is feasible (checked on the Pinocchio reference kinematics)
  beats the optimum by more than the NLP tolerance.
- Search robustness: one start without screening still reaches the default optimum where
  the landscape allows (active-set continuation carries it across a change of contacts);
  where it does not, the failure is the documented one.
- Verification: a candidate that violates a constraint on the reference kinematics, or
  whose value the impact QP does not confirm, is skipped with its reason; when nothing
  remains, the error names it.
"""

from __future__ import annotations

import itertools
import math

import casadi as ca
import numpy as np
import pytest

from admissible_energy.dynamics.batch import evaluate_batch
from admissible_energy.dynamics.errors import InputError, SolveError
from admissible_energy.dynamics.indicators import evaluate
from admissible_energy.dynamics.platform import JOINTS, Platform
from admissible_energy.dynamics.symbolic_indicators import ACTIVE_SETS
from admissible_energy.optim import solve
from admissible_energy.optim.solve import VIOLATION_TOLERANCE, nlp_parameters, optimise, reference_constraints

ANGLES_DEG = (20.0, 30.0, 40.0, 50.0, 60.0, 70.0)
PER_AXIS = 9
#: A grid point may beat the optimum by at most this much (J): the NLP stops at its KKT tolerance.
GRID_TOLERANCE_J = 1e-6
#: Where one start without screening does not reach the default optimum, and how it fails:
#: "local" (a worse local optimum) or the solver status of the failure. At 30 and 50 deg the
#: single start's basin holds a local maximum (0.03 and 0.11 J below the global one); screening
#: the joint grid for starts, on by default, is what finds the global one. At 70 deg the
#: feasible set is a small island the single start's solves do not reach (the solver reports
#: infeasibility); at 75 deg no configuration of the calibrated platform is stable with its
#: stability margin, and the search says so (test below).
SINGLE_START_FAILURES = {("max", 30.0): "local", ("max", 50.0): "local",
                         ("max", 70.0): "Infeasible_Problem_Detected", ("min", 70.0): "Infeasible_Problem_Detected"}
#: A slope too steep for every configuration, deg.
INFEASIBLE_ANGLE_DEG = 75.0


@pytest.fixture(scope="module")
def grid(platform: Platform) -> np.ndarray:
    axes = [np.linspace(*platform.joint_limits_rad[j], PER_AXIS) for j in JOINTS]
    return np.array(list(itertools.product(*axes)))


@pytest.fixture(scope="module")
def optima(platform: Platform) -> dict:
    return {(obj, a): optimise(platform, obj, math.radians(a)) for obj in ("max", "min") for a in ANGLES_DEG}


def _meets_terrain_constraints(platform: Platform, grid: np.ndarray, P: np.ndarray) -> np.ndarray:
    """Whether each grid point meets the NLP's stability and collision constraints (the
    NLP's own function, not the screening's)."""
    nlp = solve.build_nlp("Ta", ACTIVE_SETS[0], len(platform.outline_m), False, platform.convention)
    terrain = np.array([not name.startswith("lcp_") for name in nlp.constraint_names])
    _, g = nlp.evaluate.map(len(grid))(ca.DM(grid.T), P)
    return np.all(np.asarray(g)[terrain] >= 0.0, axis=0)


def _best_feasible_grid_point(platform: Platform, grid: np.ndarray, angle_deg: float, sense: float):
    theta = math.radians(angle_deg)
    values = evaluate_batch(platform, grid, theta)
    feasible = _meets_terrain_constraints(platform, grid, nlp_parameters(platform, theta, platform.speed_m_s, sense))
    feasible &= np.isfinite(values)
    order = np.argsort(-sense * np.where(feasible, values, -sense * np.inf))
    for i in order[:20]:
        # Confirm independently: Pinocchio constraints and the impact QP.
        if feasible[i] and min(reference_constraints(platform, grid[i], theta).values()) >= -VIOLATION_TOLERANCE:
            return evaluate(platform, grid[i], theta).Ta, grid[i]
    return None, None


@pytest.mark.parametrize("objective", ["max", "min"])
@pytest.mark.parametrize("angle_deg", ANGLES_DEG)
def test_no_feasible_grid_point_beats_the_optimum(platform: Platform, grid: np.ndarray, optima: dict,
                                                  objective: str, angle_deg: float) -> None:
    sense = 1.0 if objective == "max" else -1.0
    best, q = _best_feasible_grid_point(platform, grid, angle_deg, sense)
    assert best is not None, "the grid must hold feasible points"
    assert sense * (best - optima[objective, angle_deg].value_J) <= GRID_TOLERANCE_J, (np.degrees(q), best)


@pytest.mark.parametrize("objective", ["max", "min"])
@pytest.mark.parametrize("angle_deg", ANGLES_DEG)
def test_one_start_without_screening(platform: Platform, optima: dict, objective: str, angle_deg: float) -> None:
    expected = SINGLE_START_FAILURES.get((objective, angle_deg))
    default = optima[objective, angle_deg].value_J
    try:
        single = optimise(platform, objective, math.radians(angle_deg), n_starts=1, screen=False)
    except SolveError as exc:
        assert expected == exc.status, f"single start failed unexpectedly: {exc}"
        return
    if expected == "local":
        sense = 1.0 if objective == "max" else -1.0
        assert sense * (default - single.value_J) > 1e-3, "the documented local optimum is gone: update the table"
    else:
        assert expected is None, f"the documented failure {expected} no longer happens: update the table"
        assert single.value_J == pytest.approx(default, abs=1e-7)


def test_continuation_crosses_a_change_of_contacts(platform: Platform, optima: dict) -> None:
    """At 20 deg the single start's active set is not the optimum's: the optimum is only
    reached by continuing into the neighbouring set."""
    single = optimise(platform, "min", math.radians(20.0), n_starts=1, screen=False)
    start = solve.default_starts(platform, 1)[0]
    start_contacts = evaluate(platform, start, math.radians(20.0)).active_contacts
    assert single.indicators.active_contacts != start_contacts
    assert single.value_J == pytest.approx(optima["min", 20.0].value_J, abs=1e-7)


@pytest.mark.parametrize("objective", ["max", "min"])
def test_a_slope_no_configuration_can_stand_on_is_reported_infeasible(platform: Platform, grid: np.ndarray,
                                                                     objective: str) -> None:
    """At 75 deg the search fails with the solver's infeasibility, and rightly: no point of
    the joint grid satisfies the constraints there."""
    theta = math.radians(INFEASIBLE_ANGLE_DEG)
    with pytest.raises(SolveError) as info:
        optimise(platform, objective, theta)
    assert info.value.status == "Infeasible_Problem_Detected"
    assert not np.any(_meets_terrain_constraints(platform, grid, nlp_parameters(platform, theta, platform.speed_m_s, 1.0)))


# --- verification that rejects ----------------------------------------------------------------------------


def _solution(q: np.ndarray, value: float, order: int) -> "solve._Solution":
    names = solve.build_nlp("Ta", ACTIVE_SETS[0], 4).constraint_names
    g = np.ones(len(names))
    return solve._Solution(np.asarray(q, dtype=float), value, g, ACTIVE_SETS[0], "Solve_Succeeded", "sqpmethod",
                           (order, 1))


@pytest.fixture(scope="module")
def true_max(platform: Platform):
    return optimise(platform, "max", math.radians(40.0))


def test_bad_candidates_are_skipped_with_their_reasons(platform: Platform, true_max, monkeypatch) -> None:
    good_q = true_max.q_rad
    outside = good_q.copy()
    outside[1] = platform.joint_limits_rad["RS"][1] + 0.05  # RS 0.05 rad beyond its upper limit
    fabricated = [
        _solution(outside, true_max.value_J + 0.2, 0),
        _solution(good_q, true_max.value_J + 0.1, 1),  # a value the impact QP does not confirm
        _solution(good_q, true_max.value_J, 2),
    ]
    monkeypatch.setattr(solve, "_solve_from", lambda nlps, x0, *args, **kwargs: fabricated if x0 is not None else [])
    result = optimise(platform, "max", math.radians(40.0), starts=good_q[None, :])
    assert result.value_J == pytest.approx(true_max.value_J, abs=1e-9)
    assert len(result.rejected) == 2
    assert "constraint RS_upper violated by 0.05" in result.rejected[0]
    assert "impact LCP gives Ta" in result.rejected[1] and "NLP" in result.rejected[1]


def test_nothing_verified_is_an_error_naming_why(platform: Platform, true_max, monkeypatch) -> None:
    wrong = [_solution(true_max.q_rad, true_max.value_J + 0.1, 0)]
    monkeypatch.setattr(solve, "_solve_from", lambda *args, **kwargs: wrong)
    with pytest.raises(SolveError, match="failed verification; last: .*impact LCP gives Ta") as info:
        optimise(platform, "max", math.radians(40.0), starts=true_max.q_rad[None, :])
    assert info.value.status == "Verification_Failed"


def test_verification_tolerance_is_tight(platform: Platform, true_max) -> None:
    """A candidate 1e-5 J off, or 1e-5 rad past a limit, is rejected."""
    names = solve.build_nlp("Ta", ACTIVE_SETS[0], 4).constraint_names
    theta = math.radians(40.0)
    off = solve.verify_solution(platform, true_max.q_rad, theta, platform.speed_m_s, "Ta", true_max.value_J + 1e-5,
                        np.ones(len(names)), names)
    assert isinstance(off, str)
    past = true_max.q_rad.copy()
    past[0] = platform.joint_limits_rad["RE"][1] + 1e-5
    assert "RE_upper violated" in solve.verify_solution(platform, past, theta, platform.speed_m_s, "Ta",
                                                evaluate(platform, past, theta).Ta, np.ones(len(names)), names)


def test_verification_tolerance_is_relative_to_the_value(platform: Platform, true_max) -> None:
    """Above 1 J the value check is relative: 0.9 of the tolerance times |T_a| passes."""
    assert abs(true_max.value_J) > 2.0, "the check needs a value well above 1 J"
    names = solve.build_nlp("Ta", ACTIVE_SETS[0], 4).constraint_names
    near = true_max.value_J * (1.0 + 0.9 * solve.VALUE_TOLERANCE)
    cand = solve.verify_solution(platform, true_max.q_rad, math.radians(40.0), platform.speed_m_s, "Ta", near,
                         np.ones(len(names)), names)
    assert not isinstance(cand, str), cand
    assert cand.value == pytest.approx(true_max.value_J, rel=1e-12)


def test_the_optimum_scales_with_the_square_of_the_speed(platform: Platform, true_max) -> None:
    """The impact is linear in the approach speed: half the speed, the same optimal
    configuration and a quarter of T_a (verified at that speed, not at the platform's)."""
    half = optimise(platform, "max", math.radians(40.0), speed_m_s=0.5 * platform.speed_m_s)
    assert half.value_J == pytest.approx(0.25 * true_max.value_J, rel=1e-6)
    assert half.q_rad == pytest.approx(true_max.q_rad, abs=1e-4)
    assert half.indicators.T == pytest.approx(0.25 * true_max.indicators.T, rel=1e-9)


@pytest.mark.parametrize(("starts", "message"), [
    (np.zeros((0, 4)), r"starts have shape \(0, 4\); they must be finite, shape \(k, 4\) with k >= 1"),
    (np.zeros((2, 4, 3)), r"starts have shape \(2, 4, 3\)"),
    (np.zeros((2, 3)), r"starts have shape \(2, 3\)"),
    (np.array([[0.0, 0.1, np.nan, 0.2]]), r"starts have shape \(1, 4\); they must be finite"),
    ([["a", "b", "c", "d"]], r"^starts must be a \(k, 4\) array of joint angles in rad$"),
])
def test_bad_starts_are_refused_naming_the_shape(platform: Platform, starts, message: str) -> None:
    with pytest.raises(InputError, match=message):
        optimise(platform, "max", math.radians(40.0), starts=starts)


@pytest.mark.parametrize(("reasons", "status"), [
    ([], "failed"),
    (["no colon here"], "failed"),
    (["ground both: Maximum_Iterations_Exceeded", "ground rear: Restoration_Failed: at 3",
      "ground front: Maximum_Iterations_Exceeded"], "Maximum_Iterations_Exceeded"),
    (["a: Restoration_Failed: at 3", "b: Restoration_Failed: at 3", "c: Maximum_Iterations_Exceeded"],
     "Restoration_Failed: at 3"),
    (["a: Maximum_Iterations_Exceeded", "b: Maximum_Iterations_Exceeded", "c: Infeasible_Problem_Detected"],
     "Infeasible_Problem_Detected"),
])
def test_a_failed_search_reports_its_most_telling_status(reasons: list[str], status: str) -> None:
    """Infeasibility anywhere wins (the problem has no solution), else the commonest status."""
    assert solve._summarise(reasons) == status


def test_a_continuation_made_by_an_earlier_start_is_not_solved_again(platform: Platform, monkeypatch) -> None:
    """Two identical starts at 20 deg (where the minimum needs a continuation): the second
    solves its own start's set again but not the continuation the first already made."""
    from admissible_energy.optim.nlp import ConfigurationNLP

    solves: list[int] = []
    original = ConfigurationNLP.solve

    def counted(self, *args, **kwargs):
        solves.append(1)
        return original(self, *args, **kwargs)

    monkeypatch.setattr(ConfigurationNLP, "solve", counted)
    start = solve.default_starts(platform, 1)
    optimise(platform, "min", math.radians(20.0), starts=start, screen=False)
    once = len(solves)
    solves.clear()
    optimise(platform, "min", math.radians(20.0), starts=np.vstack([start, start]), screen=False)
    assert once >= 2, "the single start should continue into another set"
    assert len(solves) == once + 1


def test_below_1_j_the_value_check_is_absolute(platform: Platform, true_max) -> None:
    """At half speed the maximum is a quarter of the 40 deg one (below 1 J): there the
    tolerance is 1e-6 J absolute, so 1.5e-6 J off is rejected."""
    names = solve.build_nlp("Ta", ACTIVE_SETS[0], 4).constraint_names
    speed, value = 0.5 * platform.speed_m_s, 0.25 * true_max.value_J
    assert value < 1.0
    theta = math.radians(40.0)
    exact = solve.verify_solution(platform, true_max.q_rad, theta, speed, "Ta", value, np.ones(len(names)), names)
    assert not isinstance(exact, str), exact
    off = solve.verify_solution(platform, true_max.q_rad, theta, speed, "Ta", exact.value + 1.5 * solve.VALUE_TOLERANCE,
                        np.ones(len(names)), names)
    assert isinstance(off, str) and "impact LCP gives Ta" in off


@pytest.mark.parametrize("solvers", [solve.SOLVERS, ("ipopt",)])
def test_solving_prints_nothing(platform: Platform, solvers: tuple[str, ...], capfd) -> None:
    """No solver writes to the terminal (a table or JSON on stdout must stay clean)."""
    optimise(platform, "max", math.radians(40.0), n_starts=2, screen=False, solvers=solvers)
    out, err = capfd.readouterr()
    assert out == "" and err == ""
