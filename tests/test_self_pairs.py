"""The pairs of collision shapes kept apart (optim.self_pairs).

A pair left out must be one that no motion of the joints can bring within the
self-collision margin. That is checked here against an independent measure: coal's
distances between the shapes Pinocchio reads from Upkie's URDF, placed by Pinocchio's
forward kinematics at random joint angles within the limits; none of the pairs left out
comes closer than the gap the proof gives it.
"""

from __future__ import annotations

import dataclasses
import shutil
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin
import pytest

import admissible_energy.optim.self_pairs as self_pairs_module
from admissible_energy.dynamics.robot.card import DesignParameter, builtin_card_path, load_card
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


def _left_out(card, monkeypatch) -> tuple[list[tuple[str, str]], dict]:
    """The pairs the proof leaves out and the gap (m) it gives each."""
    body, wheel_bodies, placed, axes = _inputs(card)
    kept = set(self_pairs(card, body, wheel_bodies, placed, axes))
    left_out = [p for p in _candidates(card, monkeypatch) if p not in kept]
    links = {s.name: s.link for s in card.urdf.shapes}
    return left_out, {p: fixed_gap(card, axes, links[p[0]], links[p[1]], placed[p[0]], placed[p[1]]) for p in left_out}


def _closest(card, pairs, samples: int = SAMPLES, seed: int = 7) -> dict[tuple[str, str], float]:
    """The smallest coal distance (m) of each pair over random configurations of every movable
    joint (within its limits, a full turn where it has none) and of the floating base, on
    Pinocchio's kinematics of the card's URDF: nothing of the code under test."""
    model = pin.buildModelFromXML(card.urdf.text, pin.JointModelFreeFlyer())
    geom = pin.buildGeomFromUrdfString(model, card.urdf.text, pin.COLLISION)
    by_link: dict[str, list[int]] = {}
    for i, o in enumerate(geom.geometryObjects):
        by_link.setdefault(model.frames[o.parentFrame].name, []).append(i)
    index = {}
    for s in card.urdf.shapes:
        same = [t.name for t in card.urdf.shapes if t.link == s.link]
        index[s.name] = by_link[s.link][same.index(s.name)]
    data, geom_data = model.createData(), geom.createData()
    rng = np.random.default_rng(seed)
    closest = {p: np.inf for p in pairs}
    for _ in range(samples):
        q = pin.neutral(model)
        q[:3] = rng.uniform(-1.0, 1.0, 3)
        q[3:7] = (turn := rng.normal(size=4)) / np.linalg.norm(turn)
        for j in range(2, model.njoints):
            joint = model.joints[j]
            lo, hi = model.lowerPositionLimit[joint.idx_q], model.upperPositionLimit[joint.idx_q]
            if joint.nq == 2 or not (np.isfinite(lo) and np.isfinite(hi) and lo < hi <= lo + 2 * np.pi):
                lo, hi = -np.pi, np.pi
            angle = rng.uniform(lo, hi)
            q[joint.idx_q:joint.idx_q + joint.nq] = [np.cos(angle), np.sin(angle)] if joint.nq == 2 else [angle]
        pin.forwardKinematics(model, data, q)
        pin.updateGeometryPlacements(model, data, geom, geom_data)
        for a, b in pairs:
            ia, ib = index[a], index[b]
            d = coal.distance(geom.geometryObjects[ia].geometry,
                              coal.Transform3s(geom_data.oMg[ia].rotation, geom_data.oMg[ia].translation),
                              geom.geometryObjects[ib].geometry,
                              coal.Transform3s(geom_data.oMg[ib].rotation, geom_data.oMg[ib].translation),
                              coal.DistanceRequest(), coal.DistanceResult())
            closest[(a, b)] = min(closest[(a, b)], d)
    return closest


def test_no_pair_left_out_comes_closer_than_its_gap(upkie, monkeypatch) -> None:
    left_out, gaps = _left_out(upkie, monkeypatch)
    assert min(gaps.values()) > upkie.self_collision_margin_m
    closest = _closest(upkie, left_out)
    for pair in left_out:
        assert closest[pair] >= gaps[pair] - 1e-9, (pair, closest[pair], gaps[pair])
    # The bound is tight where the pair shares no plane: some pair comes within a few mm of it.
    assert min(closest[p] - gaps[p] for p in left_out) < 5e-3


def _variant(folder: Path, urdf_edit, card_edit=None):
    """Upkie with its URDF (and card) edited, in ``folder``."""
    shutil.copytree(builtin_card_path("upkie").parent, folder)
    for name, edit in (("robot.urdf", urdf_edit), ("card.toml", card_edit)):
        if edit is not None:
            text = (folder / name).read_text(encoding="utf-8")
            (folder / name).write_text(edit(text), encoding="utf-8")
    return load_card(folder / "card.toml")


def _knee(side: str, old: str, new: str):
    def edit(text: str) -> str:
        start = text.index(f'<joint name="{side}_knee"')
        end = text.index("</joint>", start)
        assert old in text[start:end]
        return text[:start] + text[start:end].replace(old, new, 1) + text[end:]
    return edit


@pytest.mark.parametrize("side", ["left", "right"])
def test_a_tilted_knee_keeps_the_pairs_across_it(side, tmp_path, monkeypatch) -> None:
    """A knee turned 20 degrees about the leg's forward axis: its tibia no longer swings in the
    plane of the other leg's, so the pairs across it are kept, and none left out meets."""
    card = _variant(tmp_path / "tilted", _knee(side, 'origin rpy="0 0 0"', 'origin rpy="0.35 0 0"'))
    kept = set(geometry(card).self_pairs)
    assert ("left_tibia", "right_tibia") in kept and len(kept) > 40
    left_out, gaps = _left_out(card, monkeypatch)
    closest = _closest(card, left_out, samples=100)
    assert all(closest[p] >= gaps[p] - 1e-9 for p in left_out)


def test_the_joint_axes_are_pinocchios_where_a_joint_frame_is_turned(tmp_path) -> None:
    card = _variant(tmp_path / "tilted", _knee("left", 'origin rpy="0 0 0"', 'origin rpy="0.35 0 0"'))
    _, _, _, axes = _inputs(card)
    ref = reference3d_for(card)
    q = ref.configuration(rest_pose(card, resolve_joints(card)))
    data = ref.model.createData()
    pin.computeJointJacobians(ref.model, data, q)
    for name, axis in axes.items():
        joint = ref.model.getJointId(name)
        column = pin.getJointJacobian(ref.model, data, joint, pin.ReferenceFrame.WORLD)[:, ref.model.joints[joint].idx_v]
        angular = column[3:] if card.urdf.joints[name].kind != "prismatic" else column[:3]
        assert np.linalg.norm(np.cross(angular / np.linalg.norm(angular), axis)) < 1e-12, name
    assert abs(axes["left_knee"] @ np.array([0.0, 1.0, 0.0])) < 0.95


@pytest.mark.parametrize("axis, pruned", [("1 0 0", True), ("0 0 1", False)])
def test_a_knee_sliding_along_the_common_axis_keeps_its_pairs(axis, pruned, tmp_path, monkeypatch) -> None:
    """The left knee made prismatic: sliding across the lateral axis moves nothing along it (the
    same 40 pairs kept), sliding along it (its frame's z, the hips' axis) rules the proof out."""
    def slide(text: str) -> str:
        return _knee("left", 'type="revolute"', 'type="prismatic"')(
            _knee("left", '<axis xyz="0 0 -1"/>', f'<axis xyz="{axis}"/>')(
                _knee("left", 'lower="-2.51" upper="2.51"', 'lower="-0.1" upper="0.1"')(text)))

    def limits(text: str) -> str:
        start = text.index("[joints.left_knee]")
        end = text.index("\n\n", start)
        lines = ["[joints.left_knee]", 'role = "locked"',
                 'limits_m = { value = [-0.1, 0.1], provenance = "estimated", source = "test" }',
                 'default_m = { value = 0.0, provenance = "estimated", source = "test" }']
        return text[:start] + "\n".join(lines) + text[end:]

    card = _variant(tmp_path / "sliding", slide, limits)
    kept = geometry(card).self_pairs
    assert (len(kept) == 40) is pruned
    left_out, gaps = _left_out(card, monkeypatch)
    closest = _closest(card, left_out, samples=100)
    assert all(closest[p] >= gaps[p] - 1e-9 for p in left_out)


def test_a_slide_across_the_turns_keeps_their_direction(upkie) -> None:
    joints = dict(upkie.urdf.joints)
    joints["left_knee"] = dataclasses.replace(joints["left_knee"], kind="prismatic")
    slid = dataclasses.replace(upkie, urdf=dataclasses.replace(upkie.urdf, joints=joints))
    y, x = np.array([0.0, 1.0, 0.0]), np.array([1.0, 0.0, 0.0])
    assert fixed_direction(slid, {"left_hip": y, "left_knee": x}, ["left_hip", "left_knee"]) @ y == pytest.approx(1.0)
    assert fixed_direction(slid, {"left_hip": y, "left_knee": y}, ["left_hip", "left_knee"]) is None
    assert fixed_direction(slid, {"left_knee": x}, ["left_knee"]) is None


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


def test_a_parameter_written_into_a_joint_keeps_every_pair(upkie, monkeypatch) -> None:
    moved = DesignParameter("hip_offset_m", 0.0, (("joint.left_hip.origin.y", 1.0),))
    wheel = DesignParameter("wheel_radius_m", 0.05, (("wheel.left.radius", 1.0),))
    inputs = _inputs(upkie)
    assert len(self_pairs(dataclasses.replace(upkie, parameters=(moved,)), *inputs)) == 307
    assert len(self_pairs(dataclasses.replace(upkie, parameters=(wheel,)), *inputs)) == 40
    mass = DesignParameter("torso_mass_kg", 1.0, (("link.torso.mass", 1.0),))
    assert len(self_pairs(dataclasses.replace(upkie, parameters=(mass,)), *inputs)) == 40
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


def test_the_pairs_follow_the_margin_the_constraints_keep(upkie, monkeypatch) -> None:
    """The margin is the self-collision family's (what the NLP and the verification keep),
    not the card attribute read directly: a family keeping the stability margin (3 cm)
    needs the pairs of a 3 cm margin."""
    from admissible_energy.constraints import families

    wide = geometry(dataclasses.replace(upkie, self_collision_margin_m=upkie.stability_margin_m)).self_pairs
    monkeypatch.setattr(families, "FAMILIES", tuple(
        dataclasses.replace(f, margin="stability_margin_m") if f.name == "self collision" else f
        for f in families.FAMILIES))
    assert geometry(upkie).self_pairs == wide and len(wide) > 40
