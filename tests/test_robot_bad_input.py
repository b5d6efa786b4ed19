"""Bad robot descriptions and 3-D options: one line naming what is wrong, exit code 2.

Each case copies a shipped robot (URDF and card) into a temporary folder, breaks one
thing and runs ``admissible evaluate --robot``; the message must be a single line naming
the field or element, and the same error must come from :func:`load_card` in Python.
"""

from __future__ import annotations

import math
import re
import shutil
from pathlib import Path
from typing import Callable

import numpy as np
import pytest

from admissible_energy.dynamics.errors import InputError, RobotCardError
from admissible_energy.dynamics.indicators import evaluate
from admissible_energy.dynamics.platform import load_platform
from admissible_energy.dynamics.robot.card import builtin_card_path, load_card
from admissible_energy.dynamics.robot.indicators3d import evaluate3d
from admissible_energy.dynamics.robot.terrain import Terrain
from admissible_energy.optim.robot_problem import optimise3d


def _copy(tmp_path: Path, robot: str = "rocker_bogie") -> Path:
    folder = tmp_path / robot
    shutil.copytree(builtin_card_path(robot).parent, folder, ignore=shutil.ignore_patterns("__pycache__"))
    return folder


def _edit(path: Path, old: str, new: str, count: int = 1) -> None:
    text = path.read_text(encoding="utf-8")
    assert old in text, old
    path.write_text(text.replace(old, new, count), encoding="utf-8")


def _drop_table(path: Path, header: str) -> None:
    """Remove a [table] and its lines from a card."""
    text = path.read_text(encoding="utf-8")
    pattern = re.escape(header) + r"\n(?:(?!\[).*\n)*"
    assert re.search(pattern, text), header
    path.write_text(re.sub(pattern, "", text, count=1), encoding="utf-8")


def _edit_in(path: Path, section: str, old: str, new: str) -> None:
    """Replace the first ``old`` after the line ``section`` of a card or URDF."""
    text = path.read_text(encoding="utf-8")
    start = text.index(section)
    at = text.index(old, start)
    path.write_text(text[:at] + new + text[at + len(old):], encoding="utf-8")


CHASSIS_INERTIA = 'ixx="0.09125000000000001" ixy="0" ixz="0" iyy="0.19125" iyz="0" izz="0.26"'
KNEE_LIMITS = "limits_deg = { value = [-30.0, 45.0]"
WIDTH_LINE = 'width_m = { value = 0.08, provenance = "estimated", source = "example design: 8 cm treads" }'
ALONG_THE_AXIS = '1.5707963267948966 0 0'  # turns a cylinder's z onto the wheel's -y axis


def _cylinder(folder: Path, radius: str = "0.1", length: str = "0.08", xyz: str = "0 0 0", rpy: str = ALONG_THE_AXIS,
              count: int = 1) -> None:
    """Give the front left wheel's link ``count`` collision cylinders."""
    shape = (f'<collision><origin xyz="{xyz}" rpy="{rpy}"/><geometry><cylinder radius="{radius}" '
             f'length="{length}"/></geometry></collision>')
    _edit(folder / "robot.urdf", '<link name="front_left_wheel">', '<link name="front_left_wheel">' + shape * count)


def _wheel_field(folder: Path, line: str) -> None:
    _edit(folder / "card.toml", WIDTH_LINE, WIDTH_LINE + "\n" + line)


def _cylinder_without_provenance(folder: Path) -> None:
    _edit(folder / "card.toml", '"link.*_wheel.*" =', '"link.*_wheel.[mi]*" = { provenance = "estimated", source = "x" }'
          '\n"link.*_wheel.com*" =')
    _cylinder(folder)
def _chassis_collision(folder: Path, inner: str) -> None:
    """Give the chassis a ``<collision>`` element with ``inner`` in it."""
    _edit(folder / "robot.urdf", '<link name="chassis">', f'<link name="chassis"><collision>{inner}</collision>')


def _mesh(folder: Path, vertices: str, scale: str = "") -> None:
    """Give the chassis a collision mesh, ``part.obj`` with ``v`` lines ``vertices``."""
    (folder / "part.obj").write_text(f"v {vertices}\nv 0 0.1 0\nf 1 2 3\n", encoding="utf-8")
    _chassis_collision(folder, f'<geometry><mesh filename="part.obj" {scale}/></geometry>')


CASES: dict[str, tuple[Callable[[Path], None], str]] = {
    "urdf_does_not_parse": (lambda f: _edit(f / "robot.urdf", "</robot>", "</robt>"), "not valid XML"),
    "urdf_joint_on_missing_link": (lambda f: _edit(f / "robot.urdf", '<parent link="chassis"/>',
                                                   '<parent link="hull"/>'), "'hull', which is not a link"),
    "card_names_missing_link": (lambda f: _edit(f / "card.toml", 'link = "front_left_wheel"',
                                                'link = "front_left_tyre"'), "wheels.front_left.link is 'front_left_tyre'"),
    "card_names_missing_joint": (lambda f: _edit(f / "card.toml", "[joints.bogie_right]", "[joints.bogie_middle]"),
                                 "joints.bogie_middle names a joint the URDF does not have"),
    "wheel_without_radius": (lambda f: _edit(f / "card.toml", 'radius_m = { value = 0.1, provenance = "estimated", '
                                             'source = "example design: 0.2 m wheels" }\nwidth_m', "width_m"),
                             "wheels.front_left.radius_m is missing"),
    "joint_with_no_role": (lambda f: _drop_table(f / "card.toml", "[joints.bogie_left]"),
                           "URDF joint 'bogie_left' has no role"),
    "kinematic_loop": (lambda f: _edit(f / "robot.urdf", "</robot>", '<joint name="loop" type="revolute">'
                                       '<parent link="right_bogie"/><child link="left_bogie"/><axis xyz="0 1 0"/>'
                                       '<limit lower="-1" upper="1" effort="0" velocity="0"/></joint></robot>'),
                       "kinematic loop"),
    "unknown_role": (lambda f: _edit(f / "card.toml", 'role = "passive"', 'role = "floppy"'),
                     "role is 'floppy'; allowed: locked, passive, coupled, spin"),
    "coupling_to_missing_leader": (lambda f: _edit(f / "card.toml", 'leader = "rocker_left"', 'leader = "rocker_mid"'),
                                   "leader is 'rocker_mid'"),
    "number_without_provenance": (lambda f: _edit(f / "card.toml", '"link.chassis.*" =', '"link.chassis.mass" ='),
                                  "URDF number 'link.chassis.com.x' has no provenance"),
    "parameter_disagrees_with_urdf": (lambda f: _edit(f / "card.toml", "value = 6.0", "value = 6.5"),
                                      "parameters.chassis_mass_kg = 6.5 gives link.chassis.mass"),
    "card_not_toml": (lambda f: _edit(f / "card.toml", "[robot]", "[robot"), "is not valid TOML"),
    "missing_urdf": (lambda f: (f / "robot.urdf").unlink(), "cannot be read: No such file or directory"),
    "unknown_field": (lambda f: _edit(f / "card.toml", "[approach]", "[approach]\nspeed_kmh = 3"),
                      "unknown field 'approach.speed_kmh'"),
    # Physically impossible or implausible robots, each named by its link, joint or field.
    "negative_principal_moment": (
        lambda f: _edit(f / "robot.urdf", CHASSIS_INERTIA, CHASSIS_INERTIA.replace('ixx="0.0', 'ixx="-0.0')),
        "URDF link 'chassis' inertia has principal moments [-0.09125, 0.19125, 0.26] kg m^2; every principal "
        "moment must be positive"),
    "indefinite_through_products": (
        lambda f: _edit(f / "robot.urdf", CHASSIS_INERTIA, CHASSIS_INERTIA.replace('ixy="0"', 'ixy="0.3"')),
        "URDF link 'chassis' inertia has principal moments [-0.162888, 0.26, 0.445388] kg m^2; every principal "
        "moment must be positive"),
    "triangle_inequality": (
        lambda f: _edit(f / "robot.urdf", CHASSIS_INERTIA, CHASSIS_INERTIA.replace('izz="0.26"', 'izz="0.5"')),
        "URDF link 'chassis' inertia has principal moments [0.09125, 0.19125, 0.5] kg m^2; the largest exceeds the "
        "sum of the other two, 0.2825, which no mass distribution does (triangle inequality)"),
    "radius_of_gyration_below_a_tenth_of_a_millimetre": (
        lambda f: _edit_in(f / "robot.urdf", '<link name="left_strut">', 'ixx="0.0011333333333333334" ixy="0" ixz="0" '
                           'iyy="0.0011333333333333334" iyz="0" izz="0.00013333333333333334"',
                           'ixx="1e-12" ixy="0" ixz="0" iyy="1e-12" iyz="0" izz="1e-12"'),
        "URDF link 'left_strut' inertia principal moment is 1e-12 kg m^2: with its mass 0.5 kg the radius of "
        "gyration is 1.41421e-06 m; it must lie in [0.0001, 10] m"),
    "inertia_without_mass": (lambda f: _edit(f / "robot.urdf", '<mass value="6.0"/>', '<mass value="0"/>'),
                             "URDF link 'chassis' inertia has principal moments [0.09125, 0.19125, 0.26] kg m^2 but "
                             "no mass; a part without mass has no inertia"),
    "mass_of_a_trillion_kg": (lambda f: _edit(f / "robot.urdf", '<mass value="6.0"/>', '<mass value="1e12"/>'),
                              "URDF link 'chassis' inertial mass is 1e+12; it must lie in [0.001, 10000] kg"),
    "negative_mass": (lambda f: _edit(f / "robot.urdf", '<mass value="6.0"/>', '<mass value="-6.0"/>'),
                      "URDF link 'chassis' inertial mass is -6; it must lie in [0.001, 10000] kg (0 for a link "
                      "without mass)"),
    "joint_a_kilometre_out": (lambda f: _edit(f / "robot.urdf", 'xyz="0.0 0.25 0.0"', 'xyz="0.0 1000.0 0.0"'),
                              "URDF joint 'rocker_left' origin y is 1000; it must lie in [-10, 10] m"),
    "com_a_kilometre_out": (lambda f: _edit(f / "robot.urdf", 'xyz="0.0 0.0 0.06"', 'xyz="0.0 0.0 1000"'),
                            "URDF link 'chassis' inertial origin z (the COM) is 1000; it must lie in [-10, 10] m"),
    "joint_limits_of_a_billion_degrees": (lambda f: _edit(f / "card.toml", KNEE_LIMITS, "limits_deg = { value = [-1e9, 1e9]"),
                                          "joints.front_left_knee.limits_deg is [-1e+09, 1e+09]; joint limits must lie "
                                          "in [-180, 180] degrees (one turn)"),
    "group_of_disjoint_limits": (
        lambda f: (_edit_in(f / "card.toml", "[joints.front_right_knee]", KNEE_LIMITS, "limits_deg = { value = [50.0, 60.0]"),
                   _edit_in(f / "card.toml", "[joints.front_right_knee]", "default_deg = { value = 0.0",
                            "default_deg = { value = 55.0")),
        "groups.knee joins joints whose limits do not overlap"),
    "card_speed_of_a_million_m_s": (lambda f: _edit(f / "card.toml", "speed_m_s = { value = 0.8", "speed_m_s = { value = 1e6"),
                                    "approach.speed_m_s is 1e+06; it must lie in [0.001, 100] m/s"),
    "wheel_radius_of_1e-30_m": (lambda f: _edit(f / "card.toml", "radius_m = { value = 0.1,", "radius_m = { value = 1e-30,"),
                                "wheels.front_left.radius_m is 1e-30; lengths and radii must lie in [0.001, 10] m"),
    "clearance_point_a_kilometre_out": (lambda f: _edit(f / "card.toml", "[[0.3, 0.2, -0.015]", "[[0.3, 1000.0, -0.015]"),
                                        "collision.chassis.points_m[0].y is 1000; it must lie in [-10, 10] m"),
    "margin_of_5_m": (lambda f: _edit(f / "card.toml", "stability_m = { value = 0.03", "stability_m = { value = 5.0"),
                      "margins.stability_m is 5; it must lie in [0, 1] m"),
    "tyre_wider_than_the_wheel": (lambda f: _wheel_field(f, 'tyre_radius_m = { value = 0.05, provenance = "estimated", '
                                                            'source = "x" }'),
                                  "wheels.front_left.tyre_radius_m is 0.05; it must be below the radius 0.1 m and at "
                                  "most half the width (0.04 m: a torus)"),
    "camber_limit_beyond_90": (lambda f: _wheel_field(f, 'camber_limit_deg = { value = 95, provenance = "estimated", '
                                                         'source = "x" }'),
                               "wheels.front_left.camber_limit_deg is 95; it must lie in (0, 90) degrees"),
    "cylinder_across_the_axis": (lambda f: _cylinder(f, rpy="0 0 0"),
                                 "its collision cylinder is tilted 90 deg from the spin axis of joint 'front_left_axle'"),
    "cylinder_off_the_axis": (lambda f: _cylinder(f, xyz="0 0 0.01"), "its centre lies 0.01 m off that axis"),
    "cylinder_disagrees_with_the_card": (lambda f: _cylinder(f, radius="0.12"),
                                         "wheels.front_left.radius_m is 0.1, the URDF's collision cylinder "
                                         "(link.front_left_wheel.collision.radius) says 0.12"),
    "two_cylinders_on_a_wheel": (lambda f: _cylinder(f, count=2),
                                 "URDF link 'front_left_wheel' has 2 collision cylinders"),
    "cylinder_of_zero_radius": (lambda f: _cylinder(f, radius="0"),
                                "URDF link 'front_left_wheel' collision 0 cylinder radius is 0; it must be positive (m)"),
    "cylinder_without_provenance": (_cylinder_without_provenance,
                                    "URDF number 'link.front_left_wheel.collision.radius' has no provenance"),
    "collision_shape_unknown": (lambda f: _chassis_collision(f, '<geometry><cone radius="0.1"/></geometry>'),
                                "URDF link 'chassis' collision 0 is a <cone>; supported: box, cylinder, sphere, "
                                "capsule, mesh"),
    "collision_without_geometry": (lambda f: _chassis_collision(f, ""),
                                   "URDF link 'chassis' collision 0 has 0 shapes in its <geometry>"),
    "collision_radius_negative": (lambda f: _chassis_collision(f, '<geometry><cylinder radius="-0.1" length="0.2"/>'
                                                                  '</geometry>'),
                                  "URDF link 'chassis' collision 0 cylinder radius is -0.1; it must be positive (m)"),
    "collision_box_of_two_edges": (lambda f: _chassis_collision(f, '<geometry><box size="0.1 0.2"/></geometry>'),
                                   "URDF link 'chassis' collision 0 box size is '0.1 0.2'; it must be 3 finite numbers"),
    "collision_origin_not_numbers": (lambda f: _chassis_collision(f, '<origin xyz="0 0 up"/><geometry><sphere '
                                                                     'radius="0.1"/></geometry>'),
                                     "URDF link 'chassis' collision 0 origin xyz is '0 0 up'; it must be 3 finite"),
    "collision_box_of_a_billion_metres": (lambda f: _chassis_collision(f, '<geometry><box size="1e9 1 1"/></geometry>'),
                                          "URDF link 'chassis' collision 0 (box) reaches 5e+08 m from its frame's "
                                          "origin; a robot's shapes reach at most 10 m"),
    "collision_sphere_20_m_off": (lambda f: _chassis_collision(f, '<origin xyz="20 0 0"/><geometry><sphere '
                                                                  'radius="0.1"/></geometry>'),
                                  "URDF link 'chassis' collision 0 (sphere) reaches 20.1 m from its frame's origin"),
    "mesh_scaled_a_billion": (lambda f: _mesh(f, "0 0 0\nv 0.1 0.1 0.1", 'scale="1e9 1e9 1e9"'),
                              "URDF link 'chassis' collision 0 (the box bounding its mesh) reaches 1.73205e+08 m "
                              "from its frame's origin; a robot's shapes reach at most 10 m"),
    "mesh_vertex_at_1e300": (lambda f: _mesh(f, "0 0 0\nv 1e300 0.1 0.1"),
                             "URDF link 'chassis' collision 0 (the box bounding its mesh) reaches 1e+300 m"),
    "mesh_scaled_to_nothing": (lambda f: _mesh(f, "0 0 0\nv 0.1 0.1 0.1", 'scale="0 1 1"'),
                               "URDF link 'chassis' collision 0 mesh scale is 0 1 1; each factor must be nonzero"),
    "point_mass_link": (lambda f: _edit(f / "robot.urdf", CHASSIS_INERTIA,
                                        'ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"'),
                        "URDF link 'chassis' inertia is zero with a mass of 6 kg; a part with mass has positive "
                        "principal moments, a frame neither mass nor inertia (a URDF link that is a frame needs no "
                        "<inertial>)"),
    "wheel_on_a_locked_joint": (lambda f: _edit(f / "card.toml", 'link = "front_left_wheel"', 'link = "left_strut"'),
                                "wheels.front_left.link 'left_strut' hangs from joint 'front_left_knee' of role "
                                "'locked'; a wheel's link must hang from a joint of role 'spin' (directly or through "
                                "fixed joints)"),
    "balanced_on_six_wheels": (lambda f: _edit(f / "card.toml", "[impact]", 'balanced = { value = true, provenance = '
                                               '"estimated", source = "s" }\n\n[impact]'),
                               "approach.balanced is true for 6 wheels; a robot balances on exactly two"),
    "base_pitch_limits_beyond_90": (lambda f: _edit(f / "card.toml", "[impact]", 'base_pitch_limits_deg = { value = '
                                                    '[-100, 100], provenance = "estimated", source = "s" }\n\n[impact]'),
                                    "approach.base_pitch_limits_deg is [-100, 100]; base pitch limits must lie within "
                                    "(-90, 90) degrees"),
    "wheel_spin_inertia_beyond_a_ring": (
        lambda f: _edit(f / "robot.urdf", '<inertia ixx="0.0018200000000000004" ixy="0" ixz="0" iyy="0.003" iyz="0" '
                        'izz="0.0018200000000000004"/>', '<inertia ixx="0.6" ixy="0" ixz="0" iyy="1.0" iyz="0" izz="0.6"/>'),
        "URDF link 'front_left_wheel' inertia about the spin axis of wheel 'front_left' is 1 kg m^2; a wheel of 0.6 kg "
        "and radius 0.1 m has a spin inertia of at most m r^2 = 0.006 kg m^2"),
    "duplicate_link": (lambda f: _edit(f / "robot.urdf", "</robot>", '<link name="left_bogie"/></robot>'),
                       "names link 'left_bogie' twice; each link must be named once"),
    "self_collision_margin_negative": (lambda f: _edit(f / "card.toml", "[margins]\n", "[margins]\nself_collision_m = "
                                                       '{ value = -0.01, provenance = "estimated", source = "s" }\n'),
                                       "margins.self_collision_m is -0.01; it must lie in [0, 1] m"),
}


@pytest.mark.parametrize("case", list(CASES))
def test_bad_description(case: str, tmp_path: Path, run_cli) -> None:
    break_it, expected = CASES[case]
    folder = _copy(tmp_path)
    break_it(folder)
    with pytest.raises(RobotCardError, match=re.escape(expected)):
        load_card(folder / "card.toml")
    run = run_cli(["evaluate", "--robot", str(folder / "card.toml"), "--q", "knee=0", "--angle", "30"])
    assert run.code == 2, run.err
    assert run.err.startswith("admissible: error: ") and run.err.count("\n") == 1, run.err
    assert expected in run.err
    assert "Traceback" not in run.err


def test_a_repeated_link_never_reaches_the_cpp_parser(tmp_path: Path, run_subprocess) -> None:
    """urdfdom (Pinocchio's URDF parser) writes lines of its own on stderr about a repeated
    link: the file is refused before it is parsed, in one line."""
    folder = _copy(tmp_path)
    CASES["duplicate_link"][0](folder)
    run = run_subprocess(["evaluate", "--robot", str(folder / "card.toml"), "--q", "knee=0", "--angle", "30"])
    assert run.code == 2 and run.out == ""
    assert run.err.startswith("admissible: error: ") and run.err.count("\n") == 1, run.err


@pytest.mark.parametrize("argv, expected", [
    (["--robot", "no_such_robot"], "no built-in robot 'no_such_robot'"),
    (["--robot", "missing/card.toml"], "card file 'missing/card.toml' cannot be read: No such file or directory"),
    (["--yaw", "95"], "slope yaw is 95 deg"),
    (["--side", "top"], "invalid choice: 'top'"),
    (["--q", "front_left_knee=ten"], "--q value for front_left_knee is 'ten'"),
    (["--q", "rear_knee=10"], "'rear_knee' is not a configurable joint or group"),
    (["--q", "nosuchjoint=20"], "'nosuchjoint' is not a configurable joint or group of"),
    (["--robot", "thesis_platform", "--q", "nosuchjoint=-500"], "'nosuchjoint' is not a configurable joint or group"),
    (["--q", "10,20"], "2 positional values"),
    (["--passive", "front_left_axle"], "only locked and passive joints switch"),
    (["--passive", "bogie_left", "--locked", "bogie_left"], "given both to --passive and --locked"),
    (["--q", "knee=1000"], "--q value for knee is 1000 deg; joint angles must lie in [-180, 180] degrees (one turn)"),
    (["--speed", "1e6"], "--speed is 1e+06; it must lie in [0.001, 100] m/s"),
    (["--speed", "1e-4"], "--speed is 0.0001; it must lie in [0.001, 100] m/s"),
    (["--angle", "95"], "--angle is 95; the obstacle angle must lie in [0.1, 90] degrees in 3-D, up to a vertical "
                        "step face, which the 3-D model evaluates (the planar model and every optimisation stop at 89.9"),
    (["--angle", "0.05"], "--angle is 0.05; the obstacle angle must lie in [0.1, 90] degrees"),
    (["--q", "front_left_knee=10,front_left_knee=20"], "--q names 'front_left_knee' twice; give each joint one value"),
    (["--q", "knee=10, knee=10"], "--q names 'knee' twice"),
    (["--q", "knee=10,front_right_knee=20"], "--q sets joint 'front_right_knee' twice (by 'knee' and "
                                             "'front_right_knee')"),
    (["--robot", "thesis_platform", "--q", "rear_left_elbow=10,rear_left_elbow=20"],
     "--q names 'rear_left_elbow' twice"),
])
def test_bad_3d_options(argv: list[str], expected: str, run_cli) -> None:
    base = {"--robot": "rocker_bogie", "--q": "knee=0", "--angle": "30"}
    args = list(argv)
    for option, value in base.items():
        if option not in args:
            args += [option, value]
    run = run_cli(["evaluate", *args])
    assert run.code == 2, run.err
    assert run.err.count("\n") == 1 and expected in run.err, run.err
    assert run.out == "" and "Traceback" not in run.err


def test_platform_with_robot_is_refused(run_cli, tmp_path: Path) -> None:
    run = run_cli(["evaluate", "--q", "45,45,-45,-45", "--angle", "30", "--yaw", "10", "--platform",
                   str(tmp_path / "p.toml")])
    assert run.code == 2 and "--platform describes the planar model" in run.err


def test_sweep_mixes_planar_and_3d_options(run_cli, tmp_path: Path) -> None:
    run = run_cli(["sweep", "--robot", "rocker_bogie", "--angles", "30", "--upper-link", "0.1", "--output",
                   str(tmp_path)])
    assert run.code == 2 and "belong to the planar sweep" in run.err


def test_optimising_against_a_step_face_is_refused(run_cli) -> None:
    run = run_cli(["optimise", "--robot", "rocker_bogie", "--objective", "max", "--angle", "90"])
    assert run.code == 2 and run.err.count("\n") == 1, run.err
    assert "--angle is 90; the obstacle angle must lie in [0.1, 89.9] degrees to be optimised against" in run.err
    assert "a 3-D evaluation takes up to 90 degrees" in run.err


def test_the_planar_and_the_3d_model_refuse_with_the_same_check(platform) -> None:
    """A joint beyond one turn, a speed outside [0.001, 100] m/s: the planar and the 3-D
    evaluation raise the same one-line error (the check of dynamics.plausibility)."""
    card = load_card()
    q = dict(zip(("RE", "RS", "FS", "FE"), np.radians([45.0, 45.0, -45.0, -45.0])))
    beyond = {**q, "FS": math.radians(-200.0)}
    with pytest.raises(InputError) as planar:
        evaluate(platform, list(beyond.values()), 0.4)
    with pytest.raises(InputError) as spatial:
        evaluate3d(card, Terrain(0.4), beyond)
    for info in (planar, spatial):
        assert "is -200 deg (-3.49066 rad); joint angles must lie in [-180, 180] degrees (one turn)" in str(info.value)
        assert "\n" not in str(info.value)
    with pytest.raises(InputError) as planar:
        evaluate(platform, list(q.values()), 0.4, 1e6)
    with pytest.raises(InputError) as spatial:
        evaluate3d(card, Terrain(0.4), None, 1e6)
    assert str(planar.value) == str(spatial.value) == ("speed is 1e+06; it must lie in [0.001, 100] m/s (beyond, "
                                                       "the rigid-contact impact model does not apply)")


def test_the_planar_and_the_3d_description_refuse_a_wheel_with_one_check(platform, tmp_path: Path) -> None:
    """A wheel spinning with 1e-4 kg m^2 on the thesis platform's 26 g, 45 mm wheel (more than
    a thin ring's m r^2): the platform and the card refuse it with the same bound."""
    with pytest.raises(RobotCardError) as spatial:
        folder = _copy(tmp_path, "thesis_platform")
        _edit(folder / "robot.urdf", 'ixx="1.4620053437999999e-05" ixy="0" ixz="0" iyy="2.436675573e-05" iyz="0" '
              'izz="1.4620053437999999e-05"', 'ixx="6e-05" ixy="0" ixz="0" iyy="1e-04" iyz="0" izz="6e-05"')
        load_card(folder / "card.toml")
    with pytest.raises(InputError) as planar:
        platform.replace(**{"rear.wheel.inertia_kg_m2": 1e-4})
    bound = ("is 0.0001 kg m^2; a wheel of 0.0261902 kg and radius 0.045 m has a spin inertia of at most m r^2 = "
             "5.30351e-05 kg m^2 (a thin ring; a solid disc has half)")
    assert str(planar.value).endswith(bound) and str(spatial.value).endswith(bound)
    assert "'rear.wheel.inertia_kg_m2'" in str(planar.value)
    # A drive rotor reflected through its gearbox spins with the wheel beyond the wheel's bound.
    driven = platform.with_drive_rotors(3.7e-4)
    assert driven.parameters["front.wheel.inertia_kg_m2"] == platform.parameters["front.wheel.inertia_kg_m2"] + 3.7e-4
    assert driven.replace(spins_locked=False).drive_rotor_inertia_kg_m2 == 3.7e-4
    assert "URDF link 'rear_left_wheel_link' inertia about the spin axis of wheel 'rear_left'" in str(spatial.value)


def test_only_the_3d_evaluation_takes_a_vertical_face() -> None:
    """The 3-D evaluation takes slopes up to a vertical step face; the planar model and
    every optimisation stop at 89.9 degrees, and the message says why."""
    assert Terrain(math.radians(90.0)).angle_rad == math.radians(90.0)
    with pytest.raises(InputError, match=r"slope angle is 90\.5; the obstacle angle must lie in \[0\.1, 90\] degrees "
                                         r"in 3-D, up to a vertical step face"):
        Terrain(math.radians(90.5))
    with pytest.raises(InputError, match=r"obstacle angle is 89\.95; the obstacle angle must lie in \[0\.1, 89\.9\]"):
        evaluate(load_platform(), np.radians([45.0, 45.0, -45.0, -45.0]), math.radians(89.95))
    with pytest.raises(InputError, match="to be optimised against: static stability"):
        optimise3d(load_card("rocker_bogie"), Terrain(math.radians(89.95)), "max")


def test_an_optimisation_without_a_feasible_start_names_the_closest(run_cli, tmp_path: Path) -> None:
    """On an 80-degree yawed slope no configuration of the thesis card is statically stable."""
    files = sorted(tmp_path.rglob("*"))
    run = run_cli(["optimise", "--robot", "thesis_platform", "--objective", "max", "--angle", "80", "--yaw", "10",
                   "--starts", "4"])
    assert run.code == 1, run.err
    assert run.out == "" and "Traceback" not in run.err
    assert run.err.startswith("admissible: error: no verified maximum of Ta") and run.err.count("\n") == 1, run.err
    for part in ("no NLP solve converged", "the start closest to meeting them, [rear_left_shoulder=",
                 " deg], has impact QP Ta = ", " J (first contact ", ") and violates stability_"):
        assert part in run.err, run.err
    assert sorted(tmp_path.rglob("*")) == files


def test_an_optimisation_whose_candidates_do_not_verify_names_the_best(monkeypatch) -> None:
    """The failure names the best configuration, both contact sets, both values and the reason."""
    import math

    import admissible_energy.optim.robot_problem as solve3d
    import admissible_energy.optim.robot_verification as verification
    from admissible_energy.dynamics.errors import SolveError
    from admissible_energy.dynamics.robot.card import load_card
    from admissible_energy.dynamics.robot.terrain import Terrain

    monkeypatch.setattr(verification, "VALUE_TOLERANCE", -1.0)  # no value agrees: every candidate fails
    with pytest.raises(SolveError) as raised:
        solve3d.optimise3d(load_card(), Terrain(math.radians(30), math.radians(10)), "max", n_starts=2)
    text = str(raised.value)
    assert "\n" not in text
    for part in ("the best solution found, [rear_left_shoulder=", " deg], has NLP Ta = ",
                 " J (first contact front_", "; active ground ", ") and impact QP Ta = ", "); impact QP gives Ta = "):
        assert part in text, text


@pytest.mark.parametrize("starts", ["0", "1001"])
def test_3d_starts_are_bounded_as_planar_ones(starts: str, run_cli) -> None:
    """Beyond 1,000 starts the starts alone would exhaust the memory; the bound is the planar one."""
    run = run_cli(["optimise", "--objective", "max", "--angle", "30", "--yaw", "5", "--starts", starts])
    assert run.code == 2 and run.err.count("\n") == 1 and "Traceback" not in run.err, run.err
    assert f"--starts is {starts}; it must be a whole number from 1 to 1000" in run.err


def test_3d_starts_are_bounded_from_python() -> None:
    import math

    from admissible_energy.dynamics.errors import InputError
    from admissible_energy.dynamics.robot.card import load_card
    from admissible_energy.dynamics.robot.terrain import Terrain
    from admissible_energy.optim.robot_problem import optimise3d

    with pytest.raises(InputError, match="number of starts is 2000; it must be a whole number from 1 to 1000"):
        optimise3d(load_card("rocker_bogie"), Terrain(math.radians(30)), "max", n_starts=2000)
