"""Calibration of the unpublished platform parameters on Table 5.1.

The thesis publishes T_a of three configurations at 25 and 35 degrees but not the mass
distribution behind them. This module identifies that distribution (and the approach
speed, which Section 5.1 does not state) by bounded, regularised least squares::

    minimise   sum_i ((T_a,i(x) - T_pub,i) / T_pub,i)^2  +  rho * |z - z_0|^2
    subject to the total mass fixed at its published value (the body takes the rest),
               distal sub-assembly and body masses inside their bounds,
               the LCP sign conditions of each configuration's active contact set,

where ``z`` is ``x`` scaled to [0, 1] over each parameter's bounds and ``z_0`` the
estimate. The regulariser only decides the directions the six values cannot determine.
It is one CasADi NLP with exact derivatives, solved by IPOPT. Each configuration's active
contact set is fixed in the NLP and re-derived afterwards by the impact QP; the NLP is
re-solved until the sets agree.

Front and rear limbs are the same hardware, so their parameters are tied.
Identifiability is read off the singular values of the residual Jacobian in ``z``.
"""

from __future__ import annotations

import dataclasses
import datetime
import math
from typing import Sequence

import casadi as ca
import numpy as np

from dynamics.errors import SolveError
from dynamics.indicators import evaluate
from dynamics.model import contact_pose, symbolic_impact_data, vehicle_com
from dynamics.platform import LIMBS, PARAMETER_INDEX, Platform, Quantity, with_quantities

from .indicators_sx import symbolic_indicators
from .targets import TABLE_5_1

REGULARISATION = 1e-6
MAX_ROUNDS = 6
#: Directions whose singular value is below this fraction of the largest are "not determined".
IDENTIFIABLE_FRACTION = 1e-2


@dataclasses.dataclass(frozen=True)
class CalibrationParameter:
    """A calibrated quantity and the bounds it may take.

    Attributes
    ----------
    name
        Display name; ``limb.*`` names set the rear and front quantity together.
    fields
        Dotted platform fields it sets.
    lower, upper
        Bounds, in the field's unit.
    reason
        Why these bounds are physically plausible.
    """

    name: str
    fields: tuple[str, ...]
    lower: float
    upper: float
    reason: str


def _limb(part: str, lower: float, upper: float, reason: str) -> CalibrationParameter:
    return CalibrationParameter(f"limb.{part}", tuple(f"{limb}.{part}" for limb in LIMBS), lower, upper, reason)


PARAMETERS: tuple[CalibrationParameter, ...] = (
    CalibrationParameter("approach.speed_m_s", ("approach.speed_m_s",), 0.95, 1.20,
                         "experiments ran at 1.13 m/s (5.2); Table 5.1's speed is unstated: -16 % to +6 %"),
    CalibrationParameter("body.com_x_m", ("body.com_x_m",), -0.06, 0.06,
                         "batteries and boards placed anywhere in the central 12 cm of the body"),
    CalibrationParameter("body.com_z_m", ("body.com_z_m",), -0.04, 0.04,
                         "inside the 10 cm tall body, 1 cm clear of its faces"),
    CalibrationParameter("body.pitch_inertia_kg_m2", ("body.pitch_inertia_kg_m2",), 0.015, 0.10,
                         "3.6 kg concentrated within +-6.5 cm (0.015) up to spread over a 0.5 m x 0.15 m box (0.10)"),
    CalibrationParameter("body.shoulder_z_m", ("body.shoulder_z_m",), -0.045, 0.045,
                         "shoulder servo axes inside the 10 cm body height"),
    _limb("upper.mass_kg", 0.15, 0.35, "aluminium link and an elbow smart servo of the 60 rpm class (0.1-0.2 kg)"),
    _limb("upper.com_m", 0.02, 0.09, "between the shoulder hub and the elbow servo, 1 cm from the joints"),
    _limb("upper.inertia_kg_m2", 1.0e-4, 6.0e-4, "0.15-0.35 kg over a 10 cm link: m L^2/12 up to a rod-plus-end-mass"),
    _limb("lower.mass_kg", 0.40, 0.50, "distal sub-assembly about 0.54 kg (A.4) minus the wheel"),
    _limb("lower.com_m", 0.03, 0.095, "load cell mid-link, drive gearmotor at the axle end"),
    _limb("lower.inertia_kg_m2", 1.0e-4, 8.0e-4, "0.4-0.5 kg over 10 cm with the motor near the axle"),
    _limb("wheel.mass_kg", 0.04, 0.12, "rubber tyre and hub of a 9 cm wheel"),
    _limb("wheel.inertia_kg_m2", 3.0e-5, 4.0e-4,
          "bare 9 cm wheel (0.5 m r^2) up to wheel plus gearmotor rotor reflected through its gearbox"),
)
DISTAL_MASS_BOUNDS_KG = (0.50, 0.58)
BODY_MASS_BOUNDS_KG = (3.0, 4.2)


@dataclasses.dataclass(frozen=True)
class Target:
    """A published T_a the calibration fits: configuration, angle and value."""

    configuration: str
    q_rad: np.ndarray
    angle_rad: float
    Ta_J: float


def table_targets() -> list[Target]:
    """The six T_a values of Table 5.1 as calibration targets."""
    return [
        Target(row.name, np.radians(row.q_deg), math.radians(angle), value)
        for row in TABLE_5_1
        for angle, value in row.Ta_J.items()
    ]


@dataclasses.dataclass(frozen=True)
class Direction:
    """A direction in scaled parameter space and how well the targets determine it.

    Attributes
    ----------
    singular_value
        Singular value of the residual Jacobian (per unit of scaled parameter).
    loadings
        Largest components of the direction, ``(parameter name, component)``.
    """

    singular_value: float
    loadings: tuple[tuple[str, float], ...]


@dataclasses.dataclass(frozen=True)
class CalibrationResult:
    """Outcome of a calibration.

    Attributes
    ----------
    platform
        Calibrated platform (calibrated values marked as such).
    values
        Calibrated value of every :data:`PARAMETERS` entry, plus ``body.mass_kg``.
    targets
        The fitted targets.
    computed_J
        T_a of each target on the calibrated platform, through the impact QP, J.
    active_contacts
        Active contacts of each target on the calibrated platform.
    directions
        Every direction of the scaled parameter space, most determined first.
    at_bounds
        Parameters that ended within 0.1 % of a bound.
    status
        IPOPT status of the last round.
    rounds
        Number of NLP solves until the active sets agreed.
    """

    platform: Platform
    values: dict[str, float]
    targets: list[Target]
    computed_J: list[float]
    active_contacts: list[tuple[str, ...]]
    directions: list[Direction]
    at_bounds: tuple[str, ...]
    status: str
    rounds: int

    @property
    def residuals_pct(self) -> list[float]:
        """Relative error of each computed T_a against its target, percent."""
        return [100.0 * (c - t.Ta_J) / t.Ta_J for c, t in zip(self.computed_J, self.targets)]


def _physical(z: ca.SX) -> list[ca.SX]:
    return [prm.lower + z[i] * (prm.upper - prm.lower) for i, prm in enumerate(PARAMETERS)]


def _platform_vector(base: Platform, x: Sequence[ca.SX]) -> tuple[ca.SX, ca.SX, ca.SX, ca.SX]:
    """Symbolic model parameters, speed, body mass and distal mass from calibrated values."""
    p = ca.SX(base.vector())
    speed = None
    by_field = {}
    for prm, value in zip(PARAMETERS, x):
        for field in prm.fields:
            by_field[field] = value
    for field, value in by_field.items():
        if field == "approach.speed_m_s":
            speed = value
        else:
            p[PARAMETER_INDEX[field]] = value
    limb_mass = sum(p[PARAMETER_INDEX[f"{limb}.{part}.mass_kg"]] for limb in LIMBS for part in ("upper", "lower", "wheel"))
    body_mass = base.total_mass_kg - 2 * limb_mass
    p[PARAMETER_INDEX["body.mass_kg"]] = body_mass
    distal = p[PARAMETER_INDEX["rear.lower.mass_kg"]] + p[PARAMETER_INDEX["rear.wheel.mass_kg"]]
    return p, speed, body_mass, distal


def _scaled_estimate(base: Platform) -> np.ndarray:
    z0 = []
    for prm in PARAMETERS:
        field = prm.fields[0]
        value = base.speed_m_s if field == "approach.speed_m_s" else base.parameters[field]
        z0.append((value - prm.lower) / (prm.upper - prm.lower))
    return np.clip(np.array(z0), 0.0, 1.0)


def _residuals(base: Platform, z: ca.SX, targets: list[Target], active: list[tuple[bool, bool]]):
    p, speed, body_mass, distal = _platform_vector(base, _physical(z))
    residuals, signs = [], []
    for target, act in zip(targets, active):
        M, A, v1 = symbolic_impact_data(ca.DM(target.q_rad), p, target.angle_rad, speed, base.wheels_rolling)
        g = contact_pose(ca.DM(target.q_rad), p)
        sym = symbolic_indicators(M, A, v1, g, vehicle_com(g, p), target.angle_rad, base.total_mass_kg, act)
        residuals.append((sym.values["Ta"] - target.Ta_J) / target.Ta_J)
        signs.extend(sym.sign_conditions.values())
    return ca.vertcat(*residuals), ca.vertcat(*signs), body_mass, distal


def _active_sets(platform: Platform, targets: list[Target]) -> list[tuple[bool, bool]]:
    sets = []
    for t in targets:
        ind = evaluate(platform, t.q_rad, t.angle_rad)
        sets.append(("front_ground" in ind.active_contacts, "rear_ground" in ind.active_contacts))
    return sets


def _values(z: np.ndarray) -> dict[str, float]:
    return {prm.name: prm.lower + float(z[i]) * (prm.upper - prm.lower) for i, prm in enumerate(PARAMETERS)}


def calibrated_platform(base: Platform, z: np.ndarray, run: str) -> Platform:
    """``base`` with the calibrated values of scaled vector ``z`` written in, each marked
    ``calibrated`` with its bounds and reason in its source line."""
    values = _values(z)
    updates: dict[str, Quantity] = {}
    for prm in PARAMETERS:
        source = f"{run}; allowed [{prm.lower:g}, {prm.upper:g}]: {prm.reason}"
        for field in prm.fields:
            updates[field] = Quantity(values[prm.name], "calibrated", source)
    limb_mass = sum(values[f"limb.{part}.mass_kg"] for part in ("upper", "lower", "wheel"))
    lo, hi = BODY_MASS_BOUNDS_KG
    updates["body.mass_kg"] = Quantity(
        base.total_mass_kg - 4 * limb_mass, "calibrated",
        f"{run}; published total 6.797 kg minus the four calibrated limbs, kept in [{lo:g}, {hi:g}] kg",
    )
    return with_quantities(base, updates)


def calibrate(base: Platform, targets: list[Target] | None = None, run: str | None = None) -> CalibrationResult:
    """Identify the unpublished parameters of ``base`` so that T_a matches ``targets``.

    Parameters
    ----------
    base
        Platform holding the estimates (the regularisation anchor) and everything not calibrated.
    targets
        Published T_a values (default: Table 5.1).
    run
        Label of the calibration run, written into every calibrated value's source.

    Raises
    ------
    SolveError
        If IPOPT fails or the active sets do not settle.
    """
    targets = table_targets() if targets is None else targets
    run = run or f"calibrated on Table 5.1's six T_a values ({datetime.date.today().isoformat()})"
    z0 = _scaled_estimate(base)
    platform = calibrated_platform(base, z0, run)
    active = _active_sets(platform, targets)
    z_opt, status = z0, "not solved"
    for rounds in range(1, MAX_ROUNDS + 1):
        z_opt, status = _solve(base, targets, active, z0, z_opt)
        platform = calibrated_platform(base, z_opt, run)
        new_active = _active_sets(platform, targets)
        if new_active == active:
            return _result(base, platform, targets, active, z_opt, status, rounds)
        active = new_active
    raise SolveError(f"calibration active contact sets did not settle in {MAX_ROUNDS} rounds", status="unsettled")


def _solve(base: Platform, targets: list[Target], active, z0: np.ndarray, z_init: np.ndarray) -> tuple[np.ndarray, str]:
    z = ca.SX.sym("z", len(PARAMETERS))
    residuals, signs, body_mass, distal = _residuals(base, z, targets, active)
    objective = ca.sumsqr(residuals) + REGULARISATION * ca.sumsqr(z - z0)
    g = ca.vertcat(signs, body_mass, distal)
    lbg = [0.0] * signs.numel() + [BODY_MASS_BOUNDS_KG[0], DISTAL_MASS_BOUNDS_KG[0]]
    ubg = [ca.inf] * signs.numel() + [BODY_MASS_BOUNDS_KG[1], DISTAL_MASS_BOUNDS_KG[1]]
    opts = {"print_time": False, "ipopt.print_level": 0, "ipopt.sb": "yes", "ipopt.tol": 1e-12, "ipopt.max_iter": 500}
    solver = ca.nlpsol("calibration", "ipopt", {"x": z, "f": objective, "g": g}, opts)
    sol = solver(x0=z_init, lbx=0.0, ubx=1.0, lbg=lbg, ubg=ubg)
    status = solver.stats()["return_status"]
    if not solver.stats()["success"]:
        raise SolveError(f"calibration NLP did not converge: {status}", status=status)
    return np.array(sol["x"]).ravel(), status


def _directions(base: Platform, targets: list[Target], active, z_opt: np.ndarray) -> list[Direction]:
    z = ca.SX.sym("z", len(PARAMETERS))
    residuals, *_ = _residuals(base, z, targets, active)
    jac = np.array(ca.Function("residual_jacobian", [z], [ca.jacobian(residuals, z)])(z_opt))
    _, sv, vt = np.linalg.svd(jac)
    sv_full = np.concatenate([sv, np.zeros(len(PARAMETERS) - len(sv))])
    out = []
    for s, v in zip(sv_full, vt):
        top = np.argsort(-np.abs(v))[:3]
        out.append(Direction(float(s), tuple((PARAMETERS[i].name, float(v[i])) for i in top)))
    return out


def _result(base, platform, targets, active, z_opt, status, rounds) -> CalibrationResult:
    computed, contacts = [], []
    for t in targets:
        ind = evaluate(platform, t.q_rad, t.angle_rad)
        computed.append(ind.Ta)
        contacts.append(ind.active_contacts)
    values = _values(z_opt)
    values["body.mass_kg"] = platform.parameters["body.mass_kg"]
    at_bounds = tuple(prm.name for i, prm in enumerate(PARAMETERS) if min(z_opt[i], 1 - z_opt[i]) < 1e-3)
    return CalibrationResult(
        platform=platform,
        values=values,
        targets=targets,
        computed_J=computed,
        active_contacts=contacts,
        directions=_directions(base, targets, active, z_opt),
        at_bounds=at_bounds,
        status=status,
        rounds=rounds,
    )
