"""The height energy of a simulated climb is measured at its true highest point.

A coasting climb that ends on kinetic energy alone (below 0.5 % of the energy at impact)
ends while the robot is still rolling up: the thesis's minimum-T_a configuration at 25
degrees then stops 0.3 mm short of its top, U_g 0.4 % low. The stop rule also asks that
the centre of mass has reached no new height for ``REST_WINDOW_S``; these tests compare
it with the old rule (``REST_WINDOW_S = 0``) and with a run that only stops once the
robot has rolled back down.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from admissible_energy.dynamics.platform import Platform
from admissible_energy.dynamics.simulation import stop
from admissible_energy.dynamics.simulation.climb import simulate_climb
from admissible_energy.dynamics.simulation.parameters import load_parameters

THESIS_MIN = np.radians([20.5, 72.0, -72.0, -62.0])
ANGLE = math.radians(25.0)
SPEED = 1.131


@pytest.fixture(scope="module")
def params():
    return load_parameters()


def _climb(platform: Platform, params, drive: str = "coast", angle: float = ANGLE):
    return simulate_climb(platform, params, THESIS_MIN, angle, SPEED, drive)


def test_u_g_is_the_maximum_of_the_height_series_and_above_the_old_rule(platform: Platform, params,
                                                                         monkeypatch) -> None:
    new = _climb(platform, params)
    monkeypatch.setattr(stop, "REST_WINDOW_S", 0.0)
    old = _climb(platform, params)
    # The old rule stopped short: a top reached later, and a lower one.
    assert new.t_top_s > old.t_top_s + 0.01
    assert new.U_g_J > old.U_g_J * 1.002
    rec = new.recording
    assert new.height_gain_m == pytest.approx(float(rec.com[:, 2].max() - rec.com[0, 2]), rel=1e-12)
    # U_g = m g dh, with the same m g as the old run's.
    assert new.U_g_J == pytest.approx(old.U_g_J / old.height_gain_m * new.height_gain_m, rel=1e-12)
    # After the top the robot rolls back: the last recorded height is below the top.
    assert rec.com[-1, 2] < rec.com[:, 2].max()


def test_a_run_continued_until_it_rolls_back_finds_no_higher_point(platform: Platform, params,
                                                                    monkeypatch) -> None:
    new = _climb(platform, params)
    # Never at rest: the run ends only once the robot has fallen back 1 mm while receding.
    monkeypatch.setattr(stop, "REST_FRACTION", -1.0)
    longer = _climb(platform, params)
    assert new.U_g_J == pytest.approx(longer.U_g_J, rel=1e-9)
    assert new.t_top_s == pytest.approx(longer.t_top_s, abs=1e-12)


def test_the_thesis_protocol_ends_past_its_top(platform: Platform, params, monkeypatch) -> None:
    """Driven, the run ends after the drive's stop, past the highest point, which the old rule cut short."""
    new = _climb(platform, params, "thesis", math.radians(40.0))
    assert new.status == "ok"
    monkeypatch.setattr(stop, "REST_WINDOW_S", 0.0)
    old = _climb(platform, params, "thesis", math.radians(40.0))
    assert new.U_g_J > old.U_g_J * 1.0001
