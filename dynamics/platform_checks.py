"""Cross-field and plausibility checks of a platform description.

A description can be well-formed and still describe no physical robot: a wheel of
1e-30 m, a body COM a hundred metres ahead, masses that do not add up. Each check raises
:class:`dynamics.errors.PlatformError` naming the field, its value and what is allowed;
the ranges are those of :mod:`dynamics.parameters`, checked by the functions of
:mod:`dynamics.plausibility` that check a robot card and its URDF too.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from .errors import PlatformError
from .parameters import COM_OUTSIDE_OUTLINE_M, JOINTS, LIMBS, PARAMETER_NAMES, POSITIVE_SUFFIXES, SEGMENTS
from .plausibility import (
    check_joint_limits,
    check_length,
    check_margin,
    check_mass,
    check_offset,
    check_outline,
    check_principal_moments,
    check_reach,
    check_speed,
    check_spin_inertia,
    is_real,
)

if TYPE_CHECKING:
    from .platform import Platform

#: The body and its limbs must add up to the total mass within this, kg.
TOTAL_MASS_TOLERANCE_KG = 1e-3


def check_platform(platform: "Platform") -> None:
    """Every check of this module, fields first, then the parameters and their relations."""
    check_fields(platform)
    check_parameters(platform)
    check_geometry(platform)
    check_total_mass(platform)


def check_fields(platform: "Platform") -> None:
    """The non-parameter fields, which :meth:`Platform.replace` may change."""
    name = platform.name
    if not (isinstance(name, str) and name.strip() and len(name.splitlines()) == 1 and name.isprintable()):
        raise PlatformError(f"platform name is {name!r}; it must be one line of printable text")
    check_mass("platform total_mass_kg", platform.total_mass_kg, error=PlatformError)
    check_length("platform track_width_m", platform.track_width_m, PlatformError)
    check_length("platform link_radius_m", platform.link_radius_m, PlatformError)
    check_speed(platform.speed_m_s, "platform speed_m_s", PlatformError)
    for name in ("stability_margin_m", "collision_margin_m"):
        check_margin(f"platform {name}", getattr(platform, name), PlatformError)
    for name in ("wheels_rolling", "spins_locked"):
        if not isinstance(getattr(platform, name), (bool, np.bool_)):
            raise PlatformError(f"platform {name} is {getattr(platform, name)!r}; it must be True or False")
    _check_joint_limits(platform)
    outline = platform.outline_m
    if outline.ndim != 2 or outline.shape[0] < 1 or outline.shape[1] != 2 or not np.all(np.isfinite(outline)):
        raise PlatformError(f"platform outline_m has shape {outline.shape}; it must be finite (k, 2) corners, k >= 1")
    check_reach("platform body.outline_m", float(np.max(np.linalg.norm(outline, axis=1))), PlatformError)
    check_outline("platform body.outline_m", outline, PlatformError)


def _check_joint_limits(platform: "Platform") -> None:
    for joint in JOINTS:
        lo, hi = platform.joint_limits_rad.get(joint, (math.nan, math.nan))
        degrees = [math.degrees(v) if is_real(v) else v for v in (lo, hi)]
        check_joint_limits(f"platform joint limits of {joint} (deg)", *degrees, error=PlatformError)


def check_parameters(platform: "Platform") -> None:
    """Model parameters: finite, positive where their unit says so, lengths and radii
    between a millimetre and ten metres, masses within the total, inertias of rigid
    bodies, each wheel (less the drive rotor it carries,
    :attr:`dynamics.platform.Platform.drive_rotor_inertia_kg_m2`) spinning with at most
    ``m r^2``."""
    rotor = platform.drive_rotor_inertia_kg_m2
    if not (is_real(rotor) and rotor >= 0.0):
        raise PlatformError(f"platform drive_rotor_inertia_kg_m2 is {rotor!r}; it must be a finite number >= 0 kg m^2")
    p = platform.parameters
    for name in PARAMETER_NAMES:
        value = p[name]
        if not is_real(value):
            raise PlatformError(f"platform parameter {name!r} is {value!r}; it must be a finite number")
        if name.endswith(POSITIVE_SUFFIXES) and not value > 0.0:
            raise PlatformError(f"platform parameter {name!r} is {value}; it must be positive")
        if name.endswith(("length_m", "radius_m")):
            check_length(f"platform {name}", value, PlatformError)
        if name.endswith("mass_kg"):
            check_mass(f"platform parameter {name!r}", value, error=PlatformError)
            if value > platform.total_mass_kg:
                raise PlatformError(f"platform parameter {name!r} is {value:g} kg, more than the total mass "
                                    f"{platform.total_mass_kg:g} kg")
    for name in PARAMETER_NAMES:
        if name.endswith("inertia_kg_m2"):
            # A planar part has one principal moment, its pitch inertia about its COM.
            mass = p[name.replace("pitch_inertia_kg_m2", "mass_kg").replace("inertia_kg_m2", "mass_kg")]
            check_principal_moments(f"platform parameter {name!r}", (p[name],), mass, PlatformError)
    for limb in LIMBS:
        wheel = f"{limb}.wheel"
        spin = p[f"{wheel}.inertia_kg_m2"] - rotor
        check_spin_inertia(f"platform parameter '{wheel}.inertia_kg_m2'", spin, p[f"{wheel}.mass_kg"],
                           p[f"{wheel}.radius_m"], PlatformError)


def check_geometry(platform: "Platform") -> None:
    """Link COMs on their links, shoulders in order, the body COM and the shoulder axes
    within :data:`dynamics.parameters.COM_OUTSIDE_OUTLINE_M` of the outline's bounding box."""
    p = platform.parameters
    for limb in LIMBS:
        for seg in SEGMENTS:
            com, length = p[f"{limb}.{seg}.com_m"], p[f"{limb}.{seg}.length_m"]
            if not 0.0 <= com <= length:
                raise PlatformError(
                    f"platform parameter {limb}.{seg}.com_m is {com}; it must lie on the link, in [0, {length}]"
                )
    if not p["body.rear_shoulder_x_m"] < p["body.front_shoulder_x_m"]:
        raise PlatformError(
            f"platform parameter body.rear_shoulder_x_m ({p['body.rear_shoulder_x_m']}) must be behind "
            f"body.front_shoulder_x_m ({p['body.front_shoulder_x_m']})"
        )
    # A link's capsule ends in its wheel's axle; inside the wheel it stays clear of the
    # terrain the wheel touches, which the clearance constraints rely on.
    for limb in LIMBS:
        radius = p[f"{limb}.wheel.radius_m"]
        if not platform.link_radius_m < radius:
            raise PlatformError(f"platform link_radius_m is {platform.link_radius_m:g} m; it must be less than "
                                f"{limb}.wheel.radius_m ({radius:g} m): a link ends inside its wheel")
    for name in ("body.rear_shoulder_x_m", "body.front_shoulder_x_m", "body.shoulder_z_m"):
        check_offset(f"platform parameter {name}", p[name], PlatformError)
    lo = platform.outline_m.min(axis=0) - COM_OUTSIDE_OUTLINE_M
    hi = platform.outline_m.max(axis=0) + COM_OUTSIDE_OUTLINE_M
    # The shoulder axes sit on the body as its COM does: a shoulder far outside the outline
    # hangs from no part of the body.
    for axis, name, what in ((0, "body.com_x_m", "the body COM"), (1, "body.com_z_m", "the body COM"),
                             (0, "body.rear_shoulder_x_m", "the shoulder axes"),
                             (0, "body.front_shoulder_x_m", "the shoulder axes"),
                             (1, "body.shoulder_z_m", "the shoulder axes")):
        if not lo[axis] <= p[name] <= hi[axis]:
            raise PlatformError(
                f"platform parameter {name} is {p[name]:g} m; {what} must lie within "
                f"{COM_OUTSIDE_OUTLINE_M:g} m of the body outline's bounding box, [{lo[axis]:g}, {hi[axis]:g}] m")


def check_total_mass(platform: "Platform") -> None:
    """The body and the four limbs add up to the total mass."""
    lumped = platform.lumped_mass_kg()
    if abs(lumped - platform.total_mass_kg) > TOTAL_MASS_TOLERANCE_KG:
        raise PlatformError(
            f"platform masses add up to {lumped:.4f} kg but platform.total_mass_kg is "
            f"{platform.total_mass_kg:.4f} kg; they must agree within {TOTAL_MASS_TOLERANCE_KG} kg"
        )
