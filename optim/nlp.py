"""Configuration NLPs: maximise or minimise an indicator under the feasibility constraints.

One smooth NLP per candidate set of active ground contacts (see
:mod:`dynamics.symbolic_indicators`): its objective is the indicator for that set and its
constraints are stability, collision, and the LCP's sign conditions that make the set
the consistent one. Solving each set and keeping the best verified optimum handles the
discontinuity of the active set exactly, without smoothing.

The NLP is built with CasADi SX and solved with exact derivatives, first by CasADi's SQP
method with the dense active-set QP solver DAQP (a handful of iterations for these four
to six variables), and where that does not converge, by IPOPT from the same start.
Everything numeric (slope angle, speed, platform parameters, margins, outline) is an NLP
parameter, so each process builds one solver per active set and reuses it for every
problem. What the symbolic model builds (each NLP's objective and named constraints, the
compiled SQP) is kept on disk (:func:`dynamics.jit.stored`, :func:`dynamics.jit.compiled`),
keyed on the code and the NLP's arguments: a process finds it there and builds no
symbolic model (:mod:`optim.nlp_definitions`), and loads only the solvers it runs.

Decision variables: the joint angles ``[RE, RS, FS, FE]`` (rad), and with
``design=True`` also the upper and lower link lengths (m, shared by front and rear
limbs; each link's COM keeps its fractional position along the link).
"""

from __future__ import annotations

import dataclasses
import functools
from typing import Callable, Sequence

import casadi as ca
import numpy as np

from admissible_energy.constraints.families import definitions_key
from admissible_energy.dynamics.buffered import BufferedFunction
from admissible_energy.dynamics.jit import compiled, register_cache, stored
from admissible_energy.dynamics.platform import ImpactConvention, Platform
from admissible_energy.dynamics.solver_output import quiet_solver

from .nlp_builder import margin_slots, per_registry
# The symbolic construction of the NLPs, imported here for the modules that use it.
from .nlp_definitions import (DESIGN_LENGTHS, N_PARAMS, design_parameters, model_expressions,  # noqa: F401
                              nlp_parameter_layout, problem_definition, sign_conditions_definition,
                              terrain_constraints)


#: Solvers tried in turn from a start until one succeeds: a dense active-set SQP
#: (fast: a few iterations, each one small QP), then IPOPT (robust from poor or
#: infeasible starts, and the one that proves infeasibility).
SOLVERS = ("sqpmethod", "ipopt")


@dataclasses.dataclass(frozen=True)
class NLPSolve:
    """One solve of a configuration NLP from one start.

    Attributes
    ----------
    x
        Final decision variables, shape (n_x,).
    success
        Whether a solver converged.
    solver
        The solver that produced ``x`` (the last one tried).
    status
        That solver's return status, e.g. ``"Solve_Succeeded"``.
    attempts
        ``(solver, status)`` of every solver tried, in order.
    iterations
        Iterations over all attempts.
    evaluation_s
        Wall time spent in CasADi function and derivative evaluations, s.
    objective, g
        Objective (``-sense`` times the indicator, J) and constraints at ``x``, as the
        solver computed them there (``x`` is then clipped to its bounds, by rounding).
    """

    x: np.ndarray
    success: bool
    solver: str
    status: str
    attempts: tuple[tuple[str, str], ...]
    iterations: int
    evaluation_s: float
    objective: float = float("nan")
    g: np.ndarray | None = None


class ConfigurationNLP:
    """A configuration NLP, its solvers (built on first use) and the layout of its vectors:
    the one NLP object of the planar and the 3-D models (:class:`optim.robot_nlp.RobotNLP` adds
    the 3-D model's equalities set per solve).

    Everything is made where it is first used: the definition (objective, indicator and
    named constraints, a Function of ``(x, P)`` from the disk cache), the symbolic problem
    (the definition called on fresh symbols) and each solver. A compiled solver found in
    the cache needs no symbolic problem, only the definition's names of the constraints.

    Attributes
    ----------
    key
        The arguments of the NLP's build (``repr``), part of its cache keys.
    constraint_names
        Name of every entry of ``g`` (constraints ``g(x, P) >= 0``).
    n_x
        Number of decision variables (4, or 6 with design lengths).
    n_parameters
        Length of the parameter vector ``P`` (:func:`nlp_parameter_layout`).
    evaluate
        Function ``(x, P) -> (value, g)``: objective indicator (J, unsigned) and constraints
        (also on symbolic arguments).
    values
        ``evaluate`` for numbers: ``values(x, P) -> [value (1,), g (n_g,)]`` as numpy arrays,
        through buffers (:mod:`dynamics.buffered`).
    """

    def __init__(self, name: str, key: str, definition: Callable[[], ca.Function], jit: bool = False,
                 options: dict[str, dict] | None = None, flags: Sequence[str] = ("-O1",)) -> None:
        self.name = name
        self.key = key
        self.jit = jit
        self._options = options or {}
        # -O1 (planar): most of -O3's speed here at a third of its compile time.
        self._flags = tuple(flags)
        self._define = definition
        self._solvers: dict[str, BufferedFunction] = {}

    @classmethod
    def of_problem(cls, name: str, problem: dict[str, ca.SX], constraint_names: Sequence[str]) -> "ConfigurationNLP":
        """The NLP of a symbolic ``problem`` (``x``, ``p``, ``f``, ``g``, ``value``) whose
        constraints are named ``constraint_names``, made in this process (not cached, its
        SQP not compiled: nothing but the expressions would tell another such NLP apart)."""
        definition = ca.Function("definition", [problem["x"], problem["p"]],
                                 [problem["f"], problem["value"], *ca.vertsplit(problem["g"])], ["x", "p"],
                                 ["f", "value", *constraint_names])
        return cls(name, name, lambda: definition)

    @functools.cached_property
    def definition(self) -> ca.Function:
        """``(x, P) -> (f, value, g_1, ..., g_m)``, the constraints' outputs named after them
        (:func:`optim.nlp_definitions.problem_definition`)."""
        return self._define()

    @functools.cached_property
    def constraint_names(self) -> tuple[str, ...]:
        return tuple(self.definition.name_out()[2:])

    @property
    def n_x(self) -> int:
        return int(self.definition.size1_in(0))

    @property
    def n_parameters(self) -> int:
        return int(self.definition.size1_in(1))

    @functools.cached_property
    def problem(self) -> dict[str, ca.SX]:
        """The symbolic problem ``x``, ``p``, ``f``, ``g``, ``value`` (the definition called
        on fresh symbols)."""
        x, P = ca.SX.sym("x", self.n_x), ca.SX.sym("P", self.n_parameters)
        f, value, *g = self.definition(x, P)
        return {"x": x, "p": P, "f": f, "g": ca.vertcat(*g), "value": value}

    @functools.cached_property
    def evaluate(self) -> ca.Function:
        problem = self.problem
        return ca.Function("evaluate", [problem["x"], problem["p"]], [problem["value"], problem["g"]])

    @functools.cached_property
    def values(self) -> BufferedFunction:
        return BufferedFunction(self.evaluate)

    @functools.cached_property
    def _fixed_args(self) -> tuple[np.ndarray, ...]:
        # lbg, ubg and the zero initial multipliers: g >= 0 throughout.
        n_g, n_x = len(self.constraint_names), self.n_x
        return np.zeros(n_g), np.full(n_g, np.inf), np.zeros(n_x), np.zeros(n_g)

    def solver(self, plugin: str) -> ca.Function:
        """The CasADi ``nlpsol`` of this NLP with ``plugin`` (one of :data:`SOLVERS`)."""
        return self._buffered_solver(plugin).function

    def _buffered_solver(self, plugin: str) -> BufferedFunction:
        if plugin not in self._solvers:
            self._solvers[plugin] = build_solver(f"{self.name}_{plugin}", plugin, lambda: self.problem, self.key,
                                                 self.jit, self._flags, self._options.get(plugin, {}))
        return self._solvers[plugin]

    def solve(self, x0: np.ndarray, P: np.ndarray, lbx: np.ndarray, ubx: np.ndarray,
              solvers: Sequence[str] | None = None,
              bounds: tuple[np.ndarray, np.ndarray] | None = None) -> NLPSolve:
        """Solve from ``x0`` with each solver in turn until one succeeds.

        Parameters
        ----------
        x0, lbx, ubx
            Start and bounds of the decision variables, shape (n_x,).
        P
            NLP parameters (:func:`nlp_parameter_layout`; a 3-D NLP's,
            :func:`optim.robot_nlp.parameter_layout`).
        solvers
            Solvers to try, in order (default :data:`SOLVERS`).
        bounds
            Bounds ``lbg``, ``ubg`` of the constraints, shape (n_g,) each (default ``g >= 0``;
            a 3-D NLP's equalities are set per solve, :meth:`optim.robot_nlp.RobotNLP.bounds`).
        """
        lbg, ubg, lam_x, lam_g = self._fixed_args
        if bounds is not None:
            lbg, ubg = bounds
        return solve_in_turn(self._buffered_solver, SOLVERS if solvers is None else solvers,
                             (x0, P, lbx, ubx, lbg, ubg, lam_x, lam_g))


def build_solver(name: str, plugin: str, problem: Callable[[], dict[str, ca.SX]], key: str, jit: bool,
                 flags: Sequence[str], overrides: dict | None = None) -> BufferedFunction:
    """The buffered ``nlpsol`` of ``problem()`` (``x``, ``p``, ``f``, ``g``) with ``plugin``
    and its :data:`SOLVER_OPTIONS` (updated with ``overrides``); with ``jit`` the SQP is
    compiled with ``gcc flags`` (:func:`dynamics.jit.compiled`, cached on disk under
    ``key``, the arguments that decide the problem, with the plugin and its options:
    ``problem`` is called only where the cache has no entry). IPOPT, the fallback, is
    never compiled."""
    options = {**SOLVER_OPTIONS[plugin](), **(overrides or {})}

    def nlpsol(extra: dict) -> ca.Function:
        return ca.nlpsol(name, plugin, {k: v for k, v in problem().items() if k in ("x", "p", "f", "g")},
                         {**options, **extra})

    if jit and plugin == SOLVERS[0]:
        solver = compiled(name, solver_cache_key(key, plugin, options), nlpsol, flags, solver=True)
    else:
        solver = nlpsol({})
    # x, f and g: the multipliers are not read.
    return BufferedFunction(solver, raise_on_failure=False, returned=3)


def solve_in_turn(solver_of: Callable[[str], BufferedFunction], solvers: Sequence[str],
                  args: tuple[np.ndarray, ...]) -> NLPSolve:
    """Run each solver in turn on ``args`` (nlpsol's inputs in order: x0, p, lbx, ubx, lbg,
    ubg, lam_x0, lam_g0) until one converges; its chatter goes to the solver log."""
    attempts, iterations, evaluation_s, ok = [], 0, 0.0, False
    for plugin in solvers:
        solver = solver_of(plugin)
        with quiet_solver():
            x, f, g = solver(*args)
        stats = _stats(solver)
        status = str(stats["return_status"])
        attempts.append((plugin, status))
        iterations += int(stats["iter_count"])
        if RECORD_TIME:
            evaluation_s += sum(v for k, v in stats.items() if k.startswith("t_wall_nlp"))
        ok = _converged(plugin, stats)
        if ok:
            break
    lbx, ubx = args[2], args[3]
    return NLPSolve(np.clip(x, lbx, ubx), ok, plugin, status, tuple(attempts), iterations, evaluation_s,
                    float(f[0]), g)


def solver_cache_key(key: str, plugin: str, options: dict) -> str:
    """What decides a compiled solver besides the code: the arguments of its problem's
    build (``key``), the plugin and its options (the key of :func:`dynamics.jit.compiled`)."""
    return "\0".join([key, plugin, repr(sorted(options.items()))])


@per_registry(64)
def build_nlp(indicator: str, active: tuple[bool, bool], n_corners: int, design: bool = False,
              convention: ImpactConvention = ImpactConvention(), jit: bool = False) -> ConfigurationNLP:
    """The NLP for one indicator and one active set (once per process; its parts are
    made on first use, from the disk cache where this code made them before).

    Parameters
    ----------
    indicator
        ``"Ta"``, ``"Ta_com"`` or ``"Ta_ul"``.
    active
        Active ground contacts (front_ground, rear_ground).
    n_corners
        Number of body outline corners.
    design
        Whether the link lengths are decision variables too.
    convention
        How the wheels enter the impact (rolling before, spins locked or free).
    jit
        Compile the SQP with the system C compiler (:mod:`dynamics.jit`, ``-O1``):
        about two seconds of compiling per NLP, once per machine (the code is kept on
        disk); each solve is then about four times faster. IPOPT, the fallback, is not
        compiled.
    """
    active = (bool(active[0]), bool(active[1]))
    name = f"nlp_{indicator}_{int(active[0])}{int(active[1])}"
    # The families defined outside constraints (by name and definition) and the margins' entries of P decide it too.
    registry = (definitions_key(), _margins())
    key = repr((indicator, active, int(n_corners), bool(design), convention, *registry))

    def build() -> ca.Function:
        # Made on first use: a registry changed since would be built and kept under this key.
        if (definitions_key(), _margins()) != registry:
            raise RuntimeError(f"the constraint families changed after {name} was made; make it again (build_nlp)")
        return problem_definition(indicator, active, n_corners, design, convention)

    def definition() -> ca.Function:
        return stored(f"{name}_definition", key, build)

    return ConfigurationNLP(f"{name}{'_jit' if jit else ''}", key, definition, jit,
                            None if design else CONFIGURATION_OPTIONS)


@per_registry(8)
def sign_function(n_corners: int, design: bool = False,
                  convention: ImpactConvention = ImpactConvention()) -> BufferedFunction:
    """``(x, P) -> s``, shape (4,): the smallest LCP sign condition of each candidate active
    set (:data:`dynamics.symbolic_indicators.ACTIVE_SETS` order) at ``x``; the set is
    consistent where its entry is >= 0 (NaN where its linear solve is singular).

    One call tells which set's NLP to start from, instead of one call of every NLP. From
    the disk cache where this code built it before (:func:`dynamics.jit.stored`).
    """
    key = repr((int(n_corners), bool(design), convention, _margins()))
    return BufferedFunction(stored("sign_conditions", key,
                                   lambda: sign_conditions_definition(n_corners, design, convention)))


def _margins() -> tuple[tuple[str, str], ...]:
    """The planar NLPs' margin entries of ``P`` (:func:`optim.nlp_builder.margin_slots`): a
    family's margin added changes the layout, and so the cached definitions' key."""
    return tuple(margin_slots(Platform).items())


def _converged(plugin: str, stats: dict) -> bool:
    """Whether a solve counts as converged."""
    if plugin == "sqpmethod":
        # Only convergence to its own tolerances counts (a stalled line search or a
        # vanishing step is a failure, handed on to IPOPT).
        return bool(stats["success"]) and stats["return_status"] == "Solve_Succeeded"
    return bool(stats["success"])


def _stats(solver: BufferedFunction) -> dict:
    """The solver's statistics; a run that reported an error, or whose statistics cannot
    be read, counts as failed."""
    failed = {"return_status": "Evaluation_Failed", "success": False, "iter_count": 0}
    if not solver.succeeded():
        # CasADi 3.8's sqpmethod ends this way when a QP fails; its status is then unset.
        return failed
    try:
        return solver.stats() if RECORD_TIME else solver.raw_stats()
    except RuntimeError:
        return failed


#: Whether solvers time their function evaluations (``NLPSolve.evaluation_s``). Off by
#: default: the timers make reading a solve's statistics twice as slow, and only a
#: profile of the solver needs them (set before the NLPs are built).
RECORD_TIME = False


def _sqp_options() -> dict:
    return {
        "record_time": RECORD_TIME,
        "qpsol": "daqp",
        # DAQP's default primal tolerance (1e-6) lets steps cross joint limits by more
        # than the SQP's own tolerance, which then stalls in the line search.
        "qpsol_options": {"error_on_fail": False, "daqp": {"primal_tol": 1e-12, "dual_tol": 1e-12}},
        # T_a is not concave: the exact Hessian is made positive definite per step, its
        # negative eigenvalues clipped (planar configuration NLPs reflect them:
        # CONFIGURATION_OPTIONS).
        "convexify_strategy": "eigen-clip",
        # The eigendecomposition behind the clipping is iterative; its default 50 sweeps
        # leave 3-D Hessians (12 x 12) unconverged in one solve out of eight, which
        # then fails at its first step (and went to IPOPT).
        "max_iter_eig": 1000,
        # The LCP sign conditions come from linear solves whose rounding leaves the
        # primal and dual residuals hovering at 1e-9 to 3e-8 after convergence: at 1e-9
        # the SQP ran out of iterations on converged solutions (and handed them to IPOPT).
        "tol_pr": 1e-8,
        "tol_du": 1e-8,
        # At a vertex of the joint limits the step vanishes one iteration before the
        # multipliers settle; a larger floor ends there without convergence.
        "min_step_size": 1e-16,
        # Converged solves take 4-15 iterations; beyond 50 it is handed to IPOPT.
        "max_iter": 50,
        "error_on_fail": False,
        "print_time": False,
        "print_header": False,
        "print_iteration": False,
        "print_status": False,
    }


def _ipopt_options() -> dict:
    return {
        "record_time": RECORD_TIME,
        "print_time": False,
        "ipopt.print_level": 0,
        "ipopt.sb": "yes",
        "ipopt.tol": 1e-9,
        "ipopt.constr_viol_tol": 1e-9,
        "ipopt.max_iter": 300,
        # Bounds are joint limits: do not let IPOPT relax them.
        "ipopt.bound_relax_factor": 0.0,
        # Optima of T_a often sit on joint limits; the default initial barrier (0.1) pulls
        # the first iterates so far inside that they fall into another basin.
        "ipopt.mu_init": 1e-4,
    }


register_cache(build_nlp.cache_clear)
register_cache(sign_function.cache_clear)

#: Options of each of :data:`SOLVERS`, made fresh on each call.
SOLVER_OPTIONS = {"sqpmethod": _sqp_options, "ipopt": _ipopt_options}

#: What the planar configuration NLPs change in :data:`SOLVER_OPTIONS`. Clipping the Hessian's negative
#: eigenvalues to zero leaves directions of no curvature, along which the SQP's steps ran
#: from one joint limit to the other and back until it gave up; reflecting them keeps
#: the steps to the curvature's scale. Over 66 planar problems (three indicators, max and
#: min, 15-65 deg) that cut IPOPT fallbacks from 49 to 6 and SQP iterations by 28 %, with
#: the same optima (to 6e-10 J). The design NLPs (link lengths free too) and the 3-D NLPs
#: keep clipping: reflecting lost the best link lengths of a design test, and in 3-D it
#: doubled the fallbacks and found two worse optima among 43 problems.
CONFIGURATION_OPTIONS = {"sqpmethod": {"convexify_strategy": "eigen-reflect"}}
