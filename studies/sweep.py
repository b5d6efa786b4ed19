"""Design sweeps: optimal configurations over obstacle angle and link lengths.

The grid is every combination of obstacle angle, upper link length and lower link
length (both limbs share the lengths, see :func:`optim.link_lengths.with_link_lengths`) and
objective. One task is one grid point: :func:`optim.solve.optimise` of the chosen
indicator on the platform with those lengths, a verified optimum over the joint angles.

Tasks run through :func:`studies.infra.backends.run_unordered` (serial, a process pool, or a
Dask cluster), generated lazily from the grid. A task carries only numbers and strings —
the platform travels as its TOML text — and builds its NLPs in its worker (cached per
process). A failed or infeasible optimisation is a row like any other, with its status
and reason. Solver chatter goes to ``DIR/sweep.log``.

Results go to ``DIR/sweep.csv`` (see :mod:`studies.sweep_table`), one line per task as it
finishes; running the same command again resumes. ``DIR/sweep.json`` records what
defines the sweep (:mod:`studies.sweep_meta`), and a resumed sweep must match it. Figures
(:mod:`studies.sweep_plots`) are drawn from the table at the end.
"""

from __future__ import annotations

import dataclasses
import itertools
import os
import sys
import time
from pathlib import Path
from typing import Iterator, Mapping

import numpy as np

from admissible_energy.dynamics.environment import check_environment
from admissible_energy.dynamics.errors import InputError
from admissible_energy.dynamics.platform import JOINTS, default_platform_path, read_platform_text

from admissible_energy.studies.infra import manifest
from admissible_energy.studies.infra.atomic import remove_stale_temporaries_in
from admissible_energy.studies.infra.backends import RunStats, check_execution, run_unordered, worker_context
from admissible_energy.studies.cli.ranges import check_angles_deg, check_lengths_m
from .sweep_meta import check_or_record, record_in_manifest, sweep_record
from .sweep_point import SweepLine, SweepTask, parsed_platform, run_line, run_task  # noqa: F401 (run_task: sweep.run_task)
from .sweep_table import SweepTable, TaskKey, task_key

TABLE_NAME = "sweep.csv"
LOG_NAME = "sweep.log"
#: Most grid points one sweep may hold.
MAX_GRID_POINTS = 100_000



@dataclasses.dataclass(frozen=True)
class SweepSpec:
    """A sweep grid.

    Attributes
    ----------
    angles_deg
        Obstacle angles, degrees, each in (0, 90).
    upper_links_m, lower_links_m
        Upper and lower link lengths, m, positive.
    objectives
        Subset of ``("max", "min")``.
    indicator
        ``"Ta"``, ``"Ta_com"`` or ``"Ta_ul"``.
    n_starts
        Deterministic starts of each optimisation's multistart, or ``None`` (default): each
        point searched by the screening grid (:mod:`optim.search`).
    platform_path
        Platform TOML file; ``None`` for the built-in platform.
    """

    angles_deg: tuple[float, ...]
    upper_links_m: tuple[float, ...]
    lower_links_m: tuple[float, ...]
    objectives: tuple[str, ...] = ("max",)
    indicator: str = "Ta"
    n_starts: int | None = None
    platform_path: str | None = None

    def platform_toml(self) -> str:
        """The platform's TOML text (a regular file of bounded size, UTF-8)."""
        path = Path(self.platform_path) if self.platform_path is not None else default_platform_path()
        return read_platform_text(path)

    def size(self) -> int:
        """Number of grid points."""
        return len(self.angles_deg) * len(self.upper_links_m) * len(self.lower_links_m) * len(self.objectives)

    def tasks(self, platform_toml: str, log_path: str = "") -> Iterator[SweepTask]:
        """Every grid point, angle-major, generated one at a time."""
        for a, u, lo, obj in itertools.product(self.angles_deg, self.upper_links_m, self.lower_links_m,
                                               self.objectives):
            yield SweepTask(a, u, lo, obj, self.indicator, platform_toml, _starts(self.n_starts), log_path)

    def lines(self, platform_toml: str, done: Mapping[TaskKey, Mapping[str, str]],
              log_path: str = "") -> Iterator[SweepLine]:
        """The points not in ``done`` (the table's rows), as lines of rising obstacle angle per
        link lengths and objective, each with the optimum of the point before it where
        ``done`` holds it (so that a resumed sweep solves every point as an uninterrupted one)."""
        for u, lo, obj in itertools.product(self.upper_links_m, self.lower_links_m, self.objectives):
            points = [SweepTask(a, u, lo, obj, self.indicator, platform_toml, _starts(self.n_starts), log_path)
                      for a in sorted(self.angles_deg)]
            first = next((i for i, p in enumerate(points) if p.key() not in done), None)
            if first is None:
                continue
            before = done.get(points[first - 1].key()) if first else None
            warm = tuple(float(before[j]) for j in JOINTS) if before and before["status"] == "optimal" else None
            yield SweepLine(tuple(p for p in points[first:] if p.key() not in done), warm)

    def keys(self) -> set[TaskKey]:
        """Task keys of the grid; an :class:`InputError` if two points share one."""
        keys = {task_key(a, u, lo, obj, self.indicator) for a, u, lo, obj in
                itertools.product(self.angles_deg, self.upper_links_m, self.lower_links_m, self.objectives)}
        if len(keys) != self.size():
            raise InputError("the sweep grid repeats a point (values closer than 1e-6 deg or 1e-9 m); "
                             "use distinct angles and lengths")
        return keys


def check_spec(spec: SweepSpec) -> SweepSpec:
    """Validate a sweep grid; raise :class:`InputError` naming the bad value."""
    from admissible_energy.optim.problems import INDICATORS, MAX_STARTS, OBJECTIVES

    for name, values in (("--angles", spec.angles_deg), ("--upper-link", spec.upper_links_m),
                         ("--lower-link", spec.lower_links_m), ("--objective", spec.objectives)):
        if not isinstance(values, (tuple, list)):
            raise InputError(f"{name} must be a sequence of values, got {type(values).__name__}")
    if spec.platform_path is not None and not isinstance(spec.platform_path, (str, os.PathLike)):
        raise InputError(f"--platform must be a file name, got {type(spec.platform_path).__name__}")
    check_angles_deg(spec.angles_deg, "--angles")
    check_lengths_m(spec.upper_links_m, "--upper-link")
    check_lengths_m(spec.lower_links_m, "--lower-link")
    if not spec.angles_deg or not spec.upper_links_m or not spec.lower_links_m or not spec.objectives:
        raise InputError("the sweep grid is empty; give at least one angle, upper and lower length and objective")
    if spec.size() > MAX_GRID_POINTS:
        raise InputError(f"the sweep grid has {spec.size()} points; at most {MAX_GRID_POINTS} are allowed "
                         "(split it into several sweeps)")
    for objective in spec.objectives:
        if objective not in OBJECTIVES:
            raise InputError(f"objective is {objective!r}; allowed: {', '.join(OBJECTIVES)}")
    if spec.indicator not in INDICATORS:
        raise InputError(f"--indicator is {spec.indicator!r}; allowed: {', '.join(INDICATORS)}")
    if spec.n_starts is not None and not (isinstance(spec.n_starts, (int, np.integer))
                                          and not isinstance(spec.n_starts, bool) and 1 <= spec.n_starts <= MAX_STARTS):
        raise InputError(f"--starts is {spec.n_starts!r}; it must be a whole number from 1 to {MAX_STARTS}")
    spec.keys()
    return spec


def _starts(n_starts: int | None) -> int | None:
    """A grid's number of starts as a task carries it (``None``: the grid search)."""
    return None if n_starts is None else int(n_starts)


@dataclasses.dataclass(frozen=True)
class SweepSummary:
    """What a sweep run did.

    Attributes
    ----------
    table
        The results table, ``DIR/sweep.csv``.
    tasks
        Grid points of the sweep.
    resumed
        Grid points already in the table, skipped.
    ran
        Grid points optimised by this run.
    failed
        Grid points of the sweep without a verified optimum (in the table, any run).
    retried
        Tasks submitted again because the worker running them died.
    repaired
        Bad rows dropped from the table (``repair=True``), whose tasks ran again.
    wall_time_s
        Wall time of this run, s.
    figures
        Figures written.
    """

    table: Path
    tasks: int
    resumed: int
    ran: int
    failed: int
    retried: int
    repaired: int
    wall_time_s: float
    figures: tuple[Path, ...]


def run_sweep(
    spec: SweepSpec,
    output_dir: str | Path,
    backend: str = "processes",
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool = True,
    plots: bool = True,
    dask_processes: bool = True,
    repair: bool = False,
) -> SweepSummary:
    """Run (or resume) a sweep into ``output_dir``.

    Parameters
    ----------
    spec
        The grid.
    output_dir
        Directory of ``sweep.csv``, ``sweep.json``, ``sweep.log`` and the figures.
    backend, workers, scheduler, dask_processes
        Execution (see :func:`studies.infra.backends.run_unordered`).
    progress
        Show a progress bar with ETA on stderr (only where stderr is a terminal).
    plots
        Draw the figures from the table at the end.
    repair
        Drop bad rows of a resumed table (their tasks run again) instead of refusing it.

    Raises
    ------
    InputError
        For an invalid grid or platform, a directory holding another sweep (another
        platform, grid, problem or software), or a table with a bad row (unless
        ``repair``).
    """
    t0 = time.perf_counter()
    if not isinstance(spec, SweepSpec):
        raise InputError(f"spec must be a SweepSpec, got {type(spec).__name__}")
    out = _output_dir(output_dir)
    check_execution(backend, workers, scheduler)
    # Read in the workers (ADMISSIBLE_JIT...): a bad value would make every row an error.
    check_environment()
    if backend == "processes":
        # Start the workers' forkserver first: it imports the numerical stack on the other
        # core while this process does its own imports for the checks below.
        worker_context(run_line)
    check_spec(spec)
    toml = spec.platform_toml()
    platform = parsed_platform(toml)
    keys = spec.keys()
    record = sweep_record(spec, toml, platform.name)
    stats = RunStats()
    remove_stale_temporaries_in(out)
    # The record is checked (or written) under the table's lock: two runs started at once
    # into one folder cannot both take it for their own.
    with SweepTable(out / TABLE_NAME, keys, repair, lambda: check_or_record(out, out / TABLE_NAME, record)) as table:
        done = set(table.rows)
        todo = spec.lines(toml, dict(table.rows), str(out / LOG_NAME))
        _run(table, todo, spec.size(), len(done), backend, workers, scheduler, progress, dask_processes, stats)
        rows = [table.rows[t.key()] for t in spec.tasks(toml)]
        repaired = len(table.dropped)
        identity = record_in_manifest(out, out / TABLE_NAME, record)
    figures: tuple[Path, ...] = ()
    if plots:
        from admissible_energy.optim.link_lengths import own_link_lengths

        from .sweep_plots import plot_sweep

        figures = plot_sweep(rows, out, own_link_lengths(platform))
        manifest.record(out, list(figures), "admissible sweep", identity)
    failed = sum(1 for r in rows if r["status"] != "optimal")
    return SweepSummary(out / TABLE_NAME, spec.size(), len(done), spec.size() - len(done), failed, stats.retried,
                        repaired, time.perf_counter() - t0, figures)


def _output_dir(output_dir: object) -> Path:
    """The sweep's folder, or an :class:`InputError` for what cannot be one."""
    if not isinstance(output_dir, (str, os.PathLike)) or not str(output_dir).strip():
        raise InputError(f"output_dir must be a folder name, got {output_dir!r}")
    return Path(output_dir)


def _run(table: SweepTable, todo: Iterator[SweepLine], total: int, done: int, backend: str, workers: int | None,
         scheduler: str | None, progress: bool, dask_processes: bool, stats: RunStats) -> None:
    from tqdm import tqdm

    # disable=None: tqdm shows the bar only where stderr is a terminal.
    with tqdm(total=total, initial=done, unit="task", desc="sweep", file=sys.stderr,
              disable=None if progress else True, dynamic_ncols=True) as bar:
        try:
            for _, rows in run_unordered(run_line, todo, backend, workers, scheduler, dask_processes, stats):
                table.append_all(rows)  # a line's rows in one write and one fsync
                bar.update(len(rows))
        except BaseException:
            bar.leave = False  # an error line follows: the bar makes way for it
            raise
