"""Calibration fits as plain-data tasks, so that they run in any process.

A task carries the base platform as TOML text and says which fit to run: a fit with
some data left out (the nominal fit leaves none), or an ensemble member. Its outcome is
a dict of numbers, checked on the fitted platform through the toolkit's own evaluation
path (:mod:`optim.calibration.checks`). Each process builds the calibration NLP of a
base platform once (:func:`optim.calibration.problem.calibration_nlp`) and reuses it for
every task; :func:`run_task` is module-level, so a process pool can call it.
"""

from __future__ import annotations

import dataclasses
import math
import time
from typing import Any, Sequence

import numpy as np

from admissible_energy.dynamics.errors import AdmissibleError
from admissible_energy.dynamics.platform import parse_platform, to_toml

from . import parameters as prm
from .checks import IMPACT_METHOD, OptimumCheck, table_values, transition_angle_deg
from .data import DATA, MIN_DISCREPANCY_SD_DEG, published_targets
from .fit import Fit, fit, plausible_bounds, transition_bounds_rad
from .problem import CalibrationNLP, Selection, calibration_nlp
from admissible_energy.optim.targets import TA_HALF_WIDTH_J

#: The checks evaluate through the impact QP: a forkserver of calibration workers imports
#: what its first solve would (``studies.infra.backends.QP_PRELOAD``).
WORKER_PRELOAD_EXTRA = ("scipy.sparse", "clarabel")


@dataclasses.dataclass(frozen=True)
class Task:
    """One fit to run.

    Attributes
    ----------
    kind
        ``"fit"`` (the data minus ``left_out``), ``"member"`` (an ensemble member, its
        prior anchor drawn with ``seed``) or ``"conflict"`` (the data that no platform
        within the plausible ranges meets together, :func:`conflicting_data`).
    base_toml
        The base platform (estimates and conventions), as TOML text.
    run
        Label written into the calibrated values' sources.
    left_out
        Data not used.
    seed
        Seed of an ensemble member's draws.
    start
        Scaled start (e.g. the nominal fit).
    cuts
        Exchange cuts to start from: ``(objective, configuration (rad), active set)``.
    bounds
        ``"physical"`` (default) or ``"plausible"``, for every parameter; or the name of
        one parameter held to its plausible range (the others physical).
    min_discrepancy_sd_deg
        Prior width of the minimum's discrepancy, deg.
    tag
        What the task is for, as its caller files the outcome.
    targets, transition_deg
        Printed T_a values (J) and transition angle (deg) to fit instead of the published
        ones (a synthetic platform's data).
    """

    kind: str
    base_toml: str
    run: str
    left_out: tuple[str, ...] = ()
    seed: int = -1
    start: tuple[float, ...] | None = None
    cuts: tuple[tuple[str, tuple[float, ...], tuple[bool, bool]], ...] = ()
    bounds: str = "physical"
    min_discrepancy_sd_deg: float = MIN_DISCREPANCY_SD_DEG
    tag: tuple[str, ...] = ()
    targets: tuple[float, ...] | None = None
    transition_deg: float | None = None


def task_cuts(result: Fit) -> tuple[tuple[str, tuple[float, ...], tuple[bool, bool]], ...]:
    """The exchange cuts of a fit, as task data."""
    return tuple((kind, tuple(q), tuple(active)) for kind, cuts in result.cuts.items() for q, active in cuts)


def bounds_of(name: str) -> tuple[np.ndarray, np.ndarray]:
    """Scaled bounds for a task's ``bounds`` field."""
    lower, upper = prm.to_scaled(prm.HARD_LOWER), prm.to_scaled(prm.HARD_UPPER)
    if name == "plausible":
        return np.zeros(len(prm.NAMES)), np.ones(len(prm.NAMES))
    if name != "physical":
        i = prm.INDEX[name]
        lower[i], upper[i] = 0.0, 1.0
    return lower, upper


def member_anchor(seed: int, base_estimate: np.ndarray) -> np.ndarray:
    """The prior anchor of ensemble member ``seed`` (scaled): a draw from the prior
    truncated to the plausible ranges."""
    rng = np.random.default_rng(seed)
    widths = prm.prior_widths_scaled()
    anchor = np.array(base_estimate, dtype=float)
    for i in range(len(anchor)):
        while True:
            value = base_estimate[i] + widths[i] * rng.standard_normal()
            if 0.0 <= value <= 1.0:
                anchor[i] = value
                break
    return anchor


def member_draws(seed: int, targets: Sequence[float] | None = None) -> np.ndarray:
    """Ensemble member ``seed``'s draws of the unrounded T_a values: uniform over the
    rounding interval of each printed value (default: the published ones), J."""
    printed = published_targets() if targets is None else np.asarray(targets, float)
    rng = np.random.default_rng([seed, 1])
    return printed + rng.uniform(-TA_HALF_WIDTH_J, TA_HALF_WIDTH_J, len(printed))


def run_task(task: Task) -> dict[str, Any]:
    """Run one task; every outcome, failures included, is a dict of plain data (with the
    task's wall and CPU times, ``seconds`` and ``cpu_seconds``)."""
    t0, cpu0 = time.perf_counter(), time.process_time()
    outcome = _run(task)
    outcome["seconds"] = time.perf_counter() - t0
    outcome["cpu_seconds"] = time.process_time() - cpu0
    return outcome


def _run(task: Task) -> dict[str, Any]:
    base = parse_platform(task.base_toml)
    nlp = calibration_nlp(base)
    kwargs: dict[str, Any] = {"left_out": frozenset(task.left_out), "bounds": bounds_of(task.bounds)}
    if task.targets is not None:
        kwargs["targets"] = np.array(task.targets)
    if task.transition_deg is not None:
        kwargs["transition"] = transition_bounds_rad(task.transition_deg)
    if task.start is not None:
        kwargs["start"] = np.array(task.start)
    cuts: dict[str, list] = {"max": [], "min": []}
    for kind, q, active in task.cuts:
        cuts[kind].append((tuple(q), tuple(active)))
    kwargs["cuts"] = cuts
    if task.kind == "member":
        kwargs["anchor"] = member_anchor(task.seed, prm.to_scaled(prm.estimate_vector(base)))
        kwargs["ta_draws"] = member_draws(task.seed, task.targets)
    if task.kind == "conflict":
        return {"kind": task.kind, "tag": task.tag, "ok": True, "conflict": list(conflicting_data(nlp, task))}
    outcome: dict[str, Any] = {"kind": task.kind, "seed": task.seed, "left_out": task.left_out, "bounds": task.bounds}
    try:
        result = fit(nlp, task.run, min_discrepancy_sd_deg=task.min_discrepancy_sd_deg, **kwargs)
        outcome.update(fit_summary(result))
    except AdmissibleError as exc:
        outcome.update(ok=False, error=str(exc))
    return outcome


def _optimum(platform, check: OptimumCheck) -> dict[str, Any]:
    from admissible_energy.dynamics.indicators import evaluate
    from admissible_energy.optim.targets import TABLE_ANGLES_DEG

    nearest_table = [evaluate(platform, check.nearest_rad, math.radians(a), method=IMPACT_METHOD).Ta
                     for a in TABLE_ANGLES_DEG]
    return {"q_rad": check.optimum.q_rad.tolist(), "value_J": check.optimum.value_J, "nearest_table_J": nearest_table,
            "nearest_rad": np.asarray(check.nearest_rad).tolist(), "distance_deg": check.distance_deg,
            "published_J": check.published_J, "gap_J": check.gap_J,
            "closest_table_J": None if check.closest_table_J is None else list(check.closest_table_J),
            "active_contacts": list(check.optimum.indicators.active_contacts)}


def fit_summary(result: Fit) -> dict[str, Any]:
    """A fit's outcome as plain (JSON) values: the scaled parameters ``z`` and physical ``values``,
    objective, prior chi^2, widening (deg), rounds and exchange cuts, Table 5.1 (J), transition angle
    (deg, NaN where none), the optima at the optimisation angle and the platform's TOML."""
    try:
        transition = transition_angle_deg(result.platform)
    except AdmissibleError:
        transition = math.nan
    return {
        "ok": True,
        "z": result.scaled.tolist(),
        "values": result.values.tolist(),
        "objective": result.solution.objective,
        "prior_chi2": float(np.sum(((result.scaled - result.solution.P[: len(prm.NAMES)])
                                    / prm.prior_widths_scaled()) ** 2)),
        "widening_deg": result.min_widening_deg,
        "rounds": result.rounds,
        "cuts": [(kind, list(q), list(active)) for kind, cuts in result.cuts.items() for q, active in cuts],
        "table_J": table_values(result.platform).tolist(),
        "transition_deg": transition,
        "optima": {kind: _optimum(result.platform, check) for kind, check in result.optima.items()},
        "platform_toml": to_toml(result.platform),
    }


#: Conditions the conflict search may drop: the data and the exchange cuts (the standing
#: conditions, the neutral configuration's contacts and stability and the body mass range, stay).
CONDITIONS = tuple(d.name for d in DATA) + ("exchange cuts",)


def conflicting_data(nlp: CalibrationNLP, task: Task) -> tuple[str, ...]:
    """An irreducible set of data that no platform within the plausible ranges meets
    together (a deletion filter over :data:`CONDITIONS`), with the active sets of the
    start's platform and the task's exchange cuts."""
    from .fit import calibrated_platform, initial_variants

    anchor = prm.to_scaled(prm.estimate_vector(nlp.base))
    bounds = plausible_bounds()
    start = np.clip(np.array(task.start), *bounds)
    variants = initial_variants(calibrated_platform(nlp.base, prm.to_physical(np.array(task.start)), task.run),
                                frozenset())
    cuts = {"max": [], "min": []}
    for k, (kind, q, active) in enumerate(task.cuts):
        variants[f"cut {kind} {len(cuts[kind])}"] = tuple(active)
        cuts[kind].append(tuple(q))

    def feasible(kept: tuple[str, ...]) -> bool:
        use_cuts = "exchange cuts" in kept
        selection = Selection(frozenset(c for c in CONDITIONS if c not in kept and c != "exchange cuts"), variants,
                              cuts_max=tuple(cuts["max"]) if use_cuts else (),
                              cuts_min=tuple(cuts["min"]) if use_cuts else ())
        # IPOPT's infeasibility is local: this is infeasibility from the fit's own start.
        return nlp.solve(selection, start, anchor, published_targets(), transition_bounds_rad(), *bounds).success

    kept = CONDITIONS
    if feasible(kept):
        return ()
    for condition in CONDITIONS:
        trial = tuple(c for c in kept if c != condition)
        if not feasible(trial):
            kept = trial
    return kept
