"""Configuration NLPs: ordering of optima, infeasibility, verification (brute force: test_search)."""

from __future__ import annotations

import json
import math

import casadi as ca
import numpy as np
import pytest

from admissible_energy.dynamics.errors import SolveError
from admissible_energy.dynamics.indicators import evaluate
from admissible_energy.dynamics.platform import JOINTS, load_platform, to_toml
from admissible_energy.optim.link_design import with_link_lengths
from admissible_energy.optim.nlp import design_parameters
from admissible_energy.optim.solve import VIOLATION_TOLERANCE, optimise, reference_constraints
from admissible_energy.studies.cli import main

THETA = math.radians(40.0)
DEFAULT_Q = np.radians([45.0, 45.0, -45.0, -45.0])


@pytest.fixture(scope="module")
def platform():
    return load_platform()


@pytest.fixture(scope="module")
def optima(platform):
    return {obj: optimise(platform, obj, THETA) for obj in ("max", "min")}


def test_max_beats_default_beats_min(platform, optima) -> None:
    default = evaluate(platform, DEFAULT_Q, THETA).Ta
    assert optima["max"].value_J > default > optima["min"].value_J
    for result in optima.values():
        assert result.max_violation <= VIOLATION_TOLERANCE
        assert result.status == "Solve_Succeeded"
        assert result.solver in ("sqpmethod", "ipopt")


def test_optimum_re_evaluates_independently(platform, optima) -> None:
    for result in optima.values():
        again = evaluate(platform, result.q_rad, THETA, method="enumeration")
        assert again.Ta == pytest.approx(result.value_J, abs=1e-7)
        assert again.active_contacts == result.indicators.active_contacts
        cons = reference_constraints(platform, result.q_rad, THETA)
        assert min(cons.values()) >= -VIOLATION_TOLERANCE
        for name in result.binding_constraints:
            if not name.startswith("lcp_"):
                assert abs(cons[name]) <= 1e-6


def test_result_reports_its_starts_candidates_and_time(platform) -> None:
    from admissible_energy.optim.starts import default_starts

    starts = default_starts(platform, 3)
    result = optimise(platform, "max", THETA, starts=starts)
    assert result.starts == 3 and result.candidates >= 1
    assert 0.0 < result.solve_time_s < 60.0


def test_verification_names_the_binding_lcp_conditions(platform) -> None:
    """A sign condition of the impact LCP with no slack at the NLP's solution is reported
    as binding beside the terrain constraints."""
    from admissible_energy.dynamics.symbolic_indicators import ACTIVE_SETS
    from admissible_energy.optim.nlp import build_nlp
    from admissible_energy.optim.solve import nlp_parameters, verify_solution

    nlp = build_nlp("Ta", ACTIVE_SETS[0], len(platform.outline_m), False, platform.convention)
    P = nlp_parameters(platform, THETA, platform.speed_m_s, 1.0)
    value, g = nlp.values(DEFAULT_Q, P)
    lcp = [i for i, n in enumerate(nlp.constraint_names) if n.startswith("lcp_")]
    g = np.array(g, dtype=float)
    g[lcp[0]] = 0.0
    ind = evaluate(platform, DEFAULT_Q, THETA, method="enumeration")
    candidate = verify_solution(platform, DEFAULT_Q, THETA, platform.speed_m_s, "Ta", ind.Ta, g, nlp.constraint_names)
    assert not isinstance(candidate, str), candidate
    assert nlp.constraint_names[lcp[0]] in candidate.binding


def test_impossible_constraints_are_infeasible(platform) -> None:
    impossible = platform.replace(collision_margin_m=1.0)
    with pytest.raises(SolveError) as info:
        optimise(impossible, "max", THETA, n_starts=2)
    assert "Infeasible" in info.value.status


def test_failed_solve_is_not_reported_as_optimum(tmp_path, capsys) -> None:
    path = tmp_path / "impossible.toml"
    path.write_text(to_toml(load_platform().replace(collision_margin_m=1.0)))
    code = main(["optimise", "--objective", "max", "--angle", "40", "--starts", "2", "--platform", str(path), "--json"])
    captured = capsys.readouterr()
    assert code == 1
    assert captured.out == ""
    assert "Infeasible" in captured.err and len(captured.err.strip().splitlines()) == 1


def test_optimise_json(platform, capsys) -> None:
    """The JSON optimum is what an independent evaluation of its joint angles gives."""
    assert main(["optimise", "--objective", "min", "--angle", "40", "--starts", "2", "--indicator", "Ta_com",
                 "--json"]) == 0
    payload = json.loads(capsys.readouterr().out)
    expected = {"objective", "indicator", "angle_deg", "q_deg", "value_J", "Ta", "active_contacts", "status",
                "solver", "max_violation", "binding_constraints", "solve_time_s", "starts"}
    assert set(payload) == expected
    assert (payload["objective"], payload["indicator"], payload["angle_deg"]) == ("min", "Ta_com", 40.0)
    q = np.radians([payload["q_deg"][j] for j in JOINTS])
    again = evaluate(platform, q, THETA, method="enumeration")
    assert payload["value_J"] == pytest.approx(again.Ta_com, abs=1e-9)
    assert payload["Ta"] == pytest.approx(again.Ta, abs=1e-9)
    assert payload["active_contacts"] == list(again.active_contacts)
    cons = reference_constraints(platform, q, THETA)
    assert payload["max_violation"] == pytest.approx(max(0.0, -min(cons.values())), abs=1e-12)
    assert all(abs(cons[n]) <= 1e-6 for n in payload["binding_constraints"] if not n.startswith("lcp_"))


@pytest.mark.parametrize("indicator", ["Ta_com", "Ta_ul"])
def test_other_indicators_optimise_and_verify(platform, indicator) -> None:
    result = optimise(platform, "max", THETA, indicator=indicator, n_starts=3)
    again = evaluate(platform, result.q_rad, THETA)
    assert getattr(again, indicator) == pytest.approx(result.value_J, abs=1e-7)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_sqp_first_matches_ipopt_alone(platform, seed: int) -> None:
    """The default solvers (SQP, IPOPT where it fails) and IPOPT alone, on the same NLPs and
    starts, reach the same verified optima on random platforms and slopes."""
    from conftest import random_links_and_com

    rng = np.random.default_rng(100 + seed)
    other = platform.replace(**random_links_and_com(rng, platform))
    theta = math.radians(rng.uniform(15.0, 45.0))
    for objective in ("max", "min"):
        default = optimise(other, objective, theta, n_starts=4)
        alone = optimise(other, objective, theta, n_starts=4, solvers=("ipopt",))
        assert alone.solver == "ipopt"
        assert default.value_J == pytest.approx(alone.value_J, abs=1e-6), (seed, objective)


def test_compiled_sqp_gives_the_same_optima(platform, optima, tmp_path, monkeypatch) -> None:
    """optimise(jit=True) (SQP functions compiled by gcc) reaches the VM's optima and
    leaves no generated files in the working directory."""
    from admissible_energy.dynamics.compiler import jit_available

    if jit_available():
        pytest.skip(jit_available())
    monkeypatch.chdir(tmp_path)
    for objective, result in optima.items():
        compiled = optimise(platform, objective, THETA, jit=True)
        assert compiled.value_J == pytest.approx(result.value_J, abs=1e-9), objective
        assert compiled.max_violation <= VIOLATION_TOLERANCE
    assert list(tmp_path.iterdir()) == []


def test_the_design_nlps_parameters_are_those_of_the_platform_with_new_lengths(platform) -> None:
    """The symbolic link lengths of the design NLP set the same parameters as
    :func:`optim.link_lengths.with_link_lengths` (lengths of both limbs, COMs scaled along)."""
    p = ca.SX.sym("p", len(platform.vector()))
    lengths = ca.SX.sym("L", 2)
    fn = ca.Function("design_p", [p, lengths], [design_parameters(p, lengths)])
    expected = np.array(fn(platform.vector(), [0.07, 0.12])).ravel()
    np.testing.assert_allclose(with_link_lengths(platform, 0.07, 0.12).vector(), expected, rtol=1e-14, atol=0)


def test_ipopt_keeps_the_joint_limits(platform, optima) -> None:
    """IPOPT may not relax its bounds: they are joint limits. From the maximum, which lies
    on a limit, its solution stays within them to rounding."""
    from admissible_energy.dynamics.symbolic_indicators import ACTIVE_SETS
    from admissible_energy.optim.solve import build_nlp, nlp_parameters

    best = optima["max"]
    lower = np.array([platform.joint_limits_rad[j][0] for j in JOINTS])
    upper = np.array([platform.joint_limits_rad[j][1] for j in JOINTS])
    assert np.min(np.minimum(best.q_rad - lower, upper - best.q_rad)) < 1e-6, "the maximum should touch a limit"
    P = nlp_parameters(platform, THETA, platform.speed_m_s, 1.0)
    for active in ACTIVE_SETS:
        nlp = build_nlp("Ta", active, len(platform.outline_m))
        n_g = len(nlp.constraint_names)
        out = nlp.solver("ipopt")(x0=best.q_rad, p=P, lbx=lower, ubx=upper, lbg=np.zeros(n_g), ubg=np.full(n_g, np.inf))
        x = np.asarray(out["x"]).ravel()
        assert np.all(x >= lower - 1e-12) and np.all(x <= upper + 1e-12), (active, np.degrees(x - np.clip(x, lower, upper)))


def test_a_start_in_no_active_sets_region_is_solved_in_every_set() -> None:
    """Where no set's LCP sign conditions hold at the start (a degenerate point), every set
    is tried rather than none."""
    from admissible_energy.dynamics.symbolic_indicators import ACTIVE_SETS
    from admissible_energy.optim import solve

    nlps = {a: None for a in ACTIVE_SETS}
    nowhere = lambda x, P: [np.full(len(ACTIVE_SETS), -1.0)]
    assert solve._consistent_sets(nlps, np.zeros(4), np.zeros(1), nowhere) == list(ACTIVE_SETS)
    second = lambda x, P: [np.array([-1.0, 0.5, 0.2, -1.0])[: len(ACTIVE_SETS)]]
    assert solve._consistent_sets(nlps, np.zeros(4), np.zeros(1), second) == [ACTIVE_SETS[1]]


def test_halton_points_are_the_radical_inverses_in_prime_bases() -> None:
    from admissible_energy.optim.starts import halton

    points = halton(4, 20)
    np.testing.assert_allclose(points[:, 0], [1 / 2, 1 / 4, 3 / 4, 1 / 8], rtol=0, atol=1e-15)
    np.testing.assert_allclose(points[:, 1], [1 / 3, 2 / 3, 1 / 9, 4 / 9], rtol=0, atol=1e-15)
    # Beyond the sixteenth dimension (robots with many joints) the bases stay primes: 59, 61, 67, 71.
    np.testing.assert_allclose(points[0, 16:], [1 / 59, 1 / 61, 1 / 67, 1 / 71], rtol=0, atol=1e-15)


class _StubNLP:
    """An NLP whose solve succeeds (at ``x0 + shift``) or fails as told, with the LCP sign
    conditions of the contacts in ``binding`` at zero slack (so the solution sits on the
    boundary to the sets with those contacts flipped)."""

    NAMES = ("stability", "lcp_impulse_front_ground", "lcp_impulse_rear_ground")

    def __init__(self, log: list, active, ok: bool = True, binding: tuple[str, ...] = ()) -> None:
        self.log, self.active, self.ok = log, active, ok
        self.constraint_names = self.NAMES
        self.g = np.array([1.0] + [0.0 if c in binding else 1.0 for c in ("front_ground", "rear_ground")])

    def solve(self, x, P, lbx, ubx, solvers=None):
        from admissible_energy.optim.nlp import NLPSolve

        self.log.append(self.active)
        if not self.ok:
            return NLPSolve(x, False, "sqpmethod", "Maximum_Iterations_Exceeded", (), 50, 0.0)
        return NLPSolve(x + 0.01, True, "sqpmethod", "Solve_Succeeded", (), 5, 0.0, -1.0, self.g)


def test_continuations_go_on_past_tried_sets_and_failed_solves() -> None:
    """From the one consistent set (both contacts on), both boundaries bind: each flipped
    set is solved; one of them fails, the other binds back to the start's set (already
    tried) and on to the set with both contacts off, which is solved too."""
    from admissible_energy.optim.solve import _solve_from

    log: list = []
    both, front, rear, none = (True, True), (True, False), (False, True), (False, False)
    nlps = {both: _StubNLP(log, both, binding=("front_ground", "rear_ground")),
            front: _StubNLP(log, front, ok=False),
            rear: _StubNLP(log, rear, binding=("rear_ground", "front_ground")),
            none: _StubNLP(log, none)}
    signs = lambda x, P: [np.array([-1.0, -1.0, -1.0, 1.0])]  # noqa: E731 - only (True, True) consistent
    reasons: list[str] = []
    bounds = (np.full(4, -3.0), np.full(4, 3.0))
    P = np.array([0.0, 0.0, 1.0])  # slope angle, speed, sense (maximise)
    out = _solve_from(nlps, np.zeros(4), P, bounds, 0, reasons, ("sqpmethod",), signs, set())
    assert log == [both, rear, front, none]
    assert {s.active for s in out} == {both, rear, none}
    assert len(reasons) == 1 and "Maximum_Iterations_Exceeded" in reasons[0]
