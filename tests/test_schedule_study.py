"""The schedule study (studies.schedule_study): its reading of the rows and, end to end, its files."""

from __future__ import annotations

import csv

import pytest

from admissible_energy.studies import schedule_study as study

LABEL, SPEED = study.TERRAINS[0][0], study.SPEEDS_M_S[0]


def _row(schedule: str, height: float, work: float, travel: float, **extra) -> dict[str, object]:
    return {"terrain": LABEL, "speed_m_s": SPEED, "schedule": schedule, "status": "ok", "height_gain_m": height,
            "U_g_J": 60.0 * height, "W_servo_run_J": work, "W_c_J": -0.1, "crossed": False,
            "setpoint_travel_deg": travel, "late": 0, "replans": 10, "wall_mean_ms": 1.0, "wall_max_ms": 2.0, **extra}


def test_the_reading_says_no_difference_only_when_there_is_none() -> None:
    table = [_row("fixed", 0.1, -0.5, 0.0), _row("lookup", 0.1, -0.5, 1e-9), _row("online", 0.13, 2.0, 40.0,
                                                                                 late=3)]
    lines = study.reading(table)
    assert "lookup: no difference from fixed" in lines[0]
    assert "online: +0.0300 m against fixed" in lines[1]
    # 1.8 J more potential energy for 2.5 J more servo work.
    assert "U_g +1.800 J for +2.500 J" in lines[1] and "less than the servos' extra work" in lines[1]
    assert lines[-1].startswith("- Online re-optimisation at 100 Hz on one core: 3 of 10 re-plans late")


@pytest.mark.slow
def test_the_study_writes_its_table_figure_and_reading(tmp_path) -> None:
    assert study.run_study(tmp_path) == 0
    rows = list(csv.DictReader((tmp_path / "summary.csv").open()))
    assert len(rows) == len(study.TERRAINS) * len(study.SPEEDS_M_S) * len(study.SCHEDULES)
    assert all(float(r["closure_fraction"]) <= 0.01 for r in rows)  # the books close with moving schedules
    assert all(float(r["setpoint_travel_deg"]) < 1e-6 for r in rows if r["schedule"] == "fixed")
    assert (tmp_path / "time_series.png").stat().st_size > 10_000
    assert "## What the numbers say" in (tmp_path / "summary.md").read_text()
