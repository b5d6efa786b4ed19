"""Link-length design: the planar platform's upper and lower link lengths with the joint angles.

The planar instance of the design search (:mod:`optim.design`): the design parameters
are ``upper`` and ``lower``, the link lengths both limbs share (each link keeps its mass
and inertia, its centre of mass its fractional position along the link, as
:func:`optim.nlp.design_parameters`); the terrains are slope angles. The value of a
design ``L = (upper, lower)`` at an angle is the verified optimum of
:func:`optim.solve.optimise` over the joint angles on :func:`with_link_lengths` — the same
multistart, per-active-set exactness and independent verification (Pinocchio
constraints, impact-QP indicator) as any configuration optimum.

- Several angles, robust value ``worst`` or ``mean``: :func:`optim.design.search_design`
  (grid, compass), seeded also with each angle's design-NLP optimum.
- One angle: the robust value is that angle's optimum, smooth within an active set, so
  the configuration NLP of each active set takes ``L`` as two more decision variables
  (:func:`optim.nlp.build_nlp` with ``design=True``; SQP or IPOPT, exact derivatives),
  polished from the best distinct feasible points of a grid over ``(q, L)`` screened in one
  mapped call (:func:`optim.screening.design_screened`), as the configuration search
  screens its joint grid; candidate lengths, tried in order of their NLP value, are
  re-optimised and verified through :func:`optim.solve.optimise` (warm-started at the
  NLP's joint angles).

In both cases the platform's own lengths (the baseline) are a candidate when both limbs
share them and they lie within the bounds, so a design is never reported worse than the
baseline it is compared with.
"""

from __future__ import annotations

import dataclasses
import math
import time
from typing import Any, Sequence

import numpy as np

from admissible_energy.dynamics.errors import InputError, SolveError
from admissible_energy.dynamics.indicators import as_number
from admissible_energy.dynamics.parameters import LENGTH_RANGE_M
from admissible_energy.dynamics.plausibility import check_angle
from admissible_energy.dynamics.platform import JOINTS, Platform, require_platform
from admissible_energy.dynamics.symbolic_indicators import ACTIVE_SETS

from .design import (IMPROVEMENT_TOLERANCE_J, SAME_DESIGN, DesignEvaluation, DesignEvaluator, DesignResult,
                     check_robust, design_result, search_design)
from .link_lengths import own_link_lengths, with_link_lengths
from .nlp import SOLVERS, build_nlp, sign_function
from .polish import RETRY_POINTS, solve_from
from .problems import MAX_STARTS
from .screening import design_screened
from .solve import OptimisationResult, check_objective, nlp_parameters, optimise
from .starts import default_starts

__all__ = ["DesignResult", "LOWER_BOUNDS_M", "MAX_DESIGN_GRID", "NAMES", "UPPER_BOUNDS_M", "optimise_design",
           "own_link_lengths", "with_link_lengths"]

#: The design parameters: the upper and lower link lengths both limbs share, m.
NAMES = ("upper", "lower")
#: Most grid points per link-length axis of a design over several angles.
MAX_DESIGN_GRID = 50
#: Default bounds of the upper and lower link lengths, m.
UPPER_BOUNDS_M = (0.057, 0.109)
LOWER_BOUNDS_M = (0.057, 0.150)
#: Design-NLP solutions with lengths closer than this are one candidate, m.
SAME_CANDIDATE_M = 1e-7
#: Best distinct feasible points of the design grid polished by the design NLP.
DESIGN_POLISHES = 6


@dataclasses.dataclass(frozen=True)
class DesignRequest:
    """Everything fixed during one link-length design search (angles in rad, bounds in m)."""

    platform: Platform
    angles: tuple[float, ...]
    objective: str
    indicator: str
    robust: str
    bounds: tuple[tuple[float, float], tuple[float, float]]
    n_starts: int | None

    @property
    def sense(self) -> float:
        return 1.0 if self.objective == "max" else -1.0

    def inside(self, lengths: tuple[float, float]) -> bool:
        return all(lo <= x <= hi for x, (lo, hi) in zip(lengths, self.bounds))


def optimise_design(
    platform: Platform,
    angles_rad: Sequence[float],
    objective: str = "max",
    indicator: str = "Ta",
    robust: str = "worst",
    upper_bounds_m: tuple[float, float] = UPPER_BOUNDS_M,
    lower_bounds_m: tuple[float, float] = LOWER_BOUNDS_M,
    n_starts: int | None = None,
    grid: int = 5,
    length_tol_m: float = 1e-4,
) -> DesignResult:
    """Best shared upper and lower link lengths and joint angles for one or several slopes.

    The planar instance of :func:`optim.design.search_design` (one angle: the design NLP).

    Parameters
    ----------
    platform
        The planar vehicle (the baseline design is the link lengths it describes).
    angles_rad
        Slope angles, rad, each in (0, pi/2); at least one.
    objective
        ``"max"`` or ``"min"``.
    indicator
        ``"Ta"``, ``"Ta_com"`` or ``"Ta_ul"``.
    robust
        ``"worst"`` or ``"mean"``: how several angles combine (see :class:`optim.design.DesignResult`).
    upper_bounds_m, lower_bounds_m
        ``(min, max)`` of the upper and lower link lengths, m.
    n_starts
        ``None`` (default): every configuration optimisation (the baseline, each candidate
        design at each angle) is :func:`optim.solve.optimise`'s grid search; a number: its
        multistart of that many deterministic starts, with the warm starts (the design NLP's
        joint angles, the incumbent's). The design NLP starts from the design grid's best
        points either way.
    grid
        Points per length axis of the initial grid (several angles only).
    length_tol_m
        Final step of the compass search (several angles only), m.

    Returns
    -------
    DesignResult
        ``names`` :data:`NAMES`, ``values`` the lengths (also ``lengths_m``), ``terrains`` ``None``.

    Raises
    ------
    InputError
        For an invalid request.
    SolveError
        When no length pair within the bounds has a verified optimum at every angle.
    """
    request = _check_request(platform, angles_rad, objective, indicator, robust,
                             (upper_bounds_m, lower_bounds_m), n_starts, grid, length_tol_m)
    t0 = time.perf_counter()
    baseline = _baseline(request)
    evaluator = DesignEvaluator(lambda point, hint, best: _optima(request, point, hint, best), objective, robust,
                                np.full(len(NAMES), SAME_DESIGN))
    own = own_link_lengths(platform)
    if own is not None and request.inside(own):
        evaluator(own, [r.q_rad if r is not None else None for r in baseline])
    if len(request.angles) == 1:
        method = "design-nlp"
        _search_single(request, evaluator)
    else:
        method = "grid+compass"
        search_design(evaluator, request.bounds, grid, length_tol_m, seeds=lambda: _seed(request, evaluator))
    if evaluator.best is None:
        raise SolveError(
            f"no link lengths within upper {request.bounds[0]} m, lower {request.bounds[1]} m have a verified "
            f"{objective}imum of {indicator} at every angle", status="Infeasible_Problem_Detected")
    p = request.platform.parameters
    own_values = own if own is not None else (p["rear.upper.length_m"], p["rear.lower.length_m"])
    return design_result(evaluator, indicator, NAMES, request.bounds, own_values, baseline, method,
                         time.perf_counter() - t0, request.angles)


def _check_request(platform: Platform, angles_rad: Sequence[float], objective: str, indicator: str, robust: str,
                   bounds: tuple[tuple[float, float], tuple[float, float]], n_starts: int | None, grid: int,
                   length_tol_m: float) -> DesignRequest:
    platform = require_platform(platform)
    try:
        angles = tuple(float(a) for a in np.atleast_1d(np.asarray(angles_rad, dtype=float)))
    except (TypeError, ValueError):
        raise InputError(f"obstacle angles must be numbers of rad, got {angles_rad!r}") from None
    if not angles:
        raise InputError("design needs at least one obstacle angle")
    for a in angles:
        check_angle(a)
    check_objective(objective, indicator)
    check_robust(robust)
    bounds = tuple(_length_bounds(name, pair) for name, pair in zip(NAMES, bounds))
    for name, (lo, hi) in zip(NAMES, bounds):
        if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 < lo <= hi):
            raise InputError(f"{name} link bounds are ({lo:g}, {hi:g}) m; they must satisfy 0 < min <= max")
        if not (LENGTH_RANGE_M[0] <= lo and hi <= LENGTH_RANGE_M[1]):
            raise InputError(f"{name} link bounds are ({lo:g}, {hi:g}) m; link lengths must lie in "
                             f"[{LENGTH_RANGE_M[0]:g}, {LENGTH_RANGE_M[1]:g}] m")
    if n_starts is not None and not (isinstance(n_starts, (int, np.integer)) and not isinstance(n_starts, bool)
                                     and 1 <= n_starts <= MAX_STARTS):
        raise InputError(f"number of starts is {n_starts!r}; it must be a whole number from 1 to {MAX_STARTS} "
                         "(or None: the grid search)")
    if not (isinstance(grid, (int, np.integer)) and not isinstance(grid, bool) and 2 <= grid <= MAX_DESIGN_GRID):
        raise InputError(f"design grid is {grid!r} points per axis; it must be a whole number from 2 to "
                         f"{MAX_DESIGN_GRID}")
    length_tol_m = as_number("length tolerance", length_tol_m)
    if not (math.isfinite(length_tol_m) and length_tol_m > 0.0):
        raise InputError(f"length tolerance is {length_tol_m:g} m; it must be positive")
    return DesignRequest(platform, angles, objective, indicator, robust, bounds,
                         None if n_starts is None else int(n_starts))


def _length_bounds(name: str, pair: object) -> tuple[float, float]:
    """``(min, max)`` link-length bounds as two floats, or an :class:`InputError`."""
    if not (isinstance(pair, (tuple, list)) and len(pair) == 2):
        raise InputError(f"{name} link bounds must be a pair (min, max) of lengths in m, got {str(pair)[:40]!r}")
    return as_number(f"{name} link bound", pair[0]), as_number(f"{name} link bound", pair[1])


def _baseline(request: DesignRequest) -> list[OptimisationResult | None]:
    """Verified optimum at each angle on the platform as described (``None`` where none)."""
    out: list[OptimisationResult | None] = []
    for angle in request.angles:
        try:
            out.append(optimise(request.platform, request.objective, angle, request.indicator,
                                n_starts=request.n_starts))
        except SolveError:
            out.append(None)
    return out


def _optima(request: DesignRequest, lengths: tuple[float, ...], hint: Sequence[np.ndarray | None] | None,
            best: DesignEvaluation | None) -> list[OptimisationResult] | None:
    """Verified optimum at every angle with these lengths (``None`` at the first angle with none).

    Without a number of starts, each angle's optimum is the grid search's; with one, the
    multistart's from the default starts, the ``hint`` for that angle and the incumbent's
    joint angles there (warm starts: a nearby design's optimum is often near)."""
    platform = with_link_lengths(request.platform, *lengths)
    results = []
    for k, angle in enumerate(request.angles):
        starts = None if request.n_starts is None else _warm_starts(request, platform, k, hint, best)
        try:
            result = optimise(platform, request.objective, angle, request.indicator, starts=starts)
        except SolveError:
            return None
        results.append(dataclasses.replace(result, lengths_m=lengths))
    return results


def _warm_starts(request: DesignRequest, platform: Platform, k: int, hint: Sequence[np.ndarray | None] | None,
                 best: DesignEvaluation | None) -> np.ndarray:
    """The multistart's starts at angle ``k``: the default ones, the ``hint`` and the incumbent's joint angles."""
    warm = (hint[k] if hint is not None and k < len(hint) else None, best.results[k].q_rad if best is not None else None)
    return np.vstack([default_starts(platform, request.n_starts), *(w for w in warm if w is not None)])


@dataclasses.dataclass(frozen=True)
class NLPCandidate:
    """A design-NLP solution (unverified): its value (J), joint angles (rad) and lengths (m)."""

    value: float
    q: np.ndarray
    lengths: tuple[float, float]


def design_candidates(request: DesignRequest, angle: float, warm: Sequence[np.ndarray]) -> list[NLPCandidate]:
    """Successful design-NLP solves at one angle, best first, one per distinct length pair
    (unverified): from each ``warm`` start and the :data:`DESIGN_POLISHES` best distinct
    feasible points of the design grid (:func:`optim.screening.design_screened`: joints and
    lengths in one mapped call), each polished by the design NLP of the contact set
    consistent there and continued into a neighbouring set where it reaches that set's
    boundary (:func:`optim.polish.solve_from`)."""
    platform = request.platform
    lbx = np.array([platform.joint_limits_rad[j][0] for j in JOINTS] + [b[0] for b in request.bounds])
    ubx = np.array([platform.joint_limits_rad[j][1] for j in JOINTS] + [b[1] for b in request.bounds])
    P = nlp_parameters(platform, angle, platform.speed_m_s, request.sense)
    n_corners = len(platform.outline_m)
    nlps = {a: build_nlp(request.indicator, a, n_corners, True, platform.convention) for a in ACTIVE_SETS}
    signs = sign_function(n_corners, True, platform.convention)
    points, point_signs = design_screened(platform, P, request.sense, request.indicator, request.bounds,
                                          DESIGN_POLISHES, RETRY_POINTS)
    starts = [np.clip(w, lbx, ubx) for w in warm] + list(points[:DESIGN_POLISHES])
    given = [None] * len(warm) + list(point_signs[:DESIGN_POLISHES])
    reserve, seen, reasons = list(points[DESIGN_POLISHES:]), set(), []
    out: list[NLPCandidate] = []
    for index, (x0, smallest) in enumerate(zip(starts, given)):
        for sol in solve_from(nlps, x0, P, (lbx, ubx), index, reasons, SOLVERS, signs, seen, reserve,
                              start_signs=smallest):
            out.append(NLPCandidate(sol.value, sol.q[:4], (float(sol.q[4]), float(sol.q[5]))))
    out.sort(key=lambda c: -request.sense * c.value)
    distinct: list[NLPCandidate] = []
    for cand in out:
        if not any(np.allclose(cand.lengths, d.lengths, rtol=0.0, atol=SAME_CANDIDATE_M) for d in distinct):
            distinct.append(cand)
    return distinct


def _search_single(request: DesignRequest, evaluator: DesignEvaluator) -> None:
    """Design NLP at the single angle; candidates verified in order of NLP value until
    none can beat the incumbent."""
    warm = []
    if evaluator.best is not None:
        warm.append(np.r_[evaluator.best.results[0].q_rad, evaluator.best.point])
    for cand in design_candidates(request, request.angles[0], warm):
        best = evaluator.best
        if best is not None and request.sense * (cand.value - best.robust_value) <= IMPROVEMENT_TOLERANCE_J:
            break
        evaluator(cand.lengths, [cand.q])


def _seed(request: DesignRequest, evaluator: DesignEvaluator) -> None:
    """Each angle's best design-NLP lengths, warm-started there at its joint angles."""
    for k, angle in enumerate(request.angles):
        candidates = design_candidates(request, angle, [])
        if candidates:
            hint: list[Any] = [None] * len(request.angles)
            hint[k] = candidates[0].q
            evaluator(candidates[0].lengths, hint)
