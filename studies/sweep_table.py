"""The sweep's results table: one CSV line per task, appended as each task finishes.

The table is a :class:`studies.infra.results_table.ResultsTable` (append-only, fsync-ed lines,
a partial last line dropped on resume, a lock against two writers). Each row read back
is checked (:func:`check_row`): a task of the sweep's grid, not repeated, a known
status, and for an optimal row finite joint angles, values and verification figures.

Columns (one row per task; angles of the configuration in rad, energies in J):

``angle_deg, upper_link_m, lower_link_m, objective, indicator``
    The task (obstacle angle in degrees, link lengths in m).
``RE, RS, FS, FE``
    Optimal joint angles, rad (empty when the task failed).
``RE_deg, RS_deg, FS_deg, FE_deg``
    The same in degrees.
``value_J, Ta``
    Optimised indicator and T_a at the optimum, J (empty when the task failed).
``status``
    ``optimal`` (verified optimum), ``infeasible`` (no feasible start), ``failed``
    (no verified optimum) or ``error`` (the task could not be set up).
``solver_status, error``
    Solver status of the winning solve, or the failure status and its one-line reason.
``max_violation, binding_constraints, active_contacts, candidates, starts``
    Verification of the optimum: largest violation (m or rad), binding constraints and
    active contacts (``;``-separated), verified candidates, starts.
``solve_time_s, task_wall_s, worker, finished_utc``
    Time in the solver, wall time of the whole task in its worker, worker
    (``host:pid``), and when it finished (ISO 8601, UTC).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Callable, Iterator, Mapping

from admissible_energy.studies.infra.results_table import ResultsTable, RowError, TableSchema, format_line, parse

COLUMNS: tuple[str, ...] = (
    "angle_deg", "upper_link_m", "lower_link_m", "objective", "indicator",
    "RE", "RS", "FS", "FE", "RE_deg", "RS_deg", "FS_deg", "FE_deg",
    "value_J", "Ta", "status", "solver_status", "error",
    "max_violation", "binding_constraints", "active_contacts", "candidates", "starts",
    "solve_time_s", "task_wall_s", "worker", "finished_utc",
)
#: Task keys round angles to this many decimals of a degree and lengths to this many of a metre.
ANGLE_DECIMALS = 6
LENGTH_DECIMALS = 9
STATUSES = ("optimal", "infeasible", "failed", "error")
#: Columns an optimal row must hold as finite numbers.
OPTIMAL_NUMBERS = ("RE", "RS", "FS", "FE", "RE_deg", "RS_deg", "FS_deg", "FE_deg", "value_J", "Ta", "max_violation")
#: Columns that, where filled, must hold finite numbers.
OPTIONAL_NUMBERS = ("solve_time_s", "task_wall_s")

TaskKey = tuple[float, float, float, str, str]


def task_key(angle_deg: float, upper_m: float, lower_m: float, objective: str, indicator: str) -> TaskKey:
    """Identity of a task: rounded angle (deg) and lengths (m), objective and indicator."""
    return (round(float(angle_deg), ANGLE_DECIMALS), round(float(upper_m), LENGTH_DECIMALS),
            round(float(lower_m), LENGTH_DECIMALS), str(objective), str(indicator))


def row_key(row: Mapping[str, str]) -> TaskKey:
    """Task key of a table row."""
    numbers = [_finite(row, c) for c in ("angle_deg", "upper_link_m", "lower_link_m")]
    return task_key(*numbers, row["objective"], row["indicator"])


def check_row(row: Mapping[str, str]) -> None:
    """Raise :class:`RowError` if a row read back cannot be a row the sweep wrote."""
    status = row["status"]
    if status not in STATUSES:
        raise RowError(f"has status {status[:40]!r}; allowed: {', '.join(STATUSES)}")
    if status == "optimal":
        for column in OPTIMAL_NUMBERS:
            _finite(row, column)
        for column in ("candidates", "starts"):
            if not row[column].isdigit():
                raise RowError(f"has {column} {row[column][:40]!r}; an optimal row needs a whole number")
    elif not row["error"].strip():
        raise RowError(f"has status {status!r} but no error message")
    for column in OPTIONAL_NUMBERS:
        if row[column] != "":
            _finite(row, column)


def _finite(row: Mapping[str, str], column: str) -> float:
    text = row[column]
    try:
        value = float(text)
    except ValueError:
        raise RowError(f"has {column} {text[:40]!r}, not a number") from None
    if not math.isfinite(value):
        raise RowError(f"has {column} {text[:40]!r}, not a finite number")
    return value


SCHEMA = TableSchema(COLUMNS, row_key, check_row, "use a new --output directory")


class SweepTable(ResultsTable):
    """The results table of one sweep directory (see :class:`studies.infra.results_table.ResultsTable`).

    Parameters
    ----------
    path
        The CSV file.
    tasks
        Keys of the sweep's grid points; ``None`` accepts any.
    repair
        Drop bad rows (their tasks run again) instead of raising.
    locked
        Called once the table's lock is held, before it is read.
    """

    def __init__(self, path: str | Path, tasks: set | None = None, repair: bool = False,
                 locked: Callable[[], None] | None = None) -> None:
        super().__init__(path, SCHEMA, tasks, repair, locked)


def sweep_line(row: Mapping[str, object]) -> bytes:
    """One CSV line of a sweep row."""
    return format_line(SCHEMA, row)


def read_rows(path: str | Path) -> Iterator[dict[str, str]]:
    """Rows of a table (ignoring a partial last line), in file order, without locking it."""
    data = Path(path).read_bytes()
    rows, _ = parse(Path(path), data[: data.rfind(b"\n") + 1], SCHEMA)
    yield from rows.values()
