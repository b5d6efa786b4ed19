"""The robot's motion to its next impact where a wheel may leave the terrain: fly-off and landing.

:func:`dynamics.impact_prediction.predict_impact` puts the wheel that does not meet the impact
on its support at the impact. At a convex crest (a slope's top edge, a step's top) a fast robot's
wheels leave the terrain instead: the contact can push, not pull, and following the crest would
need a pull. This module follows the robot from the state now as a rigid body (its joints locked
at their angles now, the wheels spinning free, the terrain's contacts frictionless and unilateral,
gravity) until one of three events (:class:`Flight`):

- ``"impact"``: the impacting wheel reaches its contact (the other wheel possibly in the air);
- ``"landing"``: a wheel that left the terrain comes down on it first (an impact of its own);
- ``"horizon"``: neither within the horizon (no impact predicted);
- ``"grounded"``: every wheel on the terrain with no crest left ahead of it before the impact
  (the flight adds nothing: the impact is the one with both wheels on their supports).

The time stepping is Moreau's (velocity level, steps of at most :data:`STEP_S` and
:data:`TRAVEL_M`): each step the free velocity under gravity, then
the contact impulses that keep every wheel within reach of the terrain from entering it (two
contacts at most: their four active sets enumerated); the wheel centres move rigidly with the
body. In the body's centre-of-mass coordinates (x, z, pitch) the mass matrix is constant and
diagonal (the mass, and the pitch inertia about the centre of mass with the wheels spinning free).
:func:`crest_ahead` tells whether following the motion is needed at all (a convex junction
within reach, or a wheel off the terrain now).
"""

from __future__ import annotations

import dataclasses
import functools
import math

from typing import Callable, Sequence

import numpy as np

from .terrain_profile import Contact, Piece, TerrainProfile, normal_of

#: Longest time step of the flight, s, and the travel of the centre of mass a step takes at most, m (a
#: slow robot takes longer steps: the prediction is made at every re-plan).
STEP_S, TRAVEL_M = 4e-3, 6e-3
#: A wheel farther than this from the terrain is in the air, m.
AIRBORNE_M = 1e-3
#: Contacts nearer than this enter a step's contact problem, m (more than a step's travel).
NEAR_M = 1e-2
#: Standard gravity, m/s^2 (the simulation's).
GRAVITY_M_S2 = 9.81
WHEELS = ("rear", "front")


@dataclasses.dataclass(frozen=True)
class Flight:
    """The robot's motion from now to its next event.

    Attributes
    ----------
    event
        ``"impact"``, ``"landing"`` or ``"horizon"`` (module docstring).
    wheel
        The wheel pair of the event (the impacting one, the landing one; ``""`` at the horizon).
    time_s
        Time from now to the event, s.
    com_m, pitch_rad
        Centre of mass (x, z), m, shape (2,), and pitch at the event, rad.
    com_velocity_m_s, pitch_rate_rad_s
        Their rates at the event, m/s (2,) and rad/s.
    airborne
        The wheel pairs off the terrain at the event.
    landing
        The terrain contact a landing wheel meets (its centre, point, normal); ``None`` otherwise.
    """

    event: str
    wheel: str
    time_s: float
    com_m: np.ndarray
    pitch_rad: float
    com_velocity_m_s: np.ndarray
    pitch_rate_rad_s: float
    airborne: tuple[str, ...]
    landing: Contact | None = None


@dataclasses.dataclass(frozen=True)
class Body:
    """The robot as a rigid body: mass (kg), pitch inertia about its centre of mass with the wheels
    spinning free (kg m^2), the wheel centres' offsets from the centre of mass at pitch ``pitch0_rad``
    (m, (2, 2): columns rear, front), their radii (m, (2,)), and the sense in which pitch turns them
    (+1: counter-clockwise)."""

    mass_kg: float
    inertia_kg_m2: float
    offsets_m: np.ndarray
    pitch0_rad: float
    radii_m: np.ndarray
    sense: float

    def centres(self, com: np.ndarray, pitch: float) -> np.ndarray:
        """Wheel centres (2, 2) at centre of mass ``com`` (2,) and ``pitch`` (rad)."""
        a = self.sense * (pitch - self.pitch0_rad)
        c, s = math.cos(a), math.sin(a)
        return com[:, None] + np.array([[c, -s], [s, c]]) @ self.offsets_m

    def row(self, com: np.ndarray, pitch: float, wheel: int, normal: np.ndarray) -> np.ndarray:
        """The normal velocity of ``wheel``'s centre along ``normal`` per (x', z', pitch'), shape (3,)."""
        d = self.centres(com, pitch)[:, wheel] - com
        return np.array([normal[0], normal[1], self.sense * (d[0] * normal[1] - d[1] * normal[0])])


def nearest(terrain: TerrainProfile, centre: np.ndarray, radius_m: float) -> tuple[float, np.ndarray, np.ndarray, bool]:
    """The terrain nearest a wheel's ``centre`` (2,): its gap (distance less ``radius_m``, m), outward
    normal (2,), the terrain point (2,), and whether that point is a corner (an edge)."""
    gap, nx, nz, px, pz, edge = nearest_floats(line_pieces(terrain), arc_pieces(terrain), float(centre[0]),
                                               float(centre[1]), radius_m)
    return gap, np.array([nx, nz]), np.array([px, pz]), edge


def nearest_floats(lines: tuple[tuple[float, ...], ...], arcs: tuple[Piece, ...], cx: float, cz: float,
                   r: float) -> tuple[float, float, float, float, float, bool]:
    """:func:`nearest` in floats (the flight's inner loop).

    Parameters
    ----------
    lines, arcs
        The terrain's :func:`line_pieces` and :func:`arc_pieces` (passed in, not looked up: a
        cache's key hashes the whole terrain).
    cx, cz
        The wheel centre, m.
    r
        The wheel radius, m.

    Returns
    -------
    tuple
        ``(gap, nx, nz, px, pz, edge)``: gap (m), outward normal, terrain point (m), and whether
        that point is a corner.
    """
    best = (math.inf, 0.0, 1.0, cx, cz, False)
    for ax, az, dx, dz, dd, nx, nz in lines:
        t = ((cx - ax) * dx + (cz - az) * dz) / dd
        t = 0.0 if t < 0.0 else (1.0 if t > 1.0 else t)
        px, pz = ax + t * dx, az + t * dz
        dist = math.hypot(cx - px, cz - pz)
        if dist - r < best[0]:
            edge = t in (0.0, 1.0)
            if edge and dist > 0.0:
                nx, nz = (cx - px) / dist, (cz - pz) / dist
            best = (dist - r, nx, nz, px, pz, edge)
    for piece in arcs:
        found = _arc_nearest(piece, np.array([cx, cz]))
        if found is not None and found[0] - r < best[0]:
            best = (found[0] - r, float(found[1][0]), float(found[1][1]), float(found[2][0]), float(found[2][1]), False)
    return best


@functools.lru_cache(maxsize=8)
def arc_pieces(terrain: TerrainProfile) -> tuple[Piece, ...]:
    """The terrain's arc pieces, in order (cached per terrain)."""
    return tuple(p for p in terrain.pieces if p.kind == "arc")


@functools.lru_cache(maxsize=8)
def line_pieces(terrain: TerrainProfile) -> tuple[tuple[float, ...], ...]:
    """Each line piece in floats (cached per terrain): ``(ax, az, dx, dz, dd, nx, nz)``, its start point (m),
    extent (m), squared length (m^2) and normal; the unbounded ones 1 km long."""
    out = []
    for piece in (p for p in terrain.pieces if p.kind == "line"):
        ax, az = (piece.x1_m - 1e3 if math.isinf(piece.x0_m) else piece.x0_m), piece.z0_m
        if math.isfinite(piece.x1_m):
            dx, dz = piece.x1_m - ax, piece.z1_m - az
        else:
            dx, dz = 1e3 * math.cos(piece.angle0_rad), 1e3 * math.sin(piece.angle0_rad)
        out.append((ax, az, dx, dz, dx * dx + dz * dz, -math.sin(piece.angle0_rad), math.cos(piece.angle0_rad)))
    return tuple(out)


def _arc_nearest(piece: Piece, centre: np.ndarray) -> tuple[float, np.ndarray, np.ndarray, bool] | None:
    c = np.array(piece.centre())
    d = centre - c
    angle = math.atan2(d[0], -d[1])  # the terrain angle below the wheel on the arc's circle
    if not piece.angle0_rad <= angle <= piece.angle1_rad:
        return None  # its ends are the neighbouring lines' ends
    r = float(np.linalg.norm(d))
    return piece.radius_m - r, -d / r, c + d / r * piece.radius_m, False


def crests(terrain: TerrainProfile) -> list[float]:
    """The x of each convex junction of ``terrain`` (the terrain turning down: a slope's top, a step's
    top edge), m."""
    return [after.x0_m for before, after in zip(terrain.pieces[:-1], terrain.pieces[1:])
            if after.angle0_rad < before.angle1_rad - 1e-9]


def crest_ahead(terrain: TerrainProfile, centres_m: np.ndarray, radii_m: np.ndarray,
                reach_m: Sequence[float]) -> bool:
    """Whether a wheel (centres (2, 2), columns rear, front; radii (2,), m) is off the terrain now, or a
    convex junction (:func:`crests`) lies within its ``reach_m`` (m, one per wheel) ahead: where the
    wheels may leave the terrain before the impact."""
    for i in range(2):
        if nearest(terrain, centres_m[:, i], float(radii_m[i]))[0] > AIRBORNE_M:
            return True
    return any(-radii_m[i] <= x - centres_m[0, i] <= reach_m[i] + radii_m[i] for x in crests(terrain) for i in range(2))


def follow(body: Body, terrain: TerrainProfile, com: np.ndarray, pitch: float, com_velocity: np.ndarray,
           pitch_rate: float, hit: str, contact: Contact, horizon_s: float) -> Flight:
    """The rigid ``body``'s motion from its centre of mass ``com`` (m, (2,)), ``pitch`` (rad) and their
    rates (m/s (2,), rad/s) to the first event (:class:`Flight`) within ``horizon_s`` (s): ``hit``'s wheel
    reaching ``contact``, or a wheel that left the terrain landing. (Floats, not arrays, in the loop:
    a prediction follows a few hundred steps at each re-plan.)"""
    inv = (1.0 / body.mass_kg, 1.0 / body.mass_kg, 1.0 / body.inertia_kg_m2)
    x = [float(com[0]), float(com[1]), float(pitch)]
    v = [float(com_velocity[0]), float(com_velocity[1]), float(pitch_rate)]
    h = WHEELS.index(hit)
    airborne = [False, False]
    tops, lines, arcs = crests(terrain), line_pieces(terrain), arc_pieces(terrain)
    offsets = [(float(body.offsets_m[0, i]), float(body.offsets_m[1, i])) for i in range(2)]
    radii = [float(body.radii_m[i]) for i in range(2)]
    dt = min(STEP_S, max(1e-3, TRAVEL_M / max(math.hypot(v[0], v[1]), 1e-9)))
    steps = int(math.ceil(horizon_s / dt))
    reached = reach_test(contact, radii[h])
    last_depth, last_gap = [math.inf, math.inf], [math.inf, math.inf]
    ends = [float(contact.centre_m[0]) if i == h else math.inf for i in range(2)]
    for step in range(steps + 1):
        a = body.sense * (x[2] - body.pitch0_rad)
        c, s = math.cos(a), math.sin(a)
        centres = [(x[0] + c * ox - s * oz, x[1] + s * ox + c * oz) for ox, oz in offsets]
        depth = reached(*centres[h])
        if depth <= 0.0:
            return _back(_flight("impact", hit, step * dt, x, v, airborne), depth, last_depth[h], dt)
        last_depth[h] = depth
        near = []
        for i in range(2):
            cx, cz = centres[i]
            gap, nx, nz, px, pz, edge = nearest_floats(lines, arcs, cx, cz, radii[i])
            if airborne[i] and gap <= 0.0:  # a wheel in the air comes down: its impact, not a contact step's
                normal = np.array([nx, nz])
                back = gap / (gap - last_gap[i]) if last_gap[i] > gap else 0.0
                touch = np.array([cx, cz]) - back * dt * np.array(_wheel_velocity(v, centres[i], x, body.sense))
                landing = Contact(np.array([px, pz]), normal, math.atan2(-nx, nz), touch, normal, edge)
                return _back(_flight("landing", WHEELS[i], step * dt, x, v, airborne, landing), gap, last_gap[i], dt)
            last_gap[i] = gap
            airborne[i] = airborne[i] or gap > AIRBORNE_M
            if gap < NEAR_M and not airborne[i]:
                near.append(((nx, nz, body.sense * ((cx - x[0]) * nz - (cz - x[1]) * nx)), -gap / dt))
        if not any(airborne) and not any(centres[i][0] - radii[i] < top < ends[i] for top in tops for i in range(2)):
            # no crest left ahead of a wheel (of the impacting one: before its contact)
            return _flight("grounded", hit, step * dt, x, v, airborne)
        if step == steps:
            break
        v[1] -= dt * GRAVITY_M_S2
        v = _contact_step(inv, v, near)
        x = [x[k] + dt * v[k] for k in range(3)]
        x[1] += 0.5 * dt * dt * GRAVITY_M_S2  # the step's mean velocity under gravity: free flight exact
    return _flight("horizon", "", steps * dt, x, v, airborne)


def _wheel_velocity(v: Sequence[float], centre: tuple[float, float], com: Sequence[float],
                    sense: float) -> tuple[float, float]:
    """Velocity (2,) of a wheel centre of the body moving at ``v`` (x', z', pitch')."""
    return v[0] - sense * v[2] * (centre[1] - com[1]), v[1] + sense * v[2] * (centre[0] - com[0])


def _back(flight: Flight, now: float, before: float, dt: float) -> Flight:
    """``flight`` taken back to where the distance that went from ``before`` to ``now`` (<= 0) crossed zero
    (linear within the step: the event between two steps)."""
    if not math.isfinite(before) or before <= now:
        return flight
    tau = dt * now / (before - now)  # <= 0: back in time
    return dataclasses.replace(flight, time_s=flight.time_s + tau, com_m=flight.com_m + tau * flight.com_velocity_m_s,
                               pitch_rad=flight.pitch_rad + tau * flight.pitch_rate_rad_s)


def reach_test(contact: Contact, radius_m: float) -> Callable[[float, float], float]:
    """The test of a wheel of radius ``radius_m`` (m) reaching ``contact``: a function of the wheel
    centre ``(cx, cz)`` (m, floats) giving its distance (m) from touching the contact's line (or its
    edge), ``<= 0`` once it touches (``inf`` far behind the corner)."""
    px, pz = float(contact.point_m[0]), float(contact.point_m[1])
    nx, nz = float(contact.normal[0]), float(contact.normal[1])
    x_touch = float(contact.centre_m[0]) - 0.05  # the line's extension far behind the corner is not it
    if contact.edge:
        return lambda cx, cz: math.hypot(cx - px, cz - pz) - radius_m
    return lambda cx, cz: (cx - px) * nx + (cz - pz) * nz - radius_m if cx >= x_touch else math.inf


def _dot(a: Sequence[float], b: Sequence[float]) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _contact_step(inv: Sequence[float], v: list[float], near: list[tuple[tuple[float, ...], float]]) -> list[float]:
    """The velocity after the step's contact impulses (``inv``: the inverse masses (3,)): each contact's
    ``J v+ >= bound`` (``-gap / dt``), impulses >= 0 and complementary; the active sets enumerated."""
    def apply(impulses: list[float]) -> list[float]:
        return [v[k] + inv[k] * sum(lam * row[k] for (row, _), lam in zip(near, impulses)) for k in range(3)]

    def ok(after: list[float]) -> bool:
        return all(_dot(row, after) >= bound - 1e-9 for row, bound in near)

    if ok(v):
        return v
    K = [[sum(inv[k] * a[k] * b[k] for k in range(3)) for b, _ in near] for a, _ in near]
    rhs = [bound - _dot(row, v) for row, bound in near]
    if len(near) == 2:  # both active first: a robot rolling on both wheels
        det = K[0][0] * K[1][1] - K[0][1] * K[1][0]
        if abs(det) > 1e-12:
            lam = [(rhs[0] * K[1][1] - K[0][1] * rhs[1]) / det, (K[0][0] * rhs[1] - K[1][0] * rhs[0]) / det]
            if min(lam) >= -1e-12:
                return apply(lam)
    for i in range(len(near)):  # one contact active
        lam = [0.0] * len(near)
        lam[i] = rhs[i] / K[i][i]
        after = apply(lam)
        if lam[i] >= 0.0 and ok(after):
            return after
    return v


def _flight(event: str, wheel: str, time_s: float, x: Sequence[float], v: Sequence[float], airborne: list[bool],
            landing: Contact | None = None) -> Flight:
    return Flight(event, wheel, time_s, np.array(x[:2]), float(x[2]), np.array(v[:2]), float(v[2]),
                  tuple(w for w, up in zip(WHEELS, airborne) if up), landing)
