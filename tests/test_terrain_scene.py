"""The terrain profiles in the MuJoCo scene: heights by ray casts, the default slope unchanged."""

import math

import mujoco
import numpy as np
import pytest

from admissible_energy.dynamics.platform import load_platform
from admissible_energy.dynamics.simulation.mjcf import Scene, mjcf_text
from admissible_energy.dynamics.simulation.robot import build_robot
from admissible_energy.dynamics.simulation.terrain_scene import arc_chord_error_m
from admissible_energy.dynamics.simulation.parameters import load_parameters
from admissible_energy.dynamics.terrain_profile import build

FOOT = 1.0
PROFILES = {
    "slope": {"angle_deg": 30.0},
    "plateau": {"angle_deg": 25.0, "height_m": 0.15},
    "arc": {"radius_m": 0.6, "end_angle_deg": 50.0},
    "step": {"height_m": 0.08},
    "two-slopes": {"angle_deg": 10.0, "length_m": 0.4, "second_angle_deg": 35.0},
}
Q = (math.radians(45), math.radians(45), math.radians(-45), math.radians(-45))


@pytest.fixture(scope="module")
def setup():
    return load_platform(), load_parameters()


def ray_heights(robot, xs):
    """Height of the first terrain surface below (x, 0, 5), by mj_ray, with the robot moved away."""
    data = mujoco.MjData(robot.model)
    data.qpos[:] = robot.qpos(np.array([-20.0, 0.5, 0, *Q, 0, 0]))
    mujoco.mj_forward(robot.model, data)
    out = []
    geom = np.zeros(1, dtype=np.int32)
    for x in xs:
        dist = mujoco.mj_ray(robot.model, data, np.array([x, 0.0, 5.0]), np.array([0.0, 0.0, -1.0]), None, 1, -1, geom)
        assert geom[0] in robot.terrain_geoms
        out.append(5.0 - dist)
    return np.array(out)


@pytest.mark.parametrize("kind", PROFILES)
def test_scene_heights_equal_the_profile(setup, kind):
    platform, params = setup
    profile = build(kind, {**PROFILES[kind], "foot_x_m": FOOT})
    robot = build_robot(platform, params, Scene(Q, 0.5, FOOT, terrain=profile))
    xs = np.array([x for x in np.linspace(0.0, 3.5, 141)
                   if all(abs(x - p.x0_m) > 1e-3 for p in profile.pieces[1:])])
    expected = np.array([profile.height(x) for x in xs])
    tolerance = 1e-9
    if kind == "arc":
        sagitta = arc_chord_error_m(profile.pieces[1])
        assert sagitta < 4e-5 * 0.6  # 1-degree chords: R (1 - cos 0.5 deg)
        # the sagitta is normal to the chord: in height it is sagitta / cos(angle), largest at the end angle
        tolerance = sagitta / math.cos(math.radians(50.0)) + 1e-9
    heights = ray_heights(robot, xs)
    assert np.max(np.abs(heights - expected)) <= tolerance
    if kind == "arc":  # z(x) of a concave ramp is convex: its chords lie above it, never below
        assert np.all(heights >= expected - 1e-9) and np.max(heights - expected) > 1e-7


def test_a_wrong_angle_would_be_seen(setup):
    """The ray test can fail: a scene of 31 degrees is not the 30-degree profile."""
    platform, params = setup
    profile = build("slope", {"angle_deg": 30.0, "foot_x_m": FOOT})
    other = build("slope", {"angle_deg": 31.0, "foot_x_m": FOOT})
    robot = build_robot(platform, params, Scene(Q, 0.5, FOOT, terrain=other))
    xs = np.linspace(1.5, 3.0, 5)
    assert np.max(np.abs(ray_heights(robot, xs) - [profile.height(x) for x in xs])) > 1e-3


def test_the_default_scene_has_the_slope_plane(setup):
    platform, params = setup
    text = mjcf_text(platform, params, Scene(Q, 0.5, FOOT))
    assert 'name="slope" type="plane"' in text and 'body2="terrain"' not in text
    profile_text = mjcf_text(platform, params, Scene(Q, 0.5, FOOT, terrain=build("step", {"height_m": 0.1})))
    assert 'name="slope" type="box"' in profile_text and 'body2="terrain"' in profile_text


Q_DEG = (45.0, 45.0, -45.0, -45.0)


def test_plateau_climb_meets_the_slope_as_the_single_slope_does(setup):
    """Until the plateau's edge the terrain is the slope: the same first impact, a lower top."""
    from admissible_energy.dynamics.simulation.climb import simulate_climb

    platform, params = setup
    q, angle = np.radians(Q_DEG), math.radians(20.0)
    slope = simulate_climb(platform, params, q, angle, 2.0, keep_recording=False)
    plateau = simulate_climb(platform, params, q, angle, 2.0, keep_recording=False, terrain="plateau",
                             terrain_sizes={"height_m": 0.1})
    assert plateau.T_after_J == pytest.approx(slope.T_after_J, rel=1e-9)
    assert plateau.prediction.Ta_J == slope.prediction.Ta_J
    assert "terrain" not in slope.summary() and plateau.summary()["terrain"]["kind"] == "plateau"
    # the robot rolls onto the plateau: its COM rises by about the plateau's height, not the slope's climb
    assert plateau.height_gain_m < slope.height_gain_m
    assert plateau.height_gain_m == pytest.approx(0.1, abs=0.01)
    assert plateau.outcome == "top" and slope.outcome == "rolled back"


def test_low_step_is_met_at_its_edge_angle(setup):
    """A 10 mm step against a 45 mm wheel: the impact of a slope at acos((r - h) / r), within 2 %."""
    from admissible_energy.dynamics.simulation.climb import simulate_climb

    platform, params = setup
    r = platform.parameters["front.wheel.radius_m"]
    climb = simulate_climb(platform, params, np.radians(Q_DEG), None, 1.0, keep_recording=False, terrain="step",
                           terrain_sizes={"height_m": 0.01})
    assert math.radians(climb.angle_deg) == pytest.approx(math.acos((r - 0.01) / r))
    assert abs(climb.E_after_J / climb.prediction.Ta_J - 1.0) <= 0.02
    assert climb.prediction.Ta_J < 0.8 * climb.prediction.T_J  # the edge takes a real share


def test_simulate_command_climbs_a_terrain(run_cli, tmp_path):
    import json

    run = run_cli(["simulate", "--q", "45,45,-45,-45", "--terrain", "two-slopes", "--angle", "10",
                   "--terrain-param", "length_m=0.3", "--terrain-param", "second_angle_deg=30", "--json"])
    assert run.code == 0, run.err
    summary = json.loads(run.out)
    assert summary["terrain"]["kind"] == "two-slopes" and summary["angle_deg"] == pytest.approx(10.0)
    assert summary["terrain"]["sizes"]["second_angle_rad"] == pytest.approx(math.radians(30.0))
    text = run_cli(["simulate", "--q", "45,45,-45,-45", "--terrain", "step", "--terrain-param", "height_m=0.01",
                    "--output", str(tmp_path)])
    assert text.code == 0, text.err
    assert "terrain     step (foot_x_m=" in text.out and (tmp_path / "climb.png").exists()


def test_mjcf_command_writes_the_terrain(run_cli, tmp_path):
    out = tmp_path / "step.xml"
    run = run_cli(["mjcf", "--output", str(out), "--terrain", "step", "--terrain-param", "height_m=0.02"])
    assert run.code == 0, run.err
    model = mujoco.MjModel.from_xml_path(str(out))
    assert model.body("terrain").id > model.body("body").id  # the robot stays body 1
    bad = run_cli(["mjcf", "--output", str(tmp_path / "x.xml"), "--terrain", "arc", "--angle", "30",
                   "--terrain-param", "radius_m=0.5", "--terrain-param", "end_angle_deg=60"])
    assert bad.code == 2 and "--angle is refused with terrain arc" in bad.err
