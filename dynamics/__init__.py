"""Planar multibody model of a symmetric four-wheeled, wheel-legged vehicle.

Robot descriptions (:mod:`dynamics.platform`), the CasADi symbolic model
(:mod:`dynamics.model`), the impact problem (:mod:`dynamics.impact`) and the
admissible-energy indicators (:mod:`dynamics.indicators`).
"""

from .errors import AdmissibleError, ImpactError, InputError, PlatformError, PoseError, SolveError

__all__ = ["AdmissibleError", "ImpactError", "InputError", "PlatformError", "PoseError", "SolveError"]
