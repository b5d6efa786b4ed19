"""Where a toolkit solve spends its time: :func:`optim.solve.optimise` instrumented from
inside (NLP solvers, CasADi evaluations, verification, the rest)."""

from __future__ import annotations

import contextlib
import copy
import dataclasses
import math
import statistics
import time
from typing import Any, Iterator
from unittest import mock

import numpy as np

from admissible_energy.dynamics.platform import Platform

from .records import Row, Section
from .solves import Problem, toolkit_solve


@dataclasses.dataclass
class CallLog:
    """Calls of one kind made inside :func:`optim.solve.optimise`.

    Attributes
    ----------
    wall_s
        Wall time of each call, s.
    callbacks_s
        For NLP solves: time spent in CasADi function and derivative evaluations, s.
    iterations, statuses
        For NLP solves: iterations and ``solver: status`` of each.
    """

    wall_s: list[float] = dataclasses.field(default_factory=list)
    callbacks_s: list[float] = dataclasses.field(default_factory=list)
    iterations: list[int] = dataclasses.field(default_factory=list)
    statuses: list[str] = dataclasses.field(default_factory=list)


class _TimedCall:
    """A callable (CasADi Function or plain function) that logs the wall time of every call;
    other attributes pass through."""

    def __init__(self, fn: Any, log: CallLog) -> None:
        self._fn, self._log = fn, log

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        t0 = time.perf_counter()
        out = self._fn(*args, **kwargs)
        self._log.wall_s.append(time.perf_counter() - t0)
        return out

    def __getattr__(self, name: str) -> Any:
        return getattr(self._fn, name)


@contextlib.contextmanager
def _instrumented_optimiser() -> Iterator[dict[str, CallLog]]:
    """Within the block, :func:`optim.solve.optimise` logs its NLP solves, its other
    CasADi evaluations and its verifications (by wrapping ``ConfigurationNLP.solve`` and
    what :mod:`optim.solve` looks up: ``build_nlp`` and ``verify_solution``)."""
    import admissible_energy.optim.solve as solve
    from admissible_energy.optim.nlp import ConfigurationNLP

    logs = {"nlp": CallLog(), "evaluate": CallLog(), "verify": CallLog()}
    build, verify, nlp_solve = solve.build_nlp, solve.verify_solution, ConfigurationNLP.solve

    def timed_build(*args: Any, **kwargs: Any) -> Any:
        # A copy, so the cached NLP keeps its own evaluate.
        nlp = copy.copy(build(*args, **kwargs))
        nlp.values = _TimedCall(nlp.values, logs["evaluate"])
        return nlp

    def timed_solve(self: ConfigurationNLP, *args: Any, **kwargs: Any) -> Any:
        t0 = time.perf_counter()
        run = nlp_solve(self, *args, **kwargs)
        log = logs["nlp"]
        log.wall_s.append(time.perf_counter() - t0)
        log.callbacks_s.append(run.evaluation_s)
        log.iterations.append(run.iterations)
        log.statuses.append(" then ".join(f"{solver}: {status}" for solver, status in run.attempts))
        return run

    with mock.patch.object(solve, "build_nlp", timed_build), \
            mock.patch.object(solve, "verify_solution", _TimedCall(verify, logs["verify"])), \
            mock.patch.object(ConfigurationNLP, "solve", timed_solve):
        yield logs


def profile_section(platform: Platform, problem: Problem, starts: np.ndarray, build_s: float,
                    compiled_repeats: int = 0) -> Section:
    """Where :func:`optim.solve.optimise` spends its time, one start at a time: the NLP
    solvers and their interface, CasADi function evaluations, verification, and the rest;
    with ``compiled_repeats``, also the call with every start and the SQP compiled."""
    import admissible_energy.optim.solve as solve

    if not (hasattr(solve, "build_nlp") and hasattr(solve, "verify_solution")):
        reason = "optim.solve no longer has build_nlp and verify_solution to time"
        row = Row("profile", "optimise profile", "optimise", 1, math.nan, note=f"not available: {reason}")
        return Section([row], f"### Where a toolkit solve spends its time\n\nNot available: {reason}.\n", {})
    from admissible_energy.optim import nlp as nlp_module

    total = 0.0
    # The solvers time their evaluations only when built to (slower statistics otherwise).
    nlp_module.RECORD_TIME = True
    nlp_module.build_nlp.cache_clear()
    try:
        toolkit_solve(platform, problem, starts[0])  # builds the timed solvers
        with _instrumented_optimiser() as logs:
            for x0 in starts:
                total += toolkit_solve(platform, problem, x0).time_s
    finally:
        nlp_module.RECORD_TIME = False
        nlp_module.build_nlp.cache_clear()
    nlp, evaluate_log, verify = logs["nlp"], logs["evaluate"], logs["verify"]
    parts = {
        "solvers": sum(nlp.wall_s) - sum(nlp.callbacks_s),
        "callbacks": sum(nlp.callbacks_s) + sum(evaluate_log.wall_s),
        "verification": sum(verify.wall_s),
    }
    parts["other"] = total - sum(parts.values())
    n = len(starts)
    statuses = _counts_text({s: nlp.statuses.count(s) for s in set(nlp.statuses)})
    labels = {
        "solvers": "NLP solvers (SQP with DAQP, IPOPT where it fails) and their CasADi interface, "
                   "all but function evaluations",
        "callbacks": "CasADi function and derivative evaluations (in the solvers and of the solutions)",
        "verification": "verification (impact LCP + Pinocchio constraints)",
        "other": "rest of optimise (Python)",
    }
    rows = [Row("profile", f"{problem.name}: {labels[k]}", k, n, v, size=n) for k, v in parts.items()]
    rows.append(Row("profile", f"{problem.name}: whole optimise call", "optimise", n, total, size=n,
                    note=f"{len(nlp.wall_s)} NLP solves ({statuses}), {len(verify.wall_s)} verifications"))
    summary = {"per_start": {k: v / n for k, v in parts.items()}, "labels": labels, "total": total / n,
               "solves": len(nlp.wall_s) / n, "iterations": statistics.fmean(nlp.iterations or [0]),
               "statuses": statuses, "verifications": len(verify.wall_s) / n, "build_s": build_s}
    markdown = _profile_markdown(problem, summary)
    if compiled_repeats:
        problem_rows, summary["per_problem"] = _compiled_problem(platform, problem, starts, compiled_repeats)
        rows += problem_rows
        markdown += _problem_markdown(problem, summary["per_problem"], n)
    return Section(rows, markdown, summary)


#: Parts of a compiled call with every start (the solvers' evaluations are not timed apart:
#: that needs solvers built to time them, another compile).
PROBLEM_LABELS = {
    "solvers": "NLP solves: the compiled SQP with its function evaluations (IPOPT where it fails), and their "
               "Python interface",
    "verification": "verification of the best solution (impact LCP by enumeration + Pinocchio constraints)",
    "other": "rest of optimise (Python: starts, consistent sets, continuations, sorting)",
}


def _compiled_problem(platform: Platform, problem: Problem, starts: np.ndarray,
                      repeats: int) -> tuple[list[Row], dict[str, Any]]:
    """One ``optimise`` call with every start and the SQP compiled, timed from inside
    ``repeats`` times; the parts of the fastest call."""
    toolkit_solve(platform, problem, starts, jit=True)  # loads the compiled solvers
    best: dict[str, Any] = {}
    for _ in range(repeats):
        with _instrumented_optimiser() as logs:
            total = toolkit_solve(platform, problem, starts, jit=True).time_s
        if best and total >= best["total"]:
            continue
        nlp, verify = logs["nlp"], logs["verify"]
        parts = {"solvers": sum(nlp.wall_s), "verification": sum(verify.wall_s)}
        parts["other"] = total - sum(parts.values())
        best = {"parts": parts, "total": total, "solves": len(nlp.wall_s),
                "iterations": sum(nlp.iterations), "verifications": len(verify.wall_s)}
    rows = [Row("profile_problem", f"{problem.name}, {len(starts)} starts, SQP compiled: {PROBLEM_LABELS[k]}", k,
                len(starts), v, size=len(starts)) for k, v in best["parts"].items()]
    return rows, best


def _problem_markdown(problem: Problem, best: dict[str, Any], n_starts: int) -> str:
    parts, total = best["parts"], best["total"]
    lines = [
        "",
        f"### Where a compiled {n_starts}-start solve spends its time ({problem.name}, per problem)",
        "",
        "The multistart on the peers' starts (every start in one `optimise(..., starts=S, jit=True)`; a user's "
        "call runs the grid search instead), timed from inside; the fastest of the repeats.",
        "",
        "| part | s per problem | share |",
        "|---|---|---|",
    ]
    lines += [f"| {PROBLEM_LABELS[k]} | {v:.4f} | {v / total:.0%} |" for k, v in parts.items()]
    lines += ["", f"Per problem: {total:.4f} s; {best['solves']} NLP solves ({best['iterations']} iterations in "
              f"all), {best['verifications']} verification.", ""]
    return "\n".join(lines)


def _counts_text(counts: dict[str, int]) -> str:
    """``"3 A, 1 B"`` from counts by name."""
    return ", ".join(f"{n} {k}" for k, n in sorted(counts.items()))


def _profile_markdown(problem: Problem, summary: dict[str, Any]) -> str:
    per = summary["per_start"]
    lines = [
        f"### Where a toolkit solve spends its time ({problem.name}, per start)",
        "",
        "`optimise` called one start at a time, as above, with its NLP solves, CasADi evaluations and "
        "verifications timed from inside.",
        "",
        "| part | s per start | share |",
        "|---|---|---|",
    ]
    for key, label in summary["labels"].items():
        lines.append(f"| {label} | {per[key]:.4f} | {per[key] / summary['total']:.0%} |")
    lines += ["", f"Per start: {summary['total']:.4f} s, {summary['solves']:.2f} NLP solves "
              f"({summary['iterations']:.1f} iterations each on average; statuses: {summary['statuses']}), "
              f"{summary['verifications']:.2f} verifications. One-off CasADi build of the NLPs: "
              f"{summary['build_s']:.2f} s per process.", ""]
    return "\n".join(lines)
