"""The motion to the impact through the planar dynamics (dynamics.servo_approach, dynamics.step_impulses).

- The equations of motion are Lagrange's: whatever the joints' torques, the centre of mass falls at
  g (the velocity terms and gravity of :func:`_dynamics` checked against the whole robot's momentum).
- The servo law is the simulation's: its torques at recorded states are the simulated actuators'.
- A step's impulses: a resting wheel's normal velocity kept at zero with a pushing impulse, a wheel
  moving away left free, the tread's friction within Coulomb's cone and against the slip, a turning
  joint braked by its friction's bound.
- Must show (component by component): a re-plan before the rear wheels' impact of a servo climb,
  the integrated state's rear elbow rate is the simulated one where the kinematic prediction's
  (the servo's free response) is half a rad/s off.
"""

from __future__ import annotations

import math
import types

import casadi as ca
import numpy as np
import pytest

from admissible_energy.dynamics import servo_approach as sa
from admissible_energy.dynamics.impact_flight import GRAVITY_M_S2
from admissible_energy.dynamics.impact_prediction import next_impact
from admissible_energy.dynamics.model import N_COORDS, mass_matrix, vehicle_com
from admissible_energy.dynamics.platform import PARAMETER_NAMES, load_platform
from admissible_energy.dynamics.simulation.climb import simulate_climb, simulated_platform
from admissible_energy.dynamics.simulation.parameters import load_parameters
from admissible_energy.dynamics.simulation.robot import build_robot
from admissible_energy.dynamics.simulation.schedule import terrain_of
from admissible_energy.dynamics.simulation.second_impact import planar_state, rear_slope_impact
from admissible_energy.dynamics.step_impulses import step_impulses, step_rows
from admissible_energy.optim.impact_ahead import simulated_policy
from admissible_energy.studies.impact_tolerance import held


@pytest.fixture(scope="module")
def setup():
    return load_platform(), load_parameters()


def test_the_centre_of_mass_falls_at_g_whatever_the_joints_do(setup):
    """``M g'' = h + tau`` with any joint torques ``tau``: the centre of mass accelerates at (0, -g) (the
    joints' torques are internal). A sign error in the velocity terms or in gravity breaks it."""
    platform = setup[0]
    g, gd, p = ca.SX.sym("g", N_COORDS), ca.SX.sym("gd", N_COORDS), ca.SX.sym("p", len(PARAMETER_NAMES))
    com = vehicle_com(g, p)
    J = ca.jacobian(com, g)
    bias = ca.Function("bias", [g, gd, p], [J, ca.jtimes(J @ gd, g, gd)])
    M_model = ca.Function("M", [g, p], [mass_matrix(g, p)])
    rng = np.random.default_rng(3)
    pv = platform.vector()
    for _ in range(5):
        q, qd = rng.normal(size=N_COORDS), 4.0 * rng.normal(size=N_COORDS)
        tau = np.zeros(N_COORDS)
        tau[3:7] = 5.0 * rng.normal(size=4)
        M, h = sa._dynamics()(q, qd, pv)[:2]
        assert np.allclose(M, np.array(M_model(q, pv)), atol=1e-12)
        qdd = np.linalg.solve(M, h + tau)
        Jc, Jdot_qd = (np.array(x) for x in bias(q, qd, pv))
        assert np.allclose(Jc @ qdd + Jdot_qd.ravel(), [0.0, -GRAVITY_M_S2], atol=1e-9)


def test_the_servo_law_is_the_simulations(setup):
    """At recorded states of a servo climb its torques are the simulated servo actuators' (each joint
    coordinate's two servos summed): dead zone, stiffness, back-EMF damping, torque limit."""
    platform, params = setup
    q = np.radians([45.0, 45.0, -45.0, -45.0])
    climb = simulate_climb(platform, params, q, math.radians(25.0), 2.0, joints="servo")
    robot = build_robot(platform, params, climb.scene())
    rec = climb.recording
    drive = sa.servo_drive(params)
    dofs = {c: [s.dof for s in robot.slots if s.coord == c] for c in range(3, 7)}
    compared = 0
    for k in range(0, len(rec), 25):
        g, v = planar_state(robot, rec.qpos[k], rec.qvel[k])
        simulated = [rec.f_actuator[k][dofs[c]].sum() for c in range(3, 7)]
        assert np.allclose(drive.torque(q, g[3:7], v[3:7]), simulated, atol=1e-9)
        compared += np.max(np.abs(simulated)) > 0.1
    assert compared > 5  # the servos did work against a deflection


def _point_wheel():
    """A unit mass matrix and wheel centres moving with (x, z): the rows' algebra alone."""
    J = np.zeros((2, N_COORDS))
    J[0, 0] = J[1, 1] = 1.0
    return np.eye(N_COORDS), (J, J.copy())


def test_impulses_that_do_not_settle_are_refused(monkeypatch):
    """A step whose active sets are still changing after the last update is an error, not its last
    iterate (which may leave the wheel closing into the ground): the policy then predicts kinematically."""
    from admissible_energy.dynamics import step_impulses as si
    from admissible_energy.dynamics.errors import SimulationError

    M, jac = _point_wheel()
    rows, kinds = step_rows([(0.0, 0.0, 1.0), (1.0, 0.0, 1.0)], [0.045, 0.045], jac, 1e-3, None)
    falling = np.array([0.0, -0.3] + [0.0] * 7)
    assert step_impulses(M, falling, rows, kinds, 0.8, {})[1] == pytest.approx(0.0, abs=1e-12)
    # From an open contact the state must change once: one update allowed is not enough.
    monkeypatch.setattr(si, "ACTIVE_SET_ITERATIONS", 1)
    with pytest.raises(SimulationError, match="did not settle"):
        si.step_impulses(M, falling, rows, kinds, 0.8, {("n", "rear"): 2.0})


def test_a_resting_wheel_is_held_and_one_moving_away_is_left_free():
    M, jac = _point_wheel()
    far = (1.0, 0.0, 1.0)
    rows, kinds = step_rows([(0.0, 0.0, 1.0), far], [0.045, 0.045], jac, 1e-3, None)
    v = step_impulses(M, np.array([0.0, -0.3] + [0.0] * 7), rows, kinds, 0.8, {})
    assert v[1] == pytest.approx(0.0, abs=1e-12)  # pushed out of the ground: no normal velocity left
    v_up = np.array([0.0, 0.3] + [0.0] * 7)
    assert np.allclose(step_impulses(M, v_up, rows, kinds, 0.8, {}), v_up)  # moving away: no impulse


def test_the_treads_friction_stays_in_its_cone_and_opposes_the_slip():
    """A wheel pressed down at 0.1 m/s while sliding at 2 m/s: the friction impulse reaches mu times the
    normal one, against the slip; pressed harder it holds the tread (no slip left)."""
    M, jac = _point_wheel()
    rows, kinds = step_rows([(0.0, 0.0, 1.0), (1.0, 0.0, 1.0)], [0.045, 0.045], jac, 1e-3, None)
    mu = 0.8
    v = step_impulses(M, np.array([2.0, -0.1] + [0.0] * 7), rows, kinds, mu, {})
    normal, friction = np.linalg.lstsq(rows.T, M @ (v - np.array([2.0, -0.1] + [0.0] * 7)), rcond=None)[0]
    assert normal == pytest.approx(0.1, rel=1e-9)
    assert float(rows[1] @ v) > 0.0  # still sliding forward ...
    assert friction == pytest.approx(-mu * normal, rel=1e-9)  # ... braked at the cone's bound
    v = step_impulses(M, np.array([0.05, -2.0] + [0.0] * 7), rows, kinds, mu, {})
    assert float(rows[1] @ v) == pytest.approx(0.0, abs=1e-12)  # within the cone: rolling


def test_a_turning_joint_is_braked_by_its_frictions_bound_and_a_slow_one_stops():
    M = np.eye(N_COORDS)
    bounds = np.full(4, 0.01)
    rows, kinds = step_rows([(1.0, 0.0, 1.0)] * 2, [0.045, 0.045], _point_wheel()[1], 1e-3, bounds)
    v_free = np.zeros(N_COORDS)
    v_free[3], v_free[6] = 1.0, 0.004
    v = step_impulses(M, v_free, rows, kinds, 0.8, {})
    assert v[3] == pytest.approx(1.0 - 0.01, rel=1e-12)  # sliding: the bound against its rate
    assert v[6] == pytest.approx(0.0, abs=1e-12)  # within the bound: stuck


def test_the_integrated_rear_elbow_rate_is_the_simulated_one(setup):
    """Case 0 of tests/test_impact_ahead.py: a re-plan (6 ms) before the rear wheels' impact the rear
    elbow turns at -0.88 rad/s and, its servo pulling it, at -1.14 rad/s at the impact; the servo's free
    response predicts -0.59, the integrated approach the simulated rate within 0.02 rad/s, and the pose
    within a millimetre and a milliradian."""
    platform, params = setup
    q = np.radians([45.0, 45.0, -45.0, -45.0])
    policy = simulated_policy(platform, params, "coast", "servo")
    climb = simulate_climb(platform, params, q, math.radians(15.0), 2.5, joints="servo", scheduler=policy,
                           real_time=False)
    check = rear_slope_impact(platform, params, climb)
    robot, rec, log = build_robot(platform, params, climb.scene()), climb.recording, climb.schedule
    last = held([p for p in policy.predictions if p.wheel == "rear" and climb.t_compression_end_s < p.t_s < check.t_s],
                log)[-1]
    k, i = int(np.argmin(abs(rec.t - last.t_s))), int(np.argmin(abs(log.t_s - last.t_s)))
    g, v = planar_state(robot, rec.qpos[k], rec.qvel[k])
    sim, terrain = simulated_platform(platform, params, "coast"), terrain_of(robot, climb.slope_foot_x_m)
    impact = next_impact(sim, g, v, terrain, fly=True)
    predicted = sa.approach_impact(sim, g, v, impact, terrain, sa.approach_model(params), log.applied_rad[i],
                                   last.q_rad)
    g_sim, v_sim = check.state[:2]
    free = policy.rates_at(types.SimpleNamespace(g=g, v=v), impact.time_left_s)
    assert v[3] == pytest.approx(-0.88, abs=0.01) and v_sim[3] == pytest.approx(-1.14, abs=0.01)
    assert abs(free[3] - v_sim[3]) > 0.5
    assert abs(predicted.v[3] - v_sim[3]) < 0.02
    assert np.allclose(predicted.g[:3], g_sim[:3], atol=1e-3)
