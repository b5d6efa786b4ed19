"""The active-set Newton polish of the grid search (:mod:`optim.newton`).

- Cross-method: where the polish accepts a screened point's result, the compiled SQP from
  the same point reaches the same optimum (value and joints).
- Where the optimum is held by a terrain constraint (min T_a at 65 deg), the polish refuses
  (its iteration ignores those constraints) and the constrained polish's result is what the
  search keeps.
- A non-isolated minimum (min T_a at 40 deg: T_a constant along a family of
  configurations, the Hessian singular there) is accepted, at the SQP's value.
- A planted saddle (a Hessian with a negative pivot) fails the curvature test.
- The grid search with the polish finds the optimum the search without it finds.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

from admissible_energy.dynamics.compiler import jit_available
from admissible_energy.dynamics.platform import Platform
from admissible_energy.optim import newton, polish
from admissible_energy.optim.screening import screened_starts
from admissible_energy.optim.solve import PlanarProblem, SOLVERS, nlp_parameters, optimise

pytestmark = pytest.mark.skipif(bool(jit_available()), reason="the polish runs with compiled solvers: needs gcc")


def _problem(platform: Platform, objective: str, angle_deg: float) -> tuple[PlanarProblem, np.ndarray]:
    theta = math.radians(angle_deg)
    sense = 1.0 if objective == "max" else -1.0
    P = nlp_parameters(platform, theta, platform.speed_m_s, sense)
    problem = PlanarProblem(platform, objective, theta, platform.speed_m_s, "Ta", sense, P, SOLVERS, True)
    return problem, screened_starts(platform, P, sense, "Ta", count=2, jit=True)


@pytest.mark.parametrize("angle_deg", [15.0, 35.0, 65.0])
def test_an_accepted_polish_is_the_sqps_optimum(platform: Platform, angle_deg: float) -> None:
    problem, points = _problem(platform, "max", angle_deg)
    x0 = points[0]
    active = polish.consistent_sets(problem.nlps, x0, problem.P, problem.signs)[0]
    nlp = problem.nlps[active]
    fast = newton.polish(nlp, x0, problem.P, *problem.bounds)
    assert fast is not None and fast.solver == newton.SOLVER
    sqp = nlp.solve(x0, problem.P, *problem.bounds, solvers=SOLVERS[:1])
    assert sqp.success
    assert fast.objective == pytest.approx(sqp.objective, abs=1e-9)
    np.testing.assert_allclose(fast.x, sqp.x, atol=1e-7)
    np.testing.assert_allclose(fast.g, sqp.g, atol=1e-7)
    assert np.min(fast.g) >= 0.0


def test_a_constraint_held_optimum_is_refused_by_the_box_polish(platform: Platform) -> None:
    """min T_a at 65 deg: the box polish refuses every screened point (a terrain constraint
    holds the optimum); the optimum comes from the constrained polish
    (:mod:`optim.constrained_newton`, from the saddle at the best grid vertex)."""
    problem, points = _problem(platform, "min", 65.0)
    refused = 0
    for x0 in points:
        active = polish.consistent_sets(problem.nlps, x0, problem.P, problem.signs)[0]
        if newton.polish(problem.nlps[active], x0, problem.P, *problem.bounds) is None:
            refused += 1
    assert refused == len(points)
    result = optimise(platform, "min", math.radians(65.0), jit=True)
    assert result.solver == newton.SOLVER
    # A terrain (not joint-limit) constraint binds at that optimum: what the box Newton step ignores.
    assert any(not name.endswith(("_lower", "_upper")) for name in result.binding_constraints)


def test_a_non_isolated_minimum_is_accepted_at_the_sqps_value(platform: Platform) -> None:
    problem, points = _problem(platform, "min", 40.0)
    x0 = points[0]
    active = polish.consistent_sets(problem.nlps, x0, problem.P, problem.signs)[0]
    nlp = problem.nlps[active]
    fast = newton.polish(nlp, x0, problem.P, *problem.bounds)
    assert fast is not None
    sqp = nlp.solve(x0, problem.P, *problem.bounds, solvers=SOLVERS[:1])
    assert sqp.success and fast.objective == pytest.approx(sqp.objective, abs=1e-9)
    # Degenerate: the Hessian of the objective at the accepted point has a (near) zero
    # eigenvalue, which the sufficient condition (positive definite) refused.
    x = nlp.problem["x"]
    hessian = ca.Function("h", [x, nlp.problem["p"]], [ca.hessian(nlp.problem["f"], x)[0]])
    eigenvalues = np.linalg.eigvalsh(np.array(hessian(fast.x, problem.P)))
    assert abs(eigenvalues).min() < 1e-6 and eigenvalues.min() > -newton.CURVATURE_MARGIN


def test_the_newton_system_descends_where_the_hessian_curves_down() -> None:
    # Positive definite: the Newton step itself.
    spd = np.array([[2.0, 0.5], [0.5, 1.0]])
    step = ca.Function("s", [], [newton._descent_solve(ca.SX(spd), ca.SX([1.0, -1.0]), 1e-6)])()["o0"].full().ravel()
    np.testing.assert_allclose(step, np.linalg.solve(spd, [1.0, -1.0]), atol=1e-14)
    # Curving down along the second joint: the pivot's magnitude, so x - step still descends.
    concave = np.diag([2.0, -0.5])
    step = ca.Function("s", [], [newton._descent_solve(ca.SX(concave), ca.SX([1.0, 1.0]), 1e-6)])()["o0"].full().ravel()
    np.testing.assert_allclose(step, [0.5, 2.0])
    # Singular: the floor bounds the step along the flat direction.
    flat = np.diag([1.0, 0.0])
    step = ca.Function("s", [], [newton._descent_solve(ca.SX(flat), ca.SX([1.0, 1e-9]), 1e-6)])()["o0"].full().ravel()
    np.testing.assert_allclose(step, [1.0, 1e-3])


def test_a_negative_pivot_fails_the_curvature_test() -> None:
    pivots = ca.Function("pivots", [], [newton.ldl_pivots(ca.SX(np.array([[2.0, 1.0], [1.0, 2.0]])))])()["o0"]
    np.testing.assert_allclose(pivots.full().ravel(), [2.0, 1.5])
    saddle = ca.Function("saddle", [], [newton.ldl_pivots(ca.SX(np.array([[1.0, 2.0], [2.0, 1.0]])))])()["o0"]
    assert float(np.min(saddle.full())) < newton.CURVATURE_MARGIN


@pytest.mark.parametrize("objective", ["max", "min"])
@pytest.mark.parametrize("angle_deg", [25.0, 40.0])
def test_the_search_with_the_polish_finds_the_searchs_optimum(platform: Platform, monkeypatch, objective: str,
                                                              angle_deg: float) -> None:
    theta = math.radians(angle_deg)
    with_newton = optimise(platform, objective, theta, jit=True)
    monkeypatch.setattr(polish, "newton_polish", lambda *args: None)
    without = optimise(platform, objective, theta, jit=True)
    assert without.solver != newton.SOLVER
    assert with_newton.value_J == pytest.approx(without.value_J, abs=1e-9)
