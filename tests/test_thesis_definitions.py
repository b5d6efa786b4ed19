"""The thesis's definitions of the manoeuvre's energies (5.4), beside the balance from impact (eq. 4.14).

- U_g counts from the start of the run (the robot at rest) to the highest point.
- W_f as the thesis measured it is the wheel work summed over the whole run: with it
  U_g - W_f is negative (the drive put in more than the climb kept). The wheel work from
  the end of compression to the highest point (``W_f_J``) is eq. 4.14's, with which
  U_g - W_f = T_a + W_c may be positive. Both are kept, named apart, in results and in
  the validation study's report.
"""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest

from admissible_energy.dynamics.platform import Platform
from admissible_energy.dynamics.simulation.climb import simulate_climb
from admissible_energy.dynamics.simulation.energy import energy_book
from admissible_energy.dynamics.simulation.parameters import load_parameters
from admissible_energy.dynamics.simulation.robot import build_robot

NEUTRAL = np.radians([45.0, 45.0, -45.0, -45.0])


@pytest.fixture(scope="module")
def driven(platform: Platform):
    params = load_parameters()
    result = simulate_climb(platform, params, NEUTRAL, math.radians(25.0), drive="thesis")
    return result, build_robot(platform, params, result.scene())


def test_u_g_counts_from_the_start_at_rest(driven) -> None:
    result, _ = driven
    rec = result.recording
    assert np.abs(rec.qvel[0]).max() < 1e-3  # the run starts at rest ...
    assert result.t_impact_s > 0.5  # ... a metre before the slope
    top = int(np.argmax(rec.com[:, 2]))
    assert result.height_gain_m == pytest.approx(float(rec.com[top, 2] - rec.com[0, 2]), rel=1e-12)


def test_the_whole_run_wheel_work_is_the_drive_work_from_start_to_end(driven) -> None:
    result, robot = driven
    book = energy_book(robot, result.recording)
    assert result.W_f_run_J == pytest.approx(float(book.drive[-1] - book.drive[0]), rel=1e-12)
    k_top = int(np.argmax(result.recording.com[:, 2]))
    kce = int(np.searchsorted(result.recording.t, result.t_compression_end_s))
    assert result.W_f_J == pytest.approx(float(book.drive[k_top] - book.drive[kce]), rel=1e-9)
    # Accelerating to 1.13 m/s on the flat took work that the after-compression figure leaves out.
    assert result.W_f_run_J > result.W_f_J + 0.5 * result.T_before_J


def test_with_the_whole_run_wheel_work_u_g_minus_w_f_is_negative(driven) -> None:
    result, _ = driven
    assert result.U_g_J - result.W_f_run_J < 0.0
    # The after-compression figure is the balance from impact: positive here, below T_a (W_c <= 0).
    net = result.U_g_J - result.W_f_J
    assert 0.0 < net <= result.Ta_J


def test_summary_and_study_name_both(driven, tmp_path) -> None:
    from admissible_energy.studies.cli import main

    result, _ = driven
    summary = result.summary()
    assert {"W_f_J", "W_f_run_J"} <= set(summary)
    out = tmp_path / "v"
    assert main(["validate", "--grid", "tiny", "--parts", "manoeuvre", "--backend", "serial", "--output", str(out),
                 "--no-plots"]) == 0
    with open(out / "validation.csv", newline="") as handle:
        rows = [r for r in csv.DictReader(handle) if r["drive"] == "thesis"]
    assert rows and all(float(r["U_g_J"]) - float(r["W_f_run_J"]) < 0.0 for r in rows)
    report = (out / "validation.md").read_text()
    assert "| T_a | U_g - W_f (whole run) | R^2 = 0.920 |" in report
    assert "U_g - W_f (after compression)" in report
    assert "U_g - W_f, the wheel work summed over the whole run, is negative in every climb" in report
