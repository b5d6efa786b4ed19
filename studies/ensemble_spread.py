"""The spread of a study's results over the calibration ensemble.

Table 5.1 and the link-length design are computed on the calibrated platform; the
calibration leaves directions of its parameters undetermined, spanned by an ensemble
of platforms that all reproduce the published data (:mod:`dynamics.ensemble`). These
functions repeat the studies' key computations on every member, so their reports can
say how much of a result the calibration's uncertainty could move.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Sequence

import numpy as np

from admissible_energy.dynamics.errors import SolveError
from admissible_energy.dynamics.indicators import evaluate
from admissible_energy.dynamics.platform import JOINTS, Platform
from admissible_energy.optim.nearest import nearest_optimum
from admissible_energy.optim.solve import optimise
from admissible_energy.optim.targets import OPTIMISATION_ANGLE_DEG, TABLE_ANGLES_DEG, published

from admissible_energy.studies.cli.ensemble_commands import spread


@dataclasses.dataclass(frozen=True)
class TableSpread:
    """Table 5.1 on every ensemble member.

    Attributes
    ----------
    members
        Members evaluated (those whose optimisations all succeeded).
    failed
        Members without a verified optimum.
    Ta_J
        ``{(configuration, angle_deg): spread}`` of T_a of the default configuration and of
        each member's own optima (min/median/max, J).
    q_deg
        ``{(objective, joint): spread}`` of the optimised joint angles, deg.
    nearest_deg
        ``{objective: spread}`` of the distance from the published optimum to the member's
        nearest optimum (largest joint difference), deg.
    """

    members: int
    failed: int
    Ta_J: dict[tuple[str, float], dict[str, float]]
    q_deg: dict[tuple[str, str], dict[str, float]]
    nearest_deg: dict[str, dict[str, float]]


def table_spread(members: Sequence[Platform], n_starts: int = 8) -> TableSpread:
    """Optimise at 40 deg and evaluate the table on every member."""
    theta = math.radians(OPTIMISATION_ANGLE_DEG)
    Ta: dict[tuple[str, float], list[float]] = {}
    q: dict[tuple[str, str], list[float]] = {}
    nearest: dict[str, list[float]] = {"max": [], "min": []}
    failed = 0
    for member in members:
        try:
            optima = {kind: optimise(member, kind, theta, "Ta", n_starts=n_starts) for kind in ("max", "min")}
            near = {kind: nearest_optimum(member, r, np.radians(published(kind).q_deg)) for kind, r in optima.items()}
        except SolveError:
            failed += 1
            continue
        configurations = {"default": np.radians(published("default").q_deg)}
        configurations.update({kind: r.q_rad for kind, r in optima.items()})
        for name, q_rad in configurations.items():
            for angle in TABLE_ANGLES_DEG:
                Ta.setdefault((name, angle), []).append(evaluate(member, q_rad, math.radians(angle)).Ta)
        for kind, r in optima.items():
            for joint, value in zip(JOINTS, np.degrees(r.q_rad)):
                q.setdefault((kind, joint), []).append(float(value))
            nearest[kind].append(math.degrees(near[kind].largest_difference_rad))
    return TableSpread(len(members) - failed, failed, {k: spread(v) for k, v in Ta.items()},
                       {k: spread(v) for k, v in q.items()}, {k: spread(v) for k, v in nearest.items()})


@dataclasses.dataclass(frozen=True)
class DesignSpread:
    """A link-length design's improvement on every ensemble member.

    Attributes
    ----------
    members, failed
        Members evaluated, and those without a verified optimum at some angle.
    design_J, baseline_J, improvement_J
        Spread of the robust value with the design's lengths, with the platform's own
        lengths, and of their difference in the objective's sense, J.
    improved
        Members on which the design is better than the baseline.
    """

    members: int
    failed: int
    design_J: dict[str, float]
    baseline_J: dict[str, float]
    improvement_J: dict[str, float]
    improved: int


def design_spread(members: Sequence[Platform], angles_rad: Sequence[float], objective: str, indicator: str,
                  robust: str, lengths_m: tuple[float, float], baseline_m: tuple[float, float],
                  n_starts: int = 8) -> DesignSpread:
    """The robust value of the design's and of the baseline's lengths on every member."""
    from admissible_energy.optim.link_lengths import with_link_lengths

    sense = 1.0 if objective == "max" else -1.0

    def robust_value(platform: Platform) -> float:
        values = [optimise(platform, objective, a, indicator, n_starts=n_starts).value_J for a in angles_rad]
        if robust == "mean":
            return float(np.mean(values))
        return float(min(values) if objective == "max" else max(values))

    design, baseline, failed = [], [], 0
    for member in members:
        try:
            d = robust_value(with_link_lengths(member, *lengths_m))
            b = robust_value(with_link_lengths(member, *baseline_m))
        except SolveError:
            failed += 1
            continue
        design.append(d)
        baseline.append(b)
    gains = [sense * (d - b) for d, b in zip(design, baseline)]
    return DesignSpread(len(design), failed, spread(design), spread(baseline), spread(gains),
                        sum(g > 0 for g in gains))
