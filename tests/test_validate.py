"""Smoke test of the ``validate`` study on its tiny grid, its resumption, and failed climbs as rows.

The full study is a benchmark-like run (``admissible validate``, results in
``results/validation/``), not a unit test.
"""

from __future__ import annotations

import csv
import math
import tomllib
from pathlib import Path

import pytest

from badinput import wide_limits
from conftest import toml_dumps
from admissible_energy.dynamics.platform import default_platform_path
from admissible_energy.dynamics.simulation.parameters import default_parameters_path
from admissible_energy.studies.validation.analysis import fit
from admissible_energy.studies.validation.tasks import COLUMNS, ClimbTask, run_task


@pytest.fixture(scope="module")
def tiny(tmp_path_factory) -> tuple[Path, list[dict]]:
    from admissible_energy.studies.cli import main

    out = tmp_path_factory.mktemp("validate")
    assert main(["validate", "--grid", "tiny", "--backend", "serial", "--output", str(out), "--no-plots"]) == 0
    with open(out / "validation.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    return out, rows


def test_tiny_study_writes_table_report_and_figures(tiny) -> None:
    out, rows = tiny
    assert {"contact", "impact", "manoeuvre", "sensitivity"} <= {r["part"] for r in rows}
    assert all(r["status"] == "ok" for r in rows), [r["error"] for r in rows if r["status"] != "ok"]
    assert list(rows[0]) == [*COLUMNS, "row_sha256"]
    report = (out / "validation.md").read_text()
    for heading in ("What the simulation supports", "## Checks", "## Contact prediction", "## Impact check",
                    "## Full manoeuvre", "Published (thesis 5.4", "## Sensitivity", "provenance"):
        assert heading in report
    assert (out / "correlations.csv").stat().st_size > 0
    assert not (out / "impact_energy.png").exists()


def test_study_records_the_libraries_it_simulated_with(tiny, tmp_path, capsys) -> None:
    """MuJoCo's version and the toolkit's are in the record and the report; a study recorded
    with other versions is not resumed into (its climbs and new ones would mix)."""
    import importlib.metadata
    import json
    import shutil

    from admissible_energy.studies.cli import main

    out, _ = tiny
    record = json.loads((out / "validation.json").read_text())
    mujoco = importlib.metadata.version("mujoco")
    assert record["versions"]["mujoco (simulation)"] == mujoco
    assert record["runs"][-1]["versions"] == record["versions"]
    assert f"mujoco (simulation) {mujoco}" in (out / "validation.md").read_text()
    other = tmp_path / "other"
    shutil.copytree(out, other)
    record["versions"]["mujoco (simulation)"] = "0.0.1"
    (other / "validation.json").write_text(json.dumps(record))
    # Finished: it is reported again; with a climb missing, the study is not resumed into.
    assert main(["validate", "--grid", "tiny", "--backend", "serial", "--output", str(other), "--no-plots"]) == 0
    table = other / "validation.csv"
    table.write_text("".join(table.read_text().splitlines(keepends=True)[:-1]))
    assert main(["validate", "--grid", "tiny", "--backend", "serial", "--output", str(other), "--no-plots"]) == 2
    assert "mujoco (simulation) 0.0.1 (now " in capsys.readouterr().err


@pytest.mark.slow
def test_tiny_study_figures(tiny) -> None:
    from admissible_energy.studies.validation.analysis import frame
    from admissible_energy.studies.validation.report import write_figures

    out, rows = tiny
    written = write_figures(frame(rows), out)
    assert {p.name for p in written} == {"impact_energy.png", "manoeuvre_coast.png", "manoeuvre_thesis.png"}
    assert all(p.stat().st_size > 10_000 for p in written)


def test_tiny_study_agrees_with_the_impact_model(tiny) -> None:
    _, rows = tiny
    impact = [r for r in rows if r["part"] == "impact"]
    for r in impact:
        assert abs(float(r["E_after_J"]) / float(r["Ta_J"]) - 1.0) < 0.02
        assert float(r["U_g_J"]) <= float(r["Ta_J"]) + 0.005 * float(r["T_before_J"])
    driven = [r for r in rows if r["drive"] == "thesis"]
    assert driven and all(float(r["energy_closure_J"]) < 0.01 * float(r["T_before_J"]) for r in driven)


def test_a_rerun_resumes_without_simulating(tiny, run_cli) -> None:
    out, rows = tiny
    run = run_cli(["validate", "--grid", "tiny", "--backend", "serial", "--output", str(out), "--no-report"])
    assert run.code == 0, run.err
    assert f"{len(rows)} resumed, 0 simulated" in run.out
    other = run_cli(["validate", "--grid", "small", "--backend", "serial", "--output", str(out), "--no-report"])
    assert other.code == 2 and "another grid" in other.err


def _task(**changes) -> ClimbTask:
    base = dict(part="impact", variant="baseline", case="x", q_deg=(45.0, 45.0, -45.0, -45.0), angle_deg=30.0,
                drive="coast", joints="rigid", speed_m_s=1.13, slope_friction=None,
                platform_toml=default_platform_path().read_text(), params_toml=default_parameters_path().read_text())
    base.update(changes)
    return ClimbTask(**base)


def test_a_failed_climb_is_a_row_with_its_reason() -> None:
    diverging = _task(joints="servo", params_changes=(("servo.shoulder_stiffness_N_m_rad", 1e6),
                                                      ("servo.elbow_stiffness_N_m_rad", 1e6),
                                                      ("servo.gear_friction_fraction", 0.0),
                                                      ("servo.shoulder_rotor_inertia_kg_m2", 0.0),
                                                      ("servo.elbow_rotor_inertia_kg_m2", 0.0),
                                                      ("servo.shoulder_torque_N_m", 1e4),
                                                      ("servo.elbow_torque_N_m", 1e4)))
    row = run_task(diverging)
    assert row["status"] == "diverged" and "diverged" in row["error"]
    # Beyond the built-in platform's joint limits: on limits of a full turn.
    doc = wide_limits()(tomllib.loads(default_platform_path().read_text()))
    collided = run_task(_task(q_deg=(0.0, 0.0, -180.0, 0.0), platform_toml=toml_dumps(doc)))
    assert collided["status"] == "pose" and "terrain" in collided["error"]


def test_fit_recovers_a_line_and_its_rank() -> None:
    x = [1.0, 2.0, 3.0, 4.0]
    f = fit(x, [3.0 + 2.0 * v for v in x])
    assert math.isclose(f.slope, 2.0) and math.isclose(f.r2, 1.0) and math.isclose(f.spearman, 1.0)
    assert math.isclose(fit(x, [4.0, 3.0, 2.0, 1.0]).spearman, -1.0)


def test_an_unresolved_climb_is_a_row_with_its_reason() -> None:
    from admissible_energy.studies.infra.results_table import cell
    from admissible_energy.studies.validation.tasks import check_row

    row = run_task(_task(speed_m_s=3.0, params_changes=(("integrator.timestep_s", 0.002),)))
    assert row["status"] == "unresolved" and "the impact is not resolved" in row["error"]
    check_row({c: cell(row.get(c, "")) for c in COLUMNS})  # a row the study reads back


def test_the_committed_study_s_climbs_count_as_resolved() -> None:
    """Every climb of ``results/validation`` that has a result has a compression of at least
    MIN_COMPRESSION_STEPS steps of its own timestep, over which its energy changed."""
    from admissible_energy.dynamics.simulation.climb import MIN_COMPRESSION_STEPS, UNCHANGED_FRACTION
    from admissible_energy.dynamics.simulation.parameters import load_parameters
    from admissible_energy.studies.validation.grid import DRIVE_VARIANTS, VARIANTS

    table = Path(__file__).resolve().parents[1] / "results" / "validation" / "validation.csv"
    if not table.exists():
        pytest.skip("the committed study is not part of this installation")
    default = load_parameters()["integrator.timestep_s"]
    timestep = {(part, v.name): dict(v.params_changes).get("integrator.timestep_s", default)
                for part, variants in (("sensitivity", VARIANTS), ("drive_sensitivity", DRIVE_VARIANTS))
                for v in variants}
    with open(table, newline="") as handle:
        rows = [r for r in csv.DictReader(handle) if r["status"] in ("ok", "unfinished")]
    assert len(rows) > 4000
    for r in rows:
        steps = round(float(r["compression_s"]) / timestep.get((r["part"], r["variant"]), default))
        before, after = float(r["T_before_J"]), float(r["T_after_J"])
        assert steps >= MIN_COMPRESSION_STEPS and abs(before - after) > UNCHANGED_FRACTION * before, r["case"]


def test_a_bad_row_is_named_and_repair_simulates_it_again(tiny, tmp_path, run_cli) -> None:
    """The message about a bad row names --repair, and validate has it."""
    import shutil

    out, rows = tiny
    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
    table = copy / "validation.csv"
    lines = table.read_text().splitlines(keepends=True)
    lines[2] = lines[2].replace(",ok,", ",bogus,", 1)
    table.write_text("".join(lines))
    argv = ["validate", "--grid", "tiny", "--backend", "serial", "--output", str(copy), "--no-report"]
    refused = run_cli(argv)
    assert refused.code == 2 and refused.err.count("\n") == 1 and "Traceback" not in refused.err
    assert "line 3 has status 'bogus'" in refused.err and "run again with --repair" in refused.err
    repaired = run_cli([*argv, "--repair"])
    assert repaired.code == 0, repaired.err
    assert f"{len(rows) - 1} resumed, 1 simulated" in repaired.out and "1 bad rows dropped and simulated again" in \
        repaired.out
    assert sorted(p.name for p in copy.iterdir()) == sorted(p.name for p in out.iterdir())


def test_a_study_without_a_single_result_is_a_failed_run(tmp_path: Path, run_cli) -> None:
    """At a timestep that resolves no impact every climb fails: the run says so, exit 1."""
    text = default_parameters_path().read_text(encoding="utf-8")
    coarse = tmp_path / "coarse.toml"
    coarse.write_text(text.replace("timestep_s = { value = 0.0005,", "timestep_s = { value = 0.01,"), encoding="utf-8")
    assert coarse.read_text(encoding="utf-8") != text
    run = run_cli(["validate", "--grid", "tiny", "--parts", "impact", "--sim-params", str(coarse), "--backend",
                   "serial", "--no-report", "--output", str(tmp_path / "v")])
    assert run.code == 1, run.err
    assert run.err.startswith("admissible: error: no climb of the study has a result (") and run.err.count("\n") == 1
    assert (tmp_path / "v" / "validation.csv").is_file()
