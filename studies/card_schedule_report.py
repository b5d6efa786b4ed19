"""The card schedule study's table and reading (:mod:`studies.card_schedule_study`).

The reading compares each moving schedule with the fixed one in every condition (terrain,
speed), states the online schedule's measured re-planning rate and its late re-plans, and
the largest energy-bookkeeping residual of all runs over the launch's kinetic energy.
"""

from __future__ import annotations

import csv
import io

COLUMNS = ("terrain", "speed_m_s", "schedule", "rate_hz", "status", "T_before_J", "E_after_J", "Ta_J",
           "height_gain_m", "U_g_J", "W_servo_run_J", "setpoint_travel_deg", "max_relative_angle_deg", "replans",
           "late", "failures", "wall_mean_ms", "wall_max_ms", "energy_closure_J", "T0_J", "closure_fraction",
           "duration_s", "wall_s")
#: Below these differences from the fixed schedule (height, m; servo work, J) a schedule made no difference.
SAME_HEIGHT_M = 1e-4
SAME_WORK_J = 1e-3


def csv_text(table: list[dict[str, object]]) -> str:
    """The rows as CSV (:data:`COLUMNS`)."""
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=COLUMNS, lineterminator="\n")
    writer.writeheader()
    for row in table:
        writer.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in row.items()})
    return buffer.getvalue()


def report(table: list[dict[str, object]], timing: dict[str, object], robot: str) -> str:
    """Markdown: the conditions, the table, then the reading (:func:`reading`)."""
    lines = [f"# Set-point schedules during the climb: {robot} (3-D simulation)", "",
             "Servo joints: the card's locked joints under position servos (stiffness, back-EMF damping, torque "
             "limit, gearbox friction: the card's simulation parameters), their targets rate-limited by the servos' "
             "no-load speed; coasting (wheel spins free) at two approach speeds (m/s); every run from the 3-D "
             "optimum of T_a on the first slope. Height: rise of the centre of mass; W_servo: the servos' work "
             "over the whole run; travel: the set-points' summed motion; rel. angle: the largest terrain angle "
             "under the front wheels relative to the rear ones a re-plan saw; wall: per re-plan, on this machine; "
             "closure: the bookkeeping's largest residual (servo and contact work included) over the launch's "
             "kinetic energy T0.", "",
             "| terrain | speed | schedule | rate Hz | status | E_after J | T_a J | height m | W_servo J | travel deg "
             "| rel. angle deg | re-plans | late | wall mean/max ms | closure |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in table:
        if "T0_J" not in r:
            lines.append(f"| {r['terrain']} | {r['speed_m_s']:g} | {r['schedule']} | {r['rate_hz']:g} | "
                         f"{r['status']} | | | | | | | | | | |")
            continue
        lines.append(f"| {r['terrain']} | {r['speed_m_s']:g} | {r['schedule']} | {r['rate_hz']:g} | {r['status']} "
                     f"| {r['E_after_J']:.4f} | {r['Ta_J']:.4f} | {r['height_gain_m']:.4f} | {r['W_servo_run_J']:.4f} "
                     f"| {r['setpoint_travel_deg']:.2f} | {r['max_relative_angle_deg']:.1f} | {r['replans']} "
                     f"| {r['late']} | {r['wall_mean_ms']:.2f}/{r['wall_max_ms']:.2f} | {r['closure_fraction']:.2e} |")
    return "\n".join(lines + ["", "## Reading", "", *reading(table, timing)]) + "\n"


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
    if "rate_hz" in timing:
        walls = [1e3 * w for w in timing["walls_s"]]
        late = sum(int(r["late"]) for r in done if r["schedule"] == "online")
        replans = sum(int(r["replans"]) for r in done if r["schedule"] == "online")
        out.append(f"- **online rate**: {len(walls)} warm 3-D re-optimisations timed before the runs took "
                   f"{min(walls):.1f}-{max(walls):.1f} ms (mean {sum(walls) / len(walls):.1f} ms), so the online "
                   f"schedule re-plans at {timing['rate_hz']:g} Hz, the highest of the rates tried whose period "
                   f"exceeds the slowest; the planar schedule's 100 Hz is "
                   f"{'within' if timing['rate_hz'] >= 100.0 else 'beyond'} the 3-D optimiser's reach. In the runs "
                   f"{late} of {replans} re-plans were late (set-point dropped, the previous held).")
    out.append(f"- **lookup table**: {timing['table_s']:.1f} s to build (3-D optima at each table angle).")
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

