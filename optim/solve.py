"""Solve configuration NLPs and verify the optimum independently.

By default the search is the screening grid's (:mod:`optim.search`): its best distinct
feasible points are polished until two agree. With a number of starts or explicit starts,
from each start (deterministic, screened or given) the smooth NLP (:mod:`optim.nlp`; SQP, IPOPT where the
SQP does not converge; before it, the SQP from the next screened grid point in reserve)
of the active contact set that is consistent at the start is solved. Where the solution reaches the
boundary of that set (an LCP sign condition binds), the neighbouring set is solved from
there, so an optimum that lies across a change of active set is still found. A solution
counts only if it passes verification that does not reuse the NLP: the constraints are
re-evaluated on the Pinocchio reference kinematics (maximum violation at most
``VIOLATION_TOLERANCE``), the indicator is re-evaluated on the reference's mass matrix
and contact rows (:func:`optim.verification.reevaluate`: the impact LCP, solved by
enumerating its active sets, in compiled C or numpy), and that evaluation's active set
must give the same value. Solutions are verified best first; the first that passes is
the optimum. If none passes, :class:`dynamics.errors.SolveError` reports why.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import time
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from admissible_energy.constraints.families import margins
from admissible_energy.dynamics.errors import AdmissibleError, InputError, SolveError
from admissible_energy.dynamics.indicators import Indicators, as_number
from admissible_energy.dynamics.jit import jit_available
from admissible_energy.dynamics.platform import Platform, require_platform
from admissible_energy.dynamics.plausibility import check_angle, check_speed
from admissible_energy.dynamics.symbolic_indicators import ACTIVE_SETS, active_set_name

from .feasibility import VIOLATION_TOLERANCE, reference_constraints  # noqa: F401 (imported from here)
from .nlp import SOLVERS, build_nlp, nlp_parameter_layout, sign_function
from .polish import BINDING_TOLERANCE, RETRY_POINTS, SAME_POINT_DECIMALS
from .polish import Solution as _Solution
from .polish import consistent_sets as _consistent_sets
from .polish import neighbours as _neighbours
from .polish import solve_from as _solve_from
from .problems import DEFAULT_STARTS, INDICATORS, MAX_STARTS, OBJECTIVES
from .screening import SCREENED_STARTS, screened_starts
from .search import DEFAULT_SEARCH, SearchSettings, grid_search
from .starts import check_starts, default_starts
from .verification import reevaluate, verifier

if TYPE_CHECKING:
    from admissible_energy.dynamics.buffered import BufferedFunction

#: NLP and impact-QP values of a verified optimum agree to this, J.
VALUE_TOLERANCE = 1e-6
#: Candidates closer than this to the best value (J) count as ties.
TIE_TOLERANCE_J = 1e-8


@dataclasses.dataclass(frozen=True)
class OptimisationResult:
    """A verified optimum of a configuration NLP.

    Attributes
    ----------
    objective
        ``"max"`` or ``"min"``.
    indicator
        Optimised indicator: ``"Ta"``, ``"Ta_com"`` or ``"Ta_ul"``.
    angle_rad
        Slope angle, rad.
    q_rad
        Optimal joint angles [RE, RS, FS, FE], rad, shape (4,).
    lengths_m
        Optimal (upper, lower) link lengths in design mode, else ``None``.
    value_J
        Indicator at the optimum, re-evaluated through the impact LCP (enumeration), J.
    indicators
        Every indicator at the optimum (re-evaluated).
    status
        Solver status of the winning solve (``"Solve_Succeeded"``).
    solver
        The solver of the winning solve: ``"sqpmethod"``, or ``"ipopt"`` where the SQP
        did not converge from that start.
    max_violation
        Largest constraint violation on the reference kinematics (0 if none), m or rad.
    binding_constraints
        Constraints with no more than ``BINDING_TOLERANCE`` slack.
    solve_time_s
        Wall time of all solves, s.
    starts
        Number of starts (each solved for every candidate active set).
    candidates
        Number of verified candidates among all solves.
    rejected
        Why the better candidates were rejected by the verification, best first (empty
        when the best solve passed).
    searched
        Whether the optimum came from the grid search (:mod:`optim.search`; ``starts`` is
        then the number of grid points polished) rather than a multistart.
    verification
        How the impact LCP of the verification was enumerated
        (:func:`optim.verification.verifier`): every contact set in compiled C, or numpy
        and why (no compiler, ``ADMISSIBLE_JIT`` off).
    """

    objective: str
    indicator: str
    angle_rad: float
    q_rad: np.ndarray
    lengths_m: tuple[float, float] | None
    value_J: float
    indicators: Indicators
    status: str
    solver: str
    max_violation: float
    binding_constraints: tuple[str, ...]
    solve_time_s: float
    starts: int
    candidates: int
    rejected: tuple[str, ...] = ()
    searched: bool = False
    verification: str = ""


def nlp_parameters(platform: Platform, angle_rad: float, speed_m_s: float, sense: float) -> np.ndarray:
    """Numeric NLP parameter vector ``P`` (see :func:`optim.nlp.nlp_parameter_layout`)."""
    layout = nlp_parameter_layout(len(platform.outline_m))
    P = np.zeros(layout["outline"].stop)
    P[layout["theta"]] = angle_rad
    P[layout["speed"]] = speed_m_s
    P[layout["sense"]] = sense
    P[layout["p"]] = platform.vector()
    kept = margins(platform)
    P[layout["stability_m"]] = kept["stability"]
    P[layout["collision_m"]] = kept["terrain clearance"]
    P[layout["outline"]] = platform.outline_m.ravel()
    return P


@dataclasses.dataclass(frozen=True)
class _Candidate:
    q: np.ndarray
    value: float
    indicators: Indicators
    violation: float
    binding: tuple[str, ...]


def _verify(platform: Platform, q: np.ndarray, angle_rad: float, speed: float, indicator: str,
            nlp_value: float, nlp_g: np.ndarray, names: Sequence[str], method: str | None = None) -> _Candidate | str:
    """Independent re-evaluation of an NLP solution (:func:`optim.verification.reevaluate`
    by ``method``); a reason string if it fails."""
    try:
        again = reevaluate(platform, q, angle_rad, speed, method)
    except AdmissibleError as exc:
        return f"re-evaluation failed: {exc}"
    ind, cons = again.indicators, again.constraints
    violation = max(0.0, -min(cons.values()))
    if violation > VIOLATION_TOLERANCE:
        worst = min(cons, key=cons.get)
        return f"constraint {worst} violated by {violation:.3g} on the reference kinematics"
    value = getattr(ind, indicator)
    if not abs(value - nlp_value) <= VALUE_TOLERANCE * max(1.0, abs(value)):  # NaN fails too
        return f"impact LCP gives {indicator} = {value:.9f} J, NLP {nlp_value:.9f} J: active set inconsistent"
    slack = dict(cons)
    slack.update({n: float(v) for n, v in zip(names, nlp_g) if n.startswith("lcp_")})
    binding = tuple(sorted(n for n, v in slack.items() if v <= BINDING_TOLERANCE))
    return _Candidate(q, value, ind, violation, binding)


def check_objective(objective: str, indicator: str) -> None:
    """Validate the objective and indicator names; raise :class:`InputError` naming the bad one."""
    if objective not in OBJECTIVES:
        raise InputError(f"objective is {objective!r}; allowed: {', '.join(OBJECTIVES)}")
    if indicator not in INDICATORS:
        raise InputError(f"indicator is {indicator!r}; allowed: {', '.join(INDICATORS)}")


def check_solvers(solvers: Sequence[str]) -> tuple[str, ...]:
    """The solver names as a tuple, or an :class:`InputError` naming the unknown one."""
    if not isinstance(solvers, (str, list, tuple)):
        raise InputError(f"solvers must be names of solvers, got {type(solvers).__name__}; allowed: {', '.join(SOLVERS)}")
    names = (solvers,) if isinstance(solvers, str) else tuple(solvers)
    if not names:
        raise InputError(f"solvers is empty; allowed: {', '.join(SOLVERS)} (tried in the order given)")
    for name in names:
        if name not in SOLVERS:
            raise InputError(f"solver is {name!r}; allowed: {', '.join(SOLVERS)}")
    return names


def check_problem(platform: Platform, objective: str, indicator: str, angle_rad: float, speed_m_s: float) -> None:
    """Validate the optimisation request; raise :class:`InputError` naming the bad value."""
    check_objective(objective, indicator)
    check_angle(angle_rad)
    check_speed(speed_m_s)


def optimise(
    platform: Platform,
    objective: str,
    angle_rad: float,
    indicator: str = "Ta",
    speed_m_s: float | None = None,
    n_starts: int | None = None,
    starts: np.ndarray | None = None,
    screen: bool = True,
    solvers: Sequence[str] = SOLVERS,
    jit: bool = False,
    search: SearchSettings = DEFAULT_SEARCH,
) -> OptimisationResult:
    """Maximise or minimise an indicator over the joint angles at one slope angle.

    Without ``starts`` or ``n_starts`` (the default), the search is the screening grid's:
    the indicator and the terrain constraints on a joint grid in one mapped call, then its
    best distinct feasible points polished by the active-set NLPs until two agree
    (:func:`optim.search.grid_search`). With ``n_starts``, ``n_starts`` deterministic starts
    and the grid's best points are all solved (the multistart); with ``starts``, exactly those.

    Parameters
    ----------
    platform
        Vehicle description (joint limits, margins, parameters).
    objective
        ``"max"`` or ``"min"``.
    angle_rad
        Slope angle, rad.
    indicator
        ``"Ta"``, ``"Ta_com"`` or ``"Ta_ul"``.
    speed_m_s
        Approach speed, m/s (default: the platform's).
    n_starts
        Number of deterministic starts of the multistart (ignored when ``starts`` is
        given); ``None`` (default): the grid search, or :data:`optim.problems.DEFAULT_STARTS`
        deterministic starts when ``screen`` is off or the grid has no feasible point.
    starts
        Explicit starts, shape (k, 4), rad; they replace the search and the deterministic starts.
    screen
        Search the screening grid (default) or, in the multistart, add its best feasible
        points as starts (:func:`optim.screening.screened_starts`); the next best are kept
        in reserve, each a retry of the SQP where it fails from a start, before IPOPT.
    solvers
        NLP solvers tried in turn from each start (:data:`optim.nlp.SOLVERS`: the SQP,
        then IPOPT); ``("ipopt",)`` solves with IPOPT alone, for comparison.
    jit
        Compile the SQP's functions and the screening grid's with the system C compiler
        (about 2 s per active set; the code is cached on disk, :mod:`dynamics.jit`, so
        the compile is paid once per machine); each SQP solve is then about four times
        faster.
    search
        Size of the grid search (grid points per joint, most polishes, polishes that
        must agree).

    Raises
    ------
    InputError
        For an invalid request.
    SolveError
        When no start yields a verified feasible optimum; ``status`` is the last solver status.
    """
    platform = require_platform(platform)
    speed = platform.speed_m_s if speed_m_s is None else as_number("speed", speed_m_s)
    angle_rad = as_number("obstacle angle", angle_rad)
    check_problem(platform, objective, indicator, angle_rad, speed)
    solvers = check_solvers(solvers)
    if starts is None and n_starts is not None and not (
            isinstance(n_starts, (int, np.integer)) and not isinstance(n_starts, bool) and 1 <= n_starts <= MAX_STARTS):
        raise InputError(f"number of starts is {n_starts!r}; it must be a whole number from 1 to {MAX_STARTS}")
    if not isinstance(search, SearchSettings):
        raise InputError(f"search is {type(search).__name__}; it must be an optim.search.SearchSettings")
    sense = 1.0 if objective == "max" else -1.0
    missing = jit_available() if jit else ""
    if missing:
        raise InputError(f"jit=True needs a C compiler: {missing}")
    P = nlp_parameters(platform, angle_rad, speed, sense)
    problem = _Problem(platform, angle_rad, speed, indicator, sense, P, solvers, bool(jit))
    t0 = time.perf_counter()
    if starts is None and n_starts is None and screen:
        reasons: list[str] = []
        solutions, polished = grid_search(platform, problem.nlps, P, sense, indicator, problem.bounds, solvers,
                                          problem.signs, reasons, bool(jit), search)
        verdict = _verified(problem, solutions)
        if verdict[0] is not None:
            return dataclasses.replace(_result(problem, objective, verdict, solutions, polished,
                                               time.perf_counter() - t0), searched=True)
        # Nothing verified from the grid (or no feasible grid point): the full multistart.
    if starts is None:
        n = DEFAULT_STARTS if n_starts is None else int(n_starts)
        screened = (screened_starts(platform, P, sense, indicator, jit=bool(jit), reserve=RETRY_POINTS) if screen
                    else np.zeros((0, 4)))
        reserve = list(screened[SCREENED_STARTS:])
        starts = np.vstack([default_starts(platform, n), screened[:SCREENED_STARTS]])
    else:
        starts, reserve = check_starts(starts), []
    solutions, reasons = [], []
    seen = set()
    for index, x0 in enumerate(starts):
        solutions += _solve_from(problem.nlps, np.clip(x0, *problem.bounds), P, problem.bounds, index, reasons,
                                 solvers, problem.signs, seen, reserve)
    best, solved, rejected = _verified(problem, solutions)
    reasons += rejected
    if best is None:
        last = reasons[-1] if reasons else "no solve"
        if rejected:
            raise SolveError(
                f"no verified feasible {objective}imum of {indicator} at {math.degrees(angle_rad):g} deg: all "
                f"{len(rejected)} converged solves failed verification; last: {last}", status="Verification_Failed")
        raise SolveError(
            f"no verified feasible {objective}imum of {indicator} at {math.degrees(angle_rad):g} deg "
            f"from {len(starts)} starts; last: {last}",
            status=_summarise(reasons),
        )
    return _result(problem, objective, (best, solved, rejected), solutions, len(starts), time.perf_counter() - t0)


@functools.lru_cache(maxsize=32)
def _nlps(indicator: str, n_corners: int, convention, jit: bool) -> dict:
    """The NLP of every active set (one dict per problem kind, not one per call)."""
    return {a: build_nlp(indicator, a, n_corners, False, convention, jit) for a in ACTIVE_SETS}


class _Problem:
    """What one optimisation's solves and verifications share."""

    def __init__(self, platform: Platform, angle_rad: float, speed: float, indicator: str, sense: float,
                 P: np.ndarray, solvers: tuple[str, ...], jit: bool) -> None:
        self.platform, self.angle_rad, self.speed, self.indicator = platform, angle_rad, speed, indicator
        self.sense, self.P, self.solvers = sense, P, solvers
        n_corners = len(platform.outline_m)
        self.nlps = _nlps(indicator, n_corners, platform.convention, jit)
        self.signs = sign_function(n_corners, False, platform.convention)
        self.bounds = platform.joint_bounds_rad()
        self.verifier, self.verified_by = verifier()


def _verified(problem: _Problem, solutions: list[_Solution]):
    """``(candidate, solution, rejected)``: the best solution that passes :func:`_verify`
    (``None`` if none does) and why the better ones failed. Best first; among ties the
    earliest (start, active set) first, so degenerate optima are reproducible."""
    sense = problem.sense
    solutions.sort(key=lambda s: (-round(sense * s.value / TIE_TOLERANCE_J), s.order))
    rejected: list[str] = []
    for sol in solutions:
        cand = _verify(problem.platform, sol.q, problem.angle_rad, problem.speed, problem.indicator, sol.value, sol.g,
                       problem.nlps[sol.active].constraint_names, problem.verifier)
        if isinstance(cand, _Candidate):
            return cand, sol, rejected
        rejected.append(f"{active_set_name(sol.active)}: {cand}")
    return None, None, rejected


def _result(problem: _Problem, objective: str, verdict, solutions: list[_Solution], starts: int,
            elapsed: float) -> OptimisationResult:
    best, solved, rejected = verdict
    return OptimisationResult(
        objective=objective,
        indicator=problem.indicator,
        angle_rad=float(problem.angle_rad),
        q_rad=best.q,
        lengths_m=None,
        value_J=best.value,
        indicators=best.indicators,
        status=solved.status,
        solver=solved.solver,
        max_violation=best.violation,
        binding_constraints=best.binding,
        solve_time_s=elapsed,
        starts=starts,
        candidates=len(solutions),
        rejected=tuple(rejected),
        verification=problem.verified_by,
    )


def _summarise(reasons: list[str]) -> str:
    """Most frequent failure status among the solves."""
    statuses = [r.split(": ", 1)[1] for r in reasons if ": " in r]
    if not statuses:
        return "failed"
    if any("Infeasible" in s for s in statuses):
        return "Infeasible_Problem_Detected"
    return max(set(statuses), key=statuses.count)
