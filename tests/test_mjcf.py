"""The MJCF export is the modelled robot: masses, inertias, geometry, and the impact model
evaluated on MuJoCo's own mass matrix and contact Jacobians.

MuJoCo computes the joint-space mass matrix of the 3-D robot (both sides, a floating
base) and finds the wheel contacts at the contact pose itself; restricted to symmetric
planar motion and put through the toolkit's impact QP, they must give the planar CasADi
model's T, T_a, T_a-ul, T_post and active contacts, on random configurations and random
platforms.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from admissible_energy.dynamics.errors import InputError
from admissible_energy.dynamics.indicators import evaluate
from admissible_energy.dynamics.model import model_functions
from admissible_energy.dynamics.platform import JOINTS, LIMBS, Platform
from admissible_energy.dynamics.simulation.impact_check import mujoco_impact, slope_foot_x
from admissible_energy.dynamics.simulation.mjcf import Scene, mjcf_text
from admissible_energy.dynamics.simulation.parameters import load_parameters, parse_parameters, to_toml
from admissible_energy.dynamics.simulation.robot import WHEELS, build_robot
from admissible_energy.dynamics.urdf import SIDES

from conftest import joint_bounds, random_links_and_com, valid_pose, vehicle_data

TOL = 1e-9
SEED = 20250301


@pytest.fixture(scope="module")
def params():
    return load_parameters()


def _cases(platform: Platform, n: int, seed: int) -> list[tuple[np.ndarray, float]]:
    """Random valid (q, theta) within the joint limits, slopes of 10-60 degrees."""
    rng = np.random.default_rng(seed)
    lo, hi = joint_bounds(platform)
    cases = []
    while len(cases) < n:
        q, theta = rng.uniform(lo, hi), math.radians(rng.uniform(10.0, 60.0))
        if valid_pose(platform, vehicle_data(platform, q, theta)):
            cases.append((q, theta))
    return cases


def _body_inertia(model: mujoco.MjModel, body: int) -> np.ndarray:
    """Inertia tensor (3, 3) of a body about its COM, in the body frame."""
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, model.body_iquat[body])
    R = R.reshape(3, 3)
    return R @ np.diag(model.body_inertia[body]) @ R.T


def test_masses_coms_and_pitch_inertias_are_the_platform_s(platform: Platform, params) -> None:
    robot = build_robot(platform, params, Scene((0.5, 0.8, -0.8, -0.5), 0.5))
    m, p = robot.model, platform.parameters
    assert abs(m.body_mass.sum() - platform.lumped_mass_kg()) < TOL
    assert abs(m.body_mass.sum() - platform.total_mass_kg) < 1e-3  # the platform's own check
    body = m.body("body").id
    assert abs(m.body_mass[body] - p["body.mass_kg"]) < TOL
    assert np.allclose(m.body_ipos[body], [p["body.com_x_m"], 0.0, p["body.com_z_m"]], atol=TOL, rtol=0)
    assert abs(_body_inertia(m, body)[1, 1] - p["body.pitch_inertia_kg_m2"]) < TOL
    for limb in LIMBS:
        for side, _ in SIDES:
            for seg, key in (("upper", f"{limb}.upper"), ("lower", f"{limb}.lower"), ("wheel", f"{limb}.wheel")):
                b = m.body(f"{limb}_{side}_{seg}_link").id
                assert abs(m.body_mass[b] - p[f"{key}.mass_kg"]) < TOL
                assert abs(_body_inertia(m, b)[1, 1] - p[f"{key}.inertia_kg_m2"]) < TOL
                com = p[f"{key}.com_m"] if seg != "wheel" else 0.0
                assert np.allclose(m.body_ipos[b], [com, 0.0, 0.0], atol=TOL, rtol=0)


def test_base_floats_and_collision_shapes_are_the_platform_s(platform: Platform, params) -> None:
    robot = build_robot(platform, params, Scene((0.5, 0.8, -0.8, -0.5), 0.5, joints="servo"))
    m = robot.model
    assert m.jnt_type[0] == mujoco.mjtJoint.mjJNT_FREE and m.jnt_bodyid[0] == m.body("body").id
    assert m.nv == 6 + 8 + 4
    for wheel in WHEELS:
        geom = m.geom(f"{wheel}_wheel")
        assert geom.type[0] == mujoco.mjtGeom.mjGEOM_CYLINDER
        limb = wheel.split("_")[0]
        assert abs(geom.size[0] - platform.parameters[f"{limb}.wheel.radius_m"]) < TOL
        assert abs(2 * geom.size[1] - params["wheel.width_m"]) < TOL
    assert m.geom("body_box").type[0] == mujoco.mjtGeom.mjGEOM_BOX
    assert m.geom("front_left_lower_capsule").type[0] == mujoco.mjtGeom.mjGEOM_CAPSULE


def test_actuator_limits_come_from_the_parameters(platform: Platform, params) -> None:
    robot = build_robot(platform, params, Scene((0.5, 0.8, -0.8, -0.5), 0.5, joints="servo", drive="thesis"))
    m = robot.model
    shoulder = m.actuator("front_left_shoulder_servo")
    assert shoulder.forcerange[1] == params["servo.shoulder_torque_N_m"] > 0
    assert m.actuator("rear_right_elbow_servo").forcerange[1] == params["servo.elbow_torque_N_m"]
    assert len(robot.drive_actuators) == 4 and len(robot.servo_actuators) == 8
    coasting = build_robot(platform, params, Scene((0.5, 0.8, -0.8, -0.5), 0.5))
    assert coasting.model.nu == 0
    rotor = m.body_inertia[m.body("front_left_wheel_link").id][1] - platform.parameters["front.wheel.inertia_kg_m2"]
    assert abs(rotor - params["drive.rotor_inertia_kg_m2"]) < TOL and rotor > 0


def _planar_mass_matrix(platform: Platform, params, q: np.ndarray, joints: str, drive: str = "coast"):
    _, _, _, g, _, _ = model_functions(True).impact_numeric(q, platform.vector(), 0.5, 1.0)
    robot = build_robot(platform, params, Scene(tuple(q), 0.5, 1.0, joints, drive))
    data = mujoco.MjData(robot.model)
    data.qpos[:] = robot.qpos(np.array(g))
    mujoco.mj_forward(robot.model, data)
    M = np.zeros((robot.model.nv, robot.model.nv))
    mujoco.mj_fullM(robot.model, data, M)
    S = robot.motion_map()[:, list(robot.planar_coords)]
    return S.T @ M @ S, list(robot.planar_coords), np.array(g)


@pytest.mark.parametrize("joints", ["free", "rigid"])
def test_mass_matrix_equals_the_planar_model_on_random_platforms(platform: Platform, params, joints: str) -> None:
    rng = np.random.default_rng(SEED)
    for _ in range(4):
        other = platform.replace(**random_links_and_com(rng, platform))
        q = _cases(other, 1, int(rng.integers(1 << 30)))[0][0]
        M_mj, coords, g = _planar_mass_matrix(other, params, q, joints)
        M, *_ = model_functions(True).impact_numeric(q, other.vector(), 0.5, 1.0)
        assert np.max(np.abs(M_mj - np.asarray(M)[np.ix_(coords, coords)])) < TOL


def test_engaged_drive_adds_the_rotor_to_the_wheels(platform: Platform, params) -> None:
    from admissible_energy.dynamics.simulation.climb import simulated_platform

    q = np.radians([45.0, 45.0, -45.0, -45.0])
    M_mj, coords, _ = _planar_mass_matrix(platform, params, q, "rigid", "thesis")
    heavier = simulated_platform(platform, params, "thesis")
    M, *_ = model_functions(True).impact_numeric(q, heavier.vector(), 0.5, 1.0)
    assert np.max(np.abs(M_mj - np.asarray(M)[np.ix_(coords, coords)])) < TOL
    assert heavier.parameters["front.wheel.inertia_kg_m2"] > platform.parameters["front.wheel.inertia_kg_m2"]


def test_welded_limbs_put_the_wheels_where_the_model_does(platform: Platform, params) -> None:
    for q, theta in _cases(platform, 3, SEED + 1):
        _, _, _, g, _, wheels = model_functions(True).impact_numeric(q, platform.vector(), theta, 1.0)
        robot = build_robot(platform, params, Scene(tuple(q), theta, slope_foot_x(platform, q, theta)))
        data = mujoco.MjData(robot.model)
        data.qpos[:] = robot.qpos(np.array(g))
        mujoco.mj_kinematics(robot.model, data)
        for limb, column in (("rear", 0), ("front", 1)):
            for side, sign in SIDES:
                centre = data.xpos[robot.wheel_bodies[f"{limb}_{side}"]]
                assert np.allclose(centre[[0, 2]], np.asarray(wheels)[:, column], atol=1e-12, rtol=0)
                assert abs(centre[1] - sign * platform.track_width_m / 2) < 1e-12


@pytest.mark.parametrize("spins_locked", [False, True])
def test_indicators_from_mujoco_equal_the_toolkit_s(platform: Platform, params, spins_locked: bool) -> None:
    seen = set()
    for q, theta in _cases(platform, 6, SEED + 2 + spins_locked):
        expected = evaluate(platform.replace(spins_locked=spins_locked), q, theta, 1.13)
        got = mujoco_impact(platform, params, q, theta, 1.13, spins_locked)
        assert got.n_contacts[("front_left", "slope")] >= 1 and got.n_contacts[("rear_right", "ground")] >= 1
        for name in ("T", "Ta", "Ta_ul", "T_post"):
            assert abs(getattr(got, name) - getattr(expected, name)) < TOL, name
        assert got.active_contacts == expected.active_contacts
        seen.update(got.active_contacts)
    assert "rear_ground" in seen  # both kinds of active set were compared


def test_mujoco_check_sees_a_different_robot(platform: Platform, params) -> None:
    q, theta = np.radians([45.0, 45.0, -45.0, -45.0]), math.radians(30.0)
    heavier = platform.replace(**{"body.pitch_inertia_kg_m2": 2 * platform.parameters["body.pitch_inertia_kg_m2"]})
    assert abs(mujoco_impact(heavier, params, q, theta, 1.13).Ta - evaluate(platform, q, theta, 1.13).Ta) > 1e-3


def test_parameters_round_trip_and_reject_bad_fields(params) -> None:
    assert parse_parameters(to_toml(params)).values == params.values
    assert params.quantities["drive.stall_torque_N_m"].provenance == "published"
    # Nothing is calibrated but the tyre's time constant, to a published measurement (the 11 ms contact).
    assert all(q.provenance in ("published", "estimated") for n, q in params.quantities.items()
               if n != "tyre.time_constant_s")
    assert params.quantities["tyre.time_constant_s"].provenance == "calibrated"
    text = to_toml(params)
    with pytest.raises(InputError, match="contact.friction is -1"):
        parse_parameters(text.replace("friction = { value = 0.8,", "friction = { value = -1,"))
    with pytest.raises(InputError, match="not known"):
        parse_parameters(text.replace("[wheel]", "[wheel]\nspokes = { value = 5, provenance = \"estimated\", source = \"x\" }"))
    with pytest.raises(InputError, match="provenance"):
        parse_parameters(text.replace('provenance = "published"', 'provenance = "guessed"', 1))
    with pytest.raises(InputError, match="not known"):
        params.replace(contact__stiction=1.0)


def test_mjcf_text_names_every_joint_of_the_servo_model(platform: Platform, params) -> None:
    text = mjcf_text(platform, params, Scene((0.5, 0.8, -0.8, -0.5), 0.5, joints="servo"))
    for limb in LIMBS:
        for side, _ in SIDES:
            for kind in ("shoulder", "elbow", "wheel"):
                assert f'name="{limb}_{side}_{kind}"' in text
    assert len(JOINTS) == 4
