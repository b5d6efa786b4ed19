"""Servo set-points that change during a climb (dynamics.simulation.schedule).

- A constant set-point equal to the configuration gives exactly today's servo-joint climb.
- A moving schedule keeps the energy bookkeeping closed (1 % of the initial kinetic
  energy) and books the servos' work; the targets move no faster than the no-load speed.
- The scheduler sees the terrain under the wheels: the relative angle is the slope's once
  the front wheels are on it.
- A late re-plan keeps the previous set-point and is counted; bad input is refused.
"""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from admissible_energy.dynamics.errors import InputError
from admissible_energy.dynamics.platform import Platform
from admissible_energy.dynamics.simulation.climb import simulate_climb
from admissible_energy.dynamics.simulation.parameters import load_parameters
from admissible_energy.dynamics.simulation.schedule import ScheduleState

NEUTRAL = np.radians([45.0, 45.0, -45.0, -45.0])
ANGLE = math.radians(30.0)
SPEED = 1.13


@pytest.fixture(scope="module")
def params():
    return load_parameters()


@pytest.fixture(scope="module")
def fixed(platform: Platform, params):
    return simulate_climb(platform, params, NEUTRAL, ANGLE, SPEED, joints="servo")


def _constant(state: ScheduleState) -> np.ndarray:
    return NEUTRAL.copy()


def _front_shoulder_sweep(state: ScheduleState) -> np.ndarray:
    """The front shoulder 40 degrees up from the start: faster than the servos can follow at first."""
    return NEUTRAL + np.radians([0.0, 0.0, 40.0, 0.0]) * min(1.0, state.t_s / 0.1)


def test_a_constant_schedule_is_the_fixed_climb_exactly(platform: Platform, params, fixed) -> None:
    scheduled = simulate_climb(platform, params, NEUTRAL, ANGLE, SPEED, joints="servo", scheduler=_constant)
    assert np.array_equal(scheduled.recording.qpos, fixed.recording.qpos)
    assert np.array_equal(scheduled.recording.f_actuator, fixed.recording.f_actuator)
    assert scheduled.height_gain_m == fixed.height_gain_m
    log = scheduled.schedule
    assert log is not None and log.late == 0
    # 100 Hz on 0.5 ms steps: one re-plan every 20 steps.
    assert len(log.t_s) == math.ceil(scheduled.steps / 20)
    assert np.allclose(np.diff(log.t_s), 0.01)


def test_a_moving_schedule_closes_the_energy_books_and_does_servo_work(platform: Platform, params, fixed) -> None:
    moved = simulate_climb(platform, params, NEUTRAL, ANGLE, SPEED, joints="servo", scheduler=_front_shoulder_sweep)
    rec = moved.recording
    T0 = float(rec.kinetic[0])
    assert moved.energy_closure_J <= 0.01 * T0
    assert abs(moved.W_servo_J - fixed.W_servo_J) > 0.05  # the servos did work the fixed climb did not
    log = moved.schedule
    # The targets move at most the no-load speed: 10 ms x 6.28 rad/s between re-plans.
    steps = np.abs(np.diff(log.applied_rad, axis=0))
    assert np.max(steps) <= params["servo.no_load_speed_rad_s"] * 0.01 + 1e-12
    assert np.max(steps[:, 2]) > 0.9 * params["servo.no_load_speed_rad_s"] * 0.01  # and it is the limit that binds
    assert np.all(steps[:, [0, 1, 3]] == 0.0)
    # The front shoulders follow (within their stiffness' deflection).
    fs = rec.qpos[-1, [s.qpos for s in _front_shoulders(platform, params)]]
    assert np.all(np.abs(fs - log.applied_rad[-1, 2]) < math.radians(8.0))


def _front_shoulders(platform: Platform, params):
    from admissible_energy.dynamics.simulation.mjcf import Scene
    from admissible_energy.dynamics.simulation.robot import build_robot

    robot = build_robot(platform, params, Scene(tuple(NEUTRAL), ANGLE, 1.0, "servo"))
    return [s for s in robot.slots if s.coord == 5]


def test_the_scheduler_sees_the_slope_under_the_front_wheels(fixed) -> None:
    seen = []

    def watch(state: ScheduleState) -> np.ndarray:
        seen.append((state.t_s, state.front_angle_rad, state.rear_angle_rad, state.q_rad.copy()))
        return NEUTRAL.copy()

    from admissible_energy.dynamics.platform import load_platform

    simulate_climb(load_platform(), load_parameters(), NEUTRAL, ANGLE, SPEED, joints="servo", scheduler=watch)
    t = np.array([s[0] for s in seen])
    front = np.array([s[1] for s in seen])
    rear = np.array([s[2] for s in seen])
    assert front[0] == 0.0 and np.all(rear[t < fixed.t_impact_s] == 0.0)
    assert np.all(np.abs(front[t > fixed.t_impact_s + 0.02] - ANGLE) < 1e-12)
    assert np.allclose(seen[0][3], NEUTRAL, atol=math.radians(3.0))  # measured joints near their targets


def test_a_late_replan_keeps_the_previous_set_point_and_is_counted(platform: Platform, params) -> None:
    calls = []

    def slow(state: ScheduleState) -> np.ndarray:
        calls.append(state.t_s)
        if len(calls) % 2 == 0:
            time.sleep(0.012)  # longer than the 10 ms period
            return NEUTRAL + math.radians(30.0)
        return NEUTRAL.copy()

    result = simulate_climb(platform, params, NEUTRAL, ANGLE, SPEED, joints="servo", scheduler=slow)
    log = result.schedule
    assert log.late == len(calls) // 2
    assert np.allclose(log.requested_rad, NEUTRAL)  # every late set-point was dropped
    assert np.allclose(log.applied_rad, NEUTRAL)


@pytest.mark.parametrize("joints, rate, match", [("rigid", 100.0, "joints"), ("servo", 50.0, "re-planning rate"),
                                                 ("servo", math.nan, "re-planning rate")])
def test_bad_schedule_input_is_refused(platform: Platform, params, joints: str, rate: float, match: str) -> None:
    with pytest.raises(InputError, match=match):
        simulate_climb(platform, params, NEUTRAL, ANGLE, SPEED, joints=joints, scheduler=_constant,
                       replan_rate_hz=rate)
