"""Statistics of the validation study, from its table rows.

Every figure here is computed from the simulated climbs; nothing is tuned or fitted
except the least-squares trend lines of the correlation plots.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Sequence

import numpy as np
import pandas as pd

#: The tolerance of the impact check: energy after impact within 2 % of T_a.
ENERGY_TOLERANCE = 0.02
#: U_g may exceed T_a by this fraction of T_before (the soft contact's rebound; see the report).
BOUND_TOLERANCE = 0.005
NUMERIC = ("angle_deg", "RE_deg", "RS_deg", "FS_deg", "FE_deg", "speed_m_s", "T_model_J", "T_before_J", "T_after_J",
           "E_after_J", "E_settled_J", "Ta_J", "Ta_com_J", "Ta_ul_J", "Ta_locked_J", "T_post_locked_J", "matching_J",
           "height_gain_m", "U_g_J", "W_f_J", "W_f_run_J", "W_servo_J", "W_c_J", "W_joint_friction_J", "T_top_J",
           "rear_separation_speed_m_s", "rear_lift_m", "slope_impulse_Ns", "predicted_slope_impulse_Ns",
           "second_impact_loss_J", "energy_closure_J", "compression_s", "duration_s", "steps", "wall_s", "cpu_s")
INDICATORS = (("Ta_J", "T_a"), ("Ta_com_J", "T_a-COM"), ("Ta_ul_J", "T_a-ul"))
#: The height energies of a driven climb, column and label: U_g, U_g less the wheel work summed over
#: the whole run (the thesis's measured W_f, 5.4) and U_g less the wheel work from the end of
#: compression to the highest point (the balance from just after impact, eq. 4.14).
HEIGHT_ENERGIES = (("U_g_J", "U_g"), ("U_g_minus_W_f_run", "U_g - W_f (whole run)"),
                   ("U_g_minus_W_f", "U_g - W_f (after compression)"))


def with_net(df: pd.DataFrame) -> pd.DataFrame:
    """``df`` with the columns of :data:`HEIGHT_ENERGIES` that are differences, J."""
    return df.assign(U_g_minus_W_f=df["U_g_J"] - df["W_f_J"], U_g_minus_W_f_run=df["U_g_J"] - df["W_f_run_J"])


def frame(rows: Sequence[dict]) -> pd.DataFrame:
    """The table rows as a DataFrame, numbers as floats (empty cells NaN), text kept."""
    df = pd.DataFrame(list(rows))
    for column in NUMERIC:
        if column in df:
            df[column] = pd.to_numeric(df[column], errors="coerce")
    for column in ("predicted_separated", "simulated_separated", "second_impacts", "other_contacts", "error",
                   "outcome"):
        if column in df:
            df[column] = df[column].fillna("").astype(str)
    if "status" in df:
        df["ok"] = df["status"].isin(["ok", "unfinished"])
    return df


def ok(df: pd.DataFrame, part: str, **where: str) -> pd.DataFrame:
    """Rows of ``part`` with a result, filtered by column values."""
    sel = (df["part"] == part) & df["ok"]
    for column, value in where.items():
        sel &= df[column] == value
    return df[sel]


@dataclasses.dataclass(frozen=True)
class Fit:
    """Linear trend and rank correlation of y on x.

    Attributes
    ----------
    n, slope, intercept, r2, spearman
        Points, least-squares slope and intercept, coefficient of determination and
        Spearman rank correlation (NaN with fewer than 3 points or no spread).
    """

    n: int
    slope: float
    intercept: float
    r2: float
    spearman: float


def fit(x: np.ndarray, y: np.ndarray) -> Fit:
    """Least-squares line of ``y`` on ``x`` with its R^2, and the Spearman rank correlation."""
    from scipy.stats import spearmanr

    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    keep = np.isfinite(x) & np.isfinite(y)
    x, y = x[keep], y[keep]
    if len(x) < 3 or np.ptp(x) == 0 or np.ptp(y) == 0:
        return Fit(len(x), math.nan, math.nan, math.nan, math.nan)
    slope, intercept = np.polyfit(x, y, 1)
    residual = y - (slope * x + intercept)
    r2 = 1.0 - float(residual @ residual) / float(((y - y.mean()) ** 2).sum())
    return Fit(len(x), float(slope), float(intercept), r2, float(spearmanr(x, y).statistic))


def within_angle_spearman(df: pd.DataFrame, x: str, y: str) -> float:
    """Mean over slope angles of the Spearman correlation of y on x at that angle (NaN if none)."""
    values = [fit(g[x], g[y]).spearman for _, g in df.groupby("angle_deg")]
    values = [v for v in values if math.isfinite(v)]
    return float(np.mean(values)) if values else math.nan


def energy_errors(df: pd.DataFrame) -> dict[str, pd.Series]:
    """Relative error of the simulated energy after impact against each indicator (and variants of it)."""
    return {
        "E_after vs T_a": df["E_after_J"] / df["Ta_J"] - 1.0,
        "T_after (no gravity correction) vs T_a": df["T_after_J"] / df["Ta_J"] - 1.0,
        "E after the contact transient vs T_a": df["E_settled_J"] / df["Ta_J"] - 1.0,
        "E_after vs T_a-ul": df["E_after_J"] / df["Ta_ul_J"] - 1.0,
        "E_after vs T_a-COM": df["E_after_J"] / df["Ta_com_J"] - 1.0,
    }


def error_summary(errors: pd.Series) -> dict[str, float]:
    """Mean, median, largest magnitude and the fraction within :data:`ENERGY_TOLERANCE`."""
    e = errors.dropna()
    if e.empty:
        return {"n": 0, "mean": math.nan, "median": math.nan, "min": math.nan, "max": math.nan, "within": math.nan}
    return {"n": len(e), "mean": float(e.mean()), "median": float(e.median()), "min": float(e.min()),
            "max": float(e.max()), "within": float((e.abs() <= ENERGY_TOLERANCE).mean())}


def bound_excess(df: pd.DataFrame) -> pd.Series:
    """``(U_g - T_a) / T_before``: positive where the height gain exceeds what T_a allows."""
    return (df["U_g_J"] - df["Ta_J"]) / df["T_before_J"]


def rear_separation(df: pd.DataFrame) -> pd.DataFrame:
    """Predicted against simulated opening of the rear ground contact: a 2 x 2 count table."""
    predicted = df["predicted_separated"].str.contains("rear_ground")
    simulated = df["simulated_separated"].str.contains("rear_ground")
    table = pd.crosstab(predicted.rename("predicted open"), simulated.rename("simulated open"))
    return table.reindex(index=[False, True], columns=[False, True], fill_value=0)


def separation_mismatches(df: pd.DataFrame) -> pd.DataFrame:
    """Cases whose simulated contact opening differs from the prediction."""
    predicted = df["predicted_separated"].str.split(";").apply(lambda s: frozenset(x for x in s if x))
    simulated = df["simulated_separated"].str.split(";").apply(lambda s: frozenset(x for x in s if x))
    return df[predicted != simulated]


def largest_errors(df: pd.DataFrame, n: int = 10) -> pd.DataFrame:
    """The ``n`` impact cases with the largest energy error, with what may explain it."""
    out = df.assign(error=df["E_after_J"] / df["Ta_J"] - 1.0,
                    Tc_fraction=1.0 - df["Ta_J"] / df["T_model_J"],
                    rebound=(df["E_settled_J"] - df["E_after_J"]) / df["Ta_J"],
                    impulse_ratio=df["slope_impulse_Ns"] / df["predicted_slope_impulse_Ns"])
    return out.reindex(out["error"].abs().sort_values(ascending=False).index).head(n)


def paired(base: pd.DataFrame, other: pd.DataFrame, column: str) -> pd.Series:
    """``other[column] - base[column]`` on the cases both have (matched by case and angle)."""
    key = ["case", "angle_deg"]
    merged = base[key + [column]].merge(other[key + [column]], on=key, suffixes=("_base", "_other"))
    return merged[f"{column}_other"] - merged[f"{column}_base"]


def variant_metrics(df: pd.DataFrame) -> dict[str, float]:
    """The conclusions of the impact check for one variant's climbs."""
    errors = df["E_after_J"] / df["Ta_J"] - 1.0
    excess = bound_excess(df)
    agree = len(df) - len(separation_mismatches(df))
    pooled = fit(df["Ta_J"], df["U_g_J"])
    return {"n": len(df), "within": float((errors.abs() <= ENERGY_TOLERANCE).mean()) if len(df) else math.nan,
            "mean_error": float(errors.mean()), "max_abs_error": float(errors.abs().max()),
            "max_excess": float(excess.max()), "separation_agreement": agree / len(df) if len(df) else math.nan,
            "r2_Ug_Ta": pooled.r2, "spearman_Ug_Ta": pooled.spearman,
            "within_angle_spearman": within_angle_spearman(df, "Ta_J", "U_g_J"),
            "mean_Ug_over_Ta": float((df["U_g_J"] / df["Ta_J"]).mean())}
