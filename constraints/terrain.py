"""Margins and the assembly of every terrain-related constraint."""

from __future__ import annotations

import dataclasses
from typing import Any, Mapping

from .collision import collision_constraints
from .stability import stability_constraints


@dataclasses.dataclass(frozen=True)
class TerrainMargins:
    """Margins of the feasibility constraints.

    Attributes
    ----------
    stability_m
        Horizontal distance kept between the COM's support point and each wheel contact, m.
    collision_m
        Clearance kept between the terrain and every non-wheel surface (the links'
        capsules, the body outline's corners), m.
    link_radius_m
        Radius of the links' capsules, m (:attr:`dynamics.platform.Platform.link_radius_m`):
        the joint points keep ``link_radius_m + collision_m`` off the terrain.
    """

    stability_m: Any
    collision_m: Any
    link_radius_m: Any

    @classmethod
    def of(cls, kept: Mapping[str, Any], link_radius_m: Any) -> TerrainMargins:
        """The margins of the stability and terrain clearance families from ``kept``, by
        family name (:func:`constraints.families.margins`, or the NLP parameter vector's
        entries), and the links' radius ``link_radius_m`` (m): one reading for the NLP and
        the verification."""
        return cls(kept["stability"], kept["terrain clearance"], link_radius_m)


def all_constraints(
    points: Mapping[str, Any], theta: Any, radii: tuple[Any, Any], margins: TerrainMargins, n_corners: int
) -> dict[str, Any]:
    """Stability and collision constraints by name, each ``>= 0`` when satisfied.

    Parameters
    ----------
    points
        World points at the contact pose (see :func:`dynamics.model.world_points`).
    theta
        Slope angle, rad.
    radii
        Rear and front wheel radii, m.
    margins
        Constraint margins.
    n_corners
        Number of body outline corners (``corner_0`` ... in ``points``).
    """
    out = stability_constraints(points, theta, margins.stability_m)
    out.update(collision_constraints(points, theta, radii, margins.collision_m, n_corners, margins.link_radius_m))
    return out
