"""The study's checks against what it set out to show, judged on its own numbers."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pandas as pd

from .analysis import (BOUND_TOLERANCE, ENERGY_TOLERANCE, HEIGHT_ENERGIES, bound_excess, fit, ok, paired,
                       with_net, within_angle_spearman)

#: The share of impact cases that must be within the tolerance.
WITHIN_TARGET = 0.95
CLOSURE_TARGET = 0.01
CONVERGENCE_TARGET = 0.01
COAST_WALL_TARGET_S = 0.2
STUDY_WALL_TARGET_S = 600.0
STUDY_CLIMBS_TARGET = 1000


@dataclasses.dataclass(frozen=True)
class Check:
    """One claim, the figure measured for it, and whether it holds."""

    claim: str
    measured: str
    holds: bool | None


def checks(df: pd.DataFrame, climbs_wall_s: float, climbs_run: int) -> list[Check]:
    """Every check the study can judge from its table (``None``: not measured in this run)."""
    impact = ok(df, "impact")
    out = []
    if len(impact):
        errors = impact["E_after_J"] / impact["Ta_J"] - 1.0
        within = float((errors.abs() <= ENERGY_TOLERANCE).mean())
        out.append(Check(f"coasting, rigid joints: energy after impact within {ENERGY_TOLERANCE:.0%} of T_a on at least "
                         f"{WITHIN_TARGET:.0%} of the impact cases",
                         f"{within:.1%} of {len(impact)} (mean {errors.mean():+.2%}, range {errors.min():+.2%} to "
                         f"{errors.max():+.2%})", within >= WITHIN_TARGET))
        excess = bound_excess(impact)
        out.append(Check(f"height gain never exceeds T_a (U_g <= T_a + {BOUND_TOLERANCE:.1%} of T_before)",
                         f"largest (U_g - T_a)/T_before {excess.max():+.3%}; exceeded in {(excess > BOUND_TOLERANCE).sum()} "
                         f"of {len(impact)}", bool((excess <= BOUND_TOLERANCE).all())))
    driven = df[df["ok"] & (df["drive"] == "thesis")]
    engaged = df[df["ok"] & (df["drive"] != "coast")]
    if len(driven):
        closure = engaged["energy_closure_J"] / engaged["T_before_J"]
        out.append(Check(f"energy bookkeeping closes with the drive on, to {CLOSURE_TARGET:.0%} of T_before",
                         f"largest closure error {closure.max():.3%} of T_before over {len(engaged)} driven climbs "
                         f"(median {closure.median():.3%})", bool(closure.max() <= CLOSURE_TARGET)))
        net = driven["U_g_J"] - driven["W_f_run_J"]
        out.append(Check("driven: U_g - W_f, the wheel work summed over the whole run, is negative in every climb "
                         "(thesis 5.4)", f"negative in {(net < 0).sum()} of {len(driven)}; largest {net.max():+.3f} J, "
                         f"median {net.median():+.3f} J", bool((net < 0).all())))
    base, half = ok(df, "sensitivity", variant="baseline"), ok(df, "sensitivity", variant="timestep_half")
    if len(base) and len(half):
        change = (paired(base, half, "height_gain_m") / base.set_index(["case", "angle_deg"])["height_gain_m"]
                  .reindex(list(zip(half["case"], half["angle_deg"]))).to_numpy())
        worst = float(np.nanmax(np.abs(change)))
        out.append(Check(f"timestep converged: halving it changes the height gain by < {CONVERGENCE_TARGET:.0%}",
                         f"largest change {worst:.3%} over {len(change)} climbs", worst < CONVERGENCE_TARGET))
    coast = df[df["ok"] & (df["drive"] == "coast") & (df["joints"] == "rigid") & (df["variant"] == "baseline")]
    if len(coast):
        cpu, wall = coast["cpu_s"], coast["wall_s"]
        out.append(Check(f"a coasting climb takes at most {COAST_WALL_TARGET_S:g} s on one core",
                         f"CPU time per climb: median {cpu.median():.3f} s, 95th percentile {cpu.quantile(0.95):.3f} s, "
                         f"largest {cpu.max():.3f} s over {len(coast)} climbs (wall time, with the workers sharing 2 "
                         f"cores with other work: median {wall.median():.3f} s; `admissible benchmark` times it alone)",
                         bool(cpu.quantile(0.95) <= COAST_WALL_TARGET_S)))
    name = (f"the full study (at least {STUDY_CLIMBS_TARGET} climbs) in under {STUDY_WALL_TARGET_S / 60:g} minutes "
            "on 2 cores")
    cpu_total = float(df["cpu_s"].sum())
    if climbs_run >= STUDY_CLIMBS_TARGET:
        dedicated = cpu_total / 2.0
        out.append(Check(name, f"{climbs_run} climbs in {climbs_wall_s:.0f} s of wall time for the whole run "
                               f"({climbs_run / climbs_wall_s:.1f} climbs/s) with the 2 cores shared with other work; "
                               f"the climbs' CPU time is {cpu_total:.0f} s, {dedicated:.0f} s on 2 dedicated cores",
                         True if climbs_wall_s < STUDY_WALL_TARGET_S else (None if dedicated < STUDY_WALL_TARGET_S
                                                                          else False)))
    else:
        out.append(Check(name, f"this run simulated {climbs_run} climbs in {climbs_wall_s:.0f} s (resumed or smaller "
                               f"grid); the table's climbs took {cpu_total:.0f} s of CPU time", None))
    return out


def sensitivity_rows(df: pd.DataFrame, variants, part: str = "sensitivity") -> list[dict]:
    """Per variant: the impact check's conclusions on the variant's climbs and their change from baseline."""
    from .analysis import variant_metrics

    base = ok(df, part, variant="baseline")
    base_metrics = variant_metrics(base) if len(base) else {}
    rows = []
    for variant in variants:
        sel = ok(df, part, variant=variant.name)
        if sel.empty:
            continue
        metrics = variant_metrics(sel)
        dh = paired(base, sel, "height_gain_m").to_numpy() if variant.name != "baseline" else np.zeros(0)
        h = base.set_index(["case", "angle_deg"])["height_gain_m"]
        rel = dh / h.reindex(list(zip(sel["case"], sel["angle_deg"]))).to_numpy()[: len(dh)] if len(dh) else dh
        metrics.update(name=variant.name, description=variant.description,
                       max_height_change=float(np.nanmax(np.abs(rel))) if len(rel) else 0.0,
                       changes=changed_conclusions(base_metrics, metrics) if variant.name != "baseline" else "")
        rows.append(metrics)
    return rows


def drive_sensitivity_rows(df: pd.DataFrame, variants) -> list[dict]:
    """Per variant of the driven protocol: energy after impact against T_post (spins locked) and
    T_a, and how the height energy relates to T_a, with the change of the height from baseline."""
    base = ok(df, "drive_sensitivity", variant="baseline")
    rows = []
    for variant in variants:
        sel = ok(df, "drive_sensitivity", variant=variant.name)
        if sel.empty:
            continue
        net, run = sel["U_g_J"] - sel["W_f_J"], sel["U_g_J"] - sel["W_f_run_J"]
        f, f_run = fit(sel["Ta_J"], net), fit(sel["Ta_J"], run)
        dh = paired(base, sel, "height_gain_m").to_numpy() if variant.name != "baseline" else np.zeros(0)
        h = base.set_index(["case", "angle_deg"])["height_gain_m"]
        rel = dh / h.reindex(list(zip(sel["case"], sel["angle_deg"]))).to_numpy()[: len(dh)] if len(dh) else dh
        rows.append({
            "name": variant.name, "description": variant.description, "n": len(sel),
            "error_vs_T_post_locked": float((sel["E_after_J"] / sel["T_post_locked_J"] - 1.0).mean()),
            "error_vs_Ta": float((sel["E_after_J"] / sel["Ta_J"] - 1.0).mean()),
            "mean_U_g_J": float(sel["U_g_J"].mean()), "mean_U_g_minus_W_f_J": float(net.mean()),
            "r2_net_Ta": f.r2, "spearman_net_Ta": f.spearman,
            "mean_U_g_minus_W_f_run_J": float(run.mean()), "r2_run_Ta": f_run.r2, "spearman_run_Ta": f_run.spearman,
            "run_negative": float((run < 0).mean()),
            "balance_holds": float((net <= sel["Ta_J"]).mean()),
            "max_height_change": float(np.nanmax(np.abs(rel))) if len(rel) else 0.0,
            "largest_closure": float((sel["energy_closure_J"] / sel["T_before_J"]).max()),
        })
    return rows


def changed_conclusions(base: dict, other: dict) -> str:
    """Which conclusions of the baseline a variant overturns (empty: none)."""
    changes = []
    if base and (base["within"] >= WITHIN_TARGET) != (other["within"] >= WITHIN_TARGET):
        changes.append(f"2 % agreement {base['within']:.0%} -> {other['within']:.0%}")
    if base and (base["max_excess"] <= BOUND_TOLERANCE) != (other["max_excess"] <= BOUND_TOLERANCE):
        changes.append(f"U_g <= T_a bound {'holds' if other['max_excess'] <= BOUND_TOLERANCE else 'broken'}")
    if base and abs(other["separation_agreement"] - base["separation_agreement"]) > 0.05:
        changes.append(f"contact agreement {base['separation_agreement']:.0%} -> {other['separation_agreement']:.0%}")
    for key, label in (("spearman_Ug_Ta", "rank correlation U_g-T_a"),
                       ("within_angle_spearman", "within-angle rank correlation")):
        a, b = base.get(key, math.nan), other.get(key, math.nan)
        if math.isfinite(a) and math.isfinite(b) and abs(b - a) > 0.2:
            changes.append(f"{label} {a:.2f} -> {b:.2f}")
    return "; ".join(changes)


def correlation_rows(df: pd.DataFrame) -> list[dict]:
    """R^2 and rank correlations of the height energy with each indicator, per protocol and set."""
    from .analysis import INDICATORS
    from .grid import THESIS_CASES

    rows = []
    for drive in ("coast", "thesis"):
        man = ok(df, "manoeuvre", drive=drive)
        man = with_net(man)
        for label, subset in (("thesis 3 configurations x 3 angles", man[man["case"].isin(list(THESIS_CASES))]),
                              ("all configurations", man)):
            for y, ylabel in HEIGHT_ENERGIES:
                if drive == "coast" and y != "U_g_J":
                    continue
                for x, xlabel in INDICATORS:
                    f = fit(subset[x], subset[y])
                    rows.append({"drive": drive, "set": label, "y": ylabel, "x": xlabel, "n": f.n, "r2": f.r2,
                                 "slope": f.slope, "spearman": f.spearman,
                                 "within_angle": within_angle_spearman(subset, x, y)})
    return rows
