"""Running the validation study: parallel, resumable, then analysed and reported.

Tasks (:mod:`studies.validation.tasks`) run through :func:`studies.infra.backends.run_unordered`
(serial, processes or Dask); each finished climb is appended to ``DIR/validation.csv``
at once (the sweep's append-only table, :class:`studies.sweep_table.SweepTable`), so an
interrupted study resumes where it stopped. ``DIR/validation.json`` records the grid, the
seed and the SHA-256 of the platform and simulation parameters; a resumed study must use
the same. The report and figures are written from the table at the end. Every file
enters the folder's ``manifest.json`` (:mod:`studies.infra.manifest`) with the platform and
the software, as a sweep's do.
"""

from __future__ import annotations

import dataclasses
import datetime
import hashlib
import json
import math
import sys
import time
from pathlib import Path

from admissible_energy.dynamics.errors import InputError
from admissible_energy.dynamics.files import read_small_text
from admissible_energy.dynamics.platform import MAX_PLATFORM_BYTES, Platform, default_platform_path, parse_platform
from admissible_energy.dynamics.simulation.parameters import MAX_FILE_BYTES, default_parameters_path, parse_parameters

from admissible_energy.studies.infra import manifest
from admissible_energy.studies.infra.atomic import write_text
from admissible_energy.studies.infra.backends import check_execution, run_unordered
from admissible_energy.studies.infra.manifest import platform_identity
from admissible_energy.studies.infra.provenance import simulation_versions, version_changes
from admissible_energy.studies.infra.results_table import ResultsTable, TableSchema
from .grid import GRIDS, ValidationSpec, build_tasks
from .tasks import COLUMNS, ClimbTask, check_row, row_key, run_task

TABLE_NAME = "validation.csv"
META_NAME = "validation.json"
#: The command the folder's manifest names for the study's files.
COMMAND = "admissible validate"


@dataclasses.dataclass(frozen=True)
class ValidationRun:
    """What a validation run did.

    Attributes
    ----------
    table
        The results table.
    tasks, resumed, ran, failed
        Climbs of the study, already in the table, simulated by this run, and without a
        result (pose, diverged, unresolved, error) in the table.
    repaired
        Bad rows dropped from the table (``repair=True``), whose climbs ran again.
    wall_time_s
        Wall time of this run, s.
    climbs_wall_s
        Wall time of the climbs of this run (from the first to the last finished), s.
    outputs
        Report and figures written.
    """

    table: Path
    tasks: int
    resumed: int
    ran: int
    failed: int
    repaired: int
    wall_time_s: float
    climbs_wall_s: float
    outputs: tuple[Path, ...]


def _read(path: str | None, default: Path, what: str, limit: int) -> str:
    return read_small_text(default if path is None else path, what, limit)


def optimised_configurations(platform: Platform, speed_m_s: float,
                             angles: tuple[float, ...]) -> dict[str, tuple[tuple[float, ...], tuple[float, ...]]]:
    """Optima of T_a from :func:`optim.solve.optimise`: the 40-degree optima at every angle (the
    thesis's choice) and each angle's own optima; case name -> (q in degrees, angles)."""
    from admissible_energy.optim.solve import optimise

    out: dict[str, tuple[tuple[float, ...], tuple[float, ...]]] = {}
    if not angles:
        return out
    for objective in ("max", "min"):
        best = optimise(platform, objective, math.radians(40.0), speed_m_s=speed_m_s)
        out[f"opt40_{objective}"] = (tuple(math.degrees(v) for v in best.q_rad), angles)
        for angle in angles:
            if angle != 40.0:
                own = optimise(platform, objective, math.radians(angle), speed_m_s=speed_m_s)
                out[f"opt{angle:g}_{objective}"] = (tuple(math.degrees(v) for v in own.q_rad), (angle,))
    return out


def run_validation(spec: ValidationSpec, output_dir: str | Path, backend: str = "processes",
                   workers: int | None = None, scheduler: str | None = None, progress: bool = True,
                   report: bool = True, plots: bool = True, platform_path: str | None = None,
                   params_path: str | None = None, repair: bool = False) -> ValidationRun:
    """Run (or resume) the study into ``output_dir`` and write its report."""
    from .grid import approach_speed

    t0 = time.perf_counter()
    check_execution(backend, workers, scheduler)
    size = spec.size()
    platform_toml = _read(platform_path, default_platform_path(), "platform", MAX_PLATFORM_BYTES)
    params_toml = _read(params_path, default_parameters_path(), "simulation parameters", MAX_FILE_BYTES)
    platform = parse_platform(platform_toml, origin=platform_path or "built-in platform")
    params = parse_parameters(params_toml, origin=params_path or "built-in simulation parameters")
    out = Path(output_dir)
    optimised = (optimised_configurations(platform, approach_speed(platform, params), size.optimised_angles)
                 if "optimised" in spec.parts else {})
    tasks = build_tasks(spec, platform, params, platform_toml, params_toml, optimised)
    schema = TableSchema(COLUMNS, row_key, check_row)
    claim = lambda: _check_meta(out, spec, platform_toml, params_toml)  # noqa: E731 - under the table's lock
    with ResultsTable(out / TABLE_NAME, schema, {t.key() for t in tasks}, repair, claim) as table:
        todo = [t for t in tasks if t.key() not in table.rows]
        if todo:
            _check_versions(out)
        climbs_wall = _run(table, todo, len(tasks), backend, workers, scheduler, progress)
        rows = [table.rows[t.key()] for t in tasks]
        repaired = len(table.dropped)
        runs = _record_run(out, len(todo), climbs_wall, time.perf_counter() - t0, backend, workers)
        # Under the table's lock, with the rows written: the digests of the finished files.
        identity = platform_identity(platform.name, platform_toml)
        manifest.record(out, [out / TABLE_NAME, out / META_NAME], COMMAND, identity)
    outputs: tuple[Path, ...] = ()
    if report:
        from .report import write_report

        sources = (f"`{platform_path}`" if platform_path else "the built-in calibrated description",
                   f"`{params_path}`" if params_path else "the built-in `dynamics/descriptions/thesis_platform/thesis_simulation.toml`")
        outputs = write_report(rows, out, spec, platform, params, runs, sources, plots)
        manifest.record(out, list(outputs), COMMAND, identity)
    failed = sum(1 for r in rows if r["status"] not in ("ok", "unfinished"))
    return ValidationRun(out / TABLE_NAME, len(tasks), len(tasks) - len(todo), len(todo), failed, repaired,
                         time.perf_counter() - t0, climbs_wall, outputs)


def _run(table: ResultsTable, todo: list[ClimbTask], total: int, backend: str, workers: int | None,
         scheduler: str | None, progress: bool) -> float:
    from tqdm import tqdm

    start = time.perf_counter()
    with tqdm(total=total, initial=total - len(todo), unit="climb", desc="validate", file=sys.stderr,
              disable=None if progress else True, dynamic_ncols=True) as bar:
        try:
            for _, row in run_unordered(run_task, todo, backend, workers, scheduler):
                table.append(row)
                bar.update(1)
        except BaseException:
            bar.leave = False  # an error line follows: the bar makes way for it
            raise
    return time.perf_counter() - start


def _record_run(out: Path, climbs: int, climbs_wall_s: float, wall_s: float, backend: str,
                workers: int | None) -> list[dict]:
    """Add this run to the study's history in ``DIR/validation.json``; returns every run so far."""
    from admissible_energy.studies.infra.backends import available_cores

    path = out / META_NAME
    meta = json.loads(path.read_text(encoding="utf-8"))
    if climbs:
        meta.setdefault("runs", []).append({
            "finished_utc": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
            "climbs": climbs, "climbs_wall_s": climbs_wall_s, "wall_s": wall_s, "backend": backend,
            "workers": 1 if backend == "serial" else workers or available_cores(), "versions": simulation_versions()})
        write_text(path, json.dumps(meta, indent=2) + "\n")
    return meta.get("runs", [])


def _check_versions(out: Path) -> None:
    """Refuse to add climbs to a study simulated with other library versions (a finished
    study can still be reported again)."""
    recorded = json.loads((out / META_NAME).read_text(encoding="utf-8")).get("versions")
    differ = version_changes(recorded, simulation_versions(), "study")
    if differ is None:
        return
    raise InputError(f"--output {str(out)!r} holds a validation study simulated with other library versions "
                     f"({differ}); its climbs and new ones would mix: use a new --output")


def _check_meta(out: Path, spec: ValidationSpec, platform_toml: str, params_toml: str) -> None:
    """Record what the study runs on in ``DIR/validation.json``, or check a resumed one against it."""
    meta = {
        "grid": spec.grid, "grid_size": dataclasses.asdict(GRIDS[spec.grid]), "seed": spec.seed,
        "platform_sha256": hashlib.sha256(platform_toml.encode("utf-8")).hexdigest(),
        "simulation_parameters_sha256": hashlib.sha256(params_toml.encode("utf-8")).hexdigest(),
        # Climbs simulated by other MuJoCo or toolkit versions must not be mixed in one table.
        "versions": simulation_versions(),
    }
    path = out / META_NAME
    if (out / TABLE_NAME).exists() and not path.exists():
        raise InputError(f"{str(out / TABLE_NAME)!r} has no {META_NAME} beside it, so the study its rows belong to "
                         "is unknown; use a new --output directory (or restore the record)")
    if path.exists():
        try:
            old = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError, UnicodeDecodeError):
            old = None
        if not isinstance(old, dict):
            raise InputError(f"{str(path)!r} is not a validation record; use a new --output directory")
        for key in ("grid", "seed", "platform_sha256", "simulation_parameters_sha256"):
            if old.get(key) != meta[key]:
                raise InputError(f"--output {str(out)!r} holds a validation study with another {key.split('_sha')[0]} "
                                 f"({str(old.get(key))[:16]}); resume with the same options or use a new --output")
        return
    write_text(path, json.dumps(meta, indent=2) + "\n")
