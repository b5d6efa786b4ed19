"""The warm 3-D re-plan of a robot card's online schedule (optim.robot_replan, optim.schedulers
on a card, the card study's statement of its rate)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from admissible_energy.dynamics.errors import SolveError
from admissible_energy.dynamics.robot.card import load_card
from admissible_energy.dynamics.robot.reference3d import reference3d_for
from admissible_energy.dynamics.robot.terrain import Terrain
from admissible_energy.dynamics.simulation.card_climb import coasting_card
from admissible_energy.dynamics.simulation.card_schedule import servo_joints
from admissible_energy.dynamics.simulation.schedule import ScheduleState
from admissible_energy.optim import robot_replan
from admissible_energy.optim.loop import Rejection
from admissible_energy.optim.robot_problem import RobotProblem, optimise3d
from admissible_energy.optim.robot_replan import WarmReplan3D
from admissible_energy.optim.schedulers import OnlineScheduler
from admissible_energy.studies import card_schedule_report as report
from admissible_energy.studies import card_schedule_study as study

SPEED_RAD_S = 6.0


@pytest.fixture(scope="module")
def rover():
    return coasting_card(load_card("rocker_bogie"))


@pytest.fixture()
def warm(rover) -> WarmReplan3D:
    replan = WarmReplan3D(rover, servo_joints(rover))
    replan.seed(math.radians(20.0))
    return replan


def test_the_warm_replan_is_the_full_optimisers_verified_optimum(rover, warm) -> None:
    # In turn, as a climb meets them; each state's optimum re-found by the full optimiser (its search).
    for deg in (21.0, 24.0, 15.0, 8.0):
        outcome = warm.replan(math.radians(deg))
        assert outcome.reason == "" and outcome.q_rad is not None
        best = optimise3d(rover, Terrain(math.radians(deg)), search=True)
        assert np.allclose(outcome.q_rad, [best.joints[n] for n in warm.names], atol=1e-6)
        assert math.isclose(outcome.value_J, best.value_J, rel_tol=1e-7)
    # T_a falls as the slope steepens (the value is the state's, not the start's).
    assert warm.replan(math.radians(10.0)).value_J > warm.replan(math.radians(25.0)).value_J


def test_a_warm_replan_across_a_change_of_contact_sets_fails_rather_than_answer_wrong(rover, warm) -> None:
    # Between 20 and 30 deg the rover's active ground contacts change: the previous sets hold no optimum there.
    outcome = warm.replan(math.radians(30.0))
    best = optimise3d(rover, Terrain(math.radians(30.0)))
    if outcome.q_rad is not None:
        assert math.isclose(outcome.value_J, best.value_J, rel_tol=1e-7)
    else:
        assert outcome.reason and math.isnan(outcome.value_J)


def test_a_wrong_warm_solution_does_not_verify(warm, monkeypatch) -> None:
    solve = warm._solve

    def off_by_a_tenth(*args, **kwargs):  # converged, but at a knee angle 0.1 rad from the NLP's answer
        run, lam_x, lam_g = solve(*args, **kwargs)
        assert run.success
        x = run.x.copy()
        x[0] -= 0.1
        return type(run)(**{**run.__dict__, "x": x}), lam_x, lam_g

    before = warm.warm.x.copy()
    monkeypatch.setattr(warm, "_solve", off_by_a_tenth)
    outcome = warm.replan(math.radians(21.0))
    assert outcome.q_rad is None and "does not verify" in outcome.reason
    assert np.array_equal(warm.warm.x, before)  # the warm start stays at the last verified optimum


def test_at_an_unchanged_state_the_warm_sqp_stops_at_its_first_optimality_check(warm) -> None:
    first = warm.replan(math.radians(20.0))
    problem = warm._problem(Terrain(math.radians(20.0)))
    P = problem.parameters(warm.warm.sets)
    run, _, _ = warm._solve(problem.nlp, warm.warm.x, P, warm.warm.bounds)
    assert run.success and run.iterations == 0  # the previous primal-dual point is optimal here
    again = warm.replan(math.radians(20.0))
    assert np.array_equal(again.q_rad, first.q_rad) and again.value_J == first.value_J


def _state(q: np.ndarray, deg: float) -> ScheduleState:
    return ScheduleState(0.0, q, np.zeros(2), q, 0.8, 0.0, math.radians(deg), 0.0)


def test_an_unverified_warm_replan_keeps_the_previous_setpoint_and_is_counted(rover, monkeypatch) -> None:
    here = np.radians([30.0, 30.0])
    online = OnlineScheduler(rover, here, SPEED_RAD_S, 100.0)
    online.warm_up(math.radians(20.0))
    monkeypatch.setattr(RobotProblem, "verify", lambda self, cand: Rejection("planted"))
    monkeypatch.setattr(WarmReplan3D, "seed", lambda self, *a, **k: (_ for _ in ()).throw(SolveError("planted")))
    out = online(_state(here, 21.0))
    assert np.array_equal(out, here)
    assert online.failures == 1 and online.fallbacks == 1
    assert online.warm_failures == ["the warm solution does not verify: planted"]
    assert len(online.cpu_s) == 1 and online.cpu_s[0] > 0.0


def test_a_failed_warm_replan_falls_back_to_the_full_optimiser_counted(rover, monkeypatch) -> None:
    here = np.radians([30.0, 30.0])
    online = OnlineScheduler(rover, here, SPEED_RAD_S, 100.0)
    online.warm_up(math.radians(20.0))
    monkeypatch.setattr(robot_replan.WarmReplan3D, "replan",
                        lambda self, a: robot_replan.ReplanOutcome(None, float("nan"), "planted"))
    out = online(_state(here, 20.0))
    best = optimise3d(rover, Terrain(math.radians(20.0)))
    target = np.array([best.joints[n] for n in servo_joints(rover)])
    reach = SPEED_RAD_S / 100.0  # the servos' reach in one period
    assert np.allclose(out, here + np.clip(target - here, -reach, reach), atol=1e-9)
    assert online.failures == 0 and online.fallbacks == 1 and online.warm_failures == ["planted"]


def test_the_online_rate_the_study_states_is_the_one_its_runs_used() -> None:
    rows = [{"schedule": "online", "replans": 100, "late": 0, "fallbacks": 0, "wall_mean_ms": 3.0,
             "wall_max_ms": 6.5, "cpu_mean_ms": 2.5, "cpu_max_ms": 5.0},
            {"schedule": "online", "replans": 300, "late": 0, "fallbacks": 1, "wall_mean_ms": 1.0,
             "wall_max_ms": 9.0, "cpu_mean_ms": 1.0, "cpu_max_ms": 8.0}]
    text = report.online_sentence(rows, study.ONLINE_RATE_HZ)
    assert study.ONLINE_RATE_HZ == 100.0
    assert text.startswith("The online schedule re-plans at 100 Hz (a 10 ms period)")
    assert "its wall time was 1.50 ms on average and 9.00 ms at worst" in text  # weighted by the re-plans
    assert "0 late and 1 falling back to the full optimiser, so 100 Hz held in every run" in text
    assert "shared" not in text
    rows[1]["late"] = 3
    busy = report.online_sentence(rows, 100.0, load=2.25)
    assert "did not hold throughout: 3 re-plans overran the 10 ms period" in busy
    assert busy.endswith("(its load reached 2.2 per processor): a re-plan's wall time also holds any wait for a "
                         "processor.")


def test_the_sweep_sentence_counts_the_fallbacks_apart_from_the_warm_replans() -> None:
    sweep = {"walls_s": [0.002, 0.004, 0.030], "cpu_s": [0.002, 0.003, 0.020], "fallback_at": [2],
             "angles_deg": [10.0, 11.0, 12.0],
             "fallbacks": ["the warm solve did not converge (Search_Direction_Becomes_Too_Small)"]}
    text = report.sweep_sentence(sweep)
    assert "3 in turn" in text and "warm ones' wall time 3.00 ms mean, 4.00 ms at worst" in text
    assert ("1 fell back to the full optimiser (at 12 deg: the warm solve did not converge), taking up to 30.0 ms"
            in text)


def test_the_reference_keeps_its_last_configuration_without_going_stale(rover) -> None:
    ref = reference3d_for(rover)
    a = np.zeros(6 + ref.layout.n)
    b = a.copy()
    b[2], b[4] = 0.3, 0.2
    qa = ref.configuration(a)
    qa[:] = 7.0  # the caller's copy
    assert not np.array_equal(ref.configuration(a), qa)
    assert ref.configuration(b)[2] == 0.3 and ref.configuration(a)[2] == 0.0
    assert not np.array_equal(ref.velocity_map(a), ref.velocity_map(b))
    assert np.array_equal(ref.velocity_map(b), ref._velocity_map(b))


def test_every_rest_is_solved_anew_and_is_the_callers_own(rover, monkeypatch) -> None:
    # A timed re-plan must pay for its pose: nothing is kept from one call to the next.
    from admissible_energy.dynamics.robot import rest

    calls = []
    functions = rest.robot_functions

    def counted(card):
        calls.append(card.name)
        return functions(card)

    monkeypatch.setattr(rest, "robot_functions", counted)
    joints = {n: 0.6 for n in servo_joints(rover)}
    first = rest.resting_pose(rover, joints)
    solved = len(calls)
    first.config[:] = 9.0  # the caller's copy
    again = rest.resting_pose(rover, joints)
    assert solved >= 1 and len(calls) == 2 * solved
    assert np.all(np.abs(again.config) < 9.0) and again.supporting == first.supporting
    other = rest.resting_pose(rover, {n: 0.3 for n in joints})
    assert not np.allclose(other.config, again.config)
