"""Design parameters of any robot card: checked values, and 3-D sweeps over them.

A sweep row at a parameter value must be the optimum of the card with that value: the
row's joint angles, evaluated on a copy of the card whose files state the value, give the
row's T_a (an independent path: the card reader and the URDF, not the symbolic ``p``).
"""

from __future__ import annotations

import json
import math
import re
import shutil
from pathlib import Path

import pandas as pd
import pytest

from admissible_energy.dynamics.errors import InputError
from admissible_energy.dynamics.robot.parameter_values import check_parameter_value, parameter_vector
from admissible_energy.dynamics.descriptions import __file__ as robots_init
from admissible_energy.studies.cli.robot_commands import load_robot

ROBOTS = Path(robots_init).parent


def card(name: str):
    import argparse

    return load_robot(argparse.Namespace(robot=name, passive=None, locked=None))


@pytest.mark.parametrize("value, message", [
    (0.0, "allowed 0.01 to 1 (a decade either side of the card's 0.1"),
    (1.5, "allowed 0.01 to 1"),
    (-0.1, "allowed 0.01 to 1"),
    (math.nan, "it must be a finite number"),
])
def test_a_parameter_value_outside_its_decade_is_refused(value: float, message: str) -> None:
    with pytest.raises(InputError, match=re.escape(message)):
        check_parameter_value(card("rocker_bogie"), "wheel_radius_m", value)


def test_an_unknown_parameter_names_the_card_parameters() -> None:
    with pytest.raises(InputError, match="not a design parameter of card .* strut_length_m, bogie_half_length_m"):
        check_parameter_value(card("rocker_bogie"), "wheel_width_m", 0.1)


def test_the_vector_takes_the_given_values_in_card_order() -> None:
    rover = card("rocker_bogie")
    p = parameter_vector(rover, {"chassis_mass_kg": 7.0})
    assert list(p) == [0.17, 0.15, 7.0, 0.1] and list(rover.parameter_vector()) == [0.17, 0.15, 6.0, 0.1]


def _sweep(run_cli, out: Path, robot: str, angle: str, param: str, starts: str = "2") -> pd.DataFrame:
    run = run_cli(["sweep", "--robot", robot, "--angles", angle, "--param", param, "--backend", "serial",
                   "--starts", starts, "--output", str(out)])
    assert run.code == 0, run.err
    return pd.read_csv(out / "robot_sweep.csv")


def _card_copy(tmp_path: Path, robot: str, edits: dict[str, tuple[str, str]]) -> Path:
    """The shipped card folder copied, ``{file: (old, new)}`` replaced once in each file."""
    folder = tmp_path / robot
    shutil.copytree(ROBOTS / robot, folder)
    for name, (old, new) in edits.items():
        text = (folder / name).read_text(encoding="utf-8")
        assert text.count(old) == 1, (name, old)
        (folder / name).write_text(text.replace(old, new), encoding="utf-8")
    return folder / "card.toml"


def _evaluate(run_cli, robot: str, row: pd.Series, joints: list[str], angle: str) -> dict:
    q = ",".join(f"{j}={float(row[f'{j}_deg'])!r}" for j in joints)
    run = run_cli(["evaluate", "--robot", robot, "--q", q, "--angle", angle, "--json"])
    assert run.code == 0, run.err
    return json.loads(run.out)


def test_a_rover_sweep_row_is_the_optimum_of_the_card_with_that_value(run_cli, tmp_path: Path) -> None:
    table = _sweep(run_cli, tmp_path / "out", "rocker_bogie", "30", "chassis_mass_kg=5:7:2")
    assert list(table["status"]) == ["optimal", "optimal"] and list(table["chassis_mass_kg"]) == [5.0, 7.0]
    heavy = table[table["chassis_mass_kg"] == 7.0].iloc[0]
    copy = _card_copy(tmp_path, "rocker_bogie", {
        "card.toml": ("[parameters.chassis_mass_kg]\nvalue = 6.0", "[parameters.chassis_mass_kg]\nvalue = 7.0"),
        "robot.urdf": ('<mass value="6.0"/>', '<mass value="7.0"/>')})
    joints = list(card("rocker_bogie").given)
    evaluated = _evaluate(run_cli, str(copy), heavy, joints, "30")
    assert evaluated["Ta"] == pytest.approx(heavy["Ta"], rel=1e-9)
    # The mass moved the optimum: the shipped card at the same joints gives another T_a.
    shipped = _evaluate(run_cli, "rocker_bogie", heavy, joints, "30")
    assert abs(shipped["Ta"] - heavy["Ta"]) > 1e-3


@pytest.mark.parametrize("robot, param, angle", [
    ("thesis_platform", "front_lower_length_m=0.08:0.12:2", "30"),
    ("upkie", "wheel_radius_m=0.06", "20"),
])
def test_every_shipped_robot_sweeps_a_design_parameter(run_cli, tmp_path: Path, robot: str, param: str,
                                                       angle: str) -> None:
    name = param.split("=")[0]
    table = _sweep(run_cli, tmp_path / "out", robot, angle, param, starts="1" if robot == "upkie" else "2")
    assert set(table["status"]) == {"optimal"}, table["error"].tolist()
    grid = json.loads((tmp_path / "out" / "robot_sweep.json").read_text())["grid"]
    assert grid["params"] == {name: list(table[name])}
    # A resumed sweep with another parameter range is refused, naming --param.
    other = run_cli(["sweep", "--robot", robot, "--angles", angle, "--param", f"{name}={table[name].iloc[0] * 1.01}",
                     "--backend", "serial", "--output", str(tmp_path / "out"), "--starts", "1" if robot == "upkie" else "2"])
    assert other.code == 2 and "holds a sweep with --param" in other.err and other.err.count("\n") == 1


@pytest.mark.parametrize("argv, message", [
    (["--param", "wheel_radius_m"], "--param is 'wheel_radius_m'; expected NAME=START:STOP:COUNT or NAME=VALUE"),
    (["--param", "wheel_radius_m=0.1", "--param", "wheel_radius_m=0.2"], "--param names 'wheel_radius_m' twice"),
    (["--param", "wheel_radius_m=0.1:0.2:x"], "--param wheel_radius_m is '0.1:0.2:x'; COUNT must be a whole number"),
    (["--param", "wheel_radius_m=2"], "--param wheel_radius_m is 2; allowed 0.01 to 1"),
    (["--param", "nope=1"], "--param names 'nope', not a design parameter of card"),
])
def test_bad_design_parameters_are_one_line_and_create_nothing(run_cli, tmp_path: Path, argv: list[str],
                                                               message: str) -> None:
    out = tmp_path / "never"
    run = run_cli(["sweep", "--robot", "rocker_bogie", "--angles", "30", *argv, "--output", str(out)])
    assert run.code == 2 and run.err.count("\n") == 1 and message in run.err, run.err
    assert "Traceback" not in run.err and not out.exists()


def test_a_design_whose_wheel_cannot_spin_so_is_refused() -> None:
    """Rover wheels: I = m r^2 / 2 at r = 0.1 m; at r = 0.07 m the same inertia exceeds m r^2."""
    rover = card("rocker_bogie")
    parameter_vector(rover, {"wheel_radius_m": 0.071})
    with pytest.raises(InputError, match=r"spin inertia of wheel 'front_left' is .* at most m r\^2"):
        parameter_vector(rover, {"wheel_radius_m": 0.07})


def test_a_sweep_whose_wheels_cannot_spin_so_is_refused_before_it_starts(run_cli, tmp_path: Path) -> None:
    out = tmp_path / "never"
    run = run_cli(["sweep", "--robot", "rocker_bogie", "--angles", "20", "--param", "wheel_radius_m=0.02:0.1:3",
                   "--output", str(out)])
    assert run.code == 2 and run.err.count("\n") == 1 and "at most m r^2" in run.err, run.err
    assert not out.exists()


def test_a_parameter_named_like_a_result_column_is_refused(run_cli, tmp_path: Path) -> None:
    copy = _card_copy(tmp_path, "rocker_bogie", {"card.toml": ("[parameters.chassis_mass_kg]", "[parameters.Ta]")})
    run = run_cli(["sweep", "--robot", str(copy), "--angles", "20", "--param", "Ta=6:7:2", "--output",
                   str(tmp_path / "never")])
    assert run.code == 2 and "--param names 'Ta', which is also a column of robot_sweep.csv" in run.err, run.err


def test_the_order_of_the_param_options_does_not_matter_on_resume(run_cli, tmp_path: Path) -> None:
    argv = ["sweep", "--robot", "rocker_bogie", "--angles", "30", "--backend", "serial", "--starts", "1",
            "--output", str(tmp_path / "out")]
    first = run_cli([*argv, "--param", "chassis_mass_kg=6", "--param", "strut_length_m=0.17"])
    assert first.code == 0, first.err
    again = run_cli([*argv, "--param", "strut_length_m=0.17", "--param", "chassis_mass_kg=6"])
    assert again.code == 0 and "1 resumed, 0 run" in again.out, again.err
