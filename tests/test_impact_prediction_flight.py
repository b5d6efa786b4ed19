"""The impact prediction where the wheels leave the terrain (dynamics.impact_flight and
dynamics.impact_prediction's ``fly``).

- In the air the flight is a parabola of the centre of mass at constant pitch rate; a robot
  dropped a few centimetres lands after the free fall's time; from two metres, no impact
  within the horizon.
- On the plateau at 3 m/s the front wheels leave the ramp's top: the predicted rear impact
  has them in the air, as the simulated one has, and its energy before the impact is the
  simulated one within 0.5 %; kept on the plateau's top (no flight: the planted error) it misses
  by more than 1 %.
- At 1.13 m/s the policy prepares the front wheels' landing on the plateau; the later-impact
  check leaves the landing's predictions out (they are of no terrain contact).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from admissible_energy.dynamics.impact_flight import GRAVITY_M_S2, STEP_S, follow
from admissible_energy.dynamics.impact_prediction import (FLIGHT_HORIZON_S, _nowhere, next_impact, predict_impact,
                                                          rigid_body)
from admissible_energy.dynamics.platform import load_platform
from admissible_energy.dynamics.simulation.climb import simulate_climb, simulated_platform
from admissible_energy.dynamics.simulation.parameters import load_parameters
from admissible_energy.dynamics.simulation.robot import build_robot
from admissible_energy.dynamics.simulation.schedule import terrain_of
from admissible_energy.dynamics.simulation.second_impact import contact_impact, planar_state
from admissible_energy.dynamics.terrain_profile import build
from admissible_energy.optim.impact_ahead import simulated_policy
from admissible_energy.studies import impact_tolerance as tol

PLATEAU = {"height_m": 0.1}
START_DEG = [45.0, 45.0, -45.0, -45.0]


@pytest.fixture(scope="module")
def setup():
    return load_platform(), load_parameters()


@pytest.fixture(scope="module")
def resting(setup):
    """A simulated robot resting on flat ground before its launch: (simulated platform, g, v)."""
    platform, params = setup
    climb = simulate_climb(platform, params, np.radians(START_DEG), math.radians(20.0), 1.0)
    g, v = planar_state(build_robot(platform, params, climb.scene()), climb.recording.qpos[0], climb.recording.qvel[0])
    return simulated_platform(platform, params, "coast"), g, np.zeros_like(v)


def test_in_the_air_the_centre_of_mass_follows_a_parabola(resting):
    sim, g, v = resting
    g = g.copy()
    g[1] += 5.0  # far above the ground: no contact within the horizon
    v = v.copy()
    v[0], v[1], v[2] = 1.5, 0.7, 0.3
    body, com, pitch, com_v, pitch_v = rigid_body(sim, g, v)
    flight = follow(body, build("flat"), com, pitch, com_v, pitch_v, "rear", _nowhere(), 0.2)
    t = flight.time_s
    assert flight.event == "horizon" and t == pytest.approx(0.2, abs=STEP_S)
    assert flight.com_velocity_m_s[1] == pytest.approx(com_v[1] - GRAVITY_M_S2 * t, abs=1e-9)
    assert flight.com_m[0] == pytest.approx(com[0] + com_v[0] * t, abs=1e-9)
    assert flight.com_m[1] == pytest.approx(com[1] + com_v[1] * t - 0.5 * GRAVITY_M_S2 * t * t, abs=1e-9)
    assert flight.pitch_rad == pytest.approx(pitch + pitch_v * t, abs=1e-9)
    assert flight.pitch_rate_rad_s == pytest.approx(pitch_v, abs=1e-12)


def test_a_robot_dropped_lands_after_the_free_fall_and_from_high_above_meets_nothing(resting):
    sim, g, v = resting
    flat = build("flat")
    low = g.copy()
    low[1] += 0.05
    landing = next_impact(sim, low, v, flat, fly=True)
    assert landing is not None and landing.landing
    # the touch interpolated within the step: far closer than a step
    assert landing.time_left_s == pytest.approx(math.sqrt(2 * 0.05 / GRAVITY_M_S2), abs=0.1 * STEP_S)
    assert landing.contact.normal == pytest.approx([0.0, 1.0])
    high = g.copy()
    high[1] += 2.0  # its fall outlasts the horizon
    assert math.sqrt(2 * 2.0 / GRAVITY_M_S2) > FLIGHT_HORIZON_S
    assert next_impact(sim, high, v, flat, fly=True) is None
    assert next_impact(sim, low, v, flat, fly=False) is None  # without the flight: no terrain contact ahead


@pytest.fixture(scope="module")
def plateau_climb(setup):
    """A coasting climb of the plateau at 3 m/s with the servo policy (front wheels flying off the top)."""
    platform, params = setup
    policy = simulated_policy(platform, params, "coast", "servo")
    climb = simulate_climb(platform, params, np.radians(START_DEG), math.radians(20.0), 3.0, joints="servo",
                           terrain="plateau", terrain_sizes=PLATEAU, scheduler=policy, real_time=False)
    return climb, policy


def test_the_rear_impact_is_predicted_with_the_front_wheels_in_the_air(setup, plateau_climb):
    platform, params = setup
    climb, policy = plateau_climb
    robot = build_robot(platform, params, climb.scene())
    terrain = terrain_of(robot, climb.slope_foot_x_m)
    contact = terrain.next_contact(-1.0, platform.parameters["rear.wheel.radius_m"])
    check = contact_impact(platform, params, climb, "rear", contact)
    assert check is not None and not any(c.startswith("front") for c in check.contacts)  # simulated: in the air
    rec = climb.recording
    k = int(round((check.t_s - 0.02) / rec.dt))
    g, v = planar_state(robot, rec.qpos[k], rec.qvel[k])
    sim = policy.platform
    flying = next_impact(sim, g, v, terrain, fly=True)
    grounded = next_impact(sim, g, v, terrain, fly=False)
    assert flying.wheel == grounded.wheel == "rear" and not flying.landing
    assert flying.flight is not None and "front" in flying.flight.airborne
    assert flying.time_left_s == pytest.approx(0.02, abs=2 * STEP_S)
    air = predict_impact(sim, g, v, g[3:7], flying, terrain)
    kept = predict_impact(sim, g, v, g[3:7], grounded, terrain)
    assert [c.wheel for c in air.contacts] == ["rear", "rear"]  # the new contact and the rear's support
    assert abs(air.indicators.T / check.T_before_J - 1.0) <= 0.005
    assert abs(kept.indicators.T / check.T_before_J - 1.0) > 0.01  # planted error: front kept on the top


def test_the_policy_prepares_a_landing_and_the_check_leaves_it_out(setup):
    platform, params = setup
    policy = simulated_policy(platform, params, "coast", "servo")
    climb = simulate_climb(platform, params, np.radians(START_DEG), math.radians(20.0), 1.13, joints="servo",
                           terrain="plateau", terrain_sizes=PLATEAU, scheduler=policy, real_time=False)
    assert any(p.landing and p.wheel == "front" for p in policy.predictions)
    records = tol.later_impact_records(platform, params, climb, policy, "plateau", 1.13)
    assert records and all(r.contact_x_m > 0.0 for r in records)
    landing_x = {p.contact_x_m for p in policy.predictions if p.landing}
    assert not landing_x & {r.contact_x_m for r in records}
