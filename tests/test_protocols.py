"""Driven protocols measuring ability (until stall; the steepest slope) beside the thesis's fixed-time one.

- Driven until stall, the robot on a moderate slope reaches the top of the slope
  (``protocol.slope_length_m`` up it): the run ends there, the drive still on; a shorter
  slope ends it sooner and lower.
- On a slope steeper than the tyres' friction holds (tan(theta) > mu with every wheel on
  it), it slips back: its highest point is below the top.
- A centre of mass that reaches no new height for ``REST_WINDOW_S`` is a stall.
- The steepest slope climbed brackets a transition, every angle tried below it climbed and
  none above; it lies near the friction limit atan(mu) and rises with the friction.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from admissible_energy.dynamics.errors import InputError
from admissible_energy.dynamics.platform import Platform
from admissible_energy.dynamics.simulation import stop
from admissible_energy.dynamics.simulation.ability import steepest_slope
from admissible_energy.dynamics.simulation.climb import simulate_climb
from admissible_energy.dynamics.simulation.parameters import load_parameters
from admissible_energy.dynamics.simulation.stepper import Recording

NEUTRAL = np.radians([45.0, 45.0, -45.0, -45.0])


@pytest.fixture(scope="module")
def params():
    return load_parameters()


def _up_the_slope(result, k: int) -> float:
    rec, angle = result.recording, math.radians(result.angle_deg)
    front = rec.wheels[k, 2:]  # front_left, front_right
    return float(np.mean((front[:, 0] - result.slope_foot_x_m) * math.cos(angle) + front[:, 2] * math.sin(angle)))


def test_until_stall_reaches_the_top_with_the_drive_on(platform: Platform, params) -> None:
    result = simulate_climb(platform, params, NEUTRAL, math.radians(30.0), drive="until-stall")
    assert (result.status, result.outcome) == ("ok", "top")
    length = params["protocol.slope_length_m"]
    assert _up_the_slope(result, len(result.recording) - 1) >= length
    assert _up_the_slope(result, len(result.recording) - 1 - stop.CHECK_EVERY) < length
    # Past the thesis's 2.2 s the wheels still turn at the command (the fixed-time protocol has stopped them).
    assert result.duration_s > params["drive.run_time_s"]
    from admissible_energy.dynamics.simulation.robot import build_robot

    wheels = build_robot(platform, params, result.scene()).wheel_dofs
    rate = np.abs(result.recording.qvel[-1, wheels]).mean()
    assert rate == pytest.approx(params["drive.speed_command_rad_s"], rel=0.2)
    shorter = simulate_climb(platform, params.replace(protocol__slope_length_m=0.5), NEUTRAL, math.radians(30.0),
                             drive="until-stall", keep_recording=False)
    assert shorter.outcome == "top" and shorter.duration_s < result.duration_s and shorter.U_g_J < result.U_g_J


def test_too_steep_for_the_friction_slips_back(platform: Platform, params) -> None:
    angle = math.atan(params["contact.friction"]) + math.radians(6.0)
    result = simulate_climb(platform, params, NEUTRAL, angle, drive="until-stall")
    assert result.outcome == "slipped back"
    rec = result.recording
    assert rec.com[-1, 2] < rec.com[:, 2].max() - stop.FALL_STOP_M
    top = rec.com[0, 2] + params["protocol.slope_length_m"] * math.sin(angle)
    assert rec.com[:, 2].max() < top


def _still_recording(n: int, dt: float, z: float) -> Recording:
    rec = Recording(dt, np.arange(n) * dt, np.zeros((n, 1)), np.zeros((n, 1)), np.zeros(n), np.full(n, 1.0),
                    np.zeros((n, 3)), np.zeros((n, 4, 3)), np.zeros((n, 1)), np.zeros((n, 1)), np.zeros((n, 0)),
                    np.zeros((n, 1)))
    rec.com[:, 2] = z
    return rec


def test_no_new_height_for_the_window_is_a_stall(platform: Platform, params) -> None:
    from admissible_energy.dynamics.simulation.mjcf import Scene
    from admissible_energy.dynamics.simulation.robot import build_robot

    robot = build_robot(platform, params, Scene(tuple(NEUTRAL), math.radians(30.0), 5.0, "rigid", "thesis"))
    rule = stop.StopRule(robot, "until-stall", 5.0)
    rule.impact_t = 0.0
    dt = 0.0005
    n = int(round(stop.REST_WINDOW_S / dt)) + 10
    rising_rec = _still_recording(n, dt, 0.1)
    rising_rec.com[:, 2] += np.arange(n) * 1e-5  # climbing 10 um a step: not a stall
    assert not rule(rising_rec, n - 1) and rule.outcome == "unfinished"
    still = _still_recording(n, dt, 0.1)  # kinetic energy high (spinning wheels), no new height: a stall
    assert rule(still, n - 1) and rule.outcome == "stalled"


@pytest.fixture(scope="module")
def steepest(platform: Platform, params):
    return steepest_slope(platform, params, NEUTRAL, math.radians(50.0))


def test_steepest_slope_brackets_the_transition(steepest, params) -> None:
    assert steepest.steepest_deg is not None and steepest.failed_deg is not None
    assert 0.0 < steepest.failed_deg - steepest.steepest_deg <= steepest.tolerance_deg + 1e-9
    for angle, outcome, _, _ in steepest.climbs:
        assert (outcome == "top") == (angle <= steepest.steepest_deg + 1e-9), (angle, outcome)
    # Friction-limited: near atan(mu) = 38.7 deg with every wheel on the slope.
    assert abs(steepest.steepest_deg - math.degrees(math.atan(params["contact.friction"]))) < 3.0


def test_more_friction_climbs_steeper(platform: Platform, params, steepest) -> None:
    grippy = steepest_slope(platform, params, NEUTRAL, math.radians(60.0), slope_friction=1.2)
    assert grippy.steepest_deg > steepest.steepest_deg + 3.0


def test_steepest_refuses_a_bad_bracket(platform: Platform, params) -> None:
    with pytest.raises(InputError, match="bracket"):
        steepest_slope(platform, params, NEUTRAL, math.radians(3.0))


def test_simulate_cli_steepest_json(run_cli) -> None:
    run = run_cli(["simulate", "--q", "45,45,-45,-45", "--angle", "45", "--protocol", "steepest", "--json"])
    assert run.code == 0, run.err
    payload = json.loads(run.out)
    assert 35.0 < payload["steepest_deg"] < payload["failed_deg"] <= 45.0
    assert {"angle_deg", "outcome", "U_g_J", "Ta_J"} == set(payload["climbs"][0])


def test_the_study_reads_the_steepest_slope_off_its_rows() -> None:
    import pandas as pd

    from admissible_energy.studies.validation.ability import steepest_rows

    outcomes = {"a": ["top", "top", "slipped back", "slipped back"], "b": ["top", "stalled", "top", "slipped back"],
                "c": ["slipped back"] * 4}
    rows = [{"part": "ability", "ok": True, "case": case, "angle_deg": 30.0 + i, "outcome": o, "Ta_J": 4.0 - i / 10,
             "U_g_J": 10.0 - i} for case, seq in outcomes.items() for i, o in enumerate(seq)]
    table = steepest_rows(pd.DataFrame(rows)).set_index("case")
    assert table.loc["a", "steepest_climbed_deg"] == 31.0 and table.loc["a", "first_failure_deg"] == 32.0
    assert table.loc["a", "failure"] == "slipped back" and not table.loc["a", "second_transition"]
    assert table.loc["b", "steepest_climbed_deg"] == 30.0 and table.loc["b", "second_transition"]
    assert math.isnan(table.loc["c", "steepest_climbed_deg"]) and table.loc["c", "first_failure_deg"] == 30.0


def test_the_tiny_study_reports_the_ability_part(tmp_path) -> None:
    import csv

    from admissible_energy.studies.cli import main

    out = tmp_path / "v"
    assert main(["validate", "--grid", "tiny", "--parts", "ability", "--backend", "serial", "--output", str(out),
                 "--no-plots"]) == 0
    with open(out / "validation.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert {r["drive"] for r in rows} == {"until-stall"}
    assert {r["outcome"] for r in rows} <= {"top", "stalled", "slipped back", "tumbled"}
    report = (out / "validation.md").read_text()
    assert "## Ability: driven until stall" in report and "**Ability (driven until stall).**" in report
