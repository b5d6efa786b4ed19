"""The study's ``ability`` part in its report: the steepest slope each configuration climbs.

Each configuration is driven until it stalls, slips back or reaches the top of the slope
(``until-stall``) at slopes one degree apart. Its *steepest slope climbed* is the largest
angle up to which every angle simulated reached the top; the first angle that did not is
its *first failure*, and an angle above that which reached the top again is counted as a
second transition (the bisection of ``simulate --protocol steepest`` would miss it).
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from .analysis import ok
from .grid import THESIS_CASES


def steepest_rows(df: pd.DataFrame) -> pd.DataFrame:
    """Per configuration: steepest slope climbed, first failure and its outcome, T_a at the lowest angle."""
    ability = ok(df, "ability")
    rows = []
    for case, g in ability.groupby("case", sort=False):
        g = g.sort_values("angle_deg")
        top = (g["outcome"] == "top").to_numpy()
        failed = np.flatnonzero(~top)
        first = int(failed[0]) if len(failed) else len(g)
        rows.append({
            "case": case, "angles": len(g),
            "steepest_climbed_deg": float(g["angle_deg"].iloc[first - 1]) if first > 0 else math.nan,
            "first_failure_deg": float(g["angle_deg"].iloc[first]) if first < len(g) else math.nan,
            "failure": str(g["outcome"].iloc[first]) if first < len(g) else "",
            "second_transition": bool(top[first:].any()),
            "Ta_J": float(g["Ta_J"].iloc[0]), "Ta_angle_deg": float(g["angle_deg"].iloc[0]),
            "U_g_at_failure_J": float(g["U_g_J"].iloc[first]) if first < len(g) else math.nan,
        })
    return pd.DataFrame(rows)


def ability_conclusion(df: pd.DataFrame, friction: float) -> str:
    """The paragraph of the report's summary on the ability part (empty without its climbs)."""
    table = steepest_rows(df)
    if table.empty:
        return ""
    limit = math.degrees(math.atan(friction))
    steep = table["steepest_climbed_deg"]
    rank = table[["Ta_J", "steepest_climbed_deg"]].corr(method="spearman").iloc[0, 1] if len(table) > 2 else math.nan
    best_ta = table.loc[table["Ta_J"].idxmax(), "case"]
    best = table[steep == steep.max()]["case"].tolist()
    failures = table["failure"].value_counts().to_dict()
    span = f"{steep.min():g}" if steep.min() == steep.max() else f"{steep.min():g}-{steep.max():g}"
    near = bool(((steep - limit).abs() <= 2.0).all())
    correlation = (f"its rank correlation with T_a is {rank:+.2f}" if math.isfinite(rank)
                   else "it does not rank them (all climb the same)")
    return (
        f"**Ability (driven until stall).** Driven at the speed command until they stall, slip back or reach the "
        f"top of the slope, the {len(table)} configurations climb slopes up to {span} degrees (the angles "
        f"simulated, {len(set(ok(df, 'ability')['angle_deg']))} of them; the tyres' friction limit atan(mu) is "
        f"{limit:.1f} degrees); above it they " + ", ".join(f"{k} ({v})" for k, v in failures.items() if k) + ". "
        + ("Every steepest slope lies within 2 degrees of the friction limit: friction, not the impact, sets it; "
           if near else "Not every steepest slope lies within 2 degrees of the friction limit; ")
        + f"{correlation}; the configuration of largest T_a ({best_ta}) is "
        f"{'among' if best_ta in best else 'not among'} those that climb steepest ("
        + ", ".join(best[:5]) + (" and others" if len(best) > 5 else "") + ")."
        + (f" {int(table['second_transition'].sum())} configuration(s) reach the top again above their first "
           "failure." if table["second_transition"].any() else ""))


def ability_md(df: pd.DataFrame, md_table) -> str:
    """The report's section on the ability part (empty without its climbs)."""
    table = steepest_rows(df)
    if table.empty:
        return ""
    ability = ok(df, "ability")
    thesis = ability[ability["case"].isin(list(THESIS_CASES))]
    outcomes = thesis.pivot_table(index="angle_deg", columns="case", values="outcome", aggfunc="first")
    heights = thesis.pivot_table(index="angle_deg", columns="case", values="U_g_J").round(3)
    both = outcomes.astype(str) + " (" + heights.astype(str) + " J)"
    return "\n".join([
        "## Ability: driven until stall", "",
        "Each configuration driven from rest 1 m before the slope at the speed command until it stalls, slips "
        "back, or reaches the top of the slope (`protocol.slope_length_m` up it); the thesis's fixed 2.2 s "
        "protocol above is kept as published. Steepest slope climbed (every angle up to it reached the top), "
        "the first failure and its outcome, and T_a (the prediction for the state at impact, at the lowest angle, "
        "J):", "",
        md_table(table.round(4)), "",
        "The thesis's configurations by angle: outcome (U_g, the highest point reached):", "",
        md_table(both.reset_index()), "",
    ])
