"""One calibration fit: the prior's mode among platforms that reproduce the data.

A fit solves the calibration NLP (:mod:`optim.calibration.problem`) and iterates two
outer loops until both are settled:

- active sets: each datum's contact set is fixed in the NLP; after a solve, the impact
  QP re-derives the sets on the fitted platform, and the NLP is solved again with those
  if they differ;
- exchange rounds: the optimum conditions are local (KKT, minimiser set), so after a
  solve T_a is optimised at 40 deg on the fitted platform (:func:`optim.solve.optimise`,
  multistart, verified). If it finds a configuration better than the published maximum,
  or below the floor of the minimiser set, that configuration becomes a cut (the
  published optimum must beat it by :data:`~optim.calibration.data.EXCHANGE_MARGIN_J`)
  and the NLP is solved again, until the published optima are the global ones.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Sequence

import numpy as np

from admissible_energy.dynamics.errors import SolveError
from admissible_energy.dynamics.platform import Platform, Quantity, with_quantities

from . import parameters as prm
from .checks import OptimumCheck, check_optimum, published_set_at_40, table_active_sets
from .data import CUT_SLOTS, MIN_DISCREPANCY_SD_DEG, TA_DATA, published_targets
from .expressions import minimiser_function
from .problem import CalibrationNLP, NLPSolution, Selection
from admissible_energy.optim.targets import (OPTIMISATION_ANGLE_DEG, Q_HALF_WIDTH_DEG, TA_HALF_WIDTH_J, TRANSITION_ANGLE_DEG,
                           TRANSITION_HALF_WIDTH_DEG, published)

MAX_ROUNDS = 14
#: An optimum found this much beyond the published one (J) becomes an exchange cut.
EXCHANGE_TOLERANCE_J = 1e-6
#: An optimum this close to the rounding box of the published one (rad) is the published one:
#: the stopping bound crosses RS's rounding interval up to the optimiser's tolerance.
BOX_TOLERANCE_RAD = 1e-4


def transition_bounds_rad(centre_deg: float = TRANSITION_ANGLE_DEG,
                          half_width_deg: float = TRANSITION_HALF_WIDTH_DEG) -> np.ndarray:
    """The two slope angles of the transition condition, rad."""
    return np.radians([centre_deg - half_width_deg, centre_deg + half_width_deg])


@dataclasses.dataclass(frozen=True)
class Fit:
    """A settled calibration fit.

    Attributes
    ----------
    platform
        The fitted platform (calibrated values marked ``calibrated``).
    values
        Calibrated parameter values, physical units, in :data:`parameters.NAMES` order.
    solution
        The last NLP solution (multipliers, rows, witness of the minimum's condition).
    selection
        The rows in force at the end (left-out data, active sets, cuts).
    optima
        The checks of the published optima at 40 deg on the fitted platform, by objective
        (those of left-out optimum data included).
    rounds
        NLP solves until settled.
    cuts
        The exchange cuts in force, by objective: ``(configuration (rad), active set)``.
    """

    platform: Platform
    values: np.ndarray
    solution: NLPSolution
    selection: Selection
    optima: dict[str, OptimumCheck]
    rounds: int
    cuts: dict[str, list]

    @property
    def scaled(self) -> np.ndarray:
        return self.solution.z

    @property
    def min_widening_deg(self) -> float:
        """Distance of the minimiser set beyond the published minimum's rounding box, deg."""
        return math.degrees(self.solution.widening_rad)


def calibrated_platform(base: Platform, values: Sequence[float], run: str) -> Platform:
    """``base`` with the calibrated ``values`` (physical, :data:`parameters.NAMES` order)
    written in, each field marked ``calibrated`` with its range and argument."""
    fields = prm.platform_fields(prm.values_dict([float(v) for v in values]), base)
    reasons = {
        "body.mass_kg": f"published total 6.797 kg minus the four calibrated limbs, kept in "
                        f"[{prm.BODY_MASS_RANGE_KG[0]:g}, {prm.BODY_MASS_RANGE_KG[1]:g}] kg",
        "body.pitch_inertia_kg_m2": "body mass times the calibrated radius of gyration squared",
    }
    for name in ("upper", "lower"):
        reasons[f"rear.{name}.inertia_kg_m2"] = reasons[f"front.{name}.inertia_kg_m2"] = \
            f"beta m d (L - d) with the calibrated limb.{name}.beta, mass and COM"
    reasons["rear.wheel.inertia_kg_m2"] = reasons["front.wheel.inertia_kg_m2"] = \
        "gamma m_w r^2 with the calibrated limb.wheel.gamma and mass"
    reasons["rear.lower.mass_kg"] = reasons["front.lower.mass_kg"] = \
        "calibrated distal sub-assembly mass minus the wheel"
    sources = {}
    for p in prm.PARAMETERS:
        for field in _fields_of(p.name):
            sources[field] = f"[{p.lower:g}, {p.upper:g}]: {p.range_reason}"
    updates = {name: Quantity(float(value), "calibrated", f"{run}; {reasons.get(name) or sources[name]}")
               for name, value in fields.items()}
    return with_quantities(base, updates)


def _fields_of(name: str) -> tuple[str, ...]:
    if name.startswith("limb."):
        return tuple(f"{limb}.{name[5:]}" for limb in ("rear", "front"))
    return (name,)


Cut = tuple[tuple[float, ...], tuple[bool, bool]]


def fit(nlp: CalibrationNLP, run: str, left_out: frozenset[str] = frozenset(), anchor: np.ndarray | None = None,
        targets: Sequence[float] | None = None, transition: Sequence[float] | None = None,
        ta_half_width_J: float = TA_HALF_WIDTH_J, bounds: tuple[np.ndarray, np.ndarray] | None = None,
        start: np.ndarray | None = None, cuts: dict[str, list[Cut]] | None = None,
        min_discrepancy_sd_deg: float = MIN_DISCREPANCY_SD_DEG, ta_draws: Sequence[float] | None = None) -> Fit:
    """Fit the platform of ``nlp`` (see the module docstring).

    Parameters
    ----------
    nlp
        The calibration NLP of the base platform.
    run
        Label written into every calibrated value's source.
    left_out
        Data not used (:data:`optim.calibration.data.DATA` names).
    anchor
        Prior anchor (scaled; default: the base platform's estimates).
    targets, transition
        T_a targets (J) and the transition condition's two angles (rad); default the
        published values and their rounding interval.
    ta_half_width_J
        Allowed distance of each T_a from its target, J.
    bounds
        Bounds of the scaled parameters (default: what is physically possible,
        :data:`parameters.HARD_LOWER` to :data:`parameters.HARD_UPPER`).
    start
        Scaled start (default: the anchor).
    cuts
        Exchange cuts to start from, by objective (those of left-out optima are dropped).
    min_discrepancy_sd_deg
        Prior width of the minimum's discrepancy, deg.
    ta_draws
        Draws of the unrounded T_a values an ensemble member is pulled towards, J.

    Raises
    ------
    SolveError
        If the NLP is infeasible or fails, or the loops do not settle.
    """
    base = nlp.base
    anchor = prm.to_scaled(prm.estimate_vector(base)) if anchor is None else np.asarray(anchor, float)
    targets = published_targets() if targets is None else np.asarray(targets, float)
    transition = transition_bounds_rad() if transition is None else np.asarray(transition, float)
    lbz, ubz = physical_bounds() if bounds is None else bounds
    z = np.clip(anchor if start is None else np.asarray(start, float), lbz, ubz)
    variants = initial_variants(calibrated_platform(base, prm.to_physical(z), run), left_out,
                                math.degrees(float(np.mean(transition))))
    cuts = {kind: [] if f"{kind} optimum" in left_out else list((cuts or {}).get(kind, ())) for kind in ("max", "min")}
    solution = None
    for rounds in range(1, MAX_ROUNDS + 1):
        in_use = dict(variants)
        in_use.update({f"cut {kind} {k}": active for kind in cuts for k, (_, active) in enumerate(cuts[kind])})
        selection = Selection(left_out, in_use, ta_half_width_J, tuple(q for q, _ in cuts["max"]),
                              tuple(q for q, _ in cuts["min"]), min_discrepancy_sd_deg,
                              None if ta_draws is None else tuple(float(t) for t in ta_draws))
        solution = nlp.solve(selection, z, anchor, targets, transition, lbz, ubz, solution)
        if not solution.success:
            raise SolveError(f"calibration NLP failed ({solution.status}) with {', '.join(sorted(left_out)) or 'no'} "
                             "data left out", status=solution.status)
        z = solution.z
        platform = calibrated_platform(base, prm.to_physical(z), run)
        new_variants = _variants(platform)
        if new_variants != variants:
            variants = new_variants
            continue
        optima = {kind: check_optimum(platform, kind) for kind in ("max", "min")}
        new_cuts = _exchange(platform, optima, left_out)
        if not new_cuts:
            return Fit(platform, prm.to_physical(z), solution, selection, optima, rounds, cuts)
        for kind, cut in new_cuts.items():
            if len(cuts[kind]) == CUT_SLOTS:
                raise SolveError(f"the published {kind}imum is not global after {CUT_SLOTS} exchange cuts",
                                 status="exchange_unsettled")
            cuts[kind].append(cut)
    raise SolveError(f"calibration did not settle in {MAX_ROUNDS} rounds", status="unsettled")


def physical_bounds() -> tuple[np.ndarray, np.ndarray]:
    """Scaled bounds of what is physically possible (the fit's default bounds)."""
    return prm.to_scaled(prm.HARD_LOWER), prm.to_scaled(prm.HARD_UPPER)


def plausible_bounds() -> tuple[np.ndarray, np.ndarray]:
    """Scaled bounds of the plausible ranges, [0, 1]."""
    return np.zeros(len(prm.PARAMETERS)), np.ones(len(prm.PARAMETERS))


def initial_variants(platform: Platform, left_out: frozenset[str], transition_deg: float = TRANSITION_ANGLE_DEG
                     ) -> dict[str, tuple[bool, bool]]:
    """The fit's first active ground contacts ``(front_ground, rear_ground)`` of each datum at
    ``platform``: each Table 5.1 entry's, the published maximum's at the optimisation angle and,
    unless ``"transition"`` is in ``left_out``, the default configuration's entries by the
    transition datum (the rear wheel on the ground below ``transition_deg``, deg)."""
    variants = _variants(platform)
    if "transition" not in left_out:
        # The transition datum says which set the neutral configuration takes at each angle.
        for name, conf, angle, _ in TA_DATA:
            if conf == "default":
                variants[name] = (False, angle < transition_deg)
    return variants


def _variants(platform: Platform) -> dict[str, tuple[bool, bool]]:
    variants = table_active_sets(platform)
    variants["max optimum"] = published_set_at_40(platform, "max")
    return variants


def _in_rounding_box(configuration: str, q_rad: np.ndarray) -> bool:
    """Whether ``q_rad`` rounds to the published joint angles of ``configuration``."""
    q_pub = np.radians(published(configuration).q_deg)
    half = np.radians(Q_HALF_WIDTH_DEG[configuration])
    return bool(np.all(np.abs(np.asarray(q_rad) - q_pub) <= half + BOX_TOLERANCE_RAD))


def _exchange(platform: Platform, optima: dict[str, OptimumCheck], left_out: frozenset[str]) -> dict[str, Cut]:
    """New cuts: optima at 40 deg better than the published maximum or the minimiser floor."""
    out = {}
    theta = math.radians(OPTIMISATION_ANGLE_DEG)
    for kind, check in optima.items():
        if f"{kind} optimum" in left_out:
            continue
        found = check.optimum
        if _in_rounding_box(kind, found.q_rad):
            continue
        if kind == "max":
            better = found.value_J - check.published_J > EXCHANGE_TOLERANCE_J
        else:
            floor = float(minimiser_function(platform.spins_locked)(found.q_rad, platform.vector(), theta,
                                                                    platform.speed_m_s)[2])
            better = found.value_J < floor - EXCHANGE_TOLERANCE_J
        if better:
            contacts = found.indicators.active_contacts
            if "front_ground" in contacts:
                raise SolveError(f"the {kind}imum found at 40 deg has its front wheel on the ground: no exchange "
                                 "cut represents it", status="exchange_unsupported")
            out[kind] = (tuple(float(v) for v in found.q_rad), (False, "rear_ground" in contacts))
    return out
