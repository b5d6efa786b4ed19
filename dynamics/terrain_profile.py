"""Planar terrain profiles z(x) made of pieces, and where a wheel meets their next rise.

A profile is a sequence of pieces joined end to end, continuous in height, starting on
flat ground ``z = 0`` that extends to ``x = -inf`` and ending in a piece that extends to
``x = +inf``:

- a *line* rising at an angle in [0, pi/2] (a vertical line is the face of a step);
- a concave *arc* of radius R whose angle rises continuously from ``a0`` to ``a1``.

Heights are right-continuous: at the foot of a vertical face ``height`` is the top.
The angle of the terrain at ``x`` is that of the piece holding ``x`` (the later piece at
a junction); the outward unit normal is ``(-sin a, cos a)``.

*Next contact ahead.* A wheel of radius r rolling forward on a piece meets a rise in
angle either at a concave corner between two lines (it then touches both: the impact of
thesis 4.2 with the new contact on the later line) or at the top edge of a later line
shorter than needed to reach it (a low step: the wheel meets the edge, normal from the
edge to the wheel centre). Tangent-continuous junctions (an arc's ends) and convex
corners (a slope's top) are not contacts: the wheel rolls over them without an impact.
The wheel is taken to roll on the piece before the rise when it touches: a piece shorter
than the wheel needs to reach the next one (a wheel spanning two corners) is not handled.
The built profiles are :data:`KINDS`; :func:`build` makes one from named sizes.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Mapping

import numpy as np

from .errors import InputError

KINDS = ("slope", "plateau", "arc", "step", "two-slopes", "flat")
#: Sizes of each kind (SI, angles in rad) and their defaults; ``None``: required.
PARAMETERS: dict[str, dict[str, float | None]] = {
    "flat": {},
    "slope": {"angle_rad": None, "foot_x_m": 0.0},
    "plateau": {"angle_rad": None, "height_m": None, "foot_x_m": 0.0},
    "arc": {"radius_m": None, "end_angle_rad": None, "foot_x_m": 0.0},
    "step": {"height_m": None, "foot_x_m": 0.0},
    "two-slopes": {"angle_rad": None, "length_m": None, "second_angle_rad": None, "foot_x_m": 0.0},
}
#: Angles may be given in degrees at the user-facing edge; these names map onto the rad ones.
DEGREE_NAMES = {"angle_deg": "angle_rad", "end_angle_deg": "end_angle_rad", "second_angle_deg": "second_angle_rad"}
#: Sizes beyond this are refused (a typo rather than a terrain), m.
MAX_SIZE_M = 100.0


@dataclasses.dataclass(frozen=True)
class Piece:
    """One piece of a profile.

    Attributes
    ----------
    kind
        ``"line"`` or ``"arc"``.
    x0_m, z0_m
        Start point, m.
    x1_m, z1_m
        End point, m (``inf`` for the unbounded last piece).
    angle0_rad, angle1_rad
        Terrain angle at the start and the end, rad (equal for a line).
    radius_m
        Arc radius, m (``0`` for a line).
    """

    kind: str
    x0_m: float
    z0_m: float
    x1_m: float
    z1_m: float
    angle0_rad: float
    angle1_rad: float
    radius_m: float = 0.0

    @property
    def vertical(self) -> bool:
        """Whether the piece is a vertical face (zero extent in x)."""
        return self.kind == "line" and self.x1_m == self.x0_m

    def height(self, x: float) -> float:
        """Terrain height at ``x`` (within the piece), m."""
        if self.vertical:
            return self.z1_m
        if self.kind == "line":
            if self.angle0_rad == 0.0:  # the ground from -inf: no inf * 0
                return self.z0_m
            return self.z0_m + math.tan(self.angle0_rad) * (x - self.x0_m)
        cx, cz = self.centre()
        return cz - math.sqrt(max(self.radius_m**2 - (x - cx) ** 2, 0.0))

    def angle(self, x: float) -> float:
        """Terrain angle at ``x`` (within the piece), rad."""
        if self.kind == "line":
            return self.angle0_rad
        cx, _ = self.centre()
        return math.asin(min(1.0, max(-1.0, (x - cx) / self.radius_m)))

    def centre(self) -> tuple[float, float]:
        """Centre of an arc, m (above the terrain: the arc is concave)."""
        return (self.x0_m - self.radius_m * math.sin(self.angle0_rad),
                self.z0_m + self.radius_m * math.cos(self.angle0_rad))


@dataclasses.dataclass(frozen=True)
class Contact:
    """Where a wheel rolling forward next meets a rise of the terrain.

    Attributes
    ----------
    point_m
        Contact point on the terrain, (x, z), m, shape (2,).
    normal
        Outward unit normal of the new contact (from the terrain to the wheel centre), shape (2,).
    angle_rad
        Angle of the new contact's tangent line, rad: ``atan2(-n_x, n_z)``.
    centre_m
        Wheel centre when it touches, (x, z), m, shape (2,).
    support_normal
        Normal of the piece the wheel rolls on when it touches, shape (2,).
    edge
        Whether the contact is an edge (a corner of the terrain) rather than a face.
    """

    point_m: np.ndarray
    normal: np.ndarray
    angle_rad: float
    centre_m: np.ndarray
    support_normal: np.ndarray
    edge: bool


def segment_distance(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance of each point (n, 2) to the segment from ``a`` to ``b``, m."""
    d = b - a
    t = np.clip(((points - a) @ d) / max(float(d @ d), 1e-300), 0.0, 1.0)
    return np.linalg.norm(points - (a + t[:, None] * d), axis=1)


def _arc_distance(points: np.ndarray, piece: "Piece") -> np.ndarray:
    """Distance of each point (n, 2) to an arc piece, m."""
    centre = np.array(piece.centre())
    rel = points - centre
    # angle of the arc point below the centre in the direction of each point
    phi = np.arctan2(rel[:, 0], -rel[:, 1])
    on = (phi >= piece.angle0_rad) & (phi <= piece.angle1_rad)
    ends = np.minimum(np.linalg.norm(points - [piece.x0_m, piece.z0_m], axis=1),
                      np.linalg.norm(points - [piece.x1_m, piece.z1_m], axis=1))
    return np.where(on, np.abs(np.linalg.norm(rel, axis=1) - piece.radius_m), ends)


def normal_of(angle_rad: float) -> np.ndarray:
    """Outward unit normal of terrain rising at ``angle_rad``: ``(-sin a, cos a)``, shape (2,)."""
    return np.array([-math.sin(angle_rad), math.cos(angle_rad)])


@dataclasses.dataclass(frozen=True)
class TerrainProfile:
    """A planar terrain profile (see the module docstring).

    Attributes
    ----------
    kind
        Name of the profile (one of :data:`KINDS`).
    pieces
        Pieces in order of x; the first is the flat ground, the last is unbounded.
    sizes
        The sizes it was built from (SI, angles in rad).
    """

    kind: str
    pieces: tuple[Piece, ...]
    sizes: tuple[tuple[str, float], ...] = ()

    def piece_at(self, x: float) -> Piece:
        """The piece holding ``x`` (the later one at a junction)."""
        for piece in reversed(self.pieces):
            if x >= piece.x0_m:
                return piece
        return self.pieces[0]

    def height(self, x: float) -> float:
        """Terrain height at ``x``, m."""
        return self.piece_at(x).height(x)

    def angle(self, x: float) -> float:
        """Terrain angle at ``x``, rad."""
        return self.piece_at(x).angle(x)

    def normal(self, x: float) -> np.ndarray:
        """Outward unit normal at ``x``, shape (2,)."""
        return normal_of(self.angle(x))

    def distance_above_ground(self, points_m: np.ndarray, extent_m: float = 100.0) -> np.ndarray:
        """Distance of each point (n, 2) to the terrain above the flat ground (every piece
        but the first; the unbounded last one taken ``extent_m`` long), m, shape (n,)."""
        points = np.atleast_2d(np.asarray(points_m, dtype=float))
        best = np.full(len(points), np.inf)
        for piece in self.pieces[1:]:
            if piece.kind == "arc":
                best = np.minimum(best, _arc_distance(points, piece))
                continue
            a = np.array([piece.x0_m, piece.z0_m])
            b = (np.array([piece.x1_m, piece.z1_m]) if math.isfinite(piece.x1_m)
                 else a + extent_m * np.array([math.cos(piece.angle0_rad), math.sin(piece.angle0_rad)]))
            best = np.minimum(best, segment_distance(points, a, b))
        return best

    def next_contact(self, centre_x_m: float, radius_m: float) -> Contact | None:
        """The next rise a wheel of radius ``radius_m`` meets, rolling forward from a
        centre at ``centre_x_m``; ``None`` if none lies ahead.

        Raises
        ------
        InputError
            For a radius that is not positive, or larger than an arc's (the wheel could
            not follow the arc).
        """
        radius_m = _positive("wheel radius_m", radius_m)
        for arc in (p for p in self.pieces if p.kind == "arc"):
            if radius_m >= arc.radius_m:
                raise InputError(f"wheel radius_m is {radius_m:g}; it must be smaller than the arc's "
                                 f"radius_m {arc.radius_m:g}")
        for before, after in zip(self.pieces[:-1], self.pieces[1:]):
            if before.kind == "line" and after.kind == "line" and after.angle0_rad > before.angle0_rad:
                contact = _corner_contact(before, after, radius_m)
                if contact.centre_m[0] >= centre_x_m - 1e-12:
                    return contact
        return None


def _corner_contact(before: Piece, after: Piece, r: float) -> Contact:
    """The wheel rolling on line ``before`` first touching line ``after`` (concave corner)."""
    corner = np.array([after.x0_m, after.z0_m])
    n1, n2 = normal_of(before.angle0_rad), normal_of(after.angle0_rad)
    # The centre is r from both lines through the corner: (P - C) . n1 = (P - C) . n2 = r.
    centre = corner + r * (n1 + n2) / (1.0 + float(n1 @ n2))
    point = centre - r * n2
    length = math.hypot(after.x1_m - after.x0_m, after.z1_m - after.z0_m)
    along = float((point - corner) @ np.array([math.cos(after.angle0_rad), math.sin(after.angle0_rad)]))
    if along <= length:
        return Contact(point, n2, after.angle0_rad, centre, n1, False)
    # ``after`` ends below the wheel's touching point: the wheel meets its top edge E, its
    # centre on the offset of ``before``: (P - C) . n1 = r and |P - E| = r.
    edge = np.array([after.x1_m, after.z1_m])
    t1 = np.array([math.cos(before.angle0_rad), math.sin(before.angle0_rad)])
    base = corner + r * n1  # centre on the offset line through the corner's offset
    d = edge - base
    # |base + s t1 - E| = r with s the distance along the offset: the smaller root (first touch).
    b, c = float(d @ t1), float(d @ d) - r * r
    s = b - math.sqrt(max(b * b - c, 0.0))
    centre = base + s * t1
    normal = (centre - edge) / r
    return Contact(edge, normal, math.atan2(-normal[0], normal[1]), centre, n1, True)


def _positive(name: str, value: float, upper: float = MAX_SIZE_M) -> float:
    if isinstance(value, (bool, str, bytes)):
        raise InputError(f"{name} must be a number, got {value!r}")
    try:
        value = float(value)
    except (TypeError, ValueError, OverflowError):
        raise InputError(f"{name} must be a number, got {str(value)[:40]!r}") from None
    if not (math.isfinite(value) and 0.0 < value <= upper):
        raise InputError(f"{name} is {value!r}; it must lie in (0, {upper:g}]")
    return value


def _angle(name: str, value: float, upper: float = math.pi / 2) -> float:
    """An angle in (0, ``upper``), rad; the message gives the limits in degrees too."""
    value = _positive(name, value, upper)
    if value >= upper:
        raise InputError(f"{name} is {value!r} ({math.degrees(value):.4g} deg); it must lie in "
                         f"(0, {upper:.6g}) rad (0 to {math.degrees(upper):.4g} deg, exclusive)")
    return value


def _foot(value: float) -> float:
    try:
        value = float(value)
    except (TypeError, ValueError, OverflowError):
        raise InputError(f"terrain foot_x_m must be a number, got {str(value)[:40]!r}") from None
    if not (math.isfinite(value) and abs(value) <= MAX_SIZE_M):
        raise InputError(f"terrain foot_x_m is {value!r}; it must lie in [-{MAX_SIZE_M:g}, {MAX_SIZE_M:g}]")
    return value


def _line(x0: float, z0: float, angle: float, length: float) -> Piece:
    """A line from (x0, z0) rising at ``angle``, ``length`` m long along itself (may be inf)."""
    if math.isinf(length):
        return Piece("line", x0, z0, math.inf, math.inf if angle > 0 else z0, angle, angle)
    x1 = x0 if angle == math.pi / 2 else x0 + length * math.cos(angle)
    return Piece("line", x0, z0, x1, z0 + length * math.sin(angle), angle, angle)


def _ground(foot: float) -> Piece:
    return Piece("line", -math.inf, 0.0, foot, 0.0, 0.0, 0.0)


def build(kind: str, sizes: Mapping[str, float] | None = None) -> TerrainProfile:
    """A profile of ``kind`` (:data:`KINDS`) with the named ``sizes`` (:data:`PARAMETERS`;
    ``*_deg`` names in :data:`DEGREE_NAMES` are accepted for angles).

    Raises
    ------
    InputError
        An unknown kind or size name, a missing size, or a size out of range.
    """
    if kind not in PARAMETERS:
        raise InputError(f"terrain is {kind!r}; allowed: {', '.join(KINDS)}")
    given = _in_rad(kind, dict(sizes or {}))
    allowed = PARAMETERS[kind]
    values = {name: given.get(name, default) for name, default in allowed.items()}
    degrees = {r: d for d, r in DEGREE_NAMES.items()}
    missing = [name + (f" (or {degrees[name]})" if name in degrees else "") for name, value in values.items()
               if value is None]
    if missing:
        raise InputError(f"terrain {kind} needs {', '.join(missing)} (sizes: {', '.join(allowed) or 'none'})")
    foot = _foot(values.get("foot_x_m", 0.0))
    pieces = _PIECES[kind](values, foot)
    return TerrainProfile(kind, (_ground(foot), *pieces), tuple(sorted((k, float(v)) for k, v in values.items())))


def _in_rad(kind: str, sizes: dict[str, float]) -> dict[str, float]:
    """``sizes`` with degree names turned into rad; unknown names refused."""
    out: dict[str, float] = {}
    for name, value in sizes.items():
        target = DEGREE_NAMES.get(name, name)
        if target not in PARAMETERS[kind]:
            allowed = [n for n in PARAMETERS[kind]] + [d for d, r in DEGREE_NAMES.items() if r in PARAMETERS[kind]]
            raise InputError(f"terrain {kind} has no size {name!r}; allowed: {', '.join(allowed) or 'none'}")
        if target in out:  # in degrees and in rad: neither may silently win
            twin = next(n for n in sizes if n != name and DEGREE_NAMES.get(n, n) == target)
            raise InputError(f"terrain {kind} size {target} is given twice, as {twin} and {name}; give one")
        if name in DEGREE_NAMES:
            value = math.radians(_positive(f"terrain {name}", value, 90.0))
        out[target] = value
    return out


def _slope(v: dict, foot: float) -> tuple[Piece, ...]:
    return (_line(foot, 0.0, _angle("terrain angle_rad", v["angle_rad"]), math.inf),)


def _plateau(v: dict, foot: float) -> tuple[Piece, ...]:
    angle = _angle("terrain angle_rad", v["angle_rad"])
    height = _positive("terrain height_m", v["height_m"])
    rise = _line(foot, 0.0, angle, height / math.sin(angle))
    return rise, _line(rise.x1_m, rise.z1_m, 0.0, math.inf)


def _arc(v: dict, foot: float) -> tuple[Piece, ...]:
    radius = _positive("terrain radius_m", v["radius_m"])
    end = _angle("terrain end_angle_rad", v["end_angle_rad"])
    x1, z1 = foot + radius * math.sin(end), radius * (1.0 - math.cos(end))
    return Piece("arc", foot, 0.0, x1, z1, 0.0, end, radius), _line(x1, z1, end, math.inf)


def _step(v: dict, foot: float) -> tuple[Piece, ...]:
    height = _positive("terrain height_m", v["height_m"])
    return _line(foot, 0.0, math.pi / 2, height), _line(foot, height, 0.0, math.inf)


def _two_slopes(v: dict, foot: float) -> tuple[Piece, ...]:
    first = _line(foot, 0.0, _angle("terrain angle_rad", v["angle_rad"]), _positive("terrain length_m", v["length_m"]))
    second = _angle("terrain second_angle_rad", v["second_angle_rad"])
    return first, _line(first.x1_m, first.z1_m, second, math.inf)


def _flat(v: dict, foot: float) -> tuple[Piece, ...]:
    return (_line(foot, 0.0, 0.0, math.inf),)


_PIECES = {"slope": _slope, "plateau": _plateau, "arc": _arc, "step": _step, "two-slopes": _two_slopes,
           "flat": _flat}
