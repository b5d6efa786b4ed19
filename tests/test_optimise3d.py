"""3-D optima: verified, left and right apart on asymmetric terrain, the planar optimum on symmetric terrain.

- Symmetric slope: the 3-D NLP with left and right tied must find the planar NLP's
  optimum (same value to 1e-6 J): two formulations sharing neither model nor constraints
  code.
- Yawed slope: the optimum is verified (re-solved pose, impact QP, constraints on
  Pinocchio) and makes left and right differ; unlocking the differential cannot lower the
  best T_a (it raises T_a at every configuration, free wheel spins).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from admissible_energy.dynamics.compiler import jit_available
from admissible_energy.dynamics.errors import InputError
from admissible_energy.dynamics.platform import Platform
from admissible_energy.dynamics.robot.card import builtin_card_path, load_card
from admissible_energy.dynamics.robot.terrain import Terrain
from admissible_energy.optim.feasibility import VIOLATION_TOLERANCE
from admissible_energy.optim.solve import optimise
from admissible_energy.optim.robot_problem import optimise3d


def test_symmetric_optimum_is_the_planar_one(platform: Platform) -> None:
    angle = math.radians(30)
    planar = optimise(platform, "max", angle)
    ours = optimise3d(load_card(), Terrain(angle), "max")
    assert ours.value_J == pytest.approx(planar.value_J, abs=1e-6)
    assert set(ours.variables) == {"RE", "RS", "FS", "FE"}


@pytest.fixture(scope="module")
def yawed() -> tuple:
    card, terrain = load_card(), Terrain(math.radians(35), math.radians(30))
    locked = optimise3d(card, terrain, "max")
    free = optimise3d(card.with_roles({"differential_left": "passive"}), terrain, "max")
    return locked, free


def test_yawed_optimum_is_verified_and_asymmetric(yawed: tuple) -> None:
    locked, _ = yawed
    assert locked.max_violation <= VIOLATION_TOLERANCE
    assert locked.value_J == pytest.approx(locked.indicators.Ta)
    sides = [(f"{limb}_left_{k}", f"{limb}_right_{k}") for limb in ("rear", "front") for k in ("shoulder", "elbow")]
    assert max(abs(locked.joints[a] - locked.joints[b]) for a, b in sides) > math.radians(5)
    # A yawed slope meets one wheel first (front_right at this optimum: its leg reaches out
    # while the left one folds back).
    assert len(locked.indicators.pose.touching) == 1


def test_unlocking_cannot_lower_the_best(yawed: tuple) -> None:
    locked, free = yawed
    assert free.value_J >= locked.value_J - 1e-6


def test_rover_optimum() -> None:
    card = load_card(builtin_card_path("rocker_bogie"))
    best = optimise3d(card, Terrain(math.radians(30), math.radians(20)), "max")
    assert best.max_violation <= VIOLATION_TOLERANCE
    lo, hi = card.joints["front_left_knee"].limits_rad
    assert all(lo - 1e-9 <= v <= hi + 1e-9 for v in best.joints.values())
    assert np.isfinite(best.value_J) and best.value_J <= best.indicators.T


@pytest.mark.parametrize("indicator, spins_locked", [("Ta", True), pytest.param("Ta_com", False, marks=pytest.mark.slow)])
def test_other_indicators_and_locked_spins_verify(indicator: str, spins_locked: bool) -> None:
    """The masked closed forms of T_a (locked spins: conditions from the impact, T_a from the
    momentum start) and of T_a-COM agree with the impact QP at their optima."""
    card = load_card().with_convention(spins_locked=spins_locked)
    best = optimise3d(card, Terrain(math.radians(35), math.radians(30)), "max", indicator)
    assert best.value_J == pytest.approx(getattr(best.indicators, indicator), abs=1e-6)
    assert best.max_violation <= VIOLATION_TOLERANCE


@pytest.mark.slow
def test_unlocked_indicator_verifies() -> None:
    best = optimise3d(load_card(), Terrain(math.radians(35), math.radians(30)), "max", "Ta_ul")
    assert best.value_J == pytest.approx(best.indicators.Ta_ul, abs=1e-6)


def test_a_minimum_whose_solves_settle_at_the_rounding_floor_is_found() -> None:
    # At 30 deg, yaw 5 every SQP solve of the minimum reaches its optimum with residuals
    # hovering at 1e-9 to 3e-8; tolerances below that floor ran them out of iterations.
    best = optimise3d(load_card(), Terrain(math.radians(30), math.radians(5)), "min")
    assert best.max_violation <= VIOLATION_TOLERANCE
    assert best.solver == "sqpmethod"
    assert best.value_J == pytest.approx(best.indicators.Ta, abs=1e-9)


def test_the_verifications_pinocchio_model_is_shared_per_card_and_parameters() -> None:
    from admissible_energy.dynamics.robot.reference3d import reference3d_for

    card = load_card()
    p = card.parameter_vector()
    assert reference3d_for(card) is reference3d_for(card, p.copy())
    other = p.copy()
    other[0] *= 1.1
    assert reference3d_for(card, other) is not reference3d_for(card, p)
    unlocked = card.with_roles({"differential_left": "passive"})
    assert reference3d_for(unlocked) is not reference3d_for(card)


@pytest.mark.skipif(bool(jit_available()), reason="the CasADi shell JIT needs gcc")
def test_the_compiled_sqp_finds_the_same_optimum() -> None:
    card, terrain = load_card(), Terrain(math.radians(35), math.radians(30))
    compiled = optimise3d(card, terrain, "max", jit=True)
    assert compiled.value_J == pytest.approx(optimise3d(card, terrain, "max").value_J, abs=1e-9)
    assert compiled.max_violation <= VIOLATION_TOLERANCE


def test_jit_without_a_compiler_is_refused(monkeypatch: pytest.MonkeyPatch) -> None:
    from admissible_energy.optim import loop as _loop_module

    monkeypatch.setattr(_loop_module, "jit_available", lambda: "no gcc on PATH")
    with pytest.raises(InputError, match="needs a C compiler: no gcc on PATH"):
        optimise3d(load_card(), Terrain(math.radians(35), math.radians(30)), "max", jit=True)


def test_the_default_starts_reach_what_more_starts_reach() -> None:
    # At 35 deg, yaw 15, differential locked, 8 starts of the multistart stopped 0.08 J short
    # of the best maximum (3.66 against 3.74 J): its default must reach what half as many
    # again find, and so must the search.
    card, terrain = load_card(), Terrain(math.radians(35), math.radians(15))
    default = optimise3d(card, terrain, "max", search=False)
    more = optimise3d(card, terrain, "max", n_starts=24, search=False)
    assert default.value_J >= more.value_J - 1e-6
    assert default.value_J > optimise3d(card, terrain, "max", n_starts=8, search=False).value_J + 0.05
    searched = optimise3d(card, terrain, "max")  # the default: the search
    assert searched.searched and searched.value_J >= more.value_J - 1e-6
    # An explicit number of starts asks for the multistart, unless the search is asked for too.
    assert not optimise3d(card, terrain, "max", n_starts=4).searched
    assert optimise3d(card, terrain, "max", n_starts=4, search=True).searched


def test_a_3d_optimisation_prints_nothing(capfd: pytest.CaptureFixture[str]) -> None:
    optimise3d(load_card(), Terrain(math.radians(35), math.radians(0), "left"), "min")
    out, err = capfd.readouterr()
    assert out == "" and err == ""


def test_a_card_with_other_joint_limits_gets_its_own_nlp() -> None:
    import dataclasses

    from admissible_energy.optim.robot_nlp import build_nlp3d, variables

    card = load_card()
    joint = card.given[0]
    spec = card.joints[joint]
    lo, hi = spec.limits_rad
    narrow = dataclasses.replace(card, joints={**card.joints, joint: dataclasses.replace(spec, limits_rad=(lo / 2, hi / 2))})
    nlp = build_nlp3d(narrow)
    assert nlp is not build_nlp3d(card)
    np.testing.assert_array_equal(nlp.variables.lower, variables(narrow, False).lower)
    assert lo / 2 in nlp.variables.lower


def test_the_shared_3d_reference_gives_each_thread_its_own_scratch_data() -> None:
    import threading

    from admissible_energy.dynamics.robot.reference3d import reference3d_for

    ref = reference3d_for(load_card())
    seen = []
    thread = threading.Thread(target=lambda: seen.append(ref.data))
    thread.start()
    thread.join()
    assert seen[0] is not ref.data and ref.data is ref.data


def test_explicit_starts_replace_the_deterministic_ones(monkeypatch: pytest.MonkeyPatch) -> None:
    """``starts``: only those are solved (the deterministic starts are never made), a group's
    start is its members' mean, and the optimum is the multistart's."""
    from admissible_energy.optim import robot_problem

    card, slope = load_card("rocker_bogie"), Terrain(math.radians(20.0))
    best = optimise3d(card, slope)
    monkeypatch.setattr(robot_problem, "_starts", lambda *a, **k: pytest.fail("deterministic starts made"))
    start = {name: 0.5 * value for name, value in best.joints.items()}
    start["front_left_knee"] += 0.1  # the group's start is the knees' mean
    found = optimise3d(card, slope, starts=[start])
    assert found.starts == 1 and not found.searched
    assert all(math.isclose(found.joints[n], best.joints[n], abs_tol=1e-6) for n in best.joints)
    members = robot_problem.build_nlp3d(card, "Ta", True).variables.members
    rows = robot_problem.check_joint_starts(members, [start])
    k = next(i for i, group in enumerate(members) if "front_left_knee" in group)
    assert rows[0, k] == pytest.approx(np.mean([start[j] for j in members[k]]), abs=1e-15)


@pytest.mark.parametrize(("starts", "message"), [
    ([], "non-empty sequence"),
    ({"front_left_knee": 0.1}, "non-empty sequence"),
    ([(0.1, 0.2)], "start 0 is tuple"),
    ([{"front_left_knee": 0.1}], "start 0 lacks the joint"),
    ([{"front_left_knee": math.nan, "front_right_knee": 0.0}], "start 0 holds a value that is not finite"),
    ([{"front_left_knee": "a", "front_right_knee": 0.0}], "start 0 holds a value that is not a number"),
])
def test_bad_explicit_starts_are_refused(starts, message: str) -> None:
    with pytest.raises(InputError, match=message):
        optimise3d(load_card("rocker_bogie"), Terrain(math.radians(20.0)), starts=starts)
