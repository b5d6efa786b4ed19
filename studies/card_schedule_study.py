"""Set-point schedules on a robot card's 3-D simulation: ``admissible schedule-study --robot NAME``.

The planar study's question (:mod:`studies.schedule_study`) for a shipped robot card that
rests on its wheels (the rocker-bogie rover): its locked joints under ``joints = servo``
are the set-point (:mod:`dynamics.simulation.card_schedule`), driven by the same servo
drive as the planar climb's (:class:`dynamics.simulation.schedule.ScheduledServo`:
rate-limited by the servos' no-load speed, late re-plans dropped and counted). Coasting
climbs (:func:`dynamics.simulation.card_climb.simulate_card_climb`) on the terrains the
card scene builds (:data:`TERRAINS`: a slope, and a slope ending in a plateau), at two
approach speeds (:data:`SPEEDS_M_S`), all from the same start (the 3-D optimum of T_a on
the first slope), with:

- *fixed*: that configuration throughout (the plain servo climb, bit for bit);
- *lookup*: 3-D optima at :data:`TABLE_ANGLES_DEG`, interpolated against the terrain angle
  under the front wheels relative to the rear ones, re-planned at :data:`LOOKUP_RATE_HZ`;
- *online*: T_a re-optimised at every re-plan (:class:`optim.schedulers.OnlineScheduler`:
  the warm 3-D re-plan of :mod:`optim.robot_replan`, one compiled NLP solve from the
  previous optimum, verified) at :data:`ONLINE_RATE_HZ`, the planar schedule's rate. The
  simulation measures every re-plan's wall time and counts the late ones (their set-points
  dropped, the previous held); before the runs the warm re-plan is timed over a sweep of
  terrain angles (:func:`timed_replans`).

No impact-ahead schedule: its prediction of the next impact
(:mod:`dynamics.impact_prediction`) integrates the planar model's flight and contacts; a
card has no such model, and building one is no small generalisation. A balanced card
(Upkie) is refused: the simulation has no balance controller, so it cannot climb.
"""

from __future__ import annotations

import math
import os
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from admissible_energy.dynamics.errors import AdmissibleError, InputError

if TYPE_CHECKING:
    from admissible_energy.dynamics.robot.card import RobotCard
    from admissible_energy.dynamics.simulation.card_result import CardClimbResult
    from admissible_energy.dynamics.simulation.parameters import SimulationParameters
    from admissible_energy.dynamics.simulation.schedule import Scheduler

#: Terrains: (label, first slope angle deg, plateau height m or None, short name).
TERRAINS = (("slope 20 deg", 20.0, None, "slope"), ("slope 20 deg then plateau 0.05 m", 20.0, 0.05, "plateau"))
#: Coasting approach speeds, m/s (the rover's own, and twice it).
SPEEDS_M_S = (0.8, 1.6)
SCHEDULES = ("fixed", "lookup", "online")
TABLE_ANGLES_DEG = tuple(range(5, 55, 5))
#: Re-planning rate of the fixed and lookup schedules, Hz (the planar study's).
LOOKUP_RATE_HZ = 100.0
#: Re-planning rate of the online schedule, Hz (the planar study's): a re-plan slower than its period is late.
ONLINE_RATE_HZ = 100.0
#: Terrain angles of the timed sweep of warm re-plans, deg: 1 deg steps over the table's angles.
SWEEP_DEG = tuple(float(a) for a in range(2, 51))
#: The energy bookkeeping must close within this fraction of the launch's kinetic energy.
CLOSURE_LIMIT = 0.01


def check_card_options(robot: str, objective: str, drive: str, schedule: str) -> tuple[RobotCard, tuple[str, ...]]:
    """The card of ``--robot`` and the schedules of ``--schedule``, checked against the
    card study's options (coasting, T_a, no impact-ahead).

    Raises
    ------
    InputError
        A balanced robot (no balance controller: it cannot climb), a card without locked
        joints, ``--objective climb``, ``--drive thesis`` or ``--schedule impact-ahead``.
    """
    from admissible_energy.dynamics.robot.card import load_card

    card = load_card(robot)
    if card.balanced:
        raise InputError(f"--robot is {robot[:60]!r}: schedule-study cannot schedule its climb: it balances on two "
                         "wheels and the simulation has no balance controller, so it cannot climb (simulated "
                         "through its impact only); allowed: thesis_platform, rocker_bogie")
    from admissible_energy.dynamics.simulation.card_schedule import servo_joints

    if not servo_joints(card):
        raise InputError(f"--robot is {robot[:60]!r}: it has no locked joint, so no servo set-point to schedule")
    if objective not in ("ta", "all"):
        raise InputError(f"--objective is {objective[:60]!r} with --robot {robot[:60]!r}; allowed: ta, all (a card "
                         "coasts: the climb indicator predicts the planar platform's driven climb)")
    if drive not in ("coast", "all"):
        raise InputError(f"--drive is {drive[:60]!r} with --robot {robot[:60]!r}; allowed: coast, all (a card's "
                         "simulation coasts: the thesis's drive is the planar platform's)")
    if schedule == "impact-ahead":
        raise InputError(f"--schedule is 'impact-ahead' with --robot {robot[:60]!r}; allowed: "
                         f"{', '.join(SCHEDULES)}, all (its prediction of the next impact is the planar model's)")
    if schedule not in (*SCHEDULES, "all"):
        raise InputError(f"--schedule is {schedule[:60]!r}; allowed: {', '.join(SCHEDULES)}, all (with --robot "
                         f"{robot[:60]!r})")
    return card, SCHEDULES if schedule == "all" else (schedule,)


def timed_replans(online: Any, angles_rad: np.ndarray) -> dict[str, list]:
    """Re-plans of ``online`` (warmed up) at each of ``angles_rad`` in turn, as a climb would
    meet them (``angles_deg``): each one's wall and processor time (``walls_s``, ``cpu_s``, s),
    the indices of those that fell back to the full optimiser (``fallback_at``) and the warm
    re-plans' reasons (``fallbacks``)."""
    walls, cpu, at, reasons = [], [], [], len(online.warm_failures)
    for k, a in enumerate(angles_rad):
        before = online.fallbacks
        t0, c0 = time.perf_counter(), time.thread_time()
        online.optimum(float(a), online.start)
        walls.append(time.perf_counter() - t0)
        cpu.append(time.thread_time() - c0)
        if online.fallbacks > before:
            at.append(k)
    return {"walls_s": walls, "cpu_s": cpu, "fallback_at": at, "fallbacks": online.warm_failures[reasons:],
            "angles_deg": [math.degrees(float(a)) for a in angles_rad]}


def rows(card: RobotCard, params: SimulationParameters,
         schedules: tuple[str, ...]) -> tuple[list[dict[str, object]], dict[str, Any]]:
    """Every climb as a row (:data:`studies.card_schedule_report.COLUMNS`), and the timing of the
    online schedule (``rate_hz``, its rate, Hz; ``sweep``, :func:`timed_replans` over
    :data:`SWEEP_DEG`; ``load``, the larger of the machine's load per processor before and
    after the runs), the lookup table (``table``, its joints ``names`` and their ``limits_rad``) and its
    build time (``table_s``, s)."""
    from admissible_energy.dynamics.robot.terrain import Terrain
    from admissible_energy.dynamics.simulation.card_climb import coasting_card
    from admissible_energy.dynamics.simulation.card_schedule import servo_joints
    from admissible_energy.optim.schedulers import FixedScheduler, OnlineScheduler, optimal_table

    card = coasting_card(card)  # the schedules optimise the T_a the coasting climb has (free spins)
    t0 = time.perf_counter()
    table = optimal_table(card, np.radians(TABLE_ANGLES_DEG))
    names = servo_joints(card)
    timing: dict[str, object] = {"table_s": time.perf_counter() - t0, "table": table, "names": names,
                                 "limits_rad": {n: card.joints[n].limits_rad for n in names}}
    speed = params["servo.no_load_speed_rad_s"]
    out = []
    for label, angle_deg, height, _ in TERRAINS:
        start = table.at(math.radians(angle_deg))
        if "online" in schedules and "rate_hz" not in timing:
            timing["load"] = _load()
            probe = OnlineScheduler(card, start, speed, ONLINE_RATE_HZ)
            probe.warm_up(math.radians(SWEEP_DEG[0]))
            timing["rate_hz"] = ONLINE_RATE_HZ
            timing["sweep"] = timed_replans(probe, np.radians(SWEEP_DEG))
        for v in SPEEDS_M_S:
            for name in schedules:
                rate = ONLINE_RATE_HZ if name == "online" else LOOKUP_RATE_HZ
                scheduler: Scheduler = (FixedScheduler(tuple(start)) if name == "fixed" else table
                                        if name == "lookup" else _online(card, start, speed, angle_deg))
                row = {"terrain": label, "speed_m_s": v, "schedule": name, "rate_hz": rate}
                try:
                    climb = _climb(card, params, Terrain(math.radians(angle_deg)), dict(zip(names, start)), v,
                                   height, scheduler, rate)
                except AdmissibleError as exc:
                    out.append({**row, "status": f"failed: {exc}"})
                    continue
                out.append(_row(row, climb, scheduler, card, params))
    if "load" in timing:
        timing["load"] = max(timing["load"], _load())
    return out, timing


def _load() -> float:
    """The machine's load average over the last minute per processor (0 where unknown): the
    re-plans' wall time includes waiting for a processor other processes hold."""
    try:
        return os.getloadavg()[0] / (os.cpu_count() or 1)
    except OSError:
        return 0.0


def _online(card: RobotCard, start: np.ndarray, speed: float, angle_deg: float) -> Any:
    """The online schedule of one climb, its first optimum found before the launch (at the
    slope's angle, ``angle_deg``, from the ``start`` set-point, rad)."""
    from admissible_energy.optim.schedulers import OnlineScheduler

    online = OnlineScheduler(card, start, speed, ONLINE_RATE_HZ)
    online.warm_up(math.radians(angle_deg))
    return online


def _climb(card: RobotCard, params: SimulationParameters, terrain: Any, joints: dict[str, float], speed: float,
           height: float | None, scheduler: Scheduler, rate: float) -> CardClimbResult:
    """One coasting climb with servo joints under ``scheduler`` (rad, m/s, m, Hz)."""
    from admissible_energy.dynamics.simulation.card_climb import simulate_card_climb

    return simulate_card_climb(card, params, terrain, joints, speed, "servo", plateau_height_m=height,
                               scheduler=scheduler, replan_rate_hz=rate)


def _row(row: dict[str, object], climb: CardClimbResult, scheduler: Scheduler, card: RobotCard,
         params: SimulationParameters) -> dict[str, object]:
    """The measurements of one climb; its status a failure when the bookkeeping does not close."""
    from admissible_energy.dynamics.simulation.card_robot import build_card_robot
    from admissible_energy.dynamics.simulation.energy import energy_book

    log, rec = climb.schedule, climb.recording
    robot = build_card_robot(card, params, climb.scene)
    servo = float(energy_book(robot, rec).servo[-1])
    T0 = float(rec.kinetic[0])
    fraction = climb.energy_closure_J / T0
    status = climb.status if fraction <= CLOSURE_LIMIT else (
        f"failed: energy bookkeeping off by {fraction:.3%} of T0 (limit {CLOSURE_LIMIT:.0%})")
    travel = float(np.sum(np.abs(np.diff(log.applied_rad, axis=0)))) if len(log.t_s) > 1 else 0.0
    return {**row, "status": status, "T_before_J": climb.T_before_J, "E_after_J": climb.E_after_J,
            "Ta_J": climb.Ta_J, "height_gain_m": climb.height_gain_m, "U_g_J": climb.U_g_J,
            "W_servo_run_J": servo, "setpoint_travel_deg": math.degrees(travel),
            "max_relative_angle_deg": math.degrees(float(np.max(log.relative_angle_rad))),
            "replans": len(log.t_s), "late": log.late, "failures": getattr(scheduler, "failures", 0),
            "fallbacks": getattr(scheduler, "fallbacks", 0),
            "cpu_mean_ms": 1e3 * float(np.mean(scheduler.cpu_s)) if getattr(scheduler, "cpu_s", None) else "",
            "cpu_max_ms": 1e3 * float(np.max(scheduler.cpu_s)) if getattr(scheduler, "cpu_s", None) else "",
            "wall_mean_ms": 1e3 * float(np.mean(log.wall_s)), "wall_max_ms": 1e3 * float(np.max(log.wall_s)),
            "energy_closure_J": climb.energy_closure_J, "T0_J": T0, "closure_fraction": fraction,
            "duration_s": climb.duration_s, "wall_s": climb.wall_s}


def run_card_study(folder: Path, robot: str, card: RobotCard, schedules: tuple[str, ...]) -> int:
    """Run the card study into ``folder``: 0, or 1 if a climb failed (reported in its row)."""
    from admissible_energy.dynamics.simulation.parameters import load_card_parameters

    from .card_schedule_report import csv_text, report, table_csv

    from .infra.file_set import SetFile, write_set

    start = time.perf_counter()
    table, timing = rows(card, load_card_parameters(robot), schedules)
    text = report(table, timing, robot)
    # One set: a run killed while writing leaves the old tables and report or the new ones.
    files = {"summary.csv": csv_text(table), "lookup_table.csv": table_csv(timing), "summary.md": text}
    write_set(folder, [SetFile(folder / name, body, "--output") for name, body in files.items()],
              f"admissible schedule-study --robot {robot}", None)
    sys.stdout.write(text)
    sys.stdout.write(f"\n{len(table)} climbs in {time.perf_counter() - start:.1f} s\n")
    return 0 if all(str(r["status"]).startswith("ok") for r in table) else 1
