"""The card schedule study's table and reading (:mod:`studies.card_schedule_study`).

The reading compares each moving schedule with the fixed one in every condition (terrain,
speed), states the online schedule's measured re-planning rate and its late re-plans, and
the largest energy-bookkeeping residual of all runs over the launch's kinetic energy.
"""

from __future__ import annotations

import math

from . import schedule_report

COLUMNS = ("terrain", "speed_m_s", "schedule", "rate_hz", "status", "T_before_J", "E_after_J", "Ta_J",
           "height_gain_m", "U_g_J", "W_servo_run_J", "setpoint_travel_deg", "max_relative_angle_deg", "replans",
           "late", "failures", "fallbacks", "wall_mean_ms", "wall_max_ms", "cpu_mean_ms", "cpu_max_ms",
           "energy_closure_J", "T0_J", "closure_fraction", "duration_s", "wall_s")
#: Below these differences from the fixed schedule (height, m; servo work, J) a schedule made no difference.
SAME_HEIGHT_M = 1e-4
SAME_WORK_J = 1e-3


def csv_text(table: list[dict[str, object]]) -> str:
    """The rows as CSV (:data:`COLUMNS`)."""
    return schedule_report.csv_text(table, COLUMNS)


def report(table: list[dict[str, object]], timing: dict[str, object], robot: str) -> str:
    """Markdown: the conditions, the table, then the reading (:func:`reading`)."""
    lines = [f"# Set-point schedules during the climb: {robot} (3-D simulation)", "",
             "Servo joints: the card's locked joints under position servos (stiffness, back-EMF damping, torque "
             "limit, gearbox friction: the card's simulation parameters), their targets rate-limited by the servos' "
             "no-load speed; coasting (wheel spins free) at two approach speeds (m/s); every run from the 3-D "
             "optimum of T_a on the first slope. Height: rise of the centre of mass; W_servo: the servos' work "
             "over the whole run; travel: the set-points' summed motion; rel. angle: the largest terrain angle "
             "under the front wheels relative to the rear ones a re-plan saw; late: re-plans slower than their "
             "period (set-point dropped); fallbacks: online re-plans that ran the full 3-D optimiser (the warm "
             "re-plan failed or did not verify); wall: per re-plan, on this machine; "
             "closure: the bookkeeping's largest residual (servo and contact work included) over the launch's "
             "kinetic energy T0.", "",
             "| terrain | speed | schedule | rate Hz | status | E_after J | T_a J | height m | W_servo J | travel deg "
             "| rel. angle deg | re-plans | late | fallbacks | wall mean/max ms | closure |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in table:
        if "T0_J" not in r:
            lines.append(f"| {r['terrain']} | {r['speed_m_s']:g} | {r['schedule']} | {r['rate_hz']:g} | "
                         f"{r['status']} | | | | | | | | | | | |")
            continue
        lines.append(f"| {r['terrain']} | {r['speed_m_s']:g} | {r['schedule']} | {r['rate_hz']:g} | {r['status']} "
                     f"| {r['E_after_J']:.4f} | {r['Ta_J']:.4f} | {r['height_gain_m']:.4f} | {r['W_servo_run_J']:.4f} "
                     f"| {r['setpoint_travel_deg']:.2f} | {r['max_relative_angle_deg']:.1f} | {r['replans']} "
                     f"| {r['late']} | {r['fallbacks']} | {r['wall_mean_ms']:.2f}/{r['wall_max_ms']:.2f} "
                     f"| {r['closure_fraction']:.2e} |")
    return "\n".join(lines + ["", "## Reading", "", paragraph(table, timing), "", *reading(table, timing)]) + "\n"


def paragraph(table: list[dict[str, object]], timing: dict[str, object]) -> str:
    """The study in a few plain sentences, from the rows and the timing."""
    done = [r for r in table if "T0_J" in r]
    ok = sum(str(r["status"]).startswith("ok") for r in table)
    fixed = {(r["terrain"], r["speed_m_s"]): r for r in done if r["schedule"] == "fixed"}
    moving = [r for r in done if r["schedule"] != "fixed" and (r["terrain"], r["speed_m_s"]) in fixed]
    differ = [r for r in moving
              if abs(r["height_gain_m"] - fixed[(r["terrain"], r["speed_m_s"])]["height_gain_m"]) >= SAME_HEIGHT_M
              or abs(r["W_servo_run_J"] - fixed[(r["terrain"], r["speed_m_s"])]["W_servo_run_J"]) >= SAME_WORK_J]
    text = (f"{ok} of {len(table)} climbs ran to their end. "
            + (f"{len(differ)} of the {len(moving)} scheduled climbs differ from the fixed one in height or servo "
               "work. " if differ else f"None of the {len(moving)} scheduled climbs differs from the fixed one in "
               "height or servo work: a schedule can only gain where the optimum moves with the terrain angle, and "
               "here it does not. " if moving else ""))
    online = [r for r in done if r["schedule"] == "online"]
    if "rate_hz" in timing and online:
        text += online_sentence(online, float(timing["rate_hz"]), float(timing.get("load", 0.0))) + " "
    if done:
        text += (f"The energy books close within {max(r['closure_fraction'] for r in done):.2%} of the launch's "
                 "kinetic energy in every run.")
    return text


def reading(table: list[dict[str, object]], timing: dict[str, object]) -> list[str]:
    """Plain sentences computed from the rows and the timing."""
    done = [r for r in table if "T0_J" in r]
    out = []
    fixed = {(r["terrain"], r["speed_m_s"]): r for r in done if r["schedule"] == "fixed"}
    for name in ("lookup", "online"):
        mine = [r for r in done if r["schedule"] == name and (r["terrain"], r["speed_m_s"]) in fixed]
        if not mine:
            continue
        dh = [r["height_gain_m"] - fixed[(r["terrain"], r["speed_m_s"])]["height_gain_m"] for r in mine]
        dw = [r["W_servo_run_J"] - fixed[(r["terrain"], r["speed_m_s"])]["W_servo_run_J"] for r in mine]
        travel = max(r["setpoint_travel_deg"] for r in mine)
        same = all(abs(h) < SAME_HEIGHT_M for h in dh) and all(abs(w) < SAME_WORK_J for w in dw)
        verdict = ("made no difference to the climb" if same else
                   f"changed the height by {min(dh):+.4f} to {max(dh):+.4f} m and the servos' work by "
                   f"{min(dw):+.4f} to {max(dw):+.4f} J")
        out.append(f"- **{name}** against fixed, over {len(mine)} conditions: {verdict} (largest set-point travel "
                   f"{travel:.2f} deg).")
    if "sweep" in timing:
        out.append(sweep_sentence(timing["sweep"]))
    out.append(f"- **lookup table**: {timing['table_s']:.1f} s to build (3-D optima at each table angle). "
               + optima_sentence(timing))
    if done:
        worst = max(done, key=lambda r: r["closure_fraction"])
        out.append(f"- **energy bookkeeping**: the largest residual is {worst['energy_closure_J']:.3g} J, "
                   f"{worst['closure_fraction']:.2%} of T0 ({worst['terrain']}, {worst['speed_m_s']:g} m/s, "
                   f"{worst['schedule']}); every run is held to 1 %.")
    failed = [r for r in table if not str(r["status"]).startswith("ok")]
    if failed:
        out.append(f"- **not ok**: {len(failed)} runs: " + "; ".join(
            f"{r['terrain']} {r['speed_m_s']:g} m/s {r['schedule']}: {r['status']}" for r in failed))
    return out


def online_sentence(online: list[dict[str, object]], rate_hz: float, load: float = 0.0) -> str:
    """The online schedule's rate and what its re-plans took in the runs (wall and processor
    time, late ones, fallbacks to the full optimiser), and the machine's ``load`` per
    processor (stated where above 0.5: its other processes delay the re-plans)."""
    n = sum(int(r["replans"]) for r in online)
    late = sum(int(r["late"]) for r in online)
    fallbacks = sum(int(r["fallbacks"] or 0) for r in online)
    mean = sum(float(r["wall_mean_ms"]) * int(r["replans"]) for r in online) / max(n, 1)
    worst = max(float(r["wall_max_ms"]) for r in online)
    cpu = [r for r in online if r.get("cpu_mean_ms") not in ("", None)]
    cpu_text = (f" (processor time {sum(float(r['cpu_mean_ms']) * int(r['replans']) for r in cpu) / max(n, 1):.2f} "
                f"ms mean, {max(float(r['cpu_max_ms']) for r in cpu):.2f} ms at worst)" if cpu else "")
    period = 1e3 / rate_hz
    verdict = (f"so {rate_hz:g} Hz held in every run" if late == 0 else
               f"so {rate_hz:g} Hz did not hold throughout: {late} re-plans overran the {period:g} ms period (their "
               "set-points dropped, the previous held)")
    busy = (f" The machine was shared (its load reached {load:.1f} per processor): a re-plan's wall time also "
            "holds any wait for a processor." if load > 0.5 else "")
    return (f"The online schedule re-plans at {rate_hz:g} Hz (a {period:g} ms period) with the warm 3-D re-plan: "
            f"over the {n} re-plans of the runs its wall time was {mean:.2f} ms on average and {worst:.2f} ms at "
            f"worst{cpu_text}, {late} late and {fallbacks} falling back to the full optimiser, {verdict}.{busy}")


def sweep_sentence(sweep: dict[str, list]) -> str:
    """The warm re-plans timed before the runs over the terrain angles' sweep."""
    walls = [1e3 * w for w in sweep["walls_s"]]
    cpu = [1e3 * c for c in sweep["cpu_s"]]
    warm = [w for i, w in enumerate(walls) if i not in sweep["fallback_at"]]
    kinds = sorted({reason.split(" (")[0].split(":")[0] for reason in sweep["fallbacks"]})
    at = ", ".join(f"{sweep['angles_deg'][i]:g}" for i in sweep["fallback_at"])
    fell = (f"; {len(sweep['fallback_at'])} fell back to the full optimiser (at {at} deg: {'; '.join(kinds)}), "
            f"taking up to {max(walls[i] for i in sweep['fallback_at']):.1f} ms" if sweep["fallback_at"] else
            "; none fell back to the full optimiser")
    return (f"- **online re-plans timed before the runs**: {len(walls)} in turn, at 2-50 deg in 1 deg steps: the "
            f"warm ones' wall time {sum(warm) / max(len(warm), 1):.2f} ms mean, {max(warm, default=0.0):.2f} ms at "
            f"worst (processor time of all {sum(cpu) / len(cpu):.2f} ms mean){fell}.")


def table_csv(timing: dict[str, object]) -> str:
    """The lookup table: each angle (deg) and the optimal servo joints there (deg)."""
    table, names = timing["table"], timing["names"]
    lines = [",".join(("angle_deg", *(f"{n}_deg" for n in names)))]
    for a, q in zip(table.angles_rad, table.q_rad):
        lines.append(",".join(f"{math.degrees(v):.6g}" for v in (a, *q)))
    return "\n".join(lines) + "\n"


def optima_sentence(timing: dict[str, object]) -> str:
    """Whether the optima change over the table, and where they sit against the joints' limits."""
    table, names, limits = timing["table"], timing["names"], timing["limits_rad"]
    span = [math.degrees(float(table.q_rad[:, j].max() - table.q_rad[:, j].min())) for j in range(len(names))]
    lo, hi = (math.degrees(float(a)) for a in (table.angles_rad[0], table.angles_rad[-1]))
    if max(span) > 1e-6:
        return (f"Over {lo:g}-{hi:g} deg the optima move by up to {max(span):.3g} deg ("
                + ", ".join(f"{n} {s:.3g}" for n, s in zip(names, span)) + ").")
    at = []
    for j, n in enumerate(names):
        v = float(table.q_rad[0, j])
        bound = limits.get(n)
        where = ("its upper limit" if bound and abs(v - bound[1]) < 1e-6 else
                 "its lower limit" if bound and abs(v - bound[0]) < 1e-6 else "inside its travel")
        at.append(f"{n} {math.degrees(v):.4g} deg ({where})")
    return (f"The optimum is the same at every table angle, {lo:g}-{hi:g} deg: " + ", ".join(at)
            + ". Every schedule therefore asks for the start's configuration throughout, and none can differ from "
              "the fixed one on these terrains.")
