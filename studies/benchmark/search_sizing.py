"""Sizing study of the default grid search of :func:`optim.solve.optimise`.

How many grid points per joint and how many polishes does the search need to find the
verified optimum? The problems: the benchmark's 12 planar ones (max and min T_a at 15 to
65 deg, default platform) and every optimal point of the committed sweep
(``results/sweep/sweep.csv``: slope angle, link lengths, objective). The reference of each
is the best of (a) the value committed there (for the benchmark problems, the multistart
``optimise(..., n_starts=8)``: 8 deterministic starts and the 4 best grid points) and
(b) a dense search: a 9^4 grid with its 8 best distinct feasible points all polished.
Every setting (grid points per joint, most polishes, stop once two polishes agree or
not) is run on every problem by the search alone (no multistart fallback), verified as
``optimise`` verifies. A miss: the verified value short of the reference by more than
1e-6 J (relative above 1 J), or nothing verified.

Run as ``python -m admissible_energy.studies.benchmark.search_sizing [output-dir]``
(default ``results/search_sizing``); writes ``search_sizing.csv`` (one row per setting)
and prints it. About a minute with the compiled SQP.
"""

from __future__ import annotations

import csv
import math
import sys
import time
from pathlib import Path

import numpy as np

from admissible_energy.dynamics.platform import Platform, load_platform

from .fallbacks import counting_solves

ANGLES_DEG = (15.0, 25.0, 35.0, 40.0, 50.0, 65.0)
PER_AXIS = (3, 4, 5, 6, 7)
POLISHES = (1, 2, 3, 4, 6)
#: The dense reference: grid points per joint and polishes (never stopping early).
DENSE = (9, 8)
MISS_TOLERANCE = 1e-6
SWEEP_CSV = Path(__file__).resolve().parents[2] / "results" / "sweep" / "sweep.csv"


def _problems(platform: Platform) -> list[tuple[str, Platform, str, float, float]]:
    """``(label, platform, objective, angle rad, reference value J or NaN)`` of every problem."""
    from admissible_energy.optim.link_lengths import with_link_lengths
    from admissible_energy.optim.solve import optimise

    out = []
    for objective in ("max", "min"):
        for angle in ANGLES_DEG:
            ref = optimise(platform, objective, math.radians(angle), n_starts=8, jit=True).value_J
            out.append((f"benchmark {objective} {angle:g}", platform, objective, math.radians(angle), ref))
    with SWEEP_CSV.open() as handle:
        for row in csv.DictReader(handle):
            if row["status"] != "optimal":
                continue
            p = with_link_lengths(platform, float(row["upper_link_m"]), float(row["lower_link_m"]))
            out.append((f"sweep {row['objective']} {row['angle_deg']} {row['upper_link_m']}/{row['lower_link_m']}",
                        p, row["objective"], math.radians(float(row["angle_deg"])), float(row["value_J"])))
    return out


def search_only(platform: Platform, objective: str, angle_rad: float, settings) -> tuple[float, int, float]:
    """``(verified value J or NaN, polishes, wall s)`` of the grid search alone (no fallback)."""
    from admissible_energy.optim import solve
    from admissible_energy.optim.loop import best_verified

    sense = 1.0 if objective == "max" else -1.0
    t0 = time.perf_counter()
    P = solve.nlp_parameters(platform, angle_rad, platform.speed_m_s, sense)
    problem = solve.PlanarProblem(platform, objective, angle_rad, platform.speed_m_s, "Ta", sense, P, solve.SOLVERS,
                                  True, settings=settings)
    solutions, polished = problem.search()
    best = best_verified(solutions, sense, problem.verify).verified
    return (math.nan if best is None else best.value), polished, time.perf_counter() - t0


def _missed(value: float, reference: float, sense: float) -> bool:
    return not math.isfinite(value) or sense * (reference - value) > MISS_TOLERANCE * max(1.0, abs(reference))


def main(output: str = "results/search_sizing") -> None:
    """Run every setting on every problem; write and print the table."""
    from admissible_energy.optim.search import SearchSettings

    platform = load_platform()
    problems = _problems(platform)
    references = []
    for _, p, objective, angle, committed in problems:
        sense = 1.0 if objective == "max" else -1.0
        dense = search_only(p, objective, angle, SearchSettings(DENSE[0], DENSE[1], DENSE[1] + 1))[0]
        finite = [v for v in (committed, dense) if math.isfinite(v)]
        references.append(max(finite, key=lambda v: sense * v) if finite else math.nan)
    rows = []
    for per_axis in PER_AXIS:
        for polishes in POLISHES:
            # Stopping once two agree, and never stopping early (one polish: the same).
            for agreeing in sorted({min(2, polishes + 1), polishes + 1}):
                rows.append(_setting(problems, references, SearchSettings(per_axis, polishes, agreeing)))
    out = Path(output)
    out.mkdir(parents=True, exist_ok=True)
    with (out / "search_sizing.csv").open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    print(f"{len(problems)} problems; dense reference better than the committed value on "
          f"{sum(1 for (_, _, o, _, c), r in zip(problems, references) if _missed(c, r, 1.0 if o == 'max' else -1.0))}")
    for row in rows:
        print(row)


def _setting(problems, references, settings) -> dict:
    misses, worst, polished, times = [], 0.0, [], []
    with counting_solves() as count:
        for (label, p, objective, angle, _), reference in zip(problems, references):
            sense = 1.0 if objective == "max" else -1.0
            value, k, wall = search_only(p, objective, angle, settings)
            polished.append(k)
            times.append(wall)
            if _missed(value, reference, sense):
                misses.append(label)
                worst = max(worst, sense * (reference - value) if math.isfinite(value) else math.inf)
    return {"per_axis": settings.per_axis, "polishes": settings.polishes,
            "stop_when_agreeing": settings.agreeing if settings.agreeing <= settings.polishes else "never",
            "problems": len(problems), "misses": len(misses), "worst_shortfall_J": f"{worst:.3g}",
            "mean_polishes": f"{np.mean(polished):.2f}", "max_polishes": max(polished),
            "mean_ms": f"{1e3 * np.mean(times):.2f}", "max_ms": f"{1e3 * np.max(times):.2f}",
            "ipopt_fallbacks": count.text(), "missed": ";".join(misses[:6])}


if __name__ == "__main__":
    main(*sys.argv[1:2])
