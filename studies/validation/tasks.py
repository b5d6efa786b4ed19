"""One climb of the validation study, as plain data any worker can run, and its table row.

A task carries only numbers and strings: the platform and the simulation parameters
travel as their TOML text, with the changes a sensitivity variant makes as (name, value)
pairs, so that a task runs the same on any worker (:func:`studies.infra.backends.run_unordered`).
A climb that cannot be set up (a part in the terrain), that diverges or whose impact the
timestep does not resolve is a row like any other, with its status and reason.
"""

from __future__ import annotations

import dataclasses
import datetime
import functools
import math
import os
import socket
import time
from typing import Mapping

from admissible_energy.dynamics.errors import AdmissibleError, InputError, PoseError, SimulationError, UnresolvedError
from admissible_energy.dynamics.platform import Platform, parse_platform
from admissible_energy.dynamics.simulation.parameters import SimulationParameters, parse_parameters

from admissible_energy.studies.infra.backends import QP_PRELOAD

#: Identity of a task: part, variant, case, slope angle, protocol, joints.
KEY_COLUMNS: tuple[str, ...] = ("part", "variant", "case", "angle_deg", "drive", "joints")
RESULT_COLUMNS: tuple[str, ...] = (
    "RE_deg", "RS_deg", "FS_deg", "FE_deg", "speed_m_s", "status", "outcome", "error",
    "T_model_J", "T_before_J", "T_after_J", "E_after_J", "E_settled_J",
    "Ta_J", "Ta_com_J", "Ta_ul_J", "Ta_locked_J", "T_post_locked_J", "matching_J",
    "height_gain_m", "U_g_J", "W_f_J", "W_f_run_J", "W_servo_J", "W_c_J", "W_joint_friction_J", "T_top_J",
    "predicted_active", "predicted_separated", "simulated_separated", "rear_separation_speed_m_s",
    "rear_lift_m", "slope_impulse_Ns", "predicted_slope_impulse_Ns",
    "second_impacts", "second_impact_loss_J", "other_contacts",
    "energy_closure_J", "compression_s", "duration_s", "steps", "wall_s", "cpu_s", "worker", "finished_utc",
)
COLUMNS: tuple[str, ...] = KEY_COLUMNS + RESULT_COLUMNS
ANGLE_DECIMALS = 6

#: A climb's prediction evaluates through the impact QP: its workers' forkserver imports it.
WORKER_PRELOAD_EXTRA = QP_PRELOAD


@dataclasses.dataclass(frozen=True)
class ClimbTask:
    """One simulated climb of the study.

    Attributes
    ----------
    part
        ``contact``, ``impact``, ``manoeuvre``, ``ability``, ``optimised``, ``sensitivity`` or
        ``drive_sensitivity``.
    variant
        Sensitivity variant (``baseline`` elsewhere).
    case
        Name of the configuration (``cfg017``, ``thesis_max``, ``opt40_max``...).
    q_deg
        Joint angles [RE, RS, FS, FE], degrees.
    angle_deg
        Slope angle, degrees.
    drive, joints
        Protocol and joint model.
    speed_m_s
        Approach speed of a coasting climb, m/s.
    slope_friction
        Slope friction coefficient, or ``None`` for the parameters'.
    platform_toml, params_toml
        The platform and simulation parameters as TOML text.
    platform_changes, params_changes
        ``(name, value)`` changes a variant makes to them.
    """

    part: str
    variant: str
    case: str
    q_deg: tuple[float, float, float, float]
    angle_deg: float
    drive: str
    joints: str
    speed_m_s: float
    slope_friction: float | None
    platform_toml: str
    params_toml: str
    platform_changes: tuple[tuple[str, float], ...] = ()
    params_changes: tuple[tuple[str, float], ...] = ()

    def key(self) -> tuple:
        """Identity of the task in the results table."""
        return task_key(self.part, self.variant, self.case, self.angle_deg, self.drive, self.joints)


def task_key(part: str, variant: str, case: str, angle_deg: float, drive: str, joints: str) -> tuple:
    """Identity of a task (the angle rounded to :data:`ANGLE_DECIMALS` decimals of a degree)."""
    return (str(part), str(variant), str(case), round(float(angle_deg), ANGLE_DECIMALS), str(drive), str(joints))


def row_key(row: Mapping[str, object]) -> tuple:
    """Identity of a table row."""
    return task_key(*(row[c] for c in KEY_COLUMNS))


#: Statuses a row can carry: a climb that ran (``ok``, or ``unfinished`` when it did not
#: reach its highest point in the simulated time) or why it has no result (``unresolved``:
#: the timestep does not resolve its impact).
STATUSES = ("ok", "unfinished", "pose", "diverged", "unresolved", "error")
#: Columns a climb that ran must hold as finite numbers.
CLIMB_NUMBERS = ("T_before_J", "T_after_J", "Ta_J", "height_gain_m", "U_g_J")


def check_row(row: Mapping[str, str]) -> None:
    """Raise :class:`studies.infra.results_table.RowError` if a row read back cannot be one the study wrote."""
    from admissible_energy.studies.infra.results_table import RowError, finite_cell

    if row["status"] not in STATUSES:
        raise RowError(f"has status {row['status'][:40]!r}; allowed: {', '.join(STATUSES)}")
    if row["status"] in ("ok", "unfinished"):
        for column in CLIMB_NUMBERS:
            finite_cell(row, column)
    elif not row["error"].strip():
        raise RowError(f"has status {row['status']!r} but no error message")


@functools.lru_cache(maxsize=16)
def _platform(text: str, changes: tuple[tuple[str, float], ...]) -> Platform:
    platform = parse_platform(text, origin="validation platform")
    return platform.replace(**dict(changes)) if changes else platform


@functools.lru_cache(maxsize=16)
def _params(text: str, changes: tuple[tuple[str, float], ...]) -> SimulationParameters:
    params = parse_parameters(text, origin="validation simulation parameters")
    return params.replace(**{name.replace(".", "__"): value for name, value in changes}) if changes else params


def run_task(task: ClimbTask) -> dict[str, object]:
    """Simulate one climb; a failure becomes the row's status (``pose``, ``diverged``, ``unresolved``,
    ``error``) and reason."""
    from admissible_energy.dynamics.simulation.climb import simulate_climb

    t0, cpu0 = time.perf_counter(), time.process_time()
    row: dict[str, object] = {c: getattr(task, c) for c in KEY_COLUMNS}
    row.update({f"{j}_deg": v for j, v in zip(("RE", "RS", "FS", "FE"), task.q_deg)})
    row["speed_m_s"] = task.speed_m_s
    try:
        result = simulate_climb(_platform(task.platform_toml, task.platform_changes),
                                _params(task.params_toml, task.params_changes),
                                [math.radians(v) for v in task.q_deg], math.radians(task.angle_deg), task.speed_m_s,
                                task.drive, task.joints, task.slope_friction, keep_recording=False)
    except PoseError as exc:
        row.update(status="pose", error=str(exc))
    except UnresolvedError as exc:
        row.update(status="unresolved", error=str(exc))
    except SimulationError as exc:
        row.update(status="diverged", error=str(exc))
    except (InputError, AdmissibleError) as exc:
        row.update(status="error", error=f"{type(exc).__name__}: {exc}")
    else:
        row.update(result_cells(result))
    row["wall_s"] = time.perf_counter() - t0
    # CPU time of this worker: what one climb costs on one core, whatever else shares the machine.
    row["cpu_s"] = time.process_time() - cpu0
    row["worker"] = f"{socket.gethostname()}:{os.getpid()}"
    row["finished_utc"] = datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")
    return row


def result_cells(result) -> dict[str, object]:
    """The result columns of a :class:`dynamics.simulation.result.ClimbResult`."""
    p = result.prediction
    slope = [v for k, v in result.impulses_Ns.items() if k.startswith("front") and k.endswith("slope")]
    landings = result.second_impacts
    return {
        "speed_m_s": result.speed_m_s, "status": result.status, "outcome": result.outcome, "error": "",
        "T_model_J": p.T_J, "T_before_J": result.T_before_J, "T_after_J": result.T_after_J,
        "E_after_J": result.E_after_J, "E_settled_J": result.E_settled_J,
        "Ta_J": p.Ta_J, "Ta_com_J": p.Ta_com_J, "Ta_ul_J": p.Ta_ul_J, "Ta_locked_J": p.Ta_locked_J,
        "T_post_locked_J": p.T_post_locked_J, "matching_J": p.matching_J,
        "height_gain_m": result.height_gain_m, "U_g_J": result.U_g_J, "W_f_J": result.W_f_J,
        "W_f_run_J": result.W_f_run_J, "W_servo_J": result.W_servo_J, "W_c_J": result.W_c_J,
        "W_joint_friction_J": result.W_joint_friction_J, "T_top_J": result.T_top_J,
        "predicted_active": ";".join(p.active_contacts), "predicted_separated": ";".join(p.separated()),
        "simulated_separated": ";".join(sorted({c.split("_")[0] + "_ground" for c in result.contacts_separated})),
        "rear_separation_speed_m_s": p.separation_speed_m_s["rear_ground"],
        "rear_lift_m": max(result.rear_lift_m.values()),
        "slope_impulse_Ns": sum(slope) / len(slope), "predicted_slope_impulse_Ns": p.impulses_Ns["front_slope"],
        "second_impacts": ";".join(f"{x.wheel}_{x.surface}@{x.t_s:.4f}s" for x in landings),
        "second_impact_loss_J": sum(x.energy_lost_J for x in landings),
        "other_contacts": ";".join(result.other_contacts),
        "energy_closure_J": result.energy_closure_J,
        "compression_s": result.t_compression_end_s - result.t_impact_s,
        "duration_s": result.duration_s, "steps": result.steps,
    }
