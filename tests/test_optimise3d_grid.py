"""The 3-D optimiser against a grid of the same space, and its contact sets against the impact's.

Each shipped robot drives with its given joints near their defaults (the drivable space
here: the card's limits narrowed to a band about the default configuration). Wherever a
coarse grid of that space holds a configuration that evaluates and meets every
constraint on Pinocchio's kinematics, the optimiser must return a verified optimum; on the
coarse grid also one at least as good as the grid's best. Over the finer grid it is only
required to succeed: the optimiser is local, and where the indicator has optima at several
vertices of the joint limits its starts can all end at another one (the 16-start multistart
on the thesis card at 40 deg, joints within 10 deg of their defaults: 2.8708 J against the
grid's 2.8833 J, which the search reaches: results/search3d/search3d_sizing.md).

The optimiser's candidates must agree with their re-evaluation: an NLP solution whose
contact sets are not those the impact QP finds at its configuration (a second wheel
reaching the slope at the optimum, wheels touching together) is a wrong answer the
verification throws away, and with it the optimum.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from admissible_energy.dynamics.errors import SolveError
from admissible_energy.dynamics.robot.card import builtin_card_path, load_card
from admissible_energy.dynamics.robot.terrain import Terrain
import admissible_energy.optim.robot_problem as solve3d
from admissible_energy.optim.feasibility import VIOLATION_TOLERANCE
from admissible_energy.optim.robot_problem import optimise3d
# The grid reference (each point evaluated exactly, its constraints on Pinocchio's kinematics),
# shared with the 3-D search's sizing study.
from admissible_energy.studies.benchmark.search3d_sizing import drivable, grid_best

ROBOTS = sorted(p.parent.name for p in Path(builtin_card_path()).parent.parent.glob("*/card.toml"))
def check_against_grid(robot: str, half_deg: float, angle_deg: float, yaw_deg: float, objective: str,
                       points: int, as_good: bool = True) -> None:
    card = drivable(load_card(builtin_card_path(robot)), half_deg)
    terrain = Terrain(math.radians(angle_deg), math.radians(yaw_deg))
    best = grid_best(card, terrain, objective, points)
    try:
        result = optimise3d(card, terrain, objective)
    except SolveError as exc:
        assert best is None, f"the grid finds {best}, the optimiser fails: {exc}"
        return
    assert result.max_violation <= VIOLATION_TOLERANCE
    if best is not None and as_good:
        sense = 1.0 if objective == "max" else -1.0
        assert sense * result.value_J >= sense * best[0] - 1e-6, (result.value_J, best)


@pytest.mark.parametrize("robot", ROBOTS)
@pytest.mark.parametrize("angle_deg, yaw_deg, objective", [(20.0, 0.0, "max"), (35.0, 15.0, "min"),
                                                            (50.0, 30.0, "max")])
def test_the_optimiser_finds_what_a_grid_finds(robot: str, angle_deg: float, yaw_deg: float, objective: str) -> None:
    check_against_grid(robot, 5.0, angle_deg, yaw_deg, objective, 3)


@pytest.mark.slow
@pytest.mark.parametrize("robot", ROBOTS)
@pytest.mark.parametrize("half_deg", [5.0, 10.0])
@pytest.mark.parametrize("objective", ["max", "min"])
def test_the_optimiser_finds_what_a_finer_grid_finds(robot: str, half_deg: float, objective: str) -> None:
    for angle_deg in (20.0, 30.0, 40.0, 50.0):
        for yaw_deg in (0.0, 10.0, 20.0, 30.0):
            check_against_grid(robot, half_deg, angle_deg, yaw_deg, objective, 4, as_good=False)


@pytest.fixture
def reasons(monkeypatch: pytest.MonkeyPatch) -> list[str]:
    """Why each candidate the optimiser verified failed, as the optimisation runs."""
    out: list[str] = []
    verify = solve3d.verify_candidate

    def recording(problem, candidate):
        verified = verify(problem, candidate)
        if not isinstance(verified, tuple):
            out.append(verified.reason)
        return verified

    monkeypatch.setattr(solve3d, "verify_candidate", recording)
    return out


@pytest.mark.parametrize("robot, angle_deg, yaw_deg, objective, symmetric", [
    ("thesis_platform", 35.0, 0.0, "min", False),   # left and right apart on a symmetric slope
    ("thesis_platform", 30.0, 10.0, "min", None),   # the optimum where the other front wheel reaches the slope
    ("rocker_bogie", 30.0, 5.0, "min", None),
])
def test_every_candidate_has_the_contacts_of_its_impact(reasons: list[str], robot: str, angle_deg: float,
                                                        yaw_deg: float, objective: str, symmetric: bool | None) -> None:
    card = load_card(builtin_card_path(robot))
    result = optimise3d(card, Terrain(math.radians(angle_deg), math.radians(yaw_deg)), objective, symmetric=symmetric)
    assert result.value_J == pytest.approx(result.indicators.Ta, abs=1e-9)
    disagreeing = [r for r in reasons if r.startswith(("impact QP gives", "NLP pose differs"))]
    assert not disagreeing, disagreeing


@pytest.mark.parametrize("angle_deg, yaw_deg, symmetric", [(30.0, 10.0, None), (35.0, 0.0, False)])
def test_a_wheel_kept_off_the_slope_is_off_it_at_the_optimum(angle_deg: float, yaw_deg: float,
                                                              symmetric: bool | None) -> None:
    """Thesis minima that bind the other front wheel: at its separation, or touching together."""
    from admissible_energy.dynamics.robot.pose import SEPARATION_M

    result = optimise3d(load_card(), Terrain(math.radians(angle_deg), math.radians(yaw_deg)), "min",
                        symmetric=symmetric)
    pose = result.indicators.pose
    clear = [c for w, c in zip(load_card().wheels, pose.clearance_m) if w.name not in pose.touching]
    assert min(clear) >= 0.99 * SEPARATION_M
    assert "wheel_clear_front_right" in result.binding_constraints or pose.touching == ("front_left", "front_right")


@pytest.mark.parametrize("angle_deg, yaw_deg", [(30.0, 0.0), (30.0, 15.0), (45.0, 30.0)])
@pytest.mark.parametrize("objective", ["max", "min"])
def test_the_optimiser_rests_a_robot_without_suspension_on_its_tripods(tmp_path: Path, angle_deg: float,
                                                                      yaw_deg: float, objective: str) -> None:
    """A box whose front-left leg is the variable: on four wheels at 0, on one tripod or the other off it."""
    from box_robot import box_robot

    card = load_card(box_robot(tmp_path, (0.05, 0.03, 0.02)))
    terrain = Terrain(math.radians(angle_deg), math.radians(yaw_deg))
    best = grid_best(card, terrain, objective, 21)
    result = optimise3d(card, terrain, objective)
    sense = 1.0 if objective == "max" else -1.0
    assert best is not None
    assert sense * result.value_J >= sense * best[0] - 1e-6, (result.value_J, best)
    assert result.value_J == pytest.approx(result.indicators.Ta, abs=1e-9)


def test_a_degenerate_optimum_is_found_and_its_impulses_flagged(tmp_path: Path) -> None:
    """Three rear wheels on one axle: with the front-left leg at 0 the box rests on all five
    wheels, its rear ground contacts in a line (dependent rows), and that is the minimum."""
    from box_robot import box_robot
    from test_rest3d import SIX

    card = load_card(box_robot(tmp_path, (-0.05, 0.0, 0.0), SIX))
    terrain = Terrain(math.radians(20))
    best = grid_best(card, terrain, "min", 21)
    result = optimise3d(card, terrain, "min")
    assert best is not None and best[1]["front_left_leg"] == 0.0
    assert result.value_J == pytest.approx(best[0], abs=1e-6)
    assert not result.indicators.impulses_unique and result.indicators.rank_deficiency == 1
