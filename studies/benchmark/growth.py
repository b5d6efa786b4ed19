"""Section 4, growth: multistart solve time against the number of starts (toolkit and
baseline), and sweep time against sweep size and workers (:func:`studies.sweep.run_sweep`
in this process)."""

from __future__ import annotations

import importlib.util
import math
import os
import tempfile
import time
from typing import Callable

import numpy as np

from admissible_energy.dynamics.platform import Platform, load_platform

from .load import loop_capacity, process_tree_cpu_s
from .peers import peers_available
from .records import Row, Section
from .sizes import Sizes
from .solves import Problem, compare_optima, judged_value, toolkit_solve, verify_best


def growth_section(platform: Platform, sizes: Sizes) -> Section:
    """Solve time against the number of starts: the toolkit (peers' starts, no screening,
    virtual machine) and every uncompiled peer from the same starts, each peer's time its
    solves plus the judge's verification of its solutions."""
    from admissible_energy.optim.solve import default_starts

    problem = Problem("max", 35.0)
    toolkit_solve(platform, problem, default_starts(platform, 1))  # builds and first calls, out of the times
    peers = peers_available(False)
    rows = []
    for k in sizes.growth_starts:
        starts = default_starts(platform, k)
        ours = toolkit_solve(platform, problem, starts)
        value = judged_value(platform, problem, ours.q)
        for peer, spec in peers.items():
            outcomes = [spec.solve(platform, problem, x0) for x0 in starts]
            verdict = verify_best(platform, problem, outcomes)
            solve_s = sum(o.time_s for o in outcomes)
            rows.append(Row(f"growth_starts_{peer}", f"{problem.name}, {k} starts", f"toolkit optimise, {k} starts",
                            1, ours.time_s, f"{peer}, {k} starts, solves + verification", 1,
                            solve_s + verdict.time_s, size=k, workers=1, subject_value_J=value,
                            reference_value_J=verdict.value_J, reference_solve_s=solve_s,
                            reference_verify_s=verdict.time_s, reference_judged=verdict.judged,
                            note=f"{ours.detail}; optimum {compare_optima(value, verdict.value_J, problem.sense)}"))
    lines = ["## 4. Growth", "", f"### Solve time against the number of starts ({problem.name}, the same starts "
             "for the toolkit and every uncompiled peer; virtual machine; each peer's time includes the judge's "
             "verification)", "",
             "| starts | toolkit s | " + " | ".join(f"{p} s | ratio" for p in peers) + " | toolkit T_a (J) |",
             "|---|---|" + "---|---|" * len(peers) + "---|"]
    for k in sizes.growth_starts:
        own = [next(r for r in rows if r.section == f"growth_starts_{p}" and r.size == k) for p in peers]
        lines.append(f"| {k} | {own[0].subject_total_s:.4f} | "
                     + " | ".join(f"{r.reference_total_s:.4f} | {r.ratio:.2f}" for r in own)
                     + f" | {own[0].subject_value_J:.6f} |")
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
        row = Row("growth_sweep", "sweep time vs size and workers", "admissible_energy.studies.sweep", 1, math.nan,
                  note=f"not available: {run}")
        return Section([row], f"### Sweep time against size and workers\n\nNot available: {run}.\n", {})
    start_method, startup_s = _worker_startup()
    # Untimed: the first sweep of a code version compiles the workers' solvers into the disk cache.
    run(min(sizes.sweep_sizes), max(sizes.sweep_workers), sizes.sweep_starts)
    rows, probes = [], []
    for size in sizes.sweep_sizes:
        serial_s = math.nan
        for workers in sizes.sweep_workers:
            wall, cpu, note = run(size, workers, sizes.sweep_starts)
            serial_s = wall if workers == 1 else serial_s
            reference = ("same sweep, 1 worker", size, serial_s) if workers > 1 else ("", math.nan, math.nan)
            rows.append(Row("growth_sweep", f"{size} grid points, {workers} workers",
                            "admissible_energy.studies.sweep.run_sweep", size, wall, *reference, size=size,
                            workers=workers, note=f"{note}; CPU time {cpu:.2f} s"))
        # After each size's runs, so that the capacity is read in the state they ran in.
        probes.append(loop_capacity(sizes.capacity_repeats))
    capacity = 2 * min(p["alone_s"] for p in probes) / min(p["together_s"] for p in probes)
    return Section(rows, _sweep_markdown(rows, sizes.sweep_starts, start_method, startup_s, probes, capacity),
                   {"capacity": capacity})


def _tree_cpu_s() -> float:
    """CPU time (s) of this process and of its forkserver with every worker it reaped."""
    from multiprocessing import forkserver

    pid = getattr(forkserver._forkserver, "_forkserver_pid", None)
    return time.process_time() + (process_tree_cpu_s(pid) if pid else math.nan)


def _worker_startup() -> tuple[str, float]:
    """Start method of the sweep's process pool and the wall time (s) until it first runs a
    task in a new worker: the forkserver's start and preloaded imports when this process
    has not started it yet, next to nothing after; one bare interpreter start with spawn."""
    import concurrent.futures

    from admissible_energy.studies.infra import backends
    from admissible_energy.studies import sweep

    t0 = time.perf_counter()
    context = backends.worker_context(sweep.run_task)
    with concurrent.futures.ProcessPoolExecutor(1, mp_context=context) as pool:
        pool.submit(os.getpid).result()
    return context.get_start_method(), time.perf_counter() - t0


def _sweep_runner() -> Callable[[int, int, int], tuple[float, float, str]] | str:
    """A function ``(grid points, workers, starts) -> (wall s, CPU s, note)`` running a
    sweep, or why there is none; the CPU time is this process's and its workers'."""
    if importlib.util.find_spec("admissible_energy.studies.sweep") is None:
        return "studies/sweep.py does not exist"
    from .. import sweep

    if not all(hasattr(sweep, name) for name in ("run_sweep", "SweepSpec")):
        return "studies/sweep.py has no run_sweep(SweepSpec, ...)"
    from admissible_energy.optim.link_lengths import own_link_lengths

    own = own_link_lengths(load_platform())
    if own is None:
        return "the default platform's limbs differ, so it has no single pair of link lengths to sweep"

    def run(size: int, workers: int, starts: int) -> tuple[float, float, str]:
        spec = sweep.SweepSpec(tuple(np.linspace(20.0, 45.0, size)), (own[0],), (own[1],), ("max",), "Ta", starts)
        with tempfile.TemporaryDirectory(prefix="admissible-sweep-") as tmp:
            c0, t0 = _tree_cpu_s(), time.perf_counter()
            summary = sweep.run_sweep(spec, tmp, "processes", workers, progress=False, plots=False)
            wall, cpu = time.perf_counter() - t0, _tree_cpu_s() - c0
        return wall, cpu, f"{summary.tasks - summary.failed} of {summary.tasks} optimal; process backend"

    return run


def _sweep_markdown(rows: list[Row], starts: int, start_method: str, startup_s: float,
                    probes: list[dict[str, float]], capacity: float) -> str:
    if start_method == "forkserver":
        pool = (f"workers forked from this process's forkserver, started with its preloaded imports before the "
                f"runs ({startup_s:.2f} s, not in the times); worker forks and NLP builds are in the time")
    else:
        pool = f"{start_method} workers: interpreter start, imports and NLP builds are in the time"
    lines = ["### Sweep time against size and workers", "",
             f"`studies.sweep.run_sweep` in this process: max T_a over obstacle angles 20-45 deg at the platform's "
             f"own link lengths, {starts} starts per point, process backend ({pool}), fresh output folder, "
             "no figures. CPU time: this process's and its workers' (read from the forkserver, which reaps them). "
             "The machine's two-process capacity (the CPU-bound calibration loop of the next section, 1 process "
             "alone against 2 at once) was measured after each size's runs: "
             + ", ".join(f"{p['capacity']:.2f}x" for p in probes) + f"; {capacity:.2f}x from the minima.", "",
             "| grid points | workers | wall s | CPU s | s per point | speedup vs 1 worker | capacity then | "
             "speedup / capacity |", "|---|---|---|---|---|---|---|---|"]
    sizes = sorted({r.size for r in rows})
    for r in rows:
        probe = probes[sizes.index(r.size)]["capacity"]
        speedup = f"{r.ratio:.2f}x" if math.isfinite(r.ratio) else "-"
        share = f"{r.ratio / probe:.0%}" if math.isfinite(r.ratio) else "-"
        cpu = r.note.rsplit("CPU time ", 1)[1].removesuffix(" s")
        lines.append(f"| {r.size:g} | {r.workers:g} | {r.subject_total_s:.2f} | {cpu} | {r.subject_s:.3f} | "
                     f"{speedup} | {probe:.2f}x | {share} |")
    lines.append("")
    return "\n".join(lines)
