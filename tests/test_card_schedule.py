"""Set-point schedules on a robot card's 3-D simulation (dynamics.simulation.card_schedule,
optim.schedulers on a card, studies.card_schedule_study)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from admissible_energy.dynamics.errors import InputError, SimulationError
from admissible_energy.dynamics.robot.card import load_card
from admissible_energy.dynamics.robot.terrain import Terrain
from admissible_energy.dynamics.simulation.card_climb import coasting_card, simulate_card_climb
from admissible_energy.dynamics.simulation.card_robot import build_card_robot
from admissible_energy.dynamics.simulation.card_schedule import servo_joints
from admissible_energy.dynamics.simulation.parameters import load_card_parameters
from admissible_energy.dynamics.simulation.schedule import ScheduleState
from admissible_energy.optim.robot_problem import optimise3d
from admissible_energy.optim.schedulers import FixedScheduler, LookupScheduler, OnlineScheduler, optimal_table
from admissible_energy.studies import card_schedule_study as study

SLOPE = Terrain(math.radians(20.0))


@pytest.fixture(scope="module")
def rover():
    return load_card("rocker_bogie"), load_card_parameters("rocker_bogie")


def _knees(deg: float) -> dict[str, float]:
    return {"front_left_knee": math.radians(deg), "front_right_knee": math.radians(deg)}


def test_the_servo_joints_are_the_rovers_two_front_knees(rover) -> None:
    assert servo_joints(rover[0]) == ("front_left_knee", "front_right_knee")


def test_a_fixed_schedule_is_the_plain_servo_climb_bit_for_bit(rover) -> None:
    card, params = rover
    plain = simulate_card_climb(card, params, SLOPE, _knees(30.0), None, "servo")
    fixed = simulate_card_climb(card, params, SLOPE, _knees(30.0), None, "servo",
                                scheduler=FixedScheduler((math.radians(30.0),) * 2), replan_rate_hz=100.0)
    assert plain.steps == fixed.steps and plain.schedule is None
    assert np.array_equal(plain.recording.qpos, fixed.recording.qpos)
    assert np.array_equal(plain.recording.qvel, fixed.recording.qvel)
    assert fixed.E_after_J == plain.E_after_J and fixed.height_gain_m == plain.height_gain_m
    log = fixed.schedule
    assert log.late == 0 and len(log.t_s) == math.ceil(fixed.steps / 20)  # 100 Hz at 0.5 ms steps
    # The front wheels meet the 20 deg slope while the rear ones are on the ground.
    assert math.isclose(float(np.max(log.relative_angle_rad)), math.radians(20.0), abs_tol=1e-9)


def test_a_moving_schedule_moves_the_knees_at_the_servos_speed_at_most(rover) -> None:
    card, params = rover
    target = (math.radians(40.0),) * 2
    climb = simulate_card_climb(card, params, SLOPE, _knees(0.0), None, "servo", scheduler=FixedScheduler(target),
                                replan_rate_hz=100.0)
    applied = climb.schedule.applied_rad
    step = params["servo.no_load_speed_rad_s"] * params["integrator.timestep_s"] * 20  # per re-plan
    assert np.all(np.abs(np.diff(applied, axis=0)) <= step + 1e-12)
    assert np.allclose(applied[-1], target)  # reached within the run
    robot = build_card_robot(coasting_card(card), params, climb.scene)
    knee = climb.recording.qpos[:, robot.joints["front_left_knee"][0]]
    assert abs(knee[0]) < 1e-3 and abs(knee[-1] - target[0]) < math.radians(2.0)  # the servo followed
    with pytest.raises(SimulationError, match="a set-point is 2 finite joint angles"):
        simulate_card_climb(card, params, SLOPE, _knees(0.0), None, "servo",
                            scheduler=FixedScheduler((0.1, 0.2, 0.3, 0.4)))


def test_a_schedule_needs_servo_joints_and_a_rate_of_at_least_one_hertz(rover) -> None:
    card, params = rover
    with pytest.raises(InputError, match="a schedule needs joints servo"):
        simulate_card_climb(card, params, SLOPE, None, None, "rigid", scheduler=FixedScheduler((0.0, 0.0)))
    with pytest.raises(InputError, match="at least 1 Hz"):
        simulate_card_climb(card, params, SLOPE, None, None, "servo", scheduler=FixedScheduler((0.0, 0.0)),
                            replan_rate_hz=0.5)
    with pytest.raises(InputError, match="not yawed"):
        simulate_card_climb(card, params, Terrain(math.radians(20.0), math.radians(10.0)), None, None, "servo",
                            scheduler=FixedScheduler((0.0, 0.0)))


def test_a_plateau_too_low_for_the_slope_to_be_met_first_is_refused(rover) -> None:
    card, params = rover
    with pytest.raises(InputError, match="plateau height_m"):
        simulate_card_climb(card, params, SLOPE, None, None, "servo", plateau_height_m=0.005)


def test_the_rover_climbs_onto_a_plateau_and_its_centre_of_mass_rises_by_its_height(rover) -> None:
    card, params = rover
    climb = simulate_card_climb(card, params, SLOPE, _knees(45.0), 1.6, "servo", plateau_height_m=0.05,
                                scheduler=FixedScheduler((math.radians(45.0),) * 2), replan_rate_hz=10.0)
    assert climb.status == "ok"
    assert math.isclose(climb.height_gain_m, 0.05, abs_tol=2e-4)  # on the plateau, no longer on the slope
    assert climb.energy_closure_J < 0.01 * float(climb.recording.kinetic[0])
    # The plateau's top is part of the "slope" surface the sensors read: the wheels leave the slope angle.
    assert float(np.min(climb.schedule.relative_angle_rad[-10:])) == 0.0


def test_the_lookup_interpolates_any_number_of_joints() -> None:
    table = LookupScheduler(np.radians([10.0, 30.0]), np.array([[0.0, 1.0], [0.2, -1.0]]))
    assert np.allclose(table.at(math.radians(20.0)), [0.1, 0.0])
    assert np.array_equal(table.at(math.radians(50.0)), [0.2, -1.0])  # clamped to the table


def test_the_lookup_on_a_constant_slope_is_the_fixed_optimal_configuration(rover) -> None:
    card, params = rover
    coasting = coasting_card(card)
    table = optimal_table(coasting, np.radians([20.0, 30.0]))
    best = optimise3d(coasting, SLOPE)
    assert np.array_equal(table.q_rad[0], [best.joints[n] for n in servo_joints(card)])
    start = dict(zip(servo_joints(card), table.at(SLOPE.angle_rad)))
    # Relative angles on the slope are 0 (clamped to 20 deg) or 20 deg: the lookup returns the 20 deg optimum.
    lookup = simulate_card_climb(card, params, SLOPE, start, None, "servo", scheduler=table)
    fixed = simulate_card_climb(card, params, SLOPE, start, None, "servo",
                                scheduler=FixedScheduler(tuple(table.q_rad[0])))
    assert np.array_equal(lookup.recording.qpos, fixed.recording.qpos)
    assert np.array_equal(lookup.schedule.requested_rad, fixed.schedule.requested_rad)


def test_the_warm_online_optimum_stays_at_the_optimum_and_moves_a_servos_reach(rover) -> None:
    card, params = rover
    coasting = coasting_card(card)
    best = optimise3d(coasting, SLOPE)
    warm = optimise3d(coasting, SLOPE, starts=[best.joints])
    assert warm.starts == 1 and all(math.isclose(warm.joints[n], best.joints[n], abs_tol=1e-6) for n in best.joints)
    here = np.radians([30.0, 30.0])
    online = OnlineScheduler(coasting, here, params["servo.no_load_speed_rad_s"], 10.0)
    state = ScheduleState(0.0, here, np.zeros(2), here, 0.8, 0.0, SLOPE.angle_rad, 0.0)
    out = online(state)
    reach = params["servo.no_load_speed_rad_s"] / 10.0
    target = np.array([best.joints[n] for n in servo_joints(card)])
    assert np.allclose(out, here + np.clip(target - here, -reach, reach))


def test_the_card_study_refuses_what_it_cannot_run() -> None:
    with pytest.raises(InputError, match="no balance controller, so it cannot climb"):
        study.check_card_options("upkie", "all", "all", "all")
    with pytest.raises(InputError, match="--objective is 'climb' with --robot 'rocker_bogie'; allowed: ta, all"):
        study.check_card_options("rocker_bogie", "climb", "all", "all")
    card, schedules = study.check_card_options("rocker_bogie", "ta", "coast", "online")
    assert schedules == ("online",) and card.name.endswith("rocker-bogie rover")


def test_the_timed_replans_count_the_fallbacks_to_the_full_optimiser() -> None:
    class Online:  # every third re-plan falls back, slower than a period
        start, fallbacks, warm_failures = np.zeros(2), 0, ["earlier"]

        def optimum(self, angle_rad: float, start_rad: np.ndarray) -> None:
            import time

            if len(self.warm_failures) % 3 == 0:
                self.fallbacks += 1
                time.sleep(0.012)
            self.warm_failures.append("planted")

    sweep = study.timed_replans(Online(), np.radians([10.0, 11.0, 12.0, 13.0]))
    assert len(sweep["walls_s"]) == len(sweep["cpu_s"]) == 4
    assert sweep["fallback_at"] == [2] and sweep["walls_s"][2] >= 0.012 > max(sweep["walls_s"][:2])
    assert sweep["fallbacks"] == ["planted"] * 4  # the re-plans' own, not the earlier ones
    assert np.allclose(sweep["angles_deg"], [10.0, 11.0, 12.0, 13.0])


def test_the_optima_sentence_says_when_a_table_cannot_move() -> None:
    from admissible_energy.studies.card_schedule_report import optima_sentence

    names = ("a", "b")
    still = {"table": LookupScheduler(np.radians([5.0, 50.0]), np.radians([[45.0, 10.0], [45.0, 10.0]])),
             "names": names, "limits_rad": {"a": (-0.5, math.radians(45.0)), "b": (-0.5, 1.0)}}
    text = optima_sentence(still)
    assert "the same at every table angle, 5-50 deg" in text
    assert "a 45 deg (its upper limit), b 10 deg (inside its travel)" in text
    moving = {**still, "table": LookupScheduler(np.radians([5.0, 50.0]), np.radians([[45.0, 10.0], [40.0, 10.0]]))}
    assert "move by up to 5 deg (a 5, b 0)" in optima_sentence(moving)


@pytest.mark.slow
def test_the_card_study_writes_its_table_and_reading_and_the_books_close(tmp_path) -> None:
    import csv

    card, schedules = study.check_card_options("rocker_bogie", "ta", "coast", "all")
    assert study.run_card_study(tmp_path, "rocker_bogie", card, schedules) == 0
    rows = list(csv.DictReader((tmp_path / "summary.csv").open()))
    assert len(rows) == len(study.TERRAINS) * len(study.SPEEDS_M_S) * len(study.SCHEDULES)
    assert all(float(r["closure_fraction"]) <= study.CLOSURE_LIMIT for r in rows)
    assert {float(r["rate_hz"]) for r in rows if r["schedule"] == "online"} == {study.ONLINE_RATE_HZ}
    text = (tmp_path / "summary.md").read_text()
    assert f"The online schedule re-plans at {study.ONLINE_RATE_HZ:g} Hz" in text
    assert "online re-plans timed before the runs" in text and "energy bookkeeping" in text
    assert (tmp_path / "lookup_table.csv").read_text().startswith("angle_deg,front_left_knee_deg")
