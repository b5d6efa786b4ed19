"""The impact LCP and the admissible energy of every contact set, in one Function.

The verification of an optimum (:mod:`optim.verification`) re-solves the impact problem of
:mod:`dynamics.impact` by enumerating the active sets of its two ground contacts. In
numpy that costs an eigen-decomposition per set; :func:`build_function` computes every
set at once, from the method's formulas and nothing the NLP evaluates
(:mod:`dynamics.symbolic_indicators` reduces the locked coordinates and solves with LDL^T;
here nothing is reduced). The verification runs it embedded in the generated C of
:mod:`dynamics.reference_impact`, which computes its inputs from the Pinocchio pass:

* the rows of a set, ``a_j`` (the locks, the slope contact, the set's ground contacts),
  give the directions ``u_j = M^-1 a_j^T`` (a Cholesky factor of M, in the generated
  code); Gram-Schmidt in the mass inner product
  ``<x, y> = x^T M y`` (twice, for orthogonality to rounding) turns them into an
  M-orthonormal basis ``Q`` of the constrained subspace, a direction whose remainder is
  below :data:`DEPENDENT_RATIO` of its own M-norm dropped (a dependent row, the
  pseudo-inverse's zero eigenvalue). ``u_j = sum_i R_ij q_i``;
* the constrained projector (4.10) is ``P_c = Q Q^T M``, so ``v_a = v1 - Q Q^T M v1`` and
  ``T_a = 1/2 v_a^T M v_a``; ``T_a-ul`` the same with a basis of the contacts (and the
  spin locks, where the spins are locked) alone. The locks come first and the sets share
  their steps (the projector does not depend on the order);
* the impact (4.5)-(4.8) with the set's rows as equalities: ``v2 = v1 + Q c`` with
  ``R^T c = A_S v2_target - A_S v1`` (forward substitution over the kept rows), and the
  minimum-norm impulses ``lambda = R^T (R R^T + D)^-1 c`` (``D`` one on dropped rows),
  which satisfy ``A_S^T lambda = M (v2 - v1)``.

:func:`select_set` then picks the set consistent with the complementarity conditions as
:func:`dynamics.impact.solve_enumeration` does (smaller sets first, the same tolerances,
touching dependent contacts sharing the impulse).
"""

from __future__ import annotations

import dataclasses
import functools
import itertools

import casadi as ca
import numpy as np

from .buffered import BufferedFunction
from .errors import ImpactError
from .impact import ImpactResult
from .jit import register_cache

N_COORDS = 9
#: Suspension joint and wheel spin coordinates of the planar model (:mod:`dynamics.model`).
JOINT_COORDS = (3, 4, 5, 6)
SPIN_COORDS = (7, 8)
#: Ground contacts (rows 1 and 2 of A): every subset, smaller first (the enumeration's order).
GROUND_SETS: tuple[tuple[int, ...], ...] = tuple(
    s for size in range(3) for s in itertools.combinations(range(2), size))
_SET_INDEX = {ground: s for s, ground in enumerate(GROUND_SETS)}
#: A direction whose M-norm after Gram-Schmidt is below this fraction of its own is dependent.
DEPENDENT_RATIO = 1e-6
#: The enumeration's tolerance on impulses and normal velocities at unit approach speed.
TOLERANCE = 1e-9
#: The slope contact counts as stopped to this normal velocity at unit approach speed, m/s.
STOPPED = 1e-8


class Layout:
    """Rows of the output of :func:`build_function`, per column (contact set)."""

    V2 = slice(0, 9)
    VA = slice(9, 18)
    TA, TA_UL, RANK = 18, 19, 20
    #: Smallest impulse of the set's ground contacts, smallest normal velocity of the
    #: others (each 1e300 where there are none), speed of the slope contact.
    CHECKS = slice(21, 24)
    NORMAL = slice(24, 27)
    #: Impulses: slope, front ground, rear ground, then the locks.
    IMPULSES_START = 27
    #: From the end: the approach speed, the positive pivots of M.
    SCALE, POSITIVE = -2, -1


@dataclasses.dataclass(frozen=True)
class SetsResult:
    """The impact of the consistent contact set and its admissible energies.

    Attributes
    ----------
    impact
        The impact result (method ``"compiled"``), as :func:`dynamics.impact.solve_enumeration`.
    Ta, Ta_ul
        Admissible energy with the joints locked and with them free, J, of the set that
        carries the impulse.
    va
        Admissible velocity (joints locked), shape (9,).
    """

    impact: ImpactResult
    Ta: float
    Ta_ul: float
    va: np.ndarray


def _lock_coords(spins_locked: bool) -> tuple[int, ...]:
    """Coordinates locked at impact, in the order of :func:`dynamics.indicators.lock_rows`."""
    return JOINT_COORDS + (SPIN_COORDS if spins_locked else ())


def _cholesky_solve(M: ca.SX, B: ca.SX) -> tuple[ca.SX, ca.SX]:
    """``M^-1 B`` for symmetric positive definite ``M`` (n, n): ``M = L L^T``, then two
    triangular substitutions; with the number of positive pivots (``n`` where ``M`` is
    positive definite; a NaN pivot does not count)."""
    n = M.shape[0]
    L = [[ca.SX(0)] * n for _ in range(n)]
    positive = ca.SX(0)
    for j in range(n):
        pivot = M[j, j] - sum((L[j][k] ** 2 for k in range(j)), ca.SX(0))
        positive += ca.if_else(pivot > 0, 1.0, 0.0)
        L[j][j] = ca.sqrt(pivot)
        for i in range(j + 1, n):
            L[i][j] = (M[i, j] - sum((L[i][k] * L[j][k] for k in range(j)), ca.SX(0))) / L[j][j]
    columns = []
    for c in range(B.shape[1]):
        y: list[ca.SX] = []
        for i in range(n):
            y.append((B[i, c] - sum((L[i][k] * y[k] for k in range(i)), ca.SX(0))) / L[i][i])
        x: list[ca.SX] = [ca.SX(0)] * n
        for i in reversed(range(n)):
            x[i] = (y[i] - sum((L[k][i] * x[k] for k in range(i + 1, n)), ca.SX(0))) / L[i][i]
        columns.append(ca.vertcat(*x))
    return ca.horzcat(*columns), positive


@dataclasses.dataclass(frozen=True)
class _Basis:
    """An M-orthonormal basis built by Gram-Schmidt, direction by direction.

    ``q[j]`` (zero where direction j depends on those before it, ``kept[j]`` 0), ``mq[j] =
    M q[j]``, and the coefficients ``r[j]`` of direction j on ``q[0..j]``:
    ``u_j = sum_i r[j][i] q[i]``.
    """

    q: tuple[ca.SX, ...] = ()
    mq: tuple[ca.SX, ...] = ()
    r: tuple[tuple[ca.SX, ...], ...] = ()
    kept: tuple[ca.SX, ...] = ()

    def extended(self, u: ca.SX, Mu: ca.SX) -> _Basis:
        """The basis with direction ``u`` (given ``M u``, a row itself, so no product with
        M is formed) orthogonalised against it and appended."""
        w, Mw = u, Mu
        coefs = [ca.SX(0)] * len(self.q)
        for _ in range(2):  # classical Gram-Schmidt twice: orthogonal to rounding
            for i, (qi, mqi) in enumerate(zip(self.q, self.mq)):
                coef = ca.dot(qi, Mw)
                coefs[i] += coef
                w, Mw = w - coef * qi, Mw - coef * mqi
        norm2 = ca.dot(w, Mw)
        keep = norm2 > DEPENDENT_RATIO**2 * ca.dot(u, Mu)
        norm = ca.sqrt(ca.fmax(norm2, 1e-300))
        inverse = ca.if_else(keep, 1.0 / norm, 0.0)
        own = tuple(ca.if_else(kept > 0, c, 0.0) for c, kept in zip(coefs, self.kept)) + (ca.if_else(keep, norm, 0.0),)
        return _Basis(self.q + (w * inverse,), self.mq + (Mw * inverse,), self.r + (own,),
                      self.kept + (ca.if_else(keep, 1.0, 0.0),))

    def admissible(self, v1: ca.SX, Mv1: ca.SX) -> tuple[ca.SX, ca.SX]:
        """``v_a = v1 - Q Q^T M v1`` and its energy ``1/2 v_a^T M v_a``."""
        coefs = [ca.dot(q, Mv1) for q in self.q]
        va = v1 - sum((c * q for c, q in zip(coefs, self.q)), ca.SX.zeros(N_COORDS))
        Mva = Mv1 - sum((c * mq for c, mq in zip(coefs, self.mq)), ca.SX.zeros(N_COORDS))
        return va, 0.5 * ca.dot(va, Mva)

    def impact(self, v1: ca.SX, rhs: list[ca.SX]) -> tuple[ca.SX, ca.SX]:
        """Post-impact velocity and minimum-norm impulses with every row an equality,
        ``A_S dv = rhs`` (see the module docstring)."""
        k = len(self.q)
        R = ca.SX.zeros(k, k)
        for j, column in enumerate(self.r):
            for i, value in enumerate(column):
                R[i, j] = value
        c: list[ca.SX] = []
        for j in range(k):  # R^T c = rhs over the kept rows
            rest = rhs[j] - sum((R[i, j] * c[i] for i in range(j)), ca.SX(0))
            c.append(ca.if_else(self.kept[j] > 0, rest / ca.if_else(self.kept[j] > 0, R[j, j], 1.0), 0.0))
        v2 = v1 + sum((cj * q for cj, q in zip(c, self.q)), ca.SX.zeros(N_COORDS))
        lam = R.T @ _cholesky_solve(R @ R.T + ca.diag(1.0 - ca.vertcat(*self.kept)), ca.vertcat(*c))[0]
        return v2, lam


def build_function(spins_locked: bool, options: dict) -> ca.Function:
    """``impact_sets(M, A, v1) -> sets``: a column per set of :data:`GROUND_SETS`, rows as
    :class:`Layout` (``v2, va, T_a, T_a-ul, rank, checks, normal velocities, impulses``,
    then the approach speed and the count of positive pivots of M).

    Rows: the locks first (shared by every set), then the slope contact, then the set's
    ground contacts, so the sets share their Gram-Schmidt steps; the projector and the
    minimum-norm impulses do not depend on the order.
    """
    M = ca.SX.sym("M", N_COORDS, N_COORDS)
    A = ca.SX.sym("A", 3, N_COORDS)
    v1 = ca.SX.sym("v1", N_COORDS)
    locks = _lock_coords(spins_locked)
    eye = ca.SX.eye(N_COORDS)
    rows = [A[i, :].T for i in range(3)] + [eye[:, c] for c in locks]
    directions, positive = _cholesky_solve(M, ca.horzcat(*rows))
    Mv1 = M @ v1

    def basis(indices: list[int], start: _Basis = _Basis()) -> _Basis:
        for i in indices:
            start = start.extended(directions[:, i], rows[i])
        return start

    lock_basis = basis(list(range(3, 3 + len(locks))))
    with_slope = basis([0], lock_basis)
    by_set = {(): with_slope, (0,): basis([1], with_slope), (1,): basis([2], with_slope)}
    by_set[(0, 1)] = basis([2], by_set[(0,)])
    spin_basis = basis([3 + locks.index(c) for c in SPIN_COORDS] if spins_locked else [])
    columns: list[ca.SX] = []
    for ground in GROUND_SETS:
        b = by_set[ground]
        order = list(range(3, 3 + len(locks))) + [0] + [1 + i for i in ground]
        rhs = [(v1[locks[i - 3]] if i >= 3 else 0.0) - ca.dot(rows[i], v1) for i in order]
        v2, lam = b.impact(v1, rhs)
        va, Ta = b.admissible(v1, Mv1)
        _, Ta_ul = basis([0] + [1 + i for i in ground], spin_basis).admissible(v1, Mv1)
        impulses = ca.SX.zeros(3 + len(locks))
        for n, i in enumerate(order):  # [slope, front ground, rear ground, locks...]
            impulses[i] = lam[n]
        normal = A @ v2
        # The complementarity conditions: the set's ground impulses, the other ground
        # contacts' normal velocities (each >= 0), the slope contact's speed (zero).
        checks = ca.vertcat(_smallest([impulses[1 + i] for i in ground]),
                            _smallest([normal[1 + i] for i in range(2) if i not in ground]), ca.fabs(normal[0]))
        columns.append(ca.vertcat(v2, va, Ta, Ta_ul, sum(b.kept, ca.SX(0)), checks, normal, impulses))
    # The problem's scale: the largest normal approach speed, of the slope contact and of
    # ground contacts v1 drives into the ground (as dynamics.impact).
    approach = ca.fmax(ca.fmax(ca.fabs(A[0, :] @ v1), -(A[1, :] @ v1)), ca.fmax(-(A[2, :] @ v1), 0.0))
    # One output (one copy out of the buffers): a column per set, the problem's scale and
    # the mass matrix's positive pivots below each.
    out = ca.vertcat(ca.horzcat(*columns), ca.repmat(ca.vertcat(approach, positive), 1, len(GROUND_SETS)))
    return ca.Function("impact_sets", [M, A, v1], [out], ["M", "A", "v1"], ["sets"], {"cse": True, **options})


def _smallest(values: list[ca.SX]) -> ca.SX:
    """The smallest of ``values``; a huge number where there are none (a condition on no contact holds)."""
    out = ca.SX(1e300)
    for value in values:
        out = ca.fmin(out, value)
    return out


@functools.lru_cache(maxsize=2)
def _virtual_machine(spins_locked: bool) -> BufferedFunction:
    """:func:`build_function`'s Function on CasADi's virtual machine, once per convention."""
    return BufferedFunction(build_function(spins_locked, {}))


register_cache(_virtual_machine.cache_clear)


def solve_sets(M: np.ndarray, A: np.ndarray, v1: np.ndarray, spins_locked: bool,
               function: BufferedFunction | None = None) -> SetsResult:
    """Impact and admissible energies of the LCP-consistent contact set, from the mass
    matrix and contact rows themselves (the verification's are computed inside its own
    Function, :mod:`dynamics.reference_impact`).

    Parameters
    ----------
    M, A, v1
        Mass matrix (9, 9), contact rows (3, 9) in :data:`dynamics.model.CONTACTS` order
        (the slope row made at impact, the ground rows unilateral) and pre-impact
        velocity (9,).
    spins_locked
        Whether the wheel spins are locked at impact (as the joints always are).
    function
        The Function to evaluate (one :func:`build_function` made); default its own on
        CasADi's virtual machine.

    Raises
    ------
    ImpactError
        If the mass matrix is not positive definite or no contact set is consistent.
    """
    function = _virtual_machine(spins_locked) if function is None else function
    return select_set(function(M, A, v1)[0], v1)


def select_set(out: np.ndarray, v1: np.ndarray) -> SetsResult:
    """The LCP-consistent contact set among every set's impact ``out`` (rows as
    :class:`Layout`, a column per set of :data:`GROUND_SETS`) from velocity ``v1`` (9,).

    Raises
    ------
    ImpactError
        If the mass matrix is not positive definite or no contact set is consistent.
    """
    # A dozen numbers decide the set: Python floats are faster than numpy's small arrays.
    scale, positive = float(out[Layout.SCALE, 0]), float(out[Layout.POSITIVE, 0])
    if positive != N_COORDS:
        raise ImpactError("mass matrix is not positive definite; the impact problem is undefined")
    impulses = out[Layout.IMPULSES_START:Layout.SCALE]
    if scale == 0.0:
        return _result(0, v1.copy(), np.zeros(len(impulses)), out)
    # The problem is homogeneous in v1: the tolerances of the unit-speed problem, scaled.
    tol, stopped = TOLERANCE * scale, STOPPED * scale
    impulse_ok, velocity_ok, slope_speed = out[Layout.CHECKS].tolist()
    for s in range(len(GROUND_SETS)):  # smaller sets first
        if impulse_ok[s] >= -tol and velocity_ok[s] >= -tol and slope_speed[s] <= stopped:
            break
    else:
        raise ImpactError("no active contact set is consistent with the impact complementarity conditions")
    shared = _with_dependent_rows(s, out[Layout.NORMAL, s].tolist(), out[Layout.RANK].tolist(), tol)
    if shared != s and min(impulses[1:3, shared].tolist()) >= -tol:
        return _result(shared, out[Layout.V2, s], impulses[:, shared], out)
    return _result(s, out[Layout.V2, s], impulses[:, s], out)


def _with_dependent_rows(s: int, normal: list[float], rank: list[float], tol: float) -> int:
    """The set ``GROUND_SETS[s]`` plus its touching inactive contacts whose rows depend on
    its own (the rank does not grow), as an index into :data:`GROUND_SETS`."""
    ground = GROUND_SETS[s]
    joined = set(ground)
    for i in range(2):
        if i not in ground and abs(normal[1 + i]) <= tol and rank[_SET_INDEX[tuple(sorted({*ground, i}))]] == rank[s]:
            joined.add(i)
    return _SET_INDEX[tuple(sorted(joined))]


def _result(s: int, v2: np.ndarray, impulses: np.ndarray, out: np.ndarray) -> SetsResult:
    """The :class:`SetsResult` of set ``s`` (a column of ``out``) with post-impact velocity ``v2``."""
    active = np.array([0 in GROUND_SETS[s], 1 in GROUND_SETS[s]])
    impact = ImpactResult(v2=v2, impulse_eq=impulses[:1], impulse_ineq=impulses[1:3], impulse_lock=impulses[3:],
                          active_ineq=active, method="compiled")
    return SetsResult(impact, float(out[Layout.TA, s]), float(out[Layout.TA_UL, s]), out[Layout.VA, s])
