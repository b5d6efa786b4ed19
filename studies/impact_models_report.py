"""The report of :mod:`studies.impact_models`: error distributions of each joint model, by loss band, and
the verdict, as Markdown (``results/scheduling/impact_models.md``)."""

from __future__ import annotations

import csv
import math
from pathlib import Path

from admissible_energy.dynamics.joint_impact import JOINT_MODELS

from .impact_models import ModelCase
from .impact_tolerance import LOSS_BANDS, distribution
from .impact_tolerance_report import abs_pct, band_name, pct
from .validation.analysis import ENERGY_TOLERANCE

#: What each model is, in the report's words.
MODEL_TEXT = {"locked": "T_a, joints locked (the study's)", "free": "joints free",
              "free-rotor": "joints free, with the servos' rotors"}


def study_rows(path: Path | None) -> list[dict[str, str]]:
    """The rows of one of the study's tables (``first_impacts.csv``, ``later_impacts.csv``); none without it."""
    if path is None or not path.is_file():
        return []
    with path.open(encoding="utf-8") as handle:
        return list(csv.DictReader(handle))


def rigid_cases(rows: list[dict[str, str]]) -> list[tuple[float, float]]:
    """``(loss, error)`` of the study's rigid-jointed first impacts (T_a locked)."""
    return [(float(r["loss"]), float(r["error"])) for r in rows if r["joints"] == "rigid"]


def reproduction(cases: list[ModelCase], first_rows: list[dict[str, str]],
                 later_rows: list[dict[str, str]]) -> float:
    """Largest relative difference between the energies after impact simulated here and the study's tables'
    (the same impacts: first ones in order, later ones by terrain, speed and wheel); ``nan`` if the tables do
    not hold the same impacts."""
    ours = {"first": [c.E_after_J for c in cases if c.impact == "first"],
            "later": [e for *_, e in sorted((c.terrain, c.speed_m_s, c.source, c.E_after_J)
                                            for c in cases if c.impact == "later")]}
    theirs = {"first": [float(r["E_after_J"]) for r in first_rows if r["joints"] == "servo"],
              # The later impacts here are the policy's predicting with the locked model (the study's rows of both).
              "later": [e for *_, e in sorted((r["terrain"], float(r["speed_m_s"]), r["wheel"], float(r["E_after_J"]))
                                              for r in later_rows if r.get("model", "locked") == "locked")]}
    if any(len(ours[k]) != len(theirs[k]) or not theirs[k] for k in ours):
        return math.nan
    return max(abs(a / b - 1.0) for k in ours for a, b in zip(ours[k], theirs[k]))


def paired(cases: list[ModelCase], first_rows: list[dict[str, str]]) -> list[tuple[ModelCase, float]]:
    """Each servo first impact with the rigid-jointed error of the same configuration, terrain and speed
    (the study's table holds each rigid row just before its servo row); none if the rows do not pair up."""
    rows = first_rows
    pairs = [(rows[i], rows[i + 1]) for i in range(0, len(rows) - 1, 2)]
    first = [c for c in cases if c.impact == "first"]
    ok = len(pairs) == len(first) and all(
        r["joints"] == "rigid" and s["joints"] == "servo" and r["q_deg"] == s["q_deg"] and r["terrain"] == c.terrain
        and float(r["speed_m_s"]) == c.speed_m_s for (r, s), c in zip(pairs, first))
    return [(c, float(r["error"])) for (r, _), c in zip(pairs, first)] if ok else []


def _row(name: str, errors: list[float]) -> str:
    d = distribution(errors)
    return f"| {name} | {d['n']} | {pct(d['median'])} | {abs_pct(d['p95'])} | {pct(d['worst'])} |"


def _bands() -> list[tuple[float, float]]:
    return list(zip(LOSS_BANDS[:-1], LOSS_BANDS[1:]))


def table(cases: list[ModelCase], rigid: list[tuple[float, float]]) -> list[str]:
    """The distributions: rigid reference, then each impact set and model, overall and by loss band."""
    lines = ["| impacts, model | n | median error | 95th pct of abs error | worst |", "|---|---|---|---|---|"]
    if rigid:
        lines.append(_row("**first, rigid joints: T_a (the study's reference)**", [e for _, e in rigid]))
        for low, high in _bands():
            band = [e for loss, e in rigid if low <= loss < high]
            if band:
                lines.append(_row(f"first, rigid, loss {band_name((low, high))}", band))
    for impact in ("first", "later"):
        chosen = [c for c in cases if c.impact == impact]
        for model in JOINT_MODELS:
            lines.append(_row(f"**{impact}, servo: {MODEL_TEXT[model]}**", [c.error(model) for c in chosen]))
            for low, high in _bands():
                band = [c.error(model) for c in chosen if low <= c.loss < high]
                if band:
                    lines.append(_row(f"{impact}, {model}, loss {band_name((low, high))}", band))
    return lines


def _p95(errors: list[float]) -> float:
    return distribution(errors)["p95"]


def best_model(cases: list[ModelCase]) -> str:
    """The joint model with the smallest 95th percentile of |error| over ``cases``."""
    p95 = {m: _p95([c.error(m) for c in cases]) for m in JOINT_MODELS}
    return min(p95, key=lambda m: p95[m] if not math.isnan(p95[m]) else math.inf)


def band_verdicts(cases: list[ModelCase], rigid: list[tuple[float, float]], model: str) -> list[tuple[str, float, float]]:
    """``(band name, model's p95, rigid p95)`` of the first impacts in every loss band holding both."""
    out = []
    for low, high in _bands():
        ours = [c.error(model) for c in cases if c.impact == "first" and low <= c.loss < high]
        ref = [e for loss, e in rigid if low <= loss < high]
        if ours and ref:
            out.append((band_name((low, high)), _p95(ours), _p95(ref)))
    return out


def plain_statement(cases: list[ModelCase], rigid: list[tuple[float, float]], model: str,
                    pairs: list[tuple[ModelCase, float]]) -> str:
    """One sentence: up to which loss ``model`` predicts every band within the validation's tolerance, and
    where it does not (the terrains of the impacts it misses by more, and the rigid joints' miss there)."""
    bands = band_verdicts(cases, rigid, model)
    good = []
    for b in bands:
        if b[1] > ENERGY_TOLERANCE:
            break
        good.append(b)
    missed = [c for c in cases if abs(c.error(model)) > ENERGY_TOLERANCE]
    text = f"In plain words: {MODEL_TEXT[model]} predicts the servo-jointed impacts"
    if good:
        high = good[-1][0].split("-")[1]
        locked = _p95([c.error("locked") for c in cases if c.impact == "first" and c.loss < float(high[:-2]) / 100])
        text += (f" taking up to {high} of the kinetic energy within {abs_pct(ENERGY_TOLERANCE)} (95th percentile "
                 f"{abs_pct(max(b[1] for b in good))}; the locked T_a: {abs_pct(locked)})")
    else:
        text += f" in no loss band within {abs_pct(ENERGY_TOLERANCE)}"
    if not missed:
        return text + "; every impact within it."
    worst = max(missed, key=lambda c: abs(c.error(model)))
    terrains = sorted({c.terrain for c in missed})
    return (text + f"; {len(missed)} of {len(cases)} impacts miss by more (worst {pct(worst.error(model))}, "
            f"{worst.impact} impact on {worst.terrain} at {worst.speed_m_s:g} m/s), on " + ", ".join(terrains)
            + rigid_there(missed, pairs) + ".")


def rigid_there(missed: list[ModelCase], pairs: list[tuple[ModelCase, float]]) -> str:
    """``"; rigid joints miss T_a of the same first impacts by ..."``, or nothing without pairs."""
    same = [e for c, e in pairs if any(c is m for m in missed)]
    if not same:
        return ""
    return (f"; rigid joints miss T_a on the same first impacts by {pct(min(same))} to {pct(max(same))}: "
            "part of the miss is the contact's own, not the joints'")


def verdict(cases: list[ModelCase], rigid: list[tuple[float, float]],
            pairs: list[tuple[ModelCase, float]]) -> list[str]:
    """Which model predicts the servo impacts and how well, from the numbers: the best model's 95th
    percentile against the rigid-jointed T_a's, overall, by loss band and case by case."""
    model = best_model(cases)
    name = MODEL_TEXT[model]
    tol = _p95([e for _, e in rigid]) if rigid else math.nan
    lines = []
    for impact in ("first", "later"):
        chosen = [c for c in cases if c.impact == impact]
        lines.append(f"- {impact.capitalize()} impacts ({len(chosen)}), 95th percentile of |error|: "
                     + ", ".join(f"{MODEL_TEXT[m]} {abs_pct(_p95([c.error(m) for c in chosen]))}"
                                 for m in JOINT_MODELS) + ".")
    bands = band_verdicts(cases, rigid, model)
    above = [b for b in bands if b[1] > b[2]]
    lines.append(f"- The model that predicts the servo impacts is **{name}** (`{model}`): 95th percentile "
                 f"{abs_pct(_p95([c.error(model) for c in cases]))} of |error| over all {len(cases)}, against "
                 f"{abs_pct(_p95([c.error('locked') for c in cases]))} for the locked T_a; rigid joints against "
                 f"T_a: {abs_pct(tol)}.")
    if bands:
        lines.append("- By loss band (first impacts, this model's 95th percentile / rigid joints' against T_a): "
                     + "; ".join(f"{b} {abs_pct(ours)} / {abs_pct(ref)}" for b, ours, ref in bands) + ". "
                     + ("Within the rigid-jointed tolerance in every band." if not above else
                        "Within the rigid-jointed tolerance in " + (", ".join(b for b, o, r in bands if o <= r) or "no band")
                        + "; above it in " + ", ".join(b for b, _, _ in above) + "."))
    for impact in ("first", "later"):
        chosen = [c for c in cases if c.impact == impact]
        lines.append(f"- {impact.capitalize()} impacts within the rigid-jointed validation's "
                     f"{abs_pct(ENERGY_TOLERANCE)} (its impact check): "
                     + ", ".join(f"{MODEL_TEXT[m]} {sum(abs(c.error(m)) <= ENERGY_TOLERANCE for c in chosen)}"
                                 for m in JOINT_MODELS) + f" of {len(chosen)}.")
    if bands:
        inside = [b for b, ours, _ in bands if ours <= ENERGY_TOLERANCE]
        lines.append(f"- Loss bands whose first impacts this model predicts within {abs_pct(ENERGY_TOLERANCE)} "
                     f"(95th percentile): {', '.join(inside) or 'none'}"
                     + (f"; not: {', '.join(b for b, ours, _ in bands if ours > ENERGY_TOLERANCE)}."
                        if len(inside) < len(bands) else "."))
    if pairs:
        diff = [c.error(model) - e for c, e in pairs]
        d = distribution(diff)
        lines.append(f"- Case by case (first impacts: this model's error with servo joints less T_a's with rigid "
                     f"joints, same configuration, terrain and speed): median {pct(d['median'])}, 95th percentile "
                     f"{abs_pct(d['p95'])}, worst {pct(d['worst'])}: what the joint model leaves over the "
                     "contact's own miss.")
    lines.append("- " + plain_statement(cases, rigid, model, pairs))
    later = [c.error(model) for c in cases if c.impact == "later"]
    if later and not math.isnan(tol):
        lines.append(f"- Later impacts within the rigid-jointed tolerance ({abs_pct(tol)}) with this model: "
                     f"{sum(abs(e) <= tol for e in later)} of {len(later)}; with the locked T_a: "
                     f"{sum(abs(c.error('locked')) <= tol for c in cases if c.impact == 'later')} of {len(later)}.")
    return lines


def report(cases: list[ModelCase], failed: int, physics: dict[str, float], folder: Path | None) -> str:
    """The Markdown report (see the module docstring); ``physics`` from
    :func:`studies.impact_models.physics_numbers`; the study's tables read from ``folder``, if given."""
    first_rows = study_rows(None if folder is None else folder / "first_impacts.csv")
    later_rows = study_rows(None if folder is None else folder / "later_impacts.csv")
    rigid = rigid_cases(first_rows)
    same = reproduction(cases, first_rows, later_rows)
    ratios = sorted(c.lock_impulse_ratio for c in cases)
    t_ms = 1e3 * physics["contact_time_s"]
    lines = ["# Which impact model predicts a servo-jointed impact?", "",
             "Generated by `python -m admissible_energy.studies.impact_models` (cases cached in "
             "`impact_models_cases.csv`). The schedule study's first and later impacts with servo joints "
             "(`first_impacts.csv`, `later_impacts.csv`: the same configurations, terrains and speeds) are "
             "simulated again, and the energy after each impact is predicted from the same simulated state by "
             "three joint models of `dynamics.joint_impact`: the joints locked over the impulse (T_a), free "
             "(passive hinges), and free carrying their servos' motor rotors reflected through the gearboxes "
             "(`servo.*_rotor_inertia_kg_m2`, the simulation's armature; two servos a joint in the lumped planar "
             "model). Error: simulated energy after the impact over the model's, less one. Loss: 1 - T_a / T of "
             "the locked model, the schedule study's bands."
             + ("" if math.isnan(same) else f" The energies after impact simulated here equal the study's tables' "
                f"to {same:.1g} (relative; the tables hold six digits).")
             + f" The locked model is the locked impact's post-impact energy, in which a joint already turning "
               "keeps its rate (later impacts: the servo joints move); the study's T_a, a projection, counts that "
               f"rate as lost: the two differ by at most {abs_pct(max(abs(c.locked_J / c.study_Ta_J - 1) for c in cases))}"
             " over these impacts.", "",
             "## What the parameters say, before any energy is compared", "",
             f"- A servo's spring carries {100 * physics['spring_share_shoulder']:.1f} % (shoulder) and "
             f"{100 * physics['spring_share_elbow']:.1f} % (elbow) of a lock's impulse over the contact time "
             f"({t_ms:g} ms, `contact.time_constant_s`; the compressions are shorter), with the rotor's inertia "
             "alone (1 - cos(w t), w = sqrt(k / I); a larger joint inertia gives less): over the impulse the "
             "spring is much softer than the contact, and the joint moves as a free one with its rotor.",
             f"- A servo exerts at most {1e3 * physics['servo_impulse_shoulder_Nms']:.1f} mN m s (shoulder) and "
             f"{1e3 * physics['servo_impulse_elbow_Nms']:.1f} mN m s (elbow) over that time (its stall torque, which "
             "clamps spring and back-EMF damping together, plus gear friction). The locked model's largest lock impulse per servo is "
             f"{ratios[0]:.3g} to {ratios[-1]:.3g} times that (median {ratios[len(ratios) // 2]:.2g}) over these "
             f"impacts: {'every lock' if ratios[0] > 1 else 'not every lock'} asks more than the servo can give.",
             "- So the physics calls for the joints free with their rotors (`free-rotor`); nothing of it is fitted "
             "to the energies below.", "",
             "## Errors", ""]
    lines += table(cases, rigid)
    lines += ["", f"95th percentile: of |error|. Rigid joints: the study's first impacts (`first_impacts.csv`)."
              + (f" {failed} climbs failed (a limb meeting the terrain) and are left out, as in the study." if failed
                 else ""), "", "## Verdict", ""]
    lines += verdict(cases, rigid, paired(cases, first_rows))
    lines += ["- The later impacts here are those of the impact-ahead policy predicting with the locked T_a. The "
              "policy now predicts servo-jointed impacts with this model (`servo`: joints free with their rotors) by "
              "default; the schedule study (`summary.md`, last section) judges both policies' later impacts against "
              "the first impacts' tolerance under the same model.", ""]
    return "\n".join(lines)
