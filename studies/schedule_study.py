"""Reconfiguring during the climb: fixed, lookup and online set-point schedules compared.

``admissible schedule-study --output DIR`` (or ``python -m
admissible_energy.studies.schedule_study --output DIR``) simulates coasting
climbs with servo joints on a slope-then-plateau and a concave arc at two approach
speeds, each with three schedules of the servo set-points
(:mod:`optim.schedulers`), all from the same start (the max-T_a configuration at the
angle of the first contact):

- *fixed*: that configuration throughout;
- *lookup*: max-T_a configurations at :data:`TABLE_ANGLES_DEG`, interpolated against the
  terrain angle under the front wheels relative to the rear ones;
- *online*: max-T_a re-optimised at every re-plan (100 Hz) from the current set-point,
  moving at most as far as the servos can before the next.

It writes ``summary.csv``, ``summary.md`` (height reached, W_c, servo work, crossed or
not, the online schedule's wall time per re-plan and late re-plans) and
``time_series.png`` (the arc at the higher speed: relative angle, set-points, height).
"""

from __future__ import annotations

import argparse
import csv
import io
import math
import sys
import time
from pathlib import Path

import numpy as np

from admissible_energy.dynamics.errors import AdmissibleError

#: Terrains: (label, kind, first slope angle deg or None, sizes).
TERRAINS = (("slope 20 deg then plateau 0.1 m", "plateau", 20.0, {"height_m": 0.1}),
            ("concave arc R 0.5 m to 60 deg", "arc", None, {"radius_m": 0.5, "end_angle_deg": 60.0}))
SPEEDS_M_S = (1.13, 2.5)
SCHEDULES = ("fixed", "lookup", "online")
TABLE_ANGLES_DEG = tuple(range(5, 75, 5))
RATE_HZ = 100.0
#: Below these differences from the fixed schedule (height, m; servo work, J) a schedule made no difference.
SAME_HEIGHT_M = 1e-4
SAME_WORK_J = 1e-3
COLUMNS = ("terrain", "speed_m_s", "schedule", "status", "outcome", "height_gain_m", "U_g_J", "W_c_J", "W_servo_J",
           "W_servo_run_J", "T_before_J", "crossed", "max_relative_angle_deg", "setpoint_travel_deg", "replans", "late",
           "wall_mean_ms", "wall_max_ms", "energy_closure_J", "closure_fraction", "wall_s")


def crossed(climb, kind: str, sizes: dict[str, float], radius_m: float) -> bool:
    """Whether the whole robot got over the rise: plateau, the rear wheels reached its top; arc, the
    rear wheels reached its end (their centre at the height of a wheel touching the arc's last point)."""
    wheels = climb.recording.wheels  # (n, 4, 3): rear pair, then front pair
    if kind == "plateau":
        return bool(np.max(np.min(wheels[:, :2, 2], axis=1)) >= sizes["height_m"] + radius_m - 1e-3)
    arc = next(p for p in climb.terrain.pieces if p.kind == "arc")
    top = arc.z1_m + radius_m * math.cos(math.radians(sizes["end_angle_deg"]))
    return bool(np.max(np.min(wheels[:, :2, 2], axis=1)) >= top - 1e-3)


def schedulers(platform, params, table, start: np.ndarray) -> dict[str, object]:
    """The three schedules of the study, from ``start`` (rad)."""
    from admissible_energy.optim.schedulers import FixedScheduler, OnlineScheduler

    online = OnlineScheduler(platform, start, params["servo.no_load_speed_rad_s"], RATE_HZ)
    online.warm_up(math.radians(TABLE_ANGLES_DEG[0]))
    return {"fixed": FixedScheduler(tuple(start)), "lookup": table, "online": online}


def rows() -> tuple[list[dict[str, object]], dict[str, object]]:
    """Every climb as a row of :data:`COLUMNS`, and the climbs kept for the figure (by schedule)."""
    from admissible_energy.dynamics.platform import load_platform
    from admissible_energy.dynamics.simulation.climb import simulate_climb
    from admissible_energy.dynamics.simulation.parameters import load_parameters
    from admissible_energy.dynamics.simulation.terrain_scene import contact_angle
    from admissible_energy.optim.schedulers import optimal_table

    platform, params = load_platform(), load_parameters()
    radius = platform.parameters["front.wheel.radius_m"]
    table = optimal_table(platform, np.radians(TABLE_ANGLES_DEG))
    out, kept = [], {}
    for label, kind, angle_deg, sizes in TERRAINS:
        angle = None if angle_deg is None else math.radians(angle_deg)
        first = contact_angle(kind, sizes, angle, radius)
        start = table.at(first)
        for speed in SPEEDS_M_S:
            for name, scheduler in schedulers(platform, params, table, start).items():
                row = {"terrain": label, "speed_m_s": speed, "schedule": name}
                try:
                    climb = simulate_climb(platform, params, start, angle, speed, joints="servo", terrain=kind,
                                           terrain_sizes=sizes, scheduler=scheduler, replan_rate_hz=RATE_HZ)
                except AdmissibleError as exc:
                    out.append({**row, "status": f"failed: {exc}"})
                    continue
                out.append(_row(row, climb, kind, sizes, radius, servo_work_J(platform, params, climb)))
                if kind == "arc" and speed == SPEEDS_M_S[-1]:
                    kept[name] = climb
    return out, kept


def servo_work_J(platform, params, climb) -> float:
    """Work of the servos over the whole run (launch to end), J."""
    from admissible_energy.dynamics.simulation.energy import energy_book
    from admissible_energy.dynamics.simulation.robot import build_robot

    return float(energy_book(build_robot(platform, params, climb.scene()), climb.recording).servo[-1])


def _row(row: dict[str, object], climb, kind: str, sizes: dict[str, float], radius: float,
         servo_run_J: float) -> dict[str, object]:
    log = climb.schedule
    travel = np.sum(np.abs(np.diff(log.applied_rad, axis=0))) if len(log.t_s) > 1 else 0.0
    return {**row, "status": climb.status, "outcome": climb.outcome, "height_gain_m": climb.height_gain_m,
            "U_g_J": climb.U_g_J, "W_c_J": climb.W_c_J, "W_servo_J": climb.W_servo_J, "W_servo_run_J": servo_run_J,
            "T_before_J": climb.T_before_J,
            "crossed": crossed(climb, kind, sizes, radius),
            "max_relative_angle_deg": math.degrees(float(np.max(log.relative_angle_rad))),
            "setpoint_travel_deg": math.degrees(float(travel)), "replans": len(log.t_s), "late": log.late,
            "wall_mean_ms": 1e3 * float(np.mean(log.wall_s)), "wall_max_ms": 1e3 * float(np.max(log.wall_s)),
            "energy_closure_J": climb.energy_closure_J,
            "closure_fraction": climb.energy_closure_J / float(climb.recording.kinetic[0]), "wall_s": climb.wall_s}


def csv_text(table: list[dict[str, object]]) -> str:
    """The rows as CSV (:data:`COLUMNS`)."""
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=COLUMNS, lineterminator="\n")
    writer.writeheader()
    for row in table:
        writer.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in row.items()})
    return buffer.getvalue()


def report(table: list[dict[str, object]]) -> str:
    """Markdown table of the rows."""
    lines = ["# Set-point schedules during the climb", "",
             "Coasting climbs, servo joints (HerkuleX-class), re-planned at 100 Hz. Height: rise of the centre "
             "of mass; W_c and W_servo from the end of compression to the highest point, W_servo run over the whole run; travel: the "
             "set-points' summed motion; crossed: the rear wheels reached the plateau's top or the arc's end; "
             "wall: per re-plan, on this machine.", "",
             "| terrain | speed m/s | schedule | height m | W_c J | W_servo J | W_servo run J | crossed | max rel. angle deg "
             "| travel deg | late / re-plans | wall mean / max ms |", "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in table:
        if not str(r["status"]).startswith("ok"):
            lines.append(f"| {r['terrain']} | {r['speed_m_s']:g} | {r['schedule']} | {r['status']} ||||||||")
            continue
        lines.append(f"| {r['terrain']} | {r['speed_m_s']:g} | {r['schedule']} | {r['height_gain_m']:.4f} | "
                     f"{r['W_c_J']:.3f} | {r['W_servo_J']:.3f} | {r['W_servo_run_J']:.3f} | {'yes' if r['crossed'] else 'no'} | "
                     f"{r['max_relative_angle_deg']:.1f} | {r['setpoint_travel_deg']:.1f} | "
                     f"{r['late']} / {r['replans']} | {r['wall_mean_ms']:.3f} / {r['wall_max_ms']:.3f} |")
    return "\n".join(lines + ["", "## What the numbers say", "", *reading(table)]) + "\n"


def reading(table: list[dict[str, object]]) -> list[str]:
    """Per terrain and speed, each moving schedule against the fixed one, in words; then the online timing."""
    ok = [r for r in table if str(r["status"]).startswith("ok")]
    out = []
    for label, _, _, _ in TERRAINS:
        for speed in SPEEDS_M_S:
            case = {r["schedule"]: r for r in ok if r["terrain"] == label and r["speed_m_s"] == speed}
            fixed = case.get("fixed")
            if fixed is None:
                continue
            for name in ("lookup", "online"):
                r = case.get(name)
                if r is None:
                    continue
                d_h = r["height_gain_m"] - fixed["height_gain_m"]
                d_u, d_w = r["U_g_J"] - fixed["U_g_J"], r["W_servo_run_J"] - fixed["W_servo_run_J"]
                if abs(d_h) < SAME_HEIGHT_M and abs(d_w) < SAME_WORK_J:
                    out.append(f"- {label}, {speed:g} m/s, {name}: no difference from fixed (set-points moved "
                               f"{r['setpoint_travel_deg']:.2g} deg in all; heights {r['height_gain_m']:.4f} and "
                               f"{fixed['height_gain_m']:.4f} m).")
                    continue
                # Servo work beyond the potential energy gained: the height was bought, not kept from the impact.
                paid = "less than" if d_w >= d_u else "more than"
                out.append(f"- {label}, {speed:g} m/s, {name}: {d_h:+.4f} m against fixed "
                           f"({'crossed' if r['crossed'] else 'did not cross'}; fixed "
                           f"{'crossed' if fixed['crossed'] else 'did not'}); U_g {d_u:+.3f} J for {d_w:+.3f} J more "
                           f"servo work over the run: the potential energy gained is {paid} the servos' extra work. W_c "
                           f"{r['W_c_J']:.3f} J against {fixed['W_c_J']:.3f} J.")
    online = [r for r in ok if r["schedule"] == "online"]
    if online:
        late, n = sum(int(r["late"]) for r in online), sum(int(r["replans"]) for r in online)
        worst = max(float(r["wall_max_ms"]) for r in online)
        mean = sum(float(r["wall_mean_ms"]) * int(r["replans"]) for r in online) / n
        out.append(f"- Online re-optimisation at {RATE_HZ:g} Hz on one core: {late} of {n} re-plans late "
                   f"(over {1e3 / RATE_HZ:g} ms), {mean:.2f} ms per re-plan on average, {worst:.2f} ms at worst "
                   "(wall times of this machine, shared with other work).")
    return out


def figure(kept: dict[str, object], path: Path) -> None:
    """Relative angle, set-points and height against time for the kept climbs."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 1, figsize=(7.0, 8.0), sharex=True)
    for name, climb in kept.items():
        log, rec = climb.schedule, climb.recording
        axes[0].plot(log.t_s, np.degrees(log.relative_angle_rad), label=name)
        for j, joint in enumerate(("RE", "RS", "FS", "FE")):
            axes[1].plot(log.t_s, np.degrees(log.applied_rad[:, j]), label=f"{name} {joint}",
                         linestyle=("-", "--", ":")[list(kept).index(name)])
        axes[2].plot(rec.t, rec.com[:, 2] - rec.com[0, 2], label=name)
    axes[0].set_ylabel("relative angle, deg")
    axes[1].set_ylabel("servo set-point, deg")
    axes[2].set_ylabel("centre of mass rise, m")
    axes[2].set_xlabel("time, s")
    axes[0].legend()
    axes[1].legend(fontsize=6, ncol=3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _cmd_schedule_study(args: argparse.Namespace) -> int:
    """``admissible schedule-study``: exit 0, or 1 if a climb failed."""
    return run_study(Path(args.output))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="schedule_study", description=__doc__.splitlines()[0])
    parser.add_argument("--output", required=True, help="folder for summary.csv, summary.md and time_series.png")
    return run_study(Path(parser.parse_args(argv).output))


def run_study(folder: Path) -> int:
    """Run the study into ``folder``; 0, or 1 if a climb failed (reported in its row)."""
    folder.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    table, kept = rows()
    (folder / "summary.csv").write_text(csv_text(table), encoding="utf-8")
    (folder / "summary.md").write_text(report(table), encoding="utf-8")
    if kept:
        figure(kept, folder / "time_series.png")
    sys.stdout.write(report(table))
    sys.stdout.write(f"\n{len(table)} climbs in {time.perf_counter() - start:.1f} s\n")
    return 0 if all(str(r["status"]).startswith("ok") for r in table) else 1


if __name__ == "__main__":
    sys.exit(main())
