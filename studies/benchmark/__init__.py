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
import os
import time
from pathlib import Path
from typing import Any

from dynamics.platform import load_platform

from ..atomic import write_text, write_with
from .baseline import BASELINE_PENALTY_J, SLSQP_OPTIONS, pinocchio_ta, slsqp_solve
from .batch import (BATCH_ANGLE_DEG, BENCHMARK_SEED, PINOCCHIO_LOOP, BatchTiming, batch_section, operation_counts,
                    random_configurations)
from .grid import GRID_WORKERS, GridRun, grid_section
from .growth import growth_section, sweep_section
from .machine import PACKAGES, machine_info, measured_peak_flops, theoretical_peak_flops
from .nlp import BASELINE_SOLVE, TOOLKIT_SOLVE, nlp_section
from .profiling import CallLog, profile_section
from .records import COLUMNS, Row, Section
from .report import (BATCH_RATE_TARGET, GRID_SPEEDUP_TARGET, GRID_TIME_TARGET_S, NLP_SPEEDUP_TARGET,
                     TABLE_TIME_TARGET_S, Target, header_markdown, targets, targets_markdown)
from .sizes import FULL, QUICK, TARGET_GRID, Sizes
from .solves import FEASIBLE_TOLERANCE, SAME_OPTIMUM_J, Outcome, Problem, compare_optima, judged_value, toolkit_solve
from .table import table_section

__all__ = [
    "BASELINE_PENALTY_J", "BASELINE_SOLVE", "BATCH_ANGLE_DEG", "BATCH_RATE_TARGET", "BENCHMARK_SEED", "COLUMNS",
    "FEASIBLE_TOLERANCE", "FULL", "GRID_SPEEDUP_TARGET", "GRID_TIME_TARGET_S", "GRID_WORKERS", "NLP_SPEEDUP_TARGET",
    "PACKAGES", "PINOCCHIO_LOOP", "QUICK", "SAME_OPTIMUM_J", "SLSQP_OPTIONS", "TABLE_TIME_TARGET_S", "TARGET_GRID",
    "TOOLKIT_SOLVE", "BatchTiming", "CallLog", "GridRun", "Outcome", "Problem", "Row", "Section", "Sizes", "Target",
    "batch_section", "compare_optima", "grid_section", "growth_section", "judged_value", "machine_info",
    "measured_peak_flops", "nlp_section", "operation_counts", "pinocchio_ta", "profile_section",
    "random_configurations", "register", "run_benchmark", "slsqp_solve", "sweep_section", "table_section", "targets",
    "theoretical_peak_flops", "toolkit_solve",
]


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
    header = header_markdown(info, quick, time.perf_counter() - t0, os.getloadavg())
    results = targets(nlp, batch, table, grid, info["usable_cores"])
    markdown = "\n".join([header, targets_markdown(results), *(s.markdown for s in sections)])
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
