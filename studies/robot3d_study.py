"""The 3-D studies: the thesis platform's differential, locked and unlocked, and a rover.

``admissible robot3d [--output results/robot3d] [--quick]`` writes:

- ``checks.md``: the symbolic model against Pinocchio on each shipped robot, and the
  3-D thesis card against the planar model (:mod:`studies.robot3d_checks`);
- ``differential.csv``: the thesis platform in its default configuration meeting slopes
  of 25 and 35 degrees, yawed 0 to 60 degrees and one-sided, with the differential locked
  and unlocked (passive): T_a, T_a-ul, T_a-COM, first contact, active contacts;
- ``differential_optima.csv``: the configuration maximising T_a at 35 degrees on each of
  those terrains, differential locked and unlocked (left and right free to differ where
  the terrain is asymmetric), each verified;
- ``rover_angle.csv`` and ``rover_optima.csv``: the example rocker-bogie rover's T_a
  against slope angle (yaw 0 and 30 degrees) and its best front-strut angles;
- ``report.md`` with the tables and what unlocking buys; ``differential.png`` and
  ``rover.png``.

``admissible thesis-card --output DIR`` writes the thesis platform's 3-D URDF and card
from the built-in platform (the shipped ``dynamics/descriptions/thesis_platform/``).
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path
from typing import Any

from admissible_energy.studies.infra.atomic import output_folder, write_text

ANGLES_DEG = (25.0, 35.0)
YAWS_DEG = (0.0, 15.0, 30.0, 45.0, 60.0)
OPTIMUM_ANGLE_DEG = 35.0
ROVER_ANGLES_DEG = tuple(float(a) for a in range(10, 65, 5))
ROVER_YAWS_DEG = (0.0, 30.0)
ROVER_OPTIMA_DEG = (20.0, 30.0, 40.0)


def terrains(quick: bool) -> list[tuple[float, str]]:
    """The study's terrains, ``(yaw, side)``: the slope's yaw (deg) and the sides it lies under
    (:class:`dynamics.robot.terrain.Terrain`): ``"both"`` at every yaw of :data:`YAWS_DEG` (every
    other one when ``quick``), then ``"left"`` (the left side only) unyawed."""
    yaws = YAWS_DEG[::2] if quick else YAWS_DEG
    return [(y, "both") for y in yaws] + [(0.0, "left")]


def _row(ind: Any, prefix: str) -> dict[str, Any]:
    return {f"{prefix}Ta": ind.Ta, f"{prefix}Ta_ul": ind.Ta_ul, f"{prefix}Ta_com": ind.Ta_com,
            f"{prefix}contacts": ";".join(ind.active_contacts), f"{prefix}differential_deg":
            math.degrees(ind.pose.joints.get("differential_left", ind.pose.joints.get("rocker_left", 0.0)))}


def differential_rows(quick: bool) -> list[dict[str, Any]]:
    """The default configuration on every terrain, differential locked and unlocked."""
    from admissible_energy.dynamics.robot.card import load_card
    from admissible_energy.dynamics.robot.indicators3d import evaluate3d
    from admissible_energy.dynamics.robot.terrain import Terrain

    locked = load_card()
    free = locked.with_roles({"differential_left": "passive"})
    rows = []
    for angle in ANGLES_DEG:
        for yaw, side in terrains(quick):
            terrain = Terrain(math.radians(angle), math.radians(yaw), side)
            a, b = evaluate3d(locked, terrain), evaluate3d(free, terrain)
            rows.append({"angle_deg": angle, "yaw_deg": yaw, "side": side, "T": a.T,
                         "first_contact": ";".join(a.pose.touching), **_row(a, "locked_"), **_row(b, "unlocked_"),
                         "gain_J": b.Ta - a.Ta})
    return rows


def _optimum_row(result: Any, role: str, angle: float, yaw: float, side: str) -> dict[str, Any]:
    ind = result.indicators
    row = {"angle_deg": angle, "yaw_deg": yaw, "side": side, "differential": role, "Ta": result.value_J,
           "Ta_ul": ind.Ta_ul, "first_contact": ";".join(ind.pose.touching),
           "contacts": ";".join(ind.active_contacts), "binding": ";".join(result.binding_constraints),
           "solver": result.solver, "max_violation": result.max_violation, "solve_time_s": result.solve_time_s}
    row.update({f"{n}_deg": math.degrees(v) for n, v in ind.pose.joints.items()})
    return row


def differential_optima(quick: bool) -> list[dict[str, Any]]:
    """Maximum-T_a configurations at 35 degrees on every terrain, differential locked and unlocked."""
    from admissible_energy.dynamics.robot.card import load_card
    from admissible_energy.dynamics.robot.terrain import Terrain
    from admissible_energy.optim.robot_problem import optimise3d

    locked = load_card()
    cards = {"locked": locked, "unlocked": locked.with_roles({"differential_left": "passive"})}
    rows = []
    for yaw, side in terrains(quick):
        terrain = Terrain(math.radians(OPTIMUM_ANGLE_DEG), math.radians(yaw), side)
        for role, card in cards.items():
            rows.append(_optimum_row(optimise3d(card, terrain, "max"), role, OPTIMUM_ANGLE_DEG, yaw, side))
    return rows


def rover_rows(quick: bool) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """The rover's T_a against angle (default struts) and its best strut angles."""
    from admissible_energy.dynamics.robot.card import builtin_card_path, load_card
    from admissible_energy.dynamics.robot.indicators3d import evaluate3d
    from admissible_energy.dynamics.robot.terrain import Terrain
    from admissible_energy.optim.robot_problem import optimise3d

    card = load_card(builtin_card_path("rocker_bogie"))
    rigid = card.with_roles({"rocker_left": "locked", "bogie_left": "locked", "bogie_right": "locked"})
    angles = ROVER_ANGLES_DEG[::2] if quick else ROVER_ANGLES_DEG
    curve = []
    for yaw in ROVER_YAWS_DEG:
        for angle in angles:
            terrain = Terrain(math.radians(angle), math.radians(yaw))
            a, b = evaluate3d(card, terrain), evaluate3d(rigid, terrain)
            curve.append({"angle_deg": angle, "yaw_deg": yaw, "T": a.T, "Ta": a.Ta, "Ta_ul": a.Ta_ul,
                          "Ta_com": a.Ta_com, "Ta_rigid": b.Ta, "first_contact": ";".join(a.pose.touching),
                          "contacts": ";".join(a.active_contacts)})
    optima = []
    for yaw in ROVER_YAWS_DEG:
        for angle in (ROVER_OPTIMA_DEG[1:2] if quick else ROVER_OPTIMA_DEG):
            result = optimise3d(card, Terrain(math.radians(angle), math.radians(yaw)), "max")
            optima.append(_optimum_row(result, "passive", angle, yaw, "both"))
    return curve, optima


def run_study(output: str | Path, quick: bool = False) -> list[Path]:
    """Run every part and write the files of the module docstring into ``output``."""
    from admissible_energy.dynamics.platform import load_platform
    from admissible_energy.dynamics.robot.card import builtin_card_path, load_card

    from .robot3d_checks import pinocchio_agreement, planar_equivalence
    from .robot3d_report import checks_markdown, plot_differential, plot_rover, report_markdown, write_csv

    t0 = time.perf_counter()
    out = Path(output)
    n = 6 if quick else 20
    pinocchio = {name: pinocchio_agreement(load_card(builtin_card_path(name)), n)
                 for name in ("thesis_platform", "rocker_bogie")}
    platform, card = load_platform(), load_card()
    equivalence = {label: planar_equivalence(platform, card, locked, 20 if quick else 100)
                   for label, locked in (("free", False), ("locked", True))}
    diff, optima = differential_rows(quick), differential_optima(quick)
    rover, rover_optima = rover_rows(quick)
    files = {"differential.csv": diff, "differential_optima.csv": optima, "rover_angle.csv": rover,
             "rover_optima.csv": rover_optima}
    for name, rows in files.items():
        write_csv(out / name, rows)
    write_text(out / "checks.md", checks_markdown(pinocchio, equivalence))
    write_text(out / "report.md", report_markdown(diff, optima, rover, rover_optima, time.perf_counter() - t0))
    plot_differential(out / "differential.png", diff, optima)
    plot_rover(out / "rover.png", rover)
    return [out / f for f in (*files, "checks.md", "report.md", "differential.png", "rover.png")]


def _cmd_robot3d(args: argparse.Namespace) -> int:
    output_folder(args.output)
    for path in run_study(args.output, args.quick):
        print(f"wrote {path}")
    return 0


def _cmd_thesis_card(args: argparse.Namespace) -> int:
    from admissible_energy.dynamics.platform import load_platform
    from admissible_energy.dynamics.robot.thesis_card import thesis_robot_files, write_thesis_files

    # Both files are built first: a platform the card cannot be built from leaves no folder.
    files = thesis_robot_files(load_platform(args.platform))
    output_folder(args.output)
    for path in write_thesis_files(files, args.output):
        print(f"wrote {path}")
    return 0
