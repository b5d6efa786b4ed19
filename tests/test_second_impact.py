"""Later impacts (the rear wheels on the slope, the front wheels on a second slope): predicted
from the simulated state, against the simulation."""

import math

import numpy as np
import pytest

from admissible_energy.dynamics.instant_indicators import WheelContact, instant_indicators
from admissible_energy.dynamics.platform import load_platform
from admissible_energy.dynamics.simulation.climb import simulate_climb
from admissible_energy.dynamics.simulation.parameters import load_parameters
from admissible_energy.dynamics.simulation.mjcf import Scene
from admissible_energy.dynamics.simulation.robot import build_robot
from admissible_energy.dynamics.simulation.second_impact import corner_impact, planar_state, rear_slope_impact
from admissible_energy.dynamics.terrain_profile import normal_of

#: The first-impact validation's tolerance (results/validation/validation.md).
TOLERANCE = 0.02
#: (q_deg [RE, RS, FS, FE], slope angle deg, approach speed m/s): coasting far enough for the rear wheels.
CASES = [([45.0, 45.0, -45.0, -45.0], 15.0, 2.0), ([85.0, 72.0, -16.0, 7.7], 15.0, 2.5),
         ([20.0, 60.0, -60.0, -20.0], 25.0, 3.0)]


@pytest.fixture(scope="module")
def setup():
    return load_platform(), load_parameters()


@pytest.fixture(scope="module")
def checks(setup):
    platform, params = setup
    out = []
    for q_deg, angle_deg, speed in CASES:
        climb = simulate_climb(platform, params, np.radians(q_deg), math.radians(angle_deg), speed)
        out.append((climb, rear_slope_impact(platform, params, climb)))
    return out


def test_rear_wheels_impact_keeps_T_a_within_the_first_impact_tolerance(checks):
    for climb, check in checks:
        assert check is not None, "the rear wheels reached the slope"
        assert check.t_s > climb.t_compression_end_s
        # the planar state read back from MuJoCo has MuJoCo's kinetic energy
        assert check.prediction.T == pytest.approx(check.T_before_J, rel=1e-4)
        assert check.prediction.Ta < check.prediction.T - 0.01  # a real loss, not a null impact
        assert abs(check.error) <= TOLERANCE, (climb.q_deg, climb.angle_deg, check.error)
        assert check.contacts[0] == "rear_slope" and "front_slope" in check.contacts


def test_a_slope_normal_of_the_wrong_sign_misses_the_simulated_energy(setup, checks):
    """Planted sign error: the slope normals tilted the wrong way predict a loss the simulation does not show."""
    platform, params = setup
    climb, check = checks[0]
    angle = math.radians(climb.angle_deg)
    robot = build_robot(platform, params, Scene(tuple(np.radians(climb.q_deg)), angle, climb.slope_foot_x_m))
    k = int(round(check.t_s / climb.recording.dt))
    g, v = planar_state(robot, climb.recording.qpos[k], climb.recording.qvel[k])
    wrong = tuple(normal_of(-angle))
    contacts = [WheelContact("rear_slope", "rear", wrong, new=True), WheelContact("rear_ground", "rear", (0.0, 1.0)),
                WheelContact("front_slope", "front", wrong)]
    bad = instant_indicators(platform, g, v, contacts, spins_locked=False)
    assert abs(check.E_after_J / bad.Ta - 1.0) > TOLERANCE


@pytest.mark.parametrize("q_deg, first, second, length, speed", [
    ([45.0, 45.0, -45.0, -45.0], 10.0, 40.0, 0.3, 2.5), ([20.5, 72.0, -72.0, -62.0], 5.0, 25.0, 0.2, 2.0)])
def test_front_wheels_meeting_the_second_slope_keep_T_a(setup, q_deg, first, second, length, speed):
    """Two slopes in sequence: the front wheels' impact at the corner, from the state before it."""
    platform, params = setup
    climb = simulate_climb(platform, params, np.radians(q_deg), math.radians(first), speed, terrain="two-slopes",
                           terrain_sizes={"length_m": length, "second_angle_deg": second})
    check = corner_impact(platform, params, climb)
    assert check is not None and check.t_s > climb.t_compression_end_s
    assert check.prediction.T == pytest.approx(check.T_before_J, rel=1e-4)
    assert check.prediction.Ta < 0.95 * check.prediction.T  # the corner takes a real share
    assert abs(check.error) <= TOLERANCE
    assert check.contacts[0] == "front_second_slope" and "front_slope" in check.contacts
