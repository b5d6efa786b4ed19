"""Solve configuration NLPs from several starts and verify the optimum independently.

From each deterministic start, the smooth NLP (:mod:`optim.nlp`; SQP, IPOPT where the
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

from admissible_energy.dynamics.errors import AdmissibleError, InputError, SolveError
from admissible_energy.dynamics.indicators import Indicators, as_number
from admissible_energy.dynamics.jit import jit_available
from admissible_energy.dynamics.platform import Platform, require_platform
from admissible_energy.dynamics.plausibility import check_angle, check_speed
from admissible_energy.dynamics.symbolic_indicators import ACTIVE_SETS, GROUND_CONTACTS, active_set_name

from .feasibility import VIOLATION_TOLERANCE, reference_constraints  # noqa: F401 (imported from here)
from .nlp import SOLVERS, build_nlp, nlp_parameter_layout, sign_function
from .problems import DEFAULT_STARTS, INDICATORS, MAX_STARTS, OBJECTIVES
from .screening import SCREENED_STARTS, screened_starts
from .starts import check_starts, default_starts
from .verification import reevaluate, verifier

if TYPE_CHECKING:
    from admissible_energy.dynamics.buffered import BufferedFunction

#: NLP and impact-QP values of a verified optimum agree to this, J.
VALUE_TOLERANCE = 1e-6
#: A constraint with at most this much slack (m, rad or N s) is reported as binding.
BINDING_TOLERANCE = 1e-6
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
    verification: str = ""


def nlp_parameters(platform: Platform, angle_rad: float, speed_m_s: float, sense: float) -> np.ndarray:
    """Numeric NLP parameter vector ``P`` (see :func:`optim.nlp.nlp_parameter_layout`)."""
    layout = nlp_parameter_layout(len(platform.outline_m))
    P = np.zeros(layout["outline"].stop)
    P[layout["theta"]] = angle_rad
    P[layout["speed"]] = speed_m_s
    P[layout["sense"]] = sense
    P[layout["p"]] = platform.vector()
    P[layout["stability_m"]] = platform.stability_margin_m
    P[layout["collision_m"]] = platform.collision_margin_m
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
    n_starts: int = DEFAULT_STARTS,
    starts: np.ndarray | None = None,
    screen: bool = True,
    solvers: Sequence[str] = SOLVERS,
    jit: bool = False,
) -> OptimisationResult:
    """Maximise or minimise an indicator over the joint angles at one slope angle.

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
        Number of deterministic starts (ignored when ``starts`` is given).
    starts
        Explicit starts, shape (k, 4), rad; they replace the deterministic and screened ones.
    screen
        Add the best feasible points of a coarse joint grid as starts
        (:func:`optim.screening.screened_starts`); the next best are kept in reserve,
        each a retry of the SQP where it fails from a start, before IPOPT.
    solvers
        NLP solvers tried in turn from each start (:data:`optim.nlp.SOLVERS`: the SQP,
        then IPOPT); ``("ipopt",)`` solves with IPOPT alone, for comparison.
    jit
        Compile the SQP's functions and the screening grid's with the system C compiler
        (about 2 s per active set; the code is cached on disk, :mod:`dynamics.jit`, so
        the compile is paid once per machine); each SQP solve is then about four times
        faster, a whole optimisation (with its verification) two to three times.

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
    if starts is None and not (isinstance(n_starts, (int, np.integer)) and not isinstance(n_starts, bool)
                               and 1 <= n_starts <= MAX_STARTS):
        raise InputError(f"number of starts is {n_starts!r}; it must be a whole number from 1 to {MAX_STARTS}")
    sense = 1.0 if objective == "max" else -1.0
    missing = jit_available() if jit else ""
    if missing:
        raise InputError(f"jit=True needs a C compiler: {missing}")
    P = nlp_parameters(platform, angle_rad, speed, sense)
    reserve: list[np.ndarray] = []
    if starts is None:
        screened = (screened_starts(platform, P, sense, indicator, jit=bool(jit), reserve=RETRY_POINTS) if screen
                    else np.zeros((0, 4)))
        reserve = list(screened[SCREENED_STARTS:])
        starts = np.vstack([default_starts(platform, n_starts), screened[:SCREENED_STARTS]])
    else:
        starts = check_starts(starts)
    nlps = {a: build_nlp(indicator, a, len(platform.outline_m), False, platform.convention, bool(jit))
            for a in ACTIVE_SETS}
    bounds = platform.joint_bounds_rad()
    t0 = time.perf_counter()
    solutions: list[_Solution] = []
    reasons: list[str] = []
    signs = sign_function(len(platform.outline_m), False, platform.convention)
    seen: set = set()
    for index, x0 in enumerate(starts):
        solutions += _solve_from(nlps, np.clip(x0, *bounds), P, bounds, index, reasons, solvers, signs, seen,
                                 reserve)
    # Best first; among ties the earliest (start, active set) first, so degenerate optima are reproducible.
    solutions.sort(key=lambda s: (-round(sense * s.value / TIE_TOLERANCE_J), s.order))
    best, solved = None, None
    rejected: list[str] = []
    method, verified_by = verifier()
    for sol in solutions:
        names = nlps[sol.active].constraint_names
        cand = _verify(platform, sol.q, angle_rad, speed, indicator, sol.value, sol.g, names, method)
        if isinstance(cand, _Candidate):
            best, solved = cand, sol
            break
        rejected.append(f"{active_set_name(sol.active)}: {cand}")
    reasons += rejected
    elapsed = time.perf_counter() - t0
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
    return OptimisationResult(
        objective=objective,
        indicator=indicator,
        angle_rad=float(angle_rad),
        q_rad=best.q,
        lengths_m=None,
        value_J=best.value,
        indicators=best.indicators,
        status=solved.status,
        solver=solved.solver,
        max_violation=best.violation,
        binding_constraints=best.binding,
        solve_time_s=elapsed,
        starts=len(starts),
        candidates=len(solutions),
        rejected=tuple(rejected),
        verification=verified_by,
    )


@dataclasses.dataclass(frozen=True)
class _Solution:
    """A successful NLP solve, not yet verified."""

    q: np.ndarray
    value: float
    g: np.ndarray
    active: tuple[bool, bool]
    status: str
    solver: str
    order: tuple[int, int]


def _consistent_sets(nlps: dict, x0: np.ndarray, P: np.ndarray, signs: BufferedFunction) -> list[tuple[bool, bool]]:
    """Active sets whose LCP sign conditions hold at ``x0`` (the first such; all sets if none does)."""
    smallest = signs(x0, P)[0]
    found = [active for active, s in zip(ACTIVE_SETS, smallest) if s >= 0.0 and active in nlps]
    return found[:1] or list(nlps)


def _neighbours(active: tuple[bool, bool], names: Sequence[str], g: np.ndarray) -> list[tuple[bool, bool]]:
    """Active sets across the LCP sign conditions that bind at a solution.

    A binding impulse condition means that contact is about to release, a binding
    velocity condition that it is about to engage: the optimum may lie beyond, in the
    set with that contact flipped.
    """
    out = []
    for i, k in _sign_entries(tuple(names)):
        if g[i] <= BINDING_TOLERANCE:
            out.append(tuple(not on if j == k else on for j, on in enumerate(active)))
    return out


@functools.lru_cache(maxsize=32)
def _sign_entries(names: tuple[str, ...]) -> tuple[tuple[int, int], ...]:
    """``(index in g, index in GROUND_CONTACTS)`` of every ground contact's LCP sign condition."""
    out = []
    for i, name in enumerate(names):
        contact = name.removeprefix("lcp_impulse_").removeprefix("lcp_velocity_")
        if name.startswith("lcp_") and contact in GROUND_CONTACTS:
            out.append((i, GROUND_CONTACTS.index(contact)))
    return tuple(out)


#: Continuation points closer than this (rad, per joint) count as the same point.
SAME_POINT_DECIMALS = 7


#: Screened points in reserve: retries of a failed SQP before IPOPT (never compiled, slower).
RETRY_POINTS = 4


def _solve_set(nlps: dict, active: tuple[bool, bool], x: np.ndarray, P: np.ndarray, bounds,
               solvers: Sequence[str], signs: BufferedFunction, reserve: list[np.ndarray] | None):
    """``(active set, solve)`` of ``active`` from ``x``; where the first solver fails and a
    screened point is in ``reserve``, that solver from the next point (its consistent set)
    before the others from ``x``."""
    if len(solvers) < 2 or not reserve:
        return active, nlps[active].solve(x, P, *bounds, solvers=solvers)
    run = nlps[active].solve(x, P, *bounds, solvers=solvers[:1])
    if run.success:
        return active, run
    point = reserve.pop(0)
    other = _consistent_sets(nlps, point, P, signs)[0]
    retry = nlps[other].solve(point, P, *bounds, solvers=solvers[:1])
    return (other, retry) if retry.success else (active, nlps[active].solve(x, P, *bounds, solvers=solvers[1:]))


def _solve_from(nlps: dict, x0: np.ndarray, P: np.ndarray, bounds, index: int, reasons: list[str],
                solvers: Sequence[str], signs: BufferedFunction, seen: set,
                reserve: list[np.ndarray] | None = None) -> list[_Solution]:
    """Solve from one start: the active set consistent at the start, then, by continuation,
    each neighbouring set whose boundary the solution reached. A continuation that another
    start already made (same set from the same point, in ``seen``) is not solved again.
    Screened points in ``reserve`` replace the start where the SQP fails (:func:`_solve_set`)."""
    queue = [(a, x0) for a in _consistent_sets(nlps, x0, P, signs)]
    tried: set[tuple[bool, bool]] = set()
    out: list[_Solution] = []
    while queue:
        active, x = queue.pop(0)
        if active in tried:
            continue
        tried.add(active)
        if x is not x0:
            key = (active, tuple(np.round(x, SAME_POINT_DECIMALS)))
            if key in seen:
                continue
            seen.add(key)
        active, run = _solve_set(nlps, active, x, P, bounds, solvers, signs, reserve)
        nlp = nlps[active]
        if not run.success:
            reasons.append(f"{active_set_name(active)}: {run.status}")
            continue
        # The solver's own objective and constraints at its solution: -sense * indicator.
        value, g, q = -P[2] * run.objective, run.g, run.x
        out.append(_Solution(q, float(value), g, active, run.status, run.solver, (index, len(tried))))
        queue += [(n, q) for n in _neighbours(active, nlp.constraint_names, g)]
    return out


def _summarise(reasons: list[str]) -> str:
    """Most frequent failure status among the solves."""
    statuses = [r.split(": ", 1)[1] for r in reasons if ": " in r]
    if not statuses:
        return "failed"
    if any("Infeasible" in s for s in statuses):
        return "Infeasible_Problem_Detected"
    return max(set(statuses), key=statuses.count)
