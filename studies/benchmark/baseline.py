"""The peer a user would write without the toolkit: T_a from the Pinocchio model (CRBA,
frame Jacobians) with the impact by LCP enumeration, optimised by SLSQP with
finite-difference gradients."""

from __future__ import annotations

import time

import numpy as np

from admissible_energy.dynamics.errors import AdmissibleError
from admissible_energy.dynamics.impact import solve_enumeration
from admissible_energy.dynamics.indicators import admissible_energy, impact_problem
from admissible_energy.dynamics.platform import JOINTS, ImpactConvention, Platform
from admissible_energy.dynamics.reference import PinocchioReference, reference_for

from .solves import Outcome, Problem

#: Objective value the baseline returns where the model is undefined (pose error), J.
BASELINE_PENALTY_J = 1e3
SLSQP_OPTIONS: dict[str, float] = {"ftol": 1e-9, "maxiter": 200}


def pinocchio_ta(ref: PinocchioReference, q: np.ndarray, angle_rad: float, speed_m_s: float,
                 convention: ImpactConvention) -> float:
    """T_a (J) of one configuration the way a user without the toolkit computes it.

    Contact pose, mass matrix (CRBA) and contact rows (frame Jacobians) from Pinocchio,
    the impact by LCP enumeration, T_a from the mass-orthogonal projector.

    Raises
    ------
    PoseError, ImpactError
        Undefined pose, or no consistent active set.
    """
    g = ref.contact_pose(q)
    M = ref.mass_matrix(g)
    A = ref.contact_rows(g, angle_rad)
    r_rear, r_front = ref.radii_m
    spins = (-speed_m_s / r_rear, -speed_m_s / r_front) if convention.wheels_rolling else (0.0, 0.0)
    v1 = np.array([speed_m_s, 0, 0, 0, 0, 0, 0, *spins])
    problem = impact_problem(M, A, v1, True, convention.spins_locked)
    impact = solve_enumeration(problem)
    rows = np.vstack([A[:1], A[1:][impact.active_ineq], problem.A_lock])
    return admissible_energy(M, rows, v1)[0]


def joint_bounds(platform: Platform) -> list[tuple[float, float]]:
    """Joint limits as (lower, upper) pairs in :data:`dynamics.platform.JOINTS` order, rad."""
    return [platform.joint_limits_rad[j] for j in JOINTS]


def slsqp_solve(platform: Platform, problem: Problem, x0: np.ndarray) -> Outcome:
    """The baseline: SLSQP with finite-difference gradients on the Pinocchio T_a.

    Constraints are those of :func:`optim.solve.reference_constraints` except the joint
    limits, which are bounds. Where the model is undefined the objective returns
    :data:`BASELINE_PENALTY_J` and the constraints return -1.
    """
    from scipy.optimize import minimize

    from admissible_energy.optim.solve import reference_constraints

    ref = reference_for(platform)
    bounds = joint_bounds(platform)
    x0 = np.clip(x0, [b[0] for b in bounds], [b[1] for b in bounds])
    names = [n for n in reference_constraints(platform, x0, problem.angle_rad) if not n.endswith(("_lower", "_upper"))]

    def objective(q: np.ndarray) -> float:
        try:
            return -problem.sense * pinocchio_ta(ref, q, problem.angle_rad, platform.speed_m_s, platform.convention)
        except AdmissibleError:
            return BASELINE_PENALTY_J

    def constraints(q: np.ndarray) -> np.ndarray:
        try:
            values = reference_constraints(platform, q, problem.angle_rad)
        except AdmissibleError:
            return -np.ones(len(names))
        return np.array([values[n] for n in names])

    t0 = time.perf_counter()
    res = minimize(objective, x0, method="SLSQP", bounds=bounds, constraints=[{"type": "ineq", "fun": constraints}],
                   options=SLSQP_OPTIONS)
    elapsed = time.perf_counter() - t0
    return Outcome(np.asarray(res.x), elapsed, f"{'success' if res.success else 'failed'}: {res.message}",
                   -problem.sense * float(res.fun))
