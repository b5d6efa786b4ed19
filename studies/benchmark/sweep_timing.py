"""Quick timing: a sweep point with the grid search (the default) against the multistart.

Not part of the benchmark report: a check, run as
``python -m admissible_energy.studies.benchmark.sweep_timing OUTPUT_DIR [repeats]``.
The benchmark's target grid (:data:`studies.benchmark.sizes.TARGET_GRID`, max T_a, 1
worker, no figures) is swept as a fresh process without ``--starts`` (every point the grid
search) and with ``--starts 8`` (the multistart of a warm start and the screened points,
the sweep's default before the grid search), in turn, ``repeats`` times, each followed by
the same command over one grid point (the start-up). Per point after start-up, as the
benchmark takes it: (fastest grid sweep - fastest start-up) / (points - 1). The optima of
the two are compared point by point. The median of the points' task times in the worker
(their ``task_wall_s``) is shown too: it leaves the start-up out. Writes
``OUTPUT_DIR/sweep_timing.md``.
"""

from __future__ import annotations

import csv
import math
import statistics
import os
import sys
import tempfile
from pathlib import Path
from typing import Sequence

from admissible_energy.studies.infra.atomic import write_text
from .grid import STARTUP_GRID
from .load import run_measured
from .sizes import TARGET_GRID
from .machine import admissible_command

#: The two searches timed: label and the extra options of ``admissible sweep``.
MODES = (("grid search (default)", ()), ("multistart (--starts 8)", ("--starts", "8")))
TIMEOUT_S = 600.0


def _sweep(grid: Sequence[str], extra: Sequence[str]) -> tuple[float, dict[tuple, float], float]:
    """Wall time (s) of one fresh ``admissible sweep``, its values (J) by point and the
    median of its points' task times in the worker (``task_wall_s``, s)."""
    angles, upper, lower = grid
    with tempfile.TemporaryDirectory(prefix="admissible-sweep-timing-") as tmp:
        out = Path(tmp) / "sweep"
        command = [*admissible_command(), "sweep", "--angles", angles, "--upper-link", upper, "--lower-link", lower,
                   "--objective", "max", "--workers", "1", "--no-plots", "--output", str(out), *extra]
        done = run_measured(command, TIMEOUT_S)
        if done.code != 0:
            raise SystemExit(f"admissible sweep failed (exit {done.code}): {done.stderr.strip()[-300:]}")
        with open(out / "sweep.csv", newline="", encoding="utf-8") as f:
            rows = list(csv.DictReader(f))
    values = {(r["angle_deg"], r["upper_link_m"], r["lower_link_m"]): float(r["value_J"] or "nan") for r in rows}
    return done.wall_s, values, statistics.median(float(r["task_wall_s"]) for r in rows)


def main(output_dir: str, repeats: int = 3) -> None:
    """Time both searches interleaved and write the table."""
    for _, extra in MODES:  # untimed: fills the compiled-code cache
        _sweep(STARTUP_GRID, extra)
    walls = {label: [] for label, _ in MODES}
    starts = {label: [] for label, _ in MODES}
    tasks = {label: [] for label, _ in MODES}
    values: dict[str, dict] = {}
    load = [os.getloadavg()[0]]
    for _ in range(repeats):
        for label, extra in MODES:
            wall, values[label], task = _sweep(TARGET_GRID, extra)
            walls[label].append(wall)
            tasks[label].append(task)
            starts[label].append(_sweep(STARTUP_GRID, extra)[0])
        load.append(os.getloadavg()[0])
    (grid_label, _), (multi_label, _) = MODES
    points = len(values[grid_label])
    gaps = [abs(values[grid_label][k] - values[multi_label][k]) for k in values[multi_label]]
    lines = ["# Sweep point time: grid search against multistart", "",
             f"Made by `python -m admissible_energy.studies.benchmark.sweep_timing` ({repeats} interleaved repeats; "
             f"1-minute load average {min(load):.2f} to {max(load):.2f} during the runs, 2 cores).", "",
             f"`admissible sweep --angles {TARGET_GRID[0]} --upper-link {TARGET_GRID[1]} --lower-link {TARGET_GRID[2]} "
             f"--objective max --workers 1 --no-plots` ({points} points), fresh process each run.", "",
             "| search | sweep wall s (fastest; all) | start-up s (one point; fastest) | per point after start-up ms "
             "| median task time in the worker ms (fastest run; all) |",
             "|---|---|---|---|---|"]
    for label, _ in MODES:
        best, startup = min(walls[label]), min(starts[label])
        per_point = (best - startup) / (points - 1) * 1e3
        lines.append(f"| {label} | {best:.2f} ({', '.join(f'{w:.2f}' for w in walls[label])}) | {startup:.2f} | "
                     f"{per_point:.2f} | {min(tasks[label]) * 1e3:.2f} "
                     f"({', '.join(f'{t * 1e3:.2f}' for t in tasks[label])}) |")
    worst = max(gaps) if gaps and all(math.isfinite(g) for g in gaps) else math.nan
    lines += ["", f"Largest difference of the optima between the two searches over the {points} points: "
              f"{worst:.3g} J."]
    Path(output_dir).mkdir(parents=True, exist_ok=True)
    write_text(Path(output_dir) / "sweep_timing.md", "\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main(sys.argv[1], *(int(a) for a in sys.argv[2:3]))
