"""The grid-screen-then-polish peer: what a user who knows CasADi writes for a global optimum.

1. Screen: T_a (the toolkit's closed form with the LCP's active-set selection,
   :func:`dynamics.batch.indicator_expression`) and the feasibility constraints on a
   :data:`GRID_PER_AXIS`^4 grid over the joint limits (limits included), in one call of a
   compiled (``gcc -O3``) CasADi Function mapped over the grid.
2. Polish: the :data:`POLISHED` best feasible grid points, at least one grid step apart,
   each a start of CasADi's compiled ``sqpmethod`` (the toolkit SQP's options and compiler
   flags) on one NLP over every contact set (the closed form, not one NLP per set).
3. The benchmark's judge verifies the best polished point, best first until one passes
   (:func:`studies.benchmark.solves.verify_best`), timed by the caller.

It needs a C compiler; without one it is not measured.
"""

from __future__ import annotations

import functools
import itertools
import time

import casadi as ca
import numpy as np

from admissible_energy.dynamics.platform import Platform

from .baseline import joint_bounds
from .peers import PEER_JIT_FLAGS, peer_expressions, peer_parameters
from .solves import Outcome, Problem

GRID_PER_AXIS = 5
POLISHED = 4
LABEL = (f"grid then polish: {GRID_PER_AXIS}^4 grid in one compiled mapped CasADi call, the {POLISHED} best distinct "
         "feasible points polished by compiled sqpmethod")


@functools.lru_cache(maxsize=4)
def _grid_function(n_corners: int, convention, n: int):
    """``(q (4, n), P) -> [T_a (1, n), g (m, n)]``, compiled with ``-O3`` and mapped."""
    from admissible_energy.dynamics.buffered import BufferedFunction
    from admissible_energy.dynamics.jit import compiled

    def build(extra: dict) -> ca.Function:
        q, P, Ta, g = peer_expressions(n_corners, convention)
        return ca.Function("peer_grid_point", [q, P], [Ta, g], {"cse": True, **extra})

    # The map compiled with the point's code, as the toolkit's screen is.
    return BufferedFunction(compiled(f"peer_grid_{n}", repr((n_corners, convention, n)),
                                     lambda extra: build(extra).map("peer_grid", "serial", n, [1], []), ("-O3",)))


@functools.lru_cache(maxsize=4)
def _polisher(n_corners: int, convention):
    """The compiled ``sqpmethod`` of ``max s * T_a`` subject to the constraints; ``p = (P, s)``."""
    from admissible_energy.dynamics.buffered import BufferedFunction
    from admissible_energy.dynamics.jit import compiled
    from admissible_energy.optim.nlp import CONFIGURATION_OPTIONS, SOLVER_OPTIONS

    options = {**SOLVER_OPTIONS["sqpmethod"](), **CONFIGURATION_OPTIONS["sqpmethod"]}

    def build(extra: dict) -> ca.Function:
        q, P, Ta, g = peer_expressions(n_corners, convention)
        s = ca.SX.sym("s")
        problem = {"x": q, "p": ca.vertcat(P, s), "f": -s * Ta, "g": g}
        return ca.nlpsol("peer_polish", "sqpmethod", problem, {**options, **extra})

    key = repr((n_corners, convention, sorted(options.items(), key=lambda kv: kv[0])))
    return BufferedFunction(compiled("peer_polish", key, build, PEER_JIT_FLAGS, solver=True),
                            raise_on_failure=False)


def _grid(platform: Platform) -> np.ndarray:
    axes = [np.linspace(lo, hi, GRID_PER_AXIS) for lo, hi in joint_bounds(platform)]
    return np.array(list(itertools.product(*axes)))


def _distinct_best(q: np.ndarray, values: np.ndarray, feasible: np.ndarray, sense: float,
                   step: np.ndarray) -> list[np.ndarray]:
    """The :data:`POLISHED` best feasible points, each more than one grid step from the others."""
    chosen: list[np.ndarray] = []
    for i in np.argsort(-sense * np.where(feasible, values, -sense * np.inf)):
        if feasible[i] and all(np.max(np.abs(q[i] - c) / step) > 1.0 + 1e-9 for c in chosen):
            chosen.append(q[i])
        if len(chosen) == POLISHED:
            break
    return chosen


def polish_solve(platform: Platform, problem: Problem) -> tuple[float, list[Outcome]]:
    """Screen the grid, then polish its best points (not yet verified).

    Returns
    -------
    tuple
        The screening's wall time (s) and one outcome per polished point (its own time,
        its own T_a).
    """
    n_corners = len(platform.outline_m)
    q = _grid(platform)
    P = peer_parameters(platform, problem)
    t0 = time.perf_counter()
    values, g = _grid_function(n_corners, platform.convention, len(q))(q.T, P)
    values = np.ravel(values)
    feasible = np.all(np.reshape(g, (-1, len(q)), order="F") >= 0.0, axis=0) & np.isfinite(values)
    bounds = np.array(joint_bounds(platform))
    starts = _distinct_best(q, values, feasible, problem.sense, (bounds[:, 1] - bounds[:, 0]) / (GRID_PER_AXIS - 1))
    screen_s = time.perf_counter() - t0
    solver = _polisher(n_corners, platform.convention)
    p = np.append(P, problem.sense)
    outcomes = []
    for x0 in starts:
        t0 = time.perf_counter()
        x, f, *_ = solver(x0, p, bounds[:, 0], bounds[:, 1], 0.0, np.inf, 0.0, 0.0)
        stats = solver.stats() if solver.succeeded() else {"success": False, "return_status": "Evaluation_Failed"}
        elapsed = time.perf_counter() - t0
        ok = bool(stats["success"])
        outcomes.append(Outcome(np.clip(np.ravel(x), bounds[:, 0], bounds[:, 1]) if ok else None, elapsed,
                                str(stats["return_status"]), -problem.sense * float(np.ravel(f)[0])))
    return screen_s, outcomes


def polish_warm_up(platform: Platform, problem: Problem) -> None:
    """Compile (or load) both Functions outside the timings."""
    polish_solve(platform, problem)
