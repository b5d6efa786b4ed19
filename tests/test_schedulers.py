"""The set-point schedules (optim.schedulers).

- The lookup interpolates joint by joint and clamps to its table; on a constant slope it
  is the fixed optimal configuration, and the climb it schedules is the fixed optimal climb.
- The online schedule moves towards the optimum no faster than the servos and reaches it;
  its typical re-plan fits in the 10 ms of a 100 Hz period.
- With the objective ``climb`` both tabulate or track the driven-climb optimum; an unknown
  objective is refused in one line.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from admissible_energy.dynamics.errors import InputError
from admissible_energy.dynamics.platform import Platform
from admissible_energy.dynamics.simulation.climb import simulate_climb
from admissible_energy.dynamics.simulation.parameters import load_parameters
from admissible_energy.dynamics.simulation.schedule import ScheduleState
from admissible_energy.optim.schedulers import FixedScheduler, LookupScheduler, OnlineScheduler, optimal_table
from admissible_energy.optim.solve import optimise

ANGLE = math.radians(30.0)
SPEED = 1.13
NEUTRAL = np.radians([45.0, 45.0, -45.0, -45.0])


def _state(relative_rad: float, setpoint: np.ndarray = NEUTRAL) -> ScheduleState:
    return ScheduleState(0.0, setpoint.copy(), np.zeros(4), setpoint.copy(), SPEED, 0.0, relative_rad, 0.0)


@pytest.fixture(scope="module")
def params():
    return load_parameters()


def test_the_lookup_interpolates_and_clamps() -> None:
    table = LookupScheduler(np.radians([10.0, 30.0]), np.radians([[10.0, 20.0, -30.0, 0.0], [30.0, 60.0, -10.0, 40.0]]))
    assert np.allclose(np.degrees(table(_state(math.radians(20.0)))), [20.0, 40.0, -20.0, 20.0])
    assert np.allclose(np.degrees(table(_state(0.0))), [10.0, 20.0, -30.0, 0.0])
    assert np.allclose(np.degrees(table(_state(math.radians(50.0)))), [30.0, 60.0, -10.0, 40.0])
    # The relative angle, not the front wheels' absolute one.
    rear_on_slope = ScheduleState(0.0, NEUTRAL, np.zeros(4), NEUTRAL, SPEED, 0.0, math.radians(30.0), math.radians(20.0))
    assert np.allclose(np.degrees(table(rear_on_slope)), [10.0, 20.0, -30.0, 0.0])


def test_a_table_needs_two_increasing_angles(platform: Platform) -> None:
    with pytest.raises(InputError, match="table angles"):
        optimal_table(platform, [math.radians(30.0), math.radians(20.0)])


def test_on_a_constant_slope_the_lookup_is_the_fixed_optimum(platform: Platform, params) -> None:
    table = optimal_table(platform, [ANGLE, math.radians(45.0)], SPEED)
    best = optimise(platform, "max", ANGLE, speed_m_s=SPEED).q_rad
    assert np.array_equal(table.q_rad[0], best)
    looked_up = simulate_climb(platform, params, best, ANGLE, SPEED, joints="servo", scheduler=table)
    fixed = simulate_climb(platform, params, best, ANGLE, SPEED, joints="servo", scheduler=FixedScheduler(tuple(best)))
    assert np.allclose(looked_up.schedule.requested_rad, best, atol=0.0)
    assert np.array_equal(looked_up.recording.qpos, fixed.recording.qpos)
    assert looked_up.height_gain_m == fixed.height_gain_m


def test_the_online_schedule_moves_at_servo_speed_to_the_optimum(platform: Platform, params) -> None:
    speed = params["servo.no_load_speed_rad_s"]
    online = OnlineScheduler(platform, NEUTRAL, speed, 100.0)
    online.warm_up(ANGLE)
    best = optimise(platform, "max", ANGLE, speed_m_s=SPEED).q_rad
    result = simulate_climb(platform, params, NEUTRAL, ANGLE, SPEED, joints="servo", scheduler=online,
                            real_time=False)
    log = result.schedule
    moves = np.abs(np.diff(log.requested_rad, axis=0))
    assert np.max(moves) <= speed / 100.0 + 1e-9
    assert np.max(moves) > 0.99 * speed / 100.0  # far from the optimum it moves as fast as the servos allow
    assert np.allclose(log.applied_rad[-1], best, atol=1e-6)
    assert online.failures == 0
    assert log.late == 0  # out of real time every re-plan is applied, however loaded the machine
    assert result.energy_closure_J <= 0.01 * float(result.recording.kinetic[0])


def test_the_climb_objective_tabulates_the_climb_optimum_not_the_T_a_one(platform: Platform) -> None:
    angles = [math.radians(20.0), math.radians(40.0)]
    climb = optimal_table(platform, angles, objective="climb")
    ta = optimal_table(platform, angles)
    for k, angle in enumerate(angles):
        assert np.array_equal(climb.q_rad[k], optimise(platform, "max", angle, indicator="climb").q_rad)
    assert not np.allclose(climb.q_rad, ta.q_rad, atol=math.radians(1.0))  # the two objectives differ here


def test_the_online_schedule_climbs_towards_the_climb_optimum(platform: Platform) -> None:
    online = OnlineScheduler(platform, NEUTRAL, 6.0, 100.0, objective="climb")
    target = online.optimum(ANGLE, NEUTRAL)
    assert target is not None
    best = optimise(platform, "max", ANGLE, indicator="climb", starts=NEUTRAL[None, :], screen=False)
    assert np.allclose(target, best.q_rad)
    step = online(_state(ANGLE)) - NEUTRAL
    assert np.max(np.abs(step)) <= 6.0 / 100.0 + 1e-12


def test_an_unknown_objective_is_refused_in_one_line(platform: Platform) -> None:
    with pytest.raises(InputError, match="schedule objective is 'height'; allowed: Ta, climb"):
        OnlineScheduler(platform, NEUTRAL, 6.0, 100.0, objective="height")
    with pytest.raises(InputError, match="schedule objective"):
        optimal_table(platform, [0.1, 0.2], objective="T_a")
