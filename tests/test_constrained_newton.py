"""The constrained Newton polish (:mod:`optim.constrained_newton`).

- Cross-method: where the box Newton polish ends violating terrain constraints and the
  constrained polish is accepted (min T_a at 35 deg, held by the rear stability margin
  and the front elbow's clearance; max T_a at 40 deg, held by the rear stability margin),
  the compiled SQP from the same grid point reaches the same optimum, and the constraints
  it binds are among those the polish made equalities.
- A constraint chosen that does not hold the optimum there is refused, not accepted at a
  worse point: one that leaves the real holding constraint violated (max T_a at 40 deg),
  and one whose surface holds a KKT point of negative multiplier, every other constraint
  met (min T_a at 25 deg, the rear stability margin: the multiplier test alone refuses it).
- A saddle of the box problem at a grid vertex (min T_a at 65 deg): the box polish stays
  there, feasible, and refuses it; the constrained polish on the nearest terrain constraint,
  strongly held joints kept and steps damped, reaches the SQP's optimum, where the
  undamped iteration from the same point wanders off.
- The saddle start's hold is a device of the steps only: an end where a joint is kept at
  its limit by it alone (min T_a at 60 deg, the front shoulder; feasible, above the SQP's
  optimum from the same point) is refused.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from admissible_energy.dynamics.compiler import jit_available
from admissible_energy.dynamics.platform import Platform
from admissible_energy.optim import constrained_newton, newton, polish
from admissible_energy.optim.screening import screened_starts
from admissible_energy.optim.search import PLANAR_POLISHES, SEARCH_POINTS_PER_AXIS
from admissible_energy.optim.solve import PlanarProblem, SOLVERS, nlp_parameters

pytestmark = pytest.mark.skipif(bool(jit_available()), reason="the polish runs with compiled solvers: needs gcc")


def _points(platform: Platform, objective: str, angle_deg: float) -> tuple[PlanarProblem, np.ndarray]:
    """The problem and the grid search's own screened points."""
    theta = math.radians(angle_deg)
    sense = 1.0 if objective == "max" else -1.0
    P = nlp_parameters(platform, theta, platform.speed_m_s, sense)
    problem = PlanarProblem(platform, objective, theta, platform.speed_m_s, "Ta", sense, P, SOLVERS, True)
    return problem, screened_starts(platform, P, sense, "Ta", count=PLANAR_POLISHES, per_axis=SEARCH_POINTS_PER_AXIS,
                                    jit=True)


def _nlp(problem: PlanarProblem, x0: np.ndarray):
    return problem.nlps[polish.consistent_sets(problem.nlps, x0, problem.P, problem.signs)[0]]


@pytest.mark.parametrize(("objective", "angle_deg", "index"), [("min", 35.0, 0), ("max", 40.0, 2)])
def test_an_accepted_constrained_polish_is_the_sqps_optimum(platform: Platform, objective: str, angle_deg: float,
                                                             index: int) -> None:
    problem, points = _points(platform, objective, angle_deg)
    x0 = points[index]
    nlp = _nlp(problem, x0)
    assert newton.polish(nlp, x0, problem.P, *problem.bounds) is None  # the box polish alone refuses
    fast = constrained_newton.polish(nlp, x0, problem.P, *problem.bounds)
    assert fast is not None
    sqp = nlp.solve(x0, problem.P, *problem.bounds, solvers=SOLVERS[:1])
    assert sqp.success
    assert fast.objective == pytest.approx(sqp.objective, abs=1e-9)
    assert np.min(fast.g) >= -constrained_newton.FEASIBILITY_TOLERANCE
    # The terrain constraints the SQP binds are zero at the polish's point too.
    binding = [i for i, name in enumerate(nlp.constraint_names) if sqp.g[i] <= 1e-7 and not name.startswith("lcp_")]
    assert binding and np.max(np.abs(fast.g[binding])) <= 1e-7


def _with_equality(problem: PlanarProblem, nlp, x0: np.ndarray, name: str, hold: float = 0.0) -> np.ndarray:
    """The constrained polish's output from ``x0`` with the terrain constraint ``name`` made
    an equality (``hold`` 1: as from a saddle)."""
    names = [nlp.constraint_names[i] for i in constrained_newton.terrain_rows(nlp)]
    chosen = np.zeros((len(names), constrained_newton.MOST_CONSTRAINTS))
    chosen[names.index(name), 0] = 1.0
    data = np.concatenate([problem.P, *problem.bounds, chosen.ravel(order="F"), [hold]])
    return constrained_newton.constrained_function(nlp)(x0, data)[0]


def test_a_constraint_that_does_not_hold_the_optimum_is_refused(platform: Platform) -> None:
    problem, points = _points(platform, "max", 40.0)
    x0 = points[2]
    # The optimum there is held by the rear stability margin; the front one is slack.
    assert _with_equality(problem, _nlp(problem, x0), x0, "stability_slope_front")[0] == 0.0


def test_a_kkt_point_of_negative_multiplier_is_refused(platform: Platform) -> None:
    problem, points = _points(platform, "min", 25.0)
    x0 = points[0]
    nlp = _nlp(problem, x0)
    out = _with_equality(problem, nlp, x0, "stability_slope_rear")
    assert out[0] == 0.0
    # Its point is feasible but worse than the optimum the box polish finds from there.
    n = len(x0)
    assert np.min(out[2 + n:]) >= -constrained_newton.FEASIBILITY_TOLERANCE
    box = newton.polish(nlp, x0, problem.P, *problem.bounds)
    assert box is not None and box.objective < out[1] - 1e-6


def test_a_saddle_at_a_grid_vertex_is_polished_on_its_nearest_constraint(platform: Platform) -> None:
    """min T_a at 65 deg from the screen's best point, the grid vertex (-7.7, 16, -16, -85) deg:
    the box polish ends where it started, feasible, and refuses it (a saddle: the front
    shoulder's gradient vanishes there and its curvature is negative). The constrained
    polish, the strongly held joints kept at their limits and its steps damped, walks the
    shoulder down to the rear stability margin and reaches the SQP's optimum (to 1e-9 J);
    undamped (hold 0) from the same point it wanders off and is refused."""
    problem, points = _points(platform, "min", 65.0)
    x0 = points[0]
    np.testing.assert_allclose(np.degrees(x0), [-7.7, 16.0, -16.0, -85.0], atol=0.06)
    nlp = _nlp(problem, x0)
    bounds = np.concatenate([problem.P, *problem.bounds])
    box = newton.newton_function(nlp)(x0, bounds)[0]
    n = len(x0)
    assert box[0] == 0.0 and np.allclose(box[2:2 + n], x0)
    assert np.min(box[2 + n:]) >= -constrained_newton.FEASIBILITY_TOLERANCE
    fast = constrained_newton.polish(nlp, x0, problem.P, *problem.bounds)
    assert fast is not None
    sqp = nlp.solve(x0, problem.P, *problem.bounds, solvers=SOLVERS[:1])
    assert sqp.success and fast.objective == pytest.approx(sqp.objective, abs=1e-9)
    rear = nlp.constraint_names.index("stability_slope_rear")
    assert abs(fast.g[rear]) <= 1e-7
    assert _with_equality(problem, nlp, x0, "stability_slope_rear")[0] == 0.0


def test_a_joint_kept_at_its_limit_only_by_the_saddle_hold_is_refused(platform: Platform) -> None:
    """The hold of a start from a saddle (``hold`` 1: the joints f's gradient pushes clearly
    outward at the start kept at their limits) is a device of the steps, not a condition of
    a minimum: the acceptance tests hold a joint only where the Lagrangian's gradient does.
    min T_a at 60 deg from the screen's second point, the rear stability margin made the
    equality: the held iteration ends with the front shoulder kept at its lower limit, every
    constraint met, 0.9 mJ above the SQP's optimum from the same point (where the shoulder
    leaves the limit); that end is refused. Acceptance tests that reused the steps' hold
    accept it."""
    problem, points = _points(platform, "min", 60.0)
    x0 = points[1]
    nlp = _nlp(problem, x0)
    n = len(x0)
    out = _with_equality(problem, nlp, x0, "stability_slope_rear", hold=1.0)
    front_shoulder = 2
    assert out[2 + front_shoulder] == pytest.approx(problem.bounds[0][front_shoulder], abs=1e-12)
    assert np.min(out[2 + n:]) >= -constrained_newton.FEASIBILITY_TOLERANCE
    sqp = nlp.solve(x0, problem.P, *problem.bounds, solvers=SOLVERS[:1])
    assert sqp.success and sqp.x[front_shoulder] > problem.bounds[0][front_shoulder] + 0.01
    assert out[1] > sqp.objective + 5e-4
    assert out[0] == 0.0
