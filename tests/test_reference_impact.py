"""The verification's compiled impact (:mod:`dynamics.reference_impact`) against numpy's
arithmetic on the same Pinocchio pass (:meth:`PinocchioReference.impact_data`) and the
contact sets of :mod:`dynamics.impact_sets`."""

from __future__ import annotations

import math
import pickle
import sys
import threading

import numpy as np
import pytest

from admissible_energy.dynamics import impact_sets
from admissible_energy.dynamics.buffered import BufferedFunction
from admissible_energy.dynamics.errors import PoseError
from admissible_energy.dynamics.platform import Platform
from admissible_energy.dynamics.reference import reference_for
from admissible_energy.dynamics.reference_impact import ReferenceImpact, reference_impact
from admissible_energy.optim.verification import pre_impact_velocity

#: Generated C and numpy agree to this on the same pass's numbers (m, kg, J).
AGREEMENT = 1e-12


def _platforms(platform: Platform) -> list[Platform]:
    """The built-in platform, one with unequal wheels and a changed outline, one with spins locked."""
    unequal = platform.replace(**{"front.wheel.radius_m": 0.047, "rear.wheel.radius_m": 0.036},
                               outline_m=platform.outline_m * np.array([1.1, 0.9]) + 0.01)
    return [platform, unequal, platform.replace(spins_locked=True)]


def _draws(platform: Platform, n: int, seed: int) -> list[tuple[np.ndarray, float]]:
    """``n`` joint angles within the limits with a contact pose, each with a slope angle."""
    rng = np.random.default_rng(seed)
    low, high = platform.joint_bounds_rad()
    reference, out = reference_for(platform), []
    while len(out) < n:
        q, theta = rng.uniform(low, high), rng.uniform(math.radians(5.0), math.radians(75.0))
        try:
            reference.impact_data(q, theta)
        except PoseError:
            continue
        out.append((q, theta))
    return out


@pytest.mark.parametrize("jit", [True, False], ids=["compiled", "virtual machine"])
def test_pose_matrices_points_and_sets_agree_with_numpy(platform: Platform, jit: bool) -> None:
    """On 40 configurations of each platform: the pose, planar mass matrix and every world
    point equal numpy's (impact_data) to 1e-12, and the contact sets equal those the
    enumeration's Function gives on numpy's mass matrix and rows."""
    for variant in _platforms(platform):
        reference = reference_for(variant)
        kernel = ReferenceImpact(reference, variant.spins_locked, jit)
        sets = BufferedFunction(impact_sets.build_function(variant.spins_locked, {}))
        v1 = pre_impact_velocity(variant, variant.speed_m_s)
        for q, theta in _draws(variant, 40, seed=11):
            g, M, A, points = reference.impact_data(q, theta)
            got = kernel(q, theta, v1)
            assert np.max(np.abs(got.g - g)) <= AGREEMENT
            assert np.max(np.abs(got.M - M)) <= AGREEMENT
            assert got.points.keys() == points.keys()
            assert max(float(np.max(np.abs(got.points[k] - points[k]))) for k in points) <= AGREEMENT
            expected = sets(M, A, v1)[0]
            assert np.max(np.abs(got.sets - expected)) <= 1e-9 * max(1.0, float(np.max(np.abs(expected))))


def test_the_selected_set_is_numpy_enumerations(platform: Platform) -> None:
    """select_set on the kernel's sets gives the active contacts and T_a of solve_sets on
    numpy's matrices (the verification's old path)."""
    reference = reference_for(platform)
    kernel = reference_impact(reference, platform.spins_locked)
    v1 = pre_impact_velocity(platform, platform.speed_m_s)
    for q, theta in _draws(platform, 60, seed=2):
        _, M, A, _ = reference.impact_data(q, theta)
        ours = impact_sets.select_set(kernel(q, theta, v1).sets, v1)
        theirs = impact_sets.solve_sets(M, A, v1, platform.spins_locked)
        assert ours.impact.active_ineq.tolist() == theirs.impact.active_ineq.tolist()
        assert abs(ours.Ta - theirs.Ta) <= 1e-9 and abs(ours.Ta_ul - theirs.Ta_ul) <= 1e-9


def test_no_contact_pose_is_the_same_error(platform: Platform) -> None:
    """Wheel centres closer than the radius difference: the PoseError impact_data raises,
    word for word."""
    big = platform.replace(**{"front.wheel.radius_m": 2.0})
    reference = reference_for(big)
    q = np.zeros(4)
    with pytest.raises(PoseError) as numpy_error:
        reference.impact_data(q, 0.5)
    with pytest.raises(PoseError) as compiled_error:
        reference_impact(reference, big.spins_locked)(q, 0.5, pre_impact_velocity(big, big.speed_m_s))
    assert str(compiled_error.value) == str(numpy_error.value)
    assert "radius difference" in str(numpy_error.value)


def test_one_kernel_per_reference(platform: Platform) -> None:
    """The kernel is built once per reference (the verification looks it up per call)."""
    reference = reference_for(platform)
    assert reference_impact(reference, False) is reference_impact(reference, False)
    assert reference_impact(reference, False) is not reference_impact(reference, True)


def test_a_pinocchio_filling_only_the_upper_triangle_gives_the_same_numbers(platform: Platform,
                                                                           monkeypatch: pytest.MonkeyPatch) -> None:
    """The kernel reads only M's upper triangle (some Pinocchio versions leave the lower one
    unset): with garbage below the diagonal, the pose, mass matrix and contact sets are those
    of the full matrix (this Pinocchio fills both triangles, so only this test sees it)."""
    reference = reference_for(platform)
    v1 = pre_impact_velocity(platform, platform.speed_m_s)
    kernel = ReferenceImpact(reference, platform.spins_locked, jit=False)
    draws = _draws(platform, 5, seed=5)
    full = [kernel(q, theta, v1) for q, theta in draws]
    honest = reference.body_frame_pass

    def upper_only(q_joints: np.ndarray) -> tuple[np.ndarray, ...]:
        M, front, rear, points = honest(q_joints)
        M = np.triu(M) + np.tril(np.full(M.shape, 7.0), -1)
        return M, front, rear, points

    monkeypatch.setattr(reference, "body_frame_pass", upper_only)
    for (q, theta), expected in zip(draws, full):
        got = kernel(q, theta, v1)
        assert np.max(np.abs(got.M - expected.M)) <= AGREEMENT
        assert np.max(np.abs(got.sets - expected.sets)) <= 1e-9 * max(1.0, float(np.max(np.abs(expected.sets))))
        assert np.max(np.abs(reference.impact_data(q, theta)[1] - expected.M)) <= AGREEMENT


@pytest.mark.parametrize("bad", [math.nan, math.inf], ids=["nan", "inf"])
def test_a_joint_angle_not_finite_is_numpys_error_word_for_word(platform: Platform, bad: float) -> None:
    """A joint angle that is not a number puts the wheel centres NaN apart: the message
    states the radii's difference as impact_data does (a number, not NaN)."""
    unequal = platform.replace(**{"front.wheel.radius_m": 0.047})
    reference = reference_for(unequal)
    q = np.array([bad, 0.5, 0.5, 0.5])
    with pytest.raises(PoseError) as numpy_error:
        reference.impact_data(q, 0.5)
    with pytest.raises(PoseError) as compiled_error:
        reference_impact(reference, unequal.spins_locked)(q, 0.5, pre_impact_velocity(unequal, unequal.speed_m_s))
    assert str(compiled_error.value) == str(numpy_error.value)
    assert "nan" not in str(compiled_error.value).rpartition("radius difference")[2]


def test_threads_sharing_a_kernel_get_their_own_configurations(platform: Platform) -> None:
    """Two threads verifying at once through one kernel and one reference (a sweep's thread
    workers share reference_for's) each get the numbers of their own joint angles: the
    Pinocchio pass's data belongs to a thread, as the buffers do."""
    reference = reference_for(platform)
    kernel = reference_impact(reference, platform.spins_locked)
    v1 = pre_impact_velocity(platform, platform.speed_m_s)
    draws = _draws(platform, 40, seed=9)
    serial = [kernel(q, theta, v1).g for q, theta in draws]
    wrong: list[int] = []

    def work(offset: int) -> None:
        for _ in range(25):
            for i in range(offset, len(draws), 2):
                if np.max(np.abs(kernel(*draws[i], v1).g - serial[i])) > AGREEMENT:
                    wrong.append(i)

    interval = sys.getswitchinterval()
    sys.setswitchinterval(1e-6)  # switch threads often: between Pinocchio's calls of one pass
    try:
        threads = [threading.Thread(target=work, args=(offset,)) for offset in (0, 1)]
        for thread in threads:
            thread.start()
        for thread in threads:
            thread.join()
    finally:
        sys.setswitchinterval(interval)
    assert wrong == []


def test_a_pickled_reference_gives_the_same_pass(platform: Platform) -> None:
    """The reference pickles (to a process worker) without its threads' data, and the copy
    computes the same contact pose and mass matrix."""
    reference = reference_for(platform)
    q, theta = _draws(platform, 1, seed=4)[0]
    copy = pickle.loads(pickle.dumps(reference))
    assert copy.data is not reference.data
    for got, expected in zip(copy.impact_data(q, theta)[:3], reference.impact_data(q, theta)[:3]):
        assert np.array_equal(got, expected)
