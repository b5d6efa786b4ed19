"""Sweeps of any robot card in 3-D: verified optima over slope angle and yaw.

``admissible sweep --robot CARD.toml --angles 20:60:5 [--yaws 0:60:4] [--side left]
[--passive JOINT] [--param NAME=START:STOP:COUNT ...] --output DIR`` optimises the card's
given joints (left and right apart unless the slope is symmetric) at every (angle, yaw,
objective, design parameter values) of the grid: any ``[parameters]`` entry of the card
is a design variable (:mod:`dynamics.robot.parameter_values`). One task
is one grid point, run through :func:`studies.infra.backends.run_unordered`; a task carries
the card's path and plain numbers, and builds its NLP in its worker. A failed or
infeasible optimisation is a row like any other, with its status.

Results go to ``DIR/robot_sweep.csv``, one fsync-ed line per finished task
(:class:`studies.infra.results_table.ResultsTable`, as the planar sweep's), so an interrupted run
keeps every finished row and running the same command again skips them; rows read back
are validated. ``DIR/robot_sweep.json`` records the card (SHA-256 of card and URDF), the
grid, the roles, the side, the starts and the software versions; a resumed sweep must
match it. Both files enter the folder's ``manifest.json`` as the planar sweep's do
(:func:`studies.sweep_meta.record_in_manifest`).
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
import itertools
import math
import time
from typing import Sequence

from admissible_energy.dynamics.errors import AdmissibleError, InputError, RunError, SolveError
from admissible_energy.dynamics.solver_output import SOLVER_LOCK

from admissible_energy.studies.infra.atomic import output_folder
from admissible_energy.studies.infra.backends import QP_PRELOAD, check_execution, run_unordered
from admissible_energy.studies.cli.ranges import check_angles_deg, named_values, parse_range

TABLE_NAME = "robot_sweep.csv"
META_NAME = "robot_sweep.json"
OBJECTIVES = {"max": ("max",), "min": ("min",), "both": ("max", "min")}


@dataclasses.dataclass(frozen=True)
class RobotTask:
    """One grid point as plain data."""

    robot: str
    passive: str
    locked: str
    angle_deg: float
    yaw_deg: float
    side: str
    objective: str
    indicator: str
    n_starts: int
    #: Design parameters set to other values than the card's: ``(name, value)``, SI units.
    params: tuple[tuple[str, float], ...] = ()

    def key(self) -> tuple:
        return (round(self.angle_deg, 6), round(self.yaw_deg, 6), self.objective,
                *(_round(v) for _, v in self.params))


def _round(value: float) -> float:
    """A parameter value as a key: 9 significant digits (lengths of um, masses of ug)."""
    return float(f"{value:.9g}")


def parse_params(texts: Sequence[str] | None, card) -> tuple[tuple[str, tuple[float, ...]], ...]:
    """``--param NAME=START:STOP:COUNT`` (repeatable) as ``((name, values), ...)`` in card
    order, every value checked against the card
    (:func:`dynamics.robot.parameter_values.check_parameter_value`) and every corner of the
    grid describing wheels that can spin so (:func:`~dynamics.robot.parameter_values.check_wheels`:
    ``m r^2`` grows with radius and mass, so the corners bound the grid)."""
    from admissible_energy.dynamics.robot.parameter_values import check_parameter_value, parameter_vector

    out = {}
    for name, values in named_values(texts, "--param", "NAME=START:STOP:COUNT or NAME=VALUE").items():
        if name in RESERVED_COLUMNS or name.endswith("_deg"):
            raise InputError(f"--param names {name!r}, which is also a column of {TABLE_NAME}; give the card's "
                             "parameter another name")
        grid = parse_range(values, f"--param {name}")
        out[name] = tuple(check_parameter_value(card, name, v) for v in grid)
    order = [p.name for p in card.parameters]
    ordered = tuple(sorted(out.items(), key=lambda item: order.index(item[0])))
    for corner in itertools.product(*((v[0], v[-1]) for _, v in ordered)):
        parameter_vector(card, dict(zip((n for n, _ in ordered), corner)))
    return ordered


def uses_robot(args: argparse.Namespace) -> bool:
    """Whether the sweep is a 3-D robot sweep."""
    if args.robot or args.yaws or args.side != "both" or args.passive or args.locked or getattr(args, "param", None):
        if args.platform or args.upper_link or args.lower_link:
            raise InputError("--platform, --upper-link and --lower-link belong to the planar sweep; a 3-D sweep "
                             "(--robot, --yaws, --side) runs over angles and yaws of one card")
        return True
    return False


#: A 3-D optimum is verified through the impact QP: the workers' forkserver imports it.
WORKER_PRELOAD_EXTRA = QP_PRELOAD


def run_task(task: RobotTask) -> dict:
    """Optimise one grid point; a failure becomes the row's status."""
    from admissible_energy.optim.robot_problem import optimise3d

    from admissible_energy.dynamics.robot.parameter_values import parameter_vector
    from admissible_energy.dynamics.robot.terrain import Terrain

    from admissible_energy.studies.cli.robot_commands import load_robot

    t0 = time.perf_counter()
    row: dict = {"angle_deg": task.angle_deg, "yaw_deg": task.yaw_deg, "side": task.side,
                 "objective": task.objective, "indicator": task.indicator, **dict(task.params)}
    try:
        card = load_robot(argparse.Namespace(robot=task.robot, passive=task.passive, locked=task.locked))
        terrain = Terrain(math.radians(task.angle_deg), math.radians(task.yaw_deg), task.side)
        p = parameter_vector(card, dict(task.params))
        with SOLVER_LOCK:
            result = optimise3d(card, terrain, task.objective, task.indicator, n_starts=task.n_starts, p=p)
    except SolveError as exc:
        row.update(status="infeasible" if "Infeasible" in exc.status else "failed", error=str(exc))
    except AdmissibleError as exc:
        row.update(status="error", error=str(exc))
    else:
        ind = result.indicators
        row.update({f"{n}_deg": math.degrees(v) for n, v in ind.pose.joints.items()})
        row.update(status="optimal", value_J=result.value_J, Ta=ind.Ta, Ta_ul=ind.Ta_ul, Ta_com=ind.Ta_com, T=ind.T,
                   first_contact=";".join(ind.pose.touching), active_contacts=";".join(ind.active_contacts),
                   binding_constraints=";".join(result.binding_constraints), solver=result.solver,
                   max_violation=result.max_violation, solve_time_s=result.solve_time_s)
    row["task_wall_s"] = time.perf_counter() - t0
    return row


#: Columns of every row; the card's joint angles (``<joint>_deg``) follow them.
FIXED_COLUMNS = ("angle_deg", "yaw_deg", "side", "objective", "indicator", "status", "error", "value_J", "Ta",
                 "Ta_ul", "Ta_com", "T", "first_contact", "active_contacts", "binding_constraints", "solver",
                 "max_violation", "solve_time_s", "task_wall_s")
STATUSES = ("optimal", "infeasible", "failed", "error")
#: Columns a design parameter's column may not take (its values would overwrite them).
RESERVED_COLUMNS = FIXED_COLUMNS + ("row_sha256",)
#: Grid fields of the record, in the order compared, with the option that sets each.
GRID_OPTIONS = (("angles_deg", "--angles"), ("yaws_deg", "--yaws"), ("objectives", "--objective"),
                ("indicator", "--indicator"), ("starts", "--starts"), ("side", "--side"),
                ("roles", "--passive/--locked"), ("params", "--param"))


def _row_key(params: Sequence[str]):
    """The key of a row read back: grid point and the swept parameters' values."""
    def key(row) -> tuple:
        return (round(float(row["angle_deg"]), 6), round(float(row["yaw_deg"]), 6), str(row["objective"]),
                *(_round(float(row[name])) for name in params))

    return key


def _check_row(row) -> None:
    from admissible_energy.studies.infra.results_table import RowError, finite_cell

    if row["status"] not in STATUSES:
        raise RowError(f"has status {row['status'][:40]!r}; allowed: {', '.join(STATUSES)}")
    numbers = ["value_J", "Ta", "max_violation"] + [c for c in row if c.endswith("_deg") and c not in ("angle_deg", "yaw_deg")]
    for column in numbers if row["status"] == "optimal" else ():
        finite_cell(row, column)
    if row["status"] != "optimal" and not row["error"].strip():
        raise RowError(f"has status {row['status']!r} but no error message")


def _schema(card, params: Sequence[str] = ()):
    from admissible_energy.studies.infra.results_table import TableSchema

    columns = FIXED_COLUMNS + tuple(params) + tuple(f"{name}_deg" for name in (*card.given, *card.settling))
    return TableSchema(columns, _row_key(params), _check_row)


def _record(args: argparse.Namespace, card, angles: tuple, yaws: tuple, params: tuple = ()) -> dict:
    from admissible_energy.studies.infra.provenance import versions
    from .sweep_meta import FORMAT

    text = card.urdf.text + json.dumps({k: str(v.value) for k, v in card.quantities.items()}, sort_keys=True)
    return {
        "format": FORMAT,
        "platform": {"name": card.name, "source": args.robot or "thesis_platform",
                     "sha256": hashlib.sha256(text.encode("utf-8")).hexdigest()},
        "grid": {"angles_deg": list(angles), "yaws_deg": list(yaws), "objectives": list(OBJECTIVES[args.objective]),
                 "indicator": args.indicator, "starts": args.starts, "side": args.side,
                 "roles": {n: j.role for n, j in card.joints.items()},
                 **({"params": {name: list(values) for name, values in params}} if params else {})},
        "versions": versions(),
    }


def run_robot_sweep(args: argparse.Namespace) -> int:
    """``admissible sweep --robot ...``: resumable like the planar sweep (a record that a
    resume must match, rows validated when read back, one fsync-ed line per task)."""
    from admissible_energy.optim.problems import INDICATORS_3D, MAX_STARTS

    from admissible_energy.studies.infra.results_table import ResultsTable
    from admissible_energy.studies.cli.robot_commands import card_warnings, load_robot
    from .sweep_meta import check_or_record, record_in_manifest

    if not 1 <= args.starts <= MAX_STARTS:
        raise InputError(f"--starts is {args.starts}; it must be a whole number from 1 to {MAX_STARTS}")
    # Refused here, not by every task: a sweep of an indicator the 3-D model lacks is bad input, not failed points.
    if args.indicator not in INDICATORS_3D:
        raise InputError(f"--indicator is {args.indicator!r}; allowed for a robot card in 3-D: "
                         f"{', '.join(INDICATORS_3D)}")
    angles = check_angles_deg(parse_range(args.angles, "--angles"), "--angles")
    yaws = parse_range(args.yaws, "--yaws") if args.yaws else (0.0,)
    for yaw in yaws:
        if not abs(yaw) < 90.0:
            raise InputError(f"--yaws holds {yaw:g}; a yaw must lie in (-90, 90) degrees")
    check_execution(args.backend, args.workers, args.scheduler)
    card = load_robot(args)
    card_warnings(card)
    params = parse_params(getattr(args, "param", None), card)
    names = tuple(name for name, _ in params)
    tasks = [RobotTask(args.robot or "thesis_platform", args.passive or "", args.locked or "", a, y, args.side, o,
                       args.indicator, args.starts, tuple(zip(names, values)))
             for values in itertools.product(*(v for _, v in params))
             for a in angles for y in yaws for o in OBJECTIVES[args.objective]]
    keys = {t.key() for t in tasks}
    if len(keys) != len(tasks):
        raise InputError("the sweep grid repeats a point (angles or yaws closer than 1e-6 deg, or parameter values equal "
                         "to 9 significant digits); use distinct values")
    out = output_folder(args.output)
    record = _record(args, card, angles, yaws, params)
    table_path = out / TABLE_NAME
    t0 = time.perf_counter()
    claim = lambda: check_or_record(out, table_path, record, META_NAME, GRID_OPTIONS)  # noqa: E731
    with ResultsTable(table_path, _schema(card, names), keys, getattr(args, "repair", False), claim) as table:
        todo = [t for t in tasks if t.key() not in table.rows]
        for _, row in run_unordered(run_task, todo, args.backend, args.workers, args.scheduler):
            table.append(row)
        failed = sum(1 for t in tasks if table.rows[t.key()]["status"] != "optimal")
        record_in_manifest(out, table_path, record, META_NAME)
    print(f"wrote {table_path}: {len(tasks)} tasks ({len(tasks) - len(todo)} resumed, {len(todo)} run, "
          f"{failed} without a verified optimum) in {time.perf_counter() - t0:.1f} s")
    if failed == len(tasks):
        raise RunError(f"no grid point of the sweep has a verified optimum ({failed} failed or infeasible; "
                       f"reasons in {table_path})")
    return 0
