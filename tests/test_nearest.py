"""The optimum nearest a reference configuration: a point of the optimal set, verified,
no farther from the reference than the solver's own optimum."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from admissible_energy.dynamics.indicators import evaluate
from admissible_energy.optim.nearest import OPTIMAL_TOLERANCE_J, nearest_optimum
from admissible_energy.dynamics.platform import JOINTS
from admissible_energy.optim.solve import optimise, reference_constraints

THETA = math.radians(40.0)


@pytest.fixture(scope="module")
def minimum(platform):
    return optimise(platform, "min", THETA)


def test_unique_maximum_is_its_own_nearest_point(platform) -> None:
    best = optimise(platform, "max", THETA)
    reference = best.q_rad + np.radians([-10.0, -5.0, 5.0, -5.0])
    near = nearest_optimum(platform, best, reference)
    assert np.max(np.abs(near.q_rad - best.q_rad)) < 1e-5
    assert near.value_J == pytest.approx(best.value_J, abs=2 * OPTIMAL_TOLERANCE_J)


def test_nearest_minimiser_is_optimal_feasible_and_closer(platform, minimum) -> None:
    """The minimum is a 3-D set: from a reference elsewhere on it the nearest point is much
    closer than the solver's point, and still optimal by the impact QP and feasible."""
    reference = np.radians([30.0, 60.0, -60.0, -60.0])
    near = nearest_optimum(platform, minimum, reference)
    own = float(np.max(np.abs(minimum.q_rad - reference)))
    assert near.largest_difference_rad < own
    assert near.largest_difference_rad == pytest.approx(float(np.max(np.abs(near.q_rad - reference))))
    again = evaluate(platform, near.q_rad, THETA)
    assert again.Ta == pytest.approx(minimum.value_J, abs=2 * OPTIMAL_TOLERANCE_J)
    assert min(reference_constraints(platform, near.q_rad, THETA).values()) >= -1e-6
    normal_energy = 0.5 * platform.lumped_mass_kg() * (again.speed_m_s * math.sin(THETA)) ** 2
    assert again.Tc == pytest.approx(normal_energy, abs=1e-5)


def test_reference_on_the_set_is_returned(platform, minimum) -> None:
    near = nearest_optimum(platform, minimum, minimum.q_rad)
    assert near.largest_difference_rad < 1e-6


def test_bad_reference_is_an_input_error(platform, minimum) -> None:
    from admissible_energy.dynamics.errors import InputError

    with pytest.raises(InputError, match="joint angles"):
        nearest_optimum(platform, minimum, [0.1, 0.2, 0.3])
    with pytest.raises(InputError, match="finite"):
        nearest_optimum(platform, minimum, [0.1, math.nan, 0.3, 0.4])


def _euclidean_nearest(platform, minimum, reference: np.ndarray) -> np.ndarray:
    """The point of the minimiser set nearest ``reference`` in the Euclidean sense, by an
    independent IPOPT solve of min ||q - q_ref||^2 over the same constraints."""
    import casadi as ca

    from admissible_energy.dynamics.platform import JOINTS
    from admissible_energy.dynamics.symbolic_indicators import GROUND_CONTACTS
    from admissible_energy.optim.nlp import build_nlp
    from admissible_energy.optim.solve import nlp_parameters

    active = tuple(name in minimum.indicators.active_contacts for name in GROUND_CONTACTS)
    nlp = build_nlp("Ta", active, len(platform.outline_m), False, platform.convention)
    q = ca.SX.sym("q", 4)
    value, g = nlp.evaluate(q, nlp_parameters(platform, THETA, platform.speed_m_s, -1.0))
    solver = ca.nlpsol("euclidean", "ipopt", {"x": q, "f": ca.sumsqr(q - ca.DM(reference)),
                                              "g": ca.vertcat(minimum.value_J + 1e-6 - value, g)},
                       {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes", "ipopt.tol": 1e-10})
    bounds = [[platform.joint_limits_rad[j][k] for j in JOINTS] for k in (0, 1)]
    out = solver(x0=minimum.q_rad, lbx=bounds[0], ubx=bounds[1], lbg=0.0, ubg=np.inf)
    assert solver.stats()["success"]
    return np.array(out["x"]).ravel()


@pytest.mark.parametrize("reference_deg", [(20.5, 72.0, -72.0, -62.0), (30.0, 60.0, -60.0, -60.0),
                                           (12.2, 63.7, -63.7, -53.7)],
                         ids=["published minimum", "reference above", "reference below"])
def test_nearest_is_nearest_in_the_largest_joint_difference(platform, minimum, reference_deg) -> None:
    """From references on either side of the set: every joint not on a limit moves by the
    same amount (a vertex of the box of that half-width touches the set), no more than the
    largest difference of the Euclidean nearest point; the point is optimal."""
    reference = np.radians(reference_deg)
    near = nearest_optimum(platform, minimum, reference)
    limits = np.array([platform.joint_limits_rad[j] for j in JOINTS])
    free = np.min(np.abs(near.q_rad[:, None] - limits), axis=1) > 1e-6
    assert free.sum() >= 3
    np.testing.assert_allclose(np.abs(near.q_rad - reference)[free], near.largest_difference_rad, rtol=1e-3)
    euclidean = _euclidean_nearest(platform, minimum, reference)
    assert near.largest_difference_rad <= float(np.max(np.abs(euclidean - reference))) + 1e-9
    again = evaluate(platform, near.q_rad, THETA)
    assert again.Ta == pytest.approx(minimum.value_J, abs=2 * OPTIMAL_TOLERANCE_J)
    assert near.indicators.Ta == near.value_J == pytest.approx(again.Ta, abs=1e-12)
    np.testing.assert_array_equal(near.reference_rad, reference)


def test_published_minimum_is_nearer_in_every_joint_than_the_euclidean_point(platform, minimum) -> None:
    """Table 5.1's minimum: the Euclidean nearest point moves one joint far more than the
    others, so its largest difference exceeds the smallest achievable by over half a degree."""
    reference = np.radians([20.5, 72.0, -72.0, -62.0])
    near = nearest_optimum(platform, minimum, reference)
    euclidean = _euclidean_nearest(platform, minimum, reference)
    assert near.largest_difference_rad < float(np.max(np.abs(euclidean - reference))) - math.radians(0.5)


def test_a_3d_optimum_is_refused(platform, minimum) -> None:
    # One result type serves both models: the planar set's search must tell a 3-D optimum apart.
    from admissible_energy.dynamics.errors import InputError
    from admissible_energy.dynamics.robot.terrain import Terrain

    spatial = dataclasses.replace(minimum, terrain=Terrain(THETA))
    with pytest.raises(InputError, match="got a 3-D optimum"):
        nearest_optimum(platform, spatial, minimum.q_rad)
