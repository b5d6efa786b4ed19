"""The schedule report's section on the impact-ahead prediction and the first impacts' tolerance
(:mod:`studies.impact_tolerance`), and its two tables as CSV."""

from __future__ import annotations

import csv
import dataclasses
import io
import math

from .impact_tolerance import (GRID_DEG, LOOKUP_STEP_DEG, LOSS_BANDS, MIN_CASES, MODELS, PERCENTILE, FirstImpact,
                               LaterImpact, band_of, distribution, tolerance)


def csv_text(records: list[FirstImpact] | list[LaterImpact]) -> str:
    """The records as CSV: their fields, then ``loss`` and the errors."""
    if not records:
        return ""
    extra = ("loss", "error") + (("model_error", "prediction_error") if isinstance(records[0], LaterImpact)
                                 else ("servo_error",))
    names = [f.name for f in dataclasses.fields(records[0])] + list(extra)
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(names)
    for r in records:
        values = [getattr(r, n) for n in names]
        writer.writerow([f"{v:.6g}" if isinstance(v, float) else
                         (" ".join(f"{x:g}" for x in v) if isinstance(v, tuple) else v) for v in values])
    return buffer.getvalue()


def first_impacts_from_csv(text: str) -> list[FirstImpact]:
    """The first impacts :func:`csv_text` wrote (``first_impacts.csv``), as records."""
    fields = dataclasses.fields(FirstImpact)
    out = []
    for row in csv.DictReader(io.StringIO(text)):
        values = {}
        for f in fields:
            raw = row[f.name]
            values[f.name] = (tuple(float(x) for x in raw.split()) if f.name == "q_deg"
                              else float(raw) if f.type == "float" else raw)
        out.append(FirstImpact(**values))
    return out


def pct(x: float) -> str:
    """A fraction ``x`` as a signed percentage to 0.1 (``"+4.2 %"``); ``"-"`` for NaN."""
    return "-" if math.isnan(x) else f"{100.0 * x:+.1f} %"


def abs_pct(x: float) -> str:
    """A fraction ``x`` as a percentage to 0.1 (``"4.2 %"``, no ``+``); ``"-"`` for NaN."""
    return "-" if math.isnan(x) else f"{100.0 * x:.1f} %"


def _row(name: str, errors: list[float]) -> str:
    d = distribution(errors)
    return f"| {name} | {d['n']} | {pct(d['median'])} | {abs_pct(d['p95'])} | {pct(d['worst'])} |"


def _speeds(records: list[FirstImpact] | list[LaterImpact]) -> str:
    return ", ".join(f"{v:g}" for v in sorted({r.speed_m_s for r in records}))


def band_name(band: tuple[float, float]) -> str:
    """A loss band ``(low, high)`` (fractions of the energy) as the reports name it: ``"5-10 %"``."""
    return f"{100 * band[0]:g}-{100 * band[1]:g} %"


#: Each model's name in the report's headings.
MODEL_NAMES = {"locked": "locked model (T_a, joints locked over the impulse)",
               "servo": "servo model (joints free over the impulse, with their rotors and gear friction)"}


def section(first: list[FirstImpact], later: list[LaterImpact], failed: int) -> list[str]:
    """Markdown lines: per joint model (:data:`studies.impact_tolerance.MODELS`) the distributions, the bands'
    tolerances and the verdict; the later impacts one by one."""
    servo = [f for f in first if f.joints == "servo"]
    rigid = [f for f in first if f.joints == "rigid"]
    lines = ["## Does the impact-ahead policy predict the impact it prepares?", "",
             "Error: the simulated energy after an impact (kinetic at the end of the compression, plus the potential "
             "energy gained and less the actuators' work over it) over a joint model's energy after it, less one. Two "
             "models: locked (T_a, the joints locked over the impulse) and servo (the joints free over the impulse "
             "carrying their servos' reflected rotor inertia, the simulation parameters' "
             "`servo.*_rotor_inertia_kg_m2`: "
             "`impact_models.md`; each joint held by its gear's dry friction while the impulse that holds it stays "
             "within the friction torque over the contact's time constant, `servo.gear_friction_fraction` of the stall "
             "torque times `contact.time_constant_s`, sliding against it beyond); the policy predicts with the servo "
             "model by default, its predicted state turning the joints at the servos' rates at the impact and "
             "following the robot's flight where its wheels leave the terrain. First impacts: coasting climbs "
             "over the configurations the schedules hold (each terrain's start, that of fixed, lookup and online, "
             f"a {GRID_DEG:g} deg grid around it, the lookup's configurations every {LOOKUP_STEP_DEG:g} deg each on a "
             f"slope of its angle), at {_speeds(first)} m/s, each model from the simulated state at impact. Later "
             f"impacts: impact-ahead coasting climbs at {_speeds(later)} m/s, one policy per model (its configurations "
             "chosen by that model), every later impact it prepared and met, against its last predicted energy after "
             "it; split into the model's share (the model at the simulated state before the impact) and the "
             "prediction's (predicted over that). Loss: 1 - T_a / T, the share the locked model has the impact take "
             "(the bands of both models). The error grows with the loss, so each later impact is judged against the "
             f"first impacts of its loss band under the same model (fewer than {MIN_CASES}: no tolerance).", "",
             "| impacts, model | n | median error | 95th pct of abs error | worst |", "|---|---|---|---|---|",
             _row("first, rigid joints, locked", [f.error for f in rigid])]
    by_model = {m: [x for x in later if x.model == m] for m in MODELS}
    for m in MODELS:
        lines.append(_row(f"**first, servo joints, {m}**", [f.error_of(m) for f in servo]))
        for low, high in zip(LOSS_BANDS[:-1], LOSS_BANDS[1:]):
            lines.append(_row(f"first, servo, {m}, loss {band_name((low, high))}",
                              [f.error_of(m) for f in servo if low <= f.loss < high]))
        lines += [_row(f"**later, servo, {m}: policy's prediction (the must-show)**", [x.error for x in by_model[m]]),
                  _row(f"later, servo, {m}: model's share", [x.model_error for x in by_model[m]]),
                  _row(f"later, servo, {m}: prediction's share", [x.prediction_error for x in by_model[m]])]
    lines.append("")
    rigid_tol = tolerance(first, "rigid")
    judged_all = []
    for m in MODELS:
        judged = [(x, tolerance(first, band=band_of(x.loss), model=m)) for x in by_model[m]]
        judged_all += judged
        lines += ["### The policy predicting with the " + MODEL_NAMES[m], ""] + _judgement(first, judged, m, rigid_tol,
                                                                                          failed) + [""]
    lines += ["### Both models", "", "- " + comparison(by_model, first), "",
              "### Later impacts one by one", "",
              "| model | terrain | speed m/s | wheel | lead ms | loss | T predicted / simulated J | T_a predicted / of "
              "simulated state J | E after predicted / model at simulated state / simulated J | error | model's | "
              "prediction's | band tolerance |",
              "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for x, t in judged_all:
        lines.append(f"| {x.model} | {x.terrain} | {x.speed_m_s:g} | {x.wheel} | {1e3 * x.lead_s:.1f} | "
                     f"{100 * x.loss:.1f} % | {x.T_predicted_J:.3f} / {x.T_simulated_J:.3f} | "
                     f"{x.Ta_predicted_J:.3f} / {x.Ta_model_J:.3f} | {x.E_predicted_J:.3f} / {x.E_model_J:.3f} / "
                     f"{x.E_after_J:.3f} | {pct(x.error)} | {pct(x.model_error)} | {pct(x.prediction_error)} | "
                     f"{abs_pct(t)} |")
    return lines


def _judgement(first: list[FirstImpact], judged: list[tuple[LaterImpact, float]], model: str, rigid_tol: float,
               failed: int) -> list[str]:
    """The bullets of one model: its tolerances, the counts within them, the verdict."""
    later = [x for x, _ in judged]
    overall = tolerance(first, model=model)
    within_all = sum(abs(x.error) <= overall for x in later)
    within_band = sum(abs(x.error) <= t for x, t in judged if not math.isnan(t))
    unjudged = sum(math.isnan(t) for _, t in judged)
    return [f"- Tolerance of first impacts with servo joints, {model} model ({PERCENTILE:g}th percentile of |error|): "
            f"{abs_pct(overall)} over all of them (rigid joints against T_a: {abs_pct(rigid_tol)}); by loss band: "
            + ", ".join(f"{band_name(b)} {abs_pct(tolerance(first, band=b, model=model))}"
                        for b in zip(LOSS_BANDS[:-1], LOSS_BANDS[1:])) + "."
            + (f" {failed} climbs failed and are left out." if failed else ""),
            f"- Later impacts within the servo first impacts' overall tolerance: {within_all} of {len(later)}; "
            f"within the tolerance of their loss band: {within_band} of {len(later) - unjudged}"
            + (f" ({unjudged} in a band without a tolerance)" if unjudged else "") + ".",
            f"- Within the rigid-jointed 2 %: {sum(abs(x.error) <= 0.02 for x in later)} of {len(later)}.",
            "- " + verdict(later, judged, rigid_tol, model)]


def verdict(later: list[LaterImpact], judged: list[tuple[LaterImpact, float]], rigid_tol: float,
            model: str = "locked") -> str:
    """The must-show for the policy predicting with ``model``, from the numbers: whether it holds; if not,
    for which impacts and whose share (the model's or the prediction's) makes each miss."""
    name = f"the {model} model"
    if not later:
        return f"No later impact was prepared and met with {name}: the must-show is not tested."
    bad = [(x, t) for x, t in judged if math.isnan(t) or abs(x.error) > t]
    share = max(abs(x.prediction_error) for x in later)
    text = (f"With {name}, the prediction itself (the state the policy predicts against the one the simulation "
            f"reaches) misses the model at the simulated state by at most {100 * share:.1f} %; ")
    if not bad:
        return text + (f"every later impact's error lies within the servo first impacts' tolerance of its loss band "
                       f"under {name}: the must-show holds, with that tolerance (the rigid joints' against T_a: "
                       f"{abs_pct(rigid_tol)}).")
    cases = "; ".join(f"{x.terrain} at {x.speed_m_s:g} m/s, {x.wheel} wheels, loss {100 * x.loss:.0f} %: "
                      f"{pct(x.error)} against {abs_pct(t)} ({_whose(x)})" for x, t in bad)
    model_made = [x for x, _ in bad if abs(x.model_error) >= abs(x.prediction_error)]
    why = [f"{len(model_made)} by the model's share, the model at the simulated state missing by "
           f"{pct(min(x.model_error for x in model_made))} to {pct(max(x.model_error for x in model_made))}"
           ] if model_made else []
    if len(model_made) < len(bad):
        made = [x for x, _ in bad if abs(x.model_error) < abs(x.prediction_error)]
        why.append(f"{len(made)} by the prediction's, the predicted state missing the simulated one by "
                   f"{pct(min(x.prediction_error for x in made))} to {pct(max(x.prediction_error for x in made))} "
                   f"on {', '.join(sorted({x.terrain for x in made}))}")
    return text + (f"{len(bad)} of {len(later)} later impacts miss the servo first impacts' tolerance of their loss "
                   f"band under {name} (or have none): the must-show does not hold for them ("
                   f"{'; '.join(why)}). They are: {cases}.")


def _whose(x: LaterImpact) -> str:
    """Which share makes a miss: the model's (at the simulated state) or the prediction's (state predicted)."""
    if abs(x.model_error) >= abs(x.prediction_error):
        return f"the model's share {pct(x.model_error)}"
    return f"the prediction's share {pct(x.prediction_error)}, the model's {pct(x.model_error)}"


def comparison(by_model: dict[str, list[LaterImpact]], first: list[FirstImpact]) -> str:
    """One sentence: the must-show under each model side by side (within the band's tolerance, within
    2 %, the 95th percentile of |error|)."""
    parts = []
    for m, later in by_model.items():
        within = sum(abs(x.error) <= tolerance(first, band=band_of(x.loss), model=m) for x in later)
        parts.append(f"{m}: {within} of {len(later)} within their band's tolerance under the same model, "
                     f"{sum(abs(x.error) <= 0.02 for x in later)} within 2 %, 95th percentile of |error| "
                     f"{abs_pct(distribution([x.error for x in later])['p95'])}")
    bands = [b for b in zip(LOSS_BANDS[:-1], LOSS_BANDS[1:])
             if not math.isnan(tolerance(first, band=b, model="servo"))]
    tighter = [b for b in bands if tolerance(first, band=b, model="servo") < tolerance(first, band=b, model="locked")]
    return ("The policy's predicted energy after its later impacts against the simulated one, by the model it "
            "predicts with: " + "; ".join(parts) + f". The servo model's band tolerance is the tighter in "
            f"{len(tighter)} of {len(bands)} bands (a later impact is held to what the same model achieves on "
            "first impacts).")
