"""The pairs of collision shapes kept apart (optim.self_pairs).

A pair left out must be one that no motion of the joints can bring within the
self-collision margin. That is checked here against an independent measure: coal's
distances between the shapes Pinocchio reads from Upkie's URDF, placed by Pinocchio's
forward kinematics at random joint angles within the limits; none of the pairs left out
comes closer than the gap the proof gives it.
"""

from __future__ import annotations

import dataclasses

import coal
import numpy as np
import pinocchio as pin
import pytest

import admissible_energy.optim.self_pairs as self_pairs_module
from admissible_energy.dynamics.robot.card import DesignParameter, load_card
from admissible_energy.dynamics.robot.pose import resolve_joints
from admissible_energy.dynamics.robot.reference3d import reference3d_for
from admissible_energy.dynamics.robot.rest import rest_pose
from admissible_energy.optim.robot_geometry import _bodies, _joint_axes, geometry, placed_shape
from admissible_energy.optim.robot_nlp import build_nlp3d
from admissible_energy.optim.self_pairs import extent, fixed_direction, fixed_gap, self_pairs

SAMPLES = 150


@pytest.fixture(scope="module")
def upkie():
    return load_card("upkie")


def _inputs(card):
    at = reference3d_for(card).placements(rest_pose(card, resolve_joints(card)))
    body = _bodies(card)
    wheel_bodies = {body[w.link] for w in card.wheels}
    placed = {s.name: placed_shape(at, s) for s in card.urdf.shapes}
    return body, wheel_bodies, placed, _joint_axes(card, at)


def _candidates(card, monkeypatch) -> tuple[tuple[str, str], ...]:
    """Every pair the rules before the proof admit (the proof finding no direction)."""
    with monkeypatch.context() as m:
        m.setattr(self_pairs_module, "fixed_gap", lambda *args: None)
        return self_pairs(card, *_inputs(card))


def test_upkie_keeps_only_the_pairs_of_one_leg_and_the_torso_with_a_wheel(upkie, monkeypatch) -> None:
    kept = geometry(upkie).self_pairs
    assert len(_candidates(upkie, monkeypatch)) == 307
    assert len(kept) == 40
    for a, b in kept:
        sides = {side for side in ("left", "right") if a.startswith(side) or b.startswith(side)}
        assert len(sides) == 1, (a, b)
    assert ("torso", "left_wheel_tire") in kept and ("left_femur", "left_wheel_tire") in kept


def test_no_pair_left_out_comes_closer_than_its_gap(upkie, monkeypatch) -> None:
    body, wheel_bodies, placed, axes = _inputs(upkie)
    kept = set(self_pairs(upkie, body, wheel_bodies, placed, axes))
    left_out = [p for p in _candidates(upkie, monkeypatch) if p not in kept]
    links = {s.name: s.link for s in upkie.urdf.shapes}
    gaps = {p: fixed_gap(upkie, axes, links[p[0]], links[p[1]], placed[p[0]], placed[p[1]]) for p in left_out}
    assert min(gaps.values()) > upkie.self_collision_margin_m
    model = pin.buildModelFromXML(upkie.urdf.text, pin.JointModelFreeFlyer())
    geom = pin.buildGeomFromUrdfString(model, upkie.urdf.text, pin.COLLISION)
    index = {model.frames[o.parentFrame].name: i for i, o in enumerate(geom.geometryObjects)}
    data, geom_data = model.createData(), geom.createData()
    rng = np.random.default_rng(7)
    closest = {p: np.inf for p in left_out}
    for _ in range(SAMPLES):
        q = pin.neutral(model)
        for name, joint in upkie.joints.items():
            if joint.limits_rad is not None:
                q[model.joints[model.getJointId(name)].idx_q] = rng.uniform(*joint.limits_rad)
        pin.forwardKinematics(model, data, q)
        pin.updateGeometryPlacements(model, data, geom, geom_data)
        for a, b in left_out:
            ia, ib = index[links[a]], index[links[b]]
            d = coal.distance(geom.geometryObjects[ia].geometry,
                              coal.Transform3s(geom_data.oMg[ia].rotation, geom_data.oMg[ia].translation),
                              geom.geometryObjects[ib].geometry,
                              coal.Transform3s(geom_data.oMg[ib].rotation, geom_data.oMg[ib].translation),
                              coal.DistanceRequest(), coal.DistanceResult())
            closest[(a, b)] = min(closest[(a, b)], d)
    for pair in left_out:
        assert closest[pair] >= gaps[pair] - 1e-9, (pair, closest[pair], gaps[pair])
    # The bound is tight where the pair shares no plane: some pair comes within a few mm of it.
    assert min(closest[p] - gaps[p] for p in left_out) < 5e-3


def test_a_wider_margin_keeps_the_pairs_closer_than_it(upkie) -> None:
    wide = dataclasses.replace(upkie, self_collision_margin_m=0.03)
    narrow, kept = geometry(upkie).self_pairs, geometry(wide).self_pairs
    assert set(narrow) < set(kept)
    body, wheel_bodies, placed, axes = _inputs(upkie)
    links = {s.name: s.link for s in upkie.urdf.shapes}
    for a, b in set(kept) - set(narrow):
        assert 0.005 < fixed_gap(upkie, axes, links[a], links[b], placed[a], placed[b]) <= 0.03
    rows = [sum(n.startswith("self_clear_") for n in build_nlp3d(c).constraint_names) for c in (upkie, wide)]
    assert rows == [len(narrow), len(kept)]


def test_a_parameter_written_into_the_urdf_keeps_every_pair(upkie, monkeypatch) -> None:
    moved = DesignParameter("hip_offset_m", 0.0, (("joint.left_hip.origin.y", 1.0),))
    wheel = DesignParameter("wheel_radius_m", 0.05, (("wheel.left.radius", 1.0),))
    inputs = _inputs(upkie)
    assert len(self_pairs(dataclasses.replace(upkie, parameters=(moved,)), *inputs)) == 307
    assert len(self_pairs(dataclasses.replace(upkie, parameters=(wheel,)), *inputs)) == 40
    assert len(_candidates(upkie, monkeypatch)) == 307


def test_joints_about_different_axes_have_no_fixed_direction(upkie) -> None:
    y, x = np.array([0.0, 1.0, 0.0]), np.array([1.0, 0.0, 0.0])
    assert fixed_direction(upkie, {"left_hip": y, "left_knee": -y}, ["left_hip", "left_knee"]) @ y == pytest.approx(1.0)
    assert fixed_direction(upkie, {"left_hip": y, "left_knee": x}, ["left_hip", "left_knee"]) is None
    assert fixed_direction(upkie, {"left_hip": y, "left_knee": np.array([0.0, 1.0, 1e-6])},
                           ["left_hip", "left_knee"]) is None
    assert fixed_direction(upkie, {}, []) is None


def test_the_extent_of_each_kind_along_a_direction(upkie) -> None:
    from admissible_energy.constraints.shapes3d import place

    turn = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])  # the third axis along -y
    n = np.array([0.0, 1.0, 0.0])
    assert extent(place("box", (0.2, 0.4, 0.6), turn, np.array([0.0, 1.0, 0.0])), n) == pytest.approx((0.7, 1.3))
    assert extent(place("cylinder", (0.1, 0.4), turn, np.zeros(3)), n) == pytest.approx((-0.3, 0.3))
    assert extent(place("cylinder", (0.1, 0.4), np.eye(3), np.zeros(3)), n) == pytest.approx((-0.1, 0.1))
    assert extent(place("sphere", (0.25,), np.eye(3), np.array([0.0, -1.0, 0.0])), n) == pytest.approx((-1.25, -0.75))
    tilted = place("box", (0.2, 0.2, 0.2), np.array([[1.0, 0.0, 0.0], [0.0, c := np.sqrt(0.5), -c], [0.0, c, c]]),
                   np.zeros(3))
    assert extent(tilted, n) == pytest.approx((-0.1 * 2 * np.sqrt(0.5), 0.1 * 2 * np.sqrt(0.5)))
