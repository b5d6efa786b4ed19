"""Pinocchio's kinematics computed once per configuration (dynamics.robot.placements) against
the reference's own per-quantity methods, and the 3-D wheel-overlap check of every pair at once
against the pairwise test."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from admissible_energy.dynamics.errors import PoseError
from admissible_energy.dynamics.robot.card import load_card
from admissible_energy.dynamics.robot.pose import check_wheel_overlap
from admissible_energy.dynamics.robot.reference3d import reference3d_for
from admissible_energy.dynamics.robot.terrain import GROUND_NORMAL, Terrain


@pytest.fixture(scope="module", params=["thesis_platform", "rocker_bogie", "rounded tyres"])
def card(request):
    if request.param != "rounded tyres":
        return load_card(request.param)
    # The thesis card on 6 cm tyres with 1 cm rounded edges: every term of the tyre's lowest point.
    thesis = load_card()
    return dataclasses.replace(thesis, wheels=tuple(dataclasses.replace(w, width_m=0.06, tyre_radius_m=0.01)
                                                    for w in thesis.wheels))


def _configurations(ref, n: int, seed: int) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    return [rng.uniform(-0.6, 0.6, 6 + ref.layout.n) for _ in range(n)]


def test_placements_are_the_references_frames_wheels_and_tyre_points(card) -> None:
    ref = reference3d_for(card)
    slope = Terrain(math.radians(30), math.radians(20)).normal
    links = sorted({link for link in card.urdf.order})
    for config in _configurations(ref, 5, 3):
        at = ref.placements(config)
        assert np.allclose(at.com(), ref.com(config)[0], rtol=0, atol=1e-14)
        for link in links:
            R, o = at.frame_pose(link)
            R_ref, o_ref = ref.frame_pose(config, link)
            assert np.allclose(R, R_ref, rtol=0, atol=1e-14) and np.allclose(o, o_ref, rtol=0, atol=1e-14)
        centres, axes = at.wheels()
        for normal in (GROUND_NORMAL, slope):
            points, heights = at.tyre_points(normal)
            for i, wheel in enumerate(card.wheels):
                assert np.allclose(axes[i], ref.wheel_axis(config, wheel), rtol=0, atol=1e-14)
                assert np.allclose(centres[i], ref.wheel_centre(config, wheel), rtol=0, atol=1e-14)
                point, height = ref.wheel_point(config, wheel, normal)
                assert np.allclose(points[i], point, rtol=0, atol=1e-14) and abs(heights[i] - height) < 1e-14
        local = (0.01, -0.02, 0.03)
        placed = at.points([(links[1], local), (links[-1], (0.0, 0.0, 0.0))])
        R, o = ref.frame_pose(config, links[1])
        assert np.allclose(placed[0], o + R @ np.array(local), rtol=0, atol=1e-14)
        assert np.allclose(placed[1], ref.frame_pose(config, links[-1])[1], rtol=0, atol=1e-14)


def test_placements_differ_with_the_configuration_and_an_old_one_refuses_reads(card) -> None:
    ref = reference3d_for(card)
    a, b = _configurations(ref, 2, 4)
    first = ref.placements(a)
    kept = first.frame_pose(card.wheels[0].link)  # read before the next: kept
    second = ref.placements(b)
    assert not np.allclose(second.frame_pose(card.wheels[0].link)[1], kept[1])
    assert np.array_equal(first.frame_pose(card.wheels[0].link)[1], kept[1])
    with pytest.raises(RuntimeError, match="reused by newer placements"):
        first.frame_pose(card.wheels[-1].link)


def _pairwise_overlap(card, centres: np.ndarray, axes: np.ndarray) -> tuple[int, int] | None:
    for i, wi in enumerate(card.wheels):
        for j in range(i + 1, len(card.wheels)):
            wj = card.wheels[j]
            d = centres[:, j] - centres[:, i]
            across = abs(float(d @ axes[:, i]))
            along = float(np.linalg.norm(d - (d @ axes[:, i]) * axes[:, i]))
            if across < (wi.width_m + wj.width_m) / 2 and along < wi.radius_m + wj.radius_m:
                return i, j
    return None


def test_the_overlap_of_every_pair_at_once_is_the_pairwise_test(card) -> None:
    rng = np.random.default_rng(5)
    nw = len(card.wheels)
    hits = 0
    for _ in range(200):
        centres = rng.uniform(-0.3, 0.3, (3, nw))
        axes = rng.normal(size=(3, nw))
        axes /= np.linalg.norm(axes, axis=0)
        expected = _pairwise_overlap(card, centres, axes)
        if expected is None:
            check_wheel_overlap(card, centres, axes, {})
            continue
        hits += 1
        a, b = card.wheels[expected[0]].name, card.wheels[expected[1]].name
        with pytest.raises(PoseError, match=f"makes wheels {a!r} and {b!r} overlap"):
            check_wheel_overlap(card, centres, axes, {})
    assert 0 < hits < 200  # both outcomes met


def test_a_pickled_reference_gives_the_same_frames(card) -> None:
    """The 3-D reference pickles (to a process worker) without its threads' state, as the
    planar one does, and the copy places every frame as the original."""
    import pickle

    ref = reference3d_for(card)
    config = _configurations(ref, 1, 5)[0]
    ref.frame_pose(config, card.urdf.order[-1])
    copy = pickle.loads(pickle.dumps(ref))
    assert copy.data is not ref.data
    for link in card.urdf.order:
        for got, expected in zip(copy.frame_pose(config, link), ref.frame_pose(config, link)):
            assert np.array_equal(got, expected)
