"""The optimum nearest a given configuration, for optima that are not isolated points.

Some optima form a set: minimising T_a with only the slope contact active is one
condition on four joint angles (the slope normal through the front wheel passes through
the vehicle's COM), so every configuration of a three-dimensional set is a minimiser.
A solver returns one point of it, and comparing that point with another configuration
(for example a published optimum) measures where each landed, not whether they are
equally good. :func:`nearest_optimum` answers the meaningful question instead: the point
of the optimal set whose largest joint-angle difference from a reference configuration is
smallest (the distance of a criterion such as "every joint within 5 degrees"), as the NLP

    minimise    s^2 + w ||q - q_ref||^2   over the joint angles q (rad) and s (rad)
    subject to  -s <= q_i - q_ref_i <= s  for every joint,
                the indicator no worse than the optimum by ``tolerance_J``,
                every constraint and LCP sign condition of the optimum's active set,

verified like any optimum (Pinocchio constraints, impact-QP re-evaluation). The small
Euclidean term (``w`` = :data:`EUCLIDEAN_WEIGHT`) picks one point where several are
equally near in the largest difference and keeps the Hessian positive definite; it moves
the largest difference by a relative 1.5e-4 at most (1.5 w). The point nearest in the Euclidean
sense answers another question: it moves the joints in proportion to how strongly each
acts on the optimality condition, so wherever they act unequally its largest difference
is larger than the smallest one achievable.
"""

from __future__ import annotations

import dataclasses
import math
import functools

import casadi as ca
import numpy as np

from admissible_energy.dynamics.errors import InputError, SolveError
from admissible_energy.dynamics.jit import register_cache
from admissible_energy.dynamics.indicators import Indicators, as_number, check_inputs, evaluate
from admissible_energy.dynamics.platform import JOINTS, ImpactConvention, Platform, require_platform
from admissible_energy.dynamics.symbolic_indicators import GROUND_CONTACTS

from .nlp import ConfigurationNLP, build_nlp
from .solve import VIOLATION_TOLERANCE, OptimisationResult, nlp_parameters, reference_constraints

#: Indicator values within this of the optimum (J) count as optimal.
OPTIMAL_TOLERANCE_J = 1e-6
#: Weight of the squared Euclidean distance beside the squared largest difference.
EUCLIDEAN_WEIGHT = 1e-4


@dataclasses.dataclass(frozen=True)
class NearestOptimum:
    """The point of an optimal set nearest a reference configuration in the largest joint difference.

    Attributes
    ----------
    q_rad
        Joint angles [RE, RS, FS, FE] of that point, rad, shape (4,).
    reference_rad
        The reference configuration, rad, shape (4,).
    largest_difference_rad
        Largest absolute joint-angle difference between the two, rad.
    indicators
        Every indicator at ``q_rad``, re-evaluated through the impact QP.
    value_J
        The optimised indicator at ``q_rad``, J (within ``OPTIMAL_TOLERANCE_J`` of the optimum).
    """

    q_rad: np.ndarray
    reference_rad: np.ndarray
    largest_difference_rad: float
    indicators: Indicators
    value_J: float


@functools.lru_cache(maxsize=16)
def _projection_nlp(indicator: str, active: tuple[bool, bool], n_corners: int,
                    convention: ImpactConvention) -> ConfigurationNLP:
    """The NLP of the module docstring over ``x = [q; s]``, parameters ``[P; q_ref; level]``,
    solved like any configuration NLP (the SQP first, exact on joint limits; IPOPT where it
    fails)."""
    nlp = build_nlp(indicator, active, n_corners, False, convention)
    q = ca.SX.sym("q", 4)
    s = ca.SX.sym("s")
    P = ca.SX.sym("P", nlp.n_parameters)
    q_ref = ca.SX.sym("q_ref", 4)
    level = ca.SX.sym("level")
    value, g = nlp.evaluate(q, P)
    objective = s**2 + EUCLIDEAN_WEIGHT * ca.sumsqr(q - q_ref)
    within = ca.vertcat(s - (q - q_ref), s + (q - q_ref))
    names = ("optimal_level", *nlp.constraint_names, *(f"within_{side}_{j}" for side in ("above", "below")
                                                          for j in JOINTS))
    problem = {"x": ca.vertcat(q, s), "p": ca.vertcat(P, q_ref, level), "f": objective, "value": s,
               "g": ca.vertcat(P[2] * value - level, g, within)}
    name = f"nearest_{indicator}_{int(active[0])}{int(active[1])}"
    return ConfigurationNLP.of_problem(name, problem, names)


register_cache(_projection_nlp.cache_clear)


def nearest_optimum(platform: Platform, result: OptimisationResult, q_ref_rad: np.ndarray,
                    tolerance_J: float = OPTIMAL_TOLERANCE_J) -> NearestOptimum:
    """The configuration nearest ``q_ref_rad`` in the largest joint difference that is as
    good as ``result`` within ``tolerance_J``, in the active contact set of ``result``.

    Parameters
    ----------
    platform
        The platform ``result`` was optimised for.
    result
        A verified optimum (:func:`optim.solve.optimise`, joint angles only).
    q_ref_rad
        Reference joint angles [RE, RS, FS, FE], rad.
    tolerance_J
        How much worse than the optimum a point of the set may be, J.

    Raises
    ------
    InputError
        If ``q_ref_rad`` is not four finite joint angles.
    SolveError
        If no verified point is found (from the optimum or from the reference).
    """
    platform = require_platform(platform)
    tolerance_J = as_number("tolerance_J", tolerance_J)
    if not (math.isfinite(tolerance_J) and tolerance_J > 0.0):
        raise InputError(f"tolerance_J is {tolerance_J:g}; it must be a positive number of J")
    if not isinstance(result, OptimisationResult) or result.lengths_m is not None or result.terrain is not None:
        got = (type(result).__name__ if not isinstance(result, OptimisationResult)
               else "a 3-D optimum" if result.terrain is not None else "an optimum over the link lengths too")
        raise InputError(f"result must be an OptimisationResult of optim.solve.optimise over the joint angles, "
                         f"got {got}")
    sense = 1.0 if result.objective == "max" else -1.0
    q_ref = check_inputs(q_ref_rad, result.angle_rad, result.indicators.speed_m_s)
    active = tuple(name in result.indicators.active_contacts for name in GROUND_CONTACTS)
    projection = _projection_nlp(result.indicator, active, len(platform.outline_m), platform.convention)
    P = nlp_parameters(platform, result.angle_rad, result.indicators.speed_m_s, sense)
    lower, upper = platform.joint_bounds_rad()
    # s, the largest difference, is at most two turns (joint angles are within 2 pi of zero).
    bounds = (np.append(lower, 0.0), np.append(upper, 4.0 * math.pi))
    params = np.concatenate([P, q_ref, [sense * result.value_J - tolerance_J]])
    found, status = [], "no solve"
    # The set is not convex: project from both ends and keep the nearer verified point.
    for q0 in (result.q_rad, np.clip(q_ref, lower, upper)):
        run = projection.solve(np.append(q0, np.max(np.abs(q0 - q_ref))), params, *bounds)
        status = run.status
        q = run.x[:4]
        checked = checked_indicators(platform, result, q, tolerance_J) if run.success else None
        if checked is not None:
            found.append((float(np.max(np.abs(q - q_ref))), q, checked))
    if not found:
        raise SolveError(f"no verified optimum near the reference configuration for {result.objective} "
                         f"{result.indicator}", status=status)
    distance, q, ind = min(found, key=lambda f: f[0])
    return NearestOptimum(q, q_ref, distance, ind, float(getattr(ind, result.indicator)))


def checked_indicators(platform: Platform, result: OptimisationResult, q: np.ndarray,
                       tolerance_J: float) -> Indicators | None:
    """Indicators at ``q`` (rad, (4,)) if it is feasible on the reference kinematics and optimal within
    tolerance by the impact QP: its value of ``result``'s indicator within ``2 tolerance_J`` (J) of
    ``result.value_J``; else ``None``."""
    if min(reference_constraints(platform, q, result.angle_rad).values()) < -VIOLATION_TOLERANCE:
        return None
    ind = evaluate(platform, q, result.angle_rad, result.indicators.speed_m_s)
    # Slightly beyond tolerance_J: the NLP meets its level to its own tolerance only.
    if not abs(getattr(ind, result.indicator) - result.value_J) <= 2.0 * tolerance_J:  # NaN fails too
        return None
    return ind
