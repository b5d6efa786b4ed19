"""The schedule study (studies.schedule_study, studies.schedule_report): its options, its
reading of the rows and, end to end, its files."""

from __future__ import annotations

import csv

import pytest

from admissible_energy.studies import schedule_report as report
from admissible_energy.studies import schedule_study as study

LABEL, SPEED = study.TERRAINS[0][0], study.DRIVES[0][1][0]


def _row(schedule: str, height: float, work: float, travel: float, objective: str = "ta", drive: str = "coast",
         **extra) -> dict[str, object]:
    return {"terrain": LABEL, "drive": drive, "speed_m_s": SPEED if drive == "coast" else None,
            "objective": objective, "schedule": schedule, "status": "ok", "height_gain_m": height,
            "U_g_J": 60.0 * height, "W_servo_run_J": work, "W_c_J": -0.1, "crossed": False,
            "setpoint_travel_deg": travel, "late": 0, "replans": 10, "wall_mean_ms": 1.0, "wall_max_ms": 2.0,
            "closure_fraction": 0.001, **extra}


def test_the_reading_says_no_difference_only_when_there_is_none() -> None:
    table = [_row("fixed", 0.1, -0.5, 0.0), _row("lookup", 0.1, -0.5, 1e-9), _row("online", 0.13, 2.0, 40.0,
                                                                                 late=3)]
    lines = report.reading(table)
    assert "lookup: no difference from fixed" in lines[0]
    assert "online: +0.0300 m against fixed" in lines[1]
    # 1.8 J more potential energy for 2.5 J more servo work.
    assert "U_g +1.800 J for +2.500 J" in lines[1] and "less than the servos' extra work" in lines[1]


def test_the_summary_counts_gains_and_losses_per_schedule_and_objective() -> None:
    table = [_row("fixed", 0.1, -0.5, 0.0), _row("online", 0.13, 2.0, 40.0, late=3, crossed=True),
             _row("impact-ahead", 0.095, 1.0, 20.0, closure_fraction=-0.004),
             _row("fixed", 0.2, 0.0, 0.0, objective="climb", drive="thesis"),
             _row("online", 0.2, 0.0, 0.0, objective="climb", drive="thesis")]
    lines = report.summary(table)
    online = next(x for x in lines if x.startswith("- online (ta)"))
    assert "higher than fixed in 1 of 1 runs, lower in 0" in online and "crossed where fixed did not in 1" in online
    assert "Largest gain +30.0 mm" in online
    ahead = next(x for x in lines if x.startswith("- impact-ahead (ta)"))
    assert "lower in 1" in ahead and "Largest loss -5.0 mm" in ahead
    assert "within 1 mm in 1" in next(x for x in lines if x.startswith("- online (climb)"))
    assert any("online at 100 Hz on one core: 3 of 20 re-plans late" in x for x in lines)
    # the largest residual, in size, and where
    assert any("largest residual 0.400 %" in x and "impact-ahead" in x for x in lines)


def test_the_summary_reports_the_impact_ahead_predictions_checked() -> None:
    table = [_row("fixed", 0.1, -0.5, 0.0),
             _row("impact-ahead", 0.1, -0.5, 0.0, impacts_checked=1, prediction_error_max=0.012),
             _row("impact-ahead", 0.1, -0.5, 0.0, impacts_checked=2, prediction_error_max=-0.031),
             _row("impact-ahead", 0.1, -0.5, 0.0, impacts_checked=0, prediction_error_max="")]
    line = next(x for x in report.summary(table) if x.startswith("- impact-ahead's last predicted energy after"))
    assert "2 runs, -3.1 % to +1.2 %, within 2 % in 1" in line


def test_the_climb_objective_applies_to_driven_runs_only_and_not_to_impact_ahead() -> None:
    assert study.applies("ta", "coast", "impact-ahead")
    assert study.applies("climb", "thesis", "online")
    assert not study.applies("climb", "coast", "online")
    assert not study.applies("climb", "thesis", "impact-ahead")
    assert study.check_options("all", "all", None) == (("ta", "climb"), ("coast", "thesis"))


@pytest.mark.parametrize("argv, words", [
    (["--robot", "rover"], "no built-in robot 'rover'"),
    (["--robot", "rocker_bogie", "--drive", "thesis"], "--drive is 'thesis' with --robot 'rocker_bogie'; allowed: "
                                                       "coast, all"),
    (["--schedule", "online"], "--schedule is 'online'; the planar study runs every schedule"),
    (["--objective", "climb", "--drive", "coast"], "--objective climb does not apply to --drive coast"),
    (["--objective", "height"], "--objective is 'height'; allowed: ta, climb, all"),
    (["--drive", "walk"], "--drive is 'walk'; allowed: coast, thesis, all")])
def test_options_it_does_not_take_are_refused_in_one_line(run_cli, tmp_path, argv, words) -> None:
    run = run_cli(["schedule-study", "--output", str(tmp_path / "out"), *argv])
    assert run.code == 2
    assert words in run.err and len(run.err.strip().splitlines()) == 1
    assert not (tmp_path / "out").exists()


@pytest.mark.slow
def test_the_study_writes_its_table_figures_and_reading(tmp_path) -> None:
    assert study.run_study(tmp_path, ("ta",), ("coast",)) == 0
    rows = list(csv.DictReader((tmp_path / "summary.csv").open()))
    assert len(rows) == len(study.TERRAINS) * len(study.DRIVES[0][1]) * len(study.SCHEDULES)
    assert all(abs(float(r["closure_fraction"])) <= 0.01 for r in rows)  # the books close with moving schedules
    assert all(float(r["setpoint_travel_deg"]) < 1e-6 for r in rows if r["schedule"] == "fixed")
    for short in (t[4] for t in study.TERRAINS):
        assert (tmp_path / f"time_series_{short}_coast.png").stat().st_size > 10_000
    text = (tmp_path / "summary.md").read_text()
    assert "## What the numbers say" in text and "- impact-ahead (ta): higher than fixed in" in text
    assert "## Does the impact-ahead policy predict the impact it prepares?" in text
    later = list(csv.DictReader((tmp_path / "later_impacts.csv").open()))
    first = list(csv.DictReader((tmp_path / "first_impacts.csv").open()))
    assert len(later) >= 20 and {r["joints"] for r in first} == {"rigid", "servo"}
