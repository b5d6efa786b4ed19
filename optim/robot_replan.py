"""The warm 3-D re-plan of an online schedule: one compiled NLP solve from the previous optimum, verified.

A robot card's online schedule (:class:`optim.schedulers.OnlineScheduler`) re-optimises at
every re-plan. The full optimiser (:func:`optim.robot_problem.optimise3d`) evaluates its
start, solves every contact set it meets and verifies the best: 12-20 ms, too slow for
100 Hz. Between two re-plans the terrain angle moves little and the optimum with it, so
:class:`WarmReplan3D` does what the full optimiser does last, once:

1. the NLP of :mod:`optim.robot_nlp` (its compiled SQP, the first solver alone) solved at the
   new state from the previous optimum's decision variables (joints and pose) and its
   multipliers, with the previous optimum's contact sets as the masks of ``P``: at a state
   where the previous optimum still satisfies the optimality conditions the SQP stops at its
   first check of them, with no iteration (from zero multipliers it takes two);
2. a solution that reaches a boundary of its sets (an LCP sign condition, a wheel reaching
   the slope or the ground: :func:`optim.contact_sets.neighbours`) is not taken: the optimum
   may lie in the set beyond, which only the full optimiser's continuation explores;
3. the solution verified as every optimum of :func:`optim.robot_problem.optimise3d` is
   (:meth:`optim.robot_problem.RobotProblem.verify`, which does not reuse the NLP): the pose
   re-solved by Gauss-Newton (anew at every re-plan, though the rest on flat ground depends
   on the joints alone: nothing is kept from one re-plan to the next), the impact by the QP, value and pose agreeing with the NLP's, every constraint
   re-evaluated on Pinocchio's kinematics, all at the new state.

Where any step fails the warm re-plan returns nothing and says why
(:class:`ReplanOutcome`); the schedule then runs the full optimiser (counted), and keeps
the previous set-point where that fails too. A verified result seeds the next re-plan.
"""

from __future__ import annotations

import dataclasses
from typing import Sequence

import numpy as np

from admissible_energy.dynamics.buffered import BufferedFunction
from admissible_energy.dynamics.compiler import jit_available
from admissible_energy.dynamics.errors import AdmissibleError
from admissible_energy.dynamics.robot.card import RobotCard
from admissible_energy.dynamics.robot.terrain import Terrain
from admissible_energy.dynamics.solver_output import quiet_solver

from .contact_sets import ContactSets, neighbours, sets_of
from .loop import OptimisationResult, Rejection
from .nlp import SOLVERS, NLPSolve
from .polish import BINDING_TOLERANCE
from .robot_geometry import geometry
from .robot_nlp import RobotNLP, build_nlp3d
# The full optimiser's problem, its candidate and its start's decision vector: the warm
# re-plan is one of its solves, verified by its verification.
from .robot_problem import RobotProblem, nlp_start, optimise3d
from .robot_verification import Candidate


@dataclasses.dataclass(frozen=True)
class ReplanOutcome:
    """One warm re-plan.

    Attributes
    ----------
    q_rad
        The verified optimum's set-point (the servo joints in ``names`` order), rad,
        shape (k,); ``None`` where the warm re-plan failed.
    value_J
        The indicator there, re-evaluated independently of the NLP, J (NaN on failure).
    reason
        Why it failed (``""`` when it did not): the solve did not converge, the solution
        reached a boundary of its contact sets, or the verification rejected it.
    """

    q_rad: np.ndarray | None
    value_J: float
    reason: str = ""


@dataclasses.dataclass
class Warm:
    """What the next warm re-plan starts from: the NLP's decision variables (joint variables,
    then the pose unknowns; rad and m), shape (n_x,), the contact sets there, the bounds of
    ``g`` last used with those sets (their equalities made independent at a point of the
    same sets; reused while the sets stay) and the solve's multipliers of the bounds and
    of ``g``, shapes (n_x,) and (n_g,) (``None``: zero, after a full optimisation)."""

    x: np.ndarray
    sets: ContactSets
    bounds: tuple[np.ndarray, np.ndarray] | None = None
    lam_x: np.ndarray | None = None
    lam_g: np.ndarray | None = None


class WarmReplan3D:
    """Warm 3-D re-plans of the set-point of a robot card (see the module docstring).

    Parameters
    ----------
    card
        The robot (its servo joints are ``names``).
    names
        The set-point's joints, each a joint the optimiser sets (the card's given joints).
    indicator
        The indicator maximised (``Ta``, ``Ta_com``, ``Ta_ul``).
    speed_m_s
        Approach speed, m/s (default the card's; T_a's maximiser does not depend on it).

    Attributes
    ----------
    warm
        The previous verified optimum (``None`` before :meth:`seed`).
    """

    def __init__(self, card: RobotCard, names: Sequence[str], indicator: str = "Ta",
                 speed_m_s: float | None = None) -> None:
        self.card, self.names, self.indicator = card, tuple(names), indicator
        self.speed = card.speed_m_s if speed_m_s is None else float(speed_m_s)
        # The compiled SQP where a compiler is there (each solve four to five times faster).
        self.jit = not jit_available()
        self.geo = geometry(card)
        self.p = card.parameter_vector()
        self.warm: Warm | None = None
        self._problems: dict[bool, RobotProblem] = {}
        self._solvers: dict[str, BufferedFunction] = {}

    def _problem(self, terrain: Terrain) -> RobotProblem:
        """The full optimiser's problem at ``terrain`` (the one ``optimise3d`` builds for it);
        one per symmetry, its terrain set per re-plan (building it costs a millisecond)."""
        symmetric = terrain.symmetric and bool(self.card.groups)
        if symmetric not in self._problems:
            nlp = build_nlp3d(self.card, self.indicator, symmetric, jit=self.jit)
            self._problems[symmetric] = RobotProblem(self.card, nlp, self.geo, terrain, self.speed, 1.0, self.p,
                                                     self.indicator, symmetric, jit=self.jit)
        problem = self._problems[symmetric]
        problem.terrain = terrain
        return problem

    def seed(self, angle_rad: float, start_rad: np.ndarray | None = None) -> OptimisationResult:
        """The full optimiser's verified optimum at ``angle_rad`` (rad; from ``start_rad``, the
        set-point order, alone where given, else its own starts), kept as the next warm start.

        Raises
        ------
        AdmissibleError
            Bad input, or no verified optimum.
        """
        terrain = Terrain(float(angle_rad))
        starts = None if start_rad is None else [dict(zip(self.names, (float(v) for v in start_rad)))]
        found = optimise3d(self.card, terrain, indicator=self.indicator, speed_m_s=self.speed, starts=starts,
                           jit=self.jit)
        problem = self._problem(terrain)
        q = np.array([found.variables[n] for n in problem.nlp.variables.names])
        self.warm = Warm(nlp_start(problem, found.indicators, q), sets_of(problem.ctx, found.indicators, self.p))
        return found

    def _solve(self, nlp: RobotNLP, x0: np.ndarray, P: np.ndarray, bounds: tuple[np.ndarray, np.ndarray]
               ) -> tuple[NLPSolve, np.ndarray, np.ndarray]:
        """The compiled SQP (:data:`optim.nlp.SOLVERS` first) from ``x0`` and the warm start's
        multipliers: the solve (converged as :meth:`optim.nlp.ConfigurationNLP.solve` counts
        it: the SQP's own tolerances met) and its multipliers of the bounds and of ``g``."""
        if nlp.name not in self._solvers:
            self._solvers[nlp.name] = BufferedFunction(nlp.solver(SOLVERS[0]), raise_on_failure=False)
        solver = self._solvers[nlp.name]
        lbx, ubx = nlp.variables.lower, nlp.variables.upper
        lam_x0 = _zeros_like_none(self.warm.lam_x, len(lbx))
        lam_g0 = _zeros_like_none(self.warm.lam_g, len(bounds[0]))
        with quiet_solver():
            x, f, g, lam_x, lam_g, _ = solver(x0, P, lbx, ubx, bounds[0], bounds[1], lam_x0, lam_g0)
        stats = solver.raw_stats() if solver.succeeded() else {"return_status": "Evaluation_Failed", "success": False}
        status = str(stats["return_status"])
        ok = bool(stats["success"]) and status == "Solve_Succeeded"
        run = NLPSolve(np.clip(x, lbx, ubx), ok, SOLVERS[0], status, ((SOLVERS[0], status),),
                       int(stats.get("iter_count", 0)), 0.0, float(np.ravel(f)[0]), g)
        return run, lam_x, lam_g

    def replan(self, angle_rad: float) -> ReplanOutcome:
        """One compiled solve at ``angle_rad`` (rad) from the previous optimum, verified; the
        warm start moves to it where it verifies, and stays where it does not."""
        if self.warm is None:
            return ReplanOutcome(None, float("nan"), "no previous optimum to start from")
        problem = self._problem(Terrain(float(angle_rad)))
        nlp, sets = problem.nlp, self.warm.sets
        P = problem.parameters(sets)
        lbx, ubx = nlp.variables.lower, nlp.variables.upper
        x0 = np.clip(self.warm.x, lbx, ubx)
        bounds = self.warm.bounds if self.warm.bounds is not None else problem.bounds(sets, x0, P)
        run, lam_x, lam_g = self._solve(nlp, x0, P, bounds)
        if not run.success:
            return ReplanOutcome(None, float("nan"), f"the warm solve did not converge ({run.status})")
        value, g, config = nlp.values(run.x, P)
        if not np.isfinite(value[0]):
            return ReplanOutcome(None, float("nan"), "the warm solve's indicator is not finite")
        if neighbours(problem.ctx, nlp.slack(g, bounds[0]), sets, BINDING_TOLERANCE):
            return ReplanOutcome(None, float("nan"), "the warm solution reaches a boundary of its contact sets")
        verdict = problem.verify(Candidate(float(value[0]), run, (0, 0), sets, config))
        if isinstance(verdict, Rejection):
            return ReplanOutcome(None, float("nan"), f"the warm solution does not verify: {verdict.reason}")
        ind, joints = verdict[0], verdict[1]
        self.warm = Warm(run.x, sets, bounds, lam_x, lam_g)
        return ReplanOutcome(np.array([joints[n] for n in self.names]), float(getattr(ind, self.indicator)))


def _zeros_like_none(value: np.ndarray | None, n: int) -> np.ndarray:
    return np.zeros(n) if value is None else value


def replan_or_none(replan: WarmReplan3D, angle_rad: float) -> ReplanOutcome:
    """:meth:`WarmReplan3D.replan`, an error of the model (a pose that cannot be solved...)
    reported as a failed re-plan."""
    try:
        return replan.replan(angle_rad)
    except AdmissibleError as exc:
        return ReplanOutcome(None, float("nan"), f"the warm re-plan raised: {exc}")
