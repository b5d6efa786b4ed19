"""Edge cases of the impact problem, solved in closed form: nothing approached, an existing
contact driven into its surface, the QP's own duals as the impulses (before any polishing),
and impossible impacts that say why."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from admissible_energy.dynamics import impact
from admissible_energy.dynamics.errors import ImpactError
from admissible_energy.dynamics.impact import ImpactProblem, solve_cvxpy, solve_enumeration, solve_qp

SOLVERS = {"qp": solve_qp, "cvxpy": solve_cvxpy, "enumeration": solve_enumeration}
#: Masses of the three decoupled coordinates (slope normal, ground normal, locked joint), kg.
MASSES = np.array([2.0, 1.0, 3.0])


def _decoupled(v1: list[float], lock: bool = True) -> ImpactProblem:
    """Slope, ground and lock each act on their own coordinate: impulses are mass x speed."""
    return ImpactProblem(M=np.diag(MASSES), A_eq=np.array([[1.0, 0.0, 0.0]]), A_ineq=np.array([[0.0, 1.0, 0.0]]),
                         A_lock=np.array([[0.0, 0.0, 1.0]]) if lock else np.zeros((0, 3)),
                         v1=np.array(v1, dtype=float))


@pytest.mark.parametrize("lock", [True, False])
@pytest.mark.parametrize("method", SOLVERS)
def test_nothing_approached_nothing_changes(method: str, lock: bool) -> None:
    """Sliding along the slope and lifting off the ground: v2 = v1, no impulse anywhere."""
    problem = _decoupled([0.0, 0.5, 0.2], lock)
    result = SOLVERS[method](problem)
    assert np.array_equal(result.v2, problem.v1) and result.v2 is not problem.v1
    for impulses, rows in ((result.impulse_eq, problem.A_eq), (result.impulse_ineq, problem.A_ineq),
                           (result.impulse_lock, problem.A_lock)):
        assert isinstance(impulses, np.ndarray) and impulses.shape == (len(rows),) and not impulses.any()
    assert result.active_ineq.dtype == bool and result.active_ineq.shape == (1,) and not result.active_ineq.any()
    assert result.method == method


@pytest.mark.parametrize("method", SOLVERS)
def test_an_existing_contact_driven_into_its_surface_is_stopped(method: str) -> None:
    """No approach to the slope but 0.5 m/s into the ground: the ground stops it with the
    impulse m v = 0.5 N s, the rest keeps its velocity (no 'nothing happens')."""
    result = SOLVERS[method](_decoupled([0.0, -0.5, 0.2]))
    assert result.v2 == pytest.approx([0.0, 0.0, 0.2], abs=1e-9)
    assert result.impulse_ineq == pytest.approx([0.5], rel=1e-7) and result.active_ineq.tolist() == [True]
    assert result.impulse_eq == pytest.approx([0.0], abs=1e-9)


@pytest.mark.parametrize("method", SOLVERS)
def test_decoupled_impact_in_closed_form(method: str) -> None:
    """Slope approached at 1 m/s, ground at 0.5 m/s, joint at 0.2 rad/s: impulses 2, 0.5, 0."""
    result = SOLVERS[method](_decoupled([-1.0, -0.5, 0.2]))
    assert result.v2 == pytest.approx([0.0, 0.0, 0.2], abs=1e-9)
    assert np.concatenate([result.impulse_eq, result.impulse_ineq, result.impulse_lock]) == pytest.approx(
        [2.0, 0.5, 0.0], abs=1e-8)


def _independent_problem(rng: np.random.Generator) -> ImpactProblem:
    """A coupled problem with independent rows; ground contacts touching, one separating."""
    n = 6
    root = rng.normal(size=(n, n))
    M = root @ root.T + n * np.eye(n)
    A_eq, A_ineq, A_lock = rng.normal(size=(1, n)), rng.normal(size=(3, n)), rng.normal(size=(1, n))
    v1 = rng.normal(size=n)
    # Ground contacts touching, the first one separating at 0.3 m/s.
    v1 += np.linalg.pinv(A_ineq) @ (np.array([0.3, 0.0, 0.0]) - A_ineq @ v1)
    if float((A_eq @ v1)[0]) > 0:
        A_eq = -A_eq
    return ImpactProblem(M=M, A_eq=A_eq, A_ineq=A_ineq, A_lock=A_lock, v1=v1)


@pytest.mark.parametrize("duals", [impact._clarabel_duals, impact._cvxpy_duals], ids=["clarabel", "cvxpy"])
def test_the_qp_alone_solves_the_impact(duals) -> None:
    """The QP is the impact problem, not just a guess that polishing repairs: its ground
    duals are the LCP's impulses and its M dv the LCP's momentum change."""
    rng = np.random.default_rng(7)
    actives = set()
    for _ in range(12):
        problem = _independent_problem(rng)
        unit = dataclasses.replace(problem, v1=problem.v1 / impact._approach_speed(problem))
        exact = solve_enumeration(unit)
        dual_ineq, momentum = duals(unit)
        # Interior-point accuracy: within 1e-4 of the exact values (polishing makes them exact).
        assert dual_ineq == pytest.approx(exact.impulse_ineq, abs=1e-4)
        assert momentum == pytest.approx(unit.M @ (exact.v2 - unit.v1), abs=1e-4)
        actives.add(tuple(exact.active_ineq))
    assert len(actives) > 2, "the draws should exercise several active sets"


IMPOSSIBLE = ImpactProblem(M=np.eye(3), A_eq=np.array([[1.0, 0.0, 0.0], [2.0, 0.0, 0.0]]),
                           A_ineq=np.zeros((0, 3)), A_lock=np.array([[1.0, 0.0, 0.0]]), v1=np.array([-1.0, 0.5, 0.0]))


@pytest.mark.parametrize(("method", "reason"), [
    ("qp", "impact QP ended with status PrimalInfeasible; no consistent post-impact velocity"),
    ("cvxpy", "impact QP ended with status 'infeasible'; no consistent post-impact velocity"),
    ("enumeration", "no active contact set is consistent with the impact complementarity conditions")])
def test_an_impossible_impact_says_why(method: str, reason: str) -> None:
    with pytest.raises(ImpactError) as info:
        SOLVERS[method](IMPOSSIBLE)
    assert str(info.value) == reason


@pytest.mark.parametrize("method", SOLVERS)
def test_solving_an_impact_prints_nothing(method: str, capfd) -> None:
    """Solver chatter never reaches the terminal (it would break a table or JSON on stdout)."""
    SOLVERS[method](_decoupled([-1.0, -0.5, 0.2]))
    out, err = capfd.readouterr()
    assert out == "" and err == ""


@pytest.mark.parametrize("method", SOLVERS)
def test_a_separating_contact_in_the_span_of_the_active_rows_takes_no_impulse(method: str) -> None:
    """The ground row e1 + e3 lies in the span of the slope row e1 and the lock row e3, but
    the lock keeps 0.2 rad/s, so the contact separates: it must not share the slope's impulse."""
    problem = dataclasses.replace(_decoupled([-1.0, 0.0, 0.2]), A_ineq=np.array([[1.0, 0.0, 1.0]]))
    result = SOLVERS[method](problem)
    assert result.v2 == pytest.approx([0.0, 0.0, 0.2], abs=1e-9)
    assert result.active_ineq.tolist() == [False]
    assert result.impulse_ineq == pytest.approx([0.0], abs=1e-9)
    assert result.impulse_eq == pytest.approx([2.0], rel=1e-7)


@pytest.mark.parametrize("method", SOLVERS)
def test_a_touching_contact_facing_the_slope_takes_no_impulse(method: str) -> None:
    """A ground row opposite to the slope's (a wheel between two faces) is dependent and
    touching; the minimum-norm split would give it a negative impulse: it stays inactive."""
    result = SOLVERS[method](dataclasses.replace(_decoupled([-1.0, 0.0, 0.2]), A_ineq=np.array([[-1.0, 0.0, 0.0]])))
    assert result.v2 == pytest.approx([0.0, 0.0, 0.2], abs=1e-9)
    assert result.active_ineq.tolist() == [False] and result.impulse_ineq == pytest.approx([0.0], abs=1e-9)
    assert result.impulse_eq == pytest.approx([2.0], rel=1e-7) and result.impulse_lock == pytest.approx([0.0], abs=1e-9)
    assert result.method == method


def test_a_crashing_qp_solver_is_an_impact_error_naming_it(monkeypatch) -> None:
    import cvxpy as cp

    def crash(*args, **kwargs):
        raise cp.error.SolverError("Solver 'CLARABEL' failed. Try another solver")

    monkeypatch.setattr(cp.Problem, "solve", crash)
    impact._qp_template.cache_clear()
    with pytest.raises(ImpactError, match=r"^impact QP solver failed: Solver 'CLARABEL' failed"):
        solve_cvxpy(_decoupled([-1.0, -0.5, 0.2]))


def test_polishing_reaches_the_lcp_solution_from_any_initial_set() -> None:
    """Whatever active set the QP's duals suggest, polishing ends at the LCP's solution
    (releasing contacts that pull, engaging contacts that penetrate)."""
    import itertools

    rng = np.random.default_rng(11)
    for _ in range(8):
        problem = _independent_problem(rng)
        unit = dataclasses.replace(problem, v1=problem.v1 / impact._approach_speed(problem))
        exact = solve_enumeration(unit)
        for mask in itertools.product([False, True], repeat=len(unit.A_ineq)):
            active, v2, _ = impact._polish(unit, np.array(mask))
            assert active.tolist() == exact.active_ineq.tolist(), mask
            assert v2 == pytest.approx(exact.v2, abs=1e-9)


def test_each_thread_has_its_own_sparse_templates() -> None:
    """The QP's sparse matrices are overwritten on every solve: threads must not share them."""
    import concurrent.futures

    mine = impact._csc_template(3, 4, False)
    assert impact._csc_template(3, 4, False) is mine
    with concurrent.futures.ThreadPoolExecutor(1) as pool:
        theirs = pool.submit(impact._csc_template, 3, 4, False).result()
    assert theirs is not mine and theirs.shape == mine.shape == (3, 4)


@pytest.mark.parametrize("method", ["qp", "cvxpy"])
def test_an_active_set_polishing_cannot_settle_is_an_error_that_says_so(method: str, monkeypatch) -> None:
    """If no round of polishing satisfies complementarity (an ill-conditioned problem), the
    QP route raises, naming the last set tried, rather than returning an unverified answer
    (where the set is not found directly, which this problem's would be)."""
    from admissible_energy.dynamics import impact_active

    monkeypatch.setattr(impact_active, "strict_active_set", lambda problem: None)
    monkeypatch.setattr(impact, "_consistent", lambda problem, active, tol: (False, problem.v1, np.zeros(3)))
    with pytest.raises(ImpactError) as info:
        SOLVERS[method](_decoupled([-1.0, -0.5, 0.2]))
    # The ground contact, approached at 0.5 m/s, is engaged and stays so: the set [1].
    assert str(info.value) == ("impact QP and complementarity disagree on the active contacts ([1]); "
                               "the impact problem is too ill-conditioned to decide")


@pytest.mark.parametrize("method", SOLVERS)
def test_a_touching_contact_that_needs_no_impulse_is_solved(method: str) -> None:
    """Ground contact touching (zero normal speed) while the slope stops the body: the
    contact needs no impulse. Degenerate for complementarity (both its speed and impulse
    are zero), so either flag is right; the velocities and impulses are not in doubt."""
    result = SOLVERS[method](_decoupled([-1.0, 0.0, 0.2]))
    assert result.v2 == pytest.approx([0.0, 0.0, 0.2], abs=1e-9)
    assert result.impulse_ineq == pytest.approx([0.0], abs=1e-8)
    assert result.impulse_eq == pytest.approx([2.0], rel=1e-7)


@pytest.mark.parametrize("upper", [False, True])
def test_the_csc_matrices_handed_to_clarabel_are_scipys(upper: bool) -> None:
    """The CSC form given to Clarabel without scipy.sparse is scipy's matrix: the same
    arrays, read by scipy, give back the dense matrix (its upper triangle for ``P``)."""
    from scipy import sparse

    rng = np.random.default_rng(3)
    A = rng.normal(size=(4, 4) if upper else (3, 5))
    mine = impact._upper_csc(A) if upper else impact._dense_csc(A)
    theirs = sparse.csc_matrix((mine.data, mine.indices, mine.indptr), shape=mine.shape)
    assert theirs.has_canonical_format and mine.nnz == theirs.nnz
    assert np.array_equal(theirs.toarray(), np.triu(A) if upper else A)
