"""The calibrated quantities of the thesis platform as the calibration's NLP uses them:
scaled over their plausible ranges, their priors, and the platform fields they set.

The quantities, their ranges and the physical argument behind each are
:mod:`dynamics.calibration_ranges` (below the calibration, so that a platform read from an
ensemble file is checked against them); they are re-exported here.
"""

from __future__ import annotations

from typing import Any, Mapping

import numpy as np

from admissible_energy.dynamics.calibration_ranges import (  # noqa: F401  (re-exported)
    BODY_MASS_RANGE_KG,
    COMPONENTS,
    HARD_LOWER,
    HARD_UPPER,
    INDEX,
    LOWER,
    NAMES,
    PARAMETERS,
    UPPER,
    CalibrationParameter,
)
from admissible_energy.dynamics.platform import LIMBS, Platform


def estimate_vector(base: Platform) -> np.ndarray:
    """The estimates (prior means) of every parameter, read from ``base``, physical units."""
    return np.array([prm.estimate(base) for prm in PARAMETERS])


def prior_widths_scaled() -> np.ndarray:
    """Prior standard deviations in scaled units (fractions of each plausible range)."""
    return np.array([prm.prior_sd / (prm.upper - prm.lower) for prm in PARAMETERS])


def to_scaled(x: np.ndarray) -> np.ndarray:
    """Physical values to scaled ones, [0, 1] over the plausible ranges."""
    return (np.asarray(x, dtype=float) - LOWER) / (UPPER - LOWER)


def to_physical(z: np.ndarray) -> np.ndarray:
    """Scaled values to physical ones."""
    return LOWER + np.asarray(z, dtype=float) * (UPPER - LOWER)


def platform_fields(values: Mapping[str, Any], base: Platform) -> dict[str, Any]:
    """Platform fields (dotted names) set by the calibrated ``values``.

    Plain arithmetic only, so ``values`` may be numbers or CasADi expressions; the body
    mass is the published total minus the four limbs.
    """
    p = base.parameters
    v = values
    fields: dict[str, Any] = {
        "approach.speed_m_s": v["approach.speed_m_s"],
        "margins.stability_m": v["margins.stability_m"],
        "body.com_x_m": v["body.com_x_m"],
        "body.com_z_m": v["body.com_z_m"],
        "body.shoulder_z_m": v["body.shoulder_z_m"],
    }
    m_upper, m_distal, m_wheel = v["limb.upper.mass_kg"], v["limb.distal.mass_kg"], v["limb.wheel.mass_kg"]
    body_mass = base.total_mass_kg - 2 * len(LIMBS) * (m_upper + m_distal)
    fields["body.mass_kg"] = body_mass
    fields["body.pitch_inertia_kg_m2"] = body_mass * v["body.gyration_m"] ** 2
    for limb in LIMBS:
        for seg, mass in (("upper", m_upper), ("lower", m_distal - m_wheel)):
            d, length = v[f"limb.{seg}.com_m"], p[f"{limb}.{seg}.length_m"]
            fields[f"{limb}.{seg}.mass_kg"] = mass
            fields[f"{limb}.{seg}.com_m"] = d
            fields[f"{limb}.{seg}.inertia_kg_m2"] = v[f"limb.{seg}.beta"] * mass * d * (length - d)
        fields[f"{limb}.wheel.mass_kg"] = m_wheel
        fields[f"{limb}.wheel.inertia_kg_m2"] = v["limb.wheel.gamma"] * m_wheel * p[f"{limb}.wheel.radius_m"] ** 2
    return fields


def values_dict(x: Any) -> dict[str, Any]:
    """``{name: x[i]}`` for a physical vector (numbers or CasADi entries)."""
    return {name: x[i] for i, name in enumerate(NAMES)}
