"""``calibration.md`` and ``calibration.csv``: what the calibration found, in numbers.

Sections: conventions compared; the fit against every published datum; the plausibility
table (each parameter beside its independent estimate, with what pushes it where it
is); the data in conflict; the speed behind Table 5.1; leave-one-out cross-validation;
the ensemble's spread. Every number is computed by the pipeline; the published values
stand beside them as references.
"""

from __future__ import annotations

import io
import math
from typing import Any, Mapping, Sequence

import numpy as np

from admissible_energy.optim.calibration import DATA, NAMES, PARAMETERS, TA_DATA
from admissible_energy.optim.calibration.crossval import LooRow
from admissible_energy.optim.calibration.data import MIN_DISCREPANCY_SD_DEG
from admissible_energy.optim.calibration.ensemble import ENSEMBLE_SIZE
from admissible_energy.optim.calibration.parameters import COMPONENTS
from admissible_energy.optim.calibration.pipeline import CalibrationResult, ConventionResult
from admissible_energy.optim.targets import (OPTIMUM_AGREEMENT_DEG, SOURCE, TA_AGREEMENT, TABLE_ANGLES_DEG, TRANSITION_ANGLE_DEG,
                           TRANSITION_SOURCE, published)

#: Approach speed of the thesis experiments (5.2, 5.4), m/s: published.
EXPERIMENT_SPEED_M_S = 1.13
#: A parameter that moved at least this many prior widths from its estimate has its pulls shown.
MOVED_SD = 0.5


def _g(value: float, digits: int = 4) -> str:
    return "n/a" if value is None or not math.isfinite(value) else f"{value:.{digits}g}"


def _loo_summary(c: ConventionResult) -> dict[str, float]:
    ta = [abs(r.error) for r in c.loo if r.unit == "J" and math.isfinite(r.predicted)]
    tr = next(r for r in c.loo if r.datum == "transition")
    return {"ta_mJ": 1000 * float(np.mean(ta)) if ta else math.nan,
            "ta_max_mJ": 1000 * float(np.max(ta)) if ta else math.nan,
            "transition_deg": abs(tr.error)}


def _outside(outcome: Mapping[str, Any]) -> list[str]:
    return [NAMES[i] for i, z in enumerate(outcome.get("z", [])) if z < -1e-3 or z > 1 + 1e-3 or
            min(abs(z), abs(1 - z)) <= 1e-3]


def conventions_section(result: CalibrationResult) -> str:
    lines = ["## Wheel-spin conventions compared\n",
             "Both conventions follow the thesis. Free: the drive's friction impulse is neglected at impact (4.2), "
             "so the wheels spin freely and their spin energy stays admissible. Locked: \"if each joint is locked "
             "then 6 degrees of freedom will remain\" (4.1): the wheel spins count among the locked joints, their "
             "lock rows join A_act and the spin energy goes to T_c (a lock keeps its rate through the impact, so the "
             "post-impact velocity still carries the spins: `T_post` is its energy, and a simulation's post-impact "
             "energy compares with `T_post`, not with T_a; see `dynamics.impact_simulation`). Each convention is "
             "calibrated on the same data with the same priors.\n",
             "| wheel spins | -2 log posterior at the fit | of which the parameters' prior | parameters on or beyond "
             "a plausible range end | minimum's discrepancy (deg) | transition (deg) | LOO: mean / largest T_a error "
             "(mJ) | LOO: transition error (deg) |", "|---|---|---|---|---|---|---|---|"]
    for spins in ("free", "locked"):
        c = result.conventions[spins]
        n = c.nominal
        if not n.get("ok"):
            lines.append(f"| {spins} | fit failed: {n.get('error', '')} | | | | | | |")
            continue
        s = _loo_summary(c)
        mark = " (default)" if spins == result.default_spins else ""
        lines.append(f"| {spins}{mark} | {n['objective']:.2f} | {n['prior_chi2']:.2f} | "
                     f"{len(_outside(n))}: {', '.join(_outside(n)) or '-'} | "
                     f"{n['widening_deg']:.2f} | {n['transition_deg']:.3f} | {s['ta_mJ']:.1f} / {s['ta_max_mJ']:.1f} | "
                     f"{s['transition_deg']:.2f} |")
    lines.append("")
    lines.append(_verdict(result))
    return "\n".join(lines) + "\n"


def _verdict(result: CalibrationResult) -> str:
    free, locked = result.conventions["free"], result.conventions["locked"]
    if not (free.nominal.get("ok") and locked.nominal.get("ok")):
        return "One convention has no fit; the other is the only candidate.\n"
    f, k = _loo_summary(free), _loo_summary(locked)
    free_wins = [name for name, a, b in (("prior", free.nominal["objective"], locked.nominal["objective"]),
                                         ("T_a", f["ta_mJ"], k["ta_mJ"]),
                                         ("transition", f["transition_deg"], k["transition_deg"])) if a < b]
    return (f"Free spins do better on {len(free_wins)} of the three measures ({', '.join(free_wins) or 'none'}): "
            f"the data are explained by a {'more' if 'prior' in free_wins else 'less'} plausible platform "
            f"(-2 log posterior {free.nominal['objective']:.1f} against {locked.nominal['objective']:.1f}) and the "
            f"left-out data are predicted to {f['ta_mJ']:.1f} against {k['ta_mJ']:.1f} mJ (T_a) and "
            f"{f['transition_deg']:.2f} against {k['transition_deg']:.2f} deg (transition). The differences are "
            "small beside the table's rounding (+-5 mJ): the published data do not decide between the readings. "
            f"The default is **{result.default_spins}**, the convention of "
            "`dynamics/descriptions/thesis_platform/thesis_platform_estimated.toml` (`[impact] wheel_spins`).\n")


def fit_section(result: CalibrationResult) -> str:
    n = result.nominal
    lines = ["## Fit to the published data\n",
             f"Fitted to the six T_a values of {SOURCE}, the transition of {TRANSITION_SOURCE} and the optimality of "
             "Table 5.1's optima at 40 deg, each within its printed precision; computed here through the impact QP, "
             "the bisection on the impact QP and the verified optimiser, not the calibration NLP.\n",
             "| datum | published | computed | error |", "|---|---|---|---|"]
    for i, (name, *_rest, value) in enumerate(TA_DATA):
        c = n["table_J"][i]
        lines.append(f"| {name} (J) | {value:.2f} | {c:.4f} | {100 * (c - value) / value:+.3f} % |")
    lines.append(f"| transition (deg) | {TRANSITION_ANGLE_DEG:g} | {n['transition_deg']:.3f} | "
                 f"{n['transition_deg'] - TRANSITION_ANGLE_DEG:+.3f} deg |")
    for kind in ("max", "min"):
        o = n["optima"][kind]
        q = ", ".join(f"{math.degrees(v):.2f}" for v in o["nearest_rad"])
        lines.append(f"| {kind}imum at 40 deg | [{', '.join(f'{v:g}' for v in published(kind).q_deg)}] | "
                     f"nearest optimum [{q}] | {o['distance_deg']:.2f} deg; published T_a {1000 * o['gap_J']:.2f} mJ "
                     "from the optimum |")
    lines.append("")
    return "\n".join(lines) + "\n"


def minimum_section(result: CalibrationResult) -> str:
    """The published minimum against the other data: what bringing the minimiser set closer costs."""
    lines = ["## The published minimum, a datum in conflict\n",
             "The minimiser set at 40 deg should pass through the rounding box of Table 5.1's minimum. No plausible "
             "platform that meets the other data makes it: the fit lets the set pass a distance (Euclidean in joint "
             f"space, beyond the box) with a prior width of {MIN_DISCREPANCY_SD_DEG:g} deg, the model discrepancy "
             "accepted in where a configuration sits (the joints' zero lines are not published; the thesis's "
             "17-body model is richer than this one). Narrower widths bring the set closer at the price of the "
             "platform's plausibility. The nearest optimum is the point of the set nearest the published minimum "
             "in the largest joint difference (`optim.nearest`: the measure of a criterion such as 'within 5 deg'; "
             "the fit's distance beyond the box is Euclidean, a Gaussian discrepancy of each joint); its T_a (the "
             "computed optimum comparable with the published row) shows what the table then gets, and the closest "
             f"T_a is the best any point of the set within {OPTIMUM_AGREEMENT_DEG:g} deg of the published minimum in "
             "every joint achieves (`optim.set_match`: configuration and value reproduced by one point):\n",
             "| prior width (deg) | set beyond the box (deg) | nearest optimum from the published one (deg) | "
             f"its T_a at 25 / 35 deg (J) | closest T_a within {OPTIMUM_AGREEMENT_DEG:g} deg at 25 / 35 deg (J) | "
             "-2 log prior | on or beyond a plausible range end |",
             "|---|---|---|---|---|---|---|"]
    for sd, outcome in ((MIN_DISCREPANCY_SD_DEG, result.nominal), *result.tradeoff):
        if not outcome.get("ok"):
            lines.append(f"| {sd:g} | fit failed: {outcome.get('error', '')} | | | | | |")
            continue
        o = outcome["optima"]["min"]
        mark = " (shipped)" if outcome is result.nominal else ""
        lines.append(f"| {sd:g}{mark} | {outcome['widening_deg']:.2f} | {o['distance_deg']:.2f} | "
                     f"{_values_text(o['nearest_table_J'])} | {_values_text(o.get('closest_table_J'))} | "
                     f"{outcome['prior_chi2']:.1f} | {', '.join(_outside(outcome)) or 'none'} |")
    lines.append("\n" + _minimum_verdict(result))
    return "\n".join(lines) + "\n"


def _min_table_J() -> list[float]:
    return [published("min").Ta_J[a] for a in TABLE_ANGLES_DEG]


def _values_text(values: Sequence[float] | None) -> str:
    """Values with their errors, ``"3.4303 (+1.19 %) / 2.7726 (+0.46 %)"``, at the table angles."""
    if values is None:
        return f"none within {OPTIMUM_AGREEMENT_DEG:g} deg"
    return " / ".join("no verified point" if not math.isfinite(v) else f"{v:.4f} ({100 * (v / p - 1):+.2f} %)"
                      for v, p in zip(values, _min_table_J()))


def _meets_table(outcome: Mapping[str, Any]) -> bool | None:
    """Whether one point of the minimiser set lies within the agreement in every joint and
    gives T_a within the agreement at every table angle (``None``: its search failed)."""
    closest = outcome["optima"]["min"].get("closest_table_J")
    if closest is None:
        return False
    if not all(math.isfinite(v) for v in closest):
        return None
    return all(abs(v / p - 1) <= TA_AGREEMENT for v, p in zip(closest, _min_table_J()))


def _minimum_verdict(result: CalibrationResult) -> str:
    o = result.nominal["optima"]["min"]
    worst = max(abs(v / p - 1) for v, p in zip(o["nearest_table_J"], _min_table_J()))
    text = (f"On the shipped platform the nearest optimum lies {o['distance_deg']:.2f} deg from the published minimum "
            f"and its T_a differs from the published values by up to {100 * worst:.2f} %, while the published "
            "configuration itself meets both (see the fit above). ")
    closest = o.get("closest_table_J")
    if closest is not None and all(math.isfinite(v) for v in closest):
        errors = ", ".join(f"{100 * (v / p - 1):+.2f} % at {a:g} deg" for v, p, a in zip(closest, _min_table_J(),
                                                                                      TABLE_ANGLES_DEG))
        text += (f"The point of the set within {OPTIMUM_AGREEMENT_DEG:g} deg of it in every joint whose T_a comes "
                 f"closest to the published values (`optim.set_match`) gives {errors}. ")
    meeting = [(sd, out) for sd, out in result.tradeoff if out.get("ok") and _meets_table(out)]
    unknown = [f"{sd:g}" for sd, out in result.tradeoff if out.get("ok") and _meets_table(out) is None]
    agreement = (f"a point of the set within {OPTIMUM_AGREEMENT_DEG:g} deg in every joint with T_a within "
                 f"{100 * TA_AGREEMENT:g} %")
    if unknown:
        text += f"For prior widths {', '.join(unknown)} deg the search for such a point failed. "
    if _meets_table(result.nominal):
        return text + f"The shipped platform has {agreement}.\n"
    if not meeting:
        return text + f"No fit of the trade-off has {agreement}.\n"
    sd, out = meeting[0]
    return (text + f"Of the narrower priors tried, the widest with {agreement} is {sd:g} deg, at a -2 log prior of "
            f"{out['prior_chi2']:.1f} (shipped {result.nominal['prior_chi2']:.1f}) with {len(_outside(out))} "
            "parameters on or beyond a plausible range end. The shipped width is not chosen by this comparison: "
            "picking it to meet the agreement would fit the check, not the platform.\n")


def plausibility_section(result: CalibrationResult) -> str:
    lines = ["## Physical plausibility\n",
             "Each calibrated parameter beside its independent estimate (the prior mean; the estimate's own source "
             "is in `thesis_platform_estimated.toml`), the plausible range and the prior width. The fit may leave a "
             "plausible range (its bounds are what is physically possible), at a prior cost; where it does, the "
             "data pulling it there are named with their share of the pull (KKT multipliers times the rows' "
             "gradients), and the parameter is refitted held to its range. Component classes behind the estimates: "
             + "; ".join(COMPONENTS) + ".\n",
             "| parameter | estimate | plausible range | prior sd | calibrated | (calibrated - estimate) / sd | where | "
             "pulled by | held to its range |", "|---|---|---|---|---|---|---|---|---|"]
    for r in result.plausibility:
        # Shares of a pull mean something only where the value moved from its estimate.
        pulls = ", ".join(f"{d} {100 * s:.0f} %" for d, s in r.pushes) if abs(r.z_score) >= MOVED_SD else "-"
        lines.append(f"| {r.name} ({r.unit}) | {r.estimate:.4g} | [{r.lower:g}, {r.upper:g}] | {r.prior_sd:g} | "
                     f"{r.value:.4g} | {r.z_score:+.2f} | {r.status} | {pulls} | {_held(r.held)} |")
    ends = [r for r in result.plausibility if r.on_or_beyond_end]
    lines.append("")
    lines.append(f"{len(ends)} of {len(result.plausibility)} parameters are on or beyond a plausible range end"
                 + (": " + "; ".join(f"{r.name} ({r.status}, {r.value:.4g}; pulled by "
                                     f"{', '.join(d for d, _ in r.pushes[:2])})" for r in ends) if ends else "") + ".")
    p = result.platform.parameters
    wheel = [PARAMETERS[NAMES.index(n)] for n in ("limb.wheel.mass_kg", "limb.wheel.gamma")]
    r2 = p["rear.wheel.radius_m"] ** 2
    lines.append(f"\nDerived: body mass {p['body.mass_kg']:.3f} kg, body pitch inertia "
                 f"{p['body.pitch_inertia_kg_m2']:.4f} kg m^2, upper-link inertia {p['rear.upper.inertia_kg_m2']:.3g}, "
                 f"lower-link inertia {p['rear.lower.inertia_kg_m2']:.3g}, wheel spin inertia "
                 f"{p['rear.wheel.inertia_kg_m2']:.3g} kg m^2 (per side; the plausible ranges allow "
                 f"{wheel[0].lower * wheel[1].lower * r2:.3g} to {wheel[0].upper * wheel[1].upper * r2:.3g}), "
                 f"lower link {p['rear.lower.mass_kg']:.3f} kg. A parameter held to its plausible range moves the "
                 "others: where they then leave theirs, the data need the combination, not the single value.\n")
    return "\n".join(lines) + "\n"


def _held(outcome: Mapping[str, Any] | None) -> str:
    if outcome is None:
        return "-"
    if not outcome.get("ok"):
        return f"no platform: {outcome.get('error', '')}"
    moved = _outside(outcome)
    return f"-2 log prior {outcome['objective']:.2f}; then on or beyond an end: {', '.join(moved) or 'none'}"


def conflict_section(result: CalibrationResult) -> str:
    if not result.conflict:
        return "## Data in conflict\n\nEvery datum can be met with all parameters inside their plausible ranges.\n"
    return ("## Data in conflict\n\nNo platform with every parameter inside its plausible range meets these data "
            "together (an irreducible set: drop any one and the rest can be met): "
            + ", ".join(f"**{c}**" for c in result.conflict)
            + ". " + _cuts_sentence(result) + " The nominal fit therefore lets parameters leave their plausible "
              "ranges, within what is physically possible (see above).\n")


def _cuts_sentence(result: CalibrationResult) -> str:
    cuts = result.fit.cuts.get("max", [])
    if not cuts:
        return ""
    configurations = "; ".join("[" + ", ".join(f"{math.degrees(v):.1f}" for v in q) + "]" for q, _ in cuts)
    return ("The exchange cuts are the condition that Table 5.1's maximum beats the configurations the optimiser "
            f"otherwise finds at 40 deg ({configurations} deg); such a configuration exists within the joint limits "
            "because the lower limits of RE and RS mirror the front joints' upper limits, an estimate.")


def speed_section(result: CalibrationResult) -> str:
    speed = result.platform.speed_m_s
    mass = result.platform.total_mass_kg
    spread = result.ensemble.parameter_spread(NAMES.index("approach.speed_m_s"))
    rows = []
    for i, (name, conf, angle, value) in enumerate(TA_DATA):
        if conf != "min":
            continue
        floor = 0.5 * mass * math.cos(math.radians(angle)) ** 2
        rows.append(f"| {angle:g} | {value:.2f} | {floor * EXPERIMENT_SPEED_M_S ** 2:.4f} | {floor * speed ** 2:.4f} | "
                    f"{result.nominal['table_J'][i]:.4f} |")
    return ("## The speed behind Table 5.1\n\n"
            f"Calibrated approach speed {speed:.4f} m/s (ensemble {spread.minimum:.4f} to {spread.maximum:.4f}), "
            f"against {EXPERIMENT_SPEED_M_S} m/s in the experiments. With only the slope contact active, T_a "
            "cannot fall below 1/2 m v^2 cos^2(theta) (locked spins; plus the spin energy with free spins), and the "
            "published minimum sits just above that floor at both angles, so the minimum's two values pin the "
            "speed:\n\n| angle (deg) | published min T_a (J) | floor at 1.13 m/s (J) | floor at the calibrated speed "
            "(J) | computed T_a (J) |\n|---|---|---|---|---|\n" + "\n".join(rows) + "\n")


def loo_section(result: CalibrationResult) -> str:
    out = ["## Leave-one-out cross-validation\n",
           "Each datum left out in turn: the platform is refitted to the others and predicts it. For T_a and the "
           "transition the prediction is a value; for an optimum it is how far (largest joint difference) the "
           "optimum nearest the published configuration lies from it, and how much better than the published "
           "configuration the optimum is.\n"]
    for spins in (result.default_spins, "locked" if result.default_spins == "free" else "free"):
        out.append(f"### Wheel spins {spins}{' (default)' if spins == result.default_spins else ''}\n")
        out.append("| datum | published | fitted (all data) | predicted (left out) | prediction error | note |")
        out.append("|---|---|---|---|---|---|")
        out += [_loo_line(r) for r in result.conventions[spins].loo]
        out.append("")
    return "\n".join(out) + "\n"


def _loo_line(r: LooRow) -> str:
    if r.unit == "J":
        err = f"{1000 * r.error:+.1f} mJ ({100 * r.error / r.published:+.2f} %)" if math.isfinite(r.predicted) else "-"
        return f"| {r.datum} (J) | {r.published:.2f} | {r.fitted:.4f} | {_g(r.predicted, 5)} | {err} | {r.note} |"
    if r.datum == "transition":
        return (f"| transition (deg) | {r.published:g} | {r.fitted:.3f} | {_g(r.predicted, 5)} | "
                f"{r.error:+.2f} deg | {r.note} |")
    gap = f"; T_a gap {1000 * r.gap_J:.1f} mJ" if math.isfinite(r.gap_J) else ""
    return (f"| {r.datum} ({r.unit}) | 0 | {r.fitted:.2f} | {_g(r.predicted, 4)} | {_g(r.error, 4)} deg{gap} | "
            f"{r.note} |")


def ensemble_section(result: CalibrationResult) -> str:
    e = result.ensemble
    lines = ["## Ensemble\n",
             f"{len(e.members)} platforms (target {ENSEMBLE_SIZE}; {len(e.rejected)} draws rejected"
             + (": " + "; ".join(f"seed {s}: {why}" for s, why in e.rejected[:5]) if e.rejected else "") + "). "
             "Each is the fit closest to a prior draw among the platforms that meet every datum within its printed "
             "precision (randomise-then-optimise, `optim.calibration.ensemble`), checked through the impact QP and "
             "the optimiser. Shipped as `dynamics/descriptions/thesis_platform/thesis_ensemble.csv`; "
             "`admissible evaluate --ensemble` and `admissible optimise --ensemble` report the spread of every "
             "indicator and of the optimised joint angles over it.\n",
             "| quantity | calibrated | ensemble min | median | max |", "|---|---|---|---|---|"]
    for i, p in enumerate(PARAMETERS):
        s = e.parameter_spread(i)
        lines.append(f"| {p.name} ({p.unit}) | {result.fit.values[i]:.4g} | {s.minimum:.4g} | {s.median:.4g} | "
                     f"{s.maximum:.4g} |")
    for i, (name, *_r) in enumerate(TA_DATA):
        s = e.table_spread(i)
        lines.append(f"| {name} (J) | {result.nominal['table_J'][i]:.4f} | {s.minimum:.4f} | {s.median:.4f} | "
                     f"{s.maximum:.4f} |")
    s = e.transition_spread()
    lines.append(f"| transition (deg) | {result.nominal['transition_deg']:.3f} | {s.minimum:.3f} | {s.median:.3f} | "
                 f"{s.maximum:.3f} |")
    for kind in ("max", "min"):
        s = e.optimum_spread(kind, "distance_deg")
        lines.append(f"| {kind}imum: nearest optimum from the published one (deg) | "
                     f"{result.nominal['optima'][kind]['distance_deg']:.2f} | {s.minimum:.2f} | {s.median:.2f} | "
                     f"{s.maximum:.2f} |")
        s = e.optimum_spread(kind, "value_J")
        lines.append(f"| {kind}imum T_a at 40 deg (J) | {result.nominal['optima'][kind]['value_J']:.4f} | "
                     f"{s.minimum:.4f} | {s.median:.4f} | {s.maximum:.4f} |")
    lines.append("\nThe data leave little room: every member meets the same T_a values and transition on the same "
                 "edges of their rounding intervals as the nominal fit where those edges bind, so the combinations "
                 "the data determine (the speed among them) barely vary, while the directions they do not determine "
                 "spread over their priors.\n")
    return "\n".join(lines) + "\n"


def report_markdown(result: CalibrationResult, base_path: str) -> str:
    """The calibration report (see the module docstring)."""
    out = io.StringIO()
    out.write("# Calibration of the thesis platform\n\n")
    out.write(f"Estimates and conventions: `{base_path}`. Data: {', '.join(d.name for d in DATA)} "
              f"({SOURCE}; {TRANSITION_SOURCE}). Method (`optim.calibration`): the printed values are intervals "
              "(a T_a of 3.39 J stands for [3.385, 3.395]), so the likelihood is flat inside them and the fit is the "
              "mode of the prior among the platforms that reproduce every datum within its printed precision (MAP); "
              "the prior is Gaussian around independent estimates, inside what is physically possible; inertias are "
              "tied to their part's mass, size and COM. Exchange rounds make the published optima global.\n\n")
    for section in (conventions_section, fit_section, minimum_section, plausibility_section, conflict_section,
                    speed_section, loo_section, ensemble_section):
        out.write(section(result) + "\n")
    return out.getvalue()


def report_csv(result: CalibrationResult) -> str:
    """Parameters with estimate, range, prior width, calibrated value, status and ensemble spread."""
    lines = ["parameter,unit,estimate,lower,upper,prior_sd,value,status,ensemble_min,ensemble_median,ensemble_max"]
    for i, r in enumerate(result.plausibility):
        s = result.ensemble.parameter_spread(i)
        lines.append(f"{r.name},{r.unit},{r.estimate:.10g},{r.lower:g},{r.upper:g},{r.prior_sd:g},{r.value:.10g},"
                     f"{r.status},{s.minimum:.10g},{s.median:.10g},{s.maximum:.10g}")
    return "\n".join(lines) + "\n"
