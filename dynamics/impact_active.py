"""The impact's active contacts found directly, where they are unambiguous.

:func:`dynamics.impact.solve_qp` hands the impact QP to Clarabel for its ground duals,
thresholds them into an active set and polishes that set on the complementarity
conditions (an equality solve per round). For the few contacts of a robot the interior
point costs several times the polish. :func:`strict_active_set` runs the polish's rounds
alone, from no ground contact active: each releases the active contacts with a negative
impulse and engages the inactive ones that penetrate, until a set satisfies the
conditions. Such a set is taken only where it is the one Clarabel's duals would give:

- its rows (the new contacts', the active ground ones', the locks') are independent,
  so the impulses are unique (dependent rows carry a family of impulses, and the
  interior point spreads the impulse over all of them: the QP then decides);
- every active ground impulse exceeds :data:`IMPULSE_MARGIN` of the largest momentum
  change and every inactive contact separates faster than :data:`SEPARATION_MARGIN`
  (strict complementarity, a thousand times the QP's own threshold): no dual sits near
  the threshold on either side.

The unique solution's set is then the QP's, and the polish that follows the QP returns
this set's velocity and impulses: the same numbers to rounding (each round here solves the
block of its rows in the Delassus matrix of every row, formed once).
Anywhere else (no consistent set within the rounds, dependent rows, a contact near the
threshold) the QP runs as before.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .impact import ImpactProblem

#: An active ground impulse must exceed this fraction of the largest momentum change (the
#: QP's threshold, :data:`dynamics.impact.ACTIVE_TOLERANCE`, times a thousand).
IMPULSE_MARGIN = 1e-3
#: An inactive ground contact must separate faster than this at a unit approach speed, m/s.
SEPARATION_MARGIN = 1e-3
#: Eigenvalues of the active rows' Delassus matrix below this fraction of the largest: dependent rows.
INDEPENDENT_TOLERANCE = 1e-9


def strict_active_set(problem: ImpactProblem, tol: float = 1e-9
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """The active ground contacts of a unit-speed impact ``problem`` with the post-impact
    velocity (n,) and impulses on ``[A_eq; A_ineq[active]; A_lock]``, as
    :func:`dynamics.impact._polish` gives them from that set (to rounding); ``None`` where the set is not
    unambiguous (see the module docstring) or the rounds find none."""
    k_eq, k_in, k_lock = len(problem.A_eq), len(problem.A_ineq), len(problem.A_lock)
    # The Delassus matrix of every row, formed once; each round solves its rows' block.
    rows = np.vstack([problem.A_eq, problem.A_ineq, problem.A_lock])
    Minv_AT = np.linalg.solve(problem.M, rows.T)
    delassus = rows @ Minv_AT
    rhs = np.concatenate([np.zeros(k_eq + k_in), problem.A_lock @ problem.v1]) - rows @ problem.v1
    fixed_eq, fixed_lock = np.arange(k_eq), np.arange(k_eq + k_in, k_eq + k_in + k_lock)
    active = np.zeros(k_in, dtype=bool)
    for _ in range(k_in + 1):
        held = np.concatenate([fixed_eq, k_eq + np.flatnonzero(active), fixed_lock])
        block = delassus[np.ix_(held, held)]
        try:
            lam = np.linalg.solve(block, rhs[held])
        except np.linalg.LinAlgError:
            return None  # dependent rows: the QP decides
        v2 = problem.v1 + Minv_AT[:, held] @ lam
        impulses = lam[k_eq : k_eq + int(active.sum())]
        full = np.zeros(k_in)
        full[active] = impulses
        release = active & (full < -tol)
        engage = ~active & (problem.A_ineq @ v2 < -tol)
        if not (release.any() or engage.any()):
            stopped = float(np.max(np.abs(problem.A_eq @ v2), initial=0.0)) <= 1e-8
            velocities = problem.A_ineq[~active] @ v2
            strict = stopped and _strict(problem, v2, impulses, velocities, np.linalg.eigvalsh(block))
            return (active, v2, lam) if strict else None
        active = (active & ~release) | engage
    return None


def _strict(problem: ImpactProblem, v2: np.ndarray, impulses: np.ndarray, velocities: np.ndarray,
            eigenvalues: np.ndarray) -> bool:
    """Unique impulses, strictly complementary with margins (the module docstring)."""
    if len(eigenvalues) and not eigenvalues[0] > INDEPENDENT_TOLERANCE * max(float(eigenvalues[-1]), 0.0):
        return False
    scale = max(1e-12, float(np.max(np.abs(problem.M @ (v2 - problem.v1)), initial=0.0)))
    return bool(np.all(impulses > IMPULSE_MARGIN * scale) and np.all(velocities > SEPARATION_MARGIN))
