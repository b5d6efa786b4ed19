"""Upkie, the shipped two-wheeled biped from a public URDF, end to end.

The card loads its URDF as published (less mesh visuals and placeholder inertias of
frames), its wheels are tyre links fixed below the spin joints, and the 3-D model equals
Pinocchio on it. Two wheels cannot hold it up: it meets the slope balanced, its COM above
the wheels' contact line (checked on Pinocchio's kinematics, independently of the pose
solve), and a two-wheeled card that does not say so is refused with one line. Evaluate
and optimise run from the command line, and the optimum is verified again here.
"""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from admissible_energy.dynamics.errors import PoseError
from admissible_energy.dynamics.robot.card import builtin_card_path, load_card
from admissible_energy.dynamics.robot.indicators3d import evaluate3d
from admissible_energy.dynamics.robot.pose import resolve_joints
from admissible_energy.dynamics.robot.reference3d import RobotReference
from admissible_energy.dynamics.robot.terrain import GROUND_NORMAL, Terrain
from admissible_energy.optim.feasibility import check_feasibility3d, reference_constraints3d
from admissible_energy.optim.robot_geometry import geometry
from admissible_energy.optim.solve import VIOLATION_TOLERANCE

from test_model3d_pinocchio import SEED, RTOL, _check_robot

#: A mirrored crouch, feasible from 10 to 30 degrees: the right leg's joints turn the other
#: way round (see the card).
CROUCH = {"left_hip": math.radians(-20.0), "left_knee": math.radians(40.0),
          "right_hip": math.radians(20.0), "right_knee": math.radians(-40.0)}


@pytest.fixture(scope="module")
def card():
    return load_card("upkie")


def _copy(tmp_path: Path, robot: str) -> Path:
    folder = tmp_path / robot
    shutil.copytree(builtin_card_path(robot).parent, folder, ignore=shutil.ignore_patterns("__pycache__"))
    return folder


def _off_balance(ref: RobotReference, config: np.ndarray, card) -> float:
    """Horizontal distance (m) of Pinocchio's COM from the line through the wheels' ground contacts."""
    com, _ = ref.com(config)
    a, b = (ref.wheel_contact(config, w, GROUND_NORMAL)[0] for w in card.wheels)
    e = (b - a)[:2] / np.linalg.norm((b - a)[:2])
    d = (com - a)[:2]
    return float(e[0] * d[1] - e[1] * d[0])


def test_the_card_loads_its_published_urdf(card) -> None:
    assert card.name == "Upkie two-wheeled biped" and card.balanced
    assert [(w.name, w.link, w.joint) for w in card.wheels] == [("left", "left_wheel_tire", "left_wheel"),
                                                                ("right", "right_wheel_tire", "right_wheel")]
    # The tyre's collision cylinder gives radius, width and disc centre; nothing to warn about.
    assert all((w.radius_m, w.width_m, w.centre_offset_m) == (0.05, 0.04, 0.0) for w in card.wheels)
    assert card.warnings == () and card.urdf.notes == ()
    assert sum(link.mass for link in card.urdf.links.values()) == pytest.approx(5.33122, abs=1e-9)
    assert card.given == ("left_hip", "left_knee", "right_hip", "right_knee") and not card.groups
    text = (builtin_card_path("upkie").parent / "robot.urdf").read_text(encoding="utf-8")
    assert "b16cef4816a897e969a908b22a4818f4e20f6939" in text and "<mesh" not in text
    assert (builtin_card_path("upkie").parent / "LICENSE").read_text(encoding="utf-8").lstrip().startswith(
        "Apache License")


def test_the_3d_model_equals_pinocchio(card) -> None:
    assert _check_robot(str(builtin_card_path("upkie")), SEED) < RTOL


def test_a_wheel_frame_turned_by_a_fixed_joint_is_the_same_wheel(tmp_path: Path) -> None:
    """The rover's front left wheel named by a frame fixed to its link at a skew orientation:
    the model still equals Pinocchio (whose axis is its Jacobian's spin column), and every
    indicator is the rover's own."""
    folder = _copy(tmp_path, "rocker_bogie")
    urdf, toml = folder / "robot.urdf", folder / "card.toml"
    urdf.write_text(urdf.read_text(encoding="utf-8").replace("</robot>", (
        '<link name="front_left_tyre"/><joint name="front_left_tyre_fix" type="fixed"><parent link="front_left_wheel"/>'
        '<child link="front_left_tyre"/><origin xyz="0 0 0" rpy="0.3 -0.7 1.1"/></joint></robot>')), encoding="utf-8")
    text = toml.read_text(encoding="utf-8").replace('link = "front_left_wheel"', 'link = "front_left_tyre"')
    text = text.replace("[provenance]\n", '[provenance]\n"*tyre*" = { provenance = "estimated", source = "a frame" }\n')
    toml.write_text(text, encoding="utf-8")
    turned, rover = load_card(toml), load_card("rocker_bogie")
    assert turned.wheels[0].joint == "front_left_axle" and turned.wheels[0].axis != rover.wheels[0].axis
    assert _check_robot(str(toml), SEED) < RTOL
    terrain = Terrain(math.radians(30.0), math.radians(20.0))
    a, b = evaluate3d(turned, terrain), evaluate3d(rover, terrain)
    assert a.pose.touching == b.pose.touching and a.active_contacts == b.active_contacts
    for name in ("T", "Ta", "Tc", "Ta_com", "Ta_ul", "T_post"):
        assert getattr(a, name) == pytest.approx(getattr(b, name), rel=1e-12, abs=1e-12), name
    np.testing.assert_allclose(a.pose.config, b.pose.config, atol=1e-12)


@pytest.mark.parametrize("joints", [None, CROUCH], ids=["neutral", "crouch"])
def test_it_meets_the_slope_balanced(card, joints) -> None:
    ind = evaluate3d(card, Terrain(math.radians(10.0)), joints)
    ref = RobotReference(card)
    config = ind.pose.config
    assert abs(_off_balance(ref, config, card)) < 1e-9
    assert all(abs(ref.wheel_contact(config, w, GROUND_NORMAL)[1]) < 1e-9 for w in card.wheels)
    assert ind.pose.touching == ("left", "right")
    cons = reference_constraints3d(card, geometry(card), ind)
    # Along the axle the COM is halfway between the wheels: 0.1524 m from each, less the margin.
    for name in ("stability_flat_left", "stability_flat_right", "stability_slope_left", "stability_slope_right"):
        assert cons[name] == pytest.approx(0.1524 - card.stability_margin_m, abs=1e-9), name
    assert check_feasibility3d(card, ind).feasible


def test_the_balance_sets_the_pitch(card) -> None:
    """Bending the knees moves the COM; the balance pitches the base to keep it over the wheels."""
    neutral = evaluate3d(card, Terrain(math.radians(10.0))).pose.config[4]
    crouch = evaluate3d(card, Terrain(math.radians(10.0)), CROUCH).pose.config[4]
    assert abs(math.degrees(neutral - crouch)) > 1.0


def test_the_base_pitch_stays_short_of_a_fall(card) -> None:
    """Legs swung back by 72 degrees pitch the balanced base 66 degrees nose up, beyond the
    1 rad at which Upkie's software declares a fall: evaluated, and marked by how much."""
    swung = {"left_hip": math.radians(-72.0), "left_knee": 0.0, "right_hip": math.radians(72.0), "right_knee": 0.0}
    ind = evaluate3d(card, Terrain(math.radians(10.0)), swung)
    pitch = ind.pose.config[4]
    assert card.pitch_limits_rad == pytest.approx((-1.0, 1.0), abs=1e-9) and pitch < -1.0
    assert check_feasibility3d(card, ind).violations == pytest.approx({"base_pitch_lower": -1.0 - pitch}, abs=1e-8)


def test_two_wheels_without_balance_are_refused(tmp_path: Path, run_cli) -> None:
    folder = _copy(tmp_path, "upkie")
    toml = folder / "card.toml"
    lines = toml.read_text(encoding="utf-8").splitlines(keepends=True)
    toml.write_text("".join(line for line in lines if not line.startswith("balanced =")), encoding="utf-8")
    expected = ("2 wheels cannot fix 3 unknowns (height, roll, pitch and 0 settling joints); a robot on two wheels "
                "stands only balanced: state [approach] balanced = true in its card")
    with pytest.raises(PoseError, match=expected.replace("(", r"\(").replace(")", r"\)").replace("[", r"\[")
                       .replace("]", r"\]")):
        evaluate3d(load_card(toml), Terrain(math.radians(10.0)))
    run = run_cli(["evaluate", "--robot", str(toml), "--q", "default", "--angle", "10"])
    assert run.code == 2 and run.err.startswith("admissible: error: ") and run.err.count("\n") == 1, run.err
    assert expected in run.err and "Traceback" not in run.err
    assert sorted(p.name for p in folder.iterdir()) == ["LICENSE", "card.toml", "robot.urdf"]


def test_evaluate_from_the_command_line(card, run_cli) -> None:
    run = run_cli(["evaluate", "--robot", "upkie", "--q", "left_hip=-20,left_knee=40,right_hip=20,right_knee=-40",
                   "--angle", "20", "--yaw", "10", "--json"])
    assert run.code == 0, run.err
    payload = json.loads(run.out)
    ind = evaluate3d(card, Terrain(math.radians(20.0), math.radians(10.0)), CROUCH)
    assert payload["Ta"] == pytest.approx(ind.Ta, rel=1e-12) and 0.0 < ind.Ta < ind.T
    assert payload["first_contact"] == ["left"] and payload["warnings"] == []
    assert payload["base_pitch_deg"] == pytest.approx(math.degrees(ind.pose.config[4]), abs=1e-12)
    assert payload["joints_deg"] == pytest.approx({k: math.degrees(v) for k, v in CROUCH.items()})


def test_optimise_from_the_command_line_is_verified(card, run_cli) -> None:
    run = run_cli(["optimise", "--robot", "upkie", "--objective", "max", "--angle", "30", "--starts", "2", "--json"])
    assert run.code == 0, run.err
    payload = json.loads(run.out)
    assert payload["max_violation"] <= VIOLATION_TOLERANCE and payload["binding_constraints"]
    joints = resolve_joints(card, {k: math.radians(v) for k, v in payload["joints_deg"].items()}, within_limits=True)
    ind = evaluate3d(card, Terrain(math.radians(30.0)), joints)
    assert ind.Ta == pytest.approx(payload["value_J"], rel=1e-9)
    assert check_feasibility3d(card, ind).feasible
    assert abs(_off_balance(RobotReference(card), ind.pose.config, card)) < 1e-9
    assert abs(ind.pose.config[4]) <= 1.0 + 1e-9
    # A maximum: above the feasible crouch's T_a on the same slope.
    crouch = evaluate3d(card, Terrain(math.radians(30.0)), CROUCH)
    assert check_feasibility3d(card, crouch).feasible and payload["value_J"] > crouch.Ta


def test_clearance_points_are_parts_not_frames(card) -> None:
    """Frames fixed to a wheel (hub, contact marker) and marker frames without mass or shape
    (IMU, anchors) are no clearance points; a link with a collision shape keeps its point,
    and the verification reports both under their own names."""
    geo = geometry(card)
    names = set(geo.point_names)
    assert {"imu", "left_anchor", "left_contact", "left_wheel_hub", "left_ankle_mj5208_rotor"}.isdisjoint(names)
    assert {"torso", "left_ankle_base", "right_ankle_base"} <= names
    cons = reference_constraints3d(card, geo, evaluate3d(card, Terrain(math.radians(10.0)), CROUCH))
    assert {"clear_ground_left_ankle_base", "clear_ground_shape_left_ankle_base"} <= set(cons)
    assert cons["clear_ground_left_ankle_base"] != cons["clear_ground_shape_left_ankle_base"]


def test_the_simulation_takes_a_balanced_robot_through_its_impact_and_stops(run_cli) -> None:
    """Upkie is simulated: it starts at the balanced pitch of the model's contact pose and
    coasts into the slope; its energy just after impact is T_a; the run stops after the
    impact window (no balance controller) and says so."""
    from admissible_energy.studies.validation.robots import shipped_robots

    assert "upkie" in shipped_robots()
    run = run_cli(["simulate", "--robot", "upkie", "--q", "default", "--angle", "15"])
    assert run.code == 0, run.err
    assert "(impact-only)" in run.out
    assert "ending      the run stopped after the impact window: the robot is balanced" in run.out
    run = run_cli(["simulate", "--robot", "upkie", "--q", "default", "--angle", "12", "--yaw", "10", "--json"])
    out = json.loads(run.out)
    assert run.code == 0 and out["status"] == "impact-only" and out["balanced"] is True
    assert abs(out["error"]) < 0.02 and out["other_contacts"] == []
    assert out["duration_s"] - out["t_impact_s"] < 0.1  # the impact window, not a climb to its top


def test_a_balanced_robot_meets_the_slope_at_its_balanced_pitch(card) -> None:
    """At impact the simulated base has the model's balanced pitch (not fallen forward or
    back while it settled), and asking for the climb's top is bad input."""
    import mujoco

    from admissible_energy.dynamics.errors import InputError
    from admissible_energy.dynamics.simulation.card_climb import simulate_card_climb
    from admissible_energy.dynamics.simulation.parameters import load_card_parameters

    params = load_card_parameters("upkie")
    terrain = Terrain(math.radians(15.0))
    pitch = evaluate3d(card, terrain).pose.config[4]
    result = simulate_card_climb(card, params, terrain)
    rec = result.recording
    k0 = int(np.searchsorted(rec.t, result.t_impact_s))
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, rec.qpos[k0, 3:7])
    assert abs(math.asin(-R.reshape(3, 3)[2, 0]) - pitch) < math.radians(0.1)
    assert abs(pitch) > math.radians(0.5)  # a pitch the balance sets, not zero
    assert result.status == "impact-only" and abs(result.error) < 0.02
    with pytest.raises(InputError, match="until is 'top' for 'Upkie two-wheeled biped', a balanced card"):
        simulate_card_climb(card, params, terrain, until="top")
