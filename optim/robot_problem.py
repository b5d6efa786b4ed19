"""Verified 3-D optima of any robot card meeting a slope: the robot card's problem for the one
loop of :mod:`optim.loop` (which the planar :mod:`optim.solve` runs too).

The search (the default): the joint space is screened in one mapped call
(:mod:`optim.robot_screening`: each point's resting pose, contact sets, indicator and
feasibility), and its best distinct feasible points are polished, best first
(:data:`POLISHES_3D` of them; with left and right apart, the best tied one besides).
Where none of its solutions verifies (or the card's rest cannot be screened), the multistart:
from each deterministic start (the joint limits' midpoint, then Halton points; with left
and right apart, also the verified optimum with them tied, which an asymmetric problem's
starts alone can miss: its landscape over twice the variables has optima at many vertices
of the joint limits) the pose is solved and the impact evaluated
(:func:`dynamics.robot.indicators3d.evaluate3d`), which gives the contact sets consistent
there. Either way the NLP of :mod:`optim.robot_nlp` is solved with a point's sets as
parameters. Where the
solution reaches a boundary of its sets (an LCP sign condition binds, another wheel
reaches the slope plane or the ground), the neighbouring sets are solved from there
(:mod:`optim.contact_sets`). A solution counts only if it passes a verification that does not
reuse the NLP (:mod:`optim.robot_verification`): the pose is solved again by Gauss-Newton,
the impact by the QP, the value and the pose must agree with the NLP's, and every
constraint is re-evaluated on Pinocchio's kinematics (:class:`dynamics.robot.reference3d.RobotReference`).
"""

from __future__ import annotations

import dataclasses
from typing import Mapping, Sequence

import numpy as np

from admissible_energy.dynamics.errors import AdmissibleError, InputError, SolveError
from admissible_energy.dynamics.plausibility import check_angle, check_speed
from admissible_energy.dynamics.robot.card import RobotCard
from admissible_energy.dynamics.robot.indicators3d import Indicators3D, evaluate3d
from admissible_energy.dynamics.robot.terrain import Terrain

from .robot_geometry import Geometry, geometry
from .loop import OptimisationResult, Rejection, Verdict, check_choice, check_jit, check_start_count, run
from .nlp import SOLVERS
from .nlp_builder import fill_margins
from .robot_nlp import RobotNLP, build_nlp3d, parameter_layout
from .robot_verification import Candidate, failure_error, joint_values, verify_candidate
from .polish import BINDING_TOLERANCE
from .contact_sets import ContactSets, SetContext, lifts, neighbours, sets_of, splits, touch_equalities
from .problems import DEFAULT_STARTS_3D, MAX_STARTS, OBJECTIVES
from .problems import INDICATORS_3D as INDICATORS
from .robot_screening import screenable, screened_starts
from .search import polish_until_agree
from .starts import box_starts, check_joint_starts

#: Why a 3-D optimisation stops short of the vertical face a 3-D evaluation takes.
STEP_REASON = (" to be optimised against: static stability on the slope grows without bound towards a vertical "
               "face and is undefined on one (a 3-D evaluation takes up to 90 degrees)")
MAX_CONTINUATIONS = 12
#: Screened points of the joint box a 3-D search polishes (and, with left and right apart,
#: :data:`optim.robot_screening.TIED_POLISHES` more). It does not stop once two agree (as
#: the planar search does): on 4 of the sizing's problems the first two agreed short of the optimum.
POLISHES_3D = 8


#: The 3-D optimum is the one :class:`optim.loop.OptimisationResult` (``terrain`` and
#: ``variables`` set); this name adds nothing to it.
OptimisationResult3D = OptimisationResult


def starts3d(nlp: RobotNLP, n_starts: int) -> np.ndarray:
    """Joint-variable starts: the midpoint, then Halton points in the central 80 %, (n, k) rad."""
    var = nlp.variables
    return box_starts(var.lower[: var.n_joint], var.upper[: var.n_joint], n_starts)


def _starts(problem: RobotProblem, objective: str, n_starts: int, solvers: Sequence[str], jit: bool,
            searched: bool) -> np.ndarray:
    """The deterministic starts, then, with left and right apart, the tied optimum (if one
    verifies; found by the search where ``searched``, else by the multistart)."""
    starts = starts3d(problem.nlp, n_starts)
    if problem.symmetric or not problem.card.groups:
        return starts
    try:
        tied = optimise3d(problem.card, problem.terrain, objective, problem.indicator, problem.speed, n_starts, True,
                          problem.p, solvers, jit, searched)
    except SolveError:
        return starts
    var = problem.nlp.variables
    return np.vstack([starts, [tied.joints[members[0]] for members in var.members]])


def _parameters(card: RobotCard, geo: Geometry, terrain: Terrain, speed: float, sense: float, p: np.ndarray,
                sets: ContactSets) -> np.ndarray:
    lay = parameter_layout(card, geo, len(sets.first))
    P = np.zeros(lay["pieces"].stop)
    P[0:4] = [terrain.angle_rad, terrain.yaw_rad, speed, sense]
    fill_margins(P, lay, card)
    P[lay["p"]], P[lay["first"]], P[lay["ground"]] = p, sets.first, sets.ground
    P[lay["covered"]], P[lay["support"]] = sets.covered, sets.support
    P[lay["camber"]] = [w.camber_limit_rad for w in card.wheels]
    P[lay["points"]] = geo.covered_points(terrain)
    P[lay["pieces"]] = [float(on) for shape in geo.shapes for on in geo.covered_pieces(terrain)[shape.name]]
    return P


@dataclasses.dataclass
class RobotProblem:
    """A robot card's 3-D optimisation problem for :func:`optim.loop.run`: the NLP of
    :mod:`optim.robot_nlp` with the contact sets as parameters, the screened points
    polished where ``searching``, else the starts evaluated exactly, each continued across
    its sets' boundaries (:func:`_solve_from`), and the verification of
    :func:`optim.robot_verification.verify_candidate`."""

    card: RobotCard
    nlp: RobotNLP
    geo: Geometry
    terrain: Terrain
    speed: float
    sense: float
    p: np.ndarray
    indicator: str
    symmetric: bool
    seen: list = dataclasses.field(default_factory=list)
    objective: str = "max"
    count: int = DEFAULT_STARTS_3D
    solvers: tuple[str, ...] = SOLVERS
    jit: bool = False
    searching: bool = False
    #: Explicit starts (the NLP's joint variables, rad, shape (k, n_variables)), solved
    #: instead of the deterministic ones; ``None`` for those.
    starts: np.ndarray | None = None
    #: ``(index, joints, Indicators3D)`` of every start that could be evaluated (``None``
    #: before the starts are evaluated), and why the others could not.
    evaluated: list | None = None
    start_errors: list = dataclasses.field(default_factory=list)
    #: ``(index, x0, ContactSets)`` per evaluated start.
    chains: list = dataclasses.field(default_factory=list)

    @property
    def ctx(self) -> SetContext:
        """The sets' context: mirror images move together when left and right are tied on a symmetric slope."""
        return SetContext(self.card, self.nlp, self.geo, self.symmetric and self.terrain.symmetric)

    def parameters(self, sets: ContactSets) -> np.ndarray:
        """The NLP parameters for ``sets``."""
        return _parameters(self.card, self.geo, self.terrain, self.speed, self.sense, self.p, sets)

    def bounds(self, sets: ContactSets, x: np.ndarray, P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The bounds of ``g`` for ``sets``, without the equalities the others imply at ``x``."""
        return self.nlp.independent(x, P, self.nlp.bounds(sets.support, touch_equalities(self.ctx, sets)))

    def _evaluate_starts(self) -> None:
        """Evaluate every start once (its resting pose and impact, hence its contact sets);
        the NLP is rebuilt where a start touches the slope with a wheel it did not expect."""
        if self.evaluated is not None:
            return
        self.evaluated = []
        starts = (_starts(self, self.objective, self.count, self.solvers, self.jit, self.searching)
                  if self.starts is None else self.starts)
        for k, q in enumerate(starts):
            try:
                self.evaluated.append((k, q, evaluate3d(self.card, self.terrain, joint_values(self.nlp, q), self.speed,
                                                        self.p)))
            except AdmissibleError as exc:
                self.start_errors.append(f"start {k}: {exc}")
        touching = {w for _, _, ind in self.evaluated for w in ind.pose.touching}
        if not touching <= set(self.nlp.slope_wheels):
            wheels = tuple(w.name for w in self.card.wheels if w.name in touching | set(self.nlp.slope_wheels))
            self.nlp = build_nlp3d(self.card, self.indicator, self.symmetric, wheels, self.jit)
        self.chains = [(k, nlp_start(self, ind, q), sets_of(self.ctx, ind, self.p)) for k, q, ind in self.evaluated]

    def joints(self, q: np.ndarray) -> dict[str, float]:
        """Every given joint's value (rad) for the joint variables ``q``."""
        return joint_values(self.nlp, q)

    def search(self) -> tuple[list[Candidate], int] | None:
        """The best screened points (:mod:`optim.robot_screening`), :data:`POLISHES_3D` of them
        and, with left and right apart, the best tied ones, all polished (with ``searching``,
        where the card's rest can be screened)."""
        if not (self.searching and screenable(self.nlp)):
            return None
        starts = screened_starts(self, POLISHES_3D)
        # Their order after every multistart chain's: ties go to the multistart where it runs too.
        solutions, polished = polish_until_agree(
            range(len(starts)),
            lambda i: _solve_from(self, starts[i][0], starts[i][1], MAX_STARTS + i, self.solvers), self.sense,
            len(starts), len(starts) + 1)
        return solutions, polished

    def multistart(self, searched: tuple[list, int] | None) -> tuple[list[Candidate], int]:
        """Every start solved, added to the search's solutions (where it ran)."""
        self._evaluate_starts()
        solutions = list(searched[0]) if searched is not None else []
        for k, x0, sets in self.chains:
            solutions += _solve_from(self, x0, sets, k, self.solvers)
        return solutions, self.count

    def verify(self, cand: Candidate) -> tuple | Rejection:
        """:func:`optim.robot_verification.verify_candidate` of one candidate."""
        return verify_candidate(self, cand)

    def result(self, verdict: Verdict, solutions: list, starts: int, elapsed_s: float,
               searched: bool) -> OptimisationResult3D:
        """The optimum ``verdict`` found."""
        cand, (ind, joints, violation, binding) = verdict.solution, verdict.verified
        solve, var = cand.run, self.nlp.variables
        return OptimisationResult3D(
            objective=self.objective, indicator=self.indicator, terrain=self.terrain,
            variables={n: float(solve.x[i]) for i, n in enumerate(var.names)},
            joints={j: joints[j] for j in self.card.given}, angle_rad=self.terrain.angle_rad,
            q_rad=np.array([joints[j] for j in self.card.given]), value_J=getattr(ind, self.indicator), indicators=ind,
            status=solve.status, solver=solve.solver, max_violation=violation, binding_constraints=binding,
            solve_time_s=elapsed_s, starts=starts, candidates=len(solutions),
            rejected=tuple(r.reason for r in verdict.rejections), searched=searched)

    def failure(self, verdict: Verdict, solutions: list, starts: int) -> SolveError:
        """The error naming the best solution found and why it did not verify."""
        head = (f"no verified {self.objective}imum of {self.indicator} for {self.card.name!r} on the "
                f"{self.terrain.describe()} from {self.count} starts")
        return failure_error(self, head, solutions, verdict.rejections, self.evaluated or [], self.start_errors)


def nlp_start(problem: RobotProblem, ind: Indicators3D, q: np.ndarray) -> np.ndarray:
    """The NLP's start of joint variables ``q`` (rad) at their evaluated pose ``ind``: ``q``, the pose's
    height (m), roll and pitch (rad), then the card's settling joints (rad)."""
    c = ind.pose.config
    settle = [ind.pose.joints[j] for j in problem.card.settling]
    return np.concatenate([q, [c[2], c[3], c[4]], settle])


def _solve_from(problem: RobotProblem, x0: np.ndarray, sets: ContactSets, order: int, solvers) -> list[Candidate]:
    """Solve from one start's sets, then each neighbouring set whose boundary a solution reached.

    A start whose wheels touch the slope together (and need not, by symmetry) is solved with
    each of them touching alone too: the simultaneous contact is a boundary between those
    sets; so is a rest on every wheel of a robot with more wheels than its pose has
    unknowns, solved with each stance on fewer of them too. A continuation starts from a
    converged point on the boundary of its sets, feasible but for the flipped condition: it
    is solved by the first solver alone. Where that fails the set holds nothing near, and
    the fallback (IPOPT) only spent 70-100 ms proving it locally infeasible.
    """
    alone = splits(problem.ctx, sets) if touch_equalities(problem.ctx, sets).any() else []
    queue = [(x0, s, True) for s in [sets, *alone, *lifts(problem.ctx, sets)]]
    tried: set = set()
    out = []
    while queue and len(tried) < MAX_CONTINUATIONS:
        x, s, start = queue.pop(0)
        key = s.key()
        if key in tried:
            continue
        tried.add(key)
        P = problem.parameters(s)
        lbx, ubx = problem.nlp.variables.lower, problem.nlp.variables.upper
        x = np.clip(x, lbx, ubx)
        bounds = problem.bounds(s, x, P)
        run = problem.nlp.solve(x, P, lbx, ubx, solvers if start else solvers[:1], bounds)
        if not run.success:
            continue
        value, g, config = problem.nlp.values(run.x, P)
        if not np.isfinite(value[0]):
            continue
        out.append(Candidate(float(value[0]), run, (order, len(tried)), s, config))
        # A solution another start already reached has had its neighbours explored.
        if any(k == key and np.max(np.abs(run.x - x_seen)) < 1e-6 for k, x_seen in problem.seen):
            continue
        problem.seen.append((key, run.x))
        slack = problem.nlp.slack(g, bounds[0])
        queue += [(run.x, n, False) for n in neighbours(problem.ctx, slack, s, BINDING_TOLERANCE)]
    return out


def optimise3d(card: RobotCard, terrain: Terrain, objective: str = "max", indicator: str = "Ta",
               speed_m_s: float | None = None, n_starts: int | None = None, symmetric: bool | None = None,
               p: np.ndarray | None = None, solvers: Sequence[str] = SOLVERS, jit: bool = False,
               search: bool | None = None, starts: Sequence[Mapping[str, float]] | None = None
               ) -> OptimisationResult3D:
    """Maximise or minimise an indicator over the given joints of a robot meeting a slope.

    Parameters
    ----------
    card
        The robot (roles say what is locked at impact).
    terrain
        The slope.
    objective, indicator
        ``max``/``min``; ``Ta``, ``Ta_com`` or ``Ta_ul``.
    speed_m_s
        Approach speed, m/s (default: the card's).
    n_starts
        Deterministic starts of the multistart (``None``: :data:`optim.problems.DEFAULT_STARTS_3D`),
        each polished: the optimisation where ``search`` is off (given, it turns the search
        off unless ``search`` is true), and its fallback where nothing the search found verifies.
    symmetric
        Keep the card's joint groups (left and right) together; default: when the terrain
        is symmetric.
    p
        Design parameter values (default: the card's).
    solvers
        NLP solvers tried in turn from each start (:data:`optim.nlp.SOLVERS`).
    jit
        Compile the SQP with the system C compiler (:func:`optim.robot_nlp.build_nlp3d`).
    search
        Screen the joint space and polish its best points (:mod:`optim.robot_screening`,
        :data:`POLISHES_3D`; the multistart where none of those verifies): tens of
        milliseconds where the multistart takes hundreds. ``None`` (the default): the
        search unless ``n_starts`` or ``starts`` is given. Over its sizing's problems (the
        benchmark's, the ``robot3d`` study's and the grid test's) it never ends short of the
        multistart's or the grid's verified optimum (``results/search3d/search3d_sizing.md``).
    starts
        Explicit starts, each the joint values by name (rad) of every joint the optimiser
        sets (with ``symmetric``, a group's start is its members' mean); they replace the
        deterministic starts and the search, as the planar :func:`optim.solve.optimise`'s.

    Raises
    ------
    InputError
        For a bad request; :class:`SolveError` when no start yields a verified optimum.
    """
    check_choice("objective", objective, OBJECTIVES)
    check_choice("indicator", indicator, INDICATORS, " for a robot card in 3-D")
    if not isinstance(search, (bool, type(None))):
        raise InputError(f"search is {search!r}; it must be true or false")
    searched = n_starts is None if search is None else search
    count = check_start_count(DEFAULT_STARTS_3D if n_starts is None else n_starts)
    if not card.given:
        raise InputError(f"{card.name!r} has no joint whose angle is given: nothing to optimise")
    check_angle(terrain.angle_rad, "slope angle", why=STEP_REASON)
    check_jit(jit)
    symmetric = terrain.symmetric if symmetric is None else bool(symmetric)
    speed = card.speed_m_s if speed_m_s is None else check_speed(speed_m_s)
    symmetric = symmetric and bool(card.groups)
    nlp = build_nlp3d(card, indicator, symmetric, jit=jit)
    if starts is not None:
        given, searched = check_joint_starts(nlp.variables.members, starts), False
        count = len(given)
    problem = RobotProblem(card, nlp, geometry(card), terrain,
                           speed, 1.0 if objective == "max" else -1.0,
                           card.parameter_vector() if p is None else np.asarray(p, dtype=float), indicator,
                           symmetric, objective=objective, count=count, solvers=tuple(solvers), jit=bool(jit),
                           searching=searched, starts=None if starts is None else given)
    return run(problem)

