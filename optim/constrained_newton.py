"""Newton polish of an optimum held by terrain constraints: the SQP's work where one or two bind.

Where the box-constrained Newton polish of :mod:`optim.newton` ends at a point that
violates one or two of the NLP's terrain constraints (a stability margin, a clearance),
the optimum often lies on them: min T_a at 35 deg is held by the rear stability margin
and the front elbow's clearance, max T_a at 40 deg by the rear stability margin. There
the NLP reduces, near the optimum, to minimising ``f`` on the surface where those
constraints are zero, inside the joint-limit box. Its Lagrange (KKT) conditions are
solved by Newton's method on the joints and the constraints' multipliers together, the
joints at a limit held as in :mod:`optim.newton`, in one compiled call
(:func:`constrained_function`, a CasADi ``fold`` of :data:`STEPS` steps), from the
screened grid point, which satisfies them.

The result is accepted only where it satisfies the NLP's first- and second-order
(necessary) conditions for a local minimum: the last step vanished; the gradient of the
Lagrangian vanishes on the free joints and points outward at the held ones; the chosen
constraints are zero and their multipliers non-negative (to
:data:`optim.newton.GRADIENT_TOLERANCE`); every constraint of the NLP holds; and the
Hessian of the Lagrangian has no negative curvature along the surface of the chosen
constraints with clearly positive multipliers, on the joints not held by one (tested as
the positive definiteness of that Hessian plus :data:`PENALTY` times those constraints'
Gram matrix, which a direction of negative curvature on the surface fails for any
penalty; a constraint or joint with a vanishing multiplier, as at the non-isolated
minima of min T_a, may be left either way, so its directions are tested both ways).
Where the box polish ends feasible and refused where it cannot move (its start, or a vertex of
the box), a saddle of the box problem (min T_a at 65 deg from the grid vertex the screen ranks
best: the front shoulder's gradient vanishes there and its curvature is negative), the nearest
terrain constraint is made the equality instead, the joints at a limit that f's gradient
pushes clearly outward are kept there, and each step is damped to
:data:`SADDLE_STEP_RAD`: undamped, the first steps (zero multipliers, a linearisation far
from the constraint's surface) overshoot and the iteration wanders off. The same
acceptance tests decide. Anything else, an optimum on an LCP sign condition included
(the second polish of min T_a at 65 deg), is left to the SQP, as before.
"""

from __future__ import annotations

import weakref

import casadi as ca
import numpy as np

from admissible_energy.dynamics.buffered import BufferedFunction
from admissible_energy.dynamics.jit import compiled

from .newton import (AT_LIMIT_RAD, CURVATURE_MARGIN, FEASIBILITY_TOLERANCE, GRADIENT_TOLERANCE, MULTIPLIER_MARGIN,
                     REGULARISATION, STEP_TOLERANCE_RAD, accepted_solve, held_joints, ldl_pivots, newton_function)
from .nlp import ConfigurationNLP, NLPSolve

#: Newton steps on the KKT conditions in the compiled call.
STEPS = 10
#: Most constraints made equalities (more binding at once are left to the SQP).
MOST_CONSTRAINTS = 2
#: Largest joint step (rad) of the KKT iteration started at a saddle of the box problem.
SADDLE_STEP_RAD = 0.1
#: Weight of the chosen constraints' Gram matrix in the curvature test, J/rad^2 per
#: (unit of constraint / rad)^2.
PENALTY = 1e6

#: gcc flags of the compiled call.
COMPILE_FLAGS = ("-Og",)


def terrain_rows(nlp: ConfigurationNLP) -> list[int]:
    """Indices in ``nlp``'s constraints of the terrain constraints (stability, clearance),
    the ones a polish may make equalities: an LCP sign condition's derivatives are those of
    the impact's solution, as costly to compile as the objective's, and an optimum on one
    is a boundary of the contact set, which the SQP and its continuation handle."""
    return [i for i, name in enumerate(nlp.constraint_names) if not name.startswith("lcp_")]


def constrained_function(nlp: ConfigurationNLP) -> BufferedFunction:
    """``(x0 (n,), [P, lbx, ubx, e (t, 2) column-major]) -> out``: :data:`STEPS` Newton
    steps on the KKT conditions of ``nlp`` with the terrain constraints ``e[:, k]^T
    g_terrain`` made equalities (``t`` of them, :func:`terrain_rows`; ``e``'s columns are
    one-hot, or zero for an unused one), from ``x0`` with zero multipliers, and the
    acceptance test of the result, in one compiled call
    (``-Og``, cached on disk with the NLP's key: as fast as ``-O1`` here, compiled in a
    fifth to a half of its time, which for these Hessians of T_a is seconds).

    ``out`` stacks whether the last iterate is accepted (1 or 0), ``f`` (1), ``x`` (n)
    and the NLP's constraints ``g`` (m) there.
    """
    function = _FUNCTIONS.get(nlp)
    if function is None:
        key = repr(("constrained newton", nlp.key, STEPS, AT_LIMIT_RAD, STEP_TOLERANCE_RAD, GRADIENT_TOLERANCE,
                    MULTIPLIER_MARGIN, CURVATURE_MARGIN, FEASIBILITY_TOLERANCE, PENALTY, MOST_CONSTRAINTS,
                    REGULARISATION, "terrain", "nan-safe", "hold at a saddle", SADDLE_STEP_RAD))
        function = _FUNCTIONS[nlp] = BufferedFunction(
            compiled(f"{nlp.name}_constrained", key, lambda extra: _build(nlp, extra), COMPILE_FLAGS))
    return function


def _build(nlp: ConfigurationNLP, extra: dict) -> ca.Function:
    problem = nlp.problem
    x, P, f, g = problem["x"], problem["p"], problem["f"], problem["g"]
    terrain = terrain_rows(nlp)
    n, m, k = x.numel(), len(terrain), MOST_CONSTRAINTS
    lbx, ubx, e = ca.SX.sym("lbx", n), ca.SX.sym("ubx", n), ca.SX.sym("e", m, k)
    lam = ca.SX.sym("lam", k)
    used = ca.sum1(e).T  # (k,): 1 for a chosen constraint, 0 for an unused column
    c = e.T @ g[terrain]
    A = ca.jacobian(c, x)  # (k, n)
    lagrangian = f - ca.dot(lam, c)
    gradient = ca.gradient(lagrangian, x)
    hessian = ca.hessian(lagrangian, x)[0]
    # The steps also hold the joints ``fixed`` marks (a saddle's strongly held ones, below);
    # ``saddle`` 1 damps them.
    fixed, saddle = ca.SX.sym("fixed", n), ca.SX.sym("saddle")
    held = ca.fmax(held_joints(x, gradient, lbx, ubx), fixed)
    free = 1 - held
    # Held joints and unused constraints: identity rows, no step; the rest Newton's KKT system.
    # REGULARISATION (optim.newton's pivot floor) added to the free block's diagonal: along a
    # flat direction of a non-isolated minimum the system is otherwise singular.
    kkt = ca.blockcat([[ca.diag(free) @ hessian @ ca.diag(free) + ca.diag(held + REGULARISATION * free),
                        -ca.diag(free) @ A.T @ ca.diag(used)],
                       [ca.diag(used) @ A @ ca.diag(free), ca.diag(1 - used)]])
    step = ca.solve(kkt, -ca.vertcat(free * gradient, used * c))
    # From a saddle the steps are damped to SADDLE_STEP_RAD: the constraint's linearisation
    # there is far from the surface, and a full step overshoots.
    largest = ca.fmax(ca.mmax(ca.fabs(step[:n])), 1e-300)
    damping = ca.if_else(saddle > 0, ca.fmin(1.0, SADDLE_STEP_RAD / largest), 1.0)
    step = damping * step
    state = ca.vertcat(x, lam)
    data = ca.vertcat(P, lbx, ubx, ca.vec(e))
    after = ca.vertcat(ca.fmin(ca.fmax(x + step[:n], lbx), ubx), lam + used * step[n:])
    one = ca.Function("kkt_step", [state, ca.vertcat(data, fixed, saddle)], [after], {"cse": True})
    # The acceptance tests hold a joint only where the conditions of a minimum do.
    held = held_joints(x, gradient, lbx, ubx)
    free = 1 - held
    # Curvature on the surface of the constraints with a clearly positive multiplier (one
    # with a vanishing multiplier may be left either way), on the joints not held by one.
    strong = held * (ca.fabs(gradient) >= MULTIPLIER_MARGIN)
    loose = 1 - strong
    binding = used * (lam >= MULTIPLIER_MARGIN)
    penalised = hessian + PENALTY * A.T @ ca.diag(binding) @ A
    shifted = ca.diag(loose) @ penalised @ ca.diag(loose) + ca.diag(strong + CURVATURE_MARGIN * loose)
    # Each test compared entry by entry, then reduced: CasADi's mmin and mmax skip a NaN.
    tests = ca.vertcat(
        ca.mmin(ca.fabs(free * gradient) <= GRADIENT_TOLERANCE),
        ca.mmin(ca.fabs(used * c) <= FEASIBILITY_TOLERANCE),
        ca.mmin(used * lam >= -GRADIENT_TOLERANCE),
        ca.mmin(g >= -FEASIBILITY_TOLERANCE),
        ca.mmin(ldl_pivots(shifted) > 0.0),
        f == f)
    at = ca.Function("at", [state, data], [f, tests, g], {"cse": True})
    # With ``hold`` 1 the joints held strongly at the start (zero multipliers: by f's
    # gradient) stay there: at a saddle of the box problem the first steps would otherwise
    # free them and wander off.
    start_held = ca.Function("start_held", [state, data], [strong], {"cse": True})
    x0, d = ca.SX.sym("x0", n), ca.SX.sym("d", data.numel() + 1)
    plain, hold = d[:data.numel()], d[data.numel()]
    start = ca.vertcat(x0, ca.SX.zeros(k))
    stepping = ca.vertcat(plain, hold * start_held(start, plain), hold)
    before = one.fold(STEPS - 1)(start, stepping)
    last = one(before, stepping)
    f_last, tests_last, g_last = at(last, plain)
    converged = ca.mmin(ca.fabs(last[:n] - before[:n]) <= STEP_TOLERANCE_RAD)
    accepted = ca.logic_and(converged, ca.mmin(tests_last) >= 1.0)
    return ca.Function(f"{nlp.name}_constrained", [x0, d], [ca.vertcat(accepted, f_last, last[:n], g_last)],
                       {"cse": True, **extra})


#: Each NLP's constrained Newton Function, kept as long as the NLP is.
_FUNCTIONS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def polish(nlp: ConfigurationNLP, x0: np.ndarray, P: np.ndarray, lbx: np.ndarray, ubx: np.ndarray) -> NLPSolve | None:
    """The Newton polish of ``nlp`` from ``x0``: the box-constrained one
    (:func:`optim.newton.newton_function`) where it is accepted, else, where it ended
    violating at most :data:`MOST_CONSTRAINTS` of the NLP's constraints, the KKT
    Newton iteration with those made equalities where that is accepted; ``None``
    otherwise (the SQP's turn).

    Parameters
    ----------
    nlp
        A configuration NLP with compiled solvers (``nlp.jit``).
    x0, lbx, ubx
        Start and joint limits, shape (n,), rad.
    P
        NLP parameters (:func:`optim.nlp.nlp_parameter_layout`).
    """
    n = len(x0)
    bounds = np.concatenate([P, lbx, ubx])
    out = newton_function(nlp)(x0, bounds)[0]
    run = accepted_solve(out, n)
    if run is not None:
        return run
    g = out[2 + n:]
    violated = np.flatnonzero(g < -FEASIBILITY_TOLERANCE)
    terrain = terrain_rows(nlp)
    hold, start = 0.0, x0
    if not len(violated):
        # A feasible end the box Newton refused where it cannot move, its start or a vertex of
        # the box, is a saddle of the box problem (a joint whose gradient vanishes and whose
        # curvature is negative). Walking down that direction, the others held, ends on a
        # constraint: the nearest terrain constraint is tried from the end, the strongly held
        # joints kept at their limits. Elsewhere (mostly an iteration not converged in its
        # steps) the attempt is seldom accepted and costs about an SQP solve.
        end = out[2:2 + n]
        at_vertex = np.all(np.minimum(end - lbx, ubx - end) <= AT_LIMIT_RAD)
        if not (at_vertex or np.max(np.abs(end - x0)) <= STEP_TOLERANCE_RAD):
            return None
        violated, hold, start = np.array([min(terrain, key=g.__getitem__)]), 1.0, end
    elif len(violated) > MOST_CONSTRAINTS or not set(violated.tolist()) <= set(terrain):
        return None
    chosen = np.zeros((len(terrain), MOST_CONSTRAINTS))
    for column, index in enumerate(violated[np.argsort(g[violated])]):
        chosen[terrain.index(index), column] = 1.0
    out = constrained_function(nlp)(start, np.concatenate([bounds, chosen.ravel(order="F"), [hold]]))[0]
    return accepted_solve(out, n, STEPS)
