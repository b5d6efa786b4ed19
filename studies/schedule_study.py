"""Reconfiguring during the climb: fixed, lookup, online and impact-ahead set-point schedules compared.

``admissible schedule-study --output DIR`` (or ``python -m
admissible_energy.studies.schedule_study --output DIR``) simulates climbs with servo
joints over four terrains (:data:`TERRAINS`: a slope then a plateau, a concave arc, a low
step, two slopes in sequence), coasting at two approach speeds and driven (the thesis's
protocol, :mod:`dynamics.simulation.drive`), each with the schedules of
:mod:`optim.schedulers` and :mod:`optim.impact_ahead`, all from the same start (the
objective's optimal configuration at the angle of the first contact):

- *fixed*: that configuration throughout;
- *lookup*: optimal configurations at :data:`TABLE_ANGLES_DEG`, interpolated against the
  terrain angle under the front wheels relative to the rear ones;
- *online*: the objective re-optimised at every re-plan (100 Hz) from the current
  set-point, moving at most as far as the servos can before the next;
- *impact-ahead*: the next impact predicted from the state now and the configuration the
  servos can reach before it that maximises its predicted energy after the impact searched,
  with the servo joints' model (free over the impulse with their rotors and gear friction,
  :mod:`optim.impact_ahead`); holding between impacts.

Two objectives (:data:`OBJECTIVES`): ``ta`` (the impact's T_a) for every run, and
``climb`` (the predicted driven-climb energy, :mod:`dynamics.climb_indicator`) for the
driven runs only: it predicts a speed-controlled climb, not what a coasting robot keeps;
the impact-ahead schedule has the next impact's energy after it as its objective and no climb variant.

It writes ``summary.csv``, ``summary.md`` (:mod:`studies.schedule_report`) and one
``time_series_<terrain>_<drive>.png`` per terrain and drive (T_a objective, the higher
coasting speed). With coasting runs and the T_a objective it also measures the tolerance
of first impacts with servo joints under each joint model (locked T_a, and the servo model) and
judges the later impacts of the impact-ahead policy predicting with that model against it
(:mod:`studies.impact_tolerance`): ``first_impacts.csv``, ``later_impacts.csv``
and the last section of ``summary.md``.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

from admissible_energy.dynamics.errors import AdmissibleError, InputError

#: Terrains: (label, kind, first slope angle deg or None, sizes, short name for files).
TERRAINS = (("slope 20 deg then plateau 0.1 m", "plateau", 20.0, {"height_m": 0.1}, "plateau"),
            ("concave arc R 0.5 m to 60 deg", "arc", None, {"radius_m": 0.5, "end_angle_deg": 60.0}, "arc"),
            ("step 0.03 m", "step", None, {"height_m": 0.03}, "step"),
            ("slopes 10 then 30 deg, 0.3 m apart", "two-slopes", 10.0,
             {"length_m": 0.3, "second_angle_deg": 30.0}, "two_slopes"))
#: Drives and their approach speeds, m/s (``None``: the driven protocol reaches its own).
DRIVES = (("coast", (1.13, 2.5)), ("thesis", (None,)))
SCHEDULES = ("fixed", "lookup", "online", "impact-ahead")
#: Study objectives (command line) and the indicator each maximises.
OBJECTIVES = {"ta": "Ta", "climb": "climb"}
TABLE_ANGLES_DEG = tuple(range(5, 75, 5))
RATE_HZ = 100.0
#: Robots the study simulates: the planar model's (its four servo joints RE, RS, FS, FE).
ROBOTS = ("thesis_platform",)


def applies(objective: str, drive: str, schedule: str) -> bool:
    """Whether a schedule has the objective in that drive (``climb``: driven only, no impact-ahead)."""
    return objective == "ta" or (drive != "coast" and schedule != "impact-ahead")


def crossed(climb, kind: str, sizes: dict[str, float], radius_m: float) -> bool:
    """Whether the whole robot got over the rise: the rear wheels' centres reached the plateau's
    or the step's top, the arc's end, or the corner between the two slopes (at wheel height)."""
    top = float(np.max(np.min(climb.recording.wheels[:, :2, 2], axis=1)))  # (n, 4, 3): rear pair first
    pieces = climb.terrain.pieces
    if kind in ("plateau", "step"):
        return top >= sizes["height_m"] + radius_m - 1e-3
    if kind == "arc":
        arc = next(p for p in pieces if p.kind == "arc")
        return top >= arc.z1_m + radius_m * math.cos(math.radians(sizes["end_angle_deg"])) - 1e-3
    return top >= pieces[1].z1_m + radius_m * math.cos(pieces[1].angle0_rad) - 1e-3


def schedulers(platform, params, table, start: np.ndarray, objective: str, drive: str) -> dict[str, object]:
    """The schedules of one run's objective and drive, from ``start`` (rad)."""
    from admissible_energy.optim.impact_ahead import simulated_policy
    from admissible_energy.optim.schedulers import FixedScheduler, OnlineScheduler

    speed = params["servo.no_load_speed_rad_s"]
    online = OnlineScheduler(platform, start, speed, RATE_HZ, objective=OBJECTIVES[objective])
    online.warm_up(math.radians(TABLE_ANGLES_DEG[0]))
    out = {"fixed": FixedScheduler(tuple(start)), "lookup": table, "online": online,
           # Servo joints: the policy predicts with the servo model (free joints with their rotors).
           "impact-ahead": simulated_policy(platform, params, drive, "servo", rate_hz=RATE_HZ)}
    return {name: s for name, s in out.items() if applies(objective, drive, name)}


def rows(objectives: tuple[str, ...], drives: tuple[str, ...]) -> tuple[list[dict[str, object]], dict]:
    """Every climb as a row (:data:`studies.schedule_report.COLUMNS`), and the climbs kept for the
    figures: ``{(terrain short name, drive): {schedule: (climb, scheduler)}}`` (T_a objective, highest speed)."""
    from admissible_energy.dynamics.platform import load_platform
    from admissible_energy.dynamics.simulation.parameters import load_parameters
    from admissible_energy.dynamics.simulation.terrain_scene import contact_angle
    from admissible_energy.optim.schedulers import optimal_table

    platform, params = load_platform(), load_parameters()
    radius = platform.parameters["front.wheel.radius_m"]
    tables = {o: optimal_table(platform, np.radians(TABLE_ANGLES_DEG), objective=OBJECTIVES[o]) for o in objectives}
    out, kept = [], {}
    for label, kind, angle_deg, sizes, short in TERRAINS:
        angle = None if angle_deg is None else math.radians(angle_deg)
        first = contact_angle(kind, sizes, angle, radius)
        for drive, speeds in DRIVES:
            if drive not in drives:
                continue
            for objective in objectives:
                start = tables[objective].at(first)
                for speed in speeds:
                    for name, scheduler in schedulers(platform, params, tables[objective], start, objective,
                                                      drive).items():
                        row = {"terrain": label, "drive": drive, "speed_m_s": speed, "objective": objective,
                               "schedule": name}
                        climb = _run(platform, params, start, angle, speed, drive, kind, sizes, scheduler, row, out)
                        if climb is None:
                            continue
                        out.append(_row(row, climb, crossed(climb, kind, sizes, radius),
                                        servo_work_J(platform, params, climb), scheduler,
                                        prediction_errors(platform, params, climb, scheduler)))
                        if objective == "ta" and speed == speeds[-1]:
                            kept.setdefault((short, drive), {})[name] = (climb, scheduler)
    return out, kept


def _run(platform, params, start, angle, speed, drive, kind, sizes, scheduler, row, out):
    """One scheduled climb; ``None`` (its failure booked in ``out``) if it failed."""
    from admissible_energy.dynamics.simulation.climb import simulate_climb

    try:
        return simulate_climb(platform, params, start, angle, speed, drive=drive, joints="servo", terrain=kind,
                              terrain_sizes=sizes, scheduler=scheduler, replan_rate_hz=RATE_HZ)
    except AdmissibleError as exc:
        out.append({**row, "status": f"failed: {exc}"})
        return None


def servo_work_J(platform, params, climb) -> float:
    """Work of the servos over the whole run (launch or start to end), J."""
    from admissible_energy.dynamics.simulation.energy import energy_book
    from admissible_energy.dynamics.simulation.robot import build_robot

    return float(energy_book(build_robot(platform, params, climb.scene()), climb.recording).servo[-1])


def prediction_errors(platform, params, climb, scheduler) -> list[float]:
    """For each later impact the impact-ahead schedule prepared and the coasting robot then met: the
    simulated energy after it (:func:`studies.impact_tolerance.later_impact_records`) over the schedule's
    last predicted energy after it (its joint model's), less one."""
    from .impact_tolerance import later_impact_records

    return [r.error for r in later_impact_records(platform, params, climb, scheduler, "", 0.0)]


def _row(row: dict[str, object], climb, over: bool, servo_run_J: float, scheduler,
         errors: list[float]) -> dict[str, object]:
    log = climb.schedule
    travel = np.sum(np.abs(np.diff(log.applied_rad, axis=0))) if len(log.t_s) > 1 else 0.0
    # The books' scale: the launch's kinetic energy coasting; driven from rest, the most the run had.
    scale = float(climb.recording.kinetic[0]) if climb.drive == "coast" else float(np.max(climb.recording.kinetic))
    return {**row, "status": climb.status, "outcome": climb.outcome, "height_gain_m": climb.height_gain_m,
            "U_g_J": climb.U_g_J, "W_c_J": climb.W_c_J, "W_servo_J": climb.W_servo_J, "W_servo_run_J": servo_run_J,
            "T_before_J": climb.T_before_J, "crossed": over,
            "max_relative_angle_deg": math.degrees(float(np.max(log.relative_angle_rad))),
            "setpoint_travel_deg": math.degrees(float(travel)), "replans": len(log.t_s), "late": log.late,
            "wall_mean_ms": 1e3 * float(np.mean(log.wall_s)), "wall_max_ms": 1e3 * float(np.max(log.wall_s)),
            "predictions": len(getattr(scheduler, "predictions", ())), "impacts_checked": len(errors),
            "prediction_error_max": max(errors, key=abs) if errors else "",
            "energy_closure_J": climb.energy_closure_J, "energy_scale_J": scale,
            "closure_fraction": climb.energy_closure_J / scale, "wall_s": climb.wall_s}


def check_options(objective: str, drive: str, robot: str | None) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """The objectives and drives of ``--objective`` and ``--drive`` (each a name or ``all``).

    Raises
    ------
    InputError
        A robot other than the planar one, an unknown name, or ``climb`` with only coasting runs.
    """
    if robot is not None and robot not in ROBOTS:
        raise InputError(f"--robot is {robot[:60]!r}; schedule-study simulates only the planar robot "
                         f"({', '.join(ROBOTS)}): its schedules set the four servo joints RE, RS, FS, FE, and the "
                         "robot cards' 3-D simulation takes no schedule")
    drives = tuple(d for d, _ in DRIVES)
    if objective not in (*OBJECTIVES, "all"):
        raise InputError(f"--objective is {objective[:60]!r}; allowed: {', '.join(OBJECTIVES)}, all")
    if drive not in (*drives, "all"):
        raise InputError(f"--drive is {drive[:60]!r}; allowed: {', '.join(drives)}, all")
    chosen_o = tuple(OBJECTIVES) if objective == "all" else (objective,)
    chosen_d = drives if drive == "all" else (drive,)
    if chosen_o == ("climb",) and chosen_d == ("coast",):
        raise InputError("--objective climb does not apply to --drive coast: the climb indicator predicts a "
                         "speed-controlled (driven) climb; give --drive thesis or --objective ta")
    return chosen_o, chosen_d


def _cmd_schedule_study(args: argparse.Namespace) -> int:
    """``admissible schedule-study``: exit 0, 1 if a climb failed, 2 for options it does not take."""
    from .infra.atomic import output_folder

    if args.robot not in (None, *ROBOTS):
        return _card_study(args)
    if getattr(args, "schedule", "all") != "all":
        raise InputError(f"--schedule is {args.schedule[:60]!r}; the planar study runs every schedule (allowed: all); "
                         "--schedule chooses among a robot card's")
    objectives, drives = check_options(args.objective, args.drive, args.robot)
    return run_study(output_folder(args.output), objectives, drives)


def _card_study(args: argparse.Namespace) -> int:
    """``schedule-study --robot CARD`` (:mod:`studies.card_schedule_study`)."""
    from .card_schedule_study import check_card_options, run_card_study
    from .infra.atomic import output_folder

    card, schedules = check_card_options(args.robot, args.objective, args.drive, getattr(args, "schedule", "all"))
    default = args.output in (None, "results/scheduling")
    folder = output_folder(f"results/scheduling_{Path(args.robot).stem}" if default else args.output)
    return run_card_study(folder, args.robot, card, schedules)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="schedule_study", description=__doc__.splitlines()[0])
    add_options(parser)
    args = parser.parse_args(argv)
    try:
        return _cmd_schedule_study(args)
    except InputError as exc:
        sys.stderr.write(f"schedule_study: error: {exc}\n")
        return 2


def add_options(parser: argparse.ArgumentParser) -> None:
    """The study's options (the command line's ``schedule-study`` and this module's ``main``)."""
    parser.add_argument("--output", default="results/scheduling", help="folder of the results (default "
                        "results/scheduling)")
    parser.add_argument("--objective", default="all", help="ta, climb or all (default; climb on driven runs only)")
    parser.add_argument("--drive", default="all", help="coast, thesis or all (default)")
    parser.add_argument("--robot", help="thesis_platform (default) or a robot card resting on its wheels "
                        "(rocker_bogie)")
    parser.add_argument("--schedule", default="all", help="with a robot card: fixed, lookup, online or all (default)")


def tolerance_section() -> tuple[list[str], dict[str, str]]:
    """The first impacts' tolerance with servo joints and the impact-ahead policy's later impacts
    (:mod:`studies.impact_tolerance`): the report's section, and their tables by file name
    (``first_impacts.csv``, ``later_impacts.csv``)."""
    from admissible_energy.dynamics.platform import load_platform
    from admissible_energy.dynamics.simulation.parameters import load_parameters
    from admissible_energy.optim.schedulers import optimal_table

    from . import impact_tolerance as tol
    from .impact_tolerance_report import csv_text, section

    platform, params = load_platform(), load_parameters()
    table = optimal_table(platform, np.radians(TABLE_ANGLES_DEG), objective=OBJECTIVES["ta"])
    speeds = next(s for d, s in DRIVES if d == "coast")
    first, failed = tol.first_impacts(platform, params, table, TERRAINS, TABLE_ANGLES_DEG, speeds)
    later, failed_later = tol.later_impacts(platform, params, table, TERRAINS, tol.CHECK_SPEEDS)
    files = {"first_impacts.csv": csv_text(first), "later_impacts.csv": csv_text(later)}
    return section(first, later, failed + failed_later), files


def run_study(folder: Path, objectives: tuple[str, ...] = tuple(OBJECTIVES),
              drives: tuple[str, ...] = tuple(d for d, _ in DRIVES)) -> int:
    """Run the study into ``folder``; 0, or 1 if a climb failed (reported in its row)."""
    from .schedule_report import csv_text, figure, report

    from .infra.atomic import output_folder
    from .infra.file_set import SetFile, write_set

    folder = output_folder(folder)
    start = time.perf_counter()
    table, kept = rows(objectives, drives)
    files = {"summary.csv": csv_text(table)}
    text = report(table)
    if "coast" in drives and "ta" in objectives:
        lines, tables = tolerance_section()
        text += "\n" + "\n".join(lines) + "\n"
        files.update(tables)
    files["summary.md"] = text
    # The figures first (each written atomically), then the tables and the report as one set:
    # a run stopped at any moment leaves the old set or the new one.
    for (short, drive), climbs in kept.items():
        figure(climbs, folder / f"time_series_{short}_{drive}.png", f"{short}, {drive}")
    write_set(folder, [SetFile(folder / name, body, "--output") for name, body in files.items()],
              "admissible schedule-study", None)
    sys.stdout.write(text)
    sys.stdout.write(f"\n{len(table)} climbs in {time.perf_counter() - start:.1f} s\n")
    return 0 if all(str(r["status"]).startswith("ok") for r in table) else 1


if __name__ == "__main__":
    sys.exit(main())
