"""The schedule report's section on the impact-ahead prediction and the first impacts' tolerance
(:mod:`studies.impact_tolerance`), and its two tables as CSV."""

from __future__ import annotations

import csv
import dataclasses
import io
import math

from .impact_tolerance import (GRID_DEG, LOOKUP_STEP_DEG, LOSS_BANDS, MIN_CASES, PERCENTILE, FirstImpact,
                               LaterImpact, band_of, distribution, tolerance)


def csv_text(records: list[FirstImpact] | list[LaterImpact]) -> str:
    """The records as CSV: their fields, then ``loss`` and the errors."""
    if not records:
        return ""
    extra = ("loss", "error") + (("model_error", "prediction_error") if isinstance(records[0], LaterImpact) else ())
    names = [f.name for f in dataclasses.fields(records[0])] + list(extra)
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(names)
    for r in records:
        values = [getattr(r, n) for n in names]
        writer.writerow([f"{v:.6g}" if isinstance(v, float) else
                         (" ".join(f"{x:g}" for x in v) if isinstance(v, tuple) else v) for v in values])
    return buffer.getvalue()


def _pct(x: float) -> str:
    return "-" if math.isnan(x) else f"{100.0 * x:+.1f} %"


def _abs_pct(x: float) -> str:
    return "-" if math.isnan(x) else f"{100.0 * x:.1f} %"


def _row(name: str, errors: list[float]) -> str:
    d = distribution(errors)
    return f"| {name} | {d['n']} | {_pct(d['median'])} | {_abs_pct(d['p95'])} | {_pct(d['worst'])} |"


def _speeds(records: list[FirstImpact] | list[LaterImpact]) -> str:
    return ", ".join(f"{v:g}" for v in sorted({r.speed_m_s for r in records}))


def _band_name(band: tuple[float, float]) -> str:
    return f"{100 * band[0]:g}-{100 * band[1]:g} %"


def section(first: list[FirstImpact], later: list[LaterImpact], failed: int) -> list[str]:
    """Markdown lines: the distributions, the bands' tolerances, the verdict, the later impacts one by one."""
    servo = [f for f in first if f.joints == "servo"]
    rigid = [f for f in first if f.joints == "rigid"]
    p = f"{PERCENTILE:g}th percentile"
    lines = ["## Does the impact-ahead policy predict the impact it prepares?", "",
             "Error: the simulated energy after an impact (kinetic at the end of the compression, plus the potential "
             "energy gained and less the actuators' work over it) over T_a, less one. First impacts: coasting climbs "
             "over the configurations the schedules hold (each terrain's start, that of fixed, lookup and online, "
             f"a {GRID_DEG:g} deg grid around it, the lookup's configurations every {LOOKUP_STEP_DEG:g} deg each on a "
             f"slope of its angle), at {_speeds(first)} m/s, T_a of the simulated state. Later impacts: impact-ahead "
             f"coasting climbs at {_speeds(later)} m/s, every later impact it prepared and met, against its last "
             "predicted T_a; split into the model's share (T_a of the simulated state before the impact) and the "
             "prediction's (predicted over that T_a). Loss: 1 - T_a / T, the share the impact takes. With servo "
             "joints the error grows with the loss, so each later impact is judged against the first impacts of its "
             f"loss band (fewer than {MIN_CASES}: no tolerance).", "",
             "| impacts | n | median error | 95th pct of abs error | worst |", "|---|---|---|---|---|",
             _row("first, rigid joints", [f.error for f in rigid]), _row("first, servo joints", [f.error for f in servo])]
    for low, high in zip(LOSS_BANDS[:-1], LOSS_BANDS[1:]):
        lines.append(_row(f"first, servo joints, loss {_band_name((low, high))}",
                          [f.error for f in servo if low <= f.loss < high]))
    lines += [_row("later, servo: policy's prediction (the must-show)", [x.error for x in later]),
              _row("later, servo: model's share", [x.model_error for x in later]),
              _row("later, servo: prediction's share", [x.prediction_error for x in later]), ""]
    overall = tolerance(first)
    within_all = sum(abs(x.error) <= overall for x in later)
    judged = [(x, tolerance(first, band=band_of(x.loss))) for x in later]
    within_band = sum(abs(x.error) <= t for x, t in judged if not math.isnan(t))
    unjudged = sum(math.isnan(t) for _, t in judged)
    rigid_tol = tolerance(first, "rigid")
    lines += [f"- Tolerance of first impacts with servo joints ({p} of |error|): {_abs_pct(overall)} over all of them "
              f"(rigid joints: {_abs_pct(rigid_tol)}); by loss band: "
              + ", ".join(f"{_band_name(b)} {_abs_pct(tolerance(first, band=b))}"
                          for b in zip(LOSS_BANDS[:-1], LOSS_BANDS[1:])) + "."
              + (f" {failed} climbs failed and are left out." if failed else ""),
              f"- Later impacts within the servo first impacts' overall tolerance: {within_all} of {len(later)}; "
              f"within the tolerance of their loss band: {within_band} of {len(later) - unjudged}"
              + (f" ({unjudged} in a band without a tolerance)" if unjudged else "") + ".",
              f"- Within the rigid-jointed 2 %: {sum(abs(x.error) <= 0.02 for x in later)} of {len(later)}.",
              "- " + verdict(later, judged, rigid_tol), "",
              "| terrain | speed m/s | wheel | lead ms | loss | T predicted / simulated J | T_a predicted / of "
              "simulated state J | E after J | error | model's | prediction's | band tolerance |",
              "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for x, t in judged:
        lines.append(f"| {x.terrain} | {x.speed_m_s:g} | {x.wheel} | {1e3 * x.lead_s:.1f} | {100 * x.loss:.1f} % | "
                     f"{x.T_predicted_J:.3f} / {x.T_simulated_J:.3f} | {x.Ta_predicted_J:.3f} / {x.Ta_model_J:.3f} | "
                     f"{x.E_after_J:.3f} | {_pct(x.error)} | {_pct(x.model_error)} | {_pct(x.prediction_error)} | "
                     f"{_abs_pct(t)} |")
    return lines


def verdict(later: list[LaterImpact], judged: list[tuple[LaterImpact, float]], rigid_tol: float) -> str:
    """The must-show in one sentence, from the numbers."""
    if not later:
        return "No later impact was prepared and met: the must-show is not tested."
    bad = [x for x, t in judged if math.isnan(t) or abs(x.error) > t]
    share = max(abs(x.prediction_error) for x in later)
    text = (f"The prediction itself (the state the policy predicts against the one the simulation reaches) misses "
            f"T_a of the simulated state by at most {100 * share:.1f} %; ")
    if not bad:
        return text + ("every later impact's error lies within the servo first impacts' tolerance of its loss band: "
                       "the must-show holds, with that tolerance (not the rigid joints' "
                       f"{_abs_pct(rigid_tol)}).")
    model = [x.model_error for x in bad]
    return text + (f"{len(bad)} of {len(later)} later impacts miss the servo first impacts' tolerance of their loss "
                   "band (or have none): the must-show does not hold for them. Their model's share (T_a of the "
                   f"simulated state against the energy after) is {_pct(min(model))} to {_pct(max(model))}: "
                   "later impacts with servo joints depart from the locked-joint T_a more than first impacts "
                   "taking the same share.")
