"""The impact-ahead policy's re-plan made fast without changing what it computes.

- The prediction's points, mass matrix and wheel Jacobians evaluated through numpy buffers
  (:class:`dynamics.buffered.BufferedFunction`) are those of an ordinary CasADi call of the same
  expressions (a transposed or mis-sliced output would differ: the Jacobians are 2 x 9, the wheel
  centres' columns are the wheels).
- The prediction's T_a from the pose's matrices evaluated once equals T_a evaluated from the state.
- Over a climb with fly-off (a slope then a plateau, coasting at 2.5 m/s), the policy chooses the
  same set-points re-plan by re-plan, with the same predicted energies and times, as the same policy
  evaluating through ordinary CasADi calls (the earlier implementation), and it moves (a constant
  schedule would compare nothing).
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

from admissible_energy.dynamics import impact_prediction as ip
from admissible_energy.dynamics import instant_indicators as ii
from admissible_energy.dynamics.model import N_COORDS, vehicle_com, wheel_centres
from admissible_energy.dynamics.platform import PARAMETER_NAMES, load_platform
from admissible_energy.dynamics.simulation.climb import simulate_climb
from admissible_energy.dynamics.simulation.parameters import load_parameters
from admissible_energy.optim.impact_ahead import simulated_policy

START_DEG = [45.0, 45.0, -45.0, -45.0]


class _PlainCall:
    """A CasADi Function called the ordinary way (DM in, DM out, converted to numpy)."""

    def __init__(self, function: ca.Function) -> None:
        self.function = function

    def __call__(self, *args: np.ndarray) -> list[np.ndarray]:
        out = [np.array(x) for x in self.function(*args)]
        return [x.ravel() if x.shape[1] == 1 else x for x in out]


def _plain_points() -> _PlainCall:
    g = ca.SX.sym("g", N_COORDS)
    p = ca.SX.sym("p", len(PARAMETER_NAMES))
    return _PlainCall(ca.Function("points", [g, p], [wheel_centres(g, p), vehicle_com(g, p),
                                                     *ii.state_functions()(g, p)]))


@pytest.fixture(scope="module")
def setup():
    return load_platform(), load_parameters()


def test_the_buffered_evaluation_is_the_plain_casadi_call(setup):
    platform, _ = setup
    p = platform.vector()
    plain = _plain_points()
    rng = np.random.default_rng(3)
    for _ in range(5):
        g = np.concatenate([rng.normal(0.0, 0.2, 3), np.radians(START_DEG) + rng.normal(0.0, 0.3, 4),
                            rng.normal(0.0, 1.0, 2)])
        wheels, com, M, jac = ip._evaluate(g, p)
        ref = plain(g, p)
        for got, want in zip((wheels, com, M, jac["rear"], jac["front"]), ref):
            assert got.shape == want.shape
            assert np.allclose(got, want, rtol=1e-12, atol=1e-14)
        assert not np.allclose(wheels[:, 0], wheels[:, 1])  # the columns are distinct wheels


@pytest.fixture(scope="module")
def climb_states(setup):
    """The policy's states and set-points over a climb with fly-off (re-plans applied whatever their time)."""
    platform, params = setup
    policy = simulated_policy(platform, params, "coast", "servo")
    calls = []

    def recorded(state):
        out = policy(state)
        calls.append((state, np.array(out)))
        return out

    simulate_climb(platform, params, np.radians(START_DEG), math.radians(20.0), 2.5, joints="servo",
                   terrain="plateau", terrain_sizes={"height_m": 0.1}, scheduler=recorded, real_time=False)
    return calls, policy


def test_the_prediction_s_T_a_from_the_evaluated_pose_is_T_a_from_the_state(setup, climb_states):
    platform, _ = setup
    calls, policy = climb_states
    checked = 0
    for state, _ in calls[::3]:
        impact = ip.next_impact(policy.platform, state.g, state.v, state.terrain, fly=True)
        if impact is None:
            continue
        predicted = ip.predict_impact(policy.platform, state.g, state.v, state.q_rad, impact, state.terrain,
                                      joints="servo", armature_kg_m2=policy.armature)
        alone = ii.instant_indicators(policy.platform, predicted.g, predicted.v, predicted.contacts)
        assert alone.Ta == pytest.approx(predicted.Ta, rel=1e-12, abs=1e-15)
        checked += 1
    assert checked >= 5


def test_the_policy_chooses_the_set_points_it_chose_through_plain_casadi_calls(setup, climb_states, monkeypatch):
    platform, params = setup
    calls, policy = climb_states
    assert policy.evaluations >= 20 and policy.failures < policy.evaluations
    travel = np.max(np.abs(np.array([out for _, out in calls]) - np.radians(START_DEG)))
    assert travel > math.radians(1.0)  # the schedule moves: the comparison below compares choices
    plain = _plain_points()
    monkeypatch.setattr(ip, "_function", lambda: plain)
    monkeypatch.setattr(ip, "instant_indicators",
                        lambda *args, evaluated=None, **kw: ii.instant_indicators(*args, **kw))
    monkeypatch.setattr(ii, "_buffered_state", lambda: _PlainCall(ii.state_functions()))
    earlier = simulated_policy(platform, params, "coast", "servo")
    for state, chosen in calls:
        assert np.allclose(earlier(state), chosen, rtol=0.0, atol=1e-9)
    assert earlier.evaluations == policy.evaluations
    # and predicted the same energies (the choice is a pattern search's: robust to small errors; these are not)
    assert len(earlier.predictions) == len(policy.predictions) >= 20
    for mine, theirs in zip(policy.predictions, earlier.predictions):
        for a, b in ((mine.E_after_J, theirs.E_after_J), (mine.Ta_J, theirs.Ta_J), (mine.time_left_s, theirs.time_left_s)):
            assert a == pytest.approx(b, rel=1e-9, abs=1e-12)
