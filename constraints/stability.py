"""Static stability: the COM stays between the wheel contacts, on the flat and on the slope.

On flat ground the COM must lie horizontally between the rear and front contact points.
On the slope the whole vehicle, in the same configuration, is rotated by ``theta``: the
vertical through the COM meets the wheels' contact line at ``x_com - z_com tan(theta)``
(in the vehicle's flat-ground frame, contact line at z = 0), which must also lie between
the contacts. Uphill the support point moves backwards, so the rear bound is the one that
binds for steep slopes.
"""

from __future__ import annotations

from typing import Any, Mapping

import casadi as ca


def stability_constraints(points: Mapping[str, Any], theta: Any, margin_m: Any) -> dict[str, Any]:
    """Named stability constraints, each ``>= 0`` when satisfied (metres of spare distance)."""
    com = points["vehicle_com"]
    rear_x, front_x = points["rear_wheel"][0], points["front_wheel"][0]
    support_on_slope = com[0] - com[1] * ca.tan(theta)
    return {
        "stability_flat_rear": com[0] - rear_x - margin_m,
        "stability_flat_front": front_x - com[0] - margin_m,
        "stability_slope_rear": support_on_slope - rear_x - margin_m,
        "stability_slope_front": front_x - support_on_slope - margin_m,
    }
