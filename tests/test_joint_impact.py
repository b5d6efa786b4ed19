"""The joint models at impact (dynamics.joint_impact) against independent computations: the
toolkit's T_a, MuJoCo's own mass matrix (with the servos' armature) and contact Jacobians, a
numerical spring integration; and the impact-models study's arithmetic and report."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from admissible_energy.dynamics.errors import InputError
from admissible_energy.dynamics.impact import ImpactProblem, solve_qp
from admissible_energy.dynamics.indicators import evaluate, kinetic_energy
from admissible_energy.dynamics.joint_impact import (joint_impact, joint_mass_matrix, servo_gains, servo_rates_after,
                                                     spring_impulse_share)
from admissible_energy.dynamics.model import model_functions
from admissible_energy.dynamics.platform import load_platform
from admissible_energy.dynamics.simulation.impact_check import TOUCH_MARGIN_M, contact_rows, slope_foot_x
from admissible_energy.dynamics.simulation.mjcf import Scene
from admissible_energy.dynamics.simulation.parameters import load_parameters
from admissible_energy.dynamics.simulation.robot import build_robot
from admissible_energy.studies import impact_models as im
from admissible_energy.studies.impact_models_report import best_model, report

Q = np.radians([85.0, 72.0, -16.0, 7.7])
ANGLE = math.radians(45.0)
SPEED = 1.13


@pytest.fixture(scope="module")
def setup():
    platform, params = load_platform(), load_parameters()
    M, A, v1, *_ = (np.array(x) for x in model_functions(platform.wheels_rolling).impact_numeric(
        Q, platform.vector(), ANGLE, SPEED))
    return platform, params, M, A, v1.ravel()


def mujoco_energy(platform, params, joints: str, q: np.ndarray = Q, angle: float = ANGLE) -> float:
    """Energy after the impact from MuJoCo's robot at the contact pose, no joint locked, spins free:
    ``joints="free"`` (bare hinges) or ``"servo"`` (hinges with the servos' armature)."""
    _, _, v1, g, _, _ = (np.array(x) for x in model_functions(platform.wheels_rolling).impact_numeric(
        q, platform.vector(), angle, SPEED))
    robot = build_robot(platform, params, Scene(tuple(q), angle, slope_foot_x(platform, q, angle), joints=joints))
    model = robot.model
    model.geom_margin[:] = TOUCH_MARGIN_M
    data = mujoco.MjData(model)
    data.qpos[:] = robot.qpos(g.ravel())
    mujoco.mj_forward(model, data)
    M = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, M)
    rows = contact_rows(model, data)
    A_eq = np.vstack([r for k, r in rows.items() if k[1] == "slope"])
    A_ineq = np.vstack([r for k, r in rows.items() if k[1] == "ground"])
    v = robot.qvel(v1.ravel())
    result = solve_qp(ImpactProblem(M, A_eq, A_ineq, np.zeros((0, model.nv)), v))
    return kinetic_energy(M, result.v2)


def test_locked_is_the_toolkits_t_a(setup):
    platform, params, M, A, v1 = setup
    energy, _ = joint_impact(M, A[:1], A[1:], v1, "locked")
    assert energy == pytest.approx(evaluate(platform.replace(spins_locked=False), Q, ANGLE, SPEED).Ta, rel=1e-9)


@pytest.mark.parametrize("q_deg, angle_deg", [((85.0, 72.0, -16.0, 7.7), 45.0), ((-7.7, 16.0, -16.0, 7.7), 70.0)])
@pytest.mark.parametrize("model, mujoco_joints", [("free", "free"), ("free-rotor", "servo")])
def test_free_joints_are_mujocos_impact_with_those_hinges(setup, model, mujoco_joints, q_deg, angle_deg):
    platform, params, *_ = setup
    q, angle = np.radians(q_deg), math.radians(angle_deg)
    M, A, v1, *_ = (np.array(x) for x in model_functions(platform.wheels_rolling).impact_numeric(
        q, platform.vector(), angle, SPEED))
    energy, _ = joint_impact(M, A[:1], A[1:], v1.ravel(), model, im.armature_kg_m2(params))
    assert energy == pytest.approx(mujoco_energy(platform, params, mujoco_joints, q, angle), rel=1e-6)


def test_the_three_models_differ_and_order_by_constraint(setup):
    _, params, M, A, v1 = setup
    e = {m: joint_impact(M, A[:1], A[1:], v1, m, im.armature_kg_m2(params))[0] for m in ("locked", "free", "free-rotor")}
    # Fewer constraints keep more energy; rotors make the free joints stiffer against the impulse.
    assert e["locked"] < e["free-rotor"] < e["free"] < kinetic_energy(M, v1)


def test_armature_goes_on_the_joint_diagonal(setup):
    _, params, M, _, _ = setup
    out = joint_mass_matrix(M, im.armature_kg_m2(params))
    assert np.allclose(np.diag(out - M), [0, 0, 0, 0.0112, 0.0248, 0.0248, 0.0112, 0, 0])
    assert np.allclose(out - M, np.diag(np.diag(out - M)))


def test_spring_share_is_the_integrated_spring_impulse():
    k, inertia, t_end = 104.0, 0.0124, 0.002
    n = 20000
    dt = t_end / n
    theta, rate, impulse = 0.0, 1.0, 0.0
    for _ in range(n):  # semi-implicit Euler of I theta'' = -k theta, set moving at unit rate
        rate -= k / inertia * theta * dt
        theta += rate * dt
        impulse += k * theta * dt
    assert spring_impulse_share(k, inertia, t_end) == pytest.approx(impulse / inertia, rel=1e-3)
    assert spring_impulse_share(0.0, inertia, t_end) == 0.0


def test_bad_joint_model_and_armature_are_refused(setup):
    _, _, M, A, v1 = setup
    with pytest.raises(InputError, match="joints is 'loose'"):
        joint_impact(M, A[:1], A[1:], v1, "loose")
    with pytest.raises(InputError, match="needs armature"):
        joint_impact(M, A[:1], A[1:], v1, "free-rotor")
    with pytest.raises(InputError, match="armature_kg_m2"):
        joint_mass_matrix(M, [0.0, -1.0, 0.0, 0.0])


def case(impact: str, E: float, locked: float, free: float, rotor: float, T: float = 10.0) -> im.ModelCase:
    return im.ModelCase(impact, "s", "slope", 1.0, T, E, locked, locked, free, rotor, 2.0)


def test_case_errors_loss_and_round_trip(tmp_path):
    c = case("first", 6.0, 5.0, 8.0, 6.3)
    assert c.error("locked") == pytest.approx(0.2)
    assert c.error("free") == pytest.approx(-0.25)
    assert c.error("free-rotor") == pytest.approx(6.0 / 6.3 - 1.0)
    assert c.loss == pytest.approx(0.5)
    im.write_cases(tmp_path / "c.csv", [c, case("later", 1.0, 1.0, 2.0, 1.5)], 3)
    back, failed = im.read_cases(tmp_path / "c.csv")
    assert failed == 3 and back[0] == c and back[1].impact == "later"


def test_the_report_names_the_model_the_numbers_favour():
    physics = im.physics_numbers(load_parameters())
    # Free predicts these exactly, the rotor model misses by 10 %, locked by 50 %.
    cases = [case(k, 8.0, 8.0 / 1.5, 8.0, 8.0 / 1.1, T=20.0 + i) for i, k in enumerate(["first"] * 6 + ["later"] * 3)]
    assert best_model(cases) == "free"
    text = report(cases, 0, physics, None)
    assert "is **joints free** (`free`)" in text
    assert "against 50.0 % for the locked T_a" in text
    assert "joints free, with the servos' rotors 10.0 %" in text


def test_physics_numbers_say_the_servo_joints_act_free():
    numbers = im.physics_numbers(load_parameters())
    # The spring carries under 5 % of a lock's impulse over the contact time: free over the impulse.
    assert numbers["spring_share_shoulder"] < 0.05 and numbers["spring_share_elbow"] < 0.05
    assert numbers["servo_impulse_shoulder_Nms"] == pytest.approx(1.25 * 5.18 * 0.002)


def test_cached_without_a_cache_is_bad_input(tmp_path, capsys):
    assert im.main(["--cached", "--output", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "impact_models_cases.csv" in err



def test_a_committed_step_case_is_what_the_study_computes(setup):
    """The step's start at 1.13 m/s simulated again gives the committed cache's row (the report's numbers);
    there the rotor model misses the simulated energy by far less than the locked T_a."""
    from pathlib import Path

    platform, params, *_ = setup
    # The committed results of the checkout (the installed package ships no results).
    committed, _ = im.read_cases(Path(__file__).resolve().parents[1] / "results" / "scheduling"
                                 / "impact_models_cases.csv")
    row = next(c for c in committed if c.source == "start step" and c.speed_m_s == 1.13)
    again = im.first_case(platform, params, "start step", "step", "step", {"height_m": 0.03}, None,
                          np.radians([-7.7, 16.0, -16.0, 7.7]), 1.13)
    assert again.E_after_J == pytest.approx(row.E_after_J, rel=1e-6)
    assert again.free_rotor_J == pytest.approx(row.free_rotor_J, rel=1e-6)
    assert again.locked_J == pytest.approx(again.study_Ta_J, rel=1e-9)
    assert abs(row.error("free-rotor")) < 0.05 < 0.5 < abs(row.error("locked"))


@pytest.mark.parametrize("damping_scale", [1.0, 30.0])  # under-damped (the parameters') and over-damped
def test_the_servos_free_response_is_the_integrated_servo(damping_scale):
    """A joint turning at its rest under a linear servo (the parameters' gains, each joint's inertia)
    integrated numerically: the closed form's rate after 2, 10 and 50 ms."""
    stiffness, damping = servo_gains(load_parameters())
    damping = damping * damping_scale
    inertia = np.array([0.02, 0.03, 0.03, 0.02])
    qdot = np.array([1.0, -2.0, 0.5, 4.0])
    for t_end in (0.002, 0.01, 0.05):
        def f(x):
            return np.array([x[1], (-stiffness * x[0] - damping * x[1]) / inertia])

        x, dt = np.array([np.zeros(4), qdot]), 1e-5
        for _ in range(int(round(t_end / dt))):  # classical Runge-Kutta, fine steps
            k1 = f(x)
            k2 = f(x + 0.5 * dt * k1)
            k3 = f(x + 0.5 * dt * k2)
            k4 = f(x + dt * k3)
            x = x + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        w = x[1]
        assert np.allclose(servo_rates_after(qdot, t_end, stiffness, damping, inertia), w, rtol=2e-3, atol=1e-5)
    assert np.allclose(servo_rates_after(qdot, 0.0, stiffness, damping, inertia), qdot)


def test_the_servo_gains_are_the_parameters_lumped_over_both_sides():
    params = load_parameters()
    stiffness, damping = servo_gains(params)
    assert stiffness[0] == 2 * params["servo.elbow_stiffness_N_m_rad"]
    assert stiffness[1] == 2 * params["servo.shoulder_stiffness_N_m_rad"]
    assert damping[2] == pytest.approx(2 * params["servo.shoulder_torque_N_m"] / params["servo.no_load_speed_rad_s"])


def test_gear_friction_lies_between_free_and_locked_joints(setup):
    """No friction: the free joints with their rotors; friction no impulse overcomes: the locked joints
    (at rest before the impact, they keep that); the parameters' friction: in between, each sliding
    joint turning the way its friction opposes, each sticking one held within the bound."""
    from admissible_energy.dynamics.joint_impact import servo_armature_kg_m2, servo_friction_impulse_N_m_s

    platform, params, M, A, v1 = setup
    arm = servo_armature_kg_m2(params)
    free = joint_impact(M, A[:1], A[1:], v1, "free-rotor", arm)[0]
    assert joint_impact(M, A[:1], A[1:], v1, "free-rotor", arm, np.zeros(4))[0] == pytest.approx(free, rel=1e-12)
    locked = joint_impact(joint_mass_matrix(M, arm), A[:1], A[1:], v1, "locked")[0]
    stuck = joint_impact(M, A[:1], A[1:], v1, "free-rotor", arm, np.full(4, 1e3))[0]
    assert stuck == pytest.approx(locked, rel=1e-9)
    bound = servo_friction_impulse_N_m_s(params)
    energy, result = joint_impact(M, A[:1], A[1:], v1, "free-rotor", arm, bound)
    assert locked < energy < free
    assert bound[1] == pytest.approx(2 * 0.25 * params["servo.shoulder_torque_N_m"] * params["contact.time_constant_s"])
    rates = result.v2[3:7]
    held = np.abs(rates) < 1e-9
    assert np.all(np.abs(result.impulse_lock) <= bound[held] + 1e-12)
    assert held.sum() == len(result.impulse_lock)
