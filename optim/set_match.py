"""The point of an optimal set, near a reference, whose indicator at another slope angle is
closest to a target value.

Where an optimum is a set (see :mod:`optim.nearest`), a published optimum is one point of
it and a published value of the indicator at another angle (Table 5.1's T_a at 25 and 35
degrees of the configurations optimised at 40) belongs to that point. Whether the model
can reproduce both the configuration, within a tolerance in every joint, and the value
is then one question about one point:

    minimise    (value(q, angle) / target - 1)^2   over the joint angles q (rad)
    subject to  |q_i - q_ref_i| <= half-width  for every joint (with the joint limits),
                q optimal at the optimisation's angle within ``tolerance_J`` (level,
                constraints and LCP sign conditions of the optimum's active set),
                the LCP sign conditions of the active set at ``angle``,

verified through the impact QP at both angles and on the Pinocchio constraints. Its
answer, the smallest relative error any such point achieves, says what the two data
allow together, where the nearest optimum and the solver's own optimum each answer half.
"""

from __future__ import annotations

import dataclasses
import functools
import math

import casadi as ca
import numpy as np

from admissible_energy.dynamics.errors import InputError, SolveError
from admissible_energy.dynamics.jit import register_cache
from admissible_energy.dynamics.indicators import evaluate
from admissible_energy.dynamics.platform import ImpactConvention, Platform, require_platform
from admissible_energy.dynamics.symbolic_indicators import GROUND_CONTACTS

from .nearest import OPTIMAL_TOLERANCE_J, NearestOptimum, checked_indicators
from .nlp import ConfigurationNLP, build_nlp
from .solve import OptimisationResult, nlp_parameters

#: NLP and impact-QP values at ``angle`` of an accepted point agree to this, J.
VALUE_AGREEMENT_J = 1e-6


@dataclasses.dataclass(frozen=True)
class SetMatch:
    """The point of an optimal set near a reference whose value at another angle is closest
    to a target.

    Attributes
    ----------
    q_rad
        Joint angles [RE, RS, FS, FE] of that point, rad, shape (4,).
    angle_rad
        Slope angle of the value, rad.
    value_J
        The indicator there at ``angle_rad``, through the impact QP, J.
    target_J
        The target value, J.
    relative_error
        ``value_J / target_J - 1``.
    largest_difference_rad
        Its largest joint difference from the reference, rad (at most the half-width).
    """

    q_rad: np.ndarray
    angle_rad: float
    value_J: float
    target_J: float
    relative_error: float
    largest_difference_rad: float


@functools.lru_cache(maxsize=16)
def _match_nlp(indicator: str, active: tuple[bool, bool], active_at: tuple[bool, bool], n_corners: int,
               convention: ImpactConvention) -> ConfigurationNLP:
    """The NLP of the module docstring, parameters ``[P; P_at; level; target]`` (``P`` of
    the optimisation's angle, ``P_at`` of the value's)."""
    optimal = build_nlp(indicator, active, n_corners, False, convention)
    at = build_nlp(indicator, active_at, n_corners, False, convention)
    q = ca.SX.sym("q", 4)
    P = ca.SX.sym("P", optimal.n_parameters)
    P_at = ca.SX.sym("P_at", at.n_parameters)
    level, target = ca.SX.sym("level"), ca.SX.sym("target")
    value, g = optimal.evaluate(q, P)
    value_at, g_at = at.evaluate(q, P_at)
    signs = [i for i, name in enumerate(at.constraint_names) if name.startswith("lcp_")]
    names = ("optimal_level", *optimal.constraint_names, *(f"at_{at.constraint_names[i]}" for i in signs))
    problem = {"x": q, "p": ca.vertcat(P, P_at, level, target), "f": (value_at / target - 1.0) ** 2,
               "value": value_at, "g": ca.vertcat(P[2] * value - level, g, *(g_at[i] for i in signs))}
    name = f"set_match_{indicator}_{int(active[0])}{int(active[1])}_{int(active_at[0])}{int(active_at[1])}"
    return ConfigurationNLP.of_problem(name, problem, names)


register_cache(_match_nlp.cache_clear)


def closest_value_on_set(platform: Platform, result: OptimisationResult, near: NearestOptimum,
                         half_width_rad: float, angle_rad: float, target_J: float,
                         tolerance_J: float = OPTIMAL_TOLERANCE_J) -> SetMatch:
    """The point of ``result``'s optimal set within ``half_width_rad`` of ``near``'s reference
    in every joint whose indicator at ``angle_rad`` is closest to ``target_J``.

    Parameters
    ----------
    platform
        The platform ``result`` was optimised for.
    result
        A verified optimum over the joint angles (:func:`optim.solve.optimise`).
    near
        The nearest optimum to the reference (:func:`optim.nearest.nearest_optimum`); it
        starts the search and fixes the active contacts at ``angle_rad``.
    half_width_rad
        Largest joint difference from the reference allowed, rad.
    angle_rad
        Slope angle of the value, rad.
    target_J
        Target value of the indicator at ``angle_rad``, J.
    tolerance_J
        How much worse than the optimum a point of the set may be, J.

    Raises
    ------
    InputError
        If the nearest optimum lies farther than ``half_width_rad`` from its reference
        (the box then holds no point of the set), or a number is out of range.
    SolveError
        If no verified point is found.
    """
    platform = require_platform(platform)
    if not (math.isfinite(half_width_rad) and half_width_rad > 0.0 and math.isfinite(target_J) and target_J > 0.0):
        raise InputError(f"half_width_rad is {half_width_rad:g} and target_J {target_J:g}; both must be positive")
    if near.largest_difference_rad > half_width_rad:
        raise InputError(f"the nearest optimum lies {math.degrees(near.largest_difference_rad):.3g} deg from the "
                         f"reference, beyond the half-width of {math.degrees(half_width_rad):.3g} deg")
    sense = 1.0 if result.objective == "max" else -1.0
    speed = result.indicators.speed_m_s
    active = tuple(name in result.indicators.active_contacts for name in GROUND_CONTACTS)
    contacts_at = evaluate(platform, near.q_rad, angle_rad, speed).active_contacts
    active_at = tuple(name in contacts_at for name in GROUND_CONTACTS)
    nlp = _match_nlp(result.indicator, active, active_at, len(platform.outline_m), platform.convention)
    params = np.concatenate([nlp_parameters(platform, result.angle_rad, speed, sense),
                             nlp_parameters(platform, angle_rad, speed, sense),
                             [sense * result.value_J - tolerance_J, target_J]])
    lower, upper = platform.joint_bounds_rad()
    lower = np.maximum(lower, near.reference_rad - half_width_rad)
    upper = np.minimum(upper, near.reference_rad + half_width_rad)
    best, status = None, "no solve"
    for x0 in (near.q_rad, np.clip(near.reference_rad, lower, upper)):
        run = nlp.solve(np.clip(x0, lower, upper), params, lower, upper)
        status = run.status
        if not run.success:
            continue
        nlp_value = float(np.ravel(nlp.values(run.x, params)[0])[0])
        match = _verified(platform, result, run.x, angle_rad, target_J, near.reference_rad, tolerance_J, nlp_value)
        if match is not None and (best is None or abs(match.relative_error) < abs(best.relative_error)):
            best = match
    if best is None:
        raise SolveError(f"no verified point of the optimal set within {math.degrees(half_width_rad):.3g} deg of the "
                         "reference", status=status)
    return best


def _verified(platform: Platform, result: OptimisationResult, q: np.ndarray, angle_rad: float, target_J: float,
              q_ref: np.ndarray, tolerance_J: float, nlp_value_J: float) -> SetMatch | None:
    """The match at ``q`` if it is optimal and feasible at the optimisation's angle and the
    impact QP at ``angle_rad`` gives the NLP's value (the same active contacts), else ``None``."""
    if checked_indicators(platform, result, q, tolerance_J) is None:
        return None
    value = getattr(evaluate(platform, q, angle_rad, result.indicators.speed_m_s), result.indicator)
    if not abs(value - nlp_value_J) <= VALUE_AGREEMENT_J:  # NaN fails too
        return None
    return SetMatch(q, float(angle_rad), float(value), float(target_J), float(value / target_J - 1.0),
                    float(np.max(np.abs(q - q_ref))))
