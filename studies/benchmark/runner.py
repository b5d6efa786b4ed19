"""Run every benchmark section and write ``benchmark.md`` and ``benchmark.csv``."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Callable

from admissible_energy.dynamics.platform import default_platform_path, load_platform

from admissible_energy.studies.infra import manifest
from admissible_energy.studies.infra.atomic import write_text, write_with
from admissible_energy.studies.infra.manifest import platform_identity
from .batch import batch_section
from .calibration import calibration_section
from .checks import check_peer_times
from .coldstart import coldstart_section
from .design_problem import design_section
from .grid import grid_section
from .growth import growth_section, sweep_section
from .load import between, snapshot
from .machine import machine_info
from .nlp import nlp_section, peer_names
from .profiling import profile_section
from .robot3d import robot3d_section
from .simulation import simulation_section
from .records import COLUMNS, Section
from .report import header_markdown, targets, targets_markdown
from .sizes import FULL, QUICK
from .solves import Problem
from .summary import summary_markdown
from .table import table_section


def run_benchmark(output: str | Path, quick: bool = False, robot: str | None = None) -> tuple[Path, Path]:
    """Run every measurement and write ``benchmark.md`` and ``benchmark.csv`` into ``output``;
    the 3-D section on the card ``robot`` (a path or built-in name; default the thesis platform).

    Returns
    -------
    tuple of Path
        The Markdown and CSV files, both written atomically.
    """
    import pandas as pd

    from admissible_energy.optim.solve import default_starts

    t0 = time.perf_counter()
    sizes = QUICK if quick else FULL
    info = machine_info()
    platform = load_platform()
    start = snapshot()
    loads: dict[str, dict] = {}

    def measured(name: str, run: Callable[[], Section]) -> Section:
        before = snapshot()
        section = run()
        loads[name] = between(before, snapshot())
        return section

    nlp = measured("NLP solves", lambda: nlp_section(platform, sizes))
    design = measured("design problem", lambda: design_section(platform, sizes))
    profile = measured("profile", lambda: profile_section(
        platform, Problem("max", 35.0), default_starts(platform, sizes.n_starts), nlp.summary["build_s"],
        5 * sizes.repeats if nlp.summary.get("jit") else 0))
    batch = measured("batch", lambda: batch_section(platform, sizes, info))
    growth = measured("growth in starts", lambda: growth_section(platform, sizes))
    sweep = measured("sweeps in this process", lambda: sweep_section(sizes))
    grid = measured("sweeps as fresh processes", lambda: grid_section(sizes))
    table = measured("Table 5.1", lambda: table_section(sizes.table_timeout_s, sizes.repeats))
    robot3d = measured("3-D model", lambda: robot3d_section(platform, sizes, robot))
    simulation = measured("simulation", lambda: simulation_section(quick))
    calibration = measured("calibration", lambda: calibration_section(quick, min(2, info["usable_cores"])))
    coldstart = measured("start-up", lambda: coldstart_section(sizes.coldstart_repeats))
    sections = [nlp, profile, design, batch, table, growth, sweep, grid, robot3d, simulation, calibration, coldstart]
    whole = between(start, snapshot())
    header = header_markdown(info, quick, time.perf_counter() - t0, whole["load_end"], whole, loads)
    results = (targets(nlp, batch, table, grid, info["usable_cores"], calibration, coldstart)
               + robot3d.summary["targets"])
    markdown = "\n".join([header, summary_markdown(nlp, sweep, grid, robot3d, design), targets_markdown(results),
                          *(s.markdown for s in sections)])
    every = [r for s in sections for r in s.rows]
    # A report whose peer times leave out their verification is not written.
    check_peer_times(every, peer_names(bool(nlp.summary.get("jit"))))
    frame = pd.DataFrame([r.record() for r in every], columns=list(COLUMNS))
    out = Path(output)
    md_path, csv_path = out / "benchmark.md", out / "benchmark.csv"
    write_with(csv_path, lambda tmp: frame.to_csv(tmp, index=False))
    write_text(md_path, markdown)
    manifest.record(out, [md_path, csv_path], "admissible benchmark" + (" --quick" if quick else "") + (f" --robot {robot}" if robot else ""),
                    platform_identity(platform.name, default_platform_path().read_text(encoding="utf-8")))
    return md_path, csv_path
