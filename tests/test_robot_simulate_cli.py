"""``simulate --robot``, ``mjcf --robot`` and ``validate --robot``: a robot card in MuJoCo from the command line.

What each prints and writes, which model a command line runs (a symmetric case of the
thesis platform stays planar), failed climbs (exit 1, the folders made for them removed),
and the study's files.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import mujoco
import pytest

ROVER = ["simulate", "--robot", "rocker_bogie", "--q", "default", "--angle", "30"]


def _one_line(run, code: int, *parts: str) -> None:
    assert "Traceback" not in run.out + run.err
    assert run.code == code, run.err
    assert run.err.startswith("admissible: error: ") and run.err.count("\n") == 1, run.err
    for part in parts:
        assert part in run.err, run.err


def test_simulate_a_card_prints_the_climb_beside_the_3d_model(run_cli) -> None:
    run = run_cli([*ROVER, "--yaw", "20", "--json"])
    assert run.code == 0, run.err
    out = json.loads(run.out)
    assert out["model"] == "3-D" and out["yaw_deg"] == 20.0 and out["status"] == "ok"
    assert out["prediction"]["touching"] == ["front_left"]
    assert abs(out["E_after_J"] / out["Ta_J"] - 1.0) < 0.03
    assert out["roles"]["rocker_left"] == "passive"
    text = run_cli([*ROVER, "--joints", "servo", "--q", "knee=10"])
    assert text.code == 0, text.err
    assert text.out.startswith("robot       example six-wheeled rocker-bogie rover (3-D), servo joints")
    assert "front_left_knee=10 front_right_knee=10 rocker_left=0 " in text.out and "3-D model (spins free): T 5.1" in text.out


def test_a_symmetric_thesis_case_stays_planar_and_any_3d_option_runs_the_card(run_cli) -> None:
    planar = run_cli(["simulate", "--q", "RE=45,RS=45,FS=-45,FE=-45", "--angle", "30"])
    assert planar.code == 0 and planar.out.startswith("climb       q = [45, 45, -45, -45] deg"), planar.err
    card = run_cli(["simulate", "--q", "45,45,-45,-45", "--angle", "30", "--side", "left",
                    "--passive", "differential_left", "--json"])
    assert card.code == 0, card.err
    out = json.loads(card.out)
    assert out["side"] == "left" and out["roles"]["differential_left"] == "passive"
    assert out["slope_wheels"] == ["front_left"]


def test_simulate_a_card_writes_its_time_series(run_cli, tmp_path: Path) -> None:
    folder = tmp_path / "new" / "climb"
    run = run_cli([*ROVER, "--yaw", "10", "--output", str(folder)])
    assert run.code == 0, run.err
    assert sorted(p.name for p in folder.iterdir()) == ["climb.csv", "climb.json", "climb.png"]
    with (folder / "climb.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    assert {"t_s", "com_z_m", "E_J", "N_front_left_slope_N", "N_rear_right_ground_N"} <= set(rows[0])
    assert max(float(r["N_front_left_slope_N"]) for r in rows) > 0.0
    assert json.loads((folder / "climb.json").read_text())["yaw_deg"] == 10.0
    assert f"wrote {folder / 'climb.png'}" in run.out


def test_mjcf_of_a_card_loads_at_its_contact_pose(run_cli, tmp_path: Path) -> None:
    path = tmp_path / "deeper" / "rover.xml"
    run = run_cli(["mjcf", "--robot", "rocker_bogie", "--yaw", "15", "--joints", "servo", "--output", str(path)])
    assert run.code == 0, run.err
    model = mujoco.MjModel.from_xml_path(str(path))
    assert model.nu == 2 and model.nkey == 1 and model.neq == 1  # the knees' servos; the rockers' coupling
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    mujoco.mj_step(model, data, nstep=5)
    wheels = {model.geom(f"wheel_{w}").id for w in ("front_left", "middle_left", "rear_left", "front_right",
                                                    "middle_right", "rear_right")}
    ground = model.geom("ground").id
    touching = {c.geom1 if c.geom2 == ground else c.geom2 for c in data.contact[: data.ncon]}
    assert touching == wheels  # every wheel on the ground, nothing else
    rigid = run_cli(["mjcf", "--robot", "rocker_bogie", "--output", str(tmp_path / "r.xml")])  # rigid by default
    assert rigid.code == 0 and mujoco.MjModel.from_xml_path(str(tmp_path / "r.xml")).nu == 0


def test_an_unresolved_card_climb_is_a_failed_run_that_leaves_nothing(run_cli, tmp_path: Path) -> None:
    run = run_cli([*ROVER, "--speed", "3", "--timestep", "0.002", "--output", str(tmp_path / "new" / "climb")])
    _one_line(run, 1, "the impact is not resolved", "--timestep 0.0005")
    assert run.out == "" and list(tmp_path.iterdir()) == []


def test_an_unfinished_card_climb_keeps_what_it_measured(run_cli, tmp_path: Path) -> None:
    from admissible_energy.dynamics.robot.card import card_path
    from admissible_energy.dynamics.simulation.parameters import load_card_parameters, to_toml

    short = tmp_path / "short.toml"
    short.write_text(to_toml(load_card_parameters(card_path("rocker_bogie")).replace(protocol__max_time_s=0.05)))
    run = run_cli([*ROVER, "--sim-params", str(short), "--json"])
    _one_line(run, 1, "the climb had not passed its highest point after 0.05 s of simulated time")
    assert json.loads(run.out)["status"] == "unfinished"


@pytest.mark.parametrize("robots", ["rocker_bogie", "all"])
def test_validate_a_card_writes_the_study(run_cli, tmp_path: Path, robots: str) -> None:
    run = run_cli(["validate", "--robot", robots, "--grid", "tiny", "--output", str(tmp_path), "--no-plots"])
    assert run.code == 0, run.err
    names = sorted(p.name for p in tmp_path.iterdir())
    expected = ["simulation.csv", "simulation.md"] + (["simulation_differential.csv"] if robots == "all" else [])
    assert names == sorted([*expected, "manifest.json", ".manifest.json.lock"])
    from admissible_energy.studies.infra import manifest

    assert sorted(manifest.read(tmp_path)) == sorted(expected) and manifest.stale(tmp_path) == []
    with (tmp_path / "simulation.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    assert {r["outcome"] for r in rows} == {"ok"}
    frictionless = [float(r["error"]) for r in rows if float(r["friction"]) == 0.0]
    assert frictionless and max(abs(e) for e in frictionless) < 0.02
    report = (tmp_path / "simulation.md").read_text()
    assert "## What the simulation computed" in report and "| rocker_bogie | frictionless |" in report
    assert ("differential unlocked" in report) == (robots == "all")
