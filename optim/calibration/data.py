"""The published data as rows of the calibration NLP, one block per datum.

Every printed number stands for the interval that rounds to it (:mod:`optim.targets`).
With the model taken as exact, the likelihood of a printed value is flat over that
interval and zero outside, so each datum is a set of constraints, not a squared residual:

- ``Ta <configuration> <angle>`` (six): T_a of the configuration, for the active contact
  set in use, within the rounding interval of the target, with that set's LCP sign
  conditions (Section 5.1, Table 5.1);
- ``transition``: the neutral configuration's rear wheel-ground contact carries an
  impulse just below 27.2 deg and has a non-negative normal velocity without it just
  above (the LCP is linear in the speed, so this is independent of it; Section 5.2);
- ``max optimum``: Table 5.1's maximum is a KKT point at 40 deg: feasible, RE, FS and FE
  on the joint limits they were read from with the gradient of T_a pushing into them,
  RS stopped by the rear slope-stability bound within RS's rounding, the multiplier of
  that bound non-negative;
- ``min optimum``: the slope-only minimiser set (:mod:`optim.calibration.expressions`)
  passes the rounding box of Table 5.1's minimum: a witness configuration on the set,
  feasible with only the slope active, no farther from the box than a widening that the
  objective penalises with a stated prior width (:data:`MIN_DISCREPANCY_SD_DEG`), since no
  plausible platform meeting the other data puts the set through the box itself;
- always in force: the neutral configuration's contacts over 20-40 deg (front slope
  active, front ground inactive; Section 5.2), its feasibility at 40 deg ("stable at all
  tested angles", 5.1), the body mass range, and the exchange cuts that make the
  published optima global (:mod:`optim.calibration.fit`).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Mapping

import casadi as ca
import numpy as np

from admissible_energy.dynamics.platform import JOINTS, PARAMETER_INDEX, Platform
from admissible_energy.optim.targets import (NEUTRAL_CONTACT_RANGE_DEG, OPTIMISATION_ANGLE_DEG, Q_HALF_WIDTH_DEG, TABLE_5_1,
                           TABLE_ANGLES_DEG, published)

from .expressions import constraint_function, indicator_function, minimiser_function
from .parameters import BODY_MASS_RANGE_KG, platform_fields

#: Exchange-cut slots per optimum (each costs the NLP two T_a expressions).
CUT_SLOTS = 3
#: A cut makes the published optimum better than the cut configuration by this, J.
EXCHANGE_MARGIN_J = 1e-4
#: Prior width of the distance (beyond its rounding box) between the published minimum and
#: the minimiser set, deg: the joint angles' zero lines are not published (5.1), and the
#: thesis's 17-body CAD model is richer than this planar one; a discrepancy of this size
#: in where a configuration sits is accepted at one standard deviation.
MIN_DISCREPANCY_SD_DEG = 2.0
#: The constraint that stops the published maximum's RS short of its joint limit.
MAX_STOPPING_CONSTRAINT = "stability_slope_rear"
MAX_STOPPING_JOINT = "RS"
#: Active sets a published configuration's T_a, or an exchange cut's, may take (the front
#: wheel leaves the ground).
TARGET_SETS: tuple[tuple[bool, bool], ...] = ((False, False), (False, True))


@dataclasses.dataclass(frozen=True)
class Datum:
    """A published fact the calibration uses.

    Attributes
    ----------
    name
        Name of its block of rows.
    kind
        ``"Ta"``, ``"transition"`` or ``"optimum"``.
    source
        Where it is published.
    """

    name: str
    kind: str
    source: str


@dataclasses.dataclass(frozen=True)
class Row:
    """One constraint row ``lower <= expr <= upper`` of a datum.

    ``variant`` lists ``(group, active set)`` pairs: the row is in force only when each
    group uses that set. ``kind`` is ``"Ta"`` for the T_a residuals, whose bounds are
    the rounding half-width given at solve time.
    """

    datum: str
    label: str
    expr: Any
    lower: float
    upper: float
    kind: str = "condition"
    variant: tuple[tuple[str, tuple[bool, bool]], ...] = ()


def ta_datum_name(configuration: str, angle_deg: float) -> str:
    return f"Ta {configuration} {angle_deg:g}"


#: The T_a data, in Table 5.1 order, and every datum that can be left out.
TA_DATA: tuple[tuple[str, str, float, float], ...] = tuple(
    (ta_datum_name(row.name, a), row.name, a, row.Ta_J[a]) for row in TABLE_5_1 for a in TABLE_ANGLES_DEG)
N_TARGETS = len(TA_DATA)
DATA: tuple[Datum, ...] = (
    *(Datum(name, "Ta", "thesis Table 5.1") for name, *_ in TA_DATA),
    Datum("transition", "transition", "thesis Section 5.2"),
    Datum("max optimum", "optimum", "thesis Table 5.1 and Section 5.1"),
    Datum("min optimum", "optimum", "thesis Table 5.1 and Section 5.1"),
)


def published_targets() -> np.ndarray:
    """The six printed T_a values, J."""
    return np.array([value for *_, value in TA_DATA])


def model_vector(base: Platform, values: Mapping[str, Any]) -> tuple[ca.SX, Any, Any, Any]:
    """``(p, speed, stability margin, body mass)`` of the calibrated ``values``."""
    fields = platform_fields(values, base)
    p = ca.SX(base.vector())
    for name, value in fields.items():
        if name in PARAMETER_INDEX:
            p[PARAMETER_INDEX[name]] = value
    return p, fields["approach.speed_m_s"], fields["margins.stability_m"], fields["body.mass_kg"]


class _Builder:
    def __init__(self, base: Platform, values: Mapping[str, Any]) -> None:
        self.base = base
        self.locked = base.spins_locked
        self.p, self.speed, self.margin, self.body_mass = model_vector(base, values)
        outline = tuple(tuple(float(c) for c in corner) for corner in base.outline_m)
        self.cons, self.cons_names = constraint_function(outline, float(base.collision_margin_m),
                                                              float(base.link_radius_m))
        self.rows: list[Row] = []

    def add(self, datum: str, label: str, expr: Any, lower: float = 0.0, upper: float = math.inf, **kw) -> None:
        self.rows.append(Row(datum, label, expr, lower, upper, **kw))

    def indicator(self, active: tuple[bool, bool], q: Any, theta: Any):
        return indicator_function(self.locked, active, self.base.wheels_rolling)(q, self.p, theta, self.speed)

    def signs(self, datum: str, label: str, active, q, theta, variant=()) -> None:
        _, signs, _ = self.indicator(active, q, theta)
        for k in range(3):
            self.add(datum, f"{label} sign {k}", signs[k], variant=variant)

    def constraints(self, q, theta):
        values, jac = self.cons(q, self.p, theta, self.margin)
        return values, jac


def build_rows(base: Platform, values: Mapping[str, Any], targets: ca.SX, transition: ca.SX, witness: ca.SX,
               widening: ca.SX, cut_max: ca.SX, cut_min: ca.SX) -> list[Row]:
    """Every row of the calibration NLP (see the module docstring)."""
    b = _Builder(base, values)
    for i, (name, configuration, angle, _) in enumerate(TA_DATA):
        q, theta = ca.DM(np.radians(published(configuration).q_deg)), math.radians(angle)
        for active in TARGET_SETS:
            Ta, _, _ = b.indicator(active, q, theta)
            b.add(name, "T_a - target", Ta - targets[i], kind="Ta", variant=((name, active),))
            b.signs(name, "LCP", active, q, theta, variant=((name, active),))
    _transition(b, transition)
    theta = math.radians(OPTIMISATION_ANGLE_DEG)
    T_max = _max_optimum(b, theta)
    floor = _min_optimum(b, theta, witness, widening)
    for k in range(CUT_SLOTS):
        q_k = cut_max[k, :].T
        for active in TARGET_SETS:
            T_k, _, _ = b.indicator(active, q_k, theta)
            for max_set, T_pub in T_max.items():
                b.add(f"cut max {k}", "T_a(published max) - T_a(cut)", T_pub - T_k, EXCHANGE_MARGIN_J,
                      variant=(("max optimum", max_set), (f"cut max {k}", active)))
        q_k = cut_min[k, :].T
        for active in TARGET_SETS:
            T_k, _, _ = b.indicator(active, q_k, theta)
            b.add(f"cut min {k}", "T_a(cut) - floor", T_k - floor, EXCHANGE_MARGIN_J,
                  variant=((f"cut min {k}", active),))
    b.add("body mass", "body mass", b.body_mass, *BODY_MASS_RANGE_KG)
    return b.rows


def _transition(b: _Builder, transition: ca.SX) -> None:
    q = ca.DM(np.radians(published("default").q_deg))
    b.signs("transition", "rear active below", (False, True), q, transition[0])
    b.signs("transition", "rear inactive above", (False, False), q, transition[1])
    low, high = (math.radians(a) for a in NEUTRAL_CONTACT_RANGE_DEG)
    b.signs("neutral contacts", "at the low end", (False, True), q, low)
    b.signs("neutral contacts", "at the high end", (False, False), q, high)
    values, _ = b.constraints(q, math.radians(OPTIMISATION_ANGLE_DEG))
    for k, name in enumerate(b.cons_names):
        b.add("default feasible", name, values[k])


def _box(configuration: str, base: Platform) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Published q (rad) and its rounding box as offsets ``(below <= 0, above >= 0)``,
    clipped to the joint limits."""
    q = np.radians(published(configuration).q_deg)
    half = np.radians(Q_HALF_WIDTH_DEG[configuration])
    lo, hi = base.joint_bounds_rad()
    return q, np.maximum(-half, lo - q), np.minimum(half, hi - q)


def _max_optimum(b: _Builder, theta: float) -> dict[tuple[bool, bool], Any]:
    """Rows of the published maximum; returns its T_a per active set (for the cuts)."""
    q, below, above = _box("max", b.base)
    values, jac = b.constraints(ca.DM(q), theta)
    stop = b.cons_names.index(MAX_STOPPING_CONSTRAINT)
    for k, name in enumerate(b.cons_names):
        if k != stop:
            b.add("max optimum", f"feasible: {name}", values[k])
    rs = JOINTS.index(MAX_STOPPING_JOINT)
    dc = jac[stop, :]
    # The stopping bound passes through RS's rounding interval: it changes sign between its ends.
    ends = []
    for offset in (below[rs], above[rs]):
        q_end = q.copy()
        q_end[rs] += offset
        ends.append(b.constraints(ca.DM(q_end), theta)[0][stop])
    b.add("max optimum", "stability bound within RS's rounding (one end)", ca.fmin(*ends), -math.inf, 0.0)
    b.add("max optimum", "stability bound within RS's rounding (other end)", ca.fmax(*ends))
    T_out = {}
    for active in TARGET_SETS:
        Ta, _, grad = b.indicator(active, ca.DM(q), theta)
        T_out[active] = Ta
        variant = (("max optimum", active),)
        b.signs("max optimum", "LCP", active, ca.DM(q), theta, variant=variant)
        mu = -grad[rs] / dc[rs]
        b.add("max optimum", "multiplier of the stability bound", mu, variant=variant)
        for i, joint in enumerate(JOINTS):
            if i == rs:
                continue
            side = 1.0 if above[i] == 0.0 else -1.0 if below[i] == 0.0 else 0.0
            if side == 0.0:
                raise ValueError(f"published maximum's {joint} is not on a joint limit of the base platform")
            b.add("max optimum", f"multiplier of the {joint} limit", side * (grad[i] + mu * dc[i]), variant=variant)
    return T_out


def _min_optimum(b: _Builder, theta: float, witness: ca.SX, widening: ca.SX) -> Any:
    """Rows of the published minimum: a witness configuration (decision variables, rad)
    on the slope-only minimiser set, feasible, no farther than ``widening`` (a decision
    variable, rad; Euclidean: a Gaussian discrepancy of each joint, independent) from the
    minimum's rounding box. Returns the floor of T_a on the set."""
    q, below, above = _box("min", b.base)
    values, _ = b.constraints(witness, theta)
    for k, name in enumerate(b.cons_names):
        b.add("min optimum", f"witness feasible: {name}", values[k])
    b.signs("min optimum", "witness LCP, slope only", (False, False), witness, theta)
    h, _, floor = minimiser_function(b.locked)(witness, b.p, theta, b.speed)
    b.add("min optimum", "witness on the minimiser set", h, 0.0, 0.0)
    outside = sum((ca.fmax(0, witness[i] - q[i] - above[i]) + ca.fmax(0, q[i] + below[i] - witness[i])) ** 2
                  for i in range(4))
    b.add("min optimum", "witness within the widening of the rounding box", widening**2 - outside)
    return floor
