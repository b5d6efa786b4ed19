"""The compiled enumeration of the impact's contact sets against numpy's (the reference)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from admissible_energy.dynamics import impact_sets
from admissible_energy.dynamics.buffered import BufferedFunction
from admissible_energy.dynamics.compiler import jit_available
from admissible_energy.dynamics.errors import ImpactError
from admissible_energy.dynamics.impact import ImpactProblem, solve_enumeration
from admissible_energy.dynamics.indicators import indicators_from_data, lock_rows
from admissible_energy.dynamics.platform import Platform
from admissible_energy.dynamics.reference import reference_for
from admissible_energy.optim import solve
from admissible_energy.optim.verification import pre_impact_velocity, reevaluate, verifier

#: The compiled and the numpy enumeration agree to this, J (and N s, m/s).
AGREEMENT = 1e-9
ENERGIES = ("T", "Ta", "Tc", "Ta_com", "Ta_ul", "T_post")


def _random_configurations(platform: Platform, n: int, seed: int) -> list[tuple[np.ndarray, float]]:
    """``n`` joint angles within the platform's limits that have a contact pose, each with a slope angle."""
    rng = np.random.default_rng(seed)
    low, high = platform.joint_bounds_rad()
    out: list[tuple[np.ndarray, float]] = []
    while len(out) < n:
        q, theta = rng.uniform(low, high), rng.uniform(math.radians(5.0), math.radians(75.0))
        try:
            reevaluate(platform, q, theta, platform.speed_m_s, "numpy")
        except Exception:  # no contact pose: not a case for the comparison
            continue
        out.append((q, theta))
    return out


def _largest_difference(a, b) -> float:
    """Largest difference of every energy and impulse of two :class:`Indicators`."""
    energies = max(abs(getattr(a, k) - getattr(b, k)) for k in ENERGIES)
    impulses = max(abs(a.impulses_Ns[c] - b.impulses_Ns[c]) for c in a.impulses_Ns)
    return max(energies, impulses, float(np.max(np.abs(a.va - b.va))))


@pytest.mark.skipif(bool(jit_available()), reason="needs a C compiler")
def test_the_compiled_enumeration_agrees_with_numpy_on_random_configurations(platform: Platform) -> None:
    """On 150 random configurations and slopes (the Pinocchio reference's M and rows), the
    compiled Function and numpy agree on every energy, impulse and the active set to 1e-9;
    more than one active set occurs."""
    sets = set()
    for q, theta in _random_configurations(platform, 150, seed=3):
        compiled = reevaluate(platform, q, theta, platform.speed_m_s, "compiled")
        reference = reevaluate(platform, q, theta, platform.speed_m_s, "numpy")
        assert compiled.indicators.active_contacts == reference.indicators.active_contacts, (q, theta)
        assert _largest_difference(compiled.indicators, reference.indicators) <= AGREEMENT, (q, theta)
        # The world points come from two computations of the same Pinocchio pass (generated C, numpy).
        assert compiled.constraints.keys() == reference.constraints.keys()
        assert max(abs(compiled.constraints[k] - reference.constraints[k]) for k in compiled.constraints) <= 1e-12
        sets.add(compiled.indicators.active_contacts)
    assert len(sets) >= 2, sets


def test_with_the_spins_locked_the_function_agrees_with_numpy(platform: Platform) -> None:
    """The spins-locked convention (its Function on CasADi's virtual machine: the same
    expressions the compiler is given, without the compile): T_a, T_a-ul, the post-impact
    velocity and the impulses agree with numpy's enumeration to 1e-9 on 100 configurations."""
    function = BufferedFunction(impact_sets.build_function(True, {}))
    for q, theta in _random_configurations(platform, 100, seed=5):
        M, A, v1, g, com = _data(platform, tuple(np.degrees(q)), math.degrees(theta))
        energies, impact, _ = indicators_from_data(M, A, v1, g, com, theta, platform.lumped_mass_kg(), "enumeration",
                                                   True)
        got = impact_sets.solve_sets(M, A, v1, True, function=function)
        assert got.impact.active_ineq.tolist() == impact.active_ineq.tolist()
        assert abs(got.Ta - energies["Ta"]) <= AGREEMENT and abs(got.Ta_ul - energies["Ta_ul"]) <= AGREEMENT
        assert np.allclose(got.impact.v2, impact.v2, atol=AGREEMENT, rtol=0)
        for ours, theirs in ((got.impact.impulse_ineq, impact.impulse_ineq), (got.impact.impulse_lock,
                                                                                impact.impulse_lock)):
            assert np.allclose(ours, theirs, atol=AGREEMENT, rtol=0)


def _data(platform: Platform, q_deg: tuple[float, ...], theta_deg: float) -> tuple[np.ndarray, ...]:
    ref = reference_for(platform)
    g, M, A, points = ref.impact_data(np.radians(q_deg), math.radians(theta_deg))
    return M, A, pre_impact_velocity(platform, platform.speed_m_s), g, points["vehicle_com"]


def _difference(function: BufferedFunction, platform: Platform, spins_locked: bool) -> float:
    """Largest T_a difference of ``function`` against numpy over a few configurations."""
    worst = 0.0
    for q, theta in _random_configurations(platform, 12, seed=11):
        M, A, v1, g, com = _data(platform, tuple(np.degrees(q)), math.degrees(theta))
        energies, _, _ = indicators_from_data(M, A, v1, g, com, theta, platform.lumped_mass_kg(), "enumeration",
                                              spins_locked)
        got = impact_sets.solve_sets(M, A, v1, spins_locked, function=function)
        worst = max(worst, abs(got.Ta - energies["Ta"]), abs(got.Ta_ul - energies["Ta_ul"]))
    return worst


def test_a_sign_error_in_the_projector_is_caught(platform: Platform, monkeypatch: pytest.MonkeyPatch) -> None:
    """The comparison is sharp: the Function built with ``v_a = v1 + Q Q^T M v1`` (a sign of
    the projector flipped) differs from numpy by far more than the agreement; built right
    (on CasADi's virtual machine) it does not."""
    right = BufferedFunction(impact_sets.build_function(False, {}))
    assert _difference(right, platform, False) <= AGREEMENT

    def flipped(self, v1, Mv1):
        import casadi as ca

        coefs = [ca.dot(q, Mv1) for q in self.q]
        va = v1 + sum((c * q for c, q in zip(coefs, self.q)), ca.SX.zeros(9))
        return va, 0.5 * ca.dot(va, ca.SX.zeros(9) + Mv1 + sum((c * m for c, m in zip(coefs, self.mq)),
                                                             ca.SX.zeros(9)))

    monkeypatch.setattr(impact_sets._Basis, "admissible", flipped)
    wrong = BufferedFunction(impact_sets.build_function(False, {}))
    assert _difference(wrong, platform, False) > 1e-3


def test_dependent_ground_rows_share_the_impulse_as_numpy_does(platform: Platform) -> None:
    """Both ground rows the same row (dependent): the minimum-norm split of the numpy
    enumeration, the same velocity and energy, and the rank shows the dependence."""
    M, A, v1, g, com = _data(platform, (45.0, 45.0, -45.0, -45.0), 25.0)
    A = A.copy()
    A[1] = A[2]
    problem = ImpactProblem(M=M, A_eq=A[:1], A_ineq=A[1:], A_lock=lock_rows(True, False), v1=v1)
    reference = solve_enumeration(problem)
    got = impact_sets.solve_sets(M, A, v1, False, function=BufferedFunction(impact_sets.build_function(False, {})))
    assert reference.active_ineq.tolist() == [True, True]
    assert got.impact.active_ineq.tolist() == [True, True]
    assert np.allclose(got.impact.impulse_ineq, reference.impulse_ineq, atol=AGREEMENT, rtol=0)
    assert np.allclose(got.impact.v2, reference.v2, atol=AGREEMENT, rtol=0)
    rank = BufferedFunction(impact_sets.build_function(False, {}))(M, A, v1)[0][impact_sets.Layout.RANK]
    assert rank.tolist() == [5.0, 6.0, 6.0, 6.0]


def test_a_mass_matrix_not_positive_definite_is_refused_and_no_approach_is_rest(platform: Platform) -> None:
    function = BufferedFunction(impact_sets.build_function(False, {}))
    M, A, v1, _, _ = _data(platform, (45.0, 45.0, -45.0, -45.0), 25.0)
    bad = M.copy()
    bad[4, 4] = -1.0
    with pytest.raises(ImpactError, match="not positive definite"):
        impact_sets.solve_sets(bad, A, v1, False, function=function)
    rest = impact_sets.solve_sets(M, A, np.zeros(9), False, function=function)
    assert rest.Ta == 0.0 and not rest.impact.active_ineq.any() and np.all(rest.impact.v2 == 0.0)


def test_the_verifier_follows_admissible_jit(platform: Platform, monkeypatch: pytest.MonkeyPatch) -> None:
    """``ADMISSIBLE_JIT=0`` verifies with numpy and says so in the result; where a compiler
    answers the compiled enumeration verifies, and the verified value is the same."""
    angle = math.radians(35.0)
    monkeypatch.setenv("ADMISSIBLE_JIT", "0")
    assert verifier()[0] == "numpy"
    by_numpy = solve.optimise(platform, "max", angle, screen=False, n_starts=2)
    assert by_numpy.verification.startswith("numpy enumeration") and "ADMISSIBLE_JIT" in by_numpy.verification
    if jit_available():
        return
    monkeypatch.delenv("ADMISSIBLE_JIT")
    with monkeypatch.context() as without_cache:
        without_cache.setenv("ADMISSIBLE_JIT_CACHE", "0")
        assert verifier() == ("numpy", "numpy enumeration of the contact sets (ADMISSIBLE_JIT_CACHE=0: nothing "
                                       "compiled is kept)")
    assert verifier()[0] == "compiled"
    by_c = solve.optimise(platform, "max", angle, screen=False, n_starts=2)
    assert by_c.verification == "every contact set in compiled C"
    assert abs(by_c.value_J - by_numpy.value_J) <= AGREEMENT
