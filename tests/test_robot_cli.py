"""The command line on any robot: evaluate, optimise and sweep with --robot and terrain options."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pandas as pd


def test_planar_path_is_unchanged(run_cli) -> None:
    """Without 3-D options the planar model answers, with its own output."""
    run = run_cli(["evaluate", "--q", "45,45,-45,-45", "--angle", "25", "--json"])
    assert run.code == 0
    assert "model" not in json.loads(run.out) and "q_deg" in json.loads(run.out)


def test_symmetric_named_angles_stay_planar_and_asymmetric_go_3d(run_cli) -> None:
    planar = json.loads(run_cli(["evaluate", "--q", "RE=45,RS=45,FS=-45,FE=-45", "--angle", "25", "--json"]).out)
    assert "q_deg" in planar
    run = run_cli(["evaluate", "--q", "rear_left_elbow=60", "--angle", "25", "--json"])
    payload = json.loads(run.out)
    assert run.code == 0 and payload["model"] == "3-D"
    assert math.isclose(payload["joints_deg"]["rear_left_elbow"], 60.0)
    assert math.isclose(payload["joints_deg"]["rear_right_elbow"], 45.0)


def test_yawed_slope_and_unlocked_differential(run_cli) -> None:
    base = ["evaluate", "--q", "45,45,-45,-45", "--angle", "35", "--yaw", "30", "--json"]
    locked, free = (json.loads(run_cli(base + extra).out) for extra in ([], ["--passive", "differential_left"]))
    assert locked["first_contact"] == ["front_left"] and locked["roles"]["differential_left"] == "locked"
    assert free["roles"]["differential_left"] == "passive" and free["Ta"] > locked["Ta"]


def test_rover_evaluate_and_optimise(run_cli) -> None:
    run = run_cli(["evaluate", "--robot", "rocker_bogie", "--q", "knee=10", "--angle", "30", "--side", "left"])
    assert run.code == 0 and "front_left/slope" in run.out and "front_right/slope" not in run.out
    run = run_cli(["optimise", "--robot", "rocker_bogie", "--objective", "max", "--angle", "30", "--yaw", "20",
                   "--json"])
    payload = json.loads(run.out)
    assert run.code == 0 and payload["max_violation"] <= 1e-6
    assert set(payload["variables_deg"]) == {"front_left_knee", "front_right_knee"}
    # The 3-D default: the search, its best screened points polished (optim.robot_problem.POLISHES_3D).
    assert payload["starts"] == 8
    run = run_cli(["optimise", "--robot", "rocker_bogie", "--objective", "max", "--angle", "30", "--yaw", "20",
                   "--starts", "3", "--json"])
    multistart = json.loads(run.out)
    assert run.code == 0 and multistart["starts"] == 3  # --starts: the multistart
    assert multistart["value_J"] <= payload["value_J"] + 1e-6


def test_robot_sweep_resumes(run_cli, tmp_path: Path) -> None:
    argv = ["sweep", "--robot", "thesis_platform", "--angles", "35", "--yaws", "30", "--backend", "serial",
            "--output", str(tmp_path)]
    first = run_cli(argv)
    assert first.code == 0 and "1 run" in first.out
    table = pd.read_csv(tmp_path / "robot_sweep.csv")
    assert list(table["status"]) == ["optimal"] and math.isclose(table["yaw_deg"][0], 30.0)
    assert json.loads((tmp_path / "robot_sweep.json").read_text())["grid"]["starts"] == 16
    again = run_cli(argv)
    assert again.code == 0 and "1 resumed, 0 run" in again.out
    other = run_cli(argv[:-2] + ["--passive", "differential_left", "--output", str(tmp_path)])
    assert other.code == 2 and "holds a sweep with --passive/--locked" in other.err and other.err.count("\n") == 1


def test_robot_sweep_validates_resumed_rows_and_its_record(run_cli, tmp_path: Path) -> None:
    """The 3-D sweep resumes like the planar one: an edited row is named by its line, a
    table without its record is refused."""
    argv = ["sweep", "--robot", "thesis_platform", "--angles", "35", "--backend", "serial", "--starts", "2",
            "--output", str(tmp_path)]
    assert run_cli(argv).code == 0
    table = tmp_path / "robot_sweep.csv"
    lines = table.read_text().splitlines()
    cells = lines[1].split(",")
    cells[7] = "abc"  # value_J
    table.write_text("\n".join([lines[0], ",".join(cells)]) + "\n")
    run = run_cli(argv)
    assert run.code == 2 and "line 2 has value_J 'abc', not a number" in run.err
    (tmp_path / "robot_sweep.json").unlink()
    assert "has no robot_sweep.json beside it" in run_cli(argv).err
