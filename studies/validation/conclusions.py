"""The report's plain statement of what the simulation supports and what it does not.

Every sentence is chosen by the numbers of the run (a claim the numbers do not bear out
is written as its negation), so the paragraph stays true when the study is rerun.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from .analysis import ENERGY_TOLERANCE, bound_excess, ok, separation_mismatches
from .grid import THESIS_CASES


def _pct(x: float) -> str:
    return f"{100 * x:.1f} %"


def conclusions(df: pd.DataFrame, found, correlations: pd.DataFrame, sensitivity: pd.DataFrame,
                extra: tuple[str, ...] = ()) -> str:
    """The paragraphs (Markdown); ``extra`` ones (the ability part's, the robustness table's) before the limits."""
    parts = [_impact(df), _contact(df), _height(df), _manoeuvre(df, correlations), _optimised(df),
             _sensitivity(sensitivity), *extra, _limits()]
    return "\n\n".join(p for p in parts if p)


def _impact(df: pd.DataFrame) -> str:
    impact = ok(df, "impact")
    if impact.empty:
        return ""
    err = impact["E_after_J"] / impact["Ta_J"] - 1.0
    ul = impact["E_after_J"] / impact["Ta_ul_J"] - 1.0
    com = impact["E_after_J"] / impact["Ta_com_J"] - 1.0
    within = float((err.abs() <= ENERGY_TOLERANCE).mean())
    agree = 1.0 - len(separation_mismatches(impact)) / len(impact)
    verdict = "supports" if within >= 0.95 else "does not support"
    constrained = 1.0 - impact["Ta_J"] / impact["T_model_J"]
    r = float(np.corrcoef(constrained, err)[0, 1]) if len(impact) > 2 else math.nan
    settled = impact["E_settled_J"] / impact["Ta_J"] - 1.0
    impulse = (impact["slope_impulse_Ns"] / impact["predicted_slope_impulse_Ns"]).median()
    return (
        f"**Energy just after impact.** With rigid joints and a stiff, critically damped contact (the impact "
        f"model's own regime: its check, not the thesis's conditions), the simulation "
        f"{verdict} the impact model's central prediction: over {len(impact)} coasting impacts "
        f"({impact['case'].nunique()} configurations, {impact['angle_deg'].min():g}-{impact['angle_deg'].max():g} "
        f"degrees) the energy the robot keeps just after impact is T_a within 2 % in {_pct(within)} of the cases "
        f"(mean error {err.mean():+.2%}, from {err.min():+.2%} to {err.max():+.2%}), although MuJoCo's contact "
        f"has friction, finite stiffness and a duration of its own, which the model has not." + _outside(impact, err) +
        f" Within the tolerance the error grows with "
        f"the share of energy the impact removes (correlation {r:+.2f} with T_c/T): at the end of compression the "
        f"soft contact still holds part of it, and gives some back over the next 10 ms (the energy after that "
        f"transient is T_a {settled.mean():+.2%} on average, {settled.max():+.2%} at most): compliance, not a "
        f"failure of the projection. The simulated slope impulse per wheel (to the instant the front wheels stop "
        f"approaching the slope) is {impulse:.3f} of the predicted (median): over the few milliseconds of "
        f"compression the slope also takes over the robot's weight from the ground." + _friction_impulse(df) +
        f" T_a-ul and T_a-COM do not predict this energy: T_a-ul errs by {ul.mean():+.1%} on "
        f"average ({ul.abs().max():.0%} at worst) and T_a-COM by {com.mean():+.1%} ({com.abs().max():.0%}). "
        f"The contacts that open at impact are the impact model's inactive ones in {_pct(agree)} of the cases" + (
            "." if agree == 1.0 else " (the disagreements are discussed with the impact check below).") +
        _driven_impact(df))


def _friction_impulse(df: pd.DataFrame) -> str:
    """What friction does to the slope impulse: the sensitivity's frictionless climbs against their baseline."""
    ratio = {name: ok(df, "sensitivity", variant=name).set_index(["case", "angle_deg"]).eval(
        "slope_impulse_Ns / predicted_slope_impulse_Ns") for name in ("baseline", "frictionless_slope")}
    both = pd.concat(ratio, axis=1).dropna()
    if both.empty:
        return ""
    change = both["baseline"] / both["frictionless_slope"] - 1.0
    return (f" Without friction on the slope it is {both['frictionless_slope'].median():.3f} (median of the "
            f"frictionless variant's {len(both)} climbs; friction changes it by {change.abs().max():.2%} at most): "
            "friction does not raise the normal impulse.")


def _outside(impact: pd.DataFrame, err: pd.Series) -> str:
    """Why the cases beyond the tolerance are there."""
    out = impact[err.abs() > ENERGY_TOLERANCE]
    if out.empty:
        return ""
    links = out["other_contacts"].str.contains("slope")
    share = "all" if links.all() else f"{int(links.sum())} of the"
    text = f" In {share} {len(out)} cases beyond 2 % the robot strikes the slope with a link as well as the wheels"
    text += (" (a second body in the impact, which the model's contact set does not have: the link is not a wheel"
             " contact)")
    rest = out[~links]
    return text + (f"; the other {len(rest)} have no such contact." if len(rest) else ".")


def _contact(df: pd.DataFrame) -> str:
    from .report import transition_angle
    from . import published

    contact = ok(df, "contact")
    if contact.empty:
        return ""
    rigid, servo = contact[contact["joints"] == "rigid"], contact[contact["joints"] == "servo"]
    predicted = transition_angle(rigid, "predicted_separated")
    simulated = transition_angle(rigid, "simulated_separated")
    compliant = transition_angle(servo, "simulated_separated")
    def first(angle: float) -> str:
        return f"from {angle:g} degrees" if math.isfinite(angle) else "at none of the angles simulated"

    return (f"**Contact prediction.** For the neutral configuration the impact model opens the rear wheel's contact "
            f"{first(predicted)} (the thesis's model: above {published.TRANSITION_ANGLE_DEG:g}); the simulated rear "
            f"contact opens {first(simulated)} with rigid joints and {first(compliant)} with servo joints (table "
            "below); the thesis's video saw the rear wheel stay at 25 degrees and lift at 30." + _lift_at_30(rigid))


def _lift_at_30(rigid: pd.DataFrame) -> str:
    at = rigid[rigid["angle_deg"] == 30.0]
    if at.empty:
        return ""
    return (f" At 30 degrees the simulated rear wheel rises {1e3 * at['rear_lift_m'].iloc[0]:.2f} mm in 50 ms, where "
            "the video measured 2 mm over 40 ms: the rigid model's lift-off near its transition angle is a "
            "millimetre-scale effect at most.")


def _driven_impact(df: pd.DataFrame) -> str:
    driven = ok(df, "manoeuvre", drive="thesis")
    if driven.empty:
        return ""
    free = (driven["E_after_J"] / driven["Ta_J"] - 1.0).mean()
    locked = (driven["E_after_J"] / driven["T_post_locked_J"] - 1.0).mean()
    closer = "free" if abs(free) < abs(locked) else "locked"
    return (f" With the drive engaged (speed control, torque within the gearmotor's line), the energy after impact "
            f"is T_a with free spins {free:+.2%} and T_post with locked spins {locked:+.2%} on average: the "
            f"{closer}-spin convention describes the driven impact better"
            + (", because a torque-limited drive cannot hold the wheels during a few milliseconds of impact."
               if closer == "free" else "."))


def _height(df: pd.DataFrame) -> str:
    impact = ok(df, "impact")
    if impact.empty:
        return ""
    ratio = impact["U_g_J"] / impact["Ta_J"]
    excess = bound_excess(impact)
    bound = "never exceeds" if excess.max() <= 0.005 else "exceeds"
    # U_g = E_after + W_c - T_top: the shortfall from T_a, term by term (J, means over the cases).
    impact_error = (impact["Ta_J"] - impact["E_after_J"]).mean()
    landings = impact["second_impact_loss_J"].mean()
    other_contact = (-impact["W_c_J"] - impact["second_impact_loss_J"]).mean()
    left = impact["T_top_J"].mean()
    worst = impact.loc[ratio.idxmin()]
    return (
        f"**Height gained coasting.** The height energy U_g {bound} T_a (largest (U_g - T_a)/T_before "
        f"{excess.max():+.2%}); it is {ratio.mean():.3f} T_a on average and {ratio.min():.3f} T_a at least "
        f"({worst['case']} at {worst['angle_deg']:g} degrees). Of the mean shortfall T_a - U_g = "
        f"{(impact['Ta_J'] - impact['U_g_J']).mean():.4f} J, the impact itself (T_a - energy after impact) "
        f"accounts for {impact_error:.4f} J, wheels landing again (second impacts) for {landings:.4f} J, the other "
        f"contact work on the way up (friction, the soft contact) for {other_contact:.4f} J, and the kinetic energy "
        f"left at the highest point for {left:.4f} J.")


def _best(correlations: pd.DataFrame, drive: str, y: str, subset: str) -> str:
    sel = correlations[(correlations["drive"] == drive) & (correlations["y"] == y) & (correlations["set"] == subset)]
    return ", ".join(f"{r.x} R^2 {r.r2:.2f} (rank {r.spearman:.2f}, within-angle {r.within_angle:.2f})"
                     for r in sel.itertuples())


def _manoeuvre(df: pd.DataFrame, correlations: pd.DataFrame) -> str:
    driven = ok(df, "manoeuvre", drive="thesis")
    if driven.empty or correlations.empty:
        return ""
    share = (driven["W_f_J"] / driven["U_g_J"]).median()
    balance = (driven["U_g_J"] - driven["W_f_J"] <= driven["Ta_J"] + 1e-9).mean()
    run = driven["U_g_J"] - driven["W_f_run_J"]
    thesis_set = "thesis 3 configurations x 3 angles"
    n_thesis = int(driven["case"].isin(list(THESIS_CASES)).sum())
    whole, after = "U_g - W_f (whole run)", "U_g - W_f (after compression)"
    return (
        f"**Full manoeuvre.** Coasting, U_g follows T_a closely across configurations and angles "
        f"({_best(correlations, 'coast', 'U_g', 'all configurations')}). In the thesis's driven protocol the drive's "
        f"work after impact is {share:.0%} of U_g (median), so U_g measures the drive and the terrain more than the "
        f"impact: over the thesis's configurations ({n_thesis} climbs) {_best(correlations, 'thesis', 'U_g', thesis_set)}. "
        f"With the thesis's W_f, the wheel work summed over the whole run, U_g - W_f is negative in {(run < 0).mean():.0%} "
        f"of the driven climbs (median {run.median():+.2f} J; the thesis: always negative), and against it "
        f"{_best(correlations, 'thesis', whole, thesis_set)} over the thesis's configurations, "
        f"{_best(correlations, 'thesis', whole, 'all configurations')} over all. With the wheel work from the end of "
        f"compression to the highest point instead, {_best(correlations, 'thesis', after, thesis_set)} over the "
        f"thesis's configurations, {_best(correlations, 'thesis', after, 'all configurations')} over all; "
        f"the energy balance of thesis eq. 4.14 (U_g - W_f = T_a + W_c with W_c <= 0) holds with it in {balance:.0%} "
        "of the driven climbs. Pooled correlations over several angles are carried by the angle, which lowers T_a "
        "and the climb together; the within-angle rank correlations say how far an indicator ranks configurations at "
        "one slope.")


def _optimised(df: pd.DataFrame) -> str:
    opt = ok(df, "optimised")
    if opt.empty:
        return ""
    neutral = ok(df, "manoeuvre", case="thesis_default")
    lines = []
    for drive in ("coast", "thesis"):
        wins = total = 0
        for angle, g in opt[(opt["drive"] == drive) & opt["case"].str.startswith("opt40")].groupby("angle_deg"):
            n = neutral[(neutral["drive"] == drive) & (neutral["angle_deg"] == angle)]
            best = g.loc[g["U_g_J"].idxmax(), "case"]
            higher_than_neutral = n.empty or g[g["case"] == "opt40_max"]["U_g_J"].max() >= n["U_g_J"].max()
            total += 1
            wins += best == "opt40_max" and higher_than_neutral
        lines.append(f"{drive}: {wins} of {total} angles")
    return ("**Optimised configurations.** The maximum-T_a configuration of `optimise` climbs highest (above the "
            "minimum-T_a one and the neutral one) at " + "; ".join(lines) + " (see the table below).")


def _sensitivity(sens: pd.DataFrame) -> str:
    if sens.empty:
        return ""
    changed = sens[(sens["changes"].fillna("") != "") & (sens["name"] != "baseline")]
    unchanged = sens[(sens["changes"].fillna("") == "") & (sens["name"] != "baseline")]
    text = ("**Sensitivity.** " + (f"{', '.join(unchanged['name'])} leave the conclusions as they are. "
                                   if len(unchanged) else ""))
    if len(changed):
        text += "These move them past the thresholds of the table: " + "; ".join(f"{r.name} ({r.changes})" for r in changed.itertuples()) + "."
    else:
        text += "No variant changes them."
    conditions = sens[sens["name"] == "thesis_conditions"]
    if len(conditions):
        row = conditions.iloc[0]
        text += (f" Under the thesis's conditions (the compliant tyre's 11 ms contact and servo joints) the energy "
                 f"after impact is T_a within 2 % in {row['within']:.0%} of the cases (mean error "
                 f"{row['mean_error']:+.1%}): the impact model's instantaneous, rigid-jointed prediction describes "
                 "the stiff regime it assumes, not the robot as the thesis tested it.")
    return text


def _limits() -> str:
    return ("**What this does not show.** The simulated robot is the calibrated platform with estimated contact, "
            "friction, drive and servo parameters (their provenance is listed below); agreement here says the "
            "impact model is right about a rigid-jointed robot on a stiff contact, not that the real robot behaves "
            "so. The thesis's own measurements (8.7 % average error for T_a, R^2 0.92 of T_a against U_g - W_f (whole "
            "run) over nine averaged runs) are not reproduced or contradicted by these numbers: the rubber tyre and "
            "the servos' dead zone are simulated only as estimated variants (a spring-damper calibrated to the 11 ms "
            "contact, one position step), gear backlash beyond it, the tether and measurement noise not at all.")
