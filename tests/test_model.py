"""The CasADi planar model: mass matrix, invariance to the body's x position, contact
pose and contact rows."""

from __future__ import annotations

import math
from typing import Any, Callable

import casadi as ca
import numpy as np
import pytest

from admissible_energy.dynamics import model
from admissible_energy.dynamics.indicators import indicators_from_data
from admissible_energy.dynamics.platform import Platform

N_RANDOM_POSES = 30
X_SHIFTS_M = (-3.7, 0.25, 41.0)


def _random_coordinates(rng: np.random.Generator, platform: Platform) -> np.ndarray:
    """Arbitrary coordinates: any body pose, joints within their limits, any spins."""
    lo = [platform.joint_limits_rad[j][0] for j in ("RE", "RS", "FS", "FE")]
    hi = [platform.joint_limits_rad[j][1] for j in ("RE", "RS", "FS", "FE")]
    return np.concatenate([rng.uniform(-1.0, 1.0, 2), rng.uniform(-math.pi, math.pi, 1),
                           rng.uniform(lo, hi), rng.uniform(-10.0, 10.0, 2)])


def _evaluate(fn: ca.Function, *args: object) -> np.ndarray:
    return np.array(fn(*args), dtype=float)


@pytest.fixture(scope="module")
def random_coordinates(platform: Platform) -> list[np.ndarray]:
    """Random coordinates shared by the tests of this module."""
    rng = np.random.default_rng(7)
    return [_random_coordinates(rng, platform) for _ in range(N_RANDOM_POSES)]


def test_mass_matrix_symmetric_positive_definite(platform: Platform, model_functions_of_g: tuple,
                                                 random_coordinates: list[np.ndarray]) -> None:
    """M(g) is symmetric positive definite at random coordinates."""
    M_fn, _ = model_functions_of_g
    for g in random_coordinates:
        M = _evaluate(M_fn, g, platform.vector())
        assert M.shape == (model.N_COORDS, model.N_COORDS)
        assert np.allclose(M, M.T, rtol=0.0, atol=1e-14 * np.abs(M).max())
        assert np.linalg.eigvalsh(0.5 * (M + M.T)).min() > 0.0


def test_mass_matrix_at_contact_poses(vehicle_cases: list) -> None:
    """The mass matrix of every reference case is symmetric positive definite."""
    for case in vehicle_cases:
        assert np.allclose(case.M, case.M.T, rtol=0.0, atol=1e-14 * np.abs(case.M).max())
        assert np.linalg.eigvalsh(case.M).min() > 0.0


def test_mass_matrix_total_mass(platform: Platform, model_functions_of_g: tuple,
                                random_coordinates: list[np.ndarray]) -> None:
    """The translational block of M is the total mass times the identity."""
    M_fn, _ = model_functions_of_g
    for g in random_coordinates[:5]:
        M = _evaluate(M_fn, g, platform.vector())
        assert np.allclose(M[:2, :2], platform.lumped_mass_kg() * np.eye(2), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("dx", X_SHIFTS_M)
def test_independent_of_body_x(platform: Platform, model_functions_of_g: tuple,
                               random_coordinates: list[np.ndarray], dx: float) -> None:
    """Shifting the body along x changes neither M nor the contact rows."""
    M_fn, A_fn = model_functions_of_g
    p = platform.vector()
    for g in random_coordinates[:10]:
        shifted = g + dx * np.eye(model.N_COORDS)[0]
        assert np.allclose(_evaluate(M_fn, shifted, p), _evaluate(M_fn, g, p), rtol=1e-13, atol=1e-13)
        assert np.allclose(_evaluate(A_fn, shifted, p, 0.4), _evaluate(A_fn, g, p, 0.4), rtol=1e-13, atol=1e-13)


@pytest.mark.parametrize("dx", X_SHIFTS_M)
def test_indicators_independent_of_body_x(platform: Platform, model_functions_of_g: tuple,
                                          vehicle_cases: list, dx: float) -> None:
    """Indicators computed at a pose shifted along x equal those at the contact pose."""
    M_fn, A_fn = model_functions_of_g
    p, mass = platform.vector(), platform.lumped_mass_kg()
    for case in vehicle_cases[:8]:
        g = case.g + dx * np.eye(model.N_COORDS)[0]
        com = case.com + np.array([dx, 0.0])
        M, A = _evaluate(M_fn, g, p), _evaluate(A_fn, g, p, case.theta)
        shifted, _, _ = indicators_from_data(M, A, case.v1, g, com, case.theta, mass)
        reference, _, _ = indicators_from_data(case.M, case.A, case.v1, case.g, case.com, case.theta, mass)
        for key, value in reference.items():
            assert shifted[key] == pytest.approx(value, rel=1e-9, abs=1e-12), key


def test_contact_pose_wheels_at_radius(platform: Platform, vehicle_cases: list) -> None:
    """At the contact pose both wheel centres sit at their radius; x and spins are zero."""
    radii = np.array([platform.parameters["rear.wheel.radius_m"], platform.parameters["front.wheel.radius_m"]])
    for case in vehicle_cases:
        assert np.allclose(case.wheels[1], radii, rtol=0.0, atol=1e-12)
        assert case.g[0] == 0.0 and case.g[7] == 0.0 and case.g[8] == 0.0
        assert np.array_equal(case.g[3:7], case.q)
        assert case.wheels[0, 1] > case.wheels[0, 0]


@pytest.mark.parametrize(("rear_radius", "front_radius"), [(0.03, 0.06), (0.06, 0.035)])
def test_contact_pose_unequal_radii(platform: Platform, make_vehicle_case: Callable[..., Any], vehicle_cases: list,
                                    rear_radius: float, front_radius: float) -> None:
    """With unequal wheels the body pitches so that each centre is at its own radius."""
    # Each wheel scaled, its spin inertia with the radius squared (below m r^2 as before).
    radii = {"rear": rear_radius, "front": front_radius}
    other = platform.replace(**{f"{limb}.wheel.{field}": value for limb, radius in radii.items() for field, value in (
        ("radius_m", radius),
        ("inertia_kg_m2", platform.parameters[f"{limb}.wheel.inertia_kg_m2"]
         * (radius / platform.parameters[f"{limb}.wheel.radius_m"]) ** 2))})
    for case in vehicle_cases[:8]:
        data = make_vehicle_case(other, case.q, case.theta)
        assert np.allclose(data.wheels[1], [rear_radius, front_radius], rtol=0.0, atol=1e-12)


def test_spin_not_in_contact_rows(platform: Platform, model_functions_of_g: tuple,
                                  random_coordinates: list[np.ndarray]) -> None:
    """Wheel spin rates have no column in the contact rows, and spin angles change nothing."""
    M_fn, A_fn = model_functions_of_g
    p = platform.vector()
    for g in random_coordinates[:10]:
        A = _evaluate(A_fn, g, p, 0.6)
        assert np.all(A[:, list(model.SPIN_COORDS)] == 0.0)
        spun = g.copy()
        spun[list(model.SPIN_COORDS)] += (1.3, -2.9)
        assert np.allclose(_evaluate(A_fn, spun, p, 0.6), A, rtol=1e-13, atol=1e-13)
        assert np.allclose(_evaluate(M_fn, spun, p), _evaluate(M_fn, g, p), rtol=1e-13, atol=1e-13)


def test_contact_rows_are_normal_velocities(platform: Platform, vehicle_cases: list) -> None:
    """Before impact (body at v along x, joints still) the slope row gives -v sin(theta) and
    the ground rows give zero."""
    for case in vehicle_cases:
        normal = case.A @ case.v1
        assert normal[0] == pytest.approx(-platform.speed_m_s * math.sin(case.theta), rel=1e-12)
        assert np.allclose(normal[1:], 0.0, atol=1e-12)


@pytest.mark.parametrize("rolling", [True, False], ids=["rolling", "not rolling"])
def test_pre_impact_energy_closed_form(platform: Platform, vehicle_cases: list, rolling: bool) -> None:
    """Before impact every part translates at the approach speed and the wheels spin at
    v / r when rolling: T = 1/2 m v^2 + sum over the four wheels of 1/2 I (v / r)^2, and
    no spin energy at all when not rolling."""
    from admissible_energy.dynamics.indicators import evaluate

    p = platform.replace(wheels_rolling=rolling)
    v = p.speed_m_s
    spin = sum(2 * 0.5 * p.parameters[f"{limb}.wheel.inertia_kg_m2"] * (v / p.parameters[f"{limb}.wheel.radius_m"]) ** 2
               for limb in ("rear", "front"))
    for case in vehicle_cases[:6]:
        ind = evaluate(p, case.q, case.theta)
        assert ind.T == pytest.approx(0.5 * p.lumped_mass_kg() * v**2 + (spin if rolling else 0.0), rel=1e-12)
        expected_spins = [-v / p.parameters[f"{limb}.wheel.radius_m"] if rolling else 0.0 for limb in ("rear", "front")]
        assert ind.v1[7:] == pytest.approx(expected_spins, abs=1e-15)
