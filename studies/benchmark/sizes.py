"""How much the benchmark measures: problem sizes, repeats and time limits, full and quick."""

from __future__ import annotations

import dataclasses

#: The sweep of the targets (``admissible sweep`` ranges: angles deg, upper and lower link m).
TARGET_GRID = ("20:40:5", "0.06:0.14:5", "0.06:0.15:5")
#: The sweep of the 2-worker speedup: large enough that the work (about 4 s on one worker)
#: outweighs a fresh command's fixed start-up (about 0.8 s), which no worker count shares.
SPEEDUP_GRID = ("20:40:9", "0.06:0.14:9", "0.06:0.15:9")


@dataclasses.dataclass(frozen=True)
class Sizes:
    """How much the benchmark measures.

    Attributes
    ----------
    objectives, angles_deg
        NLP problems: every objective at every slope angle (deg), indicator T_a.
    n_starts
        Starts per NLP problem (:func:`optim.starts.default_starts`).
    repeats
        Timings per measurement (of the NLP section: its uncompiled comparisons); the minimum
        is kept (the least disturbed by other load).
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
    capacity_repeats
        Runs of the calibration loop alone and in pairs per capacity measurement of the
        sweep growth study (:func:`studies.benchmark.load.loop_capacity`).
    speedup_grid
        ``admissible sweep`` ranges of the sweep whose 2-worker speedup is judged (``None``:
        not measured).
    coldstart_repeats
        Fresh-process runs of each start-up measurement after its first.
    compiled_repeats
        Timings per measurement of the compiled NLP comparisons (the toolkit's compiled
        calls and the compiled peers, interleaved): a run takes milliseconds there, so
        more of them fit, and the fastest of a few is at the mercy of the machine's
        slower seconds.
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
    capacity_repeats: int
    speedup_grid: tuple[str, str, str] | None = None
    coldstart_repeats: int = 7
    compiled_repeats: int = 9


FULL = Sizes(("max", "min"), (15.0, 25.0, 35.0, 40.0, 50.0, 65.0), 8, 3, (1, 2, 4, 8, 16), 100_000, 2000, 2000, 300.0,
             (4, 8, 16), (1, 2), 4, TARGET_GRID, 3, 900.0, 2, SPEEDUP_GRID, 9, 9)
QUICK = Sizes(("max",), (35.0,), 2, 1, (1, 2), 2000, 100, 600, 60.0, (2,), (1, 2), 1, ("40", "0.1", "0.1"), 1,
              120.0, 1, None, 1, 1)
