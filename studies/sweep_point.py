"""One point of a design sweep, as a worker runs it: the task's plain data, the line of
points a worker solves in order of obstacle angle (warm-started from one another in a
multistart sweep), and the row each point gives (:mod:`studies.sweep` runs them)."""

from __future__ import annotations

import dataclasses
import datetime
import functools
import math
import os
import socket
import time

import numpy as np

from admissible_energy.dynamics.errors import AdmissibleError, SolveError
from admissible_energy.dynamics.platform import JOINTS, Platform, parse_platform
from admissible_energy.dynamics.solver_output import SOLVER_LOCK

from .sweep_table import TaskKey, task_key

@dataclasses.dataclass(frozen=True)
class SweepTask:
    """One grid point, as plain data that any worker can run.

    Attributes
    ----------
    angle_deg
        Obstacle angle, degrees.
    upper_link_m, lower_link_m
        Link lengths of both limbs, m.
    objective
        ``"max"`` or ``"min"``.
    indicator
        ``"Ta"``, ``"Ta_com"`` or ``"Ta_ul"``.
    platform_toml
        The platform description's TOML text.
    n_starts
        Deterministic starts of a multistart, or ``None``: the grid search of
        :func:`optim.solve.optimise` (:mod:`optim.search`).
    log_path
        File that keeps the solver's chatter (appended), or ``""`` to drop it.
    """

    angle_deg: float
    upper_link_m: float
    lower_link_m: float
    objective: str
    indicator: str
    platform_toml: str
    n_starts: int | None
    log_path: str = ""

    def key(self) -> TaskKey:
        """Identity of the task in the results table."""
        return task_key(self.angle_deg, self.upper_link_m, self.lower_link_m, self.objective, self.indicator)


@functools.lru_cache(maxsize=8)
def parsed_platform(platform_toml: str) -> Platform:
    """The validated platform of a platform file's TOML text (parsed once per process: cached)."""
    return parse_platform(platform_toml, origin="sweep platform")


@functools.lru_cache(maxsize=8)
def _sized_platform(platform_toml: str, upper_link_m: float, lower_link_m: float) -> Platform:
    """The platform with a grid point's link lengths, checked once per line of points (its
    checks took a quarter of a point's time when made at every point)."""
    from admissible_energy.optim.link_lengths import with_link_lengths

    return with_link_lengths(parsed_platform(platform_toml), upper_link_m, lower_link_m)


@functools.lru_cache(maxsize=4)
def _keep_solver_log(path: str) -> None:
    """Send this process's solver chatter to ``path`` (once per process and file)."""
    from admissible_energy.dynamics.solver_output import log_to_file

    log_to_file(path)


@dataclasses.dataclass(frozen=True)
class SweepLine:
    """Grid points that share their link lengths and objective, in order of obstacle angle:
    one task of a worker, whose points are solved one after the other.

    Attributes
    ----------
    points
        The points to solve, in order.
    warm
        Optimum (rad) of the grid point before the first one, where a resumed sweep has
        it in its table: the first point is then warm-started from it, exactly as in an
        uninterrupted sweep.
    """

    points: tuple[SweepTask, ...]
    warm: tuple[float, ...] | None = None


def run_line(line: SweepLine) -> list[dict[str, object]]:
    """Optimise the points of a line in order; a failure becomes that point's row.

    Without ``n_starts`` (the default) every point is the grid search of
    :func:`optim.solve.optimise`, alone (it needs no neighbour's optimum; its time against
    the multistart's: ``studies/benchmark/sweep_timing.py``). With ``n_starts``, the first point is solved from the
    deterministic and screened starts; each later one from the previous point's optimum
    (the optimal configuration changes little from one obstacle angle to the next) and the
    screened starts of its own angle. Every optimum is verified as usual.
    """
    rows, warm = [], None if line.warm is None else np.array(line.warm)
    for task in line.points:
        row, warm = _run_point(task, warm)
        rows.append(row)
    return rows


def run_task(task: SweepTask) -> dict[str, object]:
    """Optimise one grid point from its starts (no warm start); see :func:`run_line`."""
    return _run_point(task, None)[0]


def _run_point(task: SweepTask, warm: np.ndarray | None) -> tuple[dict[str, object], np.ndarray | None]:
    """The row of one grid point, and its optimum (``None`` if it has none)."""
    from admissible_energy.dynamics.compiler import default_jit
    from admissible_energy.optim.screening import screened_starts
    from admissible_energy.optim.solve import nlp_parameters, optimise

    if task.log_path:
        _keep_solver_log(task.log_path)
    t0 = time.perf_counter()
    row: dict[str, object] = {
        "angle_deg": task.angle_deg, "upper_link_m": task.upper_link_m, "lower_link_m": task.lower_link_m,
        "objective": task.objective, "indicator": task.indicator, "starts": task.n_starts,
        "worker": f"{socket.gethostname()}:{os.getpid()}",
    }
    optimum = None
    with SOLVER_LOCK:
        try:
            platform = _sized_platform(task.platform_toml, task.upper_link_m, task.lower_link_m)
            angle = math.radians(task.angle_deg)
            starts, jit = None, default_jit()
            if warm is not None and task.n_starts is not None:
                sense = 1.0 if task.objective == "max" else -1.0
                P = nlp_parameters(platform, angle, platform.speed_m_s, sense)
                screened = screened_starts(platform, P, sense, task.indicator, jit=jit)
                starts = np.vstack([warm, screened])
                row["starts"] = len(starts)
            result = optimise(platform, task.objective, angle, task.indicator, n_starts=task.n_starts, starts=starts,
                              jit=jit)
        except SolveError as exc:
            status = "infeasible" if "Infeasible" in exc.status else "failed"
            row.update(status=status, solver_status=exc.status, error=str(exc))
        except AdmissibleError as exc:
            row.update(status="error", solver_status=type(exc).__name__, error=str(exc))
        else:
            optimum = result.q_rad
            row.update(
                {j: float(v) for j, v in zip(JOINTS, result.q_rad)},
                **{f"{j}_deg": math.degrees(v) for j, v in zip(JOINTS, result.q_rad)},
                value_J=result.value_J, Ta=result.indicators.Ta, status="optimal", solver_status=result.status,
                max_violation=result.max_violation, binding_constraints=";".join(result.binding_constraints),
                active_contacts=";".join(result.indicators.active_contacts), candidates=result.candidates,
                solve_time_s=result.solve_time_s,
            )
            if warm is None or task.n_starts is None:
                row["starts"] = result.starts  # the grid search: the grid points polished
    row["task_wall_s"] = time.perf_counter() - t0
    row["finished_utc"] = datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")
    return row, optimum
