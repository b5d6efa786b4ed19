"""The configuration NLPs both solvers are given, one solve's outcome, the toolkit solve
from one start, and the one judge of both solvers' optima."""

from __future__ import annotations

import dataclasses
import math
import time
from typing import Sequence

import numpy as np

from admissible_energy.dynamics.errors import AdmissibleError, SolveError
from admissible_energy.dynamics.platform import Platform

#: Two optima agree when their T_a differ by at most this, J.
SAME_OPTIMUM_J = 1e-4
#: A baseline optimum counts when its constraint violation on Pinocchio points is at most this.
FEASIBLE_TOLERANCE = 1e-6


@dataclasses.dataclass(frozen=True)
class Problem:
    """A configuration NLP: maximise or minimise T_a at one slope angle.

    Attributes
    ----------
    objective
        ``"max"`` or ``"min"``.
    angle_deg
        Slope angle, deg.
    """

    objective: str
    angle_deg: float

    @property
    def name(self) -> str:
        return f"{self.objective} T_a at {self.angle_deg:g} deg"

    @property
    def sense(self) -> float:
        return 1.0 if self.objective == "max" else -1.0

    @property
    def angle_rad(self) -> float:
        return math.radians(self.angle_deg)


@dataclasses.dataclass(frozen=True)
class Outcome:
    """One solve from one start.

    Attributes
    ----------
    q
        Final joint angles, rad, shape (4,), or ``None`` if the solve failed.
    time_s
        Wall time of the solve, s.
    detail
        Solver status or failure reason.
    own_J
        T_a at ``q`` by the solver's own model, J (NaN where it has none): the order in
        which its solutions go to the judge, best first.
    """

    q: np.ndarray | None
    time_s: float
    detail: str
    own_J: float = math.nan


def toolkit_solve(platform: Platform, problem: Problem, starts: np.ndarray | None, jit: bool = False) -> Outcome:
    """The toolkit from one start (shape (4,)) or several (shape (k, 4)): one call of
    :func:`optim.solve.optimise` with exactly those starts; ``None``: as a user calls it,
    its grid search (``jit``: compiled SQP). The time includes the
    call's verification of its optimum."""
    from admissible_energy.optim.solve import optimise

    given = None if starts is None else np.atleast_2d(starts)
    t0 = time.perf_counter()
    try:
        result = optimise(platform, problem.objective, problem.angle_rad, "Ta", starts=given, jit=jit)
    except SolveError as exc:
        return Outcome(None, time.perf_counter() - t0, f"failed: {exc.status}")
    return Outcome(result.q_rad, time.perf_counter() - t0, f"{result.starts} starts, {result.solver}: {result.status}",
                   result.value_J)


def judged_value(platform: Platform, problem: Problem, q: np.ndarray | None) -> float:
    """T_a (J) at ``q`` by one judge for both solvers, NaN if ``q`` is missing, undefined
    or violates a constraint on the Pinocchio points: the re-evaluation the toolkit
    verifies its own optima with (:func:`optim.verification.reevaluate`, the impact LCP
    enumerated on the Pinocchio reference), so a peer's verification costs what the
    toolkit's does."""
    from admissible_energy.optim.verification import reevaluate

    if q is None:
        return math.nan
    try:
        again = reevaluate(platform, np.asarray(q, dtype=float), problem.angle_rad, platform.speed_m_s)
    except AdmissibleError:
        return math.nan
    feasible = min(again.constraints.values()) >= -FEASIBLE_TOLERANCE
    return again.indicators.Ta if feasible else math.nan


@dataclasses.dataclass(frozen=True)
class Verdict:
    """The judge's verification of one solver's solutions of one problem.

    Attributes
    ----------
    value_J
        T_a of the first solution the judge accepts, best first by the solver's own value
        (NaN if it accepts none), J.
    time_s
        Wall time of the verification (every solution judged until one passed), s.
    judged
        Solutions judged.
    """

    value_J: float
    time_s: float
    judged: int


def verify_best(platform: Platform, problem: Problem, outcomes: Sequence[Outcome]) -> Verdict:
    """Verify a peer's solutions as the toolkit verifies its own: best first by the
    solver's own T_a (outcomes without one last, in their order), each by the judge
    (:func:`judged_value`) until one passes; timed."""
    ranked = sorted((o for o in outcomes if o.q is not None),
                    key=lambda o: -problem.sense * o.own_J if math.isfinite(o.own_J) else math.inf)
    t0 = time.perf_counter()
    value, judged = math.nan, 0
    for outcome in ranked:
        judged += 1
        value = judged_value(platform, problem, outcome.q)
        if math.isfinite(value):
            break
    return Verdict(value, time.perf_counter() - t0, judged)


def best_value(values: Sequence[float], sense: float) -> float:
    """The best finite value (largest for ``sense`` 1, smallest for -1), NaN if none."""
    finite = [v for v in values if math.isfinite(v)]
    return max(finite, key=lambda v: sense * v) if finite else math.nan


def compare_optima(toolkit: float, baseline: float, sense: float) -> str:
    """``"same"``, ``"toolkit better by ..."`` or ``"baseline better by ..."`` (J)."""
    if not math.isfinite(toolkit) and not math.isfinite(baseline):
        return "neither found a feasible optimum"
    if not math.isfinite(baseline):
        return "toolkit better (baseline found no feasible optimum)"
    if not math.isfinite(toolkit):
        return "baseline better (toolkit found no verified optimum)"
    gain = sense * (toolkit - baseline)
    if abs(gain) <= SAME_OPTIMUM_J:
        return "same"
    return f"{'toolkit' if gain > 0 else 'baseline'} better by {abs(gain):.3g} J"
