"""The independent re-evaluation of a configuration that verifies an optimum.

Nothing here is what the NLP evaluates (:mod:`dynamics.symbolic_indicators`, the CasADi
model of :mod:`dynamics.model`): one pass of the Pinocchio reference
(:meth:`dynamics.reference.PinocchioReference.impact_data`) gives the contact pose, the
mass matrix, the contact rows and the world points; the points give the feasibility
constraints, the matrices the impact LCP and the indicators. The LCP is enumerated over
its contact sets either in compiled C (:mod:`dynamics.reference_impact`: the pose, the
planar matrices and the contact sets of :mod:`dynamics.impact_sets` from the Pinocchio
pass's numbers, in one generated function) or by numpy
(:meth:`~dynamics.reference.PinocchioReference.impact_data`,
:func:`dynamics.impact.solve_enumeration` and the projectors of :mod:`dynamics.indicators`,
the reference the compiled one is tested against). Which one runs is decided once, by :func:`verifier`, and stated in the result
of an optimisation; an error of either is an error of the verification, never a reason
to try the other.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from admissible_energy.dynamics.climb_indicator import numeric_climb
from admissible_energy.dynamics.impact_sets import select_set
from admissible_energy.dynamics.indicators import (
    Indicators,
    check_pose,
    com_energy,
    indicators_from_data,
    kinetic_energy,
    make_indicators,
)
from admissible_energy.dynamics.compiler import default_jit, jit_available
from admissible_energy.dynamics.environment import setting
from admissible_energy.dynamics.platform import Platform
from admissible_energy.dynamics.reference import PinocchioReference, reference_for
from admissible_energy.dynamics.reference_impact import reference_impact

from .feasibility import constraints_at

#: The verifiers: the compiled enumeration of every contact set, and numpy's.
VERIFIERS = ("compiled", "numpy")


@dataclasses.dataclass(frozen=True)
class Reevaluation:
    """Indicators and feasibility constraints of one configuration, re-evaluated.

    Attributes
    ----------
    indicators
        Every indicator (the impact LCP enumerated on the Pinocchio mass matrix and rows).
    constraints
        Every feasibility constraint by name, ``>= 0`` when met (m, or rad for joint limits).
    """

    indicators: Indicators
    constraints: dict[str, float]


def verifier() -> tuple[str, str]:
    """``(name, why)``: ``"compiled"`` where Functions are compiled by default
    (:func:`dynamics.compiler.default_jit`: a C compiler answers and ``ADMISSIBLE_JIT`` is not
    off) and kept (a disk cache, :func:`dynamics.jit.cache_folder`: compiled once per
    machine), else ``"numpy"``, with the reason."""
    if not default_jit():
        reason = jit_available() or "ADMISSIBLE_JIT is off"
    elif setting("ADMISSIBLE_JIT_CACHE") is False:
        # What makes cache_folder() None, read without building the folder's path.
        # Compiling costs seconds; without a cache every process would pay them again.
        reason = "ADMISSIBLE_JIT_CACHE=0: nothing compiled is kept"
    else:
        return "compiled", "every contact set in compiled C"
    return "numpy", f"numpy enumeration of the contact sets ({reason})"


def pre_impact_velocity(platform: Platform, speed_m_s: float) -> np.ndarray:
    """Generalized velocity just before impact, shape (9,): the body at ``speed_m_s`` along
    +x, joints still, wheels rolling without slip (spin ``-speed / radius``, rad/s) where
    the platform's wheels roll, else not spinning."""
    v1 = np.zeros(9)
    v1[0] = speed_m_s
    if platform.wheels_rolling:
        v1[7] = -speed_m_s / platform.parameters["rear.wheel.radius_m"]
        v1[8] = -speed_m_s / platform.parameters["front.wheel.radius_m"]
    return v1


def reevaluate(platform: Platform, q: np.ndarray, angle_rad: float, speed_m_s: float,
               method: str | None = None, reference: PinocchioReference | None = None) -> Reevaluation:
    """Re-evaluate the joint angles ``q`` (4,), rad, at slope ``angle_rad`` (rad) and
    approach speed ``speed_m_s`` (m/s).

    Parameters
    ----------
    method
        ``"compiled"`` or ``"numpy"`` (:data:`VERIFIERS`); default :func:`verifier`'s.
    reference
        The platform's Pinocchio reference (:func:`dynamics.reference.reference_for`'s,
        looked up when not given; an optimisation looks it up once).

    Raises
    ------
    PoseError, ImpactError
        No contact pose, or no consistent contact set.
    """
    method = verifier()[0] if method is None else method
    reference = reference_for(platform) if reference is None else reference
    v1 = pre_impact_velocity(platform, speed_m_s)
    mass = platform.lumped_mass_kg()
    if method == "compiled":
        data = reference_impact(reference, platform.spins_locked)(q, angle_rad, v1)
        g, M, points = data.g, data.M, data.points
        wheels = np.column_stack([points["rear_wheel"], points["front_wheel"]])
        check_pose(g, wheels, platform, q)
        sets = select_set(data.sets, v1)
        T = kinetic_energy(M, v1)
        energies = {"T": T, "Ta": sets.Ta, "Tc": T - sets.Ta,
                    "Ta_com": com_energy(sets.va, g, points["vehicle_com"], angle_rad, mass), "Ta_ul": sets.Ta_ul,
                    "T_post": kinetic_energy(M, sets.impact.v2)}
        impact, va = sets.impact, sets.va
    elif method == "numpy":
        g, M, A, points = reference.impact_data(q, angle_rad)
        wheels = np.column_stack([points["rear_wheel"], points["front_wheel"]])
        check_pose(g, wheels, platform, q)
        energies, impact, va = indicators_from_data(M, A, v1, g, points["vehicle_com"], angle_rad, mass,
                                                    "enumeration", platform.spins_locked)
    else:
        raise ValueError(f"verifier is {method!r}; allowed: {', '.join(VERIFIERS)}")
    energies["climb"] = numeric_climb(wheels, points["vehicle_com"], angle_rad, mass,
                                      platform.parameters["front.wheel.radius_m"])
    indicators = make_indicators(q, angle_rad, speed_m_s, energies, impact, v1, va)
    return Reevaluation(indicators, constraints_at(platform, points, q, angle_rad))
