"""Every study on every shipped robot: ``sweep --param`` and ``design --param`` on the thesis
platform, the rocker-bogie rover and Upkie, and the 3-D rows of the benchmark on a card
other than the thesis platform.

A sweep's two rows are verified optima at two values of a design parameter, and differ
(the parameter reached the model); a design's value at its design is what a sweep at that
value finds, an independent command on the same terrain (its optimum over the joint
angles), and never below the card's own design.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import pandas as pd
import pytest

#: (robot, design parameter, two sweep values, design bounds, slope angle deg).
CASES = [
    pytest.param("thesis_platform", "rear_upper_length_m", (0.09, 0.1), (0.09, 0.11), "20", id="thesis_platform"),
    pytest.param("rocker_bogie", "strut_length_m", (0.16, 0.17), (0.16, 0.18), "20", id="rocker_bogie"),
    # Upkie's balanced NLP takes tens of seconds per optimum from a cold start.
    pytest.param("upkie", "wheel_radius_m", (0.045, 0.05), (0.045, 0.055), "20", id="upkie", marks=pytest.mark.slow),
]
STARTS = "2"


def _sweep(run_cli, out: Path, robot: str, name: str, values: str, angle: str) -> pd.DataFrame:
    run = run_cli(["sweep", "--robot", robot, "--angles", angle, "--param", f"{name}={values}", "--backend", "serial",
                   "--starts", STARTS, "--no-plots", "--output", str(out)])
    assert run.code == 0, run.err
    return pd.read_csv(out / "robot_sweep.csv")


@pytest.mark.parametrize("robot, name, values, bounds, angle", CASES)
def test_a_two_point_sweep_of_a_design_parameter(run_cli, tmp_path: Path, robot: str, name: str,
                                                  values: tuple[float, float], bounds: tuple[float, float],
                                                  angle: str) -> None:
    table = _sweep(run_cli, tmp_path / "sweep", robot, name, f"{values[0]}:{values[1]}:2", angle)
    assert len(table) == 2 and sorted(table[name]) == pytest.approx(values, abs=1e-12)
    assert (table["status"] == "optimal").all(), table[["status", "error"]]
    assert (table["value_J"] == table["Ta"]).all() and table["value_J"].map(math.isfinite).all()
    # The parameter reached the model: its two optima differ.
    assert abs(table["value_J"].iloc[0] - table["value_J"].iloc[1]) > 1e-6, table["value_J"]


@pytest.mark.parametrize("robot, name, values, bounds, angle", CASES)
def test_a_tiny_design_is_what_a_sweep_at_the_design_finds(run_cli, tmp_path: Path, robot: str, name: str,
                                                           values: tuple[float, float], bounds: tuple[float, float],
                                                           angle: str) -> None:
    run = run_cli(["design", "--robot", robot, "--angles", angle, "--param", f"{name}={bounds[0]}:{bounds[1]}",
                   "--grid", "2", "--starts", STARTS, "--json", "--output", str(tmp_path / "design")])
    assert run.code == 0, run.err
    design = json.loads(run.out)
    value = design["design"][name]
    assert bounds[0] - 1e-12 <= value <= bounds[1] + 1e-12
    assert design["robust_value_J"] >= design["baseline_value_J"] - 1e-12 and design["improvement_J"] >= 0.0
    assert design["robust_value_J"] == pytest.approx(min(t["design"]["value_J"] for t in design["terrains"]), abs=1e-12)
    again = _sweep(run_cli, tmp_path / "sweep", robot, name, repr(value), angle)
    assert again["value_J"].iloc[0] == pytest.approx(design["robust_value_J"], abs=1e-6)


def test_the_benchmarks_3d_rows_run_on_another_card() -> None:
    """``benchmark --robot rocker_bogie``: the 3-D section builds and solves the rover's NLP,
    its optimum the one ``optimise3d`` finds, with no planar reference (the rover has none)."""
    from admissible_energy.dynamics.platform import load_platform
    from admissible_energy.dynamics.robot.card import load_card
    from admissible_energy.dynamics.robot.terrain import Terrain
    from admissible_energy.optim.robot_problem import optimise3d
    from admissible_energy.studies.benchmark.robot3d import PROBLEMS, robot3d_section
    from admissible_energy.studies.benchmark.sizes import QUICK

    section = robot3d_section(load_platform(), QUICK, "rocker_bogie")
    builds = [r for r in section.rows if r.section == "robot3d_build"]
    solves = [r for r in section.rows if r.section == "robot3d_optimum"]
    assert len(builds) == 2 and all(r.subject_total_s > 0 for r in builds)
    assert "(2 joints)" in builds[0].case and "(1 group)" in builds[1].case, [r.case for r in builds]
    assert len(solves) == 1 and solves[0].reference == "" and math.isnan(solves[0].reference_total_s)
    angle, yaw, side = PROBLEMS[0]
    rover = load_card("rocker_bogie")
    expected = optimise3d(rover, Terrain(math.radians(angle), math.radians(yaw), side), "max").value_J
    assert solves[0].subject_value_J == pytest.approx(expected, abs=1e-9)
    assert "rocker-bogie" in section.markdown.splitlines()[0] and "no planar model" in section.markdown
    assert all("rocker-bogie" in t.name or "rocker-bogie" in t.measured for t in section.summary["targets"])
