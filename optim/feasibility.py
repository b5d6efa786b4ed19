"""Is a configuration feasible? The feasibility constraints of one configuration, checked.

:func:`dynamics.indicators.evaluate` computes the indicators of any configuration within
one turn that has a contact pose, feasible or not: a user may want T_a of a configuration
that tips over, or that lies beyond today's joint limits. :func:`check_feasibility` says
whether the configuration meets the constraints an optimum must meet (joint limits,
terrain clearance, static stability on the flat and on the slope, with the platform's
margins), on the Pinocchio reference kinematics, and by how much each violated constraint
is missed.
"""

from __future__ import annotations

import dataclasses
from typing import Sequence

import numpy as np

from admissible_energy.constraints import TerrainMargins, all_constraints, joint_limit_constraints
from admissible_energy.dynamics.indicators import as_number, check_inputs
from admissible_energy.dynamics.platform import Platform, require_platform
from admissible_energy.dynamics.reference import reference_for

#: A constraint counts as met down to this violation (m, or rad for joint limits); an
#: optimum is verified to it too (:mod:`optim.solve`).
VIOLATION_TOLERANCE = 1e-6


def reference_constraints(platform: Platform, q_rad: np.ndarray, angle_rad: float) -> dict[str, float]:
    """Every feasibility constraint (>= 0 when met) on the Pinocchio reference kinematics."""
    return constraints_at(platform, reference_for(platform).world_points(q_rad), q_rad, angle_rad)


def constraints_at(platform: Platform, points: dict[str, np.ndarray], q_rad: np.ndarray,
                   angle_rad: float) -> dict[str, float]:
    """:func:`reference_constraints` from world points (m) already computed on the reference."""
    radii = (platform.parameters["rear.wheel.radius_m"], platform.parameters["front.wheel.radius_m"])
    margins = TerrainMargins(platform.stability_margin_m, platform.collision_margin_m)
    values = all_constraints(points, angle_rad, radii, margins, len(platform.outline_m))
    values.update(joint_limit_constraints(q_rad, platform.joint_limits_rad))
    return {k: float(v) for k, v in values.items()}


@dataclasses.dataclass(frozen=True)
class Feasibility:
    """The feasibility of one configuration at one slope angle.

    Attributes
    ----------
    feasible
        Whether every constraint holds (within :data:`VIOLATION_TOLERANCE`).
    violations
        Violated constraints by name, each with the amount it is missed by (m, or rad
        for joint limits), largest first.
    not_checked
        What was not checked and why, one line each (``feasible`` is then that of the
        rest): static stability on a slope steeper than the models check it on.
    """

    feasible: bool
    violations: dict[str, float]
    not_checked: tuple[str, ...] = ()


def check_feasibility(platform: Platform, q_rad: Sequence[float], angle_rad: float) -> Feasibility:
    """Check the feasibility constraints of joint angles ``q_rad`` (rad) on a slope of
    ``angle_rad`` (rad).

    Raises
    ------
    InputError, PoseError
        For invalid input or a configuration without a contact pose.
    """
    platform = require_platform(platform)
    angle_rad = as_number("obstacle angle", angle_rad)
    q = check_inputs(q_rad, angle_rad, platform.speed_m_s)
    values = reference_constraints(platform, np.asarray(q), angle_rad)
    missed = {name: -value for name, value in values.items() if value < -VIOLATION_TOLERANCE}
    ordered = dict(sorted(missed.items(), key=lambda item: -item[1]))
    return Feasibility(not ordered, ordered)
