"""Sizing of the 3-D search (``optimise3d(..., search=True)``) against the 16-start multistart.

Run as ``python -m admissible_energy.studies.benchmark.search3d_sizing OUTPUT_DIR``. On the
benchmark's asymmetric 3-D problems (:data:`studies.benchmark.robot3d.PROBLEMS`, max T_a,
thesis card, SQP compiled) the multistart's verified optimum is the reference; the search
is run with at most 4, 8 and every (17) start polished (:data:`optim.search.POLISHES`),
stopping once two agree. Each call is timed after one untimed call (the NLPs built), the
search and the multistart in turn, fastest of ``repeats``. A miss: the search's verified
value short of the reference by more than 1e-6 J. Writes ``OUTPUT_DIR/search3d_sizing.md``.
"""

from __future__ import annotations

import math
import os
import sys
import time
from pathlib import Path
from unittest import mock

from admissible_energy.studies.infra.atomic import write_text
from .robot3d import PROBLEMS

POLISH_SETTINGS = (4, 8, 17)
MISS_J = 1e-6


def _timed(call, repeats: int):
    runs = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        result = call()
        runs.append(time.perf_counter() - t0)
    return min(runs), result


def main(output_dir: str, repeats: int = 3) -> None:
    """Write the table of values and times."""
    from admissible_energy.dynamics.robot.card import load_card
    from admissible_energy.dynamics.robot.terrain import Terrain
    from admissible_energy.optim import search
    from admissible_energy.optim.robot_problem import optimise3d

    card = load_card()
    load = [os.getloadavg()[0]]
    lines = ["# Sizing of the 3-D search against the 16-start multistart", "",
             "Made by `python -m admissible_energy.studies.benchmark.search3d_sizing` (SQP compiled, fastest of "
             f"{repeats}, search and multistart in turn). Each cell: search time ms / multistart time ms, starts "
             "polished, and the search's verified T_a minus the multistart's (J; a miss below -1e-6).", "",
             "| problem | " + " | ".join(f"at most {n} polished" for n in POLISH_SETTINGS) + " |",
             "|---|" + "---|" * len(POLISH_SETTINGS)]
    misses = {n: 0 for n in POLISH_SETTINGS}
    for angle, yaw, side in PROBLEMS:
        terrain = Terrain(math.radians(angle), math.radians(yaw), side)
        cells = []
        for n in POLISH_SETTINGS:
            with mock.patch.object(search, "POLISHES", n):
                optimise3d(card, terrain, "max", jit=True, search=True)
                ours, found = _timed(lambda: optimise3d(card, terrain, "max", jit=True, search=True), repeats)
            peer, reference = _timed(lambda: optimise3d(card, terrain, "max", jit=True), repeats)
            gap = found.value_J - reference.value_J
            misses[n] += gap < -MISS_J
            cells.append(f"{ours * 1e3:.0f} / {peer * 1e3:.0f} ms, {found.starts} polished, {gap:+.2g} J")
            load.append(os.getloadavg()[0])
        case = f"{angle:g} deg, " + ("one-sided (left)" if side == "left" else f"yaw {yaw:g}")
        lines.append(f"| {case} | " + " | ".join(cells) + " |")
    lines += ["", "Misses: " + ", ".join(f"{misses[n]} of {len(PROBLEMS)} at most {n} polished"
                                          for n in POLISH_SETTINGS) + ".",
              f"1-minute load average {min(load):.2f} to {max(load):.2f} during the runs (2 cores)."]
    Path(output_dir).mkdir(parents=True, exist_ok=True)
    write_text(Path(output_dir) / "search3d_sizing.md", "\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main(sys.argv[1], *(int(a) for a in sys.argv[2:3]))
