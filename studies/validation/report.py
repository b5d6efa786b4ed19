"""The validation report (Markdown), its summary tables (CSV) and figures."""

from __future__ import annotations

import datetime
import io
import math
from pathlib import Path

import numpy as np
import pandas as pd

from admissible_energy.studies.infra.atomic import write_text, write_with
from . import plots, published
from .analysis import (ENERGY_TOLERANCE, energy_errors, error_summary, frame, largest_errors, ok, rear_separation,
                       separation_mismatches, with_net)
from .ability import ability_conclusion, ability_md
from .robustness import robustness_conclusion, robustness_md, robustness_table
from .checks import checks, correlation_rows, drive_sensitivity_rows, sensitivity_rows
from .conclusions import conclusions
from .grid import DRIVE_VARIANTS, GRIDS, THESIS_CASES, VARIANTS


#: The companion reports of ``validate --like-for-like`` and ``--pictures``, written beside this one.
LIKE_FOR_LIKE_LINK = ("**Measured as the thesis measured.** The thesis's nine cases with its stated error sources "
                      "(tracking, impact instant, current and encoder sampling): [like_for_like.md](like_for_like.md) "
                      "(`admissible validate --like-for-like`); snapshots, time series, contacts and energy waterfalls: "
                      "`pictures_*.png` (`admissible validate --pictures`).")


def _md_table(df: pd.DataFrame, floats: str = "{:.4g}") -> str:
    """A DataFrame as a Markdown table."""
    cols = list(df.columns)
    lines = ["| " + " | ".join(str(c) for c in cols) + " |", "|" + "---|" * len(cols)]
    for _, row in df.iterrows():
        cells = [floats.format(v) if isinstance(v, (float, np.floating)) and math.isfinite(v) else
                 ("" if isinstance(v, float) else str(v)) for v in row]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _csv(df: pd.DataFrame, path: Path) -> Path:
    write_with(path, lambda tmp: df.to_csv(tmp, index=False))
    return path


def write_report(rows: list[dict], folder: Path, spec, platform, params, runs: list[dict],
                 sources: tuple[str, str] = ("built-in", "built-in"), figures: bool = True) -> tuple[Path, ...]:
    """Write ``validation.md``, the summary CSVs and the figures into ``folder``.

    ``runs`` is the study's history of runs (climbs simulated and their wall time each);
    the timings are the runs' together.
    """
    df = frame(rows)
    climbs_run = sum(r["climbs"] for r in runs)
    climbs_wall_s = sum(r.get("wall_s", r["climbs_wall_s"]) for r in runs)
    outputs: list[Path] = list(write_figures(df, folder)) if figures else []
    found = checks(df, climbs_wall_s, climbs_run)
    correlations = pd.DataFrame(correlation_rows(df))
    sensitivity = pd.DataFrame(sensitivity_rows(df, VARIANTS))
    drive_sensitivity = pd.DataFrame(drive_sensitivity_rows(df, DRIVE_VARIANTS))
    robust = robustness_table(df, DRIVE_VARIANTS, params["contact.friction"])
    for table, name in ((correlations, "correlations.csv"), (sensitivity, "sensitivity.csv"),
                        (drive_sensitivity, "drive_sensitivity.csv"), (robust, "robustness.csv")):
        if len(table):
            outputs.append(_csv(table, folder / name))
    text = "\n".join([
        _header(df, spec, platform, runs, sources),
        "## What the simulation supports, and what it does not", "",
        conclusions(df, found, correlations, sensitivity,
                    (ability_conclusion(df, params["contact.friction"]), robustness_conclusion(robust))), "",
        LIKE_FOR_LIKE_LINK, "",
        "**Which indicator predicts a driven climb** (T_a does not): [driven_indicator.md](driven_indicator.md), "
        "from `admissible validate-climb`.", "",
        _checks_md(found), _contact_md(df), _impact_md(df), _manoeuvre_md(df, correlations),
        ability_md(df, _md_table), _optimised_md(df),
        _sensitivity_md(sensitivity, drive_sensitivity), robustness_md(robust, _md_table), _failures_md(df),
        _parameters_md(params),
    ])
    path = folder / "validation.md"
    write_text(path, text)
    return (path, *outputs)


def write_figures(df: pd.DataFrame, folder: Path) -> tuple[Path, ...]:
    """The study's figures, those its table has climbs for."""
    outputs = []
    if len(ok(df, "impact")):
        outputs.append(plots.impact_figure(df, folder))
    for drive in ("coast", "thesis"):
        if len(ok(df, "manoeuvre", drive=drive)):
            outputs.append(plots.manoeuvre_figure(df, folder, drive))
    if len(ok(df, "optimised")):
        outputs.append(plots.optimised_figure(df, folder))
    return tuple(outputs)


def _header(df: pd.DataFrame, spec, platform, runs: list[dict], sources: tuple[str, str]) -> str:
    size = GRIDS[spec.grid]
    counts = df.groupby("part").size().to_dict()
    history = "; ".join(f"{r['climbs']} climbs in {r['climbs_wall_s']:.0f} s ({r['climbs'] / r['climbs_wall_s']:.1f} "
                        f"climbs per second; {r.get('wall_s', math.nan):.0f} s for the whole run with its set-up and "
                        f"optimisations) on {r['workers']} worker(s), {r['backend']} backend, finished {r['finished_utc']}"
                        for r in runs if r["climbs_wall_s"] > 0)
    return "\n".join([
        "# Simulated climbs against the indicators (thesis 5.2-5.4 in MuJoCo)", "",
        f"Generated by `admissible validate --grid {spec.grid} --output <this folder>` on "
        f"{datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d} (UTC); platform {platform.name} ({sources[0]}), "
        f"simulation parameters {sources[1]}.",
        f"Grid `{spec.grid}`: impact check {size.impact_configs} random configurations within the joint limits x "
        f"{len(size.impact_angles)} angles; manoeuvre the 3 configurations of Table 5.1 x {len(size.thesis_angles)} "
        f"angles and {size.manoeuvre_configs} further configurations x {len(size.manoeuvre_angles)} angles, both "
        f"protocols; ability the 3 and {size.ability_configs} further configurations x {len(size.ability_angles)} "
        f"angles driven until stall; seed {spec.seed}. Climbs by part: "
        + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())) + f"; {len(df)} in all.",
        f"Simulated by: {history or 'no run recorded'}.",
        f"Libraries: {_versions_text(runs)}.", "",
        "Energies in J. *Energy after impact* is the simulated kinetic energy when the slope contact's compression "
        "ends, plus the potential energy gained during the compression (a few ms, which the impact model's "
        "instantaneous impulse does not have), minus the actuators' work in it. Coasting climbs meet the slope with "
        "the drive disengaged (free spins): their prediction is T_a with free spins; driven climbs (the thesis's "
        "protocol, speed control) are compared with T_post with the spins locked as well. Unless a variant says "
        "otherwise, the contact is the stiff one (2 ms) that stands for the impact model's rigid contact and the "
        "joints are rigid: the impact model's own check; the thesis's conditions (the compliant tyre's 11 ms "
        "contact, HerkuleX-class servos) are the variants `tyre_contact` and `thesis_conditions`.", "",
    ])


def _versions_text(runs: list[dict]) -> str:
    """The library versions the runs recorded (a resumed study keeps them equal)."""
    recorded = [r["versions"] for r in runs if isinstance(r.get("versions"), dict)]
    if not recorded:
        return "not recorded"
    return ", ".join(f"{name} {version}" for name, version in recorded[-1].items())


def _checks_md(found) -> str:
    lines = ["## Checks", "", "| claim | measured | holds |", "|---|---|---|"]
    verdict = {True: "**yes**", False: "**no**", None: "not measured here (see the figures)"}
    lines += [f"| {c.claim} | {c.measured} | {verdict[c.holds]} |" for c in found]
    return "\n".join(lines) + "\n"


def transition_angle(rows: pd.DataFrame, column: str) -> float:
    """Lowest slope angle (degrees) at which the rear ground contact is open in ``column``, NaN if none."""
    opened = rows[rows[column].str.contains("rear_ground")]
    return float(opened["angle_deg"].min()) if len(opened) else math.nan


def _contact_md(df: pd.DataFrame) -> str:
    contact = ok(df, "contact")
    if contact.empty:
        return ""
    rigid, servo = contact[contact["joints"] == "rigid"], contact[contact["joints"] == "servo"]
    lines = ["## Contact prediction (5.2): where the rear wheel starts to lift", "",
             "The neutral configuration [45 45 -45 -45] coasting into slopes one degree apart; the lowest angle at "
             "which the rear ground contact is open at the end of compression, and the rear wheel's largest rise "
             "in the 50 ms after impact:", "",
             "| | lowest angle with the rear contact open (deg) |", "|---|---|",
             f"| impact model (toolkit, this platform) | {_angle(transition_angle(rigid, 'predicted_separated'))} |",
             f"| simulated, rigid joints | {_angle(transition_angle(rigid, 'simulated_separated'))} |",
             f"| simulated, servo joints | {_angle(transition_angle(servo, 'simulated_separated'))} |",
             f"| published: the thesis's model (5.2) | {published.TRANSITION_ANGLE_DEG:g} (transition) |",
             f"| published: high-speed video (5.2) | stays at {', '.join(f'{a:g}' for a in published.REAR_STAYS_DEG)}; "
             f"lifts at {', '.join(f'{a:g}' for a in published.REAR_LIFTS_DEG)} |", ""]
    table = contact.pivot_table(index="angle_deg", columns="joints", values="rear_lift_m") * 1e3
    table.columns = [f"rear lift, {c} joints (mm)" for c in table.columns]
    lines += [_md_table(table.reset_index().round(3)), ""]
    return "\n".join(lines)


def _angle(value: float) -> str:
    return f"{value:g}" if math.isfinite(value) else "none of the angles simulated"


def _published_md(correlations: pd.DataFrame) -> str:
    """The thesis's published correlations beside the simulated ones (driven protocol, its nine cases)."""
    sel = correlations[(correlations["drive"] == "thesis") & (correlations["set"].str.startswith("thesis"))]
    lines = ["Published (thesis 5.4, nine averaged runs of the physical robot; its W_f is the wheel work summed over "
             "the whole run) beside simulated (the same nine cases, driven protocol; the last column with the wheel "
             "work from the end of compression instead):", "",
             "| indicator | height energy | published | simulated R^2 (rank) | with W_f after compression |",
             "|---|---|---|---|---|"]

    def simulated(x: str, y: str) -> str:
        row = sel[(sel["x"] == x) & (sel["y"] == y)]
        return f"{row['r2'].iloc[0]:.3f} ({row['spearman'].iloc[0]:+.2f})" if len(row) else "not simulated"

    for (x, y), text in published.MANOEUVRE_CORRELATIONS.items():
        after = simulated(x, "U_g - W_f (after compression)") if y != "U_g" else ""
        lines.append(f"| {x} | {y} | {text} | {simulated(x, y)} | {after} |")
    return "\n".join(lines) + "\n"


def _impact_md(df: pd.DataFrame) -> str:
    impact = ok(df, "impact")
    if impact.empty:
        return ""
    stats = pd.DataFrame([{"comparison": name, **error_summary(err)} for name, err in energy_errors(impact).items()])
    by_angle = impact.assign(error=impact["E_after_J"] / impact["Ta_J"] - 1.0).groupby("angle_deg").agg(
        n=("error", "size"), mean_error=("error", "mean"), largest=("error", lambda e: e.abs().max()),
        within=("error", lambda e: (e.abs() <= ENERGY_TOLERANCE).mean()),
        mean_Ug_over_Ta=("U_g_J", "mean")).reset_index()
    by_angle["mean_Ug_over_Ta"] = impact.groupby("angle_deg").apply(lambda g: (g["U_g_J"] / g["Ta_J"]).mean()).values
    worst = largest_errors(impact)[["case", "angle_deg", "error", "Tc_fraction", "rebound", "impulse_ratio",
                                    "second_impacts", "other_contacts"]]
    mism = separation_mismatches(impact)
    sep = rear_separation(impact)
    speeds = mism["rear_separation_speed_m_s"].abs()
    errors = energy_errors(impact)
    published_errors = ", ".join(f"{k} {v:.1%}" for k, v in published.IMPACT_ERRORS.items())
    simulated_errors = ", ".join(f"{name} {errors[key].abs().mean():.1%}" for name, key in
                                 (("T_a", "E_after vs T_a"), ("T_a-ul", "E_after vs T_a-ul"),
                                  ("T_a-COM", "E_after vs T_a-COM")))
    return "\n".join([
        "## Impact check (5.2-5.3): energy just after impact and the contacts that open", "",
        _md_table(stats), "",
        f"Mean absolute error against each indicator: simulated {simulated_errors}; published for the physical robot "
        f"(5.3, 3 configurations x 3 angles x 3 runs) {published_errors}.", "",
        "`within` is the fraction of cases within 2 %. By slope angle (error of the energy after impact against T_a; "
        "`mean_Ug_over_Ta` is the height energy over T_a):", "", _md_table(by_angle), "",
        "Largest errors, with what may explain them: `Tc_fraction` the share of the energy the impact model removes "
        "(the soft contact's compression holds part of it at the end of compression), `rebound` the energy the "
        "contact gives back in the next 10 ms (over T_a), `impulse_ratio` the simulated over the predicted slope "
        "impulse per front wheel (near zero where a link takes the impact instead), landings and other parts touching:", "",
        _md_table(worst), "",
        "Rear ground contact, predicted open (inactive) against simulated open at the end of compression "
        f"(rows: predicted, columns: simulated): closed/closed {sep.loc[False, False]}, closed/open "
        f"{sep.loc[False, True]}, open/closed {sep.loc[True, False]}, open/open {sep.loc[True, True]}. "
        f"{len(mism)} of {len(impact)} cases disagree on some contact"
        + (f"; their predicted post-impact lift-off speed of the rear wheel is at most {speeds.max() * 1e3:.1f} mm/s "
           f"(median {speeds.median() * 1e3:.1f} mm/s): a wheel that barely leaves the ground in the rigid model, where "
           "gravity (absent from the impulse balance) and the soft contact keep it down over the compression."
           if len(mism) else "."), "",
    ])


def _manoeuvre_md(df: pd.DataFrame, correlations: pd.DataFrame) -> str:
    man = ok(df, "manoeuvre")
    if man.empty:
        return ""
    thesis = with_net(man[man["case"].isin(list(THESIS_CASES))])
    table = thesis.pivot_table(index=["case", "angle_deg"], columns="drive",
                               values=["U_g_J", "U_g_minus_W_f_run", "U_g_minus_W_f", "W_c_J"]).round(4)
    table.columns = [f"{a} ({b})" for a, b in table.columns]
    indicators = thesis[thesis["drive"] == "coast"].set_index(["case", "angle_deg"])[["Ta_J", "Ta_com_J", "Ta_ul_J"]]
    table = indicators.join(table).reset_index()
    return "\n".join([
        "## Full manoeuvre (5.4)", "",
        "The thesis's three configurations (coasting and the driven protocol; energies in J; U_g from the start to "
        "the highest point; `U_g_minus_W_f_run` with the wheel work summed over the whole run, the thesis's W_f; "
        "`U_g_minus_W_f` with the wheel work from the end of compression to the highest point, eq. 4.14's):", "",
        _md_table(table), "",
        "Correlations of the height energy with each indicator (`within_angle`: the mean of the rank correlations "
        "at each slope angle, which removes the common fall of both with the angle):", "",
        _md_table(correlations), "", _published_md(correlations),
        "Figures: `manoeuvre_coast.png`, `manoeuvre_thesis.png` (indicator on x, one panel each, trend lines with "
        "R^2 in the legend, as the thesis's Figs. 5.9-5.11).", "",
    ])


def _optimised_md(df: pd.DataFrame) -> str:
    opt = ok(df, "optimised")
    if opt.empty:
        return ""
    neutral = ok(df, "manoeuvre", case="thesis_default")
    both = pd.concat([opt, neutral.assign(case="neutral")])
    table = both.pivot_table(index=["drive", "angle_deg"], columns="case", values="U_g_J").round(4)
    table = table.dropna(subset=[c for c in table.columns if c.startswith("opt40")], how="all")
    verdict = []
    for (drive, angle), row in table.iterrows():
        values = row.dropna()
        verdict.append(f"{drive} {angle:g} deg: highest {values.idxmax()}, lowest {values.idxmin()}")
    ta = both[both["drive"] == "coast"].pivot_table(index="angle_deg", columns="case", values="Ta_J").round(4)
    return "\n".join([
        "## Optimised configurations against the neutral one", "",
        "U_g (J) of the configurations of `optimise` (max and min T_a; `opt40_*` optimised at 40 degrees, used at "
        "every angle as in the thesis; `opt25_*`, `opt30_*` at their own angle) and of the neutral one:", "",
        _md_table(table.reset_index()), "", "Their T_a (J, coasting at the approach speed):", "", _md_table(ta.reset_index()), "",
        "Does maximum T_a climb highest? " + "; ".join(verdict) + ".", "",
    ])


def _sensitivity_md(sens: pd.DataFrame, drive: pd.DataFrame) -> str:
    if sens.empty and drive.empty:
        return ""
    cols = ["name", "description", "n", "within", "mean_error", "max_abs_error", "max_excess",
            "separation_agreement", "spearman_Ug_Ta", "within_angle_spearman", "mean_Ug_over_Ta",
            "max_height_change", "changes"]
    return "\n".join([
        "## Sensitivity", "",
        "Each variant simulates the same climbs as its baseline (coasting on a subset of the impact cases; the "
        "driven protocol on the thesis's cases). `changes` names the conclusions of the baseline that the variant "
        "overturns (2 % agreement crossing 95 %, the U_g <= T_a bound, contact agreement by more than 5 points, "
        "rank correlations by more than 0.2); empty: none.", "",
        _md_table(sens[[c for c in cols if c in sens]]) if len(sens) else "(no coasting variants in this run)", "",
        "The driven protocol on the thesis's configurations (`error_vs_*`: mean error of the energy after impact; "
        "`net`: U_g - W_f with the wheel work after compression, `balance_holds` the share of climbs with it <= T_a; "
        "`run`: U_g - W_f with the wheel work of the whole run, `run_negative` the share of climbs with it < 0):", "",
        _md_table(drive) if len(drive) else "(no driven variants in this run)", "",
    ])


def _failures_md(df: pd.DataFrame) -> str:
    bad = df[~df["ok"]]
    if bad.empty:
        return "## Climbs without a result\n\nNone.\n"
    counts = bad.groupby(["part", "status"]).size().reset_index(name="climbs")
    examples = bad.drop_duplicates("status")[["part", "case", "angle_deg", "status", "error"]]
    return "\n".join(["## Climbs without a result", "",
                      "Recorded in the table with their reason and left out of the statistics:", "",
                      _md_table(counts), "", _md_table(examples), ""])


def _parameters_md(params) -> str:
    buf = io.StringIO()
    buf.write("## Simulation parameters and their provenance\n\n| parameter | value | provenance | source |\n"
              "|---|---|---|---|\n")
    for name, q in params.quantities.items():
        buf.write(f"| `{name}` | {q.value:g} | {q.provenance} | {q.source} |\n")
    return buf.getvalue()
