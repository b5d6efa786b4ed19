"""The impact's active set found directly (dynamics.impact_active) against the QP (Clarabel)
and the enumeration of every active set, on random robot states and planted cases."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from admissible_energy.dynamics.errors import AdmissibleError
from admissible_energy.dynamics.impact import (ImpactProblem, _approach_speed, solve_clarabel, solve_enumeration,
                                               solve_qp)
from admissible_energy.dynamics.impact_active import strict_active_set
from admissible_energy.dynamics.robot import indicators3d as i3
from admissible_energy.dynamics.robot.card import load_card
from admissible_energy.dynamics.robot.terrain import Terrain
from admissible_energy.dynamics.simulation.card_climb import coasting_card


def _random_problems(card, n: int, seed: int) -> list[ImpactProblem]:
    """Impact problems of ``card`` at random joints (within limits) and slopes (yawed half the time)."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        joints = {name: float(rng.uniform(*card.joints[name].limits_rad)) for name in card.given}
        yaw = float(rng.uniform(-40, 40)) if rng.random() < 0.5 else 0.0
        terrain = Terrain(math.radians(float(rng.uniform(5, 50))), math.radians(yaw))
        try:
            pose, data = i3.contact_pose(card, terrain, joints)
        except AdmissibleError:
            continue
        out.append(i3.impact_problem(card, pose, data))
    return out


@pytest.fixture(scope="module")
def problems() -> list[ImpactProblem]:
    return _random_problems(load_card(), 12, 1) + _random_problems(coasting_card(load_card("rocker_bogie")), 12, 2)


def test_the_direct_set_is_the_qps_and_the_enumerations(problems) -> None:
    direct = 0
    for problem in problems:
        unit = dataclasses.replace(problem, v1=problem.v1 / _approach_speed(problem))
        direct += strict_active_set(unit) is not None
        ours, qp, every = solve_qp(problem), solve_clarabel(problem), solve_enumeration(problem)
        assert np.array_equal(ours.active_ineq, qp.active_ineq)
        scale = max(1.0, float(np.max(np.abs(qp.v2))))
        assert np.allclose(ours.v2, qp.v2, rtol=0, atol=1e-10 * scale)
        impulses = np.concatenate([qp.impulse_eq, qp.impulse_ineq])
        size = max(1.0, float(np.max(np.abs(impulses))))
        assert np.allclose(np.concatenate([ours.impulse_eq, ours.impulse_ineq]), impulses, rtol=0, atol=1e-10 * size)
        # The enumeration, an independent route: the same post-impact velocity.
        assert np.allclose(ours.v2, every.v2, rtol=0, atol=1e-8 * scale)
    # The shortcut is the usual route on robot states, not a rare one.
    assert direct >= len(problems) // 2


def test_dependent_rows_are_left_to_the_qp() -> None:
    # Two ground contacts with the same row: the impulses are a family, the interior point spreads them.
    M = np.diag([2.0, 3.0])
    row = np.array([[0.0, 1.0]])
    problem = ImpactProblem(M=M, A_eq=np.array([[1.0, 0.0]]), A_ineq=np.vstack([row, row]),
                            A_lock=np.zeros((0, 2)), v1=np.array([1.0, -1.0]))
    assert strict_active_set(problem) is None
    ours, qp = solve_qp(problem), solve_clarabel(problem)
    assert np.array_equal(ours.active_ineq, qp.active_ineq) and ours.active_ineq.all()
    assert np.allclose(ours.impulse_ineq, qp.impulse_ineq) and ours.impulse_ineq[0] == pytest.approx(1.5)


def test_a_contact_at_the_threshold_is_left_to_the_qp() -> None:
    # A ground contact that touches and neither separates nor carries an impulse: degenerate.
    M = np.eye(2)
    problem = ImpactProblem(M=M, A_eq=np.array([[1.0, 0.0]]), A_ineq=np.array([[0.0, 1.0]]),
                            A_lock=np.zeros((0, 2)), v1=np.array([1.0, 0.0]))
    assert strict_active_set(problem) is None
    assert np.allclose(solve_qp(problem).v2, [0.0, 0.0])


def test_a_strict_case_is_solved_directly_and_right() -> None:
    # The slope's row couples x and y: stopping along it alone drives y into the ground
    # (v2 = (0.5, -0.5)), so the ground engages: v2 = 0, ground impulse 1 N s.
    problem = ImpactProblem(M=np.eye(2), A_eq=np.array([[1.0, 1.0]]), A_ineq=np.array([[0.0, 1.0]]),
                            A_lock=np.zeros((0, 2)), v1=np.array([1.0, 0.0]))
    found = strict_active_set(problem)
    assert found is not None and found[0].tolist() == [True]
    ours, qp = solve_qp(problem), solve_clarabel(problem)
    assert np.allclose(ours.v2, [0.0, 0.0], atol=1e-12) and ours.impulse_ineq[0] == pytest.approx(1.0, abs=1e-12)
    assert ours.impulse_eq[0] == pytest.approx(-1.0, abs=1e-12)
    assert np.allclose(ours.v2, qp.v2, atol=1e-9) and np.allclose(ours.impulse_ineq, qp.impulse_ineq, atol=1e-9)
