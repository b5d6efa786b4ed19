"""The measurement-noise model of the like-for-like study reproduces its stated error levels."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from admissible_energy.dynamics.simulation.noise import (STANDARD_GRAVITY, MeasurementNoise, derivative, fit_pose,
                                                         measure_manoeuvre, sampled_work, track, velocity_error_sigma)
from admissible_energy.dynamics.simulation.signals import ClimbSignals, rotate

#: The thesis's tracking precision (5.3): +-0.75 mm, and its current sensing, 180 Hz.
PUBLISHED_TRACKING_M = 0.75e-3
PUBLISHED_CURRENT_HZ = 180.0


def synthetic(duration_s: float = 1.0, dt: float = 5e-4, velocity=(0.0, 0.0), rise_m: float = 0.0,
              torque: float = 0.0, rate: float = 0.0, pitch: float = 0.0) -> ClimbSignals:
    """A body moving at a constant velocity (rising ``rise_m`` from 40 % to 70 % of the run), wheels fixed to it."""
    t = np.arange(0.0, duration_s, dt)
    n = len(t)
    z = 0.1 + velocity[1] * t + rise_m * np.clip((t / duration_s - 0.4) / 0.3, 0.0, 1.0)
    pose = np.column_stack([velocity[0] * t, z, np.full(n, pitch)])
    offsets = np.array([[-0.15, -0.05], [-0.15, -0.05], [0.15, -0.05], [0.15, -0.05]])
    wheels = pose[:, None, :2] + rotate(pose[:, 2], np.broadcast_to(offsets, (n, 4, 2)))
    zeros = np.zeros(n)
    return ClimbSignals(t=t, body_pose=pose, com=pose[:, :2].copy(), wheels=wheels,
                        wheel_torque=np.full((n, 4), torque), wheel_rate=np.full((n, 4), rate), kinetic=zeros,
                        potential=zeros, work_drive=zeros, work_servo=zeros,
                        body_points=np.array([[-0.2, 0.05], [0.2, 0.05], [0.0, -0.05]]),
                        com_in_body=np.zeros(2), mass_kg=6.797, pitch_inertia_kg_m2=0.2, t_impact_s=0.5)


def test_the_defaults_are_the_published_numbers():
    noise = MeasurementNoise()
    assert noise.tracking_sigma_m == PUBLISHED_TRACKING_M
    assert noise.current_rate_hz == PUBLISHED_CURRENT_HZ
    assert noise.frame_rate_hz == 5000.0


def test_tracked_positions_scatter_by_the_stated_precision():
    signals = synthetic()
    noise = MeasurementNoise()
    seen = track(signals, noise, np.random.default_rng(1))
    error = np.concatenate([seen.front_wheel - signals.wheels[0, 2], seen.rear_wheel - signals.wheels[0, 0]])
    # 4 x 5000 samples: the sample standard deviation is within 1.5 % of the true one (3 sigma).
    assert np.std(error) == pytest.approx(PUBLISHED_TRACKING_M, rel=0.015)
    assert abs(np.mean(error)) < 5 * PUBLISHED_TRACKING_M / math.sqrt(error.size)


def test_a_doubled_precision_is_seen():
    signals = synthetic()
    doubled = dataclasses.replace(MeasurementNoise(), tracking_sigma_m=2 * PUBLISHED_TRACKING_M)
    seen = track(signals, doubled, np.random.default_rng(1))
    assert np.std(seen.front_wheel - signals.wheels[0, 2]) == pytest.approx(2 * PUBLISHED_TRACKING_M, rel=0.02)


def test_differentiated_speed_has_the_predicted_spread_and_no_bias():
    signals = synthetic(duration_s=2.0, velocity=(1.13, 0.0))
    noise = MeasurementNoise()
    seen = track(signals, noise, np.random.default_rng(2))
    h = int(round(0.5 * noise.velocity_window_s * noise.frame_rate_hz))
    speed = derivative(seen.front_wheel[:, 0], 1.0 / noise.frame_rate_hz, noise.velocity_window_s)[h:-h]
    # Neighbouring estimates share frames: the mean is judged over independent windows only.
    assert np.mean(speed) == pytest.approx(1.13, abs=4 * velocity_error_sigma(noise) / math.sqrt(len(speed) / (2 * h)))
    assert np.std(speed) == pytest.approx(velocity_error_sigma(noise), rel=0.1)


def test_the_pose_fit_recovers_a_known_pose():
    reference = np.array([[-0.2, 0.05], [0.2, 0.05], [0.0, -0.05]])
    pose = np.array([[0.3, 0.12, 0.4], [-1.0, 0.5, -0.2]])
    seen = pose[:, None, :2] + rotate(pose[:, 2], np.broadcast_to(reference, (2, 3, 2)))
    assert np.allclose(fit_pose(reference, seen), pose, atol=1e-12)


def test_sampled_work_of_a_steady_drive_is_exact():
    signals = synthetic(torque=0.4, rate=-25.0)
    work = sampled_work(signals, MeasurementNoise(), np.random.default_rng(3), 0.1, 0.9)
    assert work == pytest.approx(4 * 0.4 * -25.0 * 0.8, rel=1e-6)


def test_sampled_work_misses_what_falls_between_samples():
    # A torque pulse 2 ms long, shorter than the 5.6 ms between 180 Hz samples: seen or missed whole.
    signals = synthetic(rate=-25.0)
    torque = signals.wheel_torque.copy()
    torque[(signals.t >= 0.5) & (signals.t < 0.502)] = 1.0
    signals = dataclasses.replace(signals, wheel_torque=torque)
    works = [sampled_work(signals, MeasurementNoise(), np.random.default_rng(s), 0.1, 0.9) for s in range(40)]
    exact = 4 * 1.0 * -25.0 * 0.002
    assert min(works, key=abs) == pytest.approx(0.0, abs=1e-9)
    assert np.mean(works) == pytest.approx(exact, rel=0.35)


def test_height_energy_is_m_g_dh():
    signals = synthetic(rise_m=0.3)
    noise = MeasurementNoise()
    m = measure_manoeuvre(signals, noise.noiseless(), np.random.default_rng(4))
    assert m.U_g_J == pytest.approx(6.797 * STANDARD_GRAVITY * 0.3, rel=1e-3)
    noisy = [measure_manoeuvre(signals, noise, np.random.default_rng(s)).U_g_J for s in range(10)]
    # The tracked COM is the fit of three points: its noise is sigma / sqrt(3) per frame, smoothed over 10 ms.
    assert np.std(noisy) < 6.797 * STANDARD_GRAVITY * PUBLISHED_TRACKING_M
    assert abs(np.mean(noisy) - m.U_g_J) < 6.797 * STANDARD_GRAVITY * PUBLISHED_TRACKING_M


def test_signals_of_a_simulated_climb_keep_its_work_and_mass(tmp_path):
    from admissible_energy.studies.validation.like_for_like import simulate_case

    case = simulate_case("thesis_default", 30.0, tmp_path)
    s = case.signals
    assert s.work_drive[-1] == pytest.approx(case.summary["W_f_run_J"], rel=1e-9)
    assert s.mass_kg == pytest.approx(6.797, rel=1e-6)
    # The body tracked without noise is the simulated body: at rest the COM from its pose
    # and the at-rest offset is MuJoCo's; later the servos' deflection moves the limbs
    # against the body, and the rigid-body COM (the thesis's) is off by millimetres.
    seen = track(s, MeasurementNoise().noiseless(), np.random.default_rng(0))
    true_com = np.column_stack([np.interp(seen.t, s.t, s.com[:, j]) for j in range(2)])
    assert np.max(np.abs(seen.com[:5] - true_com[:5])) < 1e-5
    assert np.max(np.abs(seen.com - true_com)) < 5e-3
    loaded = ClimbSignals.load(tmp_path / "thesis_default_30.npz")
    assert np.array_equal(loaded.t, s.t) and loaded.t_impact_s == s.t_impact_s
    whole = sampled_work(s, MeasurementNoise(), np.random.default_rng(0), float(s.t[0]), float(s.t[-1]))
    assert whole == pytest.approx(s.work_drive[-1], rel=0.05)
