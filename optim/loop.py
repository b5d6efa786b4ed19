"""The one optimisation loop of the planar and the 3-D models: search, multistart, verification.

An optimisation problem (:class:`optim.solve.PlanarProblem`, the planar platform;
:class:`optim.robot_problem.RobotProblem`, a robot card in 3-D) says how to search, how to
solve its multistart (each start continued across contact-set changes), how to verify a
solution independently of its NLP and how to report the optimum or the failure.
:func:`run` is what both do with that: the search's solutions verified best first; where
none verifies (or there is no search), the multistart's; the first solution that passes
is the optimum. :func:`best_verified` is that verification order, shared: best value
first, ties (within :data:`TIE_TOLERANCE_J`) by the order the starts and sets were
solved in, so degenerate optima are reproducible.
"""

from __future__ import annotations

import dataclasses
import time
from typing import Any, Callable, Protocol, Sequence

import numpy as np

from admissible_energy.dynamics.compiler import jit_available
from admissible_energy.dynamics.errors import InputError, SolveError

from .polish import BINDING_TOLERANCE
from .problems import MAX_STARTS

#: NLP and independent values of a verified optimum agree to this, J.
VALUE_TOLERANCE = 1e-6
#: Candidates closer than this to the best value (J) count as ties.
TIE_TOLERANCE_J = 1e-8


@dataclasses.dataclass(frozen=True, kw_only=True)
class OptimisationResult:
    """A verified configuration optimum, planar or 3-D: the one result of :func:`run`.

    The planar model (:func:`optim.solve.optimise`) leaves the 3-D fields (``terrain``,
    ``variables``) ``None``; the 3-D model (:func:`optim.robot_problem.optimise3d`) leaves
    the planar ones (``lengths_m``, ``verification``) at their defaults.

    Attributes
    ----------
    objective, indicator
        ``"max"``/``"min"`` and the optimised indicator (``"Ta"``, ``"Ta_com"``, ...).
    value_J
        The indicator at the optimum, re-evaluated independently of the NLP, J.
    indicators
        Every indicator there, re-evaluated: planar :class:`dynamics.indicators.Indicators`
        (``value_J`` through the impact LCP, enumerated), 3-D
        :class:`dynamics.robot.indicators3d.Indicators3D` (the impact QP on the re-solved pose).
    status, solver
        Status and solver (``"sqpmethod"``, or ``"ipopt"`` where the SQP did not converge;
        in a compiled planar grid search ``"active-set Newton"`` where a Newton polish,
        :mod:`optim.newton` or :mod:`optim.constrained_newton`, ended at a local minimum)
        of the winning NLP solve.
    max_violation
        Largest constraint violation on the reference kinematics (0 if none), m or rad.
    binding_constraints
        Constraints with no more than ``BINDING_TOLERANCE`` slack.
    solve_time_s
        Wall time of the solves and the verification, s.
    starts
        Starts solved (with ``searched``: the starts polished).
    candidates
        NLP solutions that converged, verified or not.
    angle_rad
        Slope angle, rad (3-D: ``terrain.angle_rad``).
    q_rad
        Optimal joint angles, rad: planar [RE, RS, FS, FE], shape (4,); 3-D every given
        joint in the card's order (the values of ``joints``), shape (n,).
    joints
        The same by joint name, rad.
    rejected
        Why the better candidates were rejected by the verification, best first (empty
        when the best passed).
    searched
        Whether the optimum came from the search (:mod:`optim.search`) rather than the
        multistart.
    lengths_m
        Planar design mode: the optimal (upper, lower) link lengths, m; else ``None``.
    verification
        Planar: how the impact LCP of the verification was enumerated
        (:func:`optim.verification.verifier`): every contact set in compiled C, or numpy
        and why (no compiler, ``ADMISSIBLE_JIT`` off); ``""`` in 3-D.
    terrain
        3-D: the slope (:class:`dynamics.robot.terrain.Terrain`); ``None`` in the planar model.
    variables
        3-D: optimal value of each decision variable (a joint, or a group in a symmetric
        problem), rad; ``None`` in the planar model, whose variables are ``q_rad``.
    """

    objective: str
    indicator: str
    value_J: float
    indicators: Any
    status: str
    solver: str
    max_violation: float
    binding_constraints: tuple[str, ...]
    solve_time_s: float
    starts: int
    candidates: int
    angle_rad: float
    q_rad: np.ndarray
    joints: dict[str, float]
    rejected: tuple[str, ...] = ()
    searched: bool = False
    lengths_m: tuple[float, float] | None = None
    verification: str = ""
    terrain: Any = None
    variables: dict[str, float] | None = None


#: The name the loop's protocol gives :class:`OptimisationResult` (the same type).
Optimum = OptimisationResult


@dataclasses.dataclass(frozen=True)
class Rejection:
    """Why a solution did not verify, and the re-evaluation where there was one."""

    reason: str
    evaluation: Any = None


@dataclasses.dataclass(frozen=True)
class Verdict:
    """The best verified solution (``None`` if none passed), what its verification gave,
    and the rejections of the better ones, best first."""

    solution: Any
    verified: Any
    rejections: tuple[Rejection, ...]


class Problem(Protocol):
    """What :func:`run` asks of an optimisation problem (a model's adapter)."""

    sense: float

    def search(self) -> tuple[list, int] | None:
        """The search's (unverified) solutions and the starts it polished; ``None``: no search."""

    def multistart(self, searched: tuple[list, int] | None) -> tuple[list, int]:
        """The multistart's solutions (with those of the search where it keeps them) and its starts."""

    def verify(self, solution: Any) -> Any:
        """What the verification of ``solution`` gives, or a :class:`Rejection`."""

    def result(self, verdict: Verdict, solutions: list, starts: int, elapsed_s: float, searched: bool) -> OptimisationResult:
        """The optimum ``verdict`` found."""

    def failure(self, verdict: Verdict, solutions: list, starts: int) -> SolveError:
        """The error of an optimisation in which nothing verified."""


def best_verified(solutions: list, sense: float, verify: Callable[[Any], Any]) -> Verdict:
    """Verify ``solutions`` (each with ``value``, J, and ``order``) best first, sorted in
    place; the first that passes ends it. Among ties the earliest (start, set) first."""
    solutions.sort(key=lambda s: (-round(sense * s.value / TIE_TOLERANCE_J), s.order))
    rejections: list[Rejection] = []
    for solution in solutions:
        verified = verify(solution)
        if not isinstance(verified, Rejection):
            return Verdict(solution, verified, tuple(rejections))
        rejections.append(verified)
    return Verdict(None, None, tuple(rejections))


def run(problem: Problem) -> OptimisationResult:
    """The search, then (where nothing it found verifies) the multistart; the best verified
    solution is the optimum.

    Raises
    ------
    SolveError
        When no solution verifies (:meth:`Problem.failure`).
    """
    t0 = time.perf_counter()
    searched = problem.search()
    if searched is not None:
        solutions, polished = searched
        verdict = best_verified(solutions, problem.sense, problem.verify)
        if verdict.solution is not None:
            return problem.result(verdict, solutions, polished, time.perf_counter() - t0, True)
    solutions, starts = problem.multistart(searched)
    verdict = best_verified(solutions, problem.sense, problem.verify)
    if verdict.solution is None:
        raise problem.failure(verdict, solutions, starts)
    return problem.result(verdict, solutions, starts, time.perf_counter() - t0, False)


def worst_violation(constraints: dict[str, float]) -> tuple[float, str]:
    """The largest violation among ``constraints`` (>= 0 when met, m or rad; 0 when every
    one holds) and the name of the constraint with the least slack."""
    worst = min(constraints, key=constraints.get)
    return max(0.0, -constraints[worst]), worst


def agrees(value: float, nlp_value: float, tolerance: float) -> bool:
    """Whether an independently re-evaluated ``value`` (J) confirms the NLP's: within
    ``tolerance``, relative above 1 J (a NaN confirms nothing)."""
    return bool(abs(value - nlp_value) <= tolerance * max(1.0, abs(value)))


def binding(slack: dict[str, float]) -> tuple[str, ...]:
    """The names of the constraints with at most ``BINDING_TOLERANCE`` slack, sorted."""
    return tuple(sorted(name for name, value in slack.items() if value <= BINDING_TOLERANCE))


def check_start_count(n_starts: Any) -> int:
    """The number of deterministic starts, or an :class:`InputError` (a whole number from 1
    to :data:`optim.problems.MAX_STARTS`: beyond it the starts alone exhaust the memory)."""
    if not (isinstance(n_starts, (int, np.integer)) and not isinstance(n_starts, bool) and 1 <= n_starts <= MAX_STARTS):
        raise InputError(f"number of starts is {n_starts!r}; it must be a whole number from 1 to {MAX_STARTS}")
    return int(n_starts)


def check_jit(jit: bool) -> None:
    """An :class:`InputError` where ``jit`` asks for compiled solvers without a C compiler."""
    missing = jit_available() if jit else ""
    if missing:
        raise InputError(f"jit=True needs a C compiler: {missing}")


def check_choice(what: str, value: Any, allowed: Sequence[str], where: str = "") -> None:
    """An :class:`InputError` naming ``what`` where ``value`` is none of ``allowed``."""
    if value not in allowed:
        raise InputError(f"{what} is {value!r}; allowed{where}: {', '.join(allowed)}")
