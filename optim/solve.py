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
the optimum. If none passes, :class:`dynamics.errors.SolveError` reports why. The loop
(search, multistart, verification best first) is :func:`optim.loop.run`, the one the 3-D
optimisation of a robot card runs too (:mod:`optim.robot_problem`); :class:`PlanarProblem` is
what the planar platform gives it.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from admissible_energy.dynamics.contact_model import LINK_RADIUS
from admissible_energy.dynamics.errors import AdmissibleError, InputError, SolveError
from admissible_energy.dynamics.indicators import Indicators, as_number
from admissible_energy.dynamics.jit import register_cache
from admissible_energy.dynamics.platform import JOINTS, Platform, require_platform
from admissible_energy.dynamics.plausibility import check_angle, check_speed
from admissible_energy.dynamics.reference import PinocchioReference, reference_for
from admissible_energy.dynamics.symbolic_indicators import ACTIVE_SETS, active_set_name

from .feasibility import VIOLATION_TOLERANCE, reference_constraints  # noqa: F401 (imported from here)
from .loop import (TIE_TOLERANCE_J, VALUE_TOLERANCE, OptimisationResult, Rejection, Verdict,  # noqa: F401 (imported from here)
                   agrees, binding, check_choice, check_jit, check_start_count, run, worst_violation)
from .nlp import SOLVERS, build_nlp, nlp_parameter_layout, sign_function
from .nlp_builder import fill_margins, per_registry
from .polish import BINDING_TOLERANCE, RETRY_POINTS, SAME_POINT_DECIMALS
from .polish import Solution as _Solution
from .polish import consistent_sets as _consistent_sets
from .polish import neighbours as _neighbours
from .polish import solve_from as _solve_from
from .problems import DEFAULT_STARTS, INDICATORS, MAX_STARTS, OBJECTIVES  # noqa: F401
from .screening import SCREENED_STARTS, screened_starts
from .search import DEFAULT_SEARCH, SearchSettings, grid_search
from .starts import check_starts, default_starts
from .verification import reevaluate, verifier

if TYPE_CHECKING:
    from admissible_energy.dynamics.buffered import BufferedFunction


def nlp_parameters(platform: Platform, angle_rad: float, speed_m_s: float, sense: float) -> np.ndarray:
    """Numeric NLP parameter vector ``P`` (see :func:`optim.nlp.nlp_parameter_layout`)."""
    layout = nlp_parameter_layout(len(platform.outline_m))
    P = np.zeros(layout["outline"].stop)
    P[layout["theta"]] = angle_rad
    P[layout["speed"]] = speed_m_s
    P[layout["sense"]] = sense
    P[layout["p"]] = platform.vector()
    fill_margins(P, layout, platform)
    P[layout[LINK_RADIUS]] = platform.link_radius_m
    P[layout["outline"]] = platform.outline_m.ravel()
    return P


@dataclasses.dataclass(frozen=True)
class _Candidate:
    q: np.ndarray
    value: float
    indicators: Indicators
    violation: float
    binding: tuple[str, ...]


def verify_solution(platform: Platform, q: np.ndarray, angle_rad: float, speed: float, indicator: str,
            nlp_value: float, nlp_g: np.ndarray, names: Sequence[str], method: str | None = None,
            reference: PinocchioReference | None = None) -> _Candidate | str:
    """Independent re-evaluation of an NLP solution (:func:`optim.verification.reevaluate`
    by ``method``, on ``reference``, the platform's Pinocchio reference, looked up when not
    given); a reason string if it fails."""
    try:
        again = reevaluate(platform, q, angle_rad, speed, method, reference)
    except AdmissibleError as exc:
        return f"re-evaluation failed: {exc}"
    ind, cons = again.indicators, again.constraints
    violation, worst = worst_violation(cons)
    if violation > VIOLATION_TOLERANCE:
        return f"constraint {worst} violated by {violation:.3g} on the reference kinematics"
    value = getattr(ind, indicator)
    if not agrees(value, nlp_value, VALUE_TOLERANCE):
        return f"impact LCP gives {indicator} = {value:.9f} J, NLP {nlp_value:.9f} J: active set inconsistent"
    slack = dict(cons)
    slack.update({n: float(v) for n, v in zip(names, nlp_g) if n.startswith("lcp_")})
    return _Candidate(q, value, ind, violation, binding(slack))


def check_objective(objective: str, indicator: str) -> None:
    """Validate the objective and indicator names; raise :class:`InputError` naming the bad one."""
    check_choice("objective", objective, OBJECTIVES)
    check_choice("indicator", indicator, INDICATORS)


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
    if starts is None and n_starts is not None:
        check_start_count(n_starts)
    if not isinstance(search, SearchSettings):
        raise InputError(f"search is {type(search).__name__}; it must be an optim.search.SearchSettings")
    sense = 1.0 if objective == "max" else -1.0
    check_jit(jit)
    P = nlp_parameters(platform, angle_rad, speed, sense)
    return run(PlanarProblem(platform, objective, angle_rad, speed, indicator, sense, P, solvers, bool(jit),
                             n_starts, starts, screen, search))


@per_registry(32)
def _nlps(indicator: str, n_corners: int, convention, jit: bool) -> dict:
    """The NLP of every active set (one dict per problem kind, not one per call)."""
    return {a: build_nlp(indicator, a, n_corners, False, convention, jit) for a in ACTIVE_SETS}


register_cache(_nlps.cache_clear)


class PlanarProblem:
    """The planar platform's optimisation problem for :func:`optim.loop.run`: the active-set
    NLPs of :mod:`optim.nlp`, the grid search of :mod:`optim.search`, the multistart of
    deterministic and screened starts, and the verification on the Pinocchio reference
    (:func:`verify_solution`)."""

    def __init__(self, platform: Platform, objective: str, angle_rad: float, speed: float, indicator: str,
                 sense: float, P: np.ndarray, solvers: tuple[str, ...], jit: bool, n_starts: int | None = None,
                 starts: np.ndarray | None = None, screen: bool = True,
                 settings: SearchSettings = DEFAULT_SEARCH) -> None:
        self.platform, self.objective, self.angle_rad, self.speed = platform, objective, angle_rad, speed
        self.indicator, self.sense, self.P, self.solvers, self.jit = indicator, sense, P, solvers, jit
        self.n_starts, self.starts, self.screen, self.settings = n_starts, starts, screen, settings
        n_corners = len(platform.outline_m)
        self.nlps = _nlps(indicator, n_corners, platform.convention, jit)
        self.signs = sign_function(n_corners, False, platform.convention)
        self.bounds = platform.joint_bounds_rad()
        self.verifier, self.verified_by = verifier()
        # Looked up once: the lookup keys on every parameter of the platform.
        self.reference = reference_for(platform)
        # Why solves failed, for the error of a multistart that finds nothing.
        self.reasons: list[str] = []

    def search(self) -> tuple[list[_Solution], int] | None:
        """The grid search (the default: no starts, no number of starts, screening on)."""
        if not (self.starts is None and self.n_starts is None and self.screen):
            return None
        return grid_search(self.platform, self.nlps, self.P, self.sense, self.indicator, self.bounds, self.solvers,
                           self.signs, [], self.jit, self.settings)

    def multistart(self, searched: tuple[list, int] | None) -> tuple[list[_Solution], int]:
        """Every start solved afresh (the search's solutions are not kept): the deterministic
        and the screened starts, or the caller's."""
        if self.starts is None:
            n = DEFAULT_STARTS if self.n_starts is None else int(self.n_starts)
            screened = (screened_starts(self.platform, self.P, self.sense, self.indicator, jit=self.jit,
                                        reserve=RETRY_POINTS) if self.screen else np.zeros((0, 4)))
            reserve = list(screened[SCREENED_STARTS:])
            starts = np.vstack([default_starts(self.platform, n), screened[:SCREENED_STARTS]])
        else:
            starts, reserve = check_starts(self.starts), []
        solutions: list[_Solution] = []
        seen: set = set()
        for index, x0 in enumerate(starts):
            solutions += _solve_from(self.nlps, np.clip(x0, *self.bounds), self.P, self.bounds, index, self.reasons,
                                     self.solvers, self.signs, seen, reserve)
        return solutions, len(starts)

    def verify(self, sol: _Solution) -> _Candidate | Rejection:
        """:func:`verify_solution` of one solution; a rejection names its active set."""
        cand = verify_solution(self.platform, sol.q, self.angle_rad, self.speed, self.indicator, sol.value, sol.g,
                       self.nlps[sol.active].constraint_names, self.verifier, self.reference)
        return cand if isinstance(cand, _Candidate) else Rejection(f"{active_set_name(sol.active)}: {cand}")

    def result(self, verdict: Verdict, solutions: list, starts: int, elapsed_s: float,
               searched: bool) -> OptimisationResult:
        best, solved = verdict.verified, verdict.solution
        return OptimisationResult(
            objective=self.objective, indicator=self.indicator, angle_rad=float(self.angle_rad), q_rad=best.q,
            joints=dict(zip(JOINTS, map(float, best.q))), lengths_m=None, value_J=best.value,
            indicators=best.indicators, status=solved.status, solver=solved.solver, max_violation=best.violation,
            binding_constraints=best.binding, solve_time_s=elapsed_s, starts=starts, candidates=len(solutions),
            rejected=tuple(r.reason for r in verdict.rejections), searched=searched, verification=self.verified_by)

    def failure(self, verdict: Verdict, solutions: list, starts: int) -> SolveError:
        rejected = [r.reason for r in verdict.rejections]
        reasons = self.reasons + rejected
        last = reasons[-1] if reasons else "no solve"
        where = f"no verified feasible {self.objective}imum of {self.indicator} at {math.degrees(self.angle_rad):g} deg"
        if rejected:
            return SolveError(f"{where}: all {len(rejected)} converged solves failed verification; last: {last}",
                              status="Verification_Failed")
        return SolveError(f"{where} from {starts} starts; last: {last}", status=_summarise(reasons))


def _summarise(reasons: list[str]) -> str:
    """Most frequent failure status among the solves."""
    statuses = [r.split(": ", 1)[1] for r in reasons if ": " in r]
    if not statuses:
        return "failed"
    if any("Infeasible" in s for s in statuses):
        return "Infeasible_Problem_Detected"
    return max(set(statuses), key=statuses.count)
