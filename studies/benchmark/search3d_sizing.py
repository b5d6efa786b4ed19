"""Sizing of the 3-D search (``optimise3d``'s default: :mod:`optim.robot_screening`) against
the 16-start multistart and a grid of the joint space.

Run as ``python -m admissible_energy.studies.benchmark.search3d_sizing OUTPUT_DIR [quick] [cached]``
(``cached``: the report of the problems already in the raw values, none run; ``benchmark``:
the benchmark's 3-D rows before and after the search, :func:`benchmark_rows`).
Problems: the benchmark's asymmetric 3-D problems (:data:`studies.benchmark.robot3d.PROBLEMS`,
max T_a, thesis card), the optima of the ``robot3d`` study (:mod:`studies.robot3d_study`:
the thesis card at 35 degrees on every terrain of its table, the differential locked and
unlocked, and the rover's best struts) and those of the grid test
(``tests/test_optimise3d_grid.py``: every shipped robot, its given joints within 5 and 10
degrees of their defaults, slopes of 20 to 50 degrees yawed 0 to 30, max and min T_a; of
Upkie, whose optimisations took tens of seconds when this study ran, only :data:`SAMPLED`). On each, the
multistart's and the grid's verified values are the references (the grid: the best of 4
values per joint variable, left and right tied where 4^k exceeds 100 points, that evaluates
and meets every constraint on Pinocchio's kinematics); the search runs at each setting of
:data:`SETTINGS`. A miss: a search's verified value short of the better reference by more
than :data:`MISS_J`, relative above 1 J (the tolerance to which the loop's verification and
the search's agreement take two values as one; or no optimum where a reference has one).
Times are of single calls (SQP not compiled, as the grid test calls it). The raw values
are kept per problem and setting: a rerun computes only what they lack. Writes
``OUTPUT_DIR/search3d_sizing.md`` and the raw values ``OUTPUT_DIR/search3d_sizing.json``.
"""

from __future__ import annotations

import contextlib
import dataclasses
import itertools
import json
import math
import os
import sys
import time
from pathlib import Path
from unittest import mock

import numpy as np

from admissible_energy.studies.infra.atomic import write_text

from .robot3d import PROBLEMS

#: (screened points of the joint box at most, their polishes at most, tied configurations
#: polished besides: :data:`optim.robot_screening.TIED_POLISHES`) of each search setting
#: reported. The raw values also hold, for the first 135 problems, the settings 384 / 6,
#: 384 / 8 and 384 / 10 with no tied polish (the joint limits' 256 vertices screened: 6
#: misses each).
SETTINGS = ((128, 8, 1), (128, 8, 0), (128, 8, 2))
MISS_J = 1e-6
GRID_POINTS = 4
#: Robots of which only these (half_deg, angle_deg, yaw_deg, objective) problems are studied.
SAMPLED = {"upkie": ((5.0, 20.0, 0.0, "max"), (5.0, 20.0, 10.0, "max"), (5.0, 35.0, 15.0, "min"),
                     (5.0, 30.0, 10.0, "max"), (10.0, 30.0, 10.0, "max"), (5.0, 50.0, 30.0, "max"))}
MAX_GRID = 100
#: The robot3d study's unlocked differential (:func:`studies.robot3d_study.differential_optima`).
UNLOCKED = "differential_left=passive"
#: Names of the searches of the raw values' first rows, listed in order (before they were named).
EARLIER = ("128/8", "384/6", "384/8", "384/10")


def drivable(card, half_deg: float):
    """The card with every given joint within +-``half_deg`` of its default (and its limits)."""
    joints = dict(card.joints)
    for name in card.given:
        spec = joints[name]
        lo, hi = spec.limits_rad
        half = math.radians(half_deg)
        joints[name] = dataclasses.replace(spec, limits_rad=(max(lo, spec.default_rad - half),
                                                             min(hi, spec.default_rad + half)))
    return dataclasses.replace(card, joints=joints)


def grid_best(card, terrain, objective: str, points: int = GRID_POINTS) -> tuple[float, dict] | None:
    """Best T_a (J) over the verified feasible points of a ``points``-per-joint grid of the
    optimiser's space (left and right tied where the grid would pass :data:`MAX_GRID`
    points), with its joints (rad); None where no point is feasible. The reference of this
    study and of the optimiser's grid test, independent of the optimiser: each point
    evaluated exactly and its constraints checked on Pinocchio's kinematics."""
    from admissible_energy.dynamics.errors import AdmissibleError
    from admissible_energy.dynamics.robot.indicators3d import evaluate3d
    from admissible_energy.optim.feasibility import VIOLATION_TOLERANCE, reference_constraints3d
    from admissible_energy.optim.robot_geometry import geometry
    from admissible_energy.optim.robot_nlp import variables

    var = variables(card, terrain.symmetric and bool(card.groups))
    if points ** var.n_joint > MAX_GRID:
        var = variables(card, bool(card.groups))
    axes = [np.linspace(var.lower[k], var.upper[k], points) for k in range(var.n_joint)]
    geo, p, sense, best = geometry(card), card.parameter_vector(), 1.0 if objective == "max" else -1.0, None
    for point in itertools.product(*axes):
        joints = {j: float(v) for v, members in zip(point, var.members) for j in members}
        try:
            ind = evaluate3d(card, terrain, joints)
        except AdmissibleError:
            continue
        if min(reference_constraints3d(card, geo, ind, p).values()) < -VIOLATION_TOLERANCE:
            continue
        if best is None or sense * ind.Ta > sense * best[0]:
            best = (ind.Ta, joints)
    return best


def _solve(call) -> tuple[float, float, int]:
    """Verified value (J, NaN where none), wall time (s) and starts polished of one call."""
    from admissible_energy.dynamics.errors import SolveError

    t0 = time.perf_counter()
    try:
        result = call()
    except SolveError:
        return math.nan, time.perf_counter() - t0, 0
    return result.value_J, time.perf_counter() - t0, result.starts


def label(setting: tuple[int, int, int]) -> str:
    """The raw values' name of a search setting: ``"128/8"``, with one tied polish ``"128/8+1"``."""
    budget, polishes, tied = setting
    return f"{budget}/{polishes}" + (f"+{tied}" if tied else "")


def robot3d_problems() -> list[tuple]:
    """The optima of the ``robot3d`` study (:func:`studies.robot3d_study.differential_optima`,
    :func:`studies.robot3d_study.rover_rows`, full sizes) not among the benchmark's."""
    from admissible_energy.studies.robot3d_study import (OPTIMUM_ANGLE_DEG, ROVER_OPTIMA_DEG, ROVER_YAWS_DEG,
                                                         terrains)

    out = [("thesis_platform", None, OPTIMUM_ANGLE_DEG, yaw, side, "max", roles)
           for yaw, side in terrains(False) for roles in ("", UNLOCKED)]
    out += [("rocker_bogie", None, angle, yaw, "both", "max", "") for yaw in ROVER_YAWS_DEG for angle in ROVER_OPTIMA_DEG]
    return out


def problems(quick: bool) -> list[tuple]:
    """(robot, half_deg, angle_deg, yaw_deg, side, objective, roles) of every problem studied
    (``roles``: ``joint=role`` changed from the card's, comma-separated; ``""``: none)."""
    from admissible_energy.dynamics.robot.card import builtin_card_path

    robots = sorted(p.parent.name for p in Path(builtin_card_path()).parent.parent.glob("*/card.toml"))
    out = [("thesis_platform", None, a, y, s, "max", "") for a, y, s in PROBLEMS]
    angles, yaws = ((20.0, 35.0, 50.0), (0.0, 15.0, 30.0)) if quick else ((20.0, 30.0, 40.0, 50.0),
                                                                          (0.0, 10.0, 20.0, 30.0))
    for robot, half, objective, angle, yaw in itertools.product(robots, (5.0, 10.0), ("max", "min"), angles, yaws):
        if robot not in SAMPLED:
            out.append((robot, half, angle, yaw, "both", objective, ""))
    # Upkie's optimisations took tens of seconds each when the study ran (570 constraints then;
    # 303 since optim.self_pairs leaves out the pairs of shapes that cannot meet): the grid
    # test's fast problems and its first failing slow one, each half-width.
    for robot, cases in SAMPLED.items():
        out += [(robot, half, angle, yaw, "both", objective, "") for half, angle, yaw, objective in cases]
    return out + [p for p in robot3d_problems() if p not in out]


def run_problem(problem: tuple, row: dict | None = None) -> dict:
    """References and search results of one problem: those ``row`` (its raw values) lacks."""
    from admissible_energy.dynamics.robot.card import builtin_card_path, load_card
    from admissible_energy.dynamics.robot.terrain import Terrain
    from admissible_energy.optim import robot_problem, robot_screening
    from admissible_energy.optim.robot_problem import optimise3d

    robot, half, angle, yaw, side, objective, roles = problem
    card = load_card(builtin_card_path(robot))
    card = card.with_roles(dict(r.split("=") for r in roles.split(","))) if roles else card
    card = card if half is None else drivable(card, half)
    terrain = Terrain(math.radians(angle), math.radians(yaw), side)
    optimise3d_ = lambda **kw: (lambda: optimise3d(card, terrain, objective, **kw))  # noqa: E731
    row = dict(row or {"problem": list(problem)}, searches=dict((row or {}).get("searches", {})))
    if "multistart" not in row:
        row["multistart"] = list(_solve(optimise3d_(search=False)))
    for setting in SETTINGS:
        if label(setting) in row["searches"]:
            continue
        budget, polishes, tied = setting
        with mock.patch.object(robot_screening, "SCREEN_POINTS", budget), \
                mock.patch.object(robot_problem, "POLISHES_3D", polishes), \
                mock.patch.object(robot_screening, "TIED_POLISHES", tied):
            row["searches"][label(setting)] = list(_solve(optimise3d_(search=True)))
    if "grid" not in row:
        found = grid_best(card, terrain, objective) if half is not None else None
        row["grid"] = math.nan if found is None else found[0]
    return row


def _named(row: dict) -> dict:
    """A raw row in the current form: seven problem fields, the searches by setting name."""
    problem = list(row["problem"]) + [""] * (7 - len(row["problem"]))
    searches = row["searches"]
    return dict(row, problem=problem, searches=dict(zip(EARLIER, searches)) if isinstance(searches, list) else searches)


def _reference(row: dict, sense: float) -> float:
    values = [v for v in (row["multistart"][0], row["grid"]) if np.isfinite(v)]
    return max(values, key=lambda v: sense * v) if values else math.nan


def _values(rows: list[dict]) -> str:
    return " | ".join(f"search {label(st)} J" for st in SETTINGS)


def report(rows: list[dict], load: tuple[float, float] | None) -> str:
    """The sizing report (markdown)."""
    from admissible_energy.optim.robot_problem import POLISHES_3D
    from admissible_energy.optim.robot_screening import SCREEN_POINTS, TIED_POLISHES

    lines = ["# Sizing of the 3-D search against the multistart and a grid", "",
             "Made by `python -m admissible_energy.studies.benchmark.search3d_sizing` (SQP not compiled, single "
             "calls). Reference: the better of the 16-start multistart's verified value and the grid's best "
             "verified-feasible point. A miss: the search short of the reference by more than 1e-6 J (relative "
             "above 1 J), or no optimum where a reference has one. Setting: screened points of the joint box at "
             "most / their polishes at most; `+n`: the n best distinct of the 3-level grid of the configurations with "
             "left and right tied polished besides (`optim.robot_screening.tied_points`, `TIED_POLISHES`). Problem: robot, given joints within deg of their "
             "defaults (None: the card's limits), angle deg, yaw deg, side, objective, roles changed.", "",
             "| setting | misses | search better than the multistart (> 1e-6 J) | median time ms | slowest ms |",
             "|---|---|---|---|---|"]
    for setting in SETTINGS:
        misses, better, times = [], 0, []
        for row in rows:
            sense = 1.0 if row["problem"][5] == "max" else -1.0
            value, elapsed, _ = row["searches"][label(setting)]
            times.append(elapsed)
            ref = _reference(row, sense)
            if np.isfinite(ref) and not sense * value >= sense * ref - MISS_J * max(1.0, abs(ref)):
                misses.append((row["problem"], value, ref))
            ms = row["multistart"][0]
            better += bool(np.isfinite(value) and (not np.isfinite(ms) or sense * value > sense * ms + MISS_J))
        lines.append(f"| {label(setting)} | {len(misses)} of {len(rows)} | {better} | "
                     f"{1e3 * float(np.median(times)):.0f} | {1e3 * max(times):.0f} |")
        lines += [f"|  | miss: {m}: {v:.6f} against {r:.6f} J | | | |" for m, v, r in misses]
    ms_times = [row["multistart"][1] for row in rows]
    failed = [r for r in rows if not np.isfinite(r["multistart"][0]) and np.isfinite(r["grid"])]
    default = label((SCREEN_POINTS, POLISHES_3D, TIED_POLISHES))
    lines += ["", f"The default: {default} (`optim.robot_screening.SCREEN_POINTS`, `TIED_POLISHES`, "
              "`optim.robot_problem.POLISHES_3D`). The settings differ only where the card has joint groups and "
              "the optimiser keeps left and right apart (the thesis card on a yawed or one-sided slope: 8 joint "
              "variables, 81 tied configurations); elsewhere no tied point is polished besides.",
              "", f"Multistart: median {1e3 * float(np.median(ms_times)):.0f} ms, slowest {1e3 * max(ms_times):.0f} "
              f"ms; no optimum where the grid has one on {len(failed)} of {len(rows)} problems.", ""]
    if failed:
        lines += [f"| problem | grid best J | {_values(rows)} |", "|---|---|" + "---|" * len(SETTINGS)]
        lines += [f"| {r['problem']} | {r['grid']:.6f} | " + " | ".join(
            f"{r['searches'][label(st)][0]:.6f}" for st in SETTINGS) + " |" for r in failed]
        lines.append("")
    differ = [r for r in rows if np.isfinite(r["multistart"][0]) and any(
        abs(r["searches"][label(st)][0] - r["multistart"][0]) > 1e-4 for st in SETTINGS)]
    if differ:
        lines += ["Where a search's value differs from the multistart's by more than 1e-4 J:", "",
                  f"| problem | multistart J | grid best J | {_values(rows)} |", "|---|---|---|" + "---|" * len(SETTINGS)]
        lines += [f"| {r['problem']} | {r['multistart'][0]:.6f} | {r['grid']:.6f} | " + " | ".join(
            f"{r['searches'][label(st)][0]:.6f}" for st in SETTINGS) + " |" for r in differ]
        lines.append("")
    earlier = sum("384/6" in r["searches"] for r in rows)
    if earlier:
        lines += [f"Of {earlier} problems the grid's values were read from the raw values of an earlier run (which "
                  "also hold its searches at 384 points); the settings' columns may come from separate runs, each "
                  "computed where the raw values lacked it.", ""]
    lines += [
              f"1-minute load average {load[0]:.2f} to {load[1]:.2f} during the runs (2 cores)." if load else
              "The rows were read from the raw values of earlier runs (the load of their runs not recorded; the "
              "machine, 2 cores, was shared: times are indicative only)."]
    return "\n".join(lines) + "\n"


def main(output_dir: str, quick: bool = False, cached: bool = False) -> None:
    """Run what the raw values (the JSON file) lack of every problem, then write the report;
    with ``cached``, the report of the problems the JSON file holds in full, running none."""
    out = Path(output_dir)
    out.mkdir(parents=True, exist_ok=True)
    raw = out / "search3d_sizing.json"
    done = {tuple(r["problem"]): r for r in map(_named, json.loads(raw.read_text()))} if raw.is_file() else {}
    load = [os.getloadavg()[0]]
    rows = []
    for problem in problems(quick):
        key = tuple(problem)
        complete = key in done and all(label(st) in done[key]["searches"] for st in SETTINGS)
        if cached and not complete:
            continue
        if not complete:
            done[key] = run_problem(problem, done.get(key))
            write_text(raw, json.dumps(list(done.values()), indent=1) + "\n")
            load.append(os.getloadavg()[0])
            print(done[key], flush=True)
        rows.append(done[key])
    text = report(rows, None if cached else (min(load), max(load)))
    write_text(out / "search3d_sizing.md", text)
    print(text)


def benchmark_rows(output_dir: str) -> None:
    """The benchmark's 3-D rows (:func:`studies.benchmark.robot3d.robot3d_section`, full sizes)
    with the 16-start multistart (``search=False``, as before the search) and as a user calls
    it (the search), in turn; writes ``OUTPUT_DIR/robot3d_before_after.md``."""
    from admissible_energy.dynamics.platform import load_platform
    from admissible_energy.optim import robot_problem

    from .robot3d import robot3d_section
    from .sizes import FULL

    original = robot_problem.optimise3d

    def multistart(*args, **kwargs):
        # The tied optimum of an asymmetric multistart passes its search positionally.
        if len(args) < 11:
            kwargs.setdefault("search", False)
        return original(*args, **kwargs)

    parts = []
    for label, patch in (("Before: the 16-start multistart (`search=False`)", True), ("After: the search", False)):
        load = os.getloadavg()[0]
        with mock.patch.object(robot_problem, "optimise3d", multistart) if patch else contextlib.nullcontext():
            section = robot3d_section(load_platform(), FULL)
        targets = [f"- {t.name}: {t.measured} ({t.verdict})" for t in section.summary["targets"]]
        parts += [f"# {label}", "", section.markdown, *targets, "",
                  f"1-minute load average {load:.2f} to {os.getloadavg()[0]:.2f} (2 cores, shared).", ""]
    write_text(Path(output_dir) / "robot3d_before_after.md", "\n".join(parts))


if __name__ == "__main__":
    if "benchmark" in sys.argv[2:]:
        benchmark_rows(sys.argv[1])
    else:
        main(sys.argv[1], "quick" in sys.argv[2:], "cached" in sys.argv[2:])
