"""The design problem as a user calls it: :func:`optim.link_design.optimise_design` at one
slope angle (the design grid of joints and link lengths screened, its best points polished by
the design NLP with the link lengths free, then the candidate lengths re-optimised and
verified), as ``admissible design --angles A`` calls it."""

from __future__ import annotations

import math
import time

from admissible_energy.dynamics.platform import Platform
from admissible_energy.optim.screening import DESIGN_JOINT_POINTS, DESIGN_LENGTH_POINTS

from .fallbacks import counting_solves
from .records import Row, Section
from .sizes import Sizes

#: The slope angle of the design problems, deg.
DESIGN_ANGLE_DEG = 35.0


def _timed(platform: Platform, objective: str, repeats: int) -> tuple[float, object, str]:
    """Fastest of ``repeats`` calls (s), the last result, and the IPOPT fallbacks of one
    more, untimed call."""
    from admissible_energy.optim.link_design import optimise_design

    angles = [math.radians(DESIGN_ANGLE_DEG)]
    times, result = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        result = optimise_design(platform, angles, objective)
        times.append(time.perf_counter() - t0)
    with counting_solves() as count:
        optimise_design(platform, angles, objective)
    return min(times), result, count.text()


def design_section(platform: Platform, sizes: Sizes) -> Section:
    """Wall time of the single-angle design problem, max and min, as a user calls it."""
    from admissible_energy.optim.link_design import optimise_design

    optimise_design(platform, [math.radians(DESIGN_ANGLE_DEG)], sizes.objectives[0])  # builds, out of the times
    rows = []
    for objective in sizes.objectives:
        wall, result, fallbacks = _timed(platform, objective, sizes.repeats)
        upper, lower = result.lengths_m
        rows.append(Row("design", f"{objective} T_a at {DESIGN_ANGLE_DEG:g} deg, link lengths free",
                        "optimise_design, design grid, the re-optimisations by the grid search, verified", 1, wall,
                        size=1, workers=1, subject_value_J=float(result.values_J[0]),
                        note=f"lengths {upper * 1e3:.1f} / {lower * 1e3:.1f} mm; IPOPT fallbacks {fallbacks} NLP "
                             "solves"))
    lines = ["## 1b. The design problem as a user calls it", "",
             f"`optimise_design(platform, [{DESIGN_ANGLE_DEG:g} deg], objective)` (what `admissible design --angles "
             f"{DESIGN_ANGLE_DEG:g}` calls): the design grid ({DESIGN_JOINT_POINTS} points per joint, "
             f"{DESIGN_LENGTH_POINTS} per link length: {DESIGN_JOINT_POINTS ** 4 * DESIGN_LENGTH_POINTS ** 2:,} "
             "configurations in one mapped call) screened, its best distinct feasible points polished by the "
             "design NLP of their contact sets with the link lengths free, then the candidate lengths "
             "re-optimised over the joints (`optimise`'s grid search) and verified; CasADi's "
             "virtual machine (the design has no compiled path); the fastest of the repeats. No peer: the "
             "figure is the toolkit's own. IPOPT fallbacks are counted in a separate, untimed call.", "",
             "| problem | s | T_a (J) | note |", "|---|---|---|---|"]
    lines += [f"| {r.case} | {r.subject_total_s:.3f} | {r.subject_value_J:.6f} | {r.note} |" for r in rows]
    lines.append("")
    return Section(rows, "\n".join(lines), {})
