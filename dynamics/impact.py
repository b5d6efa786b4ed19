"""The impact problem at the onset of contact: which contacts carry an impulse.

Over the impact the configuration is frozen and only contact impulses act, so
``M (v2 - v1) = A^T lambda`` (thesis eq. 4.5). The post-impact velocity ``v2`` is the
solution of the convex QP::

    minimise    1/2 (v2 - v1)^T M (v2 - v1)
    subject to  A_eq v2 = 0          (new contacts: the wheels stay on the slope)
                A_ineq v2 >= 0       (ground contacts: no penetration)
                A_lock v2 = A_lock v1 (locked joints keep their rates)

whose KKT conditions are exactly the impulse-momentum LCP (4.7)-(4.8): the multipliers
are the impulses, non-negative on the ground contacts and complementary to the normal
velocities. :func:`solve_qp` hands it to the interior-point solver Clarabel directly;
:func:`solve_cvxpy` states the same QP in cvxpy (readable, and a check of the direct
formulation; cvxpy's canonicalisation costs about 2 ms a solve, several times
Clarabel's own time for nine variables); :func:`solve_enumeration` enumerates the active
sets of the LCP, as an independent check.

When the rows of the active contacts are dependent (left and right wheels of a
symmetric vehicle, the thesis's six-contact case), the impulses are not unique; both
solvers report the minimum-norm impulses, which is what equal contact stiffness gives.
"""

from __future__ import annotations

import dataclasses
import functools
import itertools
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from .csc import csc_template as _csc_template
from .csc import dense_csc as _dense_csc
from .csc import upper_csc as _upper_csc
from .errors import ImpactError

if TYPE_CHECKING:
    import cvxpy as cp

#: Impulses below this fraction of the largest momentum change count as zero (Clarabel duals are accurate to about 1e-8).
ACTIVE_TOLERANCE = 1e-6


@dataclasses.dataclass(frozen=True)
class ImpactProblem:
    """Data of one impact problem.

    Attributes
    ----------
    M
        Generalized mass matrix, shape (n, n), symmetric positive definite.
    A_eq
        Rows of the contacts made at impact, shape (k_eq, n); post-impact normal velocity zero.
    A_ineq
        Rows of the existing unilateral contacts, shape (k_in, n); normal velocity kept >= 0.
    A_lock
        Rows of bilateral joint locks, shape (k_lock, n); rates kept as before impact.
    v1
        Pre-impact generalized velocity, shape (n,).
    """

    M: np.ndarray
    A_eq: np.ndarray
    A_ineq: np.ndarray
    A_lock: np.ndarray
    v1: np.ndarray


@dataclasses.dataclass(frozen=True)
class ImpactResult:
    """Solution of an impact problem.

    Attributes
    ----------
    v2
        Post-impact generalized velocity, shape (n,).
    impulse_eq, impulse_ineq, impulse_lock
        Impulses (N s, or N m s for locks) on each row of A_eq, A_ineq, A_lock.
    active_ineq
        Boolean mask over A_ineq: the unilateral contacts that carry an impulse.
    method
        ``"qp"``, ``"cvxpy"``, ``"enumeration"`` or ``"compiled"`` (every set at once,
        :mod:`dynamics.impact_sets`).
    """

    v2: np.ndarray
    impulse_eq: np.ndarray
    impulse_ineq: np.ndarray
    impulse_lock: np.ndarray
    active_ineq: np.ndarray
    method: str


@functools.lru_cache(maxsize=16)
def _qp_template(n: int, k_eq: int, k_in: int, k_lock: int) -> tuple[cp.Problem, dict, cp.Variable, list]:
    """A parametrised impact QP of the given size, built once and re-solved.

    The QP is written in the velocity change ``dv`` with right-hand sides as separate
    parameters, so that it is DPP and cvxpy reuses its canonicalisation.
    """
    import cvxpy as cp  # imported on first use: it costs a second at start-up
    par = {
        "LT": cp.Parameter((n, n)),
        "A_eq": cp.Parameter((k_eq, n)),
        "b_eq": cp.Parameter(k_eq),
        "A_ineq": cp.Parameter((k_in, n)),
        "b_ineq": cp.Parameter(k_in),
        "A_lock": cp.Parameter((k_lock, n)),
    }
    dv = cp.Variable(n)
    cons = [par["A_eq"] @ dv == par["b_eq"]]
    if k_in:
        cons.append(par["A_ineq"] @ dv >= par["b_ineq"])
    if k_lock:
        cons.append(par["A_lock"] @ dv == 0)
    problem = cp.Problem(cp.Minimize(0.5 * cp.sum_squares(par["LT"] @ dv)), cons)
    return problem, par, dv, cons


def solve_qp(problem: ImpactProblem) -> ImpactResult:
    """Solve the impact problem as a convex QP with Clarabel (its active set found
    directly where it is unambiguous: :mod:`dynamics.impact_active`).

    The problem is homogeneous in ``v1``, so it is solved for ``v1`` scaled to a unit
    normal approach speed and scaled back: the active set does not depend on the speed.
    The QP's ground duals pick the active set; an equality solve on that set then gives
    ``v2`` and the impulses exactly (polishing), after a check that the set satisfies
    the complementarity conditions.

    Raises
    ------
    ImpactError
        If the QP is infeasible (the new contacts cannot all be stopped), the solver fails,
        or the polished active set is inconsistent.
    """
    from .impact_active import strict_active_set

    return _solve_convex(problem, _clarabel_duals, "qp", strict_active_set)


def solve_clarabel(problem: ImpactProblem) -> ImpactResult:
    """:func:`solve_qp` with every active set from Clarabel's duals (none found directly by
    :func:`dynamics.impact_active.strict_active_set`): the check of that shortcut."""
    return _solve_convex(problem, _clarabel_duals, "qp")


def solve_cvxpy(problem: ImpactProblem) -> ImpactResult:
    """:func:`solve_qp` with the QP stated in cvxpy (solved by Clarabel through cvxpy)."""
    return _solve_convex(problem, _cvxpy_duals, "cvxpy")


def _solve_convex(problem: ImpactProblem, duals: Callable, method: str,
                  direct: Callable | None = None) -> ImpactResult:
    """The QP route shared by :func:`solve_qp` and :func:`solve_cvxpy`: the set ``direct``
    finds where it finds one (the QP's own, polished), else the QP's polished."""
    _check_mass_matrix(problem.M)
    scale = _approach_speed(problem)
    if scale == 0.0:
        return _at_rest(problem, method)
    unit = dataclasses.replace(problem, v1=problem.v1 / scale)
    found = direct(unit) if direct is not None else None
    if found is None:
        dual_ineq, momentum = duals(unit)
        found = _polish(unit, _active_mask(dual_ineq, momentum))
    active, v2, lam = found
    return _scaled(_split_result(unit, v2, lam, active, method), scale)


def _polish(problem: ImpactProblem, active: np.ndarray,
            tol: float = 1e-9) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Refine the QP's active set until it satisfies complementarity exactly.

    Near a change of active set a dual can sit within the QP's tolerance of zero on the
    wrong side; each round releases active contacts with a negative impulse and engages
    inactive ones that penetrate, as an active-set method would. Returns the set, its
    post-impact velocity and its minimum-norm impulses (as :func:`equality_solution`).
    """
    k_eq = len(problem.A_eq)
    for _ in range(len(active) + 1):
        consistent, v2, lam = _consistent(problem, active, tol)
        if consistent:
            return active, v2, lam
        impulses = np.zeros(len(active))
        impulses[active] = lam[k_eq : k_eq + int(active.sum())]
        release = active & (impulses < -tol)
        engage = ~active & (problem.A_ineq @ v2 < -tol)
        active = (active & ~release) | engage
    raise ImpactError(
        "impact QP and complementarity disagree on the active contacts "
        f"({active.astype(int).tolist()}); the impact problem is too ill-conditioned to decide"
    )


def _check_mass_matrix(M: np.ndarray) -> None:
    try:
        np.linalg.cholesky(M)
    except np.linalg.LinAlgError:
        raise ImpactError("mass matrix is not positive definite; the impact problem is undefined") from None


def _approach_speed(problem: ImpactProblem) -> float:
    """Largest normal approach speed, m/s (the problem's scale): of the new contacts, and of
    existing contacts that ``v1`` would drive into their surface (which must be stopped too)."""
    new = np.max(np.abs(problem.A_eq @ problem.v1), initial=0.0)
    existing = np.max(-(problem.A_ineq @ problem.v1), initial=0.0)
    return float(max(new, existing))


def _at_rest(problem: ImpactProblem, method: str) -> ImpactResult:
    """No contact is approached: nothing changes (no impulse, every contact inactive)."""
    return ImpactResult(problem.v1.copy(), np.zeros(len(problem.A_eq)), np.zeros(len(problem.A_ineq)),
                        np.zeros(len(problem.A_lock)), np.zeros(len(problem.A_ineq), dtype=bool), method)


def _scaled(result: ImpactResult, scale: float) -> ImpactResult:
    """A result of the unit-speed problem, scaled back by the approach speed ``scale``."""
    return dataclasses.replace(
        result,
        v2=result.v2 * scale,
        impulse_eq=result.impulse_eq * scale,
        impulse_ineq=result.impulse_ineq * scale,
        impulse_lock=result.impulse_lock * scale,
    )


def _clarabel_duals(problem: ImpactProblem) -> tuple[np.ndarray, np.ndarray]:
    """Ground-contact duals and momentum change ``M dv`` of the impact QP, by Clarabel.

    Clarabel's form is ``min 1/2 x^T P x + q^T x`` with ``A x + s = b``, ``s`` in a cone:
    the slope and lock rows go to the zero cone, the ground rows (negated, for ``>=``)
    to the non-negative cone, whose duals are then the ground impulses.
    """
    import clarabel

    M, v1 = problem.M, problem.v1
    k_fixed, k_in = len(problem.A_eq) + len(problem.A_lock), len(problem.A_ineq)
    rows = np.vstack([problem.A_eq, problem.A_lock, -problem.A_ineq])
    b = np.concatenate([-problem.A_eq @ v1, np.zeros(len(problem.A_lock)), problem.A_ineq @ v1])
    cones = [clarabel.ZeroConeT(k_fixed)] + ([clarabel.NonnegativeConeT(k_in)] if k_in else [])
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    solver = clarabel.DefaultSolver(_upper_csc(M), np.zeros(M.shape[0]), _dense_csc(rows), b, cones, settings)
    solution = solver.solve()
    if solution.status != clarabel.SolverStatus.Solved:
        raise ImpactError(f"impact QP ended with status {solution.status}; no consistent post-impact velocity")
    return np.asarray(solution.z)[k_fixed:], M @ np.asarray(solution.x)


def _cvxpy_duals(problem: ImpactProblem) -> tuple[np.ndarray, np.ndarray]:
    """Ground-contact duals and momentum change ``M dv`` of the impact QP, through cvxpy."""
    import cvxpy as cp

    M, v1 = problem.M, problem.v1
    n, k_eq, k_in, k_lock = M.shape[0], len(problem.A_eq), len(problem.A_ineq), len(problem.A_lock)
    qp, par, dv, cons = _qp_template(n, k_eq, k_in, k_lock)
    par["LT"].value = np.linalg.cholesky(M).T
    par["A_eq"].value = problem.A_eq
    par["b_eq"].value = -problem.A_eq @ v1
    par["A_ineq"].value = problem.A_ineq if k_in else np.zeros((0, n))
    par["b_ineq"].value = -problem.A_ineq @ v1 if k_in else np.zeros(0)
    par["A_lock"].value = problem.A_lock if k_lock else np.zeros((0, n))
    try:
        qp.solve(solver=cp.CLARABEL)
    except cp.error.SolverError as exc:
        raise ImpactError(f"impact QP solver failed: {exc}") from None
    if qp.status != cp.OPTIMAL:
        raise ImpactError(f"impact QP ended with status {qp.status!r}; no consistent post-impact velocity")
    dual_ineq = np.asarray(cons[1].dual_value).ravel() if k_in else np.zeros(0)
    return dual_ineq, M @ dv.value


def _active_mask(impulse_ineq: np.ndarray, momentum_change: np.ndarray) -> np.ndarray:
    """Contacts whose impulse is a non-negligible fraction of the momentum change."""
    scale = max(1e-12, float(np.max(np.abs(momentum_change), initial=0.0)))
    return impulse_ineq > ACTIVE_TOLERANCE * scale


def _split_result(problem: ImpactProblem, v2: np.ndarray, lam: np.ndarray, active: np.ndarray,
                  method: str) -> ImpactResult:
    """The result for impulses ``lam`` on ``[A_eq; A_ineq[active]; A_lock]``."""
    k_eq, k_act = len(problem.A_eq), int(active.sum())
    impulse_ineq = np.zeros(len(problem.A_ineq))
    impulse_ineq[active] = lam[k_eq : k_eq + k_act]
    return ImpactResult(v2=v2, impulse_eq=lam[:k_eq], impulse_ineq=impulse_ineq, impulse_lock=lam[k_eq + k_act :],
                        active_ineq=active.copy(), method=method)


def _min_norm_result(problem: ImpactProblem, v2: np.ndarray, active: np.ndarray, method: str) -> ImpactResult:
    """Minimum-norm impulses on the rows of the active set that produce ``M (v2 - v1)``."""
    A_S = np.vstack([problem.A_eq, problem.A_ineq[active], problem.A_lock])
    momentum = problem.M @ (v2 - problem.v1)
    lam, *_ = np.linalg.lstsq(A_S.T, momentum, rcond=None)
    return _split_result(problem, v2, lam, active, method)


def psd_pinv(G: np.ndarray, rcond: float = 1e-12) -> np.ndarray:
    """Pseudo-inverse of a symmetric positive semi-definite matrix (a Delassus matrix
    ``A M^-1 A^T``), eigenvalues below ``rcond`` times the largest dropped.

    Equal to ``np.linalg.pinv(G, rcond, hermitian=True)`` at a third of its cost for the
    small matrices here; dependent contact rows give zero eigenvalues, dropped.
    """
    w, V = np.linalg.eigh(G)
    keep = w > rcond * max(float(w[-1]), 0.0) if len(w) else w > 0
    return (V[:, keep] / w[keep]) @ V[:, keep].T


def equality_solution(problem: ImpactProblem, active: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Post-impact velocity and impulses with the given unilateral rows held as equalities.

    Returns
    -------
    v2
        Post-impact velocity, shape (n,).
    lam
        Minimum-norm impulses on ``[A_eq; A_ineq[active]; A_lock]``.
    """
    A_S = np.vstack([problem.A_eq, problem.A_ineq[active], problem.A_lock])
    target = np.concatenate([np.zeros(len(problem.A_eq) + int(active.sum())), problem.A_lock @ problem.v1])
    Minv_AT = np.linalg.solve(problem.M, A_S.T)
    lead = A_S @ Minv_AT
    lam = psd_pinv(lead) @ (target - A_S @ problem.v1)
    return problem.v1 + Minv_AT @ lam, lam


def _consistent(problem: ImpactProblem, active: np.ndarray, tol: float) -> tuple[bool, np.ndarray, np.ndarray]:
    """Whether ``active`` solves the LCP of a unit-speed problem; with ``v2`` and impulses.

    Consistent: impulses of the active ground contacts non-negative, the others not
    penetrating, the new contacts stopped.
    """
    v2, lam = equality_solution(problem, active)
    k_eq = len(problem.A_eq)
    impulses_ok = np.all(lam[k_eq : k_eq + int(active.sum())] >= -tol)
    velocities_ok = np.all(problem.A_ineq[~active] @ v2 >= -tol)
    stopped = float(np.max(np.abs(problem.A_eq @ v2))) <= 1e-8
    return bool(impulses_ok and velocities_ok and stopped), v2, lam


def _with_dependent_rows(problem: ImpactProblem, active: np.ndarray, v2: np.ndarray, tol: float) -> np.ndarray:
    """``active`` plus the inactive ground rows that touch (zero normal velocity) and lie in
    the span of the active rows: they share the impulse in the minimum-norm split."""
    out = active.copy()
    touching = [i for i in np.flatnonzero(~active) if abs(problem.A_ineq[i] @ v2) <= tol]
    if not touching:  # the usual case: no rank to compute
        return out
    base = np.vstack([problem.A_eq, problem.A_ineq[active], problem.A_lock])
    rank = np.linalg.matrix_rank(base)
    for i in touching:
        if np.linalg.matrix_rank(np.vstack([base, problem.A_ineq[i]])) == rank:
            out[i] = True
    return out


def solve_enumeration(problem: ImpactProblem, tol: float = 1e-9) -> ImpactResult:
    """Solve the LCP (4.7)-(4.8) by trying every active set of the unilateral contacts.

    A set is consistent when its impulses are non-negative and the contacts left out
    do not penetrate. Smaller sets are tried first; touching contacts whose rows depend
    on the active ones then join the set, so dependent contacts share the impulse
    (minimum norm). Solved at unit approach speed and scaled back, like :func:`solve_qp`.

    Raises
    ------
    ImpactError
        If no active set is consistent.
    """
    _check_mass_matrix(problem.M)
    scale = _approach_speed(problem)
    if scale == 0.0:
        return _at_rest(problem, "enumeration")
    unit = dataclasses.replace(problem, v1=problem.v1 / scale)
    k_in = len(problem.A_ineq)
    for size in range(k_in + 1):
        for subset in itertools.combinations(range(k_in), size):
            active = np.zeros(k_in, dtype=bool)
            active[list(subset)] = True
            consistent, v2, _ = _consistent(unit, active, tol)
            if consistent:
                shared = _with_dependent_rows(unit, active, v2, tol)
                result = _min_norm_result(unit, v2, shared, "enumeration")
                if np.all(result.impulse_ineq >= -tol):
                    return _scaled(result, scale)
                return _scaled(_min_norm_result(unit, v2, active, "enumeration"), scale)
    raise ImpactError("no active contact set is consistent with the impact complementarity conditions")
