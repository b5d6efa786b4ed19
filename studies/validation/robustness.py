"""Which driven conclusions survive which variation of the simulation (the report's robustness table).

Each conclusion is judged on one variant's climbs of the ``drive_sensitivity`` part (the
thesis's protocol on the thesis's and a few random configurations) and of the
``ability_sensitivity`` part (the thesis's configurations driven until stall), with the
same thresholds as on the baseline; a conclusion *survives* a variant when its verdict
there is the baseline's.
"""

from __future__ import annotations

import math

import pandas as pd

from .ability import steepest_rows
from .analysis import ok, within_angle_spearman

#: Rank correlation from which an indicator is said to rank configurations at one slope.
RANKS = 0.5
#: How far from atan(mu) the transition of the steepest slope may lie, degrees.
FRICTION_LIMIT_DEG = 2.0
#: The conclusions, by key: what each claims.
CONCLUSIONS: dict[str, str] = {
    "free_spins": "the driven impact keeps T_a with free spins more closely than T_post with locked spins",
    "balance": "U_g - W_f (after compression) <= T_a in every climb (eq. 4.14)",
    "run_negative": "U_g - W_f (whole run) < 0 in every climb (thesis 5.4)",
    "ranks_run": f"T_a ranks configurations by U_g - W_f (whole run) at one slope (within-angle rank >= {RANKS:g})",
    "not_u_g": f"T_a does not rank them by the fixed-time U_g (within-angle rank < {RANKS:g})",
    "friction_limit": f"driven until stall, the steepest slope lies within {FRICTION_LIMIT_DEG:g} degrees of atan(mu)",
    "max_ta_steepest": "driven until stall, the maximum-T_a configuration climbs at least as steep as the others",
}


def verdicts(driven: pd.DataFrame, ability: pd.DataFrame, friction: float) -> dict[str, tuple[bool | None, str]]:
    """Each conclusion's verdict (``None``: no climbs to judge it) and the figure behind it."""
    out: dict[str, tuple[bool | None, str]] = {key: (None, "") for key in CONCLUSIONS}
    if len(driven):
        free = float((driven["E_after_J"] / driven["Ta_J"] - 1.0).mean())
        locked = float((driven["E_after_J"] / driven["T_post_locked_J"] - 1.0).mean())
        net = driven["U_g_J"] - driven["W_f_J"]
        run = driven["U_g_J"] - driven["W_f_run_J"]
        rank_run = within_angle_spearman(driven.assign(run=run), "Ta_J", "run")
        rank_u_g = within_angle_spearman(driven, "Ta_J", "U_g_J")
        out.update(
            free_spins=(abs(free) < abs(locked), f"{free:+.1%} vs {locked:+.1%}"),
            balance=(bool((net <= driven["Ta_J"] + 1e-9).all()), f"{(net <= driven['Ta_J'] + 1e-9).mean():.0%}"),
            run_negative=(bool((run < 0).all()), f"largest {run.max():+.2f} J"),
            ranks_run=(_at_least(rank_run), f"{rank_run:+.2f}"),
            not_u_g=(None if not math.isfinite(rank_u_g) else rank_u_g < RANKS, f"{rank_u_g:+.2f}"),
        )
    steepest = steepest_rows(ability.assign(part="ability")) if len(ability) else pd.DataFrame()
    if len(steepest):
        limit = math.degrees(math.atan(friction))
        low = steepest["steepest_climbed_deg"].fillna(-math.inf)
        high = steepest["first_failure_deg"].fillna(math.inf)
        near = bool(((low <= limit + FRICTION_LIMIT_DEG) & (high >= limit - FRICTION_LIMIT_DEG)).all())
        best = steepest.loc[steepest["Ta_J"].idxmax()]
        out.update(
            friction_limit=(near, f"{_span(low)} deg vs {limit:.1f}"),
            max_ta_steepest=(bool(best["steepest_climbed_deg"] >= low.max()),
                             f"{best['case']} {best['steepest_climbed_deg']:g} deg"),
        )
    return out


def _span(values: pd.Series) -> str:
    """``a-b``, or ``a`` when all are equal."""
    lo, hi = values.min(), values.max()
    return f"{lo:g}" if lo == hi else f"{lo:g}-{hi:g}"


def _at_least(value: float) -> bool | None:
    return None if not math.isfinite(value) else value >= RANKS


def robustness_table(df: pd.DataFrame, variants, friction: float) -> pd.DataFrame:
    """One row per variant: each conclusion's verdict and figure, and those that differ from the baseline's."""
    rows, base = [], None
    for variant in variants:
        driven = ok(df, "drive_sensitivity", variant=variant.name)
        ability = ok(df, "ability_sensitivity", variant=variant.name)
        if driven.empty and ability.empty:
            continue
        mu = friction if variant.slope_friction is None else variant.slope_friction
        found = verdicts(driven, ability, mu)
        if variant.name == "baseline":
            base = found
        row = {"name": variant.name, "description": variant.description}
        row.update({key: _cell(*found[key]) for key in CONCLUSIONS})
        changed = [key for key in CONCLUSIONS if base is not None and found[key][0] is not None
                   and base[key][0] is not None and found[key][0] != base[key][0]]
        row["overturned"] = ", ".join(changed) if variant.name != "baseline" else ""
        rows.append(row)
    return pd.DataFrame(rows)


def _cell(holds: bool | None, figure: str) -> str:
    if holds is None:
        return "not judged"
    return f"{'yes' if holds else 'no'} ({figure})"


def robustness_md(table: pd.DataFrame, md_table) -> str:
    """The report's robustness section (empty without driven variants)."""
    if table.empty:
        return ""
    legend = "; ".join(f"`{key}`: {text}" for key, text in CONCLUSIONS.items())
    survive = [key for key in CONCLUSIONS if not table["overturned"].str.contains(key, regex=False).any()]
    return "\n".join([
        "## Robustness of the driven conclusions", "",
        "Each driven conclusion judged on each variant's climbs (the thesis's protocol on the thesis's and a few "
        "random configurations at the thesis's angles; driven until stall on the thesis's 3 configurations at "
        "slopes 3 degrees apart), with the "
        "baseline's thresholds; `overturned` names those whose verdict differs from the baseline's. " + legend + ".",
        "", md_table(table), "",
        "Surviving every variation: " + (", ".join(f"`{k}`" for k in survive) if survive else "none") + ".", "",
    ])


def robustness_conclusion(table: pd.DataFrame) -> str:
    """The summary's sentence on the robustness table (empty without it)."""
    if table.empty or len(table) < 2:
        return ""
    flips = {key: [r.name for r in table.itertuples() if key in str(r.overturned).split(", ")] for key in CONCLUSIONS}
    survive = [k for k, v in flips.items() if not v]
    base = table.set_index("name").loc["baseline"] if "baseline" in set(table["name"]) else None
    fragile = [f"`{k}`" + (f" (baseline {base[k]})" if base is not None else "") + f" by {', '.join(v)}"
               for k, v in flips.items() if v]
    return ("**Robustness of the driven conclusions.** Over " + f"{len(table) - 1} variations (slope friction, servo "
            "stiffness, contact duration, controller gains, rotor inertia, the thesis's conditions), "
            + (", ".join(f"`{k}`" for k in survive) + " survive every one" if survive else "no conclusion survives all")
            + ("; overturned: " + "; ".join(fragile) if fragile else "") + " (table below).")
