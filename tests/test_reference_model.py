"""The Pinocchio model put together from a template equals the one parsed from the URDF.

:func:`dynamics.reference_model.platform_model` copies a model parsed once and puts a
platform's numbers in it; here it is compared with :func:`parsed_model` (the platform's
own URDF, parsed) on platforms whose every parameter, track width, outline and joint
limits are random: the model's numbers, and what the reference computes from them (mass
matrix, wheel Jacobians, contact pose, world points, centre of mass) at random
configurations, to 1e-12.
"""

from __future__ import annotations

import concurrent.futures
import dataclasses
import math

import numpy as np
import pinocchio as pin
import pytest

from admissible_energy.dynamics.errors import PlatformError, PoseError
from admissible_energy.dynamics.platform import JOINTS, PARAMETER_NAMES, Platform, load_platform
from admissible_energy.dynamics.reference import PinocchioReference, reference_for
from admissible_energy.dynamics.reference_model import parsed_model, platform_model

SEED = 20261220
N_PLATFORMS = 6
N_POSES = 6
TOL = 1e-12
MAX_DRAWS = 1000


def _random_platform(rng: np.random.Generator, base: Platform) -> Platform:
    """A platform that passes the checks, drawn by :func:`_draw` (redrawn until it does)."""
    for _ in range(MAX_DRAWS):
        try:
            return _draw(rng, base)
        except PlatformError:
            continue
    raise AssertionError(f"no random platform passed the checks in {MAX_DRAWS} draws")


def _draw(rng: np.random.Generator, base: Platform) -> Platform:
    """Every parameter scaled by its own random factor; random track, outline and limits."""
    changes: dict[str, object] = {name: base.parameters[name] * rng.uniform(0.7, 1.3) for name in PARAMETER_NAMES}
    changes["track_width_m"] = base.track_width_m * rng.uniform(0.7, 1.3)
    changes["outline_m"] = base.outline_m * rng.uniform(0.8, 1.2, 2) + rng.uniform(-0.02, 0.02, 2)
    changes["joint_limits_rad"] = {
        j: (lo - rng.uniform(0.0, 0.2), hi + rng.uniform(0.0, 0.2)) for j, (lo, hi) in base.joint_limits_rad.items()
    }
    # The platform's checks want the total mass to be the sum of the parts.
    parameters = {name: changes[name] for name in PARAMETER_NAMES}
    changes["total_mass_kg"] = dataclasses.replace(base, parameters=parameters).lumped_mass_kg()
    return base.replace(**changes)


@pytest.fixture(scope="module")
def platforms() -> list[Platform]:
    rng = np.random.default_rng(SEED)
    base = load_platform()
    return [_random_platform(rng, base) for _ in range(N_PLATFORMS)]


def _assert_same_model(built: pin.Model, parsed: pin.Model) -> None:
    """Same tree, joint placements, inertias, limits and frames, to :data:`TOL`."""
    assert list(built.names) == list(parsed.names)
    for i in range(parsed.njoints):
        assert np.allclose(built.jointPlacements[i].homogeneous, parsed.jointPlacements[i].homogeneous,
                           rtol=0.0, atol=TOL), parsed.names[i]
        assert np.allclose(built.inertias[i].toDynamicParameters(), parsed.inertias[i].toDynamicParameters(),
                           rtol=0.0, atol=TOL), parsed.names[i]
    assert np.array_equal(built.lowerPositionLimit, parsed.lowerPositionLimit)
    assert np.array_equal(built.upperPositionLimit, parsed.upperPositionLimit)
    assert [f.name for f in built.frames] == [f.name for f in parsed.frames]
    for fb, fp in zip(built.frames, parsed.frames):
        assert fb.parentJoint == fp.parentJoint
        assert np.allclose(fb.placement.homogeneous, fp.placement.homogeneous, rtol=0.0, atol=TOL), fp.name
        assert np.allclose(fb.inertia.toDynamicParameters(), fp.inertia.toDynamicParameters(), rtol=0.0, atol=TOL)


def _random_joints(rng: np.random.Generator, platform: Platform) -> np.ndarray:
    return np.array([rng.uniform(*platform.joint_limits_rad[j]) for j in JOINTS])


def _assert_same_results(built: PinocchioReference, parsed: PinocchioReference, rng: np.random.Generator,
                         platform: Platform) -> None:
    """Mass matrix, wheel Jacobians, centre of mass at random g; contact data at random joints."""
    for _ in range(N_POSES):
        g = rng.uniform(-math.pi, math.pi, 9)
        assert np.allclose(built.mass_matrix(g), parsed.mass_matrix(g), rtol=0.0, atol=TOL)
        jb, jp = built.wheel_jacobians(g), parsed.wheel_jacobians(g)
        for limb in jp:
            assert np.allclose(jb[limb], jp[limb], rtol=0.0, atol=TOL)
        pb, pp = built.world_points_at(g), parsed.world_points_at(g)
        for name in pp:
            assert np.allclose(pb[name], pp[name], rtol=0.0, atol=TOL), name
        q, theta = _random_joints(rng, platform), rng.uniform(0.05, 1.5)
        try:
            expected = parsed.impact_data(q, theta)
        except PoseError:
            with pytest.raises(PoseError):
                built.impact_data(q, theta)
            continue
        got = built.impact_data(q, theta)
        for a, b in zip(got[:3], expected[:3]):
            assert np.allclose(a, b, rtol=0.0, atol=TOL)
        for name in expected[3]:
            assert np.allclose(got[3][name], expected[3][name], rtol=0.0, atol=TOL), name


def test_the_model_equals_the_parsed_one(platforms: list[Platform]) -> None:
    for platform in platforms:
        _assert_same_model(platform_model(platform), parsed_model(platform))


def test_the_reference_computes_what_the_parsed_model_computes(platforms: list[Platform]) -> None:
    rng = np.random.default_rng(SEED + 1)
    for platform in platforms:
        built = PinocchioReference(platform)
        parsed = PinocchioReference(platform, model=parsed_model(platform))
        _assert_same_results(built, parsed, rng, platform)


@pytest.mark.parametrize("plant", ["placement", "inertia"])
def test_a_planted_error_is_seen(platforms: list[Platform], plant: str) -> None:
    """A shoulder placed 1 um off, or an elbow link 1 mg heavier, fails both comparisons."""
    platform = platforms[0]
    model = platform_model(platform)
    jid = model.getJointId("rear_left_shoulder" if plant == "placement" else "front_left_elbow")
    if plant == "placement":
        placement = model.jointPlacements[jid].copy()
        placement.translation = placement.translation + np.array([1e-6, 0.0, 0.0])
        model.jointPlacements[jid] = placement
    else:
        inertia = model.inertias[jid]
        model.inertias[jid] = pin.Inertia(inertia.mass + 1e-6, inertia.lever, inertia.inertia)
    with pytest.raises(AssertionError):
        _assert_same_model(model, parsed_model(platform))
    with pytest.raises(AssertionError):
        _assert_same_results(PinocchioReference(platform, model=model),
                             PinocchioReference(platform, model=parsed_model(platform)),
                             np.random.default_rng(SEED + 2), platform)


def test_each_platform_has_a_model_of_its_own(platforms: list[Platform]) -> None:
    """Building another platform's model changes neither an earlier model nor the template."""
    first = reference_for(platforms[0])
    before = [first.model.jointPlacements[i].homogeneous.copy() for i in range(first.model.njoints)]
    masses = [first.model.inertias[i].mass for i in range(first.model.njoints)]
    for other in platforms[1:]:
        reference_for(other)
    assert all(np.array_equal(first.model.jointPlacements[i].homogeneous, before[i])
               for i in range(first.model.njoints))
    assert [first.model.inertias[i].mass for i in range(first.model.njoints)] == masses
    for platform in platforms:
        _assert_same_model(platform_model(platform), parsed_model(platform))


def test_threads_build_the_same_models(platforms: list[Platform]) -> None:
    """Models put together in threads at once equal the parsed ones."""
    with concurrent.futures.ThreadPoolExecutor(max_workers=4) as pool:
        built = list(pool.map(platform_model, platforms * 4))
    for platform, model in zip(platforms * 4, built):
        _assert_same_model(model, parsed_model(platform))
