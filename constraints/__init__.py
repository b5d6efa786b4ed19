"""Feasibility constraints of a configuration at the onset of contact.

Every constraint is a named expression ``c(points, theta) >= 0`` written once with
arithmetic that works on CasADi SX and on numbers alike: fed the symbolic world points of
:func:`dynamics.model.world_points` it is an NLP constraint; fed numeric points from an
independent kinematics (Pinocchio, :mod:`dynamics.reference`) it is the numeric twin that
verifies an optimum.
"""

from .collision import collision_constraints
from .joint_limits import joint_limit_constraints
from .stability import stability_constraints
from .terrain import TerrainMargins, all_constraints

__all__ = [
    "TerrainMargins",
    "all_constraints",
    "collision_constraints",
    "joint_limit_constraints",
    "stability_constraints",
]
