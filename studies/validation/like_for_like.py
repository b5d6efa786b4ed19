"""Like for like with the thesis's experiments: the simulated climbs measured as the thesis measured them.

``admissible validate --like-for-like [--output DIR] [--draws N]`` simulates the three
configurations of Table 5.1 in the thesis's conditions (its driven protocol, the
compliant tyre, servo joints) at the slopes of 5.3 (25, 30, 35 degrees) and 5.4 (25, 30,
40 degrees), once each, caching each climb's summary in the results table
``DIR/like_for_like_raw/climbs.csv`` and its signals (:mod:`dynamics.simulation.signals`)
in a file beside it that the row names (:mod:`.like_for_like_table`); then draws the
measurement noise of :mod:`dynamics.simulation.noise` ``N`` times (seeds 0..N-1). Each
draw measures every run as the thesis did (3 runs per case in 5.3, 5 in 5.4: the
simulated run is the same, its measurement is not), averages the runs of each case, and
computes the thesis's statistics: the average error of the energy after impact against
T_a, T_a-ul and T_a-COM (5.3; over the nine averaged cases) and R^2 of U_g and U_g - W_f
against the indicators (5.4; over the nine averaged cases). :mod:`.like_for_like_report`
writes the tables, the figures and the report.
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np

from admissible_energy.dynamics.simulation.noise import (MeasurementNoise, measure_manoeuvre, measure_onset)
from admissible_energy.dynamics.simulation.signals import ClimbSignals

from admissible_energy.studies.infra.atomic import write_with
from .grid import THESIS_CASES

#: Slopes of the motion analysis at contact (5.3) and of the full manoeuvre (5.4), degrees.
ONSET_ANGLES_DEG = (25.0, 30.0, 35.0)
MANOEUVRE_ANGLES_DEG = (25.0, 30.0, 40.0)
#: Runs per case: 5.3 filmed 3, 5.4 drove 5.
ONSET_RUNS = 3
MANOEUVRE_RUNS = 5
#: Noise draws of the study, by default.
DEFAULT_DRAWS = 200
INDICATORS = ("T_a", "T_a-COM", "T_a-ul")
HEIGHTS = ("U_g", "U_g - W_f")
RAW_FOLDER = "like_for_like_raw"


@dataclasses.dataclass(frozen=True)
class Case:
    """One simulated climb of the study and the toolkit's indicators for it.

    Attributes
    ----------
    name, angle_deg
        Configuration (a key of :data:`studies.validation.grid.THESIS_CASES`) and slope, degrees.
    indicators
        T_a, T_a-COM, T_a-ul (free spins) and T_post (spins locked) for the simulated
        state at impact, J, by name.
    summary
        The climb's :meth:`dynamics.simulation.result.ClimbResult.summary`.
    signals
        Its signals.
    """

    name: str
    angle_deg: float
    indicators: dict[str, float]
    summary: dict
    signals: ClimbSignals


def thesis_conditions():
    """The platform and simulation parameters of the thesis's conditions (the compliant tyre)."""
    from admissible_energy.dynamics.platform import load_platform
    from admissible_energy.dynamics.simulation.parameters import load_parameters, tyre_changes

    params = load_parameters(None)
    params = params.replace(**{name.replace(".", "__"): value for name, value in tyre_changes(params)})
    return load_platform(None), params


def simulate_case(name: str, angle_deg: float, raw: Path) -> Case:
    """The climb of ``name`` at ``angle_deg`` in the thesis's conditions, from the table in ``raw`` if there."""
    return simulate_cases(raw, [(name, angle_deg)])[name, angle_deg]


def simulate_cases(raw: Path, pairs: list[tuple[str, float]] | None = None) -> dict[tuple[str, float], Case]:
    """Every climb of the study (or those of ``pairs``: (configuration, angle in degrees)), by
    (configuration, angle): read from the table in ``raw`` (:mod:`.like_for_like_table`),
    the others simulated and added to it."""
    from admissible_energy.studies.infra.backends import run_unordered
    from admissible_energy.studies.infra.results_table import ResultsTable
    from .like_for_like_table import TABLE_NAME, climb_key, schema

    if pairs is None:
        angles = sorted(set(ONSET_ANGLES_DEG) | set(MANOEUVRE_ANGLES_DEG))
        pairs = [(n, a) for n in THESIS_CASES for a in angles]
    loaded: dict = {}
    # A cache of deterministic climbs: a bad row (edited, of another version, its signals
    # unreadable) is dropped and its climb simulated again, never refused.
    with ResultsTable(Path(raw) / TABLE_NAME, schema(Path(raw), loaded), None, repair=True) as table:
        todo = [(n, a, str(raw)) for n, a in pairs if climb_key(n, a) not in table.rows]
        for _, (row, signals) in run_unordered(simulate_row, todo, "serial"):
            table.append(row)
            loaded[climb_key(row["name"], row["angle_deg"])] = signals
        rows = {(n, a): table.rows[climb_key(n, a)] for n, a in pairs}
    return {(n, a): _case(n, a, json.loads(row["summary_json"]), loaded[climb_key(n, a)])
            for (n, a), row in rows.items()}


def simulate_row(task: tuple[str, float, str]) -> tuple[dict[str, object], ClimbSignals]:
    """Simulate the climb of ``task`` (configuration, angle in degrees, the table's folder) in
    the thesis's conditions; its signals are written to their file (atomically) before
    the row that names them is returned, so that a row always finds its signals."""
    from admissible_energy import __version__
    from admissible_energy.dynamics.simulation.climb import simulate_climb
    from admissible_energy.dynamics.simulation.robot import build_robot
    from admissible_energy.dynamics.simulation.signals import climb_signals

    from .like_for_like_table import file_sha256, signals_path

    name, angle_deg, raw = task
    platform, params = thesis_conditions()
    q = [math.radians(v) for v in THESIS_CASES[name]]
    result = simulate_climb(platform, params, q, math.radians(angle_deg), None, "thesis", "servo")
    signals = climb_signals(build_robot(platform, params, result.scene()), result)
    path = signals_path(Path(raw), name, angle_deg)
    write_with(path, signals.save)
    row = {"name": name, "angle_deg": float(angle_deg), "version": __version__, "signals_sha256": file_sha256(path),
           "summary_json": json.dumps(result.summary(), allow_nan=True)}
    return row, signals


def _case(name: str, angle_deg: float, summary: dict, signals: ClimbSignals) -> Case:
    p = summary["prediction"]
    values = {"T_a": p["Ta_J"], "T_a-COM": p["Ta_com_J"], "T_a-ul": p["Ta_ul_J"], "T_post": p["T_post_locked_J"]}
    return Case(name, angle_deg, values, summary, signals)


@dataclasses.dataclass(frozen=True)
class Draw:
    """The thesis's statistics for one draw of the measurement noise.

    Attributes
    ----------
    seed
        Seed of the draw.
    onset
        Run-averaged measured energy after impact by (configuration, angle), J (5.3 cases).
    errors
        Mean over the nine 5.3 cases of |measured - indicator| / indicator, by indicator.
    heights
        Run-averaged (U_g, U_g - W_f) by (configuration, angle), J (5.4 cases).
    r2
        R^2 of each height against each indicator over the nine 5.4 cases, by (height, indicator).
    """

    seed: int
    onset: dict[tuple[str, float], float]
    errors: dict[str, float]
    heights: dict[tuple[str, float], tuple[float, float]]
    r2: dict[tuple[str, str], float]


def r_squared(x: np.ndarray, y: np.ndarray) -> float:
    """Coefficient of determination of the least-squares line of ``y`` on ``x`` (Pearson r^2)."""
    r = np.corrcoef(np.asarray(x, float), np.asarray(y, float))[0, 1]
    return float(r * r)


def onset_errors(cases: dict, onset: dict[tuple[str, float], float]) -> dict[str, float]:
    """Average relative error of the measured energy after impact against each indicator."""
    return {ind: float(np.mean([abs(onset[k] - cases[k].indicators[ind]) / cases[k].indicators[ind] for k in onset]))
            for ind in INDICATORS}


def height_r2(cases: dict, heights: dict[tuple[str, float], tuple[float, float]]) -> dict[tuple[str, str], float]:
    """R^2 of U_g and U_g - W_f against each indicator over the cases of ``heights``."""
    keys = sorted(heights)
    return {(h, ind): r_squared([cases[k].indicators[ind] for k in keys], [heights[k][j] for k in keys])
            for j, h in enumerate(HEIGHTS) for ind in INDICATORS}


def draw(cases: dict, noise: MeasurementNoise, seed: int) -> Draw:
    """Measure every run of the study once with the noise of ``seed``."""
    rng = np.random.default_rng(seed)
    onset = {}
    for name in THESIS_CASES:
        for angle in ONSET_ANGLES_DEG:
            runs = [measure_onset(cases[name, angle].signals, noise, rng).energy_J for _ in range(ONSET_RUNS)]
            onset[name, angle] = float(np.mean(runs))
    heights = {}
    for name in THESIS_CASES:
        for angle in MANOEUVRE_ANGLES_DEG:
            runs = [measure_manoeuvre(cases[name, angle].signals, noise, rng) for _ in range(MANOEUVRE_RUNS)]
            heights[name, angle] = (float(np.mean([r.U_g_J for r in runs])),
                                    float(np.mean([r.U_g_J - r.W_f_J for r in runs])))
    return Draw(seed, onset, onset_errors(cases, onset), heights, height_r2(cases, heights))


def true_values(cases: dict) -> Draw:
    """The statistics from the simulation's true energies (no measurement at all), as a draw of seed -1."""
    onset = {(n, a): float(cases[n, a].summary["E_after_J"]) for n in THESIS_CASES for a in ONSET_ANGLES_DEG}
    heights = {(n, a): (float(cases[n, a].summary["U_g_J"]),
                        float(cases[n, a].summary["U_g_J"] - cases[n, a].summary["W_f_run_J"]))
               for n in THESIS_CASES for a in MANOEUVRE_ANGLES_DEG}
    return Draw(-1, onset, onset_errors(cases, onset), heights, height_r2(cases, heights))


@dataclasses.dataclass(frozen=True)
class LikeForLike:
    """The study: its cases, the noise model, the true statistics, the noiseless
    measurement's and those of every noise draw.

    Attributes
    ----------
    cases
        The simulated climbs by (configuration, angle).
    noise
        The measurement's error sources.
    truth
        Statistics of the simulation's true energies after impact (E_after) and heights.
    noiseless
        Statistics of the thesis's measurement procedure without random error.
    draws
        One per noise seed.
    """

    cases: dict
    noise: MeasurementNoise
    truth: Draw
    noiseless: Draw
    draws: tuple[Draw, ...]


def run_like_for_like(output: Path, draws: int = DEFAULT_DRAWS, noise: MeasurementNoise | None = None) -> LikeForLike:
    """Simulate (or reuse) the climbs and draw the noise ``draws`` times."""
    noise = noise or MeasurementNoise()
    cases = simulate_cases(Path(output) / RAW_FOLDER)
    return LikeForLike(cases, noise, true_values(cases), draw(cases, noise.noiseless(), 0),
                       tuple(draw(cases, noise, seed) for seed in range(draws)))
