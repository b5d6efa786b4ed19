"""Per-wheel contact impulses of a simulated impact against the impact model's (dynamics/impact.py).

Coasting with rigid joints, each wheel's normal contact force integrated from impact to
the instant the front wheels stop approaching the slope (static load taken off) is the
impact model's impulse for that wheel, up to what the finite contact adds: over the
compression's duration dt the robot's weight moves from the ground onto the slope, an
impulse of at most ``m g dt`` shared by a pair of wheels. The tolerance below is that,
plus 1 % for the step the compression is resolved in; it shrinks with a stiffer contact
(second test). Friction at the slope changes the normal impulse by well under 1 %
(third test): the ~9 % excess once put down to friction was the last step of the window,
which overshoots into the rebound (fourth test).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from admissible_energy.dynamics.platform import Platform
from admissible_energy.dynamics.simulation import events
from admissible_energy.dynamics.simulation.climb import simulate_climb
from admissible_energy.dynamics.simulation.parameters import load_parameters

SPEED = 1.13
MASS_KG = 6.797
GRAVITY = 9.81
#: Configuration (deg) and slope (deg): rear contact active (15, 25 deg) and lifting (35-55 deg).
CASES = [
    ((45.0, 45.0, -45.0, -45.0), 15.0),
    ((45.0, 45.0, -45.0, -45.0), 45.0),
    ((85.0, 70.0, -16.0, 7.7), 25.0),
    ((85.0, 70.0, -16.0, 7.7), 40.0),
    ((20.5, 72.0, -72.0, -62.0), 35.0),
    ((60.0, 30.0, -40.0, -20.0), 55.0),
]
WHEEL_CONTACTS = {"front_left_slope": "front_slope", "front_right_slope": "front_slope",
                  "rear_left_ground": "rear_ground", "rear_right_ground": "rear_ground"}


def _climbs(platform: Platform, params, friction: float | None):
    return [simulate_climb(platform, params, np.radians(q), math.radians(a), SPEED, slope_friction=friction,
                           keep_recording=False) for q, a in CASES]


def _worst_excess(results) -> float:
    """Largest |simulated - predicted| per-wheel impulse over the tolerance of the module docstring."""
    worst = 0.0
    for r in results:
        duration = r.t_compression_end_s - r.t_impact_s + r.timestep_s
        for wheel, contact in WHEEL_CONTACTS.items():
            predicted = r.prediction.impulses_Ns[contact]
            tolerance = 0.5 * MASS_KG * GRAVITY * duration + 0.01 * predicted
            worst = max(worst, abs(r.impulses_Ns[wheel] - predicted) / tolerance)
    return worst


@pytest.fixture(scope="module")
def frictionless(platform: Platform):
    return _climbs(platform, load_parameters(), 0.0)


def test_frictionless_per_wheel_impulses_are_the_impact_models(frictionless) -> None:
    assert _worst_excess(frictionless) <= 1.0
    for r in frictionless:
        # Left and right wheels alike; the slope impulse above the predicted (the weight it takes over).
        assert r.impulses_Ns["front_left_slope"] == pytest.approx(r.impulses_Ns["front_right_slope"], rel=1e-6)
        assert r.impulses_Ns["front_left_slope"] >= r.prediction.impulses_Ns["front_slope"]


def test_a_stiffer_contact_brings_them_closer(platform: Platform) -> None:
    stiff = load_parameters().replace(contact__time_constant_s=0.0005, integrator__timestep_s=0.000125)
    for r in _climbs(platform, stiff, 0.0):
        for wheel, contact in WHEEL_CONTACTS.items():
            predicted = r.prediction.impulses_Ns[contact]
            assert abs(r.impulses_Ns[wheel] - predicted) <= 0.015 * max(predicted, 0.5), (r.angle_deg, wheel)


def test_friction_hardly_changes_the_normal_impulse(platform: Platform, frictionless) -> None:
    with_friction = _climbs(platform, load_parameters(), None)
    for a, b in zip(frictionless, with_friction):
        ratio = b.impulses_Ns["front_left_slope"] / a.impulses_Ns["front_left_slope"]
        assert abs(ratio - 1.0) < 0.005, (a.q_deg, a.angle_deg, ratio)


def test_the_zero_velocity_fraction_of_the_deepest_step() -> None:
    # Penetration rising 2, then 1 per step, then falling 3: the velocity (1 -> -3) is zero a quarter into the step.
    penetration = np.array([0.0, 2.0, 3.0, 0.0])
    assert events.zero_velocity_fraction(penetration, 2) == pytest.approx(0.25)
    forces = np.zeros((4, 4, 2))
    forces[1:, 0, 1] = [10.0, 20.0, 5.0]
    impulse = events.impulses(forces, 1, 2, 0.5, 0.25)
    assert impulse["rear_left_slope"] == pytest.approx(0.5 * (10.0 + 0.25 * 20.0))
