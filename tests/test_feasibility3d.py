"""Feasibility in 3-D: reported by every evaluation, enforced by every optimisation.

- The thesis platform at (RE, RS, FS, FE) = (-7.7, 72, -72, -85) on a 60-degree slope
  sits with its front elbows and body corner inside the slope and its COM behind the rear
  wheels on it: ``admissible evaluate`` says ``feasible: false`` with the same violated
  constraints, by the same amounts, in the plane and in 3-D (``--robot``, ``--yaw``).
- The card's collision points are checked: a rover whose chassis reaches far ahead of its
  wheels has it inside the slope, which does not change T_a (only wheels touch) but makes
  the configuration infeasible.
- The optimiser keeps the URDF's collision shapes apart: the thesis platform with a
  battery box under its body and collision shapes on its lower legs and wheels. Without
  the shapes its best T_a folds the rear legs under the body, into the battery; with them
  the optimum is drivable. Both facts are established by coal's distances between the
  shapes Pinocchio reads from the URDF, placed by Pinocchio's frame placements, not by
  the code under test.
"""

from __future__ import annotations

import json
import math
import shutil
import xml.etree.ElementTree as ET
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin
import pytest

from admissible_energy.dynamics.robot.card import RobotCard, builtin_card_path, load_card
from admissible_energy.dynamics.robot.reference3d import reference3d_for
from admissible_energy.dynamics.robot.terrain import Terrain
from admissible_energy.optim.feasibility import VIOLATION_TOLERANCE
from admissible_energy.optim.robot_problem import OptimisationResult3D, optimise3d

THESIS_CASE = ["evaluate", "--q=-7.7,72,-72,-85", "--angle", "60", "--json"]
#: The planar constraint and its 3-D twins (left and right, or the body corners on both sides).
TWINS = {"stability_slope_rear": ("stability_slope_rear_left_rear_right",),
         "clear_slope_front_elbow": ("clear_slope_front_left_lower_link", "clear_slope_front_right_lower_link"),
         "clear_slope_corner_1": ("clear_slope_body_1", "clear_slope_body_5")}


def test_the_thesis_case_is_infeasible_in_the_plane_and_in_3d(run_cli, platform) -> None:
    """The same constraints are violated in both models, by the same amounts but for the links: the plane's are
    capsules (``link_radius_m``) where the card's URDF gives its links no collision shape, so
    the plane violates its links' clearances by that radius more."""
    planar = run_cli(THESIS_CASE)
    spatial = run_cli([*THESIS_CASE, "--robot", "thesis_platform"])
    assert planar.code == spatial.code == 0, planar.err + spatial.err
    flat, solid = json.loads(planar.out), json.loads(spatial.out)
    assert flat["feasible"] is False and solid["feasible"] is False
    assert set(flat["violated_constraints"]) == set(TWINS)
    assert set(solid["violated_constraints"]) == {n for twins in TWINS.values() for n in twins}
    for name, twins in TWINS.items():
        capsule = platform.link_radius_m if name.endswith("elbow") else 0.0
        for twin in twins:
            assert solid["violated_constraints"][twin] == pytest.approx(flat["violated_constraints"][name] - capsule,
                                                                        abs=1e-9)
    assert solid["Ta"] == pytest.approx(flat["Ta"], abs=1e-9)


def test_joints_outside_their_limits_are_evaluated_and_reported_in_the_plane_and_in_3d(run_cli) -> None:
    """FS = +45 deg lies beyond the thesis platform's FS limits but within one turn: both
    models compute T_a and report the limit as violated, by the same amount (rad)."""
    argv = ["evaluate", "--q", "45,45,45,-45", "--angle", "25", "--json"]
    planar, spatial = run_cli(argv), run_cli([*argv, "--robot", "thesis_platform"])
    assert planar.code == spatial.code == 0, planar.err + spatial.err
    flat, solid = json.loads(planar.out), json.loads(spatial.out)
    assert flat["feasible"] is False and solid["feasible"] is False
    excess = flat["violated_constraints"]["FS_upper"]
    assert excess > 0.5
    assert solid["violated_constraints"]["front_left_shoulder_upper"] == pytest.approx(excess, abs=1e-9)
    assert solid["Ta"] == pytest.approx(flat["Ta"], abs=1e-9)


def test_a_yawed_slope_without_robot_reports_it_too(run_cli) -> None:
    run = run_cli([*THESIS_CASE, "--yaw", "5"])
    payload = json.loads(run.out)
    assert run.code == 0 and payload["model"] == "3-D" and payload["feasible"] is False
    assert {"stability_slope_rear_left_rear_right", "clear_slope_front_left_lower_link"} <= set(
        payload["violated_constraints"])


def test_the_text_output_warns_in_one_line(run_cli) -> None:
    run = run_cli(THESIS_CASE[:-1] + ["--robot", "thesis_platform"])
    assert run.code == 0 and "T_a" in run.out
    assert run.err.count("\n") == 1 and "Traceback" not in run.err
    assert run.err.startswith("admissible: warning: configuration is not feasible (5 constraints violated: "
                              "stability_slope_rear_left_rear_right by 0.0646"), run.err


def test_a_feasible_configuration_is_marked_feasible(run_cli) -> None:
    run = run_cli(["evaluate", "--robot", "thesis_platform", "--q", "45,45,-45,-45", "--angle", "30", "--yaw", "10",
                   "--json"])
    payload = json.loads(run.out)
    assert run.code == 0 and run.err == ""
    assert payload["feasible"] is True and payload["violated_constraints"] == {}
    text = run_cli(["evaluate", "--robot", "thesis_platform", "--q", "45,45,-45,-45", "--angle", "30"])
    assert text.code == 0 and text.err == ""


@pytest.mark.parametrize("angle", ["89.9", "90"])
def test_stability_on_a_step_face_is_reported_as_not_checked(angle: str, run_cli) -> None:
    """Up to 89.9 deg the slope's stability is checked (the thesis case's rear edge fails it);
    on a vertical face it is not, and the report says so instead of a number of 1e15 m."""
    argv = ["evaluate", "--robot", "thesis_platform", "--q", "45,45,-45,-45", "--angle", angle, "--json"]
    payload = json.loads(run_cli(argv).out)
    unchecked = [name for name in payload["violated_constraints"] if name.startswith("stability_slope_")]
    if angle == "90":
        assert unchecked == [] and max(payload["violated_constraints"].values(), default=0.0) < 1.0
        assert payload["not_checked"] == ["static stability on the slope: not checked beyond 89.9 deg (it grows "
                                          "without bound towards a vertical face)"]
        text = run_cli(argv[:-1])
        assert text.code == 0 and "checks     static stability on the slope: not checked beyond 89.9 deg" in text.out
    else:
        assert unchecked and payload["not_checked"] == []


def test_the_card_collision_points_are_checked(tmp_path: Path, run_cli) -> None:
    folder = tmp_path / "rover"
    shutil.copytree(builtin_card_path("rocker_bogie").parent, folder, ignore=shutil.ignore_patterns("__pycache__"))
    card = folder / "card.toml"
    text = card.read_text(encoding="utf-8")
    card.write_text(text.replace("[[0.3, 0.2, -0.015], [0.3, -0.2, -0.015]", "[[0.9, 0.2, -0.015], [0.9, -0.2, -0.015]"),
                    encoding="utf-8")
    argv = ["evaluate", "--q", "knee=0", "--angle", "30", "--json", "--robot"]
    shipped, moved = json.loads(run_cli([*argv, "rocker_bogie"]).out), json.loads(run_cli([*argv, str(card)]).out)
    assert shipped["feasible"] is True
    assert moved["Ta"] == pytest.approx(shipped["Ta"], abs=1e-12)
    assert moved["feasible"] is False
    assert set(moved["violated_constraints"]) == {"clear_slope_chassis_0", "clear_slope_chassis_1"}


def test_a_base_without_shapes_or_points_is_a_clearance_point(tmp_path: Path) -> None:
    """A base with mass and nothing to say where its body is keeps at least its frame's
    origin off the terrain (a base sunk below the ground is then seen)."""
    from admissible_energy.optim.robot_geometry import geometry

    folder = tmp_path / "rover"
    shutil.copytree(builtin_card_path("rocker_bogie").parent, folder, ignore=shutil.ignore_patterns("__pycache__"))
    card = folder / "card.toml"
    text = card.read_text(encoding="utf-8")
    card.write_text(text[:text.index("[collision.chassis]")], encoding="utf-8")
    assert "chassis" in geometry(load_card(card)).point_names
    assert "chassis" not in geometry(load_card("rocker_bogie")).point_names


# --- the optimiser and the URDF's collision shapes ------------------------------------------------------

HALF_TURN = "1.5707963267948966"


def _shaped_thesis(folder: Path) -> Path:
    """The thesis platform with a body box, a battery box under it, lower-leg cylinders and wheel cylinders."""
    source = builtin_card_path("thesis_platform").parent
    folder.mkdir()
    shutil.copy(source / "card.toml", folder / "card.toml")
    root = ET.fromstring((source / "robot.urdf").read_text(encoding="utf-8"))

    def add(link: str, kind: str, attributes: dict[str, str], xyz: str = "0 0 0", rpy: str = "0 0 0") -> None:
        element = next(e for e in root.findall("link") if e.get("name") == link)
        collision = ET.SubElement(element, "collision")
        ET.SubElement(collision, "origin", xyz=xyz, rpy=rpy)
        ET.SubElement(ET.SubElement(collision, "geometry"), kind, attributes)

    add("body", "box", {"size": "0.38 0.28 0.1"})
    add("body", "box", {"size": "0.30 0.28 0.09"}, xyz="0 0 -0.095")
    for side in ("left", "right"):
        for limb in ("rear", "front"):
            add(f"{limb}_{side}_lower_link", "cylinder", {"radius": "0.012", "length": "0.07"}, xyz="0.045 0 0",
                rpy=f"0 {HALF_TURN} 0")
            add(f"{limb}_{side}_wheel_link", "cylinder", {"radius": "0.045", "length": "0.03"}, rpy=f"{HALF_TURN} 0 0")
    (folder / "robot.urdf").write_text(ET.tostring(root, encoding="unicode"), encoding="utf-8")
    return folder / "card.toml"


class Independent:
    """The URDF's collision shapes as Pinocchio reads them, placed by Pinocchio, measured by coal."""

    def __init__(self, card: RobotCard) -> None:
        self.card = card
        self.model = pin.buildModelFromXML(card.urdf.text, pin.JointModelFreeFlyer())
        self.geometry = pin.buildGeomFromUrdfString(self.model, card.urdf.text, pin.COLLISION)
        self.names = [o.name for o in self.geometry.geometryObjects]

    def placements(self, config: np.ndarray) -> dict[str, pin.SE3]:
        data, geometry_data = self.model.createData(), self.geometry.createData()
        q = reference3d_for(self.card).configuration(config)
        pin.forwardKinematics(self.model, data, q)
        pin.updateGeometryPlacements(self.model, data, self.geometry, geometry_data)
        return {o.name: geometry_data.oMg[i] for i, o in enumerate(self.geometry.geometryObjects)}

    def distance(self, placements: dict, a: str, b: str) -> float:
        ga, gb = (self.geometry.geometryObjects[self.names.index(n)].geometry for n in (a, b))
        return coal.distance(ga, coal.Transform3s(placements[a].rotation, placements[a].translation), gb,
                             coal.Transform3s(placements[b].rotation, placements[b].translation),
                             coal.DistanceRequest(), coal.DistanceResult())

    def plane_distance(self, placements: dict, a: str, normal: np.ndarray, offset: float) -> float:
        shape = self.geometry.geometryObjects[self.names.index(a)].geometry
        return coal.distance(shape, coal.Transform3s(placements[a].rotation, placements[a].translation),
                             coal.Halfspace(normal, offset), coal.Transform3s(), coal.DistanceRequest(),
                             coal.DistanceResult())

    def slope_offset(self, config: np.ndarray, terrain: Terrain) -> float:
        """The slope plane through the front wheels' points nearest it (thin discs, Pinocchio's placements)."""
        data = self.model.createData()
        pin.framesForwardKinematics(self.model, data, reference3d_for(self.card).configuration(config))
        n, heights = terrain.normal, []
        for wheel in self.card.wheels:
            placement = data.oMf[self.model.getFrameId(wheel.link, pin.FrameType.BODY)]
            axis = placement.rotation @ np.array(self.card.urdf.joints[wheel.joint].axis)
            in_plane = n - (n @ axis) * axis
            heights.append(n @ (placement.translation - wheel.radius_m * in_plane / np.linalg.norm(in_plane)))
        return float(min(heights))


TERRAIN = Terrain(math.radians(30))


@pytest.fixture(scope="module")
def optima(tmp_path_factory: pytest.TempPathFactory) -> tuple[Independent, OptimisationResult3D, OptimisationResult3D]:
    shaped = load_card(_shaped_thesis(tmp_path_factory.mktemp("shaped") / "thesis"))
    return Independent(shaped), optimise3d(load_card(), TERRAIN, "max"), optimise3d(shaped, TERRAIN, "max")


def _body_and_limbs(check: Independent) -> list[tuple[str, str]]:
    body = [n for n in check.names if n.startswith("body")]
    return [(b, n) for b in body for n in check.names if "lower" in n or "wheel" in n]


def test_without_the_shapes_the_best_folds_a_leg_into_the_body(optima) -> None:
    check, plain, _ = optima
    placements = check.placements(plain.indicators.pose.config)
    overlapping = [pair for pair in _body_and_limbs(check) if check.distance(placements, *pair) <= 0.0]
    assert ("body_1", "rear_left_wheel_link_0") in overlapping and ("body_1", "rear_right_wheel_link_0") in overlapping


def test_with_the_shapes_the_optimum_is_drivable(optima) -> None:
    check, plain, shaped = optima
    card = check.card
    assert shaped.max_violation <= VIOLATION_TOLERANCE
    assert shaped.value_J < plain.value_J - 1e-3
    assert any(name.startswith("self_clear_body_1_rear") for name in shaped.binding_constraints)
    config = shaped.indicators.pose.config
    placements = check.placements(config)
    for pair in _body_and_limbs(check):
        assert check.distance(placements, *pair) >= card.self_collision_margin_m - 1e-6, pair
    offset = check.slope_offset(config, TERRAIN)
    for name in check.names:
        if "wheel" not in name:
            ground = check.plane_distance(placements, name, np.array([0.0, 0.0, 1.0]), 0.0)
            slope = check.plane_distance(placements, name, TERRAIN.normal, offset)
            assert min(ground, slope) >= card.collision_margin_m - 1e-6, name


def test_a_link_with_one_shape_keeps_its_joint_point_checked(tmp_path: Path) -> None:
    """A link's only collision shape is named after the link, as the clearance point at its
    frame origin (the joint) is: both must be checked, under names of their own."""
    from admissible_energy.dynamics.robot.indicators3d import evaluate3d
    from admissible_energy.optim.feasibility import reference_constraints3d
    from admissible_energy.optim.robot_geometry import geometry

    card = load_card(_shaped_thesis(tmp_path / "shaped"))
    ind = evaluate3d(card, Terrain(math.radians(30)))
    cons = reference_constraints3d(card, geometry(card), ind)
    for kind in ("ground", "slope"):
        point, shape = f"clear_{kind}_front_left_lower_link", f"clear_{kind}_shape_front_left_lower_link"
        assert point in cons and shape in cons
        assert cons[point] != pytest.approx(cons[shape], abs=1e-6)
