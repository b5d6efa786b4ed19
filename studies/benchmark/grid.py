"""The sweep of the targets: ``admissible sweep`` over a grid of angles and link lengths
as a fresh process, with 1 and with 2 workers."""

from __future__ import annotations

import dataclasses
import importlib.util
import math
import tempfile
from pathlib import Path
from typing import Any, Sequence

from .load import CALIBRATION_LOOP_N, installed_byte_code, loop_capacity, run_measured
from .machine import admissible_command
from .records import Row, Section
from .sizes import Sizes

GRID_WORKERS = (1, 2)


@dataclasses.dataclass(frozen=True)
class GridRun:
    """One ``admissible sweep`` run of the grid section.

    Attributes
    ----------
    wall_s
        Wall time of the command, s (NaN if it failed or timed out).
    cpu_s
        CPU time of its whole process tree (command, forkserver, workers), s.
    tasks, optimal
        Rows in its table and rows with a verified optimum.
    task_s
        Sum over the rows of the task time in the workers (``task_wall_s``), s.
    starts
        Starts per optimisation (from ``sweep.json``; ``None``: the grid search).
    failure
        Why the run gave no time ("" if it did).
    """

    wall_s: float
    cpu_s: float = math.nan
    tasks: int = 0
    optimal: int = 0
    task_s: float = math.nan
    starts: int | None = None
    failure: str = ""


def _grid_command(grid: Sequence[str], workers: int, output: Path) -> list[str]:
    angles, upper, lower = grid
    return [*admissible_command(), "sweep", "--angles", angles, "--upper-link", upper, "--lower-link", lower,
            "--objective", "max", "--indicator", "Ta", "--backend", "processes", "--workers", str(workers),
            "--output", str(output), "--no-plots"]


def _grid_run(grid: Sequence[str], workers: int, timeout_s: float, env: dict[str, str] | None = None) -> GridRun:
    """``admissible sweep`` over ``grid`` with ``workers`` workers as a fresh process (environment
    ``env``, default this process's), into a new folder."""
    import csv
    import json

    with tempfile.TemporaryDirectory(prefix="admissible-grid-") as tmp:
        out = Path(tmp) / "sweep"
        done = run_measured(_grid_command(grid, workers, out), timeout_s, env)
        if done.code is None:
            return GridRun(math.nan, failure=f"timed out after {timeout_s:g} s")
        if done.code != 0:
            last = (done.stderr.strip().splitlines() or ["(no message)"])[-1]
            return GridRun(math.nan, failure=f"exit code {done.code}: {last}")
        with open(out / "sweep.csv", newline="", encoding="utf-8") as f:
            rows = list(csv.DictReader(f))
        starts = json.loads((out / "sweep.json").read_text(encoding="utf-8"))["grid"]["starts"]
    return GridRun(done.wall_s, done.cpu_s, len(rows), sum(r["status"] == "optimal" for r in rows),
                   sum(float(r["task_wall_s"]) for r in rows), starts)


def grid_label(grid: Sequence[str]) -> str:
    """Points per axis of the grid, e.g. ``"5 x 5 x 5"``."""
    from admissible_energy.studies.cli.ranges import parse_range

    return " x ".join(str(len(parse_range(text, "grid"))) for text in grid)


#: A sweep of one grid point: its wall time is a sweep's fixed cost (start-up).
STARTUP_GRID = ("40", "0.1", "0.1")


def grid_section(sizes: Sizes) -> Section:
    """The sweep of the targets: ``admissible sweep`` over ``sizes.grid`` (max T_a, the
    command's default starts, process backend, no figures) as a fresh process into a new
    folder, with 1 and 2 workers alternately, ``sizes.grid_repeats`` times each; the
    minimum of each is kept and the 1-worker time is the reference of the 2-worker one. The
    toolkit's byte code is kept in a temporary folder, as for an installed package
    (:func:`studies.benchmark.load.installed_byte_code`; section 8 does the same)."""
    label = grid_label(sizes.grid)
    case = f"{label} sweep (admissible sweep, fresh process)"
    if importlib.util.find_spec("admissible_energy.studies.sweep") is None:
        row = Row("sweep_grid", case, "admissible sweep", 1, math.nan,
                  note="not available: studies/sweep.py does not exist")
        return Section([row], "### The sweep of the targets\n\nNot available: studies/sweep.py does not exist.\n",
                       {"label": label, "unavailable": "studies/sweep.py does not exist"})
    with tempfile.TemporaryDirectory(prefix="admissible-pyc-") as pyc:
        runs, big, probes, startups = _measure(sizes, installed_byte_code(pyc))
    best = _best(runs)
    rows = _worker_rows("sweep_grid", case, runs, best)
    big_best = _best(big) if sizes.speedup_grid else {}
    if sizes.speedup_grid:
        rows += _worker_rows("sweep_speedup", f"{grid_label(sizes.speedup_grid)} sweep (admissible sweep, fresh "
                             "process)", big, big_best)
    alone, together = min(p["alone_s"] for p in probes), min(p["together_s"] for p in probes)
    capacity = {"alone_s": alone, "together_s": together, "capacity": 2 * alone / together}
    rows.append(Row("machine_capacity", "the CPU-bound calibration loop in 2 processes at once vs 1 alone",
                    "2 processes at once (two copies, slower one's time)", 2, capacity["together_s"],
                    "1 process alone", 1, capacity["alone_s"], size=CALIBRATION_LOOP_N, workers=2,
                    note=f"capacity {capacity['capacity']:.2f}x of one core's throughput; measured "
                         f"{len(probes)} times between the sweep runs, each {_capacities(probes)}"))
    startup = min((r.wall_s for r in startups if math.isfinite(r.wall_s)), default=math.nan)
    one = best[1]
    per_point = (one.wall_s - startup) / (one.tasks - 1) if one.tasks > 1 else math.nan
    rows.append(Row("sweep_startup", "the same command over one grid point, 1 worker (start-up)", "admissible sweep",
                    1, startup, size=1, workers=1,
                    note=f"per grid point after start-up on the {label} sweep: {per_point * 1e3:.2f} ms"))
    speed_section = "sweep_speedup" if sizes.speedup_grid else "sweep_grid"
    every = [r for done in (*runs.values(), *big.values()) for r in done]
    summary = {
        "startup_s": startup, "per_point_s": per_point,
        "capacity": capacity["capacity"],
        "label": label, "grid": sizes.grid, "wall_s": {w: best[w].wall_s for w in GRID_WORKERS},
        "grid_speedup": next(r.ratio for r in rows if r.section == "sweep_grid" and r.workers == max(GRID_WORKERS)),
        "speedup": next(r.ratio for r in rows if r.section == speed_section and r.workers == max(GRID_WORKERS)),
        "speedup_label": grid_label(sizes.speedup_grid or sizes.grid),
        "speedup_wall_s": {w: (big_best or best)[w].wall_s for w in GRID_WORKERS},
        "tasks": {w: best[w].tasks for w in GRID_WORKERS},
        "optimal": {w: best[w].optimal for w in GRID_WORKERS}, "starts": best[1].starts,
        "failures": [r.failure for r in every if r.failure],
        "timed_out": any("timed out" in r.failure for r in every),
    }
    return Section(rows, _grid_markdown(rows, runs, summary, sizes), summary)


def _measure(sizes: Sizes, env: dict[str, str]) -> tuple[dict[int, list[GridRun]], dict[int, list[GridRun]],
                                                         list[dict[str, float]], list[GridRun]]:
    """The section's runs in ``env``: the sweep runs of each worker count (grid, speedup grid),
    the capacity probes and the one-point start-up runs, alternately ``sizes.grid_repeats`` times."""
    # Untimed: the first run of a code version compiles the solvers into the disk cache (and
    # the toolkit's byte code into the environment's folder).
    _grid_run(STARTUP_GRID, 1, sizes.grid_timeout_s, env)
    runs: dict[int, list[GridRun]] = {w: [] for w in GRID_WORKERS}
    big: dict[int, list[GridRun]] = {w: [] for w in GRID_WORKERS}
    probes, startups = [], []
    for _ in range(sizes.grid_repeats):
        for workers in GRID_WORKERS:
            runs[workers].append(_grid_run(sizes.grid, workers, sizes.grid_timeout_s, env))
        for workers in GRID_WORKERS if sizes.speedup_grid else ():
            big[workers].append(_grid_run(sizes.speedup_grid, workers, sizes.grid_timeout_s, env))
        # The fixed cost of a sweep: the same command over a single grid point, 1 worker.
        startups.append(runs[1][-1] if tuple(sizes.grid) == STARTUP_GRID
                        else _grid_run(STARTUP_GRID, 1, sizes.grid_timeout_s, env))
        # Between the sweep runs, so that both see the machine in the same state.
        probes.append(loop_capacity(1))
    return runs, big, probes, startups


def _capacities(probes: list[dict[str, float]]) -> str:
    return ", ".join(f"{p['capacity']:.2f}x" for p in probes)


def _best(runs: dict[int, list[GridRun]]) -> dict[int, GridRun]:
    """The fastest run of each worker count (the last one where none finished)."""
    out = {}
    for workers, done in runs.items():
        timed = [r for r in done if math.isfinite(r.wall_s)]
        out[workers] = min(timed, key=lambda r: r.wall_s) if timed else done[-1]
    return out


def _search(starts: int | None) -> str:
    """How the sweep's optimisations searched, from ``sweep.json``'s ``starts``."""
    return "the grid search" if starts is None else f"{starts} starts"


def _worker_rows(section: str, case: str, runs: dict[int, list[GridRun]], best: dict[int, GridRun]) -> list[Row]:
    """One row per worker count; the 2-worker row's reference is the 1-worker run."""
    rows = []
    for workers in GRID_WORKERS:
        b = best[workers]
        times = ", ".join(f"{r.wall_s:.2f}" if math.isfinite(r.wall_s) else r.failure for r in runs[workers])
        note = (f"{b.optimal} of {b.tasks} optimal; {_search(b.starts)}; task time in the workers {b.task_s:.2f} s; "
                f"CPU time {b.cpu_s:.2f} s; runs (s): {times}") if math.isfinite(b.wall_s) else f"not measured: {times}"
        reference = (("same sweep, 1 worker", best[1].tasks or 1, best[1].wall_s) if workers > 1
                     else ("", math.nan, math.nan))
        rows.append(Row(section, f"{case}, {workers} worker{'s' if workers > 1 else ''}", "admissible sweep",
                        b.tasks or 1, b.wall_s, *reference, size=b.tasks, workers=workers, note=note))
    return rows


def _grid_markdown(rows: list[Row], runs: dict[int, list[GridRun]], summary: dict[str, Any], sizes: Sizes) -> str:
    angles, upper, lower = sizes.grid
    order = ", ".join(str(w) for _ in range(sizes.grid_repeats) for w in GRID_WORKERS)
    lines = [
        f"### The sweep of the targets: {summary['label']} grid, 1 and 2 workers",
        "",
        f"`admissible sweep --angles {angles} --upper-link {upper} --lower-link {lower} --objective max "
        "--indicator Ta --backend processes --workers N --output NEW --no-plots` as a fresh process: interpreter "
        "start, imports (the toolkit's byte code kept in a temporary folder, as for an installed package), the "
        "process pool's start-up (forkserver and its preloaded imports), the NLP builds in "
        "each worker, every optimisation (the command's default search: "
        f"{_search(summary['starts'])}) and the table are all in the time. Workers run alternately ({order}), each run "
        "into a new folder; the minimum of each worker count is kept. Task time in the workers is the sum of the "
        "rows' `task_wall_s`; divided by the workers, it is what the run's wall time would be with no fixed costs "
        "and perfect division.",
        "",
        "| workers | runs (s) | wall s (min) | CPU s (process tree) | s per point | task time in the workers s | "
        "optimal | speedup vs 1 worker |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in (r for r in rows if r.section == "sweep_grid"):
        w = int(r.workers)
        times = ", ".join(f"{x.wall_s:.2f}" if math.isfinite(x.wall_s) else x.failure for x in runs[w])
        best = min((x for x in runs[w] if math.isfinite(x.wall_s)), key=lambda x: x.wall_s, default=None)
        task = f"{best.task_s:.2f}" if best else "-"
        cpu = f"{best.cpu_s:.2f}" if best else "-"
        optimal = f"{best.optimal} of {best.tasks}" if best else "-"
        speedup = f"{r.ratio:.2f}x" if math.isfinite(r.ratio) else "-"
        wall = f"{r.subject_total_s:.2f}" if math.isfinite(r.subject_total_s) else "-"
        per = f"{r.subject_s:.3f}" if math.isfinite(r.subject_s) else "-"
        lines.append(f"| {w} | {times} | {wall} | {cpu} | {per} | {task} | {optimal} | {speedup} |")
    big = [r for r in rows if r.section == "sweep_speedup"]
    if big:
        lines += ["", f"The 2-worker speedup is judged on a larger sweep, {summary['speedup_label']} points, the "
                  "same command otherwise: on the grid above a fresh command's fixed start-up (which no number of "
                  "workers shares) is as long as the work, which bounds any speedup far below the machine's "
                  "capacity.", "", "| workers | wall s (min) | s per point | speedup vs 1 worker | note |",
                  "|---|---|---|---|---|"]
        for r in big:
            speedup = f"{r.ratio:.2f}x" if math.isfinite(r.ratio) else "-"
            lines.append(f"| {int(r.workers)} | {r.subject_total_s:.2f} | {r.subject_s:.4f} | {speedup} | {r.note} |")
    cap = next(r for r in rows if r.section == "machine_capacity")
    lines += ["", f"What two processes get from this machine, measured in this run after each round of sweep runs: "
              f"a CPU-bound Python loop ({CALIBRATION_LOOP_N:,} iterations, no memory traffic) took "
              f"{cap.reference_total_s:.2f} s in one process alone and {cap.subject_total_s:.2f} s in each of two "
              f"processes at once (minimum of each), so two processes have **{summary['capacity']:.2f}x** the "
              f"throughput of one here (2x on two free cores; each measurement: {cap.note.split('each ')[-1]}). "
              "Other processes on the host change it from minute to minute, so it and the speedups, measured "
              "minutes apart, move independently.", ""]
    return "\n".join(lines)
