"""Design of any robot card: ``design --robot`` against an independent grid of verified optima.

The design's robust value is checked against the configuration optimum computed apart at
every point of a finer grid of the parameter (optimiser vs grid), its per-terrain values
against a fresh optimisation at the design, and the card's own design must never be
better than the one reported.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from admissible_energy.dynamics.errors import InputError
from admissible_energy.dynamics.robot.parameter_values import parameter_vector
from admissible_energy.dynamics.robot.terrain import Terrain
from admissible_energy.optim.robot_design import optimise_robot_design
from admissible_energy.optim.robot_problem import optimise3d
from admissible_energy.studies.cli.robot_commands import load_robot

TERRAINS = (Terrain(math.radians(25.0), 0.0, "both"), Terrain(math.radians(35.0), math.radians(15.0), "both"))
STARTS = 2


def card(name: str):
    return load_robot(argparse.Namespace(robot=name, passive=None, locked=None))


@pytest.fixture(scope="module")
def rover_design():
    rover = card("rocker_bogie")
    return rover, optimise_robot_design(rover, TERRAINS, {"strut_length_m": (0.13, 0.21)}, n_starts=STARTS, grid=3,
                                        tolerance=0.05)


def _robust_value(rover, strut: float) -> float:
    p = parameter_vector(rover, {"strut_length_m": strut})
    return min(optimise3d(rover, t, "max", "Ta", n_starts=STARTS, p=p).value_J for t in TERRAINS)


def test_the_design_is_at_least_every_point_of_an_independent_grid(rover_design) -> None:
    rover, result = rover_design
    grid = {s: _robust_value(rover, s) for s in np.linspace(0.13, 0.21, 5)}
    # The compass refines below the grid: it may beat the grid, never fall short of it.
    assert result.robust_value_J >= max(grid.values()) - 1e-6, (result.values, grid)
    assert 0.13 <= result.values[0] <= 0.21


def test_each_terrain_value_is_the_optimum_at_the_design(rover_design) -> None:
    rover, result = rover_design
    p = parameter_vector(rover, dict(zip(result.names, result.values)))
    for terrain, found in zip(TERRAINS, result.results):
        again = optimise3d(rover, terrain, "max", "Ta", n_starts=STARTS, p=p)
        assert again.value_J == pytest.approx(found.value_J, abs=1e-9)
    assert result.robust_value_J == pytest.approx(min(r.value_J for r in result.results), abs=1e-12)


def test_the_cards_own_design_is_never_better(rover_design) -> None:
    rover, result = rover_design
    assert result.baseline_values == (0.17,)
    assert result.baseline_value_J == pytest.approx(_robust_value(rover, 0.17), abs=1e-9)
    assert result.improvement_J >= 0.0


def test_minimising_reverses_the_sense() -> None:
    rover = card("rocker_bogie")
    terrain = (TERRAINS[0],)
    low = optimise_robot_design(rover, terrain, {"strut_length_m": (0.13, 0.21)}, "min", n_starts=STARTS, grid=2,
                                tolerance=0.5)
    high = optimise_robot_design(rover, terrain, {"strut_length_m": (0.13, 0.21)}, "max", n_starts=STARTS, grid=2,
                                 tolerance=0.5)
    assert low.robust_value_J < high.robust_value_J


@pytest.mark.parametrize("bounds, grid, message", [
    ({}, 3, "needs at least one design parameter"),
    ({"strut_length_m": (0.2, 0.1)}, 3, "MIN must be below MAX"),
    ({"strut_length_m": (0.001, 0.2)}, 3, "allowed 0.017 to 1.7"),
    ({"strut_length_m": (0.1, 0.2)}, 1, "it must be at least 2"),
    ({"nope": (0.1, 0.2)}, 3, "not a design parameter of card"),
])
def test_a_bad_design_request_is_refused(bounds: dict, grid: int, message: str) -> None:
    with pytest.raises(InputError, match=message):
        optimise_robot_design(card("rocker_bogie"), TERRAINS, bounds, grid=grid)


def test_the_command_writes_the_design_and_its_table(run_cli, tmp_path: Path) -> None:
    out = tmp_path / "design"
    run = run_cli(["design", "--robot", "thesis_platform", "--angles", "30", "--param",
                   "front_lower_length_m=0.08:0.12", "--grid", "2", "--starts", "2", "--output", str(out), "--json"])
    assert run.code == 0, run.err
    payload = json.loads(run.out)
    table = pd.read_csv(out / "robot_design.csv")
    assert table["front_lower_length_m"].iloc[0] == payload["design"]["front_lower_length_m"]
    assert table["value_J"].iloc[0] == pytest.approx(payload["robust_value_J"], abs=1e-12)
    assert payload["improvement_J"] >= 0.0 and payload["baseline"] == {"front_lower_length_m": 0.1}
    entries = json.loads((out / "manifest.json").read_text())
    assert {"robot_design.csv", "robot_design.md"} <= set(entries["files"] if "files" in entries else entries)


@pytest.mark.slow
def test_upkie_designs_its_wheel_radius(run_cli, tmp_path: Path) -> None:
    run = run_cli(["design", "--robot", "upkie", "--angles", "20", "--param", "wheel_radius_m=0.045:0.06",
                   "--grid", "2", "--starts", "1", "--json"])
    assert run.code == 0, run.err
    assert json.loads(run.out)["improvement_J"] >= 0.0


@pytest.mark.parametrize("argv, message", [
    (["--robot", "rocker_bogie"], "design --robot needs at least one --param NAME=MIN:MAX"),
    (["--robot", "rocker_bogie", "--param", "strut_length_m=0.2"], "expected MIN:MAX, two numbers"),
    (["--robot", "rocker_bogie", "--param", "strut_length_m=0.1:0.2", "--platform", "x.toml"],
     "--platform, --ensemble, --upper-bounds and --lower-bounds belong to the planar link-length design"),
    (["--param", "strut_length_m=0.1:0.2"], "not a design parameter of card"),
])
def test_bad_design_options_are_one_line(run_cli, tmp_path: Path, argv: list[str], message: str) -> None:
    out = tmp_path / "never"
    run = run_cli(["design", "--angles", "30", *argv, "--output", str(out)])
    assert run.code == 2 and run.err.count("\n") == 1 and message in run.err, run.err
    assert not out.exists()


def test_bounds_that_hold_a_wheel_no_wheel_can_be_are_refused() -> None:
    with pytest.raises(InputError, match=r"design bounds \(.*wheel_radius_m = 0.05\).*at most m r\^2"):
        optimise_robot_design(card("rocker_bogie"), TERRAINS, {"wheel_radius_m": (0.05, 0.12)})


def test_the_card_design_is_the_one_design_result(rover_design) -> None:
    # The card design reports the planar design's type: its terrains set, each optimum the one
    # OptimisationResult with its 3-D fields and the joint angles in card order.
    from admissible_energy.optim.design import DesignResult
    from admissible_energy.optim.loop import OptimisationResult
    from admissible_energy.optim.robot_problem import OptimisationResult3D

    rover, result = rover_design
    assert type(result) is DesignResult
    assert OptimisationResult3D is OptimisationResult
    assert result.terrains == TERRAINS and result.method == "grid+compass"
    np.testing.assert_array_equal(result.angles_rad, [t.angle_rad for t in TERRAINS])
    np.testing.assert_array_equal(result.values_J, [r.value_J for r in result.results])
    for terrain, r in zip(TERRAINS, result.results):
        assert type(r) is OptimisationResult and r.terrain == terrain and r.angle_rad == terrain.angle_rad
        assert r.lengths_m is None and list(r.joints) == list(rover.given)
        np.testing.assert_array_equal(r.q_rad, list(r.joints.values()))
