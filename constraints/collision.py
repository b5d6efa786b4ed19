"""Collision avoidance at the onset of contact: only the wheels touch the terrain.

The terrain is the ground ``z = 0`` and the slope plane through the front wheels' contact
point. Each link is a capsule of radius ``link_radius_m`` about the segment between its
joints (the lower link's ends in its wheel's axle): a segment swept by a ball. Its distance
from a plane is that of the nearer end less the radius, so the capsule's surface keeps the
clearance ``margin_m`` where its joint points keep ``link_radius_m + margin_m``; the wheel
ends lie inside wheels larger than the capsules (:mod:`dynamics.platform_checks`), which
keep their own clearance. The body outline's corners are the body's surface and keep
``margin_m``; the space above both planes is convex, so the outline's edges stay clear too.
"""

from __future__ import annotations

from typing import Any, Mapping

import casadi as ca

from admissible_energy.dynamics.model import JOINT_POINTS


def _slope_distance(point: Any, front_wheel: Any, normal: tuple[Any, Any], front_radius: Any) -> Any:
    """Signed distance of ``point`` from the slope plane, m, positive on the free side
    (``normal``: the slope's unit normal (x, z))."""
    nx, nz = normal
    return nx * (point[0] - front_wheel[0]) + nz * (point[1] - front_wheel[1]) + front_radius


def collision_constraints(
    points: Mapping[str, Any], theta: Any, radii: tuple[Any, Any], margin_m: Any, n_corners: int,
    link_radius_m: Any
) -> dict[str, Any]:
    """Named clearance constraints, each ``>= 0`` when satisfied (metres of spare clearance).

    Parameters
    ----------
    points
        World points at the contact pose (see :func:`dynamics.model.world_points`), m.
    theta
        Slope angle, rad.
    radii
        Rear and front wheel radii, m.
    margin_m
        Clearance of the robot's surface from the terrain, m.
    n_corners
        Number of body outline corners (``corner_0`` ... in ``points``).
    link_radius_m
        Radius of the links' capsules, m: the joint points keep ``link_radius_m + margin_m``.
    """
    rear_radius, front_radius = radii
    front = points["front_wheel"]
    kept = {**{name: link_radius_m + margin_m for name in JOINT_POINTS},
            **{f"corner_{i}": margin_m for i in range(n_corners)}}
    normal = (-ca.sin(theta), ca.cos(theta))
    out: dict[str, Any] = {}
    for name, clearance in kept.items():
        pt = points[name]
        out[f"clear_ground_{name}"] = pt[1] - clearance
        out[f"clear_slope_{name}"] = _slope_distance(pt, front, normal, front_radius) - clearance
    rear = points["rear_wheel"]
    out["clear_slope_rear_wheel"] = _slope_distance(rear, front, normal, front_radius) - rear_radius - margin_m
    out["wheel_separation"] = front[0] - rear[0] - rear_radius - front_radius - margin_m
    return out
