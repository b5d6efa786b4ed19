"""The impact-ahead schedule (optim.impact_ahead) and its prediction (dynamics.impact_prediction).

- From a simulated state a tenth of a second before the rear wheels reach the slope, the
  predicted impact (which wheel, when, T_a) matches the simulation's second impact.
- Must show: in climbs the impact-ahead schedule drives, its last predicted T_a for the
  rear wheels' impact equals the simulated energy after that impact (gravity-corrected)
  within the first impacts' 2 %; the same prediction for the configuration the robot
  started with (a planted error: the schedule's motion ignored) misses it.
- Must show, servo model (the policy's default for servo joints): its last predicted energy after
  the rear wheels' impact equals the simulated one within the servo first impacts' tolerance of
  the impact's loss band under the same model (``results/scheduling/first_impacts.csv``; the
  servo model with the gears' friction) on all three climbs, the state at the impact integrated
  from the state a re-plan before it (:mod:`dynamics.servo_approach`); the model at the simulated
  state lies within on all three. Carried there kinematically instead (the joints' rates a linear
  servo's free response), the first two miss (a planted error: the policy's earlier prediction);
  predicting the joints at rest misses the second by more than twice the integrated share (a planted
  error). The locked T_a of the same predictions and a policy whose servo model drops the rotors'
  inertia miss it on all three (planted errors).
- The set-points move no faster than the servos; the energy bookkeeping closes; on an arc
  (no impact ahead) the schedule holds.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from admissible_energy.dynamics.impact_prediction import next_impact, predict_impact
from admissible_energy.dynamics.platform import load_platform
from admissible_energy.dynamics.simulation.climb import simulate_climb, simulated_platform
from admissible_energy.dynamics.simulation.parameters import load_parameters
from admissible_energy.dynamics.simulation.robot import build_robot
from admissible_energy.dynamics.simulation.schedule import ScheduleState, terrain_of
from admissible_energy.dynamics.simulation.second_impact import contact_impact, planar_state, rear_slope_impact
from admissible_energy.dynamics.errors import InputError
from admissible_energy.dynamics.joint_impact import servo_armature_kg_m2
from admissible_energy.optim.impact_ahead import ImpactAheadScheduler, simulated_policy
from admissible_energy.studies import impact_tolerance as tol
from admissible_energy.studies.impact_tolerance_report import first_impacts_from_csv

#: The first-impact validation's tolerance (results/validation/validation.md; tests/test_second_impact.py).
TOLERANCE = 0.02
#: (start q_deg [RE, RS, FS, FE], slope angle deg, approach speed m/s): coasting, servo joints.
CASES = [([45.0, 45.0, -45.0, -45.0], 15.0, 2.5), ([45.0, 45.0, -45.0, -45.0], 25.0, 3.0),
         ([20.0, 60.0, -60.0, -20.0], 25.0, 3.0)]


@pytest.fixture(scope="module")
def setup():
    return load_platform(), load_parameters()


#: The first impacts the tolerances are established on (the schedule study's).
FIRST_IMPACTS = Path(__file__).resolve().parents[1] / "results" / "scheduling" / "first_impacts.csv"


def _climbs(platform, params, model: str, armature_kg_m2=None):
    """The CASES' climbs with the policy predicting with ``model`` (``armature_kg_m2``: the parameters')."""
    out = []
    for q_deg, angle_deg, speed in CASES:
        policy = simulated_policy(platform, params, "coast", "servo", model=model)
        if armature_kg_m2 is not None:
            policy = ImpactAheadScheduler(policy.platform, policy.speed, 100.0, joints=model,
                                          armature_kg_m2=armature_kg_m2)
        climb = simulate_climb(platform, params, np.radians(q_deg), math.radians(angle_deg), speed, joints="servo",
                               scheduler=policy, real_time=False)
        out.append((q_deg, climb, policy, rear_slope_impact(platform, params, climb)))
    return out


@pytest.fixture(scope="module")
def before_the_impact(setup):
    """A coasting climb's state 50 steps in, before its front wheels meet a 25 deg slope: the
    simulated platform, the planar state ``g``, ``v``, the terrain and the impact predicted next."""
    platform, params = setup
    climb = simulate_climb(platform, params, np.radians([45.0, 45.0, -45.0, -45.0]), math.radians(25.0), 2.0)
    robot = build_robot(platform, params, climb.scene())
    g, v = planar_state(robot, climb.recording.qpos[50], climb.recording.qvel[50])
    simulated = simulated_platform(platform, params, "coast")
    terrain = terrain_of(robot, climb.slope_foot_x_m)
    return simulated, g, v, terrain, next_impact(simulated, g, v, terrain)


@pytest.fixture(scope="module")
def scheduled(setup):
    """The policy predicting with the locked T_a (selectable for servo joints)."""
    return _climbs(*setup, "locked")


@pytest.fixture(scope="module")
def servo_scheduled(setup):
    """The policy predicting with the servo model (its default for servo joints)."""
    return _climbs(*setup, "servo")


@pytest.fixture(scope="module")
def first_impacts():
    return first_impacts_from_csv(FIRST_IMPACTS.read_text(encoding="utf-8"))


def _rear_records(setup, climbs):
    """Each climb's rear wheels' impact as the study checks it (the last prediction of a set-point in force)."""
    platform, params = setup
    out = []
    for q_deg, climb, policy, _ in climbs:
        found = [r for r in tol.later_impact_records(platform, params, climb, policy, "slope", 0.0) if r.wheel == "rear"]
        assert len(found) == 1, q_deg
        out.append(found[0])
    return out




def test_the_impact_predicted_a_tenth_of_a_second_ahead_is_the_simulated_one(setup):
    platform, params = setup
    climb = simulate_climb(platform, params, np.radians([45.0, 45.0, -45.0, -45.0]), math.radians(15.0), 2.0)
    check = rear_slope_impact(platform, params, climb)
    robot = build_robot(platform, params, climb.scene())
    rec = climb.recording
    k = int(round((check.t_s - 0.1) / rec.dt))
    g, v = planar_state(robot, rec.qpos[k], rec.qvel[k])
    simulated = simulated_platform(platform, params, "coast")
    terrain = terrain_of(robot, climb.slope_foot_x_m)
    impact = next_impact(simulated, g, v, terrain)
    assert impact is not None and impact.wheel == "rear"
    assert impact.time_left_s == pytest.approx(0.1, rel=0.1)
    predicted = predict_impact(simulated, g, v, g[3:7], impact, terrain)
    assert abs(check.E_after_J / predicted.Ta - 1.0) <= TOLERANCE
    assert predicted.indicators.T == pytest.approx(check.T_before_J, rel=0.01)
    # the rear wheel's centre is put on the contact, the front wheel on the slope
    assert predicted.contacts[0].new and predicted.contacts[0].wheel == "rear"
    assert predicted.contacts[2].normal == pytest.approx(tuple(terrain.normal(1.0)))


def test_the_policys_predicted_T_a_is_the_simulated_energy_after_the_second_impact(setup, scheduled):
    platform, params = setup
    moved = 0.0
    for q_deg, climb, policy, check in scheduled:
        assert check is not None, "the rear wheels reached the slope"
        last = policy.last_prediction("rear", check.t_s + 1e-9)
        assert last is not None and check.t_s - last.t_s <= 0.011  # made at the last re-plan before it
        error = check.E_after_J / last.Ta_J - 1.0
        assert abs(error) <= TOLERANCE, (q_deg, error)
        moved = max(moved, float(np.max(np.abs(last.q_rad - np.radians(q_deg)))))
    assert moved > math.radians(10.0)  # the schedule did reconfigure before an impact


def test_predicting_with_the_start_configuration_misses_the_simulated_energy(setup, scheduled):
    """Planted error: the set-point's motion left out of the prediction (the start configuration held)."""
    platform, params = setup
    q_deg, climb, policy, check = max(scheduled, key=lambda c: float(np.max(np.abs(
        c[2].last_prediction("rear", c[3].t_s + 1e-9).q_rad - np.radians(c[0])))))
    robot = build_robot(platform, params, climb.scene())
    rec = climb.recording
    last = policy.last_prediction("rear", check.t_s + 1e-9)
    k = int(round(last.t_s / rec.dt))
    g, v = planar_state(robot, rec.qpos[k], rec.qvel[k])
    terrain = terrain_of(robot, climb.slope_foot_x_m)
    simulated = simulated_platform(platform, params, "coast")
    wrong = predict_impact(simulated, g, v, np.radians(q_deg), next_impact(simulated, g, v, terrain), terrain)
    assert abs(check.E_after_J / wrong.Ta - 1.0) > TOLERANCE


@pytest.fixture(scope="module")
def servo_records(setup, servo_scheduled):
    return _rear_records(setup, servo_scheduled)


def _servo_tolerance(first, record) -> float:
    """The servo model's tolerance of the servo first impacts of ``record``'s loss band."""
    t = tol.tolerance(first, band=tol.band_of(record.loss), model="servo")
    assert not math.isnan(t)
    return t


@pytest.mark.parametrize("case", [0, 1, 2])
def test_the_servo_policys_predicted_energy_after_the_rear_wheels_impact_is_the_simulated_one(
        servo_records, first_impacts, case):
    """Must show: within the servo first impacts' tolerance of the impact's loss band, with the same model."""
    record = servo_records[case]
    assert record.model == "servo"
    assert abs(record.error) <= _servo_tolerance(first_impacts, record), record.error


def test_the_servo_model_of_the_simulated_state_is_within_the_first_impacts_tolerance(servo_records, first_impacts):
    """The model's share of each rear impact: the servo model at the simulated state before it."""
    for record in servo_records:
        assert abs(record.model_error) <= _servo_tolerance(first_impacts, record), record.model_error


def test_the_servo_policy_reconfigured_before_the_impacts(servo_scheduled):
    moved = [np.max(np.abs(policy.last_prediction("rear", check.t_s + 1e-9).q_rad - np.radians(q_deg)))
             for q_deg, _, policy, check in servo_scheduled]
    assert max(moved) > math.radians(10.0)  # its predictions are of configurations it chose


def test_a_policy_predicting_the_joints_at_rest_misses_the_turning_joints_impact(setup, first_impacts):
    """Planted error: the joints' rates left out of the predicted state (at rest, carried to the impact
    kinematically). On case 1 the front elbow turns at the impact (4.2 rad/s in the climb this policy's
    choices make, 1.2 rad/s in the default policy's): at rest, the prediction misses the band's tolerance
    by its own share (the model at the simulated state lies within); the policy's integrated approach has
    under half that share."""
    platform, params = setup
    q_deg, angle_deg, speed = CASES[1]
    shares = []
    for planted in (True, False):
        policy = simulated_policy(platform, params, "coast", "servo", model="servo")
        if planted:
            policy.gains, policy.approach = None, None
        climb = simulate_climb(platform, params, np.radians(q_deg), math.radians(angle_deg), speed, joints="servo",
                               scheduler=policy, real_time=False)
        record = _rear_records(setup, [(q_deg, climb, policy, None)])[0]
        assert abs(record.model_error) <= _servo_tolerance(first_impacts, record)
        if planted:
            assert abs(record.error) > _servo_tolerance(first_impacts, record), record.error
        shares.append(abs(record.prediction_error))
    assert shares[1] < 0.5 * shares[0], shares


@pytest.mark.parametrize("case", [0, 1])
def test_a_policy_carrying_the_state_to_the_impact_kinematically_misses_it(setup, first_impacts, case):
    """Planted error: the policy's approach left out (the state carried to the impact kinematically: the
    pose on the supports, the velocity projected, the joints' rates a linear servo's free response). On
    cases 0 and 1 it misses the band's tolerance (+0.14 %, -0.31 %): the servos' motion over the last
    milliseconds (case 0's rear elbow speeding up from 0.9 to 1.1 rad/s against a predicted 0.6) and the
    front wheels lifting off the slope (case 1) are the integrated approach's."""
    platform, params = setup
    q_deg, angle_deg, speed = CASES[case]
    policy = simulated_policy(platform, params, "coast", "servo", model="servo")
    policy.approach = None
    climb = simulate_climb(platform, params, np.radians(q_deg), math.radians(angle_deg), speed, joints="servo",
                           scheduler=policy, real_time=False)
    record = _rear_records(setup, [(q_deg, climb, policy, None)])[0]
    assert abs(record.model_error) <= _servo_tolerance(first_impacts, record)
    assert abs(record.error) > _servo_tolerance(first_impacts, record), record.error


def test_the_predicted_state_turns_its_joints_at_the_rates_given(setup, before_the_impact):
    """The predicted state carries the joint rates given; its kinetic energy is the same budget (the
    energy now less the rise's), the joints' motion taking its share; the resting contacts are kept."""
    from admissible_energy.dynamics.impact_prediction import _evaluate
    from admissible_energy.dynamics.indicators import kinetic_energy

    params = setup[1]
    simulated, g, v, terrain, impact = before_the_impact
    rates = np.array([0.5, -1.0, 2.0, -4.0])
    armature = servo_armature_kg_m2(params)
    rest = predict_impact(simulated, g, v, g[3:7], impact, terrain, joints="servo", armature_kg_m2=armature)
    turning = predict_impact(simulated, g, v, g[3:7], impact, terrain, joints="servo", armature_kg_m2=armature,
                             qdot_rad_s=rates)
    assert np.allclose(turning.v[3:7], rates)
    M = _evaluate(turning.g, simulated.vector())[2]
    assert kinetic_energy(M, turning.v) == pytest.approx(kinetic_energy(M, rest.v), rel=1e-9)
    _, _, _, jac = _evaluate(turning.g, simulated.vector())
    for c in turning.contacts[1:]:
        assert abs(np.asarray(c.normal) @ jac[c.wheel] @ turning.v) < 1e-9
    assert abs(turning.energy_after_J / rest.energy_after_J - 1.0) > 1e-3  # the rates change the impact


def test_the_locked_T_a_of_the_same_predictions_misses_the_servo_tolerance(servo_records, first_impacts):
    """Planted error: the locked model in the servo model's place (its T_a, logged with each prediction)."""
    for record in servo_records:
        assert abs(record.E_after_J / record.Ta_predicted_J - 1.0) > _servo_tolerance(first_impacts, record)


def test_a_servo_model_without_the_rotors_inertia_misses_the_simulated_energy(setup, first_impacts):
    """Planted error: the rotors' reflected inertia dropped from the policy's servo model (free joints)."""
    for record in _rear_records(setup, _climbs(*setup, "servo", armature_kg_m2=np.zeros(4))):
        assert abs(record.error) > _servo_tolerance(first_impacts, record)


def test_the_policy_predicts_servo_joints_with_the_servo_model_by_default(setup):
    platform, params = setup
    assert simulated_policy(platform, params, "coast", "servo").joints == "servo"
    assert simulated_policy(platform, params, "coast", "rigid").joints == "locked"
    assert np.allclose(simulated_policy(platform, params, "coast", "servo").armature, servo_armature_kg_m2(params))
    with pytest.raises(InputError, match="armature_kg_m2"):
        ImpactAheadScheduler(platform, params["servo.no_load_speed_rad_s"], 100.0)  # servo needs the rotors
    with pytest.raises(InputError, match="allowed: locked, servo"):
        ImpactAheadScheduler(platform, 6.0, 100.0, joints="free")


def test_the_servo_prediction_tends_to_T_a_as_the_rotors_grow_and_lies_above_it(setup, before_the_impact):
    """Free joints with rotors of unbounded inertia cannot move over the impulse: the locked joints' T_a
    (joints at rest in the prediction). With the parameters' rotors a yielding joint keeps more energy."""
    params = setup[1]
    simulated, g, v, terrain, impact = before_the_impact
    locked = predict_impact(simulated, g, v, g[3:7], impact, terrain)
    servo = predict_impact(simulated, g, v, g[3:7], impact, terrain, joints="servo",
                           armature_kg_m2=servo_armature_kg_m2(params))
    heavy = predict_impact(simulated, g, v, g[3:7], impact, terrain, joints="servo", armature_kg_m2=np.full(4, 1e6))
    assert locked.energy_after_J == locked.Ta
    assert heavy.energy_after_J == pytest.approx(locked.Ta, rel=1e-5)
    assert servo.energy_after_J > locked.Ta * (1.0 + 1e-3)
    assert servo.Ta == locked.Ta  # the same predicted state


def test_set_points_move_within_the_servos_speed_and_the_books_close(setup, scheduled):
    platform, params = setup
    for _, climb, _, _ in scheduled:
        log = climb.schedule
        step = np.max(np.abs(np.diff(log.applied_rad, axis=0)))
        assert step <= params["servo.no_load_speed_rad_s"] / log.rate_hz + 1e-9
        assert abs(climb.energy_closure_J) <= 0.01 * float(climb.recording.kinetic[0])


def test_on_an_arc_no_impact_lies_ahead_and_the_set_point_holds(setup):
    platform, params = setup
    policy = simulated_policy(platform, params, "coast", "servo")
    q = np.radians([45.0, 45.0, -45.0, -45.0])
    climb = simulate_climb(platform, params, q, None, 2.0, joints="servo", terrain="arc",
                           terrain_sizes={"radius_m": 0.5, "end_angle_deg": 60.0}, scheduler=policy,
                           real_time=False)
    assert policy.predictions == [] and policy.evaluations == 0
    assert np.allclose(climb.schedule.applied_rad, q)


def test_a_state_without_the_planar_state_is_refused(setup):
    platform, params = setup
    policy = ImpactAheadScheduler(platform, params["servo.no_load_speed_rad_s"], 100.0,
                                  armature_kg_m2=servo_armature_kg_m2(params))
    state = ScheduleState(0.0, np.zeros(4), np.zeros(4), np.zeros(4), 1.0, 0.0, 0.0, 0.0)
    with pytest.raises(ValueError, match="planar state"):
        policy(state)


def test_the_predicted_pose_puts_the_wheels_on_the_contact_and_the_slope(setup):
    """The rear wheel's centre at the contact centre, the front wheel's a radius off the slope."""
    from admissible_energy.dynamics.impact_prediction import _evaluate, radii

    platform, params = setup
    climb = simulate_climb(platform, params, np.radians([45.0, 45.0, -45.0, -45.0]), math.radians(20.0), 2.5)
    robot = build_robot(platform, params, climb.scene())
    g, v = planar_state(robot, climb.recording.qpos[100], climb.recording.qvel[100])
    terrain = terrain_of(robot, climb.slope_foot_x_m)
    impact = next_impact(platform, g, v, terrain)
    q = np.radians([60.0, 50.0, -40.0, -45.0])
    predicted = predict_impact(platform, g, v, q, impact, terrain)
    wheels = _evaluate(predicted.g, platform.vector())[0]
    assert np.allclose(wheels[:, 0], impact.contact.centre_m, atol=1e-9)
    slope = terrain.pieces[1]
    offset = (wheels[:, 1] - np.array([slope.x0_m, slope.z0_m])) @ terrain.normal(slope.x0_m + 0.1)
    assert offset == pytest.approx(radii(platform)["front"], abs=1e-9)
    assert np.allclose(predicted.g[3:7], q)
    assert np.allclose(predicted.v[3:7], 0.0, atol=1e-9)  # joints held through the approach


def test_the_contact_check_is_the_rear_slope_check_on_a_slope(setup):
    """The profile's contact check (any corner or edge) gives the single slope's rear-wheel check."""
    platform, params = setup
    climb = simulate_climb(platform, params, np.radians([45.0, 45.0, -45.0, -45.0]), math.radians(15.0), 2.5)
    terrain = terrain_of(build_robot(platform, params, climb.scene()), climb.slope_foot_x_m)
    check = contact_impact(platform, params, climb, "rear", terrain.next_contact(-1.0, 0.045))
    reference = rear_slope_impact(platform, params, climb)
    assert check.contacts == ("rear_new", "rear_piece0", "front_piece1")
    assert check.prediction.Ta == pytest.approx(reference.prediction.Ta, rel=1e-3)
    assert check.E_after_J == pytest.approx(reference.E_after_J, rel=1e-3)


def test_the_rear_wheels_meeting_a_step_edge_keep_T_a_with_rigid_joints(setup):
    """A step's edge as the later impact: within the 2 % with rigid joints. (With servo joints the
    simulated energy after it lies about 25 % above T_a, scheduled or not: not asserted here.)"""
    platform, params = setup
    climb = simulate_climb(platform, params, np.radians([45.0, 45.0, -45.0, -45.0]), None, 1.5, terrain="step",
                           terrain_sizes={"height_m": 0.02})
    terrain = terrain_of(build_robot(platform, params, climb.scene()), climb.slope_foot_x_m)
    contact = terrain.next_contact(-1.0, 0.045)
    assert contact.edge
    check = contact_impact(platform, params, climb, "rear", contact)
    assert check is not None and check.contacts == ("rear_new", "rear_piece0", "front_piece2")
    assert check.prediction.Ta < 0.9 * check.prediction.T  # the edge takes a real share
    assert abs(check.error) <= TOLERANCE



def test_the_energy_after_a_later_impact_is_booked_as_the_first_impacts(setup, scheduled):
    """Kinetic plus the potential gained, less the actuators' work over the compression (the servos work in
    it): the first impact's E_after. Without the work term the servo runs here differ by more than 1e-4."""
    from admissible_energy.dynamics.simulation.energy import energy_book

    platform, params = setup
    differs = 0
    for _, climb, _, check in scheduled:
        rec = climb.recording
        book = energy_book(build_robot(platform, params, climb.scene()), rec)
        k = int(round(check.t_s / rec.dt))
        end = k + int(np.flatnonzero(rec.kinetic[k:] == check.T_after_J)[0])
        work = (book.drive + book.servo)[end] - (book.drive + book.servo)[k]
        expected = rec.kinetic[end] + rec.potential[end] - rec.potential[k] - work
        assert check.E_after_J == pytest.approx(expected, rel=1e-9)
        differs += abs(work) > 1e-4 * check.E_after_J
    assert differs  # the servos did work in a compression: the test tells the two bookings apart


def test_the_later_impacts_recorded_are_the_policys_last_prediction_and_the_simulated_impact(setup, scheduled):
    """:func:`studies.impact_tolerance.later_impact_records` on these climbs: one record of the rear wheels'
    impact, its prediction the policy's last before the impact (not an earlier one), its T_a of the model and
    energy after those of the independent rear-slope check."""
    from admissible_energy.studies.impact_tolerance import later_impact_records

    platform, params = setup
    for (q_deg, angle_deg, speed), (_, climb, policy, check) in zip(CASES, scheduled):
        rear = [r for r in later_impact_records(platform, params, climb, policy, "slope", speed) if r.wheel == "rear"]
        assert len(rear) == 1, (q_deg, angle_deg, rear)
        record, last = rear[0], policy.last_prediction("rear", check.t_s + 1e-9)
        assert (record.Ta_predicted_J, record.T_predicted_J) == (last.Ta_J, last.T_J)
        assert record.lead_s == pytest.approx(check.t_s - last.t_s, abs=1e-6) and record.lead_s <= 0.011
        assert record.Ta_model_J == pytest.approx(check.prediction.Ta, rel=1e-3)
        assert record.E_after_J == pytest.approx(check.E_after_J, rel=1e-3)
        assert record.T_simulated_J == pytest.approx(check.T_before_J, rel=1e-3)
        assert record.error == pytest.approx(record.E_after_J / last.Ta_J - 1.0, rel=1e-12)


def test_the_integrated_approach_changes_the_predictions_not_the_set_points(setup):
    """The approach is integrated while the set-point holds: the same set-points re-plan by re-plan as the
    policy carrying the state kinematically (and so the same climb), other logged predictions."""
    platform, params = setup
    q_deg, angle_deg, speed = CASES[0]
    runs = []
    for integrated in (True, False):
        policy = simulated_policy(platform, params, "coast", "servo")
        if not integrated:
            policy.approach = None
        climb = simulate_climb(platform, params, np.radians(q_deg), math.radians(angle_deg), speed, joints="servo",
                               scheduler=policy, real_time=False)
        runs.append((climb.schedule.requested_rad, [p.E_after_J for p in policy.predictions]))
    assert np.array_equal(runs[0][0], runs[1][0])
    assert len(runs[0][1]) == len(runs[1][1]) and runs[0][1] != runs[1][1]
