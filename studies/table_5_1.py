"""Regenerate Table 5.1 of the source thesis: configurations that maximise and minimise T_a.

The study optimises the configuration at the thesis's 40-degree slope (maximum and
minimum of T_a), evaluates T_a of the default and both optimised configurations at 25
and 35 degrees, and writes them beside the published values. The platform is the
calibrated default description (see :mod:`optim.calibration`), whose unpublished
parameters were identified on these same six published values (with the transition of
Section 5.2 and the optima's conditions); with ``--ensemble`` the report also gives the
spread over the calibration ensemble.

Outputs (all written atomically, only after every computation succeeded)::

    table_5_1.csv       configuration,RE,RS,FS,FE,Ta_25,Ta_35 (degrees, J)
    table_5_1.md        computed beside published, errors, optimiser status, platform
    configurations.png  the three configurations on a 40-degree slope
    ta_vs_angle.png     T_a from 20 to 45 degrees, published points marked
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import io
import math
from pathlib import Path

import numpy as np

from admissible_energy.dynamics.ensemble import default_ensemble_path, load_ensemble
from admissible_energy.dynamics.indicators import evaluate
from admissible_energy.dynamics.platform import JOINTS, Platform, default_platform_path, parse_platform, read_platform_text
from admissible_energy.optim.nearest import OPTIMAL_TOLERANCE_J, NearestOptimum, nearest_optimum
from admissible_energy.optim.solve import OptimisationResult, optimise
from admissible_energy.optim.targets import OPTIMISATION_ANGLE_DEG, OPTIMUM_AGREEMENT_DEG, TABLE_5_1, TABLE_ANGLES_DEG, published

from admissible_energy.studies.infra import atomic, manifest
from .ensemble_spread import TableSpread, table_spread
from admissible_energy.studies.infra.figure_process import FigureProcess
from .table_5_1_figures import FIGURE_FILES, draw_figures, figure_data
from admissible_energy.studies.infra.manifest import platform_identity, platform_text
from admissible_energy.studies.infra.provenance import markdown_versions

CSV_COLUMNS = ("configuration", "RE", "RS", "FS", "FE", "Ta_25", "Ta_35")
N_STARTS = 8


@dataclasses.dataclass(frozen=True)
class TableRow:
    """One computed row of the table.

    Attributes
    ----------
    configuration
        ``"default"``, ``"max"`` or ``"min"``.
    q_rad
        Joint angles [RE, RS, FS, FE], rad.
    Ta_J
        Computed T_a by slope angle (degrees), J.
    optimisation
        The optimisation that produced ``q_rad`` (``None`` for the default configuration).
    nearest_published
        The point of the optimal set nearest the published configuration in the largest
        joint difference (``None`` for the default configuration); it differs from
        ``q_rad`` where the optimum is not unique.
    """

    configuration: str
    q_rad: np.ndarray
    Ta_J: dict[float, float]
    optimisation: OptimisationResult | None
    nearest_published: NearestOptimum | None


@dataclasses.dataclass(frozen=True)
class Table51:
    """The regenerated table and what it was computed with."""

    rows: list[TableRow]
    platform: Platform
    platform_path: str
    spread: "TableSpread | None" = None
    ensemble_path: str = ""


def compute_table(platform: Platform, platform_path: str, n_starts: int = N_STARTS) -> Table51:
    """Optimise at 40 degrees and evaluate T_a of the three configurations.

    Raises
    ------
    SolveError
        If either optimisation fails (nothing is written then).
    """
    theta_opt = math.radians(OPTIMISATION_ANGLE_DEG)
    rows = [_row(platform, "default", np.radians(published("default").q_deg), None)]
    for objective in ("max", "min"):
        result = optimise(platform, objective, theta_opt, "Ta", n_starts=n_starts)
        rows.append(_row(platform, objective, result.q_rad, result))
    return Table51(rows, platform, platform_path)


def _row(platform: Platform, name: str, q_rad: np.ndarray, result: OptimisationResult | None) -> TableRow:
    values = {a: evaluate(platform, q_rad, math.radians(a)).Ta for a in TABLE_ANGLES_DEG}
    nearest = None if result is None else nearest_optimum(platform, result, np.radians(published(name).q_deg))
    return TableRow(name, np.asarray(q_rad), values, result, nearest)


def csv_text(table: Table51) -> str:
    """The table as CSV with :data:`CSV_COLUMNS` (angles in degrees, energies in J)."""
    lines = [",".join(CSV_COLUMNS)]
    for row in table.rows:
        q = [f"{math.degrees(v):.6f}" for v in row.q_rad]
        ta = [f"{row.Ta_J[a]:.6f}" for a in TABLE_ANGLES_DEG]
        lines.append(",".join([row.configuration, *q, *ta]))
    return "\n".join(lines) + "\n"


def markdown_text(table: Table51) -> str:
    """The Markdown report: computed beside published, with errors."""
    out = io.StringIO()
    w = out.write
    w("# Table 5.1 regenerated\n\n")
    w(f"Platform: {table.platform.name} (`{table.platform_path}`).\n\n")
    w(
        "**The platform was calibrated on Table 5.1's six published T_a values** (with the transition "
        "angle of Section 5.2 and the condition that the published optima are the optima at 40 degrees): "
        "agreement of T_a with the table is a check of the fit, not an independent validation; "
        "`calibration.md` gives the leave-one-out predictions, which are. It also gives the calibrated "
        "values beside their independent estimates, and the ensemble of platforms that reproduce the same "
        "data.\n\n"
    )
    w(f"Configurations optimised at {OPTIMISATION_ANGLE_DEG:g} deg, as in the thesis; T_a evaluated "
      f"at {table.platform.speed_m_s:.4f} m/s (calibrated approach speed).\n\n")
    w("## T_a (J): computed vs published\n\n")
    w("| configuration | T_a 25 deg | published | error | T_a 35 deg | published | error |\n")
    w("|---|---|---|---|---|---|---|\n")
    for row in table.rows:
        pub = published(row.configuration)
        cells = []
        for a in TABLE_ANGLES_DEG:
            err = 100.0 * (row.Ta_J[a] - pub.Ta_J[a]) / pub.Ta_J[a]
            cells += [f"{row.Ta_J[a]:.4f}", f"{pub.Ta_J[a]:.2f}", f"{err:+.2f} %"]
        w(f"| {row.configuration} | " + " | ".join(cells) + " |\n")
    w("\n## Joint angles (deg): computed vs published\n\n")
    w("| configuration | " + " | ".join(JOINTS) + " | largest difference | nearest optimum to the published one "
      "| its largest difference |\n")
    w("|---|" + "---|" * (len(JOINTS) + 3) + "\n")
    for row in table.rows:
        pub = np.array(published(row.configuration).q_deg)
        q = np.degrees(row.q_rad)
        cells = [f"{v:.2f} ({p:g})" for v, p in zip(q, pub)]
        near = row.nearest_published
        near_cells = "- | -" if near is None else (
            "[" + ", ".join(f"{v:.2f}" for v in np.degrees(near.q_rad)) + f"] | "
            f"{math.degrees(near.largest_difference_rad):.2f}")
        w(f"| {row.configuration} | " + " | ".join(cells) + f" | {np.max(np.abs(q - pub)):.2f} | {near_cells} |\n")
    w("\nComputed value first, published in brackets. The default configuration is the published one. "
      "The nearest optimum is, among the configurations within "
      f"{OPTIMAL_TOLERANCE_J * 1e6:g} uJ of the computed optimum at {OPTIMISATION_ANGLE_DEG:g} deg "
      "(same active contacts, every constraint met; `optim.nearest`), the one whose largest joint "
      "difference from the published configuration is smallest: where the optimum is a set "
      "rather than a point, it, not the point the solver returned, says whether the published "
      "configuration is one of the computed optima.\n\n")
    w("## Optimiser\n\n")
    w("| objective | status | T_a at 40 deg (J) | active contacts | binding constraints | max violation | starts |\n")
    w("|---|---|---|---|---|---|---|\n")
    for row in table.rows:
        r = row.optimisation
        if r is None:
            continue
        w(f"| {r.objective} | {r.status} ({r.solver}) | {r.value_J:.6f} | {', '.join(r.indicators.active_contacts)} | "
          f"{', '.join(r.binding_constraints) or 'none'} | {_violation(r.max_violation)} | {r.starts} |\n")
    w("\n")
    w(_min_note(table))
    if table.spread is not None:
        w("\n" + spread_markdown(table))
    w("\n" + markdown_versions())
    return out.getvalue()


def spread_markdown(table: Table51) -> str:
    """The table's spread over the calibration ensemble, as Markdown."""
    sp = table.spread
    lines = ["## Spread over the calibration ensemble\n",
             f"The same computation on each of {sp.members} platforms of the ensemble `{table.ensemble_path}` "
             f"({sp.failed} without a verified optimum), every one of which reproduces the published data within "
             "its printed precision: each member's own optima at 40 deg, and T_a of the default configuration and "
             "of those optima.\n",
             "| configuration | T_a 25 deg: min / median / max (J) | T_a 35 deg: min / median / max (J) |",
             "|---|---|---|"]
    for name in ("default", "max", "min"):
        cells = [" / ".join(f"{sp.Ta_J[(name, a)][k]:.4f}" for k in ("min", "median", "max")) for a in TABLE_ANGLES_DEG]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    lines += ["", "| optimum | " + " | ".join(f"{j} (deg)" for j in JOINTS) +
              " | nearest optimum from the published one (deg) |", "|---|" + "---|" * (len(JOINTS) + 1)]
    for kind in ("max", "min"):
        cells = [" / ".join(f"{sp.q_deg[(kind, j)][k]:.1f}" for k in ("min", "median", "max")) for j in JOINTS]
        near = " / ".join(f"{sp.nearest_deg[kind][k]:.2f}" for k in ("min", "median", "max"))
        lines.append(f"| {kind} | " + " | ".join(cells) + f" | {near} |")
    lines.append("\nEach cell is min / median / max over the members. Where the minimum is a set, its joint angles "
                 "are where each member's optimiser landed on it; the nearest-optimum distance is the comparable "
                 "number.\n")
    return "\n".join(lines)


def _violation(value: float) -> str:
    """A constraint violation for the report: rounding-level values (machine-dependent
    in their last digits) as a bound, so the report is the same on every machine."""
    return "< 1e-9" if value < 1e-9 else f"{value:.1e}"


def _min_note(table: Table51) -> str:
    """Why the minimiser need not land on the published minimum."""
    row = next(r for r in table.rows if r.configuration == "min")
    theta = math.radians(OPTIMISATION_ANGLE_DEG)
    pub_value = evaluate(table.platform, np.radians(published("min").q_deg), theta).Ta
    near = row.nearest_published
    near_values = ", ".join(
        f"{value:.4f} J at {a:g} deg ({100 * (value / published_J - 1):+.2f} % from the published {published_J:.2f} J)"
        for a, published_J in sorted(published("min").Ta_J.items())
        for value in [evaluate(table.platform, near.q_rad, math.radians(a)).Ta])
    return (
        "## Why the minimum is not unique\n\n"
        "With only the slope contact active and the joints locked, the vehicle meets the slope as "
        "one rigid body and T_a is smallest when the slope normal through the front wheel centre "
        "passes through the vehicle's centre of mass. That is one condition on four joint angles, "
        "so the minimisers form a three-dimensional set, and any point of it inside the limits is "
        "an optimum. The optimiser returns one of them; the published minimum is another. On this "
        f"platform T_a at 40 deg is {row.optimisation.value_J:.6f} J at the computed minimum and "
        f"{pub_value:.6f} J at the published one, so the two are equally good to "
        f"{abs(row.optimisation.value_J - pub_value) * 1000:.2f} mJ; the point of the computed "
        f"minimiser set nearest the published minimum lies {math.degrees(near.largest_difference_rad):.2f} deg "
        "from it (largest joint difference). The joint-angle differences of the returned minimum "
        "measure where on that set each lands, not a worse optimum. T_a at 25 and 35 deg, away from "
        "the angle of the optimisation, varies along the set, so the table's values depend on that "
        f"landing point too: at the point nearest the published minimum they are {near_values}. "
        "`calibration.md` gives the closest to the published values that any point of the set within "
        f"{OPTIMUM_AGREEMENT_DEG:g} deg of the published minimum in every joint comes.\n"
    )


TABLE_FILES = ("table_5_1.csv", "table_5_1.md")


def run(output: str | Path, platform_file: str | None = None, ensemble: str | None = None) -> Table51:
    """Compute the table and write every output into ``output``: the tables first, then
    the figures, each entered into the folder's manifest (:mod:`studies.infra.manifest`) as
    soon as it is written. With ``ensemble`` (a CSV path, or ``""`` for the built-in
    ensemble) the report also gives the spread over the ensemble's platforms.

    Raises
    ------
    SolveError
        If an optimisation fails (nothing is written).
    RunError
        If a figure cannot be drawn (the tables are written).
    """
    path = Path(platform_file) if platform_file else default_platform_path()
    text = read_platform_text(path)
    platform = parse_platform(text, origin=str(path))
    identity = platform_identity(platform.name, text)
    shown = platform_file or f"built-in dynamics/descriptions/thesis_platform/{default_platform_path().name}"
    # A bad ensemble is bad input: refused before the optimisations, not after them.
    members = None if ensemble is None else load_ensemble(ensemble or None, platform, str(path))
    output = atomic.output_folder(output)
    with FigureProcess(functools.partial(draw_figures, output=output, command=COMMAND, identity=identity)) as figures:
        table = compute_table(platform, shown)
        if members is not None:
            table = dataclasses.replace(table, spread=table_spread(members),
                                        ensemble_path=ensemble or f"built-in {default_ensemble_path().name}")
        output.mkdir(parents=True, exist_ok=True)
        atomic.write_text(output / TABLE_FILES[0], csv_text(table))
        atomic.write_text(output / TABLE_FILES[1], markdown_text(table))
        manifest.record(output, [output / name for name in TABLE_FILES], COMMAND, identity)
        figures.draw(figure_data(table))
    return table


COMMAND = "admissible table-5-1"


def _cmd_table(args: argparse.Namespace) -> int:
    table = run(args.output, args.platform, args.ensemble)
    print(csv_text(table), end="")
    print(f"wrote {', '.join(TABLE_FILES + FIGURE_FILES)} to {args.output}")
    return 0


def published_comparison(platform: Platform, platform_path: str) -> str:
    """T_a of the three *published* configurations at 25 and 35 degrees beside Table 5.1, as Markdown."""
    lines = [
        f"# Published configurations on `{platform_path}`\n",
        "T_a at the joint angles published in Table 5.1 (no optimisation), beside the published values.\n",
        "| configuration | q (deg) | T_a 25 deg (J) | published | error | T_a 35 deg (J) | published | error |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for row in TABLE_5_1:
        cells = []
        for a in TABLE_ANGLES_DEG:
            value = evaluate(platform, np.radians(row.q_deg), math.radians(a)).Ta
            cells += [f"{value:.4f}", f"{row.Ta_J[a]:.2f}", f"{100 * (value - row.Ta_J[a]) / row.Ta_J[a]:+.2f} %"]
        q = ", ".join(f"{v:g}" for v in row.q_deg)
        lines.append(f"| {row.name} | [{q}] | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _cmd_check(args: argparse.Namespace) -> int:
    if args.output is not None:
        atomic.output_file(args.output)
    toml = platform_text(args.platform)
    platform = parse_platform(toml, origin=args.platform or "built-in platform")
    text = published_comparison(platform, args.platform or f"built-in dynamics/descriptions/thesis_platform/{default_platform_path().name}")
    if args.output is not None:
        output = Path(args.output)
        atomic.write_text(output, text + "\n" + markdown_versions(), "--output")
        manifest.record(output.parent, [output], "admissible check-published", platform_identity(platform.name, toml))
    print(text, end="")
    return 0
