"""The peers the toolkit is measured against: what users would write instead of calling it.

- **naive** (:func:`studies.benchmark.baseline.slsqp_solve`): SLSQP with scipy's own
  finite differences, objective and constraints evaluated apart, each through the
  generic LCP enumeration and the toolkit's constraint helpers.
- **competent finite differences** (:func:`fd_solve`): what a strong user writes with
  Pinocchio and numpy alone: one evaluation per point shared by the objective and the
  constraints, T_a from one Cholesky factor of the locked mass matrix with the four
  candidate contact sets tried on it, forward differences computed by hand (one point
  plus one per joint), SLSQP given them as Jacobians.
- **exact CasADi** (:func:`exact_solve`): the best a user could do with the toolkit's own
  model and scipy: one CasADi Function of the joint angles returning T_a (the closed form
  of the consistent contact set, :func:`dynamics.batch.indicator_expression`), its exact
  gradient, the feasibility constraints and their exact Jacobian, called through numpy
  buffers once per point, SLSQP given all four.

All three get the same problems, starts, bounds (the joint limits), constraints and
tolerance; their optima go to the same judge as the toolkit's (:func:`judged_value`).
"""

from __future__ import annotations

import dataclasses
import functools
import time
from typing import Callable

import casadi as ca
import numpy as np

from admissible_energy.dynamics.errors import AdmissibleError
from admissible_energy.dynamics.model import JOINT_POINTS
from admissible_energy.dynamics.platform import Platform
from admissible_energy.dynamics.reference import reference_for

from .baseline import BASELINE_PENALTY_J, SLSQP_OPTIONS, joint_bounds, slsqp_solve
from .solves import Outcome, Problem

#: Forward-difference step of the competent peer, rad (about the square root of the
#: double precision in the objective's relative error, for angles of order one).
FD_STEP_RAD = 1e-7


def _slsqp(fun: Callable, grad: Callable, cons: Callable, jac: Callable, x0: np.ndarray,
           bounds: list[tuple[float, float]]) -> tuple[np.ndarray, str, float, float]:
    from scipy.optimize import minimize

    x0 = np.clip(x0, [b[0] for b in bounds], [b[1] for b in bounds])
    t0 = time.perf_counter()
    res = minimize(fun, x0, jac=grad, method="SLSQP", bounds=bounds,
                   constraints=[{"type": "ineq", "fun": cons, "jac": jac}], options=SLSQP_OPTIONS)
    elapsed = time.perf_counter() - t0
    return np.asarray(res.x), f"{'success' if res.success else 'failed'}: {res.message}", elapsed, float(res.fun)


class _PointCache:
    """Evaluates a point once for every quantity SLSQP asks of it."""

    def __init__(self, evaluate: Callable[[np.ndarray], tuple]) -> None:
        self._evaluate = evaluate
        self._x: np.ndarray | None = None
        self._values: tuple = ()

    def __call__(self, x: np.ndarray) -> tuple:
        if self._x is None or not np.array_equal(x, self._x):
            self._x = np.array(x, dtype=float)
            self._values = self._evaluate(self._x)
        return self._values


# --- competent finite differences -----------------------------------------------------------------------


class PinocchioPoint:
    """T_a and every constraint of one configuration, from Pinocchio, in one pass."""

    def __init__(self, platform: Platform, problem: Problem) -> None:
        from admissible_energy.constraints import TerrainMargins, all_constraints

        self.platform, self.problem = platform, problem
        self.ref = reference_for(platform)
        self.constraints = all_constraints
        self.margins = TerrainMargins(platform.stability_margin_m, platform.collision_margin_m,
                                      platform.link_radius_m)
        self.radii = self.ref.radii_m
        self.locked = [3, 4, 5, 6] + ([7, 8] if platform.spins_locked else [])
        self.free = [i for i in range(9) if i not in self.locked]
        v, (r_rear, r_front) = platform.speed_m_s, self.radii
        spins = (-v / r_rear, -v / r_front) if platform.wheels_rolling else (0.0, 0.0)
        self.v1 = np.array([v, 0, 0, 0, 0, 0, 0, *spins])
        self.n_cons = 4 + 2 * (len(JOINT_POINTS) + len(platform.outline_m)) + 2

    def values(self, q: np.ndarray) -> tuple[float, np.ndarray]:
        """``(sense * T_a, constraints)``; a penalty and -1 constraints where undefined."""
        try:
            g = self.ref.contact_pose(q)
            points = self.ref.world_points_at(g)
            Ta = self._admissible(self.ref.mass_matrix(g), self.ref.contact_rows(g, self.problem.angle_rad))
        except AdmissibleError:
            return -BASELINE_PENALTY_J * self.problem.sense, -np.ones(self.n_cons)
        cons = self.constraints(points, self.problem.angle_rad, self.radii, self.margins,
                                len(self.platform.outline_m))
        return self.problem.sense * Ta, np.fromiter(cons.values(), float, len(cons))

    def _admissible(self, M: np.ndarray, A: np.ndarray) -> float:
        """T_a with the joints locked: the slope row made, the ground rows' consistent set."""
        f = self.free
        M_ff = M[np.ix_(f, f)]
        L = np.linalg.cholesky(M_ff)
        A_f = A[:, f]
        X = np.linalg.solve(L.T, np.linalg.solve(L, A_f.T))  # M_ff^-1 A_f^T, one factor
        v1 = self.v1[f]
        start = v1 if not self.platform.spins_locked else np.linalg.solve(
            L.T, np.linalg.solve(L, (M @ self.v1)[f]))
        for rows in ([0], [0, 1], [0, 2], [0, 1, 2]):
            W = A_f[rows] @ X[:, rows]
            impulses = np.linalg.solve(W, -(A_f[rows] @ v1))
            v2 = v1 + X[:, rows] @ impulses
            others = [i for i in (1, 2) if i not in rows]
            if np.all(impulses >= -1e-9) and np.all(A_f[others] @ v2 >= -1e-9):
                va = v2 if not self.platform.spins_locked else start + X[:, rows] @ np.linalg.solve(
                    W, -(A_f[rows] @ start))
                return 0.5 * float(va @ M_ff @ va)
        raise AdmissibleError("no consistent contact set")


def fd_solve(platform: Platform, problem: Problem, x0: np.ndarray) -> Outcome:
    """The competent finite-difference peer from one start (see the module docstring)."""
    point = PinocchioPoint(platform, problem)

    def evaluate(q: np.ndarray) -> tuple:
        f0, c0 = point.values(q)
        grad, jac = np.zeros(len(q)), np.zeros((len(c0), len(q)))
        for i in range(len(q)):
            step = np.zeros(len(q))
            step[i] = FD_STEP_RAD
            fi, ci = point.values(q + step)
            grad[i] = (fi - f0) / FD_STEP_RAD
            jac[:, i] = (ci - c0) / FD_STEP_RAD
        return -f0, -grad, c0, jac

    cache = _PointCache(evaluate)
    q, detail, elapsed, fun = _slsqp(lambda x: cache(x)[0], lambda x: cache(x)[1], lambda x: cache(x)[2],
                                     lambda x: cache(x)[3], x0, joint_bounds(platform))
    return Outcome(q, elapsed, detail, -problem.sense * fun)


# --- exact CasADi gradients of the toolkit's model ------------------------------------------------------


def peer_expressions(n_corners: int, convention) -> tuple[ca.SX, ca.SX, ca.SX, ca.SX]:
    """``(q, P, T_a, g)``: the joint angles, the peers' parameter vector (:func:`peer_parameters`),
    the toolkit's closed-form T_a and its feasibility constraints (>= 0 when met), SX."""
    from admissible_energy.constraints import TerrainMargins, all_constraints
    from admissible_energy.dynamics.batch import indicator_expression
    from admissible_energy.dynamics.model import world_points
    from admissible_energy.dynamics.platform import PARAMETER_INDEX, PARAMETER_NAMES

    q = ca.SX.sym("q", 4)
    P = ca.SX.sym("P", 2 + len(PARAMETER_NAMES) + 3 + 2 * n_corners)
    theta, speed, p = P[0], P[1], P[2 : 2 + len(PARAMETER_NAMES)]
    rest = P[2 + len(PARAMETER_NAMES):]
    outline = [(rest[3 + 2 * i], rest[4 + 2 * i]) for i in range(n_corners)]
    Ta = indicator_expression(q, p, theta, speed, "Ta", convention)
    radii = (p[PARAMETER_INDEX["rear.wheel.radius_m"]], p[PARAMETER_INDEX["front.wheel.radius_m"]])
    cons = all_constraints(world_points(q, p, outline), theta, radii, TerrainMargins(rest[0], rest[1], rest[2]),
                           n_corners)
    return q, P, Ta, ca.vertcat(*cons.values())


def peer_parameters(platform: Platform, problem: Problem) -> np.ndarray:
    """The numeric ``P`` of :func:`peer_expressions`: slope angle, speed, platform
    parameters, margins, the links' capsule radius, outline."""
    return np.concatenate([[problem.angle_rad, platform.speed_m_s], platform.vector(),
                           [platform.stability_margin_m, platform.collision_margin_m, platform.link_radius_m],
                           platform.outline_m.ravel()])


#: Compiler flags of the compiled exact peer: those the toolkit compiles its SQP with
#: (:func:`optim.nlp.build_solver`), through the same cache of compiled code (:func:`dynamics.jit.compiled`:
#: the peer's plain Function a shared library, as the toolkit's Newton polishes and screens are).
PEER_JIT_FLAGS = ("-O1",)


@functools.lru_cache(maxsize=8)
def _exact_function(n_corners: int, convention, jit: bool = False) -> tuple:
    """``F(q, P) -> (T_a, dT_a/dq, g, dg/dq)`` over the toolkit's closed form and
    constraints; with ``jit`` compiled as the toolkit's SQP is."""
    from admissible_energy.dynamics.buffered import BufferedFunction
    from admissible_energy.dynamics.jit import compiled

    def build(extra: dict) -> ca.Function:
        q, P, Ta, g = peer_expressions(n_corners, convention)
        return ca.Function("peer_exact", [q, P], [Ta, ca.gradient(Ta, q), g, ca.jacobian(g, q)],
                           {"cse": True, **extra})

    F = compiled("peer_exact", repr((n_corners, convention)), build, PEER_JIT_FLAGS) if jit else build({})
    return BufferedFunction(F), F.size1_out(2)


def exact_solve(platform: Platform, problem: Problem, x0: np.ndarray, jit: bool = False) -> Outcome:
    """The exact-CasADi peer from one start (see the module docstring); ``jit``: its
    Function compiled with the toolkit SQP's JIT options."""
    F, n_cons = _exact_function(len(platform.outline_m), platform.convention, jit)
    P = peer_parameters(platform, problem)
    sense = problem.sense

    def evaluate(q: np.ndarray) -> tuple:
        Ta, grad, g, jac = F(q, P)
        if not np.isfinite(Ta[0] if np.ndim(Ta) else Ta):
            return BASELINE_PENALTY_J, np.zeros(4), -np.ones(n_cons), np.zeros((n_cons, 4))
        return -sense * float(np.ravel(Ta)[0]), -sense * np.ravel(grad), np.ravel(g), np.reshape(jac, (n_cons, 4))

    cache = _PointCache(evaluate)
    q, detail, elapsed, fun = _slsqp(lambda x: cache(x)[0], lambda x: cache(x)[1], lambda x: cache(x)[2],
                                     lambda x: cache(x)[3], x0, joint_bounds(platform))
    return Outcome(q, elapsed, detail, -problem.sense * fun)


def exact_jit_solve(platform: Platform, problem: Problem, x0: np.ndarray) -> Outcome:
    """The exact-CasADi peer with its Function compiled (:func:`exact_solve` with ``jit``)."""
    return exact_solve(platform, problem, x0, jit=True)


@dataclasses.dataclass(frozen=True)
class Peer:
    """A peer solving from one start.

    Attributes
    ----------
    label
        What it is.
    solve
        ``(platform, problem, start) -> Outcome``.
    compiled
        Whether its CasADi code is compiled (it is then compared with the toolkit's
        compiled SQP; the others with the toolkit on CasADi's virtual machine).
    """

    label: str
    solve: Callable[[Platform, Problem, np.ndarray], Outcome]
    compiled: bool = False


#: The peers by name.
PEERS: dict[str, Peer] = {
    "naive": Peer("naive: SLSQP, scipy finite differences, objective and constraints apart (Pinocchio + LCP "
                  "enumeration)", slsqp_solve),
    "fd": Peer("competent: SLSQP, hand-rolled forward differences, one Pinocchio evaluation per point, T_a from "
               "one factorisation", fd_solve),
    "exact": Peer("exact: SLSQP with exact CasADi gradients of the toolkit's closed-form T_a and constraints "
                  "(CasADi virtual machine)", exact_solve),
    "exact_jit": Peer("exact, compiled: the exact peer with its CasADi Function compiled (gcc "
                      f"{' '.join(PEER_JIT_FLAGS)}, the toolkit SQP's JIT options)", exact_jit_solve, True),
}


def peers_available(jit: bool) -> dict[str, Peer]:
    """The peers this run measures: the compiled ones only where ``jit`` (a compiler answers)."""
    return {name: peer for name, peer in PEERS.items() if jit or not peer.compiled}


def warm_up(platform: Platform, problem: Problem, jit: bool) -> None:
    """Build what every peer caches (the Pinocchio model, the CasADi Functions) outside the timings."""
    from admissible_energy.optim.solve import default_starts

    x0 = default_starts(platform, 1)[0]
    for peer in peers_available(jit).values():
        peer.solve(platform, problem, x0)
