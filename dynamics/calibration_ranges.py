"""The calibrated quantities of the thesis platform: plausible ranges, priors and the
physical argument behind each, and the check of a calibrated platform against them.

Fourteen numbers are calibrated. Masses and lengths are calibrated directly; every inertia
is written so that it stays consistent with its part's mass, size and COM position (a
parallel-axis form) instead of being bounded on its own:

- body pitch inertia ``I_b = m_b k_b^2``: the radius of gyration ``k_b`` is calibrated,
  ``m_b`` is the published total mass minus the four limbs;
- link inertia about its COM ``I = beta m d (L - d)``: for mass spread along a link of
  length ``L`` with its COM at ``d`` from the proximal joint, ``m d (L - d)`` is the
  largest possible value (all mass at the two joints, ``beta = 1``); a uniform link has
  ``beta = 1/3``; ``beta`` is calibrated;
- wheel spin inertia ``I_w = gamma m_w r^2`` (``gamma = 1/2`` a solid disc, 1 a thin ring);
- the distal sub-assembly (lower link + wheel, published about 0.54 kg, A.4) is calibrated
  as one mass; the lower link is that mass minus the wheel.

Front and rear limbs are the same hardware, so their quantities are tied. Every
parameter has a plausible range (argued here from geometry and component classes), a
Gaussian prior (its mean the independent estimate written in the estimated platform
file, with the source there; its width stated here), and what is physically possible at
all (``hard``), which bounds the fit: a fit may leave the plausible range at a prior
cost, and that is reported as a finding.

The table lives here, below the calibration (:mod:`optim.calibration.parameters` uses it),
because a platform read from an ensemble file is checked against it: a member whose value
calibration could not reach (:func:`check_calibrated`) is refused.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Callable

import numpy as np

from .errors import PlatformError
from .platform import Platform

#: Component classes used in the arguments below (estimates, not published).
COMPONENTS = (
    "HerkuleX smart servos (about 60 rpm, thesis 3.3.1): 45-60 g for the small models, "
    "0.1-0.2 kg for the high-torque ones; the shoulder needs 3.2 N m and the elbow 1.6 N m per side (A.1)",
    "612 rpm 12 V planetary gearmotor with encoder (about 20 W, 3.3.3): a 0.2-0.3 kg class motor; "
    "an inline planetary drive carries the wheel on its output shaft, so it sits at the axle",
    "9 cm wheels (3.3.3) with thin rubber tyres and a 67.75 mm hub (5.2): 0.05-0.12 kg",
    "aluminium plate links of 0.10 m (3.3.2) and a body outline of 0.38 m x 0.10 m (estimated, inside 50 cm x 50 cm)",
)


@dataclasses.dataclass(frozen=True)
class CalibrationParameter:
    """A calibrated quantity, its plausible range and its prior.

    Attributes
    ----------
    name
        Name; ``limb.*`` quantities set the rear and front limbs together.
    unit
        SI unit (``"1"`` for a ratio).
    lower, upper
        Plausible range: the physical limits the value cannot leave.
    prior_sd
        Width (one standard deviation) of the Gaussian prior around the estimate.
    range_reason
        Why the range ends where it does.
    estimate
        The estimate (prior mean) read from a platform description.
    hard
        What is physically possible at all, ``(lower, upper)``: the bounds of a fit in
        which this parameter's plausible range is relaxed.
    derived
        How the value is computed from platform fields, for a quantity that is not a
        field itself (empty for one that is).
    """

    name: str
    unit: str
    lower: float
    upper: float
    prior_sd: float
    range_reason: str
    estimate: Callable[[Platform], float]
    hard: tuple[float, float]
    derived: str = ""

    def scaled(self, value: float) -> float:
        """``value`` scaled to [0, 1] over the plausible range."""
        return (value - self.lower) / (self.upper - self.lower)

    def physical(self, z: Any) -> Any:
        """The value of scaled ``z`` (number or CasADi expression)."""
        return self.lower + z * (self.upper - self.lower)


def _p(name: str) -> Callable[[Platform], float]:
    return lambda platform: float(platform.parameters[name])


def _body_gyration(platform: Platform) -> float:
    p = platform.parameters
    return math.sqrt(p["body.pitch_inertia_kg_m2"] / p["body.mass_kg"])


def _link_beta(seg: str) -> Callable[[Platform], float]:
    def beta(platform: Platform) -> float:
        p = platform.parameters
        m, d, L = p[f"rear.{seg}.mass_kg"], p[f"rear.{seg}.com_m"], p[f"rear.{seg}.length_m"]
        return p[f"rear.{seg}.inertia_kg_m2"] / (m * d * (L - d))

    return beta


def _distal_mass(platform: Platform) -> float:
    p = platform.parameters
    return p["rear.lower.mass_kg"] + p["rear.wheel.mass_kg"]


def _wheel_gamma(platform: Platform) -> float:
    p = platform.parameters
    return p["rear.wheel.inertia_kg_m2"] / (p["rear.wheel.mass_kg"] * p["rear.wheel.radius_m"] ** 2)


PARAMETERS: tuple[CalibrationParameter, ...] = (
    CalibrationParameter(
        "approach.speed_m_s", "m/s", 0.95, 1.25, 0.05,
        "the experiments drove at 1.13 m/s (4 rev/s on 9 cm wheels, 5.2); Section 5.1 does not state the speed "
        "behind Table 5.1: -16 % to +11 %", lambda pl: float(pl.speed_m_s), (0.5, 2.0)),
    CalibrationParameter(
        "body.com_x_m", "m", -0.06, 0.06, 0.03,
        "batteries and boards within the central 12 cm of a front/rear symmetric body (shoulder servos at +-0.15 m)",
        _p("body.com_x_m"), (-0.19, 0.19)),
    CalibrationParameter(
        "body.com_z_m", "m", -0.04, 0.04, 0.02,
        "inside the 10 cm tall body, 1 cm clear of its top and bottom plates", _p("body.com_z_m"), (-0.05, 0.05)),
    CalibrationParameter(
        "body.gyration_m", "m", 0.075, 0.14, 0.016,
        "pitch radius of gyration about the body COM (I_b = m_b k_b^2): 0.075 m with all but the four shoulder "
        "servos (at +-0.15 m) packed within +-5 cm; 0.113 m a uniform 0.38 m x 0.10 m box; 0.14 m with the mass "
        "pushed to the ends of the outline (I_b 0.02-0.07 kg m^2 for 3.65 kg)", _body_gyration, (0.02, 0.19),
        "sqrt(body.pitch_inertia_kg_m2 / body.mass_kg)"),
    CalibrationParameter(
        "body.shoulder_z_m", "m", -0.045, 0.045, 0.02,
        "shoulder servo axes inside the 10 cm body height, 5 mm clear of its faces", _p("body.shoulder_z_m"), (-0.05, 0.05)),
    CalibrationParameter(
        "margins.stability_m", "m", 0.0, 0.05, 0.015,
        "the thesis keeps the COM between the wheel contacts (5.1) with no stated margin: 0 (none) to 5 cm",
        lambda pl: float(pl.stability_margin_m), (-0.05, 0.15)),
    CalibrationParameter(
        "limb.upper.mass_kg", "kg", 0.12, 0.35, 0.05,
        "two aluminium link plates (about 30 g) and the elbow servo of the HerkuleX class (0.05-0.2 kg) with its "
        "horn, bearings and screws", _p("rear.upper.mass_kg"), (0.05, 0.6)),
    CalibrationParameter(
        "limb.upper.com_m", "m", 0.01, 0.09, 0.02,
        "anywhere between the shoulder hub and the elbow, 1 cm from each joint (where the elbow servo sits is "
        "not published)", _p("rear.upper.com_m"), (0.001, 0.099)),
    CalibrationParameter(
        "limb.upper.beta", "1", 0.15, 1.0, 0.2,
        "I = beta m d (L - d): 1 is the largest inertia mass on the link can have (all of it at the joints), "
        "1/3 a uniform link, 0.15 a servo-sized lump at the COM", _link_beta("upper"), (0.01, 1.0),
        "rear.upper.inertia_kg_m2 / (mass_kg com_m (length_m - com_m))"),
    CalibrationParameter(
        "limb.distal.mass_kg", "kg", 0.486, 0.594, 0.027,
        "distal sub-assembly (lower link, load cell, drive gearmotor, wheel) published as about 0.54 kg (A.4): "
        "+-10 % (its own range: a published value)", _distal_mass, (0.486, 0.594), "rear.lower.mass_kg + rear.wheel.mass_kg"),
    CalibrationParameter(
        "limb.lower.com_m", "m", 0.01, 0.095, 0.02,
        "COM of the lower link with its load cell and gearmotor (wheel excluded), from the elbow: the gearmotor "
        "sits at the axle end (estimate 0.08 m), the range allows any placement 1 cm from the elbow to 5 mm "
        "from the axle", _p("rear.lower.com_m"), (0.001, 0.099)),
    CalibrationParameter(
        "limb.lower.beta", "1", 0.15, 1.0, 0.2, "as limb.upper.beta, for the lower link", _link_beta("lower"), (0.01, 1.0),
        "rear.lower.inertia_kg_m2 / (mass_kg com_m (length_m - com_m))"),
    CalibrationParameter(
        "limb.wheel.mass_kg", "kg", 0.05, 0.12, 0.02, "tyre and hub of a 9 cm wheel", _p("rear.wheel.mass_kg"), (0.01, 0.3)),
    CalibrationParameter(
        "limb.wheel.gamma", "1", 0.4, 1.0, 0.15,
        "spin inertia I_w = gamma m_w r^2: 0.5 a solid disc, 1 a thin ring; a hub with a rubber tyre lies "
        "between (the gearmotor rotor, reflected through its gearbox, is not part of the thesis's CAD bodies)",
        _wheel_gamma, (0.1, 1.0), "rear.wheel.inertia_kg_m2 / (mass_kg radius_m^2)"),
)
NAMES: tuple[str, ...] = tuple(prm.name for prm in PARAMETERS)
INDEX: dict[str, int] = {name: i for i, name in enumerate(NAMES)}
LOWER = np.array([prm.lower for prm in PARAMETERS])
UPPER = np.array([prm.upper for prm in PARAMETERS])
HARD_LOWER = np.array([prm.hard[0] for prm in PARAMETERS])
HARD_UPPER = np.array([prm.hard[1] for prm in PARAMETERS])
#: Body mass (published total minus the four limbs) kept within, kg.
BODY_MASS_RANGE_KG = (3.0, 4.2)


#: A calibrated value may pass an end of its ``hard`` range by this fraction of the range (a
#: fit stops on a bound to the solver's tolerance; an ensemble file prints 12 digits).
HARD_RANGE_TOLERANCE = 1e-6


def check_calibrated(platform: Platform, subject: str = "platform") -> None:
    """Each calibrated quantity of ``platform`` within what calibration can reach: its
    ``hard`` range (the bounds of every fit), and the body mass within
    :data:`BODY_MASS_RANGE_KG`; the front limb the rear limb's hardware.

    Raises
    ------
    PlatformError
        One line beginning with ``subject``, naming the quantity (and the fields it is
        computed from), its value and the range.
    """
    p = platform.parameters
    for name in (n for n in p if n.startswith("front.")):
        rear = p[name.replace("front.", "rear.", 1)]
        if abs(p[name] - rear) > 1e-9 * max(abs(rear), 1e-12):
            raise PlatformError(f"{subject}: {name} is {p[name]:.12g} but {name.replace('front.', 'rear.', 1)} is "
                                f"{rear:.12g}; calibration ties the front limb to the rear one (the same hardware)")
    for prm in PARAMETERS:
        lo, hi = prm.hard
        slack = HARD_RANGE_TOLERANCE * (hi - lo)
        value = prm.estimate(platform)
        if not lo - slack <= value <= hi + slack:
            what = f"{prm.name} ({prm.derived})" if prm.derived else prm.name
            unit = "" if prm.unit == "1" else f" {prm.unit}"
            raise PlatformError(f"{subject}: {what} is {value:.6g}{unit}; calibration reaches [{lo:g}, {hi:g}]{unit} "
                                "(what is physically possible, the bounds of every fit)")
    lo, hi = BODY_MASS_RANGE_KG
    mass = p["body.mass_kg"]
    if not lo - HARD_RANGE_TOLERANCE * (hi - lo) <= mass <= hi + HARD_RANGE_TOLERANCE * (hi - lo):
        raise PlatformError(f"{subject}: body.mass_kg is {mass:.6g} kg; calibration keeps it in [{lo:g}, {hi:g}] kg "
                            "(the published total less the four limbs)")
