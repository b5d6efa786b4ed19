"""The whole calibration: both conventions, cross-validation, plausibility, ensemble.

:func:`calibrate` fits the base platform (its own wheel-spin convention, the default)
in this process, then runs every other fit as a :class:`~optim.calibration.tasks.Task`
through ``map_tasks`` (serial by default; :mod:`studies.calibration_study` hands it a
process pool):

- the nominal fit under the other wheel-spin convention;
- leave-one-out fits under both conventions (:mod:`optim.calibration.crossval`);
- for each parameter off its plausible range, a fit holding it in range; and the fit
  with the minimum's discrepancy made as small as the other data allow;
- the ensemble members (:mod:`optim.calibration.ensemble`).

Where no platform within the plausible ranges meets every datum, the data in conflict
are found by a deletion filter over the data (an irreducible infeasible set,
:func:`optim.calibration.tasks.conflicting_data`).
"""

from __future__ import annotations

import dataclasses
import time
from typing import Any, Callable, Iterable, Iterator, Mapping

from admissible_energy.dynamics.platform import Platform, to_toml

from . import parameters as prm
from .crossval import LooRow, loo_rows
from .data import DATA
from .ensemble import ENSEMBLE_SIZE, EXTRA_DRAWS, Ensemble, select
from .fit import Fit, fit
from .plausibility import PlausibilityRow, plausibility_rows
from .problem import calibration_nlp
from .tasks import Task, fit_summary, run_task, task_cuts

MapTasks = Callable[[Callable[[Task], dict], Iterable[Task]], Iterator[tuple[Task, dict]]]
#: Prior widths of the minimum's discrepancy (deg) of the fits that show what a smaller one
#: costs; the last makes it as small as the other data allow.
DISCREPANCY_SDS_DEG = (0.5, 0.1)


def serial_map(fn: Callable[[Task], dict], tasks: Iterable[Task]) -> Iterator[tuple[Task, dict]]:
    """Run the tasks one after the other in this process."""
    for task in tasks:
        yield task, fn(task)


@dataclasses.dataclass(frozen=True)
class ConventionResult:
    """The nominal fit and cross-validation under one wheel-spin convention."""

    spins: str
    nominal: Mapping[str, Any]
    loo: tuple[LooRow, ...]


@dataclasses.dataclass(frozen=True)
class CalibrationResult:
    """Everything :func:`calibrate` found.

    Attributes
    ----------
    base
        The estimated platform the fits start from (its convention is the default).
    fit
        The nominal fit (default convention, all data): the calibrated platform.
    nominal
        Its outcome as plain data (checks through the impact QP and the optimiser).
    conventions
        Nominal fit and leave-one-out table under each convention, ``"locked"``/``"free"``.
    plausibility
        The plausibility table of the nominal fit.
    conflict
        Data that no platform within the plausible ranges meets together (an
        irreducible infeasible set), empty if every datum can be met there.
    tradeoff
        ``(prior width (deg), outcome)`` of fits with a narrower prior on the minimum's
        discrepancy than the nominal one, the last bringing the minimiser set as close to
        the published minimum as the other data allow.
    ensemble
        The ensemble of platforms (default convention).
    timings_s
        Wall time of each phase, s, and ``"cpu"``: CPU time of this process and of every task.
    """

    base: Platform
    fit: Fit
    nominal: Mapping[str, Any]
    conventions: Mapping[str, ConventionResult]
    plausibility: tuple[PlausibilityRow, ...]
    conflict: tuple[str, ...]
    tradeoff: tuple[tuple[float, Mapping[str, Any]], ...]
    ensemble: Ensemble
    timings_s: Mapping[str, float]

    @property
    def platform(self) -> Platform:
        return self.fit.platform

    @property
    def default_spins(self) -> str:
        return "locked" if self.base.spins_locked else "free"

    @property
    def closest_min(self) -> Mapping[str, Any]:
        return self.tradeoff[-1][1]

    @property
    def loo(self) -> tuple[LooRow, ...]:
        return self.conventions[self.default_spins].loo


def calibrate(base: Platform, run: str = "calibrated", map_tasks: MapTasks = serial_map,
              ensemble_size: int = ENSEMBLE_SIZE) -> CalibrationResult:
    """Calibrate ``base`` (see the module docstring); ``run`` labels the calibrated values'
    sources.

    Raises
    ------
    SolveError
        If the nominal fit fails.
    """
    from admissible_energy.dynamics.platform import require_platform

    base = require_platform(base, "base")
    timings: dict[str, float] = {}
    cpu0 = time.process_time()
    t0 = time.perf_counter()
    nlp = calibration_nlp(base)
    timings["build"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    nominal = fit(nlp, run)
    nominal_outcome = fit_summary(nominal)
    timings["nominal fit"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    tasks = _tasks(base, nominal, run, ensemble_size)
    outcomes = [(task, outcome) for task, outcome in map_tasks(run_task, tasks)]
    timings["fits in parallel"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    default = "locked" if base.spins_locked else "free"
    other = "free" if base.spins_locked else "locked"
    by_key = {_key(task): outcome for task, outcome in outcomes}
    conventions = {
        default: ConventionResult(default, nominal_outcome, tuple(loo_rows(nominal_outcome, {
            d.name: by_key[(default, "loo", d.name)] for d in DATA}))),
    }
    other_nominal = by_key[(other, "nominal", "")]
    conventions[other] = ConventionResult(other, other_nominal, tuple(loo_rows(other_nominal, {
        d.name: by_key[(other, "loo", d.name)] for d in DATA})))
    held = {name: outcome for (spins, kind, name), outcome in by_key.items() if kind == "held"}
    rows = tuple(plausibility_rows(nlp, nominal, held))
    conflict = () if by_key[(default, "plausible", "")].get("ok") else tuple(by_key[(default, "conflict", "")]["conflict"])
    members = [outcome for (spins, kind, _), outcome in by_key.items() if kind == "member"]
    ensemble = select(members, ensemble_size)
    timings["analysis"] = time.perf_counter() - t0
    # CPU time, which does not depend on what else shares the cores: this process's and the tasks'.
    timings["cpu"] = time.process_time() - cpu0 + sum(o.get("cpu_seconds", 0.0) for _, o in outcomes)
    tradeoff = tuple((sd, by_key[(default, "discrepancy", f"{sd:g}")]) for sd in DISCREPANCY_SDS_DEG)
    return CalibrationResult(base, nominal, nominal_outcome, conventions, rows, conflict, tradeoff, ensemble, timings)


def _key(task: Task) -> tuple[str, ...]:
    return task.tag


def _tasks(base: Platform, nominal: Fit, run: str, ensemble_size: int) -> list[Task]:
    """Every fit besides the nominal one, ensemble members last (they take longest together)."""
    default = "locked" if base.spins_locked else "free"
    other = "free" if base.spins_locked else "locked"
    text = {default: to_toml(base), other: to_toml(base.replace(spins_locked=not base.spins_locked))}
    common = {"run": run, "start": tuple(nominal.scaled), "cuts": task_cuts(nominal)}
    # The conflict search is the longest task: first, so that the others fill the other worker.
    tasks = [Task("conflict", text[default], tag=(default, "conflict", ""), **common),
             Task("fit", text[other], tag=(other, "nominal", ""), **common)]
    for spins in (default, other):
        tasks += [Task("fit", text[spins], left_out=(d.name,), tag=(spins, "loo", d.name), **common) for d in DATA]
    tasks.append(Task("fit", text[default], bounds="plausible", tag=(default, "plausible", ""), **common))
    tasks += [Task("fit", text[default], min_discrepancy_sd_deg=sd, tag=(default, "discrepancy", f"{sd:g}"), **common)
              for sd in DISCREPANCY_SDS_DEG]
    for i, p in enumerate(prm.PARAMETERS):
        if not 0.0 < nominal.scaled[i] < 1.0:
            tasks.append(Task("fit", text[default], bounds=p.name, tag=(default, "held", p.name), **common))
    tasks += [Task("member", text[default], seed=seed, tag=(default, "member", str(seed)), **common)
              for seed in range(1, ensemble_size + EXTRA_DRAWS + 1)]
    return tasks


def spread_summary(ensemble: Ensemble) -> dict[str, tuple[float, float, float]]:
    """``{parameter: (min, median, max)}`` over the ensemble, physical units."""
    out = {}
    for i, name in enumerate(prm.NAMES):
        s = ensemble.parameter_spread(i)
        out[name] = (s.minimum, s.median, s.maximum)
    return out


