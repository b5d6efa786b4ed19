"""Bad input, degenerate configurations and failed solves.

Every bad input to a command gives exit code 2 and one line on stderr naming the field,
the value and what is allowed, never a traceback; the Python API raises errors derived
from :class:`dynamics.errors.AdmissibleError`. Degenerate configurations raise
:class:`PoseError`, never NaN. An infeasible optimisation exits 1 with the solver status.
"""

from __future__ import annotations

import copy
import math
import os
from pathlib import Path
from typing import Any, Callable

import numpy as np
import pytest

from admissible_energy.dynamics.errors import AdmissibleError, InputError, PlatformError, PoseError, SolveError
from admissible_energy.dynamics.indicators import evaluate
from admissible_energy.dynamics.platform import JOINTS, Platform, load_platform, parse_platform
from admissible_energy.optim.solve import optimise

from badinput import (
    EVALUATE,
    EXIT_FAILED,
    OPTIMISE,
    Q,
    UNUSED_DIR,
    Bad,
    argv_of,
    assert_one_line_error,
    bad_platform,
    delete,
    set_,
    value_at,
)

#: A coasting climb of the example rover: a robot card in MuJoCo.
ROVER_CLIMB = ("simulate", "--robot", "rocker_bogie", "--q", "default", "--angle", "30")

PLATFORM_CASES = [
    bad_platform("missing field", delete("body.mass_kg"), "platform field 'body.mass_kg' is missing"),
    bad_platform("missing section", delete("margins"), "'margins.stability_m' is missing"),
    bad_platform("missing value", delete("rear.upper.length_m.value"), "rear.upper.length_m.value is missing"),
    bad_platform("missing provenance", delete("front.wheel.radius_m.provenance"), "front.wheel.radius_m.provenance is missing"),
    bad_platform("missing name", delete("platform.name"), "'platform.name' must be a non-empty string"),
    bad_platform("empty name", set_("platform.name", " "), "'platform.name' must be a non-empty string"),
    bad_platform("section is a number", set_("platform", 5), "'platform.name' must be a non-empty string"),
    bad_platform("wrong type string", set_("body.mass_kg.value", "heavy"), "body.mass_kg.value must be a finite number, got 'heavy'"),
    bad_platform("wrong type bool", set_("rear.upper.mass_kg.value", True), "rear.upper.mass_kg.value must be a finite number, got True"),
    bad_platform("wrong type list", set_("body.com_x_m.value", [0.0]), "body.com_x_m.value must be a finite number"),
    bad_platform("not a table", set_("body.com_x_m", 0.0), "'body.com_x_m' must be a table"),
    bad_platform("rolling not bool", set_("approach.wheels_rolling.value", "yes"), "approach.wheels_rolling.value must be true or false"),
    bad_platform("nan value", set_("body.com_z_m.value", math.nan), "body.com_z_m.value must be a finite number, got nan"),
    bad_platform("inf value", set_("body.pitch_inertia_kg_m2.value", math.inf), "must be a finite number, got inf"),
    bad_platform("huge integer", set_("body.mass_kg.value", 10**400), "body.mass_kg.value must be a finite number"),
    bad_platform("zero mass", set_("rear.wheel.mass_kg.value", 0.0), "rear.wheel.mass_kg.value is 0.0; it must be positive"),
    bad_platform("negative mass", set_("body.mass_kg.value", -1.0), "body.mass_kg.value is -1.0; it must be positive"),
    bad_platform("zero inertia", set_("front.lower.inertia_kg_m2.value", 0.0), "front.lower.inertia_kg_m2.value is 0.0; it must be positive"),
    bad_platform("negative inertia", set_("body.pitch_inertia_kg_m2.value", -0.05), "body.pitch_inertia_kg_m2.value is -0.05; it must be positive"),
    bad_platform("zero length", set_("rear.upper.length_m.value", 0), "rear.upper.length_m.value is 0.0; it must be positive"),
    bad_platform("negative length", set_("front.lower.length_m.value", -0.1), "front.lower.length_m.value is -0.1; it must be positive"),
    bad_platform("negative radius", set_("front.wheel.radius_m.value", -0.05), "front.wheel.radius_m.value is -0.05; it must be positive"),
    bad_platform("com past link end", set_("front.upper.com_m.value", lambda d: 2.0 * value_at(d, "front.upper.length_m.value")),
                 "front.upper.com_m is", "it must lie on the link"),
    bad_platform("com behind joint", set_("rear.lower.com_m.value", -0.01), "rear.lower.com_m is -0.01; it must lie on the link"),
    bad_platform("total mass contradicts parts", set_("platform.total_mass_kg.value", lambda d: value_at(d, "platform.total_mass_kg.value") + 1.0),
                 "platform masses add up to", "platform.total_mass_kg"),
    bad_platform("shoulders swapped", set_("body.rear_shoulder_x_m.value", 0.5), "body.rear_shoulder_x_m (0.5) must be behind"),
    bad_platform("unknown key", set_("extra", {"x": 1}), "platform field 'extra' is not a known field"),
    bad_platform("unknown section key", set_("body.colour", "red"), "platform field 'body.colour' is not a known field"),
    bad_platform("unknown quantity key", set_("body.mass_kg.unit", "kg"), "'body.mass_kg' has unknown key 'unit'; allowed: value, provenance, source"),
    bad_platform("unknown nested table", set_("rear.middle", {"length_m": {"value": 0.1}}), "platform field 'rear.middle' is not a known field"),
    bad_platform("bad provenance", set_("body.mass_kg.provenance", "guessed"),
                 "body.mass_kg.provenance is 'guessed'; allowed: published, estimated, calibrated"),
    bad_platform("empty source", set_("rear.wheel.radius_m.source", ""), "rear.wheel.radius_m.source must be a non-empty string, got ''"),
    bad_platform("blank source", set_("rear.wheel.radius_m.source", "   "), "rear.wheel.radius_m.source must be a non-empty string"),
    bad_platform("source not text", set_("margins.stability_m.source", 42), "margins.stability_m.source must be a non-empty string, got 42"),
    bad_platform("joint limit equal", set_("joint_limits.RE_deg.value", [10.0, 10.0]),
                 "joint_limits.RE_deg.value is [10, 10]; the lower limit must be below the upper"),
    bad_platform("joint limit reversed", set_("joint_limits.FS_deg.value", [30, -30]), "joint_limits.FS_deg.value is [30, -30]"),
    bad_platform("joint limit one value", set_("joint_limits.RS_deg.value", [0.0]), "joint_limits.RS_deg.value must be [lower, upper] in degrees"),
    bad_platform("outline not points", set_("body.outline_m.value", [[0.1, 0.2, 0.3]]), "body.outline_m.value must be a list of [x, z] points"),
    bad_platform("negative speed", set_("approach.speed_m_s.value", -1.0), "approach.speed_m_s.value is -1.0; it must be positive"),
    bad_platform("negative margin", set_("margins.collision_m.value", -0.1), "margins.collision_m.value is -0.1; it must lie in [0, 1] m"),
    bad_platform("negative link radius", set_("platform.link_radius_m.value", -0.012),
                 "platform.link_radius_m.value is -0.012; it must be positive"),
    bad_platform("link thicker than its wheel", set_("platform.link_radius_m.value", 0.2),
                 "link_radius_m is 0.2 m; it must be less than rear.wheel.radius_m"),
    bad_platform("TOML does not parse", "[body\nmass_kg = ", "is not valid TOML"),
    bad_platform("TOML duplicate key", "a = 1\na = 2\n", "is not valid TOML"),
    bad_platform("TOML nested too deeply", "a = " + "[" * 5000, "nested too deeply"),
    bad_platform("not UTF-8", b"\xff\xfe[body]\n", "is not UTF-8 text"),
    bad_platform("empty file", "", "platform field 'body.mass_kg' is missing"),
    bad_platform("optimise unknown key", set_("body.colour", "red"), "'body.colour' is not a known field", command=OPTIMISE),
    bad_platform("urdf missing field", delete("front.upper.com_m"), "'front.upper.com_m' is missing",
                 command=("urdf", "--output", "{tmp}/robot.urdf")),
]

CLI_CASES = [
    Bad("Table 5.1 of another robot", ("table-5-1", "--robot", "upkie", "--output", "{tmp}/t"),
        ("argument --robot: table-5-1 works from the thesis's published measurements of its own platform, and robot "
         "'upkie' has none",)),
    Bad("calibration of another robot", ("calibrate", "--robot", "rocker_bogie", "--output", "{tmp}/c"),
        ("argument --robot: calibrate works from the thesis's published measurements",)),
    Bad("unreadable path", (*EVALUATE, "--platform", "{tmp}/missing.toml"), ("missing.toml' cannot be read: No such file or directory",)),
    Bad("platform is a directory", (*EVALUATE, "--platform", "{tmp}"), ("is not a regular file",)),
    Bad("q three values", ("evaluate", "--q", "45,45,-45", "--angle", "25"), ("--q needs 4 comma-separated joint angles RE,RS,FS,FE", "got 3")),
    Bad("q five values", ("evaluate", "--q", "45,45,-45,-45,0", "--angle", "25"), ("--q needs 4", "got 5")),
    Bad("q empty", ("evaluate", "--q", "", "--angle", "25"), ("--q is empty ('' names nothing); give a value",)),
    Bad("q non-number", ("evaluate", "--q", "45,abc,-45,-45", "--angle", "25"), ("--q value for RS is 'abc'; it must be a number of degrees",)),
    Bad("q nan", ("evaluate", "--q", "45,45,nan,-45", "--angle", "25"), ("--q value for FS is 'nan'; it must be a finite number",)),
    Bad("q inf", ("evaluate", "--q", "45,45,-45,-inf", "--angle", "25"), ("--q value for FE is '-inf'; it must be a finite number",)),
    Bad("q missing value", ("evaluate", "--angle", "25", "--q"), ("argument --q: expected one argument",)),
    Bad("angle 0", ("evaluate", *Q, "--angle", "0"), ("--angle is 0; the obstacle angle must lie in [0.1, 89.9] degrees",)),
    Bad("angle 90", ("evaluate", *Q, "--angle", "90"), ("--angle is 90; the obstacle angle must lie in [0.1, 89.9] degrees",)),
    Bad("angle negative", ("evaluate", *Q, "--angle", "-5"), ("--angle is -5; the obstacle angle must lie in [0.1, 89.9]",)),
    Bad("angle above 90", ("evaluate", *Q, "--angle", "120"), ("--angle is 120",)),
    Bad("angle non-number", ("evaluate", *Q, "--angle", "steep"), ("--angle must be a number, got 'steep'",)),
    Bad("angle nan", ("evaluate", *Q, "--angle", "nan"), ("--angle must be a finite number, got 'nan'",)),
    Bad("angle inf", ("evaluate", *Q, "--angle", "inf"), ("--angle must be a finite number, got 'inf'",)),
    Bad("speed 0", (*EVALUATE, "--speed", "0"), ("--speed is 0; it must lie in [0.001, 100] m/s",)),
    Bad("speed negative", (*EVALUATE, "--speed", "-1.5"), ("--speed is -1.5; it must lie in [0.001, 100] m/s",)),
    Bad("speed non-number", (*EVALUATE, "--speed", "fast"), ("--speed must be a number, got 'fast'",)),
    Bad("speed nan", (*EVALUATE, "--speed", "nan"), ("--speed must be a finite number, got 'nan'",)),
    Bad("unknown option", (*EVALUATE, "--foo", "1"), ("unrecognized arguments: --foo 1",)),
    Bad("missing q", ("evaluate", "--angle", "25"), ("the following arguments are required: --q",)),
    Bad("missing angle", ("evaluate", *Q), ("the following arguments are required: --angle",)),
    Bad("unknown command", ("teleport",), ("invalid choice: 'teleport'",)),
    Bad("no command", (), ("the following arguments are required: command",)),
    Bad("bad objective", ("optimise", "--objective", "maximum", "--angle", "40"), ("argument --objective: invalid choice: 'maximum'",)),
    Bad("bad indicator", (*OPTIMISE, "--indicator", "T"), ("argument --indicator: invalid choice: 'T'",)),
    Bad("starts 0", (*OPTIMISE, "--starts", "0"), ("--starts is 0; it must be a whole number from 1 to 1000",)),
    Bad("starts negative", (*OPTIMISE, "--starts", "-2"), ("--starts is -2; it must be a whole number from 1 to 1000",)),
    Bad("starts not integer", (*OPTIMISE, "--starts", "1.5"), ("argument --starts: invalid int value: '1.5'",)),
    Bad("table output not creatable", ("table-5-1", "--output", "/proc/admissible-nope"),
        ("--output '/proc/admissible-nope' cannot be created",)),
    Bad("calibrate output not creatable", ("calibrate", "--output", "/proc/admissible-nope"),
        ("--output '/proc/admissible-nope' cannot be created",)),
    Bad("calibrate workers 0", ("calibrate", "--output", UNUSED_DIR, "--workers", "0"),
        ("--workers is 0; it must be at least 1",)),
    Bad("calibrate ensemble size 0", ("calibrate", "--output", UNUSED_DIR, "--ensemble-size", "0"),
        ("--ensemble-size is 0; it must be a whole number from 1 to 500",)),
    Bad("ensemble with the 3-D model", (*EVALUATE, "--ensemble", "--yaw", "10"),
        ("--ensemble holds members of the planar platform (the thesis platform's calibration); robot "
         "'thesis_platform' in 3-D has no ensemble, so it cannot be combined with the 3-D options",)),
    Bad("evaluate with a missing ensemble", (*EVALUATE, "--ensemble", "/tmp/admissible-no-ensemble.csv"),
        ("ensemble file '/tmp/admissible-no-ensemble.csv' cannot be read",)),
    Bad("sweep output not creatable", ("sweep", "--angles", "20:40:2", "--output", "/proc/admissible-nope"),
        ("--output '/proc/admissible-nope' cannot be created",)),
    Bad("design output not creatable", ("design", "--angles", "40", "--output", "/proc/admissible-nope"),
        ("--output '/proc/admissible-nope' cannot be created",)),
    Bad("sweep empty range", ("sweep", "--angles", "20:40:0", "--output", UNUSED_DIR), ("--angles",)),
    Bad("sweep reversed range", ("sweep", "--angles", "40:20:3", "--output", UNUSED_DIR),
        ("must not exceed STOP",)),
    Bad("optimise angle 90", ("optimise", "--objective", "min", "--angle", "90"), ("--angle is 90",)),
    Bad("optimise missing objective", ("optimise", "--angle", "40"), ("the following arguments are required: --objective",)),
    Bad("urdf missing output", ("urdf",), ("the following arguments are required: --output",)),
    Bad("urdf output under a file", ("urdf", "--output", "/dev/null/robot.urdf"),
        ("--output '/dev/null' cannot be created: ",)),
    Bad("simulate output empty", ("simulate", *Q, "--angle", "30", "--output", ""), ("--output is empty",)),
    Bad("simulate animation empty", ("simulate", *Q, "--angle", "30", "--animate", ""),
        ("--animate is empty ('' names nothing)",)),
    Bad("simulate animation folder not writable", ("simulate", *Q, "--angle", "30", "--output", UNUSED_DIR,
                                                   "--animate", "/sys/climb.gif"), ("--animate '/sys' is not writable",)),
    Bad("simulate protocol with coast", ("simulate", *Q, "--angle", "30", "--protocol", "until-stall", "--drive", "coast"),
        ("--protocol until-stall drives the wheels; it cannot be given with --drive coast",)),
    Bad("simulate steepest with output", ("simulate", *Q, "--angle", "30", "--protocol", "steepest", "--output",
                                          UNUSED_DIR), ("--protocol steepest runs many climbs",)),
    Bad("simulate protocol with a robot", (*ROVER_CLIMB, "--protocol", "until-stall"),
        ("--protocol is for the planar platform",)),
    Bad("simulate tyre with a robot", (*ROVER_CLIMB, "--contact", "tyre"), ("--contact tyre is for the planar",)),
    Bad("simulate missing angle", ("simulate", *Q), ("--angle is required",)),
    Bad("simulate terrain param not a pair", ("simulate", *Q, "--terrain", "plateau", "--angle", "20",
                                              "--terrain-param", "height_m"), ("--terrain-param is 'height_m'",)),
    Bad("simulate terrain param unknown", ("simulate", *Q, "--terrain", "plateau", "--angle", "20",
                                           "--terrain-param", "width_m=1"), ("terrain plateau has no size 'width_m'",)),
    Bad("simulate plateau missing height", ("simulate", *Q, "--terrain", "plateau", "--angle", "20"),
        ("terrain plateau needs height_m",)),
    Bad("simulate step with angle", ("simulate", *Q, "--terrain", "step", "--angle", "20", "--terrain-param",
                                     "height_m=0.03"), ("--angle is refused with terrain step",)),
    Bad("simulate step as high as the wheel", ("simulate", *Q, "--terrain", "step", "--terrain-param", "height_m=0.2"),
        ("terrain step height_m is 0.2",)),
    Bad("simulate arc radius negative", ("simulate", *Q, "--terrain", "arc", "--terrain-param", "radius_m=-1",
                                         "--terrain-param", "end_angle_deg=50"), ("terrain radius_m is -1",)),
    Bad("simulate plateau lower than the wheel touches", ("simulate", *Q, "--terrain", "plateau", "--angle", "20",
                                                          "--terrain-param", "height_m=0.002"),
        ("terrain plateau height_m is 0.002", "touches a 20 deg slope 0.00271 m high")),
    Bad("simulate arc narrower than the wheel", ("simulate", *Q, "--terrain", "arc", "--terrain-param", "radius_m=0.01",
                                                 "--terrain-param", "end_angle_deg=50"),
        ("terrain radius_m is 0.01; a concave arc must be wider than the wheel radius (0.045 m)",)),
    Bad("simulate first of two slopes too short", ("simulate", *Q, "--terrain", "two-slopes", "--angle", "20",
                                                   "--terrain-param", "length_m=0.01", "--terrain-param",
                                                   "second_angle_deg=30"),
        ("terrain two-slopes length_m is 0.01", "only if length_m exceeds 0.0119 m")),
    Bad("mjcf arc narrower than the wheel", ("mjcf", "--terrain", "arc", "--terrain-param", "radius_m=0.045",
                                             "--terrain-param", "end_angle_deg=50", "--output", f"{UNUSED_DIR}/a.xml"),
        ("terrain radius_m is 0.045; a concave arc must be wider",)),
    Bad("simulate arc angle in degrees and rad", ("simulate", *Q, "--terrain", "arc", "--terrain-param", "radius_m=0.5",
                                                  "--terrain-param", "end_angle_deg=50", "--terrain-param",
                                                  "end_angle_rad=0.5"),
        ("terrain arc size end_angle_rad is given twice, as end_angle_deg and end_angle_rad; give one",)),
    Bad("simulate unknown terrain", ("simulate", *Q, "--angle", "20", "--terrain", "stairs"),
        ("argument --terrain: invalid choice: 'stairs'",)),
    Bad("simulate terrain with a robot", (*ROVER_CLIMB, "--terrain", "plateau", "--terrain-param", "height_m=0.1"),
        ("--terrain is for the planar platform",)),
    Bad("simulate unknown protocol", ("simulate", *Q, "--angle", "30", "--protocol", "forever"),
        ("argument --protocol: invalid choice: 'forever'",)),
    Bad("mjcf output not creatable", ("mjcf", "--output", "/proc/admissible-nope/robot.xml"),
        ("--output '/proc/admissible-nope' cannot be created",)),
    Bad("simulate robot thesis drive", (*ROVER_CLIMB, "--drive", "thesis", "--output", UNUSED_DIR),
        ("--drive thesis is the thesis platform's speed-controlled protocol", "a robot card's climb coasts")),
    Bad("simulate robot animation", (*ROVER_CLIMB, "--animate", "{tmp}/climb.gif"),
        ("--animate draws the planar platform's climb", "admissible mjcf --robot")),
    Bad("simulate robot timestep", (*ROVER_CLIMB, "--timestep", "1", "--output", UNUSED_DIR),
        ("--timestep is 1; it must lie in [1e-06, 0.01] s",)),
    Bad("simulate robot slope friction", (*ROVER_CLIMB, "--slope-friction", "7", "--output", UNUSED_DIR),
        ("slope friction is 7.0; it must lie in [0, 5]",)),
    Bad("simulate robot unknown joint", (*ROVER_CLIMB[:4], "wheelie=10", "--angle", "30"),
        ("'wheelie' is not a configurable joint or group of 'example six-wheeled rocker-bogie rover'",)),
    Bad("simulate robot yaw 90", (*ROVER_CLIMB, "--yaw", "90"), ("slope yaw is 90 deg; it must lie in (-90, 90)",)),
    Bad("simulate robot missing parameters", (*ROVER_CLIMB, "--sim-params", "{tmp}/missing.toml"),
        ("simulation parameters file", "missing.toml' cannot be read: No such file or directory")),
    Bad("simulate robot output empty", (*ROVER_CLIMB, "--output", ""), ("--output is empty",)),
    Bad("simulate robot servo beyond limits", (*ROVER_CLIMB[:4], "knee=60", "--angle", "30", "--joints", "servo",
                                              "--output", UNUSED_DIR),
        ("joint 'front_left_knee' is 60 deg", "outside its limits [-30, 45] deg", "joints.front_left_knee.limits_deg")),
    Bad("simulate platform with a 3-D option", ("simulate", *Q, "--angle", "30", "--yaw", "10", "--platform",
                                                "{tmp}/p.toml"),
        ("--platform describes the planar model; give --robot CARD.toml for the 3-D options",)),
    Bad("mjcf robot thesis drive", ("mjcf", "--robot", "rocker_bogie", "--drive", "thesis", "--output",
                                    f"{UNUSED_DIR}/rover.xml"), ("--drive thesis",)),
    Bad("mjcf robot unknown", ("mjcf", "--robot", "hovercraft", "--output", f"{UNUSED_DIR}/x.xml"),
        ("no built-in robot 'hovercraft'",)),
    Bad("validate robot unknown", ("validate", "--robot", "rocker_bogie,hovercraft", "--output", UNUSED_DIR),
        ("no built-in robot 'hovercraft'",)),
    Bad("validate robot with platform", ("validate", "--robot", "all", "--platform", "{tmp}/p.toml", "--output",
                                         UNUSED_DIR), ("--platform belongs to the planar study",)),
    Bad("validate robot repair", ("validate", "--robot", "all", "--repair", "--output", UNUSED_DIR),
        ("--repair belongs to the planar study's resumable table",)),
    Bad("validate robot empty", ("validate", "--robot", ",", "--output", UNUSED_DIR), ("--robot is empty",)),
    Bad("validate robot empty entry", ("validate", "--robot", "rocker_bogie,,thesis_platform", "--output", UNUSED_DIR),
        ("--robot is 'rocker_bogie,,thesis_platform': entry 2 is empty",)),
    Bad("validate robot twice", ("validate", "--robot", "rocker_bogie, rocker_bogie", "--output", UNUSED_DIR),
        ("--robot is 'rocker_bogie, rocker_bogie': 'rocker_bogie' is given twice; give each robot once",)),
    Bad("validate robot all and a name", ("validate", "--robot", "all,upkie", "--output", UNUSED_DIR),
        ("--robot is 'all,upkie': all names every built-in robot and takes no other",)),
    Bad("sweep robot climb", ("sweep", "--robot", "rocker_bogie", "--indicator", "climb", "--angles", "30",
                              "--output", UNUSED_DIR), ("--indicator is 'climb'; allowed for a robot card in 3-D",)),
    Bad("sweep yaws climb", ("sweep", "--indicator", "climb", "--angles", "30", "--yaws", "0:10:2", "--output",
                             UNUSED_DIR), ("--indicator is 'climb'; allowed for a robot card in 3-D",)),
    Bad("validate draws without like-for-like", ("validate", "--draws", "5", "--output", UNUSED_DIR),
        ("--draws is 5; it is the number of noise draws of --like-for-like, which is not given",)),
    Bad("validate pictures with draws", ("validate", "--pictures", "--draws", "3", "--output", UNUSED_DIR),
        ("--draws is 3",)),
    Bad("validate like-for-like grid", ("validate", "--like-for-like", "--grid", "tiny", "--output", UNUSED_DIR),
        ("--grid belongs to the full study",)),
    Bad("validate like-for-like workers", ("validate", "--like-for-like", "--workers", "2", "--output", UNUSED_DIR),
        ("--workers belongs to the full study",)),
    Bad("validate pictures seed", ("validate", "--pictures", "--seed", "3", "--output", UNUSED_DIR),
        ("--seed belongs to the full study",)),
    Bad("validate pictures backend", ("validate", "--pictures", "--backend", "serial", "--output", UNUSED_DIR),
        ("--backend belongs to the full study",)),
    Bad("validate pictures without plots", ("validate", "--pictures", "--no-plots", "--output", UNUSED_DIR),
        ("--no-plots cannot be given with --pictures: the pictures are figures",)),
    Bad("validate-climb output a file", ("validate-climb", "--configurations", "1", "--held-out", "0", "--output",
                                         "/dev/null"), ("--output '/dev/null' cannot be created: it exists and is not a folder",)),
    Bad("validate-climb output under a file", ("validate-climb", "--configurations", "1", "--held-out", "0",
                                               "--output", "/dev/null/climbs"), ("--output '/dev/null/climbs' cannot be created",)),
    Bad("wheels overlap", ("evaluate", "--q", "90,100,-100,-90", "--angle", "25"),
        ("configuration [RE=90, RS=100, FS=-100, FE=-90] puts the front wheel", "so the wheels do not overlap")),
    Bad("front wheel behind rear", ("evaluate", "--q", "0,180,180,0", "--angle", "25"),
        ("configuration [RE=0, RS=180, FS=180, FE=0] puts the front wheel behind", "beyond +-90 deg")),
]

#: A command that cannot apply to a robot says so, naming the robot and why.
ROBOT_CASES = [
    Bad("check-published of another robot", ("check-published", "--robot", "rocker_bogie"),
        ("argument --robot: check-published works from the thesis's published measurements of its own platform, and "
         "robot 'rocker_bogie' has none",)),
    Bad("urdf of a robot card", ("urdf", "--robot", "upkie", "--output", f"{UNUSED_DIR}/robot.urdf"),
        ("argument --robot: urdf writes the planar platform file as a URDF, and robot 'upkie' is a card whose URDF",)),
    Bad("thesis card of another robot", ("thesis-card", "--robot", "rocker_bogie", "--output", UNUSED_DIR),
        ("argument --robot: thesis-card builds the thesis platform's card", "robot 'rocker_bogie' has a card")),
    Bad("robot3d of one robot", ("robot3d", "--robot", "upkie", "--output", UNUSED_DIR),
        ("argument --robot: robot3d takes no robot 'upkie': it is the fixed study of the thesis platform's "
         "differential beside the rocker-bogie rover",)),
    Bad("schedule study of a balanced robot", ("schedule-study", "--robot", "upkie", "--output", UNUSED_DIR),
        ("--robot is 'upkie': schedule-study cannot schedule its climb", "no balance controller, so it cannot "
         "climb")),
    Bad("impact-ahead schedule of a card", ("schedule-study", "--robot", "rocker_bogie", "--schedule",
                                            "impact-ahead", "--output", UNUSED_DIR),
        ("--schedule is 'impact-ahead' with --robot 'rocker_bogie'; allowed: fixed, lookup, online, all",)),
    Bad("unknown schedule of a card", ("schedule-study", "--robot", "rocker_bogie", "--schedule", "Lookup",
                                       "--output", UNUSED_DIR),
        ("--schedule is 'Lookup'; allowed: fixed, lookup, online, all (with --robot 'rocker_bogie')",)),
    Bad("climb objective of a card", ("schedule-study", "--robot", "rocker_bogie", "--objective", "climb",
                                      "--output", UNUSED_DIR),
        ("--objective is 'climb' with --robot 'rocker_bogie'; allowed: ta, all",)),
    Bad("thesis drive of a card", ("schedule-study", "--robot", "rocker_bogie", "--drive", "thesis",
                                   "--output", UNUSED_DIR),
        ("--drive is 'thesis' with --robot 'rocker_bogie'; allowed: coast, all",)),
    Bad("one schedule of the planar study", ("schedule-study", "--robot", "thesis_platform", "--schedule", "lookup",
                                             "--output", UNUSED_DIR),
        ("--schedule is 'lookup'; the planar study runs every schedule (allowed: all)",)),
    Bad("validate-climb of another robot", ("validate-climb", "--robot", "rocker_bogie", "--output", UNUSED_DIR),
        ("argument --robot: validate-climb tests the planar climb indicator U_climb", "robot 'rocker_bogie' has no "
         "planar model")),
    Bad("evaluate rover ensemble", ("evaluate", "--robot", "rocker_bogie", "--q", "default", "--angle", "30",
                                    "--ensemble"), ("robot 'rocker_bogie' in 3-D has no ensemble",)),
    Bad("optimise upkie ensemble", ("optimise", "--robot", "upkie", "--objective", "max", "--angle", "20",
                                    "--ensemble"), ("robot 'upkie' in 3-D has no ensemble",)),
    Bad("design rover ensemble", ("design", "--robot", "rocker_bogie", "--angles", "30", "--param",
                                  "strut_length_m=0.15:0.2", "--ensemble", "--output", UNUSED_DIR),
        ("robot 'rocker_bogie' in 3-D has no ensemble", "(--robot, --param, --yaws)")),
    Bad("benchmark unknown robot", ("benchmark", "--robot", "hovercraft", "--output", UNUSED_DIR),
        ("no built-in robot 'hovercraft'",)),
    Bad("evaluate robot name too long for a file", ("evaluate", "--robot", "r" * 300, "--q", "default", "--angle", "30"),
        (f"no built-in robot '{'r' * 60}'; built-in: rocker_bogie, thesis_platform, upkie",)),
    Bad("schedule study output a file", ("schedule-study", "--objective", "ta", "--drive", "coast", "--output",
                                         "/dev/null"), ("--output '/dev/null' cannot be created: it exists and is not a folder",)),
    Bad("schedule study objective long", ("schedule-study", "--objective", "x" * 5000, "--output", UNUSED_DIR),
        (f"--objective is '{'x' * 60}'; allowed: ta, climb, all",)),
]

ALL_CASES = PLATFORM_CASES + CLI_CASES + ROBOT_CASES
SUBPROCESS_CASES = ("not UTF-8", "q nan", "wheels overlap")


def test_table_is_large() -> None:
    """The table covers at least 30 bad inputs, each with a distinct name."""
    assert len(ALL_CASES) >= 30
    assert len({c.name for c in ALL_CASES}) == len(ALL_CASES)


@pytest.mark.parametrize("case", ALL_CASES, ids=[c.name for c in ALL_CASES])
def test_bad_input_in_process(case: Bad, run_cli: Callable, tmp_path: Path, write_platform: Callable,
                              builtin_doc: dict[str, Any]) -> None:
    """Exit code 2, one line on stderr with the expected message, no traceback."""
    run = run_cli(argv_of(case, tmp_path, write_platform, builtin_doc))
    assert_one_line_error(run.code, run.out, run.err, case)
    assert not os.path.exists(UNUSED_DIR), "bad input created the output folder"


def test_bad_input_subprocess(run_subprocesses: Callable, tmp_path: Path, write_platform: Callable,
                              builtin_doc: dict[str, Any]) -> None:
    """Some of the table through the real command (run side by side)."""
    cases = [next(c for c in ALL_CASES if c.name == name) for name in SUBPROCESS_CASES]
    argvs = [argv_of(case, tmp_path, write_platform, copy.deepcopy(builtin_doc)) for case in cases]
    for case, run in zip(cases, run_subprocesses(argvs)):
        assert_one_line_error(run.code, run.out, run.err, case)


# --- Python API -----------------------------------------------------------------------

DEFAULT_Q = tuple(math.radians(v) for v in (45.0, 45.0, -45.0, -45.0))
API_CASES: list[tuple[str, Callable[[Platform], Any], type[AdmissibleError]]] = [
    ("q three values", lambda p: evaluate(p, DEFAULT_Q[:3], 0.4), InputError),
    ("q text", lambda p: evaluate(p, ["a", 0.7, -0.7, -0.7], 0.4), InputError),
    ("q nan", lambda p: evaluate(p, [math.nan, 0.7, -0.7, -0.7], 0.4), InputError),
    ("angle 0", lambda p: evaluate(p, DEFAULT_Q, 0.0), InputError),
    ("angle 90 deg", lambda p: evaluate(p, DEFAULT_Q, math.pi / 2), InputError),
    ("angle nan", lambda p: evaluate(p, DEFAULT_Q, math.nan), InputError),
    ("angle text", lambda p: evaluate(p, DEFAULT_Q, "steep"), InputError),
    ("speed 0", lambda p: evaluate(p, DEFAULT_Q, 0.4, 0.0), InputError),
    ("speed negative", lambda p: evaluate(p, DEFAULT_Q, 0.4, -1.0), InputError),
    ("speed text", lambda p: evaluate(p, DEFAULT_Q, 0.4, "fast"), InputError),
    ("unknown method", lambda p: evaluate(p, DEFAULT_Q, 0.4, method="simplex"), InputError),
    ("wheels overlap", lambda p: evaluate(_wide(p), np.radians([90, 100, -100, -90]), 0.4), PoseError),
    ("missing file", lambda p: load_platform("/nonexistent/platform.toml"), PlatformError),
    ("TOML does not parse", lambda p: parse_platform("a = ["), PlatformError),
    ("replace unknown", lambda p: p.replace(colour=1.0), PlatformError),
    ("objective", lambda p: optimise(p, "best", 0.7), InputError),
    ("indicator", lambda p: optimise(p, "max", 0.7, indicator="T"), InputError),
    ("unknown solver", lambda p: optimise(p, "max", 0.7, solvers=("snopt",)), InputError),
    ("no solver", lambda p: optimise(p, "max", 0.7, solvers=()), InputError),
    ("optimise angle", lambda p: optimise(p, "max", 0.0), InputError),
    ("optimise speed", lambda p: optimise(p, "max", 0.7, speed_m_s=-1.0), InputError),
    ("starts 0", lambda p: optimise(p, "max", 0.7, n_starts=0), InputError),
    ("starts shape", lambda p: optimise(p, "max", 0.7, starts=np.zeros((2, 3))), InputError),
    ("starts nan", lambda p: optimise(p, "max", 0.7, starts=np.full((1, 4), math.nan)), InputError),
]


@pytest.mark.parametrize(("call", "error"), [c[1:] for c in API_CASES], ids=[c[0] for c in API_CASES])
def test_api_typed_errors(platform: Platform, call: Callable[[Platform], Any], error: type[AdmissibleError]) -> None:
    """The Python API raises the typed error, an AdmissibleError with a one-line message."""
    with pytest.raises(error) as info:
        call(platform)
    assert isinstance(info.value, AdmissibleError)
    assert str(info.value) and "\n" not in str(info.value)


def test_error_hierarchy() -> None:
    """Input and platform errors are ValueErrors and AdmissibleErrors."""
    assert issubclass(PlatformError, InputError) and issubclass(InputError, ValueError)
    for error in (InputError, PlatformError, PoseError, SolveError):
        assert issubclass(error, AdmissibleError)


# --- degenerate configurations --------------------------------------------------------

def _wide(platform: Platform) -> Platform:
    """The platform with joint limits of a full turn: the degenerate configurations below
    lie outside the built-in platform's limits, where evaluate() refuses them."""
    return platform.replace(joint_limits_rad={j: (-math.pi, math.pi) for j in JOINTS})


def _coincident_wheels(platform: Platform) -> np.ndarray:
    """Straight limbs reaching from each shoulder to x = 0: the wheel centres coincide
    (or share x when the limbs differ), rad."""
    p = platform.parameters
    reach_r = p["rear.upper.length_m"] + p["rear.lower.length_m"]
    reach_f = p["front.upper.length_m"] + p["front.lower.length_m"]
    x_r, x_f = p["body.rear_shoulder_x_m"], p["body.front_shoulder_x_m"]
    if not (abs(x_r) < reach_r and abs(x_f) < reach_f):
        pytest.skip("the limbs cannot reach the middle of the body")
    return np.array([0.0, math.acos(-x_r / reach_r) - math.pi, math.pi - math.acos(x_f / reach_f), 0.0])


@pytest.mark.parametrize("q_deg", [(90, 100, -100, -90), (90, 110, -110, -90)])
def test_overlapping_wheels_raise_pose_error(platform: Platform, q_deg: tuple[float, ...]) -> None:
    """Overlapping wheels: PoseError naming the configuration and the required gap."""
    with pytest.raises(PoseError, match=r"puts the front wheel .* ahead of the rear one; at least .* is needed"):
        evaluate(_wide(platform), np.radians(q_deg), 0.4)


@pytest.mark.parametrize("q_deg", [(0, 180, 180, 0), (0, 150, -150, 0)])
def test_front_wheel_behind_raises_pose_error(platform: Platform, q_deg: tuple[float, ...]) -> None:
    """The front wheel behind the rear one (the body would rest upside down): PoseError."""
    with pytest.raises(PoseError, match=r"puts the front wheel behind .* beyond \+-90 deg"):
        evaluate(_wide(platform), np.radians(q_deg), 0.4)


def test_coincident_wheels_raise_pose_error(platform: Platform) -> None:
    """Wheel centres at the same x (the contact pose degenerates): PoseError, never NaN."""
    with pytest.raises(PoseError, match="configuration"):
        evaluate(_wide(platform), _coincident_wheels(platform), 0.4)


def test_no_nan_for_any_configuration(platform: Platform) -> None:
    """Over random joint angles (inside the limits, and over the full turn on a platform
    whose limits span it) evaluate() either raises PoseError or returns finite energies
    and impulses."""
    rng = np.random.default_rng(11)
    lo = np.array([platform.joint_limits_rad[j][0] for j in JOINTS])
    hi = np.array([platform.joint_limits_rad[j][1] for j in JOINTS])
    wide = _wide(platform)
    draws = [(platform, rng.uniform(lo, hi)) for _ in range(60)]
    draws += [(wide, rng.uniform(-math.pi, math.pi, 4)) for _ in range(60)]
    n_valid = 0
    for robot, q in draws:
        try:
            result = evaluate(robot, q, rng.uniform(math.radians(5.0), math.radians(85.0)))
        except PoseError as exc:
            assert "nan" not in str(exc).lower()
            continue
        n_valid += 1
        numbers = [result.T, result.Ta, result.Tc, result.Ta_com, result.Ta_ul, *result.impulses_Ns.values()]
        assert np.all(np.isfinite(numbers)), q
    assert n_valid > 0


# --- failed optimisation ---------------------------------------------------------------

@pytest.fixture
def infeasible_platform(write_platform: Callable, builtin_doc: dict[str, Any]) -> Path:
    """A platform whose collision margin (1 m) no configuration can keep."""
    builtin_doc["margins"]["collision_m"]["value"] = 1.0
    return write_platform(builtin_doc)


def test_infeasible_optimisation_api(infeasible_platform: Path) -> None:
    """optimise() raises SolveError carrying the solver status."""
    with pytest.raises(SolveError) as info:
        optimise(load_platform(infeasible_platform), "max", math.radians(40.0), n_starts=1)
    assert "Infeasible" in info.value.status
    assert "\n" not in str(info.value)


def test_infeasible_optimisation_in_process(infeasible_platform: Path, run_cli: Callable) -> None:
    """The command exits 1 with one line holding the status."""
    run = run_cli([*OPTIMISE, "--starts", "1", "--platform", str(infeasible_platform)])
    case = Bad("infeasible", (), ("no verified feasible maximum of Ta at 40 deg", "(status: Infeasible"))
    assert_one_line_error(run.code, run.out, run.err, case, EXIT_FAILED)


def test_infeasible_optimisation_subprocess(infeasible_platform: Path, run_subprocess: Callable) -> None:
    """``admissible optimise --objective max --angle 40 --platform F`` exits 1, one line, no traceback."""
    run = run_subprocess([*OPTIMISE, "--platform", str(infeasible_platform)])
    case = Bad("infeasible", (), ("(status: Infeasible",))
    assert_one_line_error(run.code, run.out, run.err, case, EXIT_FAILED)


def test_jit_without_a_compiler_is_an_input_error(monkeypatch) -> None:
    """optimise(jit=True) on a machine without gcc names what is missing."""
    from admissible_energy.optim import loop as _loop_module

    monkeypatch.setattr(_loop_module, "jit_available", lambda: "no gcc on PATH")
    with pytest.raises(InputError, match="needs a C compiler: no gcc on PATH"):
        optimise(load_platform(), "max", 0.7, jit=True)
