"""The search over the link lengths behind :func:`optim.design.optimise_design`.

A :class:`DesignRequest` fixes what is searched; an :class:`Evaluator` gives the robust
value of a length pair (the verified optimum at every angle, computed once per pair and
warm-started from the best pairs' optima); :func:`search_single` tries the design NLP's
candidates at one angle, :func:`search_robust` a grid, the design NLPs' seeds and a
compass search for several angles.
"""

from __future__ import annotations

import dataclasses
from typing import Sequence

import numpy as np

from admissible_energy.dynamics.errors import SolveError
from admissible_energy.dynamics.platform import JOINTS, Platform
from admissible_energy.dynamics.symbolic_indicators import ACTIVE_SETS

from .link_lengths import with_link_lengths
from .nlp import build_nlp
from .solve import OptimisationResult, nlp_parameters, optimise
from .starts import box_starts, default_starts

#: Length pairs closer than this are the same design, m.
SAME_LENGTH_M = 1e-9
#: Design-NLP solutions with lengths closer than this are one candidate, m.
SAME_CANDIDATE_M = 1e-7
#: A move of the compass search must improve the robust value by more than this, J.
IMPROVEMENT_TOLERANCE_J = 1e-10


def robust_value(values: Sequence[float], objective: str, robust: str) -> float:
    """Values of one design on several terrains combined: their ``mean``, or the ``worst``
    (the least when maximising, the greatest when minimising), J."""
    values = np.asarray(values, dtype=float)
    if robust == "mean":
        return float(np.mean(values))
    return float(np.min(values) if objective == "max" else np.max(values))


@dataclasses.dataclass(frozen=True)
class DesignRequest:
    """Everything fixed during one design search."""

    platform: Platform
    angles: tuple[float, ...]
    objective: str
    indicator: str
    robust: str
    bounds: tuple[tuple[float, float], tuple[float, float]]
    n_starts: int

    @property
    def sense(self) -> float:
        return 1.0 if self.objective == "max" else -1.0

    def aggregate(self, values: Sequence[float]) -> float:
        """Robust value of per-angle values, J."""
        return robust_value(values, self.objective, self.robust)

    def inside(self, lengths: tuple[float, float]) -> bool:
        return all(lo <= x <= hi for x, (lo, hi) in zip(lengths, self.bounds))


@dataclasses.dataclass(frozen=True)
class Evaluation:
    """A design evaluated at every angle."""

    lengths: tuple[float, float]
    results: tuple[OptimisationResult, ...]
    robust_value: float

    @property
    def point(self) -> tuple[float, float]:
        """The design, as :func:`compass` reads it."""
        return self.lengths


class Evaluator:
    """Robust values of length pairs, computed once each, with warm starts per angle."""

    def __init__(self, request: DesignRequest) -> None:
        self.request = request
        self.cache: dict[tuple[int, int], Evaluation | None] = {}
        self.warm: list[list[np.ndarray]] = [[] for _ in request.angles]
        self.best: Evaluation | None = None

    def __call__(self, lengths: tuple[float, float], warm: Sequence[np.ndarray | None] = ()) -> Evaluation | None:
        key = (round(lengths[0] / SAME_LENGTH_M), round(lengths[1] / SAME_LENGTH_M))
        if key in self.cache:
            return self.cache[key]
        req = self.request
        platform = with_link_lengths(req.platform, *lengths)
        results = []
        for k, angle in enumerate(req.angles):
            extra = [w for w in (warm[k] if k < len(warm) else None, *self.warm[k][-1:]) if w is not None]
            starts = np.vstack([default_starts(platform, req.n_starts), *extra])
            try:
                result = optimise(platform, req.objective, angle, req.indicator, starts=starts)
            except SolveError:
                self.cache[key] = None
                return None
            results.append(dataclasses.replace(result, lengths_m=lengths))
        evaluation = Evaluation(lengths, tuple(results), req.aggregate([r.value_J for r in results]))
        self.cache[key] = evaluation
        if self.best is None or req.sense * evaluation.robust_value > req.sense * self.best.robust_value:
            self.best = evaluation
            for k, r in enumerate(results):
                self.warm[k].append(r.q_rad)
        return evaluation


def design_starts(platform: Platform, bounds: tuple[tuple[float, float], tuple[float, float]],
                  n_starts: int) -> np.ndarray:
    """Deterministic starts over ``(q, L)``: the midpoint, then Halton points (joint angles
    in the central 80 % of their limits, lengths over their bounds). Shape (n_starts, 6)."""
    lo = np.array([platform.joint_limits_rad[j][0] for j in JOINTS] + [b[0] for b in bounds])
    hi = np.array([platform.joint_limits_rad[j][1] for j in JOINTS] + [b[1] for b in bounds])
    return box_starts(lo, hi, n_starts, central=[True] * len(JOINTS) + [False, False])


@dataclasses.dataclass(frozen=True)
class NLPCandidate:
    value: float
    q: np.ndarray
    lengths: tuple[float, float]


def design_candidates(request: DesignRequest, angle: float, warm: Sequence[np.ndarray]) -> list[NLPCandidate]:
    """Successful design-NLP solves at one angle, best first (unverified)."""
    platform = request.platform
    lbx = [platform.joint_limits_rad[j][0] for j in JOINTS] + [b[0] for b in request.bounds]
    ubx = [platform.joint_limits_rad[j][1] for j in JOINTS] + [b[1] for b in request.bounds]
    P = nlp_parameters(platform, angle, platform.speed_m_s, request.sense)
    starts = np.vstack([*warm, design_starts(platform, request.bounds, request.n_starts)])
    out: list[NLPCandidate] = []
    for active in ACTIVE_SETS:
        nlp = build_nlp(request.indicator, active, len(platform.outline_m), True, platform.convention)
        for x0 in starts:
            run = nlp.solve(np.clip(x0, lbx, ubx), P, np.asarray(lbx), np.asarray(ubx))
            if not run.success:
                continue
            value, _ = nlp.values(run.x, P)
            out.append(NLPCandidate(float(value[0]), run.x[:4], (float(run.x[4]), float(run.x[5]))))
    out.sort(key=lambda c: -request.sense * c.value)
    distinct: list[NLPCandidate] = []
    for cand in out:
        if not any(np.allclose(cand.lengths, d.lengths, rtol=0.0, atol=SAME_CANDIDATE_M) for d in distinct):
            distinct.append(cand)
    return distinct


def search_single(request: DesignRequest, evaluator: Evaluator) -> None:
    """Design NLP at the single angle; candidates verified in order of NLP value."""
    warm = []
    if evaluator.best is not None:
        warm.append(np.r_[evaluator.best.results[0].q_rad, evaluator.best.lengths])
    for cand in design_candidates(request, request.angles[0], warm):
        best = evaluator.best
        if best is not None and request.sense * (cand.value - best.robust_value) <= IMPROVEMENT_TOLERANCE_J:
            break
        evaluator(cand.lengths, [cand.q])


def search_robust(request: DesignRequest, evaluator: Evaluator, grid: int, length_tol_m: float) -> None:
    """Grid and seeds over the lengths, then a compass search from the best point."""
    (u_lo, u_hi), (l_lo, l_hi) = request.bounds
    for upper in np.linspace(u_lo, u_hi, grid):
        for lower in np.linspace(l_lo, l_hi, grid):
            evaluator((float(upper), float(lower)))
    for k, angle in enumerate(request.angles):
        candidates = design_candidates(request, angle, [])
        if candidates:
            warm = [None] * len(request.angles)
            warm[k] = candidates[0].q
            evaluator(candidates[0].lengths, warm)
    if evaluator.best is None:
        return
    step = np.array([(u_hi - u_lo), (l_hi - l_lo)]) / (grid - 1) / 2.0
    compass(request.sense, request.bounds, evaluator, step, length_tol_m)


def compass(sense: float, bounds: Sequence[tuple[float, float]], evaluator, step: np.ndarray,
            tolerance: float | np.ndarray) -> None:
    """Compass search on the robust value within ``bounds``, from the incumbent.

    Shared by every design search: ``evaluator(point)`` returns an evaluation with
    ``point`` and ``robust_value`` (or ``None`` where the design has no verified optimum)
    and keeps the best in ``evaluator.best``; ``sense`` is +1 when maximising, -1 when
    minimising. Each axis moves by its ``step`` both ways; a sweep of the axes that
    improves nothing halves the steps, until every step is below ``tolerance`` (a number,
    or one per axis, in the axes' units).
    """
    lo = np.array([b[0] for b in bounds])
    hi = np.array([b[1] for b in bounds])
    while np.any(step >= tolerance):
        centre = evaluator.best
        here = np.array(centre.point)
        moved = False
        for axis in range(len(here)):
            for sign in (1.0, -1.0):
                trial = here.copy()
                trial[axis] = np.clip(trial[axis] + sign * step[axis], lo[axis], hi[axis])
                if np.allclose(trial, here, rtol=0.0, atol=SAME_LENGTH_M):
                    continue
                ev = evaluator(tuple(float(t) for t in trial))
                gain = None if ev is None else sense * (ev.robust_value - centre.robust_value)
                if gain is not None and gain > IMPROVEMENT_TOLERANCE_J:
                    moved = True
        if not moved:
            step = step / 2.0
