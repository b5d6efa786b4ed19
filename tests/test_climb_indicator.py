"""The predicted driven climb (``climb``): closed form = geometric construction, physics, CLI, optimum."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

from admissible_energy.dynamics.batch import batch_function
from admissible_energy.dynamics.climb_indicator import (GRAVITY_M_S2, ClimbProtocol, climb_energy, climb_height,
                                                        default_protocol, symbolic_climb_energy)
from admissible_energy.dynamics.errors import AdmissibleError
from admissible_energy.dynamics.indicators import evaluate
from admissible_energy.dynamics.platform import load_platform
from admissible_energy.studies.cli import main

PLATFORM = load_platform()
MASS = PLATFORM.lumped_mass_kg()
RADIUS = PLATFORM.parameters["front.wheel.radius_m"]


def _protocol(mu: float, timed: bool = True, coast: bool = False, roll: float = 1.49) -> ClimbProtocol:
    base = default_protocol(RADIUS)
    return ClimbProtocol(mu, roll, base.speed_m_s, RADIUS, base.torque_max_N_m, base.back_emf_N_m_s, timed, coast)


def _random_geometry(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rear and front wheel centres at the same height and a COM above the wheelbase, m."""
    d = rng.uniform(0.15, 0.6)
    rear, front = np.array([0.0, RADIUS]), np.array([d, RADIUS])
    com = np.array([rng.uniform(0.05, 0.95) * d, RADIUS + rng.uniform(0.0, 0.15)])
    return rear, front, com


def test_the_closed_form_equals_the_geometric_construction() -> None:
    w, c, th = ca.SX.sym("w", 2, 2), ca.SX.sym("c", 2), ca.SX.sym("th")
    rng = np.random.default_rng(7)
    worst = 0.0
    for mu in (0.3, 0.6, 0.8, 1.0, 1.4):
        for timed in (True, False):
            for coast in (False, True):
                for roll in (0.1, 1.49):
                    proto = _protocol(mu, timed, coast, roll)
                    f = ca.Function("f", [w, c, th], [symbolic_climb_energy(w, c, th, MASS, proto)])
                    for _ in range(10):
                        rear, front, com = _random_geometry(rng)
                        angle = math.radians(rng.uniform(10.0, 50.0))
                        sym = float(f(np.column_stack([rear, front]), com, angle))
                        worst = max(worst, abs(sym - climb_energy(rear, front, com, angle, MASS, proto)))
    assert worst <= 1e-9


def test_the_indicator_of_the_nlps_equals_evaluate_on_random_configurations() -> None:
    f = batch_function("climb")
    rng = np.random.default_rng(3)
    lo, hi = PLATFORM.joint_bounds_rad()
    checked, worst = 0, 0.0
    while checked < 40:
        q, angle = rng.uniform(lo, hi), math.radians(rng.uniform(15.0, 45.0))
        try:
            numeric = evaluate(PLATFORM, q, angle).climb
        except AdmissibleError:
            continue
        worst = max(worst, abs(float(f(q, PLATFORM.vector(), angle, PLATFORM.speed_m_s)) - numeric))
        checked += 1
    assert worst <= 1e-9


def test_a_level_robot_with_traction_rises_by_the_roll_less_the_com_setback() -> None:
    """Both wheels on the slope: dh = (L - d + a) sin(theta) - b (1 - cos(theta)), by hand."""
    rear, front, com = np.array([0.0, RADIUS]), np.array([0.3, RADIUS]), np.array([0.1, RADIUS + 0.05])
    angle = math.radians(30.0)
    dh = climb_height(rear, front, com, angle, MASS, _protocol(5.0, timed=False, roll=1.0))
    assert dh == pytest.approx((1.0 - 0.3 + 0.1) * 0.5 - 0.05 * (1.0 - math.cos(angle)), abs=1e-12)


def test_without_traction_the_climb_ends_as_the_rear_wheels_reach_the_slope() -> None:
    """tan(theta) > mu: dh = a sin(theta) - b (1 - cos(theta)), whatever the roll."""
    rear, front, com = np.array([0.0, RADIUS]), np.array([0.3, RADIUS]), np.array([0.1, RADIUS + 0.05])
    angle = math.radians(40.0)
    for roll in (1.0, 3.0):
        dh = climb_height(rear, front, com, angle, MASS, _protocol(0.6, roll=roll))
        assert dh == pytest.approx(0.1 * math.sin(angle) - 0.05 * (1.0 - math.cos(angle)), abs=1e-12)


def test_more_friction_never_lowers_the_climb() -> None:
    rng = np.random.default_rng(11)
    for _ in range(200):
        rear, front, com = _random_geometry(rng)
        angle = math.radians(rng.uniform(15.0, 45.0))
        values = [climb_energy(rear, front, com, angle, MASS, _protocol(mu)) for mu in np.linspace(0.2, 1.5, 27)]
        assert np.all(np.diff(values) >= -1e-12)


def test_a_com_nearer_the_front_wheel_climbs_higher_with_traction() -> None:
    rear, front = np.array([0.0, RADIUS]), np.array([0.3, RADIUS])
    angle = math.radians(25.0)
    heights = [climb_height(rear, front, np.array([a, RADIUS + 0.03]), angle, MASS, _protocol(1.0))
               for a in (0.1, 0.15, 0.2)]
    assert heights[0] < heights[1] < heights[2]


def test_without_traction_a_steeper_slope_lowers_the_climb_of_a_high_com() -> None:
    """Past the friction limit the climb ends at the same roll: a steeper slope raises the COM less
    there when the COM sits high above a short setback (b (1 - cos) grows faster than a sin)."""
    rear, front, com = np.array([0.0, RADIUS]), np.array([0.3, RADIUS]), np.array([0.01, RADIUS + 0.12])
    low, high = (climb_height(rear, front, com, math.radians(a), MASS, _protocol(0.3)) for a in (40.0, 50.0))
    assert high < low


def test_the_drive_limits_the_fixed_time_climb_on_a_light_front() -> None:
    """A COM over the rear wheels leaves the front pair unloaded: its motors cannot help, so the
    climb is slower than the speed command (fixed time: shorter) though traction holds."""
    rear, front, com = np.array([0.0, RADIUS]), np.array([0.3, RADIUS]), np.array([0.0, RADIUS + 0.1])
    angle = math.radians(40.0)
    timed = climb_height(rear, front, com, angle, MASS, _protocol(1.2, timed=True))
    untimed = climb_height(rear, front, com, angle, MASS, _protocol(1.2, timed=False))
    assert timed < untimed


def test_the_command_line_takes_climb_and_refuses_an_unknown_indicator(capsys) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["optimise", "--angle", "35", "--objective", "max", "--indicator", "climbing"])
    assert exc.value.code == 2
    assert "climb" in capsys.readouterr().err
    assert main(["optimise", "--angle", "35", "--objective", "max", "--indicator", "climb", "--starts", "2"]) == 0
    assert "maximise climb at 35 deg" in capsys.readouterr().out


def test_the_optimum_of_climb_is_verified_and_no_sampled_configuration_beats_it() -> None:
    from admissible_energy.optim.feasibility import check_feasibility
    from admissible_energy.optim.solve import optimise

    angle = math.radians(35.0)
    best = optimise(PLATFORM, "max", angle, "climb")
    assert best.value_J == pytest.approx(evaluate(PLATFORM, best.q_rad, angle).climb, abs=1e-6)
    rng = np.random.default_rng(5)
    lo, hi = PLATFORM.joint_bounds_rad()
    sampled = 0
    for q in rng.uniform(lo, hi, size=(400, 4)):
        try:
            if not check_feasibility(PLATFORM, q, angle).feasible:
                continue
            value = evaluate(PLATFORM, q, angle).climb
        except AdmissibleError:
            continue
        sampled += 1
        assert value <= best.value_J + 1e-6
    assert sampled > 20
    assert GRAVITY_M_S2 * MASS * 0.3 < best.value_J


def test_the_default_protocol_is_that_of_the_simulation_parameters() -> None:
    from admissible_energy.dynamics.climb_indicator import protocol_from_parameters
    from admissible_energy.dynamics.simulation.parameters import load_parameters

    assert default_protocol(RADIUS) == protocol_from_parameters(load_parameters(), RADIUS)


def test_the_study_scores_a_perfect_and_a_reversed_predictor_as_such() -> None:
    import pandas as pd

    from admissible_energy.studies.validation.driven_indicator import CANDIDATES, case_scores, summary

    heights = np.array([0.3, 0.5, 0.4, 0.6])
    rows = []
    for angle in (25.0, 35.0):
        for k, h in enumerate(heights):
            values = {c: -h for c in CANDIDATES}
            values["U_climb"] = h + angle  # ranks as the height does
            rows.append({"case": f"c{k}", "protocol": "thesis", "angle_deg": angle, "friction": 0.8,
                         "height_gain_m": h, **values})
    scores = case_scores(pd.DataFrame(rows)).set_index(["angle_deg", "candidate"])
    assert scores.loc[(25.0, "U_climb"), "rank"] == pytest.approx(1.0)
    assert scores.loc[(25.0, "Ta"), "rank"] == pytest.approx(-1.0)
    assert bool(scores.loc[(35.0, "U_climb"), "highest"]) and scores.loc[(35.0, "U_climb"), "chosen"] == "c3"
    assert not bool(scores.loc[(35.0, "Ta"), "highest"])
    assert scores.loc[(35.0, "Ta"), "shortfall"] == pytest.approx(0.5)
    totals = summary(case_scores(pd.DataFrame(rows))).set_index("candidate")
    assert totals.loc["U_climb", "cases_highest"] == 2 and totals.loc["Ta", "cases_highest"] == 0


def test_a_robot_card_in_3d_refuses_climb_in_one_line(capsys) -> None:
    code = main(["optimise", "--robot", "thesis_platform", "--angle", "35", "--objective", "max",
                 "--indicator", "climb"])
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert err.count("\n") == 0 and "indicator is 'climb'" in err and "Ta, Ta_com, Ta_ul" in err


def test_the_climb_report_names_the_folder_it_read(tmp_path, monkeypatch) -> None:
    """``validate-climb --output F``: the report's source is F (relative to the working folder
    when inside it, as the committed report's ``results/validation/driven_indicator``), not a
    fixed folder."""
    from pathlib import Path

    from admissible_energy.studies.validation.driven_indicator_report import _shown

    monkeypatch.chdir(tmp_path)
    assert _shown(tmp_path / "results" / "validation" / "driven_indicator") == "results/validation/driven_indicator"
    assert _shown(Path("elsewhere")) == "elsewhere"
    outside = tmp_path.parent / "other"
    assert _shown(outside) == outside.as_posix()
