"""The Pinocchio reference reproduces the CasADi model's contact pose, world points and contact rows.

Both are evaluated at random joint configurations within the joint limits of random
platforms (link lengths, COM positions, wheel radii, body COM and outline), restricted
to configurations whose contact pose is upright with the front wheel ahead of the rear
one by more than the sum of the radii, as the optimiser requires.
"""

from __future__ import annotations

import dataclasses
import functools
import math

import casadi as ca
import numpy as np
import pytest

from admissible_energy.dynamics import model
from admissible_energy.dynamics.errors import PoseError
from admissible_energy.dynamics.platform import JOINTS, LIMBS, PARAMETER_NAMES, Platform, load_platform
from admissible_energy.dynamics.reference import PinocchioReference, reference_for

from conftest import random_links_and_com

SEED = 20240918
N_PLATFORMS = 6
N_POSES = 8
ATOL = 1e-9
RADIUS_RANGE_M = (0.03, 0.06)
MAX_DRAWS = 10_000


@dataclasses.dataclass(frozen=True)
class Case:
    """A platform, joint angles ``[RE, RS, FS, FE]`` (rad) and a slope angle (rad)."""

    platform: Platform
    q: np.ndarray
    theta: float


def _random_platform(rng: np.random.Generator, base: Platform) -> Platform:
    """Base platform with random links (COMs scaled along), radii, body COM and outline."""
    changes: dict[str, object] = dict(random_links_and_com(rng, base))
    for limb in LIMBS:
        radius = rng.uniform(*RADIUS_RANGE_M)
        changes[f"{limb}.wheel.radius_m"] = radius
        # The same wheel scaled: its spin inertia with the radius squared (below m r^2 as before).
        scale = (radius / base.parameters[f"{limb}.wheel.radius_m"]) ** 2
        changes[f"{limb}.wheel.inertia_kg_m2"] = base.parameters[f"{limb}.wheel.inertia_kg_m2"] * scale
    changes["outline_m"] = base.outline_m * rng.uniform(0.8, 1.2, 2) + rng.uniform(-0.02, 0.02, 2)
    return base.replace(**changes)


@functools.lru_cache(maxsize=N_PLATFORMS + 1)
def _casadi_functions(outline: tuple[tuple[float, float], ...]) -> tuple[ca.Function, ca.Function, list[str]]:
    """CasADi contact pose, world points (by name) and contact rows, for one outline."""
    q = ca.SX.sym("q", 4)
    p = ca.SX.sym("p", len(PARAMETER_NAMES))
    g = ca.SX.sym("g", model.N_COORDS)
    theta = ca.SX.sym("theta")
    points = model.world_points(q, p, list(outline))
    names = sorted(points)
    pose_points = ca.Function("pose_points", [q, p], [model.contact_pose(q, p), *(points[n] for n in names)])
    rows = ca.Function("rows", [g, p, theta], [model.contact_rows(g, p, theta)])
    return pose_points, rows, names


def _casadi_pose_points(platform: Platform, q: np.ndarray) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """CasADi contact pose (9,) and world points, each (2,), at joint angles q."""
    pose_points, _, names = _casadi_functions(_outline(platform))
    g, *values = (np.array(v, dtype=float).ravel() for v in pose_points(q, platform.vector()))
    return g, dict(zip(names, values))


def _outline(platform: Platform) -> tuple[tuple[float, float], ...]:
    return tuple((float(x), float(z)) for x, z in platform.outline_m)


def _admissible(platform: Platform, q: np.ndarray) -> bool:
    """Contact pose defined, upright, front wheel ahead by more than the sum of the radii."""
    g, points = _casadi_pose_points(platform, q)
    radii = platform.parameters["rear.wheel.radius_m"] + platform.parameters["front.wheel.radius_m"]
    gap = points["front_wheel"][0] - points["rear_wheel"][0]
    return bool(np.all(np.isfinite(g)) and abs(g[2]) < math.pi / 2 and gap > radii)


def _random_joints(rng: np.random.Generator, platform: Platform) -> np.ndarray:
    """Joint angles within the limits at which the contact pose is admissible."""
    for _ in range(MAX_DRAWS):
        q = np.array([rng.uniform(*platform.joint_limits_rad[j]) for j in JOINTS])
        if _admissible(platform, q):
            return q
    raise AssertionError("no admissible joint configuration drawn")


def _cases() -> list[Case]:
    rng = np.random.default_rng(SEED)
    base = load_platform()
    cases = []
    for _ in range(N_PLATFORMS):
        platform = _random_platform(rng, base)
        for _ in range(N_POSES):
            cases.append(Case(platform, _random_joints(rng, platform), rng.uniform(0.05, 1.5)))
    return cases


CASES = _cases()


def _ids() -> list[str]:
    return [f"platform{i // N_POSES}-pose{i % N_POSES}" for i in range(len(CASES))]


@pytest.mark.parametrize("case", CASES, ids=_ids())
def test_contact_pose(case: Case) -> None:
    """Contact pose equals the CasADi model's; both wheel centres rest at their radius."""
    reference = reference_for(case.platform)
    g = reference.contact_pose(case.q)
    g_casadi, _ = _casadi_pose_points(case.platform, case.q)
    assert g.shape == (model.N_COORDS,)
    assert np.abs(g - g_casadi).max() < ATOL
    points = reference.world_points(case.q)
    for limb in LIMBS:
        assert points[f"{limb}_wheel"][1] == pytest.approx(case.platform.parameters[f"{limb}.wheel.radius_m"], abs=ATOL)


@pytest.mark.parametrize("case", CASES, ids=_ids())
def test_world_points(case: Case) -> None:
    """Every named world point equals the CasADi model's."""
    points = reference_for(case.platform).world_points(case.q)
    _, points_casadi = _casadi_pose_points(case.platform, case.q)
    corners = [f"corner_{i}" for i in range(len(case.platform.outline_m))]
    joints = [f"{limb}_{kind}" for limb in LIMBS for kind in ("shoulder", "elbow", "wheel")]
    assert sorted(points) == sorted([*joints, "vehicle_com", *corners])
    for name, value in points.items():
        assert value.shape == (2,)
        assert np.abs(value - points_casadi[name]).max() < ATOL, name


@pytest.mark.parametrize("case", CASES, ids=_ids())
def test_contact_rows(case: Case) -> None:
    """Contact rows at the contact pose equal the CasADi model's."""
    reference = reference_for(case.platform)
    g = reference.contact_pose(case.q)
    _, rows, _ = _casadi_functions(_outline(case.platform))
    expected = np.array(rows(g, case.platform.vector(), case.theta), dtype=float)
    actual = reference.contact_rows(g, case.theta)
    assert actual.shape == (len(model.CONTACTS), model.N_COORDS)
    assert np.abs(actual - expected).max() < ATOL


@pytest.mark.parametrize("case", CASES[::3], ids=_ids()[::3])
def test_one_pass_impact_data_is_the_separate_methods(case: Case) -> None:
    """impact_data (one Pinocchio pass unpitched at the origin, carried by the base's rotation)
    equals contact_pose, mass_matrix, contact_rows and world_points made each on its own pass at
    the pitched pose: a sign error in the rotation or a wrong joint slot turns it red."""
    reference = reference_for(case.platform)
    g, M, A, points = reference.impact_data(case.q, case.theta)
    g_alone = reference.contact_pose(case.q)
    assert np.abs(g - g_alone).max() < 1e-12
    assert np.abs(M - reference.mass_matrix(g_alone)).max() < 1e-12
    assert np.abs(A - reference.contact_rows(g_alone, case.theta)).max() < 1e-12
    alone = reference.world_points(case.q)
    assert sorted(points) == sorted(alone)
    assert max(np.abs(points[n] - alone[n]).max() for n in alone) < 1e-12
    assert abs(g[2]) > 1e-4  # a pitched pose: the rotation is exercised (a sign error moves points by ~1e-5 m)


def test_mass_matrix_symmetric_positive_definite() -> None:
    """The planar mass matrix is symmetric and positive definite."""
    case = CASES[0]
    M = reference_for(case.platform).mass_matrix(reference_for(case.platform).contact_pose(case.q))
    assert M.shape == (model.N_COORDS, model.N_COORDS)
    assert np.array_equal(M, M.T)
    assert np.linalg.eigvalsh(M).min() > 0.0


def test_reference_cache() -> None:
    """Equal platforms share one reference; a changed parameter, outline or track builds another."""
    platform = load_platform()
    reference = reference_for(platform)
    assert isinstance(reference, PinocchioReference)
    assert reference_for(load_platform()) is reference
    changed = [
        platform.replace(**{"rear.upper.mass_kg": platform.parameters["rear.upper.mass_kg"] + 1e-6}),
        platform.replace(outline_m=platform.outline_m * 1.01),
        platform.replace(track_width_m=platform.track_width_m * 1.01),
    ]
    assert all(reference_for(other) is not reference for other in changed)


def test_undefined_contact_pose() -> None:
    """Wheel centres closer than the radius difference have no contact pose."""
    platform = load_platform().replace(**{"front.wheel.radius_m": 2.0})
    with pytest.raises(PoseError):
        reference_for(platform).contact_pose(np.zeros(4))
