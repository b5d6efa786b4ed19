"""Benchmark: the toolkit against what a Python user would write instead, and against the limit.

``admissible benchmark [--output DIR] [--quick]`` measures, side by side in one run, on
one machine:

1. Configuration NLP solves. The toolkit (:func:`optim.solve.optimise`: IPOPT with exact
   CasADi derivatives on the NLP of each active set it visits, optimum verified) against the
   peer a user would write without it: the Pinocchio model (mass matrix by CRBA, contact
   rows from frame Jacobians), the impact by LCP enumeration, T_a by the projectors of
   :mod:`dynamics.indicators`, and ``scipy.optimize.minimize(method="SLSQP")`` with
   finite-difference gradients, on the same problems, constraints
   (:func:`optim.solve.reference_constraints`; joint limits as bounds) and starts
   (:func:`optim.solve.default_starts`).
2. Batch indicator evaluation: :mod:`dynamics.batch` (one CasADi Function mapped over
   the configurations) against a per-configuration Pinocchio + numpy loop, and both
   against a floating-point limit (operations per evaluation over the core's peak).
3. Table 5.1 end to end: ``admissible table-5-1`` as a fresh process.
4. Growth: solve time against the number of starts; sweep time against sweep size and
   workers when :mod:`studies.sweep` provides a sweep; and the sweep of the targets,
   ``admissible sweep`` over 5 x 5 x 5 angles and link lengths as a fresh process, with 1
   and with 2 workers.

Every time is wall-clock (``time.perf_counter``) in s; batch rows also note the process
CPU time, which tells what the cores delivered when other processes shared them. Each
row of the CSV compares a
*subject* (the toolkit path) with a *reference* (the baseline, or the floating-point
limit): ``subject_s`` and ``reference_s`` are times per item (one solve, one
configuration) and ``ratio = reference_s / subject_s`` (> 1: the subject is faster;
against the limit it is the fraction of the limit attained).
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import datetime
import importlib.metadata
import importlib.util
import math
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any, Callable, Iterator, Sequence
from unittest import mock

import numpy as np

from dynamics.errors import AdmissibleError, SolveError
from dynamics.impact import solve_enumeration
from dynamics.indicators import LOCK_ROWS, admissible_energy, evaluate, impact_problem
from dynamics.platform import JOINTS, Platform, load_platform
from dynamics.reference import PinocchioReference, reference_for

from .atomic import write_text, write_with

COLUMNS: tuple[str, ...] = (
    "section", "case", "size", "workers",
    "subject", "subject_n", "subject_total_s", "subject_s",
    "reference", "reference_n", "reference_total_s", "reference_s",
    "ratio", "subject_value_J", "reference_value_J", "note",
)
PACKAGES: dict[str, str] = {
    "casadi": "casadi", "pinocchio": "pin", "numpy": "numpy", "scipy": "scipy", "cvxpy": "cvxpy",
    "clarabel": "clarabel",
}
#: Two optima agree when their T_a differ by at most this, J.
SAME_OPTIMUM_J = 1e-4
#: A baseline optimum counts when its constraint violation on Pinocchio points is at most this.
FEASIBLE_TOLERANCE = 1e-6
NLP_SPEEDUP_TARGET = 20.0
BATCH_RATE_TARGET = 1e5
TABLE_TIME_TARGET_S = 10.0
GRID_TIME_TARGET_S = 120.0
GRID_SPEEDUP_TARGET = 1.6
#: The sweep of the targets (``admissible sweep`` ranges: angles deg, upper and lower link m).
TARGET_GRID = ("20:40:5", "0.06:0.14:5", "0.06:0.15:5")
GRID_WORKERS = (1, 2)
#: Objective value the baseline returns where the model is undefined (pose error), J.
BASELINE_PENALTY_J = 1e3
SLSQP_OPTIONS: dict[str, float] = {"ftol": 1e-9, "maxiter": 200}
BENCHMARK_SEED = 20240920
BATCH_ANGLE_DEG = 35.0
TOOLKIT_SOLVE = "toolkit optimise, 1 start (its active-set NLPs + verification)"
BASELINE_SOLVE = "SLSQP on Pinocchio + LCP enumeration, FD gradients"
PINOCCHIO_LOOP = "Pinocchio + numpy loop (CRBA, Jacobians, LCP enumeration, projectors)"


@dataclasses.dataclass(frozen=True)
class Sizes:
    """How much the benchmark measures.

    Attributes
    ----------
    objectives, angles_deg
        NLP problems: every objective at every slope angle (deg), indicator T_a.
    n_starts
        Starts per NLP problem (:func:`optim.solve.default_starts`).
    repeats
        Timings per measurement; the minimum is kept (the least disturbed by other load).
    growth_starts
        Numbers of starts of the growth study.
    batch_n
        Configurations of the batch evaluation.
    loop_n
        Configurations of the Pinocchio loop (its rate is extrapolated).
    matmul_n
        Matrix size of the single-thread matmul that measures the practical peak.
    table_timeout_s
        Time allowed for the Table 5.1 command, s.
    sweep_sizes, sweep_workers, sweep_starts
        Grid points, worker counts and starts per point of the sweep growth study.
    grid, grid_repeats, grid_timeout_s
        ``admissible sweep`` ranges (angles, upper links, lower links) of the sweep timed
        with 1 and 2 workers, runs of each, and time allowed for one run, s.
    """

    objectives: tuple[str, ...]
    angles_deg: tuple[float, ...]
    n_starts: int
    repeats: int
    growth_starts: tuple[int, ...]
    batch_n: int
    loop_n: int
    matmul_n: int
    table_timeout_s: float
    sweep_sizes: tuple[int, ...]
    sweep_workers: tuple[int, ...]
    sweep_starts: int
    grid: tuple[str, str, str]
    grid_repeats: int
    grid_timeout_s: float


FULL = Sizes(("max", "min"), (25.0, 35.0, 40.0), 8, 3, (1, 2, 4, 8, 16), 100_000, 2000, 2000, 300.0,
             (4, 8, 16), (1, 2), 4, TARGET_GRID, 2, 900.0)
QUICK = Sizes(("max",), (35.0,), 2, 1, (1, 2), 2000, 100, 600, 30.0, (2,), (1, 2), 1, ("30:40:2", "0.1", "0.1"), 1,
              120.0)


@dataclasses.dataclass(frozen=True)
class Row:
    """One measurement: a subject timed against a reference (see the module docstring).

    Attributes
    ----------
    section, case
        What is measured.
    subject, subject_n, subject_total_s
        Label of the timed toolkit path, items it processed, its total wall time (s).
    reference, reference_n, reference_total_s
        The same for the reference (empty label and NaN when there is none).
    size, workers
        Problem size (starts, configurations, sweep points) and workers, where they apply.
    subject_value_J, reference_value_J
        Values reached (e.g. the T_a optima), J.
    note
        Free text: outcome, status, reason a measurement is not available.
    """

    section: str
    case: str
    subject: str
    subject_n: float
    subject_total_s: float
    reference: str = ""
    reference_n: float = math.nan
    reference_total_s: float = math.nan
    size: float = math.nan
    workers: float = math.nan
    subject_value_J: float = math.nan
    reference_value_J: float = math.nan
    note: str = ""

    @property
    def subject_s(self) -> float:
        """Subject time per item, s."""
        return self.subject_total_s / self.subject_n

    @property
    def reference_s(self) -> float:
        """Reference time per item, s."""
        return self.reference_total_s / self.reference_n

    @property
    def ratio(self) -> float:
        """``reference_s / subject_s``; NaN without a reference."""
        return self.reference_s / self.subject_s

    def record(self) -> dict[str, Any]:
        """The row as a dict in :data:`COLUMNS` order."""
        values = dataclasses.asdict(self)
        values.update(subject_s=self.subject_s, reference_s=self.reference_s, ratio=self.ratio)
        return {c: values[c] for c in COLUMNS}


@dataclasses.dataclass
class Section:
    """Result of one part of the benchmark.

    Attributes
    ----------
    rows
        Measurements for the CSV.
    markdown
        The section of the report.
    summary
        Headline figures by name, for the targets.
    """

    rows: list[Row]
    markdown: str
    summary: dict[str, Any]


# ---------------------------------------------------------------------------- machine


def _cpuinfo() -> dict[str, str]:
    """First processor's fields of /proc/cpuinfo (empty where unavailable)."""
    try:
        text = Path("/proc/cpuinfo").read_text(encoding="utf-8")
    except OSError:
        return {}
    fields: dict[str, str] = {}
    for line in text.split("\n\n")[0].splitlines():
        key, _, value = line.partition(":")
        fields[key.strip()] = value.strip()
    return fields


def _package_version(dist: str) -> str:
    try:
        return importlib.metadata.version(dist)
    except importlib.metadata.PackageNotFoundError:
        return "not installed"


def machine_info() -> dict[str, Any]:
    """CPU model, clock (MHz), vector units, cores, load, Python and package versions, date."""
    cpu = _cpuinfo()
    flags = set(cpu.get("flags", "").split())
    vector = "AVX-512" if "avx512f" in flags else "AVX2" if "avx2" in flags else "SSE2"
    try:
        usable = len(os.sched_getaffinity(0))
    except AttributeError:
        usable = os.cpu_count() or 1
    return {
        "cpu": cpu.get("model name", "unknown"),
        "clock_mhz": float(cpu.get("cpu MHz", "nan")),
        "vector": vector,
        "fma": "fma" in flags,
        "cores": os.cpu_count() or 1,
        "usable_cores": usable,
        "load_average": os.getloadavg() if hasattr(os, "getloadavg") else (math.nan,) * 3,
        "python": sys.version.split()[0],
        "packages": {name: _package_version(dist) for name, dist in PACKAGES.items()},
        "date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
    }


def theoretical_peak_flops(info: dict[str, Any]) -> float:
    """Per-core peak double-precision rate, flop/s: clock x doubles per vector x 2 (FMA)
    x 2 FMA units (assumed; server cores of this class have two)."""
    doubles = {"AVX-512": 8, "AVX2": 4, "SSE2": 2}[info["vector"]]
    fma = 2 if info["fma"] else 1
    return info["clock_mhz"] * 1e6 * doubles * fma * 2


def measured_peak_flops(n: int) -> float:
    """Single-thread numpy matmul rate (flop/s, best of 3) in a fresh process with BLAS on one thread."""
    code = (
        "import time, numpy as np\n"
        f"n = {n}\n"
        "rng = np.random.default_rng(0); a = rng.random((n, n)); b = rng.random((n, n)); a @ b\n"
        "best = min(((t := time.perf_counter()), a @ b, time.perf_counter() - t)[2] for _ in range(3))\n"
        "print(2 * n**3 / best)\n"
    )
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True, timeout=300)
    return float(out.stdout.strip())


# ---------------------------------------------------------------------------- baseline


def pinocchio_ta(ref: PinocchioReference, q: np.ndarray, angle_rad: float, speed_m_s: float, rolling: bool) -> float:
    """T_a (J) of one configuration the way a user without the toolkit computes it.

    Contact pose, mass matrix (CRBA) and contact rows (frame Jacobians) from Pinocchio,
    the impact by LCP enumeration, T_a from the mass-orthogonal projector.

    Raises
    ------
    PoseError, ImpactError
        Undefined pose, or no consistent active set.
    """
    g = ref.contact_pose(q)
    M = ref.mass_matrix(g)
    A = ref.contact_rows(g, angle_rad)
    r_rear, r_front = ref.radii_m
    spins = (-speed_m_s / r_rear, -speed_m_s / r_front) if rolling else (0.0, 0.0)
    v1 = np.array([speed_m_s, 0, 0, 0, 0, 0, 0, *spins])
    impact = solve_enumeration(impact_problem(M, A, v1))
    rows = np.vstack([A[:1], A[1:][impact.active_ineq], LOCK_ROWS])
    return admissible_energy(M, rows, v1)[0]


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
    """

    q: np.ndarray | None
    time_s: float
    detail: str


def _joint_bounds(platform: Platform) -> list[tuple[float, float]]:
    return [platform.joint_limits_rad[j] for j in JOINTS]


def slsqp_solve(platform: Platform, problem: Problem, x0: np.ndarray) -> Outcome:
    """The baseline: SLSQP with finite-difference gradients on the Pinocchio T_a.

    Constraints are those of :func:`optim.solve.reference_constraints` except the joint
    limits, which are bounds. Where the model is undefined the objective returns
    :data:`BASELINE_PENALTY_J` and the constraints return -1.
    """
    from scipy.optimize import minimize

    from optim.solve import reference_constraints

    ref = reference_for(platform)
    bounds = _joint_bounds(platform)
    x0 = np.clip(x0, [b[0] for b in bounds], [b[1] for b in bounds])
    names = [n for n in reference_constraints(platform, x0, problem.angle_rad) if not n.endswith(("_lower", "_upper"))]

    def objective(q: np.ndarray) -> float:
        try:
            return -problem.sense * pinocchio_ta(ref, q, problem.angle_rad, platform.speed_m_s, platform.wheels_rolling)
        except AdmissibleError:
            return BASELINE_PENALTY_J

    def constraints(q: np.ndarray) -> np.ndarray:
        try:
            values = reference_constraints(platform, q, problem.angle_rad)
        except AdmissibleError:
            return -np.ones(len(names))
        return np.array([values[n] for n in names])

    t0 = time.perf_counter()
    res = minimize(objective, x0, method="SLSQP", bounds=bounds, constraints=[{"type": "ineq", "fun": constraints}],
                   options=SLSQP_OPTIONS)
    elapsed = time.perf_counter() - t0
    return Outcome(np.asarray(res.x), elapsed, f"{'success' if res.success else 'failed'}: {res.message}")


def toolkit_solve(platform: Platform, problem: Problem, x0: np.ndarray) -> Outcome:
    """The toolkit from one start: :func:`optim.solve.optimise` with ``starts=x0[None]``."""
    from optim.solve import optimise

    t0 = time.perf_counter()
    try:
        result = optimise(platform, problem.objective, problem.angle_rad, "Ta", starts=x0[None, :])
    except SolveError as exc:
        return Outcome(None, time.perf_counter() - t0, f"failed: {exc.status}")
    return Outcome(result.q_rad, time.perf_counter() - t0, result.status)


def judged_value(platform: Platform, problem: Problem, q: np.ndarray | None) -> float:
    """T_a (J) at ``q`` by one judge for both solvers (LCP enumeration), NaN if ``q`` is
    missing, undefined or violates a constraint on the Pinocchio points."""
    from optim.solve import reference_constraints

    if q is None:
        return math.nan
    try:
        cons = reference_constraints(platform, q, problem.angle_rad)
        value = evaluate(platform, q, problem.angle_rad, method="enumeration").Ta
    except AdmissibleError:
        return math.nan
    return value if min(cons.values()) >= -FEASIBLE_TOLERANCE else math.nan


def _timed_min(run: Callable[[], Outcome], repeats: int) -> Outcome:
    """Run ``repeats`` times; the last outcome with the smallest time."""
    outcomes = [run() for _ in range(repeats)]
    return dataclasses.replace(outcomes[-1], time_s=min(o.time_s for o in outcomes))


# ---------------------------------------------------------------------------- 1. NLP


def _best(values: Sequence[float], sense: float) -> float:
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


def _problem_rows(platform: Platform, problem: Problem, starts: np.ndarray, repeats: int) -> list[Row]:
    """Per-start rows (toolkit and baseline interleaved, same start) and the best-of-starts row."""
    rows = []
    for k, x0 in enumerate(starts):
        ours = _timed_min(lambda: toolkit_solve(platform, problem, x0), repeats)
        theirs = _timed_min(lambda: slsqp_solve(platform, problem, x0), repeats)
        rows.append(Row(
            "nlp_start", f"{problem.name}, start {k}", TOOLKIT_SOLVE, 1, ours.time_s, BASELINE_SOLVE, 1, theirs.time_s,
            size=1, workers=1, subject_value_J=judged_value(platform, problem, ours.q),
            reference_value_J=judged_value(platform, problem, theirs.q),
            note=f"toolkit {ours.detail}; baseline {theirs.detail}",
        ))
    best_ours = _best([r.subject_value_J for r in rows], problem.sense)
    best_theirs = _best([r.reference_value_J for r in rows], problem.sense)
    rows.append(Row(
        "nlp_best", problem.name, TOOLKIT_SOLVE, len(starts), sum(r.subject_total_s for r in rows),
        BASELINE_SOLVE, len(starts), sum(r.reference_total_s for r in rows), size=len(starts), workers=1,
        subject_value_J=best_ours, reference_value_J=best_theirs,
        note=compare_optima(best_ours, best_theirs, problem.sense),
    ))
    return rows


def _warm_up(platform: Platform) -> float:
    """Build the CasADi NLPs once (s, wall) without touching the solver cache, then warm it."""
    from optim.indicators_sx import ACTIVE_SETS
    from optim.nlp import build_nlp

    n = len(platform.outline_m)
    t0 = time.perf_counter()
    for active in ACTIVE_SETS:
        build_nlp.__wrapped__("Ta", active, n, False, platform.wheels_rolling)
    build_s = time.perf_counter() - t0
    for active in ACTIVE_SETS:
        build_nlp("Ta", active, n, False, platform.wheels_rolling)
    reference_for(platform)
    return build_s


def nlp_section(platform: Platform, sizes: Sizes) -> Section:
    """Toolkit vs SLSQP baseline on every problem, start by start."""
    from optim.solve import default_starts

    build_s = _warm_up(platform)
    starts = default_starts(platform, sizes.n_starts)
    problems = [Problem(o, a) for o in sizes.objectives for a in sizes.angles_deg]
    rows = [r for p in problems for r in _problem_rows(platform, p, starts, sizes.repeats)]
    rows.append(Row("nlp_setup", "CasADi build of the 4 T_a NLPs (once per process)", "casadi nlpsol build", 1,
                    build_s))
    per_start = [r for r in rows if r.section == "nlp_start"]
    best = [r for r in rows if r.section == "nlp_best"]
    median_ratio = statistics.median(r.ratio for r in per_start)
    optimum_ok = all(r.note == "same" or r.note.startswith("toolkit better") for r in best)
    summary = {"median_ratio": median_ratio, "optimum_ok": optimum_ok, "build_s": build_s,
               "toolkit_mean_s": statistics.fmean(r.subject_s for r in per_start),
               "baseline_mean_s": statistics.fmean(r.reference_s for r in per_start)}
    return Section(rows, _nlp_markdown(rows, summary, sizes), summary)


def _nlp_markdown(rows: list[Row], summary: dict[str, Any], sizes: Sizes) -> str:
    lines = [
        "## 1. NLP solves: toolkit vs SLSQP baseline",
        "",
        f"Problems: every objective x slope angle, indicator T_a, default platform; {sizes.n_starts} starts each "
        f"(`optim.solve.default_starts`), every timing the minimum of {sizes.repeats}, toolkit and baseline run "
        "alternately from the same start.",
        "",
        "* **Toolkit, per start**: one call `optimise(..., starts=x0[None])`, its whole cost for one start: "
        "every NLP it solves from that start (IPOPT, exact CasADi derivatives; one NLP per active set it "
        "visits, see the profile below for how many) and the independent verification of its optimum (impact "
        "QP + constraints on Pinocchio points). The one-off CasADi build of the NLPs "
        f"({summary['build_s']:.2f} s per process) is excluded and reported separately.",
        "* **Baseline, per start**: one `scipy.optimize.minimize(method=\"SLSQP\")` run "
        f"(options {SLSQP_OPTIONS}, finite-difference gradients) on T_a from Pinocchio (CRBA, frame "
        "Jacobians) with the impact by LCP enumeration inside the objective (so one run covers every active set, "
        "nonsmoothly), constraints `reference_constraints` with the joint limits as bounds; no verification. "
        "The Pinocchio model build is cached and excluded.",
        f"* Both optima are judged by one judge: T_a by LCP enumeration, feasible if the violation on Pinocchio "
        f"points is at most {FEASIBLE_TOLERANCE:g}; equal within {SAME_OPTIMUM_J:g} J.",
        "",
        "| problem | toolkit best (J) | baseline best (J) | optimum | toolkit s/start | baseline s/start "
        "| median ratio baseline/toolkit |",
        "|---|---|---|---|---|---|---|",
    ]
    for best in (r for r in rows if r.section == "nlp_best"):
        ratios = [r.ratio for r in rows if r.section == "nlp_start" and r.case.startswith(best.case + ",")]
        lines.append(f"| {best.case} | {best.subject_value_J:.6f} | {best.reference_value_J:.6f} | {best.note} "
                     f"| {best.subject_s:.4f} | {best.reference_s:.4f} | {statistics.median(ratios):.2f} |")
    lines += ["", f"Median per-start time ratio (baseline/toolkit) over all problems and starts: "
              f"**{summary['median_ratio']:.2f}x**; mean time per start: toolkit {summary['toolkit_mean_s']:.4f} s, "
              f"baseline {summary['baseline_mean_s']:.4f} s.", ""]
    return "\n".join(lines)


# ---------------------------------------------------------------------------- toolkit profile


@dataclasses.dataclass
class CallLog:
    """Calls of one kind made inside :func:`optim.solve.optimise`.

    Attributes
    ----------
    wall_s
        Wall time of each call, s.
    callbacks_s
        For IPOPT solves: time spent in CasADi function and derivative evaluations, s.
    iterations, statuses
        For IPOPT solves: iterations and return status of each.
    """

    wall_s: list[float] = dataclasses.field(default_factory=list)
    callbacks_s: list[float] = dataclasses.field(default_factory=list)
    iterations: list[int] = dataclasses.field(default_factory=list)
    statuses: list[str] = dataclasses.field(default_factory=list)


class _TimedCall:
    """A callable (CasADi Function or plain function) that logs the wall time of every call;
    other attributes pass through. For an nlpsol it also logs IPOPT's statistics."""

    def __init__(self, fn: Any, log: CallLog, solver: bool = False) -> None:
        self._fn, self._log, self._solver = fn, log, solver

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        t0 = time.perf_counter()
        out = self._fn(*args, **kwargs)
        self._log.wall_s.append(time.perf_counter() - t0)
        if self._solver:
            stats = self._fn.stats()
            self._log.callbacks_s.append(sum(v for k, v in stats.items() if k.startswith("t_wall_nlp")))
            self._log.iterations.append(int(stats["iter_count"]))
            self._log.statuses.append(str(stats["return_status"]))
        return out

    def __getattr__(self, name: str) -> Any:
        return getattr(self._fn, name)


@contextlib.contextmanager
def _instrumented_optimiser() -> Iterator[dict[str, CallLog]]:
    """Within the block, :func:`optim.solve.optimise` logs its IPOPT solves, its other
    CasADi evaluations and its verifications (by wrapping what it looks up in
    :mod:`optim.solve`: ``build_nlp`` and ``_verify``)."""
    import optim.solve as solve

    logs = {"ipopt": CallLog(), "evaluate": CallLog(), "verify": CallLog()}
    build, verify = solve.build_nlp, solve._verify

    def timed_build(*args: Any, **kwargs: Any) -> Any:
        nlp = build(*args, **kwargs)
        return dataclasses.replace(nlp, solver=_TimedCall(nlp.solver, logs["ipopt"], solver=True),
                                   evaluate=_TimedCall(nlp.evaluate, logs["evaluate"]))

    with mock.patch.object(solve, "build_nlp", timed_build), \
            mock.patch.object(solve, "_verify", _TimedCall(verify, logs["verify"])):
        yield logs


def profile_section(platform: Platform, problem: Problem, starts: np.ndarray, build_s: float) -> Section:
    """Where :func:`optim.solve.optimise` spends its time, one start at a time: IPOPT and
    its interface, CasADi function evaluations, verification, and the rest."""
    import optim.solve as solve

    if not (hasattr(solve, "build_nlp") and hasattr(solve, "_verify")):
        reason = "optim.solve no longer has build_nlp and _verify to time"
        row = Row("profile", "optimise profile", "optimise", 1, math.nan, note=f"not available: {reason}")
        return Section([row], f"### Where a toolkit solve spends its time\n\nNot available: {reason}.\n", {})
    total = 0.0
    with _instrumented_optimiser() as logs:
        for x0 in starts:
            total += toolkit_solve(platform, problem, x0).time_s
    ipopt, evaluate_log, verify = logs["ipopt"], logs["evaluate"], logs["verify"]
    parts = {
        "ipopt": sum(ipopt.wall_s) - sum(ipopt.callbacks_s),
        "callbacks": sum(ipopt.callbacks_s) + sum(evaluate_log.wall_s),
        "verification": sum(verify.wall_s),
    }
    parts["other"] = total - sum(parts.values())
    n = len(starts)
    statuses = _counts_text({s: ipopt.statuses.count(s) for s in set(ipopt.statuses)})
    labels = {
        "ipopt": "IPOPT and its CasADi interface, all but function evaluations",
        "callbacks": "CasADi function and derivative evaluations (in IPOPT and of the solutions)",
        "verification": "verification (impact QP + Pinocchio constraints)",
        "other": "rest of optimise (Python)",
    }
    rows = [Row("profile", f"{problem.name}: {labels[k]}", k, n, v, size=n) for k, v in parts.items()]
    rows.append(Row("profile", f"{problem.name}: whole optimise call", "optimise", n, total, size=n,
                    note=f"{len(ipopt.wall_s)} IPOPT solves ({statuses}), {len(verify.wall_s)} verifications"))
    summary = {"per_start": {k: v / n for k, v in parts.items()}, "labels": labels, "total": total / n,
               "solves": len(ipopt.wall_s) / n, "iterations": statistics.fmean(ipopt.iterations or [0]),
               "statuses": statuses, "verifications": len(verify.wall_s) / n, "build_s": build_s}
    return Section(rows, _profile_markdown(problem, summary), summary)


def _counts_text(counts: dict[str, int]) -> str:
    """``"3 A, 1 B"`` from counts by name."""
    return ", ".join(f"{n} {k}" for k, n in sorted(counts.items()))


def _profile_markdown(problem: Problem, summary: dict[str, Any]) -> str:
    per = summary["per_start"]
    lines = [
        f"### Where a toolkit solve spends its time ({problem.name}, per start)",
        "",
        "`optimise` called one start at a time, as above, with its IPOPT solves, CasADi evaluations and "
        "verifications timed from inside.",
        "",
        "| part | s per start | share |",
        "|---|---|---|",
    ]
    for key, label in summary["labels"].items():
        lines.append(f"| {label} | {per[key]:.4f} | {per[key] / summary['total']:.0%} |")
    lines += ["", f"Per start: {summary['total']:.4f} s, {summary['solves']:.2f} IPOPT solves "
              f"({summary['iterations']:.1f} iterations each on average; statuses: {summary['statuses']}), "
              f"{summary['verifications']:.2f} verifications. One-off CasADi build of the NLPs: "
              f"{summary['build_s']:.2f} s per process.", ""]
    return "\n".join(lines)


# ---------------------------------------------------------------------------- 2. batch


def random_configurations(platform: Platform, n: int, seed: int = BENCHMARK_SEED) -> np.ndarray:
    """Joint angles uniform within the joint limits, shape (n, 4), rad."""
    bounds = np.array(_joint_bounds(platform))
    return bounds[:, 0] + np.random.default_rng(seed).random((n, 4)) * (bounds[:, 1] - bounds[:, 0])


def _time_batch(platform: Platform, q: np.ndarray, angle_rad: float, workers: int, jit: bool,
                repeats: int) -> tuple[float, float, np.ndarray]:
    """Best wall time (s) of one mapped call over every configuration, the process CPU
    time (s) of that call, and the values (J)."""
    import casadi as ca

    from dynamics.batch import mapped_function

    f = mapped_function(len(q), workers, "Ta", platform.wheels_rolling, jit)
    args = (ca.DM(q.T), platform.vector(), angle_rad, platform.speed_m_s)
    f(*args)
    best, cpu = math.inf, math.nan
    for _ in range(repeats):
        c0, t0 = time.process_time(), time.perf_counter()
        out = f(*args)
        wall, used = time.perf_counter() - t0, time.process_time() - c0
        if wall < best:
            best, cpu = wall, used
    return best, cpu, np.asarray(out.full()).ravel()


def _time_loop(platform: Platform, q: np.ndarray, angle_rad: float) -> tuple[float, float, np.ndarray]:
    """Wall and process CPU time (s) of the Pinocchio loop over the configurations, and the values (J)."""
    ref = reference_for(platform)
    values = np.full(len(q), math.nan)
    c0, t0 = time.process_time(), time.perf_counter()
    for i, qi in enumerate(q):
        try:
            values[i] = pinocchio_ta(ref, qi, angle_rad, platform.speed_m_s, platform.wheels_rolling)
        except AdmissibleError:
            pass
    return time.perf_counter() - t0, time.process_time() - c0, values


def operation_counts(f: Any) -> dict[str, int]:
    """Operations of one evaluation of an SX Function by kind: arithmetic (+ - * / neg,
    square, twice), transcendental (sin, cos, sqrt, asin, atan2, ...), logic (comparisons,
    and, if_else) and total."""
    import casadi as ca

    skip = {ca.OP_INPUT, ca.OP_OUTPUT, ca.OP_CONST, ca.OP_PARAMETER}
    transcendental = {getattr(ca, f"OP_{n}") for n in ("SIN", "COS", "TAN", "ASIN", "ACOS", "ATAN", "ATAN2", "SQRT",
                                                         "EXP", "LOG", "POW", "CONSTPOW", "HYPOT")}
    logic = {getattr(ca, f"OP_{n}") for n in ("LE", "LT", "EQ", "NE", "AND", "OR", "NOT", "IF_ELSE_ZERO", "FMAX",
                                                "FMIN", "FABS")}
    counts = {"arithmetic": 0, "transcendental": 0, "logic": 0}
    for k in range(f.n_instructions()):
        op = f.instruction_id(k)
        if op in skip:
            continue
        counts["transcendental" if op in transcendental else "logic" if op in logic else "arithmetic"] += 1
    counts["total"] = sum(counts.values())
    return counts


def _jit_available() -> str:
    """Empty if the CasADi JIT can compile here, else the reason."""
    return "" if shutil.which("gcc") else "no gcc on PATH (the C compiler CasADi's shell JIT calls)"


@dataclasses.dataclass(frozen=True)
class BatchTiming:
    """One batch path timed over every configuration.

    Attributes
    ----------
    wall_s, cpu_s
        Wall time (best of the repeats) and process CPU time of that call, s.
    values
        T_a per configuration, J, shape (n,).
    workers
        Threads of the map.
    """

    wall_s: float
    cpu_s: float
    values: np.ndarray
    workers: int


def _batch_paths(platform: Platform, q: np.ndarray, repeats: int) -> tuple[dict[str, BatchTiming], float, str]:
    """Every batch path by label, the JIT build time (s, NaN if none) and why JIT is missing ("" if not)."""
    from dynamics.batch import batch_function

    angle = math.radians(BATCH_ANGLE_DEG)
    variants = [("CasADi VM", False)]
    jit_note, jit_build_s = _jit_available(), math.nan
    if not jit_note:
        try:
            t0 = time.perf_counter()
            batch_function("Ta", platform.wheels_rolling, True)
            jit_build_s = time.perf_counter() - t0
            variants.append(("CasADi JIT (C, -O3)", True))
        except Exception as exc:  # noqa: BLE001 - any compiler failure only removes the JIT rows
            jit_note = f"JIT failed: {exc}"
    paths = {}
    for label, jit in variants:
        for workers, kind in ((1, "serial map, 1 thread"), (2, "thread map, 2 threads")):
            wall, cpu, values = _time_batch(platform, q, angle, workers, jit, repeats)
            paths[f"{label}, {kind}"] = BatchTiming(wall, cpu, values, workers)
    return paths, jit_build_s, jit_note


def _limit_rows(paths: dict[str, BatchTiming], n: int, loop_n: int, t_loop: float, ops: int,
                peak: float) -> list[Row]:
    """Single-thread paths and the Pinocchio loop against the floating-point limit ``ops / peak``."""
    limit_s = ops / peak
    label = f"floating-point limit: {ops} ops at {peak / 1e9:.1f} GFLOP/s (1-thread matmul)"
    rows = [Row("limit", f"{name} vs floating-point limit", name, n, p.wall_s, label, 1, limit_s, size=n,
                workers=1, note="ratio = fraction of the limit attained")
            for name, p in paths.items() if p.workers == 1]
    rows.append(Row("limit", "Pinocchio loop vs floating-point limit", PINOCCHIO_LOOP, loop_n, t_loop, label, 1,
                    limit_s, size=loop_n, workers=1,
                    note="same operation count: the work the closed form needs, not what the loop does"))
    return rows


def batch_section(platform: Platform, sizes: Sizes, info: dict[str, Any]) -> Section:
    """Batch T_a rates: CasADi map (serial, 2 threads, JIT) vs the Pinocchio loop, and vs the limit."""
    from dynamics.batch import batch_function

    q = random_configurations(platform, sizes.batch_n)
    n, loop_n = len(q), sizes.loop_n
    t_loop, cpu_loop, loop_values = _time_loop(platform, q[:loop_n], math.radians(BATCH_ANGLE_DEG))
    paths, jit_build_s, jit_note = _batch_paths(platform, q, sizes.repeats)
    rows = [Row("batch", name, name, n, p.wall_s, PINOCCHIO_LOOP, loop_n, t_loop, size=n, workers=p.workers,
                note=f"{int(np.isfinite(p.values).sum())} of {n} configurations valid; process CPU time "
                     f"{p.cpu_s:.4g} s (loop {cpu_loop:.4g} s)")
            for name, p in paths.items()]
    counts = operation_counts(batch_function("Ta", platform.wheels_rolling, False))
    peak = measured_peak_flops(sizes.matmul_n)
    rows += _limit_rows(paths, n, loop_n, t_loop, counts["total"], peak)
    serial = paths["CasADi VM, serial map, 1 thread"].values
    both = np.isfinite(loop_values) & np.isfinite(serial[:loop_n])
    one_core = {name: n / p.wall_s for name, p in paths.items() if p.workers == 1}
    cpu_rates = {name: n / p.cpu_s for name, p in paths.items()} | {PINOCCHIO_LOOP: loop_n / cpu_loop}
    summary = {
        "one_core_rates": one_core, "fastest_one_core": max(one_core, key=one_core.get),
        "loop_rate": loop_n / t_loop, "ops": counts, "peak_measured": peak,
        "peak_theoretical": theoretical_peak_flops(info), "jit_build_s": jit_build_s, "jit_note": jit_note,
        "agreement_J": float(np.max(np.abs(loop_values[both] - serial[:loop_n][both]), initial=0.0)),
        "valid": int(np.isfinite(serial).sum()), "n": n, "loop_n": loop_n, "cpu_rates": cpu_rates,
    }
    return Section(rows, _batch_markdown(rows, summary), summary)


def _batch_markdown(rows: list[Row], summary: dict[str, Any]) -> str:
    ops = summary["ops"]
    peak, theo = summary["peak_measured"], summary["peak_theoretical"]
    lines = [
        "## 2. Batch indicator evaluation",
        "",
        f"T_a of {summary['n']} random configurations within the joint limits at {BATCH_ANGLE_DEG:g} deg "
        f"({summary['valid']} valid). Toolkit: `dynamics.batch` (closed-form T_a of the 4 active sets, selected "
        "by the LCP sign conditions with CasADi `if_else`, CSE, mapped over the configurations; one call). "
        f"Baseline: the Pinocchio + numpy loop on the first {summary['loop_n']} configurations, rate extrapolated. "
        f"Largest |difference| between the two on common configurations: {summary['agreement_J']:.2e} J.",
        "",
        "Rates are configurations per second of wall time (the measurement, best of the repeats); the last "
        "column divides by the process CPU time of the same call instead, which is what the cores delivered "
        "while other processes shared them.",
        "",
        "| path | configurations/s | us per configuration | speedup vs Pinocchio loop | configurations per CPU-s |",
        "|---|---|---|---|---|",
    ]
    cpu = summary["cpu_rates"]
    for r in (r for r in rows if r.section == "batch"):
        lines.append(f"| {r.subject} | {1 / r.subject_s:,.0f} | {r.subject_s * 1e6:.2f} | {r.ratio:.0f}x "
                     f"| {cpu[r.subject]:,.0f} |")
    lines.append(f"| {PINOCCHIO_LOOP} | {summary['loop_rate']:,.0f} | {1e6 / summary['loop_rate']:.1f} | 1x "
                 f"| {cpu[PINOCCHIO_LOOP]:,.0f} |")
    if summary["jit_note"]:
        lines += ["", f"JIT rows not measured: {summary['jit_note']}."]
    else:
        lines += ["", f"The JIT build (C code generation and compilation) took {summary['jit_build_s']:.2f} s, "
                  "once; it is not in the rates."]
    lines += [
        "",
        "### Floating-point limit",
        "",
        f"Operations per evaluation (CasADi SX instructions after CSE, inputs/outputs/constants excluded): "
        f"{ops['total']} ({ops['arithmetic']} arithmetic, {ops['transcendental']} transcendental counted as one "
        f"each, {ops['logic']} comparisons/selections). Peak per core: theoretical {theo / 1e9:.1f} GFLOP/s "
        "(clock x vector width x FMA x 2 units, assumed), practical "
        f"{peak / 1e9:.1f} GFLOP/s (single-thread numpy matmul, measured). Limit at the practical peak: "
        f"{ops['total'] / peak * 1e9:.1f} ns per configuration, {peak / ops['total']:,.0f} configurations/s. "
        "The evaluation is scalar, branch-free but dependency-bound code with transcendental functions, "
        "so the vector peak is a far bound.",
        "",
        "| path | configurations/s | fraction of the practical limit | fraction of the theoretical limit |",
        "|---|---|---|---|",
    ]
    for r in (r for r in rows if r.section == "limit"):
        lines.append(f"| {r.subject} | {1 / r.subject_s:,.0f} | {_percent(r.ratio)} "
                     f"| {_percent(ops['total'] / theo / r.subject_s)} |")
    lines.append("")
    return "\n".join(lines)


def _percent(fraction: float) -> str:
    """A fraction as a percentage with three significant digits."""
    return f"{fraction * 100:.3g}%"


# ---------------------------------------------------------------------------- 3. Table 5.1


def _admissible_command() -> list[str]:
    exe = shutil.which("admissible")
    return [exe] if exe else [sys.executable, "-m", "studies.cli"]


def table_section(timeout_s: float) -> Section:
    """Wall time of ``admissible table-5-1 --output TMPDIR`` as a fresh process."""
    case = "admissible table-5-1 end to end (fresh process)"
    if importlib.util.find_spec("studies.table_5_1") is None:
        return _table_result(case, math.nan, "not available: studies/table_5_1.py does not exist")
    with tempfile.TemporaryDirectory(prefix="admissible-table-") as tmp:
        command = [*_admissible_command(), "table-5-1", "--output", tmp]
        t0 = time.perf_counter()
        try:
            done = subprocess.run(command, capture_output=True, text=True, timeout=timeout_s)
        except subprocess.TimeoutExpired:
            return _table_result(case, math.nan, f"not available: timed out after {timeout_s:g} s")
        wall = time.perf_counter() - t0
        produced = sorted(p.name for p in Path(tmp).iterdir())
    if done.returncode != 0:
        last = (done.stderr.strip().splitlines() or ["(no message)"])[-1]
        reason = "command not registered" if "invalid choice" in done.stderr else f"exit code {done.returncode}"
        return _table_result(case, math.nan, f"not available: {reason}: {last}")
    return _table_result(case, wall, f"exit code 0; wrote {', '.join(produced) or 'nothing'}")


def _table_result(case: str, wall: float, note: str) -> Section:
    row = Row("table_5_1", case, "admissible table-5-1", 1, wall, note=note)
    text = f"{wall:.2f} s" if math.isfinite(wall) else "not measured"
    markdown = "\n".join([
        "## 3. Table 5.1 end to end",
        "",
        f"`admissible table-5-1 --output TMPDIR` in a fresh process (interpreter start, imports, CasADi builds, "
        f"every solve, writing): **{text}** ({note}).",
        "",
    ])
    return Section([row], markdown, {"wall_s": wall, "note": note})


# ---------------------------------------------------------------------------- 4. growth


def growth_section(platform: Platform, sizes: Sizes) -> Section:
    """Multistart solve time against the number of starts, toolkit and baseline."""
    from optim.solve import default_starts, optimise

    problem = Problem("max", 35.0)
    rows = []
    for k in sizes.growth_starts:
        starts = default_starts(platform, k)
        t0 = time.perf_counter()
        try:
            result = optimise(platform, problem.objective, problem.angle_rad, "Ta", n_starts=k)
            ours, note = judged_value(platform, problem, result.q_rad), result.status
        except SolveError as exc:
            ours, note = math.nan, f"toolkit failed: {exc.status}"
        t_ours = time.perf_counter() - t0
        outcomes = [slsqp_solve(platform, problem, x0) for x0 in starts]
        theirs = _best([judged_value(platform, problem, o.q) for o in outcomes], problem.sense)
        rows.append(Row("growth_starts", f"{problem.name}, {k} starts", f"toolkit optimise, {k} starts", 1, t_ours,
                        f"SLSQP baseline, {k} starts", 1, sum(o.time_s for o in outcomes), size=k, workers=1,
                        subject_value_J=ours, reference_value_J=theirs,
                        note=f"{note}; optimum {compare_optima(ours, theirs, problem.sense)}"))
    lines = ["## 4. Growth", "", f"### Solve time against the number of starts ({problem.name})", "",
             "| starts | toolkit s | baseline s | ratio | toolkit T_a (J) | baseline T_a (J) |",
             "|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r.size:g} | {r.subject_total_s:.3f} | {r.reference_total_s:.3f} | {r.ratio:.2f} "
                     f"| {r.subject_value_J:.6f} | {r.reference_value_J:.6f} |")
    lines.append("")
    return Section(rows, "\n".join(lines), {})


def sweep_section(sizes: Sizes) -> Section:
    """Sweep wall time against sweep size and workers (:func:`studies.sweep.run_sweep`,
    process backend, built-in platform at its own link lengths, fresh output folders; the
    1-worker run of each size is the reference of the runs with more workers, so their
    ratio is the parallel speedup). The process pool's start-up (forkserver and its
    preloaded imports) is done, and timed, before the runs, so every run finds it alike."""
    run = _sweep_runner()
    if isinstance(run, str):
        row = Row("growth_sweep", "sweep time vs size and workers", "studies.sweep", 1, math.nan,
                  note=f"not available: {run}")
        return Section([row], f"### Sweep time against size and workers\n\nNot available: {run}.\n", {})
    start_method, startup_s = _worker_startup()
    rows = []
    for size in sizes.sweep_sizes:
        serial_s = math.nan
        for workers in sizes.sweep_workers:
            wall, note = run(size, workers, sizes.sweep_starts)
            serial_s = wall if workers == 1 else serial_s
            reference = ("same sweep, 1 worker", size, serial_s) if workers > 1 else ("", math.nan, math.nan)
            rows.append(Row("growth_sweep", f"{size} grid points, {workers} workers", "studies.sweep.run_sweep",
                            size, wall, *reference, size=size, workers=workers, note=note))
    return Section(rows, _sweep_markdown(rows, sizes.sweep_starts, start_method, startup_s), {})


def _worker_startup() -> tuple[str, float]:
    """Start method of the sweep's process pool and the wall time (s) until it first runs a
    task in a new worker: the forkserver's start and preloaded imports when this process
    has not started it yet, next to nothing after; one bare interpreter start with spawn."""
    import concurrent.futures

    from . import backends, sweep

    t0 = time.perf_counter()
    context = backends.worker_context(sweep.run_task)
    with concurrent.futures.ProcessPoolExecutor(1, mp_context=context) as pool:
        pool.submit(os.getpid).result()
    return context.get_start_method(), time.perf_counter() - t0


def _sweep_runner() -> Callable[[int, int, int], tuple[float, str]] | str:
    """A function ``(grid points, workers, starts) -> (wall s, note)`` running a sweep, or why there is none."""
    if importlib.util.find_spec("studies.sweep") is None:
        return "studies/sweep.py does not exist"
    from . import sweep

    if not all(hasattr(sweep, name) for name in ("run_sweep", "SweepSpec")):
        return "studies/sweep.py has no run_sweep(SweepSpec, ...)"
    from optim.design import own_link_lengths

    own = own_link_lengths(load_platform())
    if own is None:
        return "the default platform's limbs differ, so it has no single pair of link lengths to sweep"

    def run(size: int, workers: int, starts: int) -> tuple[float, str]:
        spec = sweep.SweepSpec(tuple(np.linspace(20.0, 45.0, size)), (own[0],), (own[1],), ("max",), "Ta", starts)
        with tempfile.TemporaryDirectory(prefix="admissible-sweep-") as tmp:
            t0 = time.perf_counter()
            summary = sweep.run_sweep(spec, tmp, "processes", workers, progress=False, plots=False)
            wall = time.perf_counter() - t0
        return wall, f"{summary.tasks - summary.failed} of {summary.tasks} optimal; process backend"

    return run


def _sweep_markdown(rows: list[Row], starts: int, start_method: str, startup_s: float) -> str:
    if start_method == "forkserver":
        pool = (f"workers forked from this process's forkserver, started with its preloaded imports before the "
                f"runs ({startup_s:.2f} s, not in the times); worker forks and NLP builds are in the time")
    else:
        pool = f"{start_method} workers: interpreter start, imports and NLP builds are in the time"
    lines = ["### Sweep time against size and workers", "",
             f"`studies.sweep.run_sweep` in this process: max T_a over obstacle angles 20-45 deg at the platform's "
             f"own link lengths, {starts} starts per point, process backend ({pool}), fresh output folder, "
             "no figures.", "",
             "| grid points | workers | wall s | s per point | speedup vs 1 worker |", "|---|---|---|---|---|"]
    for r in rows:
        speedup = f"{r.ratio:.2f}x" if math.isfinite(r.ratio) else "-"
        lines.append(f"| {r.size:g} | {r.workers:g} | {r.subject_total_s:.2f} | {r.subject_s:.3f} | {speedup} |")
    lines.append("")
    return "\n".join(lines)


@dataclasses.dataclass(frozen=True)
class GridRun:
    """One ``admissible sweep`` run of the grid section.

    Attributes
    ----------
    wall_s
        Wall time of the command, s (NaN if it failed or timed out).
    tasks, optimal
        Rows in its table and rows with a verified optimum.
    task_s
        Sum over the rows of the task time in the workers (``task_wall_s``), s.
    starts
        Starts per optimisation (from ``sweep.json``).
    failure
        Why the run gave no time ("" if it did).
    """

    wall_s: float
    tasks: int = 0
    optimal: int = 0
    task_s: float = math.nan
    starts: int | None = None
    failure: str = ""


def _grid_command(grid: Sequence[str], workers: int, output: Path) -> list[str]:
    angles, upper, lower = grid
    return [*_admissible_command(), "sweep", "--angles", angles, "--upper-link", upper, "--lower-link", lower,
            "--objective", "max", "--indicator", "Ta", "--backend", "processes", "--workers", str(workers),
            "--output", str(output), "--no-plots"]


def _grid_run(grid: Sequence[str], workers: int, timeout_s: float) -> GridRun:
    """``admissible sweep`` over ``grid`` with ``workers`` workers as a fresh process, into a new folder."""
    import csv
    import json

    with tempfile.TemporaryDirectory(prefix="admissible-grid-") as tmp:
        out = Path(tmp) / "sweep"
        t0 = time.perf_counter()
        try:
            done = subprocess.run(_grid_command(grid, workers, out), capture_output=True, text=True,
                                  timeout=timeout_s)
        except subprocess.TimeoutExpired:
            return GridRun(math.nan, failure=f"timed out after {timeout_s:g} s")
        wall = time.perf_counter() - t0
        if done.returncode != 0:
            last = (done.stderr.strip().splitlines() or ["(no message)"])[-1]
            return GridRun(math.nan, failure=f"exit code {done.returncode}: {last}")
        with open(out / "sweep.csv", newline="", encoding="utf-8") as f:
            rows = list(csv.DictReader(f))
        starts = json.loads((out / "sweep.json").read_text(encoding="utf-8")).get("starts")
    return GridRun(wall, len(rows), sum(r["status"] == "optimal" for r in rows),
                   sum(float(r["task_wall_s"]) for r in rows), starts)


def _grid_label(grid: Sequence[str]) -> str:
    from .ranges import parse_range

    return " x ".join(str(len(parse_range(text, "grid"))) for text in grid)


def grid_section(sizes: Sizes) -> Section:
    """The sweep of the targets: ``admissible sweep`` over ``sizes.grid`` (max T_a, the
    command's default starts, process backend, no figures) as a fresh process into a new
    folder, with 1 and 2 workers alternately, ``sizes.grid_repeats`` times each; the
    minimum of each is kept and the 1-worker time is the reference of the 2-worker one."""
    label = _grid_label(sizes.grid)
    case = f"{label} sweep (admissible sweep, fresh process)"
    if importlib.util.find_spec("studies.sweep") is None:
        row = Row("sweep_grid", case, "admissible sweep", 1, math.nan,
                  note="not available: studies/sweep.py does not exist")
        return Section([row], "### The sweep of the targets\n\nNot available: studies/sweep.py does not exist.\n",
                       {"label": label, "unavailable": "studies/sweep.py does not exist"})
    runs: dict[int, list[GridRun]] = {w: [] for w in GRID_WORKERS}
    for _ in range(sizes.grid_repeats):
        for workers in GRID_WORKERS:
            runs[workers].append(_grid_run(sizes.grid, workers, sizes.grid_timeout_s))
    best: dict[int, GridRun] = {}
    for workers, done in runs.items():
        timed = [r for r in done if math.isfinite(r.wall_s)]
        best[workers] = min(timed, key=lambda r: r.wall_s) if timed else done[-1]
    rows = []
    for workers in GRID_WORKERS:
        b = best[workers]
        times = ", ".join(f"{r.wall_s:.2f}" if math.isfinite(r.wall_s) else r.failure for r in runs[workers])
        note = (f"{b.optimal} of {b.tasks} optimal; {b.starts} starts; task time in the workers {b.task_s:.2f} s; "
                f"runs (s): {times}") if math.isfinite(b.wall_s) else f"not measured: {times}"
        reference = (("same sweep, 1 worker", best[1].tasks or 1, best[1].wall_s) if workers > 1
                     else ("", math.nan, math.nan))
        rows.append(Row("sweep_grid", f"{case}, {workers} worker{'s' if workers > 1 else ''}", "admissible sweep",
                        b.tasks or 1, b.wall_s, *reference, size=b.tasks, workers=workers, note=note))
    summary = {
        "label": label, "grid": sizes.grid, "wall_s": {w: best[w].wall_s for w in GRID_WORKERS},
        "speedup": rows[-1].ratio, "tasks": {w: best[w].tasks for w in GRID_WORKERS},
        "optimal": {w: best[w].optimal for w in GRID_WORKERS}, "starts": best[1].starts,
        "failures": [r.failure for done in runs.values() for r in done if r.failure],
        "timed_out": any("timed out" in r.failure for done in runs.values() for r in done),
    }
    return Section(rows, _grid_markdown(rows, runs, summary, sizes), summary)


def _grid_markdown(rows: list[Row], runs: dict[int, list[GridRun]], summary: dict[str, Any], sizes: Sizes) -> str:
    angles, upper, lower = sizes.grid
    order = ", ".join(str(w) for _ in range(sizes.grid_repeats) for w in GRID_WORKERS)
    lines = [
        f"### The sweep of the targets: {summary['label']} grid, 1 and 2 workers",
        "",
        f"`admissible sweep --angles {angles} --upper-link {upper} --lower-link {lower} --objective max "
        "--indicator Ta --backend processes --workers N --output NEW --no-plots` as a fresh process: interpreter "
        "start, imports, the process pool's start-up (forkserver and its preloaded imports), the NLP builds in "
        "each worker, every optimisation (the command's default starts, "
        f"{summary['starts']}) and the table are all in the time. Workers run alternately ({order}), each run "
        "into a new folder; the minimum of each worker count is kept. Task time in the workers is the sum of the "
        "rows' `task_wall_s`; divided by the workers, it is what the run's wall time would be with no fixed costs "
        "and perfect division.",
        "",
        "| workers | runs (s) | wall s (min) | s per point | task time in the workers s | optimal "
        "| speedup vs 1 worker |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        w = int(r.workers)
        times = ", ".join(f"{x.wall_s:.2f}" if math.isfinite(x.wall_s) else x.failure for x in runs[w])
        best = min((x for x in runs[w] if math.isfinite(x.wall_s)), key=lambda x: x.wall_s, default=None)
        task = f"{best.task_s:.2f}" if best else "-"
        optimal = f"{best.optimal} of {best.tasks}" if best else "-"
        speedup = f"{r.ratio:.2f}x" if math.isfinite(r.ratio) else "-"
        wall = f"{r.subject_total_s:.2f}" if math.isfinite(r.subject_total_s) else "-"
        per = f"{r.subject_s:.3f}" if math.isfinite(r.subject_s) else "-"
        lines.append(f"| {w} | {times} | {wall} | {per} | {task} | {optimal} | {speedup} |")
    lines.append("")
    return "\n".join(lines)


# ---------------------------------------------------------------------------- report


@dataclasses.dataclass(frozen=True)
class Target:
    """A performance target and how the run did against it.

    Attributes
    ----------
    name
        What is required.
    measured
        The figure measured in this run.
    verdict
        ``"PASS"``, ``"FAIL"`` or ``"NOT MEASURED"``.
    """

    name: str
    measured: str
    verdict: str


def targets(nlp: Section, batch: Section, table: Section, grid: Section, usable_cores: int) -> list[Target]:
    """The five targets, judged on this run's figures."""
    n = nlp.summary
    nlp_pass = n["median_ratio"] >= NLP_SPEEDUP_TARGET and n["optimum_ok"]
    optimum = "equal or better optimum on every problem" if n["optimum_ok"] else "a worse optimum on some problem"
    b = batch.summary
    fastest = b["fastest_one_core"]
    rate = b["one_core_rates"][fastest]
    vm_rate = b["one_core_rates"]["CasADi VM, serial map, 1 thread"]
    wall = table.summary["wall_s"]
    return [
        Target(f"NLP solves >= {NLP_SPEEDUP_TARGET:g}x faster than the SLSQP baseline at equal or better optimum",
               f"median {n['median_ratio']:.2f}x per start; {optimum}", "PASS" if nlp_pass else "FAIL"),
        Target(f"batch evaluation >= {BATCH_RATE_TARGET:,.0f} configurations/s on one core",
               f"{rate:,.0f}/s ({fastest}); CasADi VM without compiler {vm_rate:,.0f}/s",
               "PASS" if rate >= BATCH_RATE_TARGET else "FAIL"),
        Target(f"Table 5.1 end to end within {TABLE_TIME_TARGET_S:g} s",
               f"{wall:.2f} s" if math.isfinite(wall) else table.summary["note"],
               "NOT MEASURED" if not math.isfinite(wall) else "PASS" if wall <= TABLE_TIME_TARGET_S else "FAIL"),
        *_grid_targets(grid.summary, usable_cores),
    ]


def _grid_targets(g: dict[str, Any], usable_cores: int) -> list[Target]:
    """The two targets of the 5 x 5 x 5 sweep: its time with 2 workers, and the 2-worker speedup."""
    label = _grid_label(TARGET_GRID)
    time_name = f"{label.replace(' ', '')} sweep within {GRID_TIME_TARGET_S:g} s on 2 cores"
    speed_name = f"2 workers >= {GRID_SPEEDUP_TARGET:g}x as fast as 1 on the {label.replace(' ', '')} sweep"
    if "unavailable" in g:
        return [Target(name, g["unavailable"], "NOT MEASURED") for name in (time_name, speed_name)]
    wall1, wall2 = g["wall_s"][1], g["wall_s"][2]
    if g["grid"] != TARGET_GRID:
        measured = (f"quick mode: {g['label']} grid only ({wall2:.2f} s with 2 workers, "
                    f"{g['speedup']:.2f}x)" if math.isfinite(g["speedup"]) else f"quick mode: {g['label']} grid only")
        return [Target(time_name, measured, "NOT MEASURED"), Target(speed_name, measured, "NOT MEASURED")]
    optimal = ", ".join(f"{g['optimal'][w]} of {g['tasks'][w]} optimal with {w}" for w in GRID_WORKERS
                        if g["tasks"][w])
    failures = "; ".join(g["failures"])
    if math.isfinite(wall2) and usable_cores >= 2:
        timed = Target(time_name, f"{wall2:.2f} s with 2 workers ({optimal})",
                       "PASS" if wall2 <= GRID_TIME_TARGET_S else "FAIL")
    elif usable_cores < 2:
        timed = Target(time_name, f"only {usable_cores} usable core", "NOT MEASURED")
    else:
        timed = Target(time_name, failures or "no run gave a time", "FAIL" if g["timed_out"] else "NOT MEASURED")
    if math.isfinite(g["speedup"]) and usable_cores >= 2:
        speed = Target(speed_name, f"{g['speedup']:.2f}x ({wall1:.2f} s with 1 worker, {wall2:.2f} s with 2)",
                       "PASS" if g["speedup"] >= GRID_SPEEDUP_TARGET else "FAIL")
    else:
        speed = Target(speed_name, failures or f"only {usable_cores} usable core", "NOT MEASURED")
    return [timed, speed]


def _header_markdown(info: dict[str, Any], quick: bool, total_s: float, load_end: Sequence[float]) -> str:
    packages = ", ".join(f"{k} {v}" for k, v in info["packages"].items())
    load = ", ".join(f"{x:.2f}" for x in info["load_average"])
    return "\n".join([
        "# Benchmark: against what a user would do instead, and against the limit",
        "",
        f"* Date (UTC): {info['date']}; mode: {'quick (smoke test sizes)' if quick else 'full'}; "
        f"benchmark wall time {total_s:.1f} s",
        f"* CPU: {info['cpu']}, {info['clock_mhz']:.0f} MHz, {info['vector']}{' + FMA' if info['fma'] else ''}; "
        f"{info['cores']} cores ({info['usable_cores']} usable)",
        f"* Load average (1, 5, 15 min) at start: {load}; at end: {', '.join(f'{x:.2f}' for x in load_end)} "
        "(other processes sharing the cores slow every measurement alike; toolkit and baseline alternate)",
        f"* Python {info['python']}; {packages}",
        "",
    ])


def _targets_markdown(results: list[Target]) -> str:
    lines = ["## Targets", "", "| target | measured | result |", "|---|---|---|"]
    lines += [f"| {t.name} | {t.measured} | **{t.verdict}** |" for t in results]
    lines.append("")
    return "\n".join(lines)


def run_benchmark(output: str | Path, quick: bool = False) -> tuple[Path, Path]:
    """Run every measurement and write ``benchmark.md`` and ``benchmark.csv`` into ``output``.

    Returns
    -------
    tuple of Path
        The Markdown and CSV files, both written atomically.
    """
    import pandas as pd

    from optim.solve import default_starts

    t0 = time.perf_counter()
    sizes = QUICK if quick else FULL
    info = machine_info()
    platform = load_platform()
    nlp = nlp_section(platform, sizes)
    profile = profile_section(platform, Problem("max", 35.0), default_starts(platform, sizes.n_starts),
                              nlp.summary["build_s"])
    batch = batch_section(platform, sizes, info)
    growth = growth_section(platform, sizes)
    sweep = sweep_section(sizes)
    grid = grid_section(sizes)
    table = table_section(sizes.table_timeout_s)
    sections = [nlp, profile, batch, table, growth, sweep, grid]
    header = _header_markdown(info, quick, time.perf_counter() - t0, os.getloadavg())
    results = targets(nlp, batch, table, grid, info["usable_cores"])
    markdown = "\n".join([header, _targets_markdown(results), *(s.markdown for s in sections)])
    frame = pd.DataFrame([r.record() for s in sections for r in s.rows], columns=list(COLUMNS))
    out = Path(output)
    md_path, csv_path = out / "benchmark.md", out / "benchmark.csv"
    write_with(csv_path, lambda tmp: frame.to_csv(tmp, index=False))
    write_text(md_path, markdown)
    return md_path, csv_path


def _cmd_benchmark(args: argparse.Namespace) -> int:
    md_path, csv_path = run_benchmark(args.output, args.quick)
    print(f"wrote {md_path} and {csv_path}")
    return 0


def register(subparsers: Any) -> None:
    """Add the ``benchmark`` subcommand."""
    bp = subparsers.add_parser("benchmark", help="time the toolkit against a scipy/Pinocchio baseline and the limit")
    bp.add_argument("--output", default="results", help="folder for benchmark.md and benchmark.csv (default results/)")
    bp.add_argument("--quick", action="store_true", help="small sizes, for a smoke test")
    bp.set_defaults(func=_cmd_benchmark)
