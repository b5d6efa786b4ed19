"""Active-set Newton polish of a screened grid point: the SQP's work where only joint limits bind.

The planar optima mostly lie on joint limits (Table 5.1's all do) with every terrain
constraint and LCP sign condition slack. There a configuration NLP reduces to minimising
its objective ``f`` (``-sense`` times the indicator, J) over the joint-limit box, which a
projected Newton iteration solves without a QP: at each step a joint at a limit whose
gradient pushes outward is held there, and the others take a Newton step on the Hessian
restricted to them, clipped to the limits (Bertsekas' projected Newton method). The
iterations run in one compiled call (:func:`newton_function`, a CasADi ``fold``), from the
grid point the screening chose, on the NLP of the contact set consistent there.

The result is accepted (:func:`polish`) only where it satisfies the NLP's first- and
second-order conditions for a local minimum: the last step vanished, the free gradient is
zero, every held joint's gradient pushes outward or vanishes (non-negative multipliers),
the Hessian has no negative curvature on the joints that are not held by a clearly
positive multiplier, and every constraint of the NLP holds (``g >= 0``: the constraints
without multiplier are slack or just touching). The curvature test is the necessary
condition, not the sufficient one (a degenerate saddle within rounding of a flat direction,
f = x^2 - y^4 near 0, passes it; its value differs from a minimum's by the curvature margin
times the squared distance, below 1e-8 J here): the minima of min T_a are often not isolated (T_a is
constant along a family of configurations there, so the Hessian is singular and a joint
at its limit may have a zero multiplier), and those are minima the search must accept
without an SQP. The Newton system is regularised by :data:`REGULARISATION` on the free
joints so that a singular Hessian still gives a step. Anything else (a constraint that
binds or is violated, negative curvature, no convergence) is left to the SQP, which is
then run as before: the Newton call costs a few tens of microseconds against the SQP's
tenth of a millisecond. The SQP itself accepts any point of its first-order conditions;
the optimum is verified as every solution is (:func:`optim.solve.optimise`).
"""

from __future__ import annotations

import weakref

import casadi as ca
import numpy as np

from admissible_energy.dynamics.buffered import BufferedFunction
from admissible_energy.dynamics.jit import compiled

from .nlp import ConfigurationNLP, NLPSolve

#: Newton steps in the compiled call (the last one is the convergence check).
STEPS = 8
#: A joint within this of a limit (rad) is at it.
AT_LIMIT_RAD = 1e-10
#: Largest step (rad, any joint) and free gradient (J/rad) of a converged iteration. The
#: step's bound allows for the regularised step along a flat direction (gradient rounding
#: over :data:`REGULARISATION`).
STEP_TOLERANCE_RAD = 1e-9
GRADIENT_TOLERANCE = 1e-9
#: An outward gradient (J/rad) from which a held joint's multiplier counts as clearly
#: positive: its direction is then left out of the curvature test.
MULTIPLIER_MARGIN = 1e-6
#: Most negative eigenvalue (J/rad^2, as a magnitude) allowed of the Hessian on the joints
#: not held by a clearly positive multiplier.
CURVATURE_MARGIN = 1e-8
#: Largest violation (m, rad or N s) of a constraint that counts as touching at an accepted
#: point (the SQP's primal tolerance is 1e-8).
FEASIBILITY_TOLERANCE = 1e-10
#: Smallest pivot (J/rad^2) of the free joints' Hessian in the Newton system
#: (:func:`_descent_solve`): a step along a flat direction of a non-isolated minimum
#: instead of a singular solve. The curvatures at the optima are 1e-3 to 1 J/rad^2.
REGULARISATION = 1e-6
SOLVER = "active-set Newton"
#: gcc flags of the compiled call.
COMPILE_FLAGS = ("-Og",)


def held_joints(x: ca.SX, gradient: ca.SX, lbx: ca.SX, ubx: ca.SX) -> ca.SX:
    """1 where a joint is at a limit with the gradient of ``f`` pushing it outward or
    vanishing (within :data:`GRADIENT_TOLERANCE`), else 0. A vanishing gradient holds the
    joint too: otherwise its rounding sign would free and hold it on alternate steps."""
    low = ca.logic_and(x <= lbx + AT_LIMIT_RAD, gradient >= -GRADIENT_TOLERANCE)
    high = ca.logic_and(x >= ubx - AT_LIMIT_RAD, gradient <= GRADIENT_TOLERANCE)
    return ca.logic_or(low, high)


def newton_function(nlp: ConfigurationNLP) -> BufferedFunction:
    """``(x0 (n,), [P, lbx, ubx]) -> out``: :data:`STEPS` projected Newton steps on ``nlp``'s
    objective from ``x0`` and the acceptance test of the result, in one compiled call
    (``-Og``, cached on disk with the NLP's key: as fast as ``-O1`` here, compiled in a
    fifth to a half of its time, which for these Hessians of T_a is seconds).

    ``out`` stacks whether the last iterate ``x`` is accepted (1 or 0; the tests of the
    module docstring, every comparison false on a NaN), ``f(x)`` (1), ``x`` (n) and the
    NLP's constraints ``g(x)`` (m).
    """
    def build(extra: dict) -> ca.Function:
        problem = nlp.problem
        x, P, f = problem["x"], problem["p"], problem["f"]
        n = x.numel()
        lbx, ubx = ca.SX.sym("lbx", n), ca.SX.sym("ubx", n)
        gradient = ca.gradient(f, x)
        hessian = ca.hessian(f, x)[0]
        held = held_joints(x, gradient, lbx, ubx)
        free = 1 - held
        # Held joints: an identity row and column, no step; free ones: Newton on their block,
        # its curvature made positive where it is not (a descent step, not one uphill).
        reduced = ca.diag(free) @ hessian @ ca.diag(free) + ca.diag(held)
        step = _descent_solve(reduced, free * gradient, REGULARISATION)
        after = ca.fmin(ca.fmax(x - step, lbx), ubx)
        data = ca.vertcat(P, lbx, ubx)
        one = ca.Function("newton_step", [x, data], [after], {"cse": True})
        # Joints held by a clearly positive multiplier; the others' directions are feasible
        # both ways to first order, so the Hessian must not curve down along them.
        strong = held * (ca.fabs(gradient) >= MULTIPLIER_MARGIN)
        loose = 1 - strong
        shifted = ca.diag(loose) @ hessian @ ca.diag(loose) + ca.diag(strong + CURVATURE_MARGIN * loose)
        # Each test compared entry by entry, then reduced: CasADi's mmin and mmax skip a NaN.
        tests = ca.vertcat(
            # Stationary: the free gradient vanishes (it is zero on the held joints' entries;
            # a held joint's gradient points outward by construction: a multiplier >= 0).
            ca.mmin(ca.fabs(free * gradient) <= GRADIENT_TOLERANCE),
            # No eigenvalue of the Hessian on the loose joints below -CURVATURE_MARGIN: the
            # shifted matrix positive definite, every pivot of its LDL^T factor positive.
            ca.mmin(ldl_pivots(shifted) > 0.0),
            # Every constraint holds (one just touching within the constrained polish's
            # tolerance, which takes over only beyond it).
            ca.mmin(problem["g"] >= -FEASIBILITY_TOLERANCE),
            f == f)
        at = ca.Function("at", [x, data], [f, tests, problem["g"]], {"cse": True})
        x0, d = ca.SX.sym("x0", n), ca.SX.sym("d", data.numel())
        before = one.fold(STEPS - 1)(x0, d) if STEPS > 1 else x0
        last = one(before, d)
        f_last, tests_last, g_last = at(last, d)
        converged = ca.mmin(ca.fabs(last - before) <= STEP_TOLERANCE_RAD)
        accepted = ca.logic_and(converged, ca.mmin(tests_last) >= 1.0)
        return ca.Function(f"{nlp.name}_newton", [x0, d], [ca.vertcat(accepted, f_last, last, g_last)],
                           {"cse": True, **extra})

    function = _FUNCTIONS.get(nlp)
    if function is None:
        key = repr(("newton", nlp.key, STEPS, AT_LIMIT_RAD, STEP_TOLERANCE_RAD, GRADIENT_TOLERANCE, MULTIPLIER_MARGIN,
                    CURVATURE_MARGIN, REGULARISATION, FEASIBILITY_TOLERANCE, "necessary", "descent", "nan-safe"))
        function = _FUNCTIONS[nlp] = BufferedFunction(compiled(f"{nlp.name}_newton", key, build, COMPILE_FLAGS))
    return function


#: Each NLP's Newton Function, kept as long as the NLP is (emptying the NLPs' caches
#: forgets these too).
_FUNCTIONS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _descent_solve(matrix: ca.SX, rhs: ca.SX, floor: float) -> ca.SX:
    """``(A + E)^-1 rhs`` for a symmetric ``matrix`` A, with E the diagonal that makes every
    pivot of the LDL^T factorisation at least ``floor`` in magnitude and positive (each
    pivot ``d_k`` replaced by ``max(|d_k|, floor)`` as it is eliminated; no pivoting).

    Where A is positive definite with pivots above ``floor``, E is zero and this is the
    Newton step; where it curves down or is singular, the step still descends (``A + E``
    is positive definite): a concave direction is walked down to its limit, a flat one by
    a step of at most ``|rhs| / floor``.
    """
    a = ca.SX(matrix)
    n = a.size1()
    lower = [[ca.SX(0.0)] * n for _ in range(n)]
    pivots = []
    for k in range(n):
        d = ca.fmax(ca.fabs(a[k, k]), floor)
        pivots.append(d)
        for i in range(k + 1, n):
            lower[i][k] = a[i, k] / d
        a = a - ca.mtimes(a[:, k], a[k, :]) / d
    # L y = rhs, then D z = y, then L^T x = z.
    y = []
    for i in range(n):
        y.append(rhs[i] - sum((lower[i][j] * y[j] for j in range(i)), ca.SX(0.0)))
    z = [y[i] / pivots[i] for i in range(n)]
    x = [ca.SX(0.0)] * n
    for i in reversed(range(n)):
        x[i] = z[i] - sum((lower[j][i] * x[j] for j in range(i + 1, n)), ca.SX(0.0))
    return ca.vertcat(*x)


def ldl_pivots(matrix: ca.SX) -> ca.SX:
    """The pivots ``d_k`` of the LDL^T factorisation of a symmetric ``matrix`` (all positive
    exactly where it is positive definite), without pivoting."""
    a = ca.SX(matrix)
    n = a.size1()
    pivots = []
    for k in range(n):
        pivots.append(a[k, k])
        # Eliminate row and column k (the Schur complement of the pivot).
        a = a - ca.mtimes(a[:, k], a[k, :]) / a[k, k]
    return ca.vertcat(*pivots)




def polish(nlp: ConfigurationNLP, x0: np.ndarray, P: np.ndarray, lbx: np.ndarray, ubx: np.ndarray) -> NLPSolve | None:
    """The projected Newton solution of ``nlp`` from ``x0`` where it is a local minimum of
    the NLP by the tests of the module docstring, else ``None`` (the SQP's turn, or
    :mod:`optim.constrained_newton`'s).

    Parameters
    ----------
    nlp
        A configuration NLP with compiled solvers (``nlp.jit``).
    x0, lbx, ubx
        Start and joint limits, shape (n,), rad.
    P
        NLP parameters (:func:`optim.nlp.nlp_parameter_layout`).
    """
    return accepted_solve(newton_function(nlp)(x0, np.concatenate([P, lbx, ubx]))[0], len(x0))


def accepted_solve(out: np.ndarray, n: int, steps: int = STEPS) -> NLPSolve | None:
    """The :class:`optim.nlp.NLPSolve` of a Newton call's output ``out`` (accepted flag,
    ``f``, ``x`` (n), ``g``), or ``None`` where it was not accepted."""
    if out[0] != 1.0:
        return None
    return NLPSolve(out[2:2 + n], True, SOLVER, "Solve_Succeeded", _ATTEMPTS, steps, 0.0, float(out[1]), out[2 + n:])


_ATTEMPTS = ((SOLVER, "Solve_Succeeded"),)
