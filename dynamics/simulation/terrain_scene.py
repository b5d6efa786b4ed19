"""A terrain profile (:mod:`dynamics.terrain_profile`) as MuJoCo geoms.

The flat ground stays the plane ``z = 0`` (a half-space); every other piece is a box
whose top face is the piece, in one static body named :data:`TERRAIN_BODY`, so contact
sensors can read a wheel's force on the whole terrain above the ground. A vertical face
(a step) is the left face of the box of the piece on top of it, boxes of horizontal
pieces reaching down into the ground; sloped boxes are :data:`THICKNESS_M` thick (the
wedges between boxes at a corner lie inside the terrain, beyond a wheel's reach).

A concave arc is a chain of chords, each a box: its vertices lie on the arc, the chord
angle steps by at most :data:`ARC_STEP_RAD`, so the contact normal is within half a step
(0.5 deg) of the true one, and the surface lies at most the sagitta
``R (1 - cos(step / 2))`` (3.8e-5 R) above the arc along its normal (the ramp's z(x) is
convex; in height, the sagitta over the cosine of the local angle; :func:`arc_chord_error_m`).
Each chord junction is a concave corner of one step: a wheel rolling over it meets a small
impact of its own, of order ``sin^2(step)`` (3e-4) of its energy, which the true arc has not.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from typing import Mapping

from ..errors import InputError
from ..terrain_profile import Piece, TerrainProfile, build

TERRAIN_BODY = "terrain"
#: Thickness of the box under a sloped piece, m.
THICKNESS_M = 0.3
#: Largest change of angle between two chords of an arc, rad (1 deg).
ARC_STEP_RAD = math.radians(1.0)
#: Length given to the unbounded last piece, m.
LAST_PIECE_M = 6.0


def arc_chords(piece: Piece) -> list[tuple[float, float, float, float]]:
    """Chords ``(x0, z0, x1, z1)`` of an arc piece, vertices on the arc, m."""
    n = max(1, math.ceil((piece.angle1_rad - piece.angle0_rad) / ARC_STEP_RAD - 1e-9))
    cx, cz = piece.centre()
    angles = [piece.angle0_rad + (piece.angle1_rad - piece.angle0_rad) * i / n for i in range(n + 1)]
    pts = [(cx + piece.radius_m * math.sin(a), cz - piece.radius_m * math.cos(a)) for a in angles]
    return [(*a, *b) for a, b in zip(pts[:-1], pts[1:])]


def arc_chord_error_m(piece: Piece) -> float:
    """Largest depth of the chord chain below the arc (the sagitta of one chord), m."""
    n = max(1, math.ceil((piece.angle1_rad - piece.angle0_rad) / ARC_STEP_RAD - 1e-9))
    return piece.radius_m * (1.0 - math.cos((piece.angle1_rad - piece.angle0_rad) / n / 2.0))


def segments(profile: TerrainProfile) -> list[tuple[float, float, float, float]]:
    """Straight segments ``(x0, z0, x1, z1)`` of the surface above the ground plane, m
    (vertical faces left out: they are the sides of the next box)."""
    out = []
    for piece in profile.pieces[1:]:
        if piece.kind == "arc":
            out.extend(arc_chords(piece))
        elif not piece.vertical:
            x1, z1 = piece.x1_m, piece.z1_m
            if math.isinf(x1):
                x1 = piece.x0_m + LAST_PIECE_M * math.cos(piece.angle0_rad)
                z1 = piece.z0_m + LAST_PIECE_M * math.sin(piece.angle0_rad)
            out.append((piece.x0_m, piece.z0_m, x1, z1))
    return [s for s in out if s[1] > 0.0 or s[3] > 0.0]  # a flat piece at z = 0 is the ground plane


def add_terrain(world: ET.Element, profile: TerrainProfile, width_m: float, attributes: dict[str, str],
                friction: str) -> None:
    """Add the boxes of ``profile`` to ``world`` in the body :data:`TERRAIN_BODY`; the first is named
    ``slope``, the others ``slope_2``, ``slope_3``..."""
    body = ET.SubElement(world, "body", name=TERRAIN_BODY)
    for i, (x0, z0, x1, z1) in enumerate(segments(profile)):
        length, angle = math.hypot(x1 - x0, z1 - z0), math.atan2(z1 - z0, x1 - x0)
        # horizontal boxes reach into the ground (a step's face is their side); sloped ones are THICKNESS_M thick
        thickness = z0 + THICKNESS_M if angle == 0.0 else THICKNESS_M
        nx, nz = -math.sin(angle), math.cos(angle)
        cx, cz = (x0 + x1) / 2 - nx * thickness / 2, (z0 + z1) / 2 - nz * thickness / 2
        name = "slope" if i == 0 else f"slope_{i + 1}"
        ET.SubElement(body, "geom", name=name, type="box", pos=f"{cx!r} 0.0 {cz!r}",
                      size=f"{length / 2!r} {width_m / 2!r} {thickness / 2!r}",
                      quat=f"{math.cos(-angle / 2)!r} 0.0 {math.sin(-angle / 2)!r} 0.0",
                      friction=friction, rgba="0.85 0.7 0.5 1", **attributes)


def contact_angle(kind: str, sizes: Mapping[str, float] | None, angle_rad: float | None,
                  wheel_radius_m: float) -> float:
    """Angle of the first contact of a climb on terrain ``kind``, rad: the slope a front
    wheel first touches as it touches the terrain (see :func:`placed_profile`).

    ``angle_rad`` (``--angle``) is required for ``slope``, ``plateau`` and ``two-slopes``
    (their first slope) and refused for a ``step`` (met at its top edge, at
    ``acos((r - h) / r)``) and an ``arc`` (met by its first chord, half an
    :data:`ARC_STEP_RAD`: the true arc has no impact).

    Raises
    ------
    InputError
        An angle given or missing, a size set by the climb, a size out of range, or a step
        as high as the wheel radius (a vertical face, beyond the impact model's angles).
    """
    sizes = dict(sizes or {})
    derived = kind in ("step", "arc")
    if derived and angle_rad is not None:
        raise InputError(f"--angle is refused with terrain {kind}: its sizes set the angle of the first contact; "
                         "leave out --angle")
    if not derived and angle_rad is None:
        raise InputError("--angle is required (the angle of the terrain's first slope, degrees)")
    for name in ("angle_rad", "angle_deg", "foot_x_m"):
        if name in sizes:
            raise InputError(f"terrain size {name} is set by the climb (--angle and the start), not by a terrain size")
    if kind == "step":
        height = build("step", sizes).pieces[1].z1_m
        if height >= wheel_radius_m:
            raise InputError(f"terrain step height_m is {height:g}; a step as high as the wheel radius "
                             f"({wheel_radius_m:g} m) is met by its vertical face, which the impact model "
                             "(slope angles below 90 deg) does not take")
        return math.acos((wheel_radius_m - height) / wheel_radius_m)
    if kind == "arc":
        arc = build("arc", sizes).pieces[1]
        if arc.radius_m <= wheel_radius_m:  # the wheel could not follow it: it would touch the arc's ends
            raise InputError(f"terrain radius_m is {arc.radius_m:g}; a concave arc must be wider than the wheel "
                             f"radius ({wheel_radius_m:g} m) for the wheel to roll on it")
        first = arc_chords(arc)[0]
        return math.atan2(first[3] - first[1], first[2] - first[0])
    if kind == "slope" and sizes:
        raise InputError(f"terrain slope has no sizes besides --angle, got {', '.join(sizes)}")
    profile = build(kind, {**sizes, "angle_rad": angle_rad})  # the sizes checked before a simulation
    _check_first_slope(kind, profile, float(angle_rad), wheel_radius_m)
    return float(angle_rad)


def _check_first_slope(kind: str, profile: TerrainProfile, angle_rad: float, wheel_radius_m: float) -> None:
    """Refuse a first slope too short for the wheel to touch it as the impact model has it.

    A wheel of radius r rolling on the ground touches a slope of angle a at ``r tan(a/2)``
    from its foot, ``r (1 - cos a)`` high. A plateau lower than that is met by its top edge
    (a step's impact, at another angle); on two slopes the wheel, rolling on the first,
    touches the second while still ``r tan((a2 - a)/2)`` before their corner.
    """
    first = profile.pieces[1]
    length = math.hypot(first.x1_m - first.x0_m, first.z1_m - first.z0_m)
    touch = wheel_radius_m * math.tan(angle_rad / 2.0)
    if kind == "plateau" and length <= touch:
        raise InputError(f"terrain plateau height_m is {first.z1_m:g}; a front wheel of radius {wheel_radius_m:g} m "
                         f"touches a {math.degrees(angle_rad):.4g} deg slope "
                         f"{wheel_radius_m * (1.0 - math.cos(angle_rad)):.3g} m high, so a plateau that low is met "
                         "by its top edge: give height_m above that, or terrain step")
    if kind == "two-slopes":
        need = touch + wheel_radius_m * math.tan(max(profile.pieces[2].angle0_rad - angle_rad, 0.0) / 2.0)
        if length <= need:
            raise InputError(f"terrain two-slopes length_m is {length:g}; a front wheel of radius "
                             f"{wheel_radius_m:g} m touches the first slope {touch:.3g} m from its foot and rolls "
                             f"on it to the second only if length_m exceeds {need:.3g} m")


def placed_profile(kind: str, sizes: Mapping[str, float] | None, angle_rad: float,
                   foot_x_m: float) -> TerrainProfile | None:
    """The terrain of a climb whose front wheels first touch it as they would touch a slope
    of ``angle_rad`` (:func:`contact_angle`) with its foot at ``foot_x_m``; ``None`` for
    the single slope (the slope plane of :mod:`dynamics.simulation.mjcf`).

    A step's face stands ``h / tan(a)`` beyond the foot of its edge contact's tangent plane;
    the other terrains rise from ``foot_x_m``.
    """
    sizes = dict(sizes or {})
    if kind == "slope":
        return None
    if kind == "step":
        height = build("step", sizes).pieces[1].z1_m
        return build("step", {**sizes, "foot_x_m": foot_x_m + height / math.tan(angle_rad)})
    if kind == "arc":
        return build("arc", {**sizes, "foot_x_m": foot_x_m})
    return build(kind, {**sizes, "angle_rad": angle_rad, "foot_x_m": foot_x_m})
