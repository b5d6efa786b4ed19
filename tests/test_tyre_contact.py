"""The thesis's conditions: a compliant tyre whose slope contact lasts the measured ~11 ms, and
HerkuleX-class servos with a dead zone. The stiff contact stays the impact model's own check.

- The tyre's time constant is calibrated so that the neutral configuration, driven at
  1.13 m/s into 25-35 degree slopes, compresses for 11 ms (the high-speed video's contact
  until a slight rebound, 5.2); the stiff contact compresses for under 2 ms.
- With the tyre the wheels rebound a little (damping ratio 0.6), with the stiff contact
  not at all.
- The servos' dead zone lets a loaded joint sag further than the servo line alone.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from admissible_energy.dynamics.platform import Platform
from admissible_energy.dynamics.simulation import events
from admissible_energy.dynamics.simulation.climb import simulate_climb
from admissible_energy.dynamics.simulation.drive import ServoDeadband
from admissible_energy.dynamics.simulation.parameters import load_parameters, tyre_changes

NEUTRAL = np.radians([45.0, 45.0, -45.0, -45.0])
MEASURED_S = 0.011


@pytest.fixture(scope="module")
def tyre():
    params = load_parameters()
    return params.replace(**{n.replace(".", "__"): v for n, v in tyre_changes(params)})


def _compression_s(result) -> float:
    return result.t_compression_end_s - result.t_impact_s


@pytest.mark.parametrize("angle_deg", [25.0, 35.0])
@pytest.mark.parametrize("joints", ["rigid", "servo"])
def test_the_tyre_contact_lasts_the_measured_11_ms(platform: Platform, tyre, angle_deg: float, joints: str) -> None:
    result = simulate_climb(platform, tyre, NEUTRAL, math.radians(angle_deg), drive="thesis", joints=joints,
                            keep_recording=False)
    assert _compression_s(result) == pytest.approx(MEASURED_S, abs=0.0015)


def test_the_stiff_contact_is_much_shorter(platform: Platform) -> None:
    result = simulate_climb(platform, load_parameters(), NEUTRAL, math.radians(30.0), drive="thesis",
                            keep_recording=False)
    assert _compression_s(result) < 0.2 * MEASURED_S


def test_the_tyre_rebounds_slightly(platform: Platform, tyre) -> None:
    """After the compression the front wheels move back out of the slope (a rebound) with the tyre."""
    def rebound_mm(params) -> float:
        r = simulate_climb(platform, params, NEUTRAL, math.radians(30.0), 1.13)
        pen = events.slope_penetration(r.recording, math.radians(30.0), r.slope_foot_x_m, 0.045)
        k = int(np.argmin(np.abs(r.recording.t - r.t_compression_end_s)))
        window = pen[k : k + int(round(0.03 / r.timestep_s))]
        return 1e3 * float(pen[k] - window.min())

    stiff, soft = rebound_mm(load_parameters()), rebound_mm(tyre)
    assert soft > 1.0 and soft > 5.0 * stiff


def test_the_dead_zone_drops_the_drive_within_it() -> None:
    band = ServoDeadband(np.array([0.5, -0.2]), np.array([3, 1]), 0.01)
    qpos = np.array([0.0, -0.195, 0.0, 0.48])
    # Joint 1 (qpos[3]) is 0.02 from its target: commanded 0.01 closer than itself; joint 2 is inside the zone.
    assert band.command(qpos) == pytest.approx([0.49, -0.195])


def test_the_dead_zone_lets_a_loaded_servo_sag_further(platform: Platform) -> None:
    params = load_parameters()
    with_zone = simulate_climb(platform, params, NEUTRAL, math.radians(30.0), 1.13, joints="servo",
                               keep_recording=False)
    without = simulate_climb(platform, params.replace(servo__deadband_rad=0.0), NEUTRAL, math.radians(30.0), 1.13,
                             joints="servo", keep_recording=False)
    sag = np.abs(np.array(with_zone.prediction.q_deg) - np.degrees(NEUTRAL))
    sag0 = np.abs(np.array(without.prediction.q_deg) - np.degrees(NEUTRAL))
    assert sag.sum() > sag0.sum()
