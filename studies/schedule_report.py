"""The schedule study's table, reading and figures (:mod:`studies.schedule_study`).

The reading compares, in every condition (terrain, drive, speed, objective), each moving
schedule with the fixed one of the same objective; then counts, per schedule and
objective, where it raised or lowered the height and by how much; then the re-plans'
timing and the largest energy-bookkeeping residual of all runs.
"""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path
from typing import Sequence

import numpy as np

from .infra.atomic import write_with

#: Below these differences from the fixed schedule (height, m; servo work, J) a schedule made no difference.
SAME_HEIGHT_M = 1e-4
SAME_WORK_J = 1e-3
#: A height difference counts as a gain or a loss beyond this, m.
MATTERS_M = 1e-3
COLUMNS = ("terrain", "drive", "speed_m_s", "objective", "schedule", "status", "outcome", "height_gain_m", "U_g_J",
           "W_c_J", "W_servo_J", "W_servo_run_J", "T_before_J", "crossed", "max_relative_angle_deg",
           "setpoint_travel_deg", "replans", "late", "wall_mean_ms", "wall_max_ms", "predictions", "impacts_checked",
           "prediction_error_max", "energy_closure_J",
           "energy_scale_J", "closure_fraction", "wall_s")
MOVING = ("lookup", "online", "impact-ahead")


def csv_text(table: list[dict[str, object]], columns: Sequence[str] | None = None) -> str:
    """The rows as CSV (``columns``, default :data:`COLUMNS`), floats to six significant digits."""
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=COLUMNS if columns is None else columns, lineterminator="\n")
    writer.writeheader()
    for row in table:
        writer.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in row.items()})
    return buffer.getvalue()


def _speed(r: dict[str, object]) -> str:
    return "protocol" if r["speed_m_s"] is None else f"{r['speed_m_s']:g}"


def _case(r: dict[str, object]) -> str:
    return f"{r['terrain']}, {r['drive']} {_speed(r)}, {r['objective']}"


def report(table: list[dict[str, object]]) -> str:
    """Markdown: the table, then the reading (:func:`reading`)."""
    lines = ["# Set-point schedules during the climb", "",
             "Servo joints (HerkuleX-class), re-planned at 100 Hz; coasting at two approach speeds (m/s) and driven "
             "by the thesis's protocol (speed: the protocol's). Objective: ta (the impact's T_a) or climb (the "
             "predicted driven-climb energy; driven runs only, no impact-ahead variant). Height: rise of the centre "
             "of mass; W_c and W_servo from the end of compression to the highest point, W_servo run over the whole "
             "run; travel: the set-points' summed motion; crossed: the rear wheels reached the plateau's or step's "
             "top, the arc's end, or the corner between the slopes; wall: per re-plan, on this machine; closure: "
             "the bookkeeping's largest residual (drive, servo and contact work included) over the launch's kinetic "
             "energy (coasting) or the largest kinetic energy of the run (driven, from rest).", "",
             "| terrain | drive | speed | objective | schedule | height m | W_c J | W_servo run J | crossed "
             "| travel deg | late / re-plans | wall mean / max ms | closure |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in table:
        head = f"| {r['terrain']} | {r['drive']} | {_speed(r)} | {r['objective']} | {r['schedule']} |"
        if not str(r["status"]).startswith("ok"):
            lines.append(f"{head} {r['status']} ||||||||")
            continue
        lines.append(f"{head} {r['height_gain_m']:.4f} | {r['W_c_J']:.3f} | {r['W_servo_run_J']:.3f} | "
                     f"{'yes' if r['crossed'] else 'no'} | {r['setpoint_travel_deg']:.1f} | {r['late']} / "
                     f"{r['replans']} | {r['wall_mean_ms']:.2f} / {r['wall_max_ms']:.2f} | "
                     f"{100.0 * float(r['closure_fraction']):.2f} % |")
    return "\n".join(lines + ["", "## What the numbers say", "", *summary(table), "", "## Run by run", "",
                              *reading(table)]) + "\n"


def _cases(ok: list[dict[str, object]]) -> dict[tuple, dict[str, dict[str, object]]]:
    cases: dict[tuple, dict[str, dict[str, object]]] = {}
    for r in ok:
        cases.setdefault((r["terrain"], r["drive"], r["speed_m_s"], r["objective"]), {})[str(r["schedule"])] = r
    return cases


def reading(table: list[dict[str, object]]) -> list[str]:
    """Per condition, each moving schedule against the fixed one, in words."""
    ok = [r for r in table if str(r["status"]).startswith("ok")]
    out = []
    for case in _cases(ok).values():
        fixed = case.get("fixed")
        if fixed is None:
            continue
        for name in MOVING:
            r = case.get(name)
            if r is None:
                continue
            d_h = r["height_gain_m"] - fixed["height_gain_m"]
            d_u, d_w = r["U_g_J"] - fixed["U_g_J"], r["W_servo_run_J"] - fixed["W_servo_run_J"]
            if abs(d_h) < SAME_HEIGHT_M and abs(d_w) < SAME_WORK_J:
                out.append(f"- {_case(r)}, {name}: no difference from fixed (set-points moved "
                           f"{r['setpoint_travel_deg']:.2g} deg in all; heights {r['height_gain_m']:.4f} and "
                           f"{fixed['height_gain_m']:.4f} m).")
                continue
            # Servo work beyond the potential energy gained: the height was bought, not kept from the impact.
            paid = "less than" if d_w >= d_u else "more than"
            out.append(f"- {_case(r)}, {name}: {d_h:+.4f} m against fixed "
                       f"({'crossed' if r['crossed'] else 'did not cross'}; fixed "
                       f"{'crossed' if fixed['crossed'] else 'did not'}); U_g {d_u:+.3f} J for {d_w:+.3f} J more "
                       f"servo work over the run: the potential energy gained is {paid} the servos' extra work.")
    return out


def summary(table: list[dict[str, object]]) -> list[str]:
    """Per schedule and objective: where the height rose or fell against fixed, by how much; the
    crossings gained and lost; the re-plans' timing; the largest bookkeeping residual."""
    ok = [r for r in table if str(r["status"]).startswith("ok")]
    failed = [r for r in table if not str(r["status"]).startswith("ok")]
    out = []
    cases = _cases(ok)
    for objective in sorted({str(r["objective"]) for r in ok}, reverse=True):
        for name in MOVING:
            pairs = [(c[name], c["fixed"]) for k, c in cases.items()
                     if k[3] == objective and name in c and "fixed" in c]
            if not pairs:
                continue
            d = [(r["height_gain_m"] - f["height_gain_m"], r, f) for r, f in pairs]
            up = [x for x in d if x[0] > MATTERS_M]
            down = [x for x in d if x[0] < -MATTERS_M]
            gained = sum(1 for _, r, f in d if r["crossed"] and not f["crossed"])
            lost = sum(1 for _, r, f in d if f["crossed"] and not r["crossed"])
            text = (f"- {name} ({objective}): higher than fixed in {len(up)} of {len(d)} runs, lower in {len(down)}, "
                    f"within {MATTERS_M * 1e3:g} mm in {len(d) - len(up) - len(down)}; crossed where fixed did not "
                    f"in {gained}, failed to cross where fixed crossed in {lost}.")
            if up:
                best = max(up, key=lambda x: x[0])
                text += f" Largest gain {best[0] * 1e3:+.1f} mm ({_case(best[1])})."
            if down:
                worst = min(down, key=lambda x: x[0])
                text += f" Largest loss {worst[0] * 1e3:+.1f} mm ({_case(worst[1])})."
            out.append(text)
    for name in ("online", "impact-ahead"):
        runs = [r for r in ok if r["schedule"] == name]
        n = sum(int(r["replans"]) for r in runs)
        if n:
            late = sum(int(r["late"]) for r in runs)
            mean = sum(float(r["wall_mean_ms"]) * int(r["replans"]) for r in runs) / n
            worst = max(float(r["wall_max_ms"]) for r in runs)
            out.append(f"- {name} at 100 Hz on one core: {late} of {n} re-plans late (over 10 ms; their set-points "
                       f"dropped, the previous held), {mean:.2f} ms per re-plan on average, {worst:.2f} ms at worst "
                       "(wall times of this machine, shared with other work).")
    checked = [r for r in ok if int(r.get("impacts_checked") or 0)]
    if checked:
        errors = [float(r["prediction_error_max"]) for r in checked]
        within = sum(abs(e) <= 0.02 for e in errors)
        out.append(f"- impact-ahead's last predicted energy after the impact it prepared (the servo model: joints "
                   f"free over the impulse with their rotors and gear friction) against the simulated one "
                   f"(coasting runs, corrected for the potential energy gained and the actuators' work, the largest "
                   f"miss of each run): {len(checked)} runs, {min(errors) * 100:+.1f} % to {max(errors) * 100:+.1f} %, "
                   f"within 2 % in {within} (impact by impact, against the servo first impacts' tolerance: the last "
                   "section).")
    if ok:
        worst = max(ok, key=lambda r: abs(float(r["closure_fraction"])))
        over = sum(abs(float(r["closure_fraction"])) > 0.01 for r in ok)
        out.append(f"- Energy bookkeeping (drive, servo and contact work included): largest residual "
                   f"{100.0 * abs(float(worst['closure_fraction'])):.3f} % of the run's energy scale "
                   f"({_case(worst)}, {worst['schedule']}); {over} of the runs over 1 %.")
    if failed:
        out.append(f"- {len(failed)} runs failed (their rows say why).")
    return out


def figure(climbs: dict[str, tuple[object, object]], path: Path, title: str) -> None:
    """Set-points, T_a / T of the set-point held and the height against time, one line set per schedule.

    T_a / T is the first-impact model's (the front wheels meeting a slope at the terrain angle
    under them relative to the rear ones) for the set-point held: what lookup and online
    maximise. The impact-ahead schedule's own predictions of its next impact are the dots.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from admissible_energy.dynamics.errors import AdmissibleError
    from admissible_energy.dynamics.indicators import evaluate
    from admissible_energy.dynamics.platform import load_platform

    platform = load_platform()
    fig, axes = plt.subplots(3, 1, figsize=(7.5, 8.5), sharex=True)
    styles = dict(zip(("fixed", "lookup", "online", "impact-ahead"), ("-", "--", ":", "-.")))
    colours = dict(zip(("fixed", "lookup", "online", "impact-ahead"), ("C0", "C1", "C2", "C3")))
    for name, (climb, scheduler) in climbs.items():
        log, rec = climb.schedule, climb.recording
        for j, joint in enumerate(("RE", "RS", "FS", "FE")):
            axes[0].plot(log.t_s, np.degrees(log.applied_rad[:, j]), color=f"C{j + 4}", linestyle=styles[name],
                         label=f"{joint}" if name == "fixed" else None)
        every = max(1, len(log.t_s) // 60)
        t, share = [], []
        for k in range(0, len(log.t_s), every):
            angle = min(max(float(log.relative_angle_rad[k]), math.radians(2.0)), math.radians(80.0))
            try:
                ind = evaluate(platform, log.applied_rad[k], angle)
            except AdmissibleError:
                continue
            t.append(log.t_s[k])
            share.append(ind.Ta / ind.T)
        axes[1].plot(t, share, color=colours[name], linestyle=styles[name], label=name)
        predictions = getattr(scheduler, "predictions", [])
        if predictions:
            axes[1].plot([p.t_s for p in predictions], [p.Ta_J / p.T_J for p in predictions], ".",
                         color=colours[name], label=f"{name}: next impact predicted")
        axes[2].plot(rec.t, rec.com[:, 2] - rec.com[0, 2], color=colours[name], linestyle=styles[name], label=name)
    axes[0].set_title(title)
    axes[0].set_ylabel("servo set-point, deg")
    axes[1].set_ylabel("T_a / T")
    axes[2].set_ylabel("centre of mass rise, m")
    axes[2].set_xlabel("time, s")
    axes[0].legend(fontsize=7, ncol=4, title="joints (line style: schedule)", title_fontsize=7)
    axes[1].legend(fontsize=7)
    axes[2].legend(fontsize=7)
    fig.tight_layout()
    write_with(path, lambda tmp: fig.savefig(tmp, dpi=110, format="png"))
    plt.close(fig)
