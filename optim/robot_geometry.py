"""What the 3-D constraints are made of, decided once per robot at its default stance.

- ``hull``: the wheels whose ground contact points span the support polygon, counter-
  clockwise seen from above (the convex hull at the card's default configuration; a
  wheel inside the hull there, such as a rover's middle wheel on a straight side, adds no
  edge); for a balanced robot its two wheels, whose contacts span a segment.
- ``pairs``: wheels of one side (their discs share a plane within their widths), whose
  distance the constraints keep above their radii.
- ``front``: the hull's wheels that a slope ahead can meet first (those with an edge
  whose outward normal points forward: the only ones extreme along a fall line yawed
  less than 90 degrees from the travel, wheels of equal size assumed; the solver adds any
  other wheel a start finds touching).
- ``mirror``: pairs of wheels that are each other's mirror image in the x-z plane at the
  default stance (their contacts with a symmetric slope coincide when left and right are tied).
- ``points``: the clearance points: every link frame origin that is not on a wheel's body
  (the wheel's link and the links fixed to it), a marker frame (a link fixed to its parent
  with neither mass nor shape, such as an IMU's) or the base's (the joints; the base's too
  where it has mass but neither collision shapes nor points, its frame then the only trace
  of its body) and the card's ``[collision]`` points, each with its side (the sign of its y
  at the default stance, which says whether a one-sided slope covers it).
- ``shapes``: the URDF collision shapes kept off the terrain (all but those of the
  wheels' bodies, which touch it by design), each piece
  (:mod:`constraints.shapes3d`) with its side at the default stance.
- ``self_pairs``: the pairs of shapes kept apart (:mod:`optim.self_pairs`): shapes of
  different bodies that no joint joins directly, apart at the default stance, that some
  motion of the joints could bring within the self-collision margin.
"""

from __future__ import annotations

import dataclasses
import functools
from typing import TYPE_CHECKING

import numpy as np

from admissible_energy.constraints.shapes3d import PlacedShape, piece_points, place
from admissible_energy.dynamics.keyed import Keyed
from admissible_energy.dynamics.robot.card import RobotCard
from admissible_energy.dynamics.robot.collision_shapes import CollisionShape, rpy_rotation_np
from admissible_energy.dynamics.robot.pose import resolve_joints
from admissible_energy.dynamics.robot.rest import rest_pose
from admissible_energy.dynamics.robot.reference3d import reference3d_for
from admissible_energy.dynamics.robot.terrain import GROUND_NORMAL, Terrain

from .self_pairs import self_collision_margin, self_pairs

if TYPE_CHECKING:
    from admissible_energy.dynamics.robot.placements import Placements

#: Wheel centres this close to each other's mirror image are a mirrored pair, m.
MIRROR_TOLERANCE_M = 1e-9


@dataclasses.dataclass(frozen=True)
class Geometry:
    """Constraint structure of a robot (see the module docstring).

    Attributes
    ----------
    hull
        Wheel names around the support polygon, counter-clockwise.
    front
        Hull wheels a slope ahead can meet first.
    pairs
        ``(a, b)`` wheel pairs of one side.
    mirror
        ``(left, right)`` wheel pairs mirrored in the x-z plane.
    points
        ``(name, link, local point (3,))`` of every clearance point.
    point_y
        Lateral position (m) of each point at the default stance.
    shapes
        Collision shapes kept off the terrain.
    piece_y
        Lateral position (m) of each piece of each of :attr:`shapes` at the default stance.
    self_pairs
        Names of the pairs of shapes (of :attr:`all_shapes`) kept apart.
    all_shapes
        Every collision shape of the URDF.
    """

    hull: tuple[str, ...]
    front: tuple[str, ...]
    pairs: tuple[tuple[str, str], ...]
    points: tuple[tuple[str, str, tuple[float, float, float]], ...]
    point_y: tuple[float, ...]
    shapes: tuple[CollisionShape, ...] = ()
    piece_y: tuple[tuple[float, ...], ...] = ()
    self_pairs: tuple[tuple[str, str], ...] = ()
    all_shapes: tuple[CollisionShape, ...] = ()
    mirror: tuple[tuple[str, str], ...] = ()

    def mirror_of(self, wheel: str) -> str | None:
        """The wheel mirroring ``wheel`` in the x-z plane, if any."""
        for a, b in self.mirror:
            if wheel in (a, b):
                return b if wheel == a else a
        return None

    @property
    def point_names(self) -> tuple[str, ...]:
        """Names of the clearance points."""
        return tuple(name for name, _, _ in self.points)

    def covered_points(self, terrain: Terrain) -> np.ndarray:
        """1 for each point over the slope's lateral extent, else 0."""
        return np.array([1.0 if terrain.covers(y) else 0.0 for y in self.point_y])

    def covered_pieces(self, terrain: Terrain) -> dict[str, tuple[bool, ...]]:
        """Per shape of :attr:`shapes`, whether each piece lies over the slope's lateral extent."""
        return {shape.name: tuple(terrain.covers(y) for y in ys) for shape, ys in zip(self.shapes, self.piece_y)}


def geometry(card: RobotCard) -> Geometry:
    """The constraint structure of a card (cached per :meth:`RobotCard.model_key` and
    self-collision margin, which decides the pairs of shapes kept apart)."""
    return _cached(Keyed(card, (card.model_key(), self_collision_margin(card))))


@functools.lru_cache(maxsize=16)
def _cached(keyed: Keyed[RobotCard]) -> Geometry:
    card = keyed.value
    config = rest_pose(card, resolve_joints(card))
    ref = reference3d_for(card)
    ground = np.array([ref.wheel_contact(config, w, GROUND_NORMAL)[0] for w in card.wheels])
    if card.balanced:
        # Two contacts span a segment, not a polygon; a slope ahead may meet either wheel.
        order = forward = [w.name for w in card.wheels]
    else:
        order, forward = _hull(card, ground)
    pairs = []
    for i, a in enumerate(card.wheels):
        axis = ref.wheel_axis(config, a)
        for b in card.wheels[i + 1:]:
            ca_, cb = ref.wheel_centre(config, a), ref.wheel_centre(config, b)
            if abs(float((cb - ca_) @ axis)) < (a.width_m + b.width_m) / 2:
                pairs.append((a.name, b.name))
    body = _bodies(card)
    wheel_links = {w.link for w in card.wheels}
    wheel_bodies = {body[link] for link in wheel_links}
    shaped = {shape.link for shape in card.urdf.shapes}
    root = card.urdf.root
    bare_root = card.urdf.links[root].mass > 0.0 and root not in shaped and root not in card.collision_points
    links = card.urdf.order if bare_root else card.urdf.order[1:]
    # A frame fixed to a wheel (its hub, a contact marker on the tread) turns with it and
    # meets the ground by design, as the wheel does; a link fixed to its parent with
    # neither mass nor shape is a marker frame (an IMU's, a contact point's), no part.
    points = [(link, link, (0.0, 0.0, 0.0)) for link in links
              if body[link] not in wheel_bodies and not _marker(card, link, shaped)]
    for link, local in card.collision_points.items():
        points += [(f"{link}_{k}", link, tuple(float(v) for v in p)) for k, p in enumerate(local)]
    ys = []
    for _, link, local in points:
        R, o = ref.frame_pose(config, link)
        ys.append(float((o + R @ np.array(local))[1]))
    centres = np.array([ref.frame_pose(config, w.link)[1] for w in card.wheels])
    mirror = []
    for i, a in enumerate(card.wheels):
        for j in range(i + 1, len(card.wheels)):
            reflected = centres[j] * np.array([1.0, -1.0, 1.0])
            if abs(centres[i][1]) > MIRROR_TOLERANCE_M and np.max(np.abs(centres[i] - reflected)) <= MIRROR_TOLERANCE_M:
                mirror.append((a.name, card.wheels[j].name))
    at = ref.placements(config)
    placed = {shape.name: placed_shape(at, shape) for shape in card.urdf.shapes}
    terrain_shapes = tuple(s for s in card.urdf.shapes if body[s.link] not in wheel_bodies)
    piece_y = tuple(tuple(float(p[1]) for p in piece_points(placed[s.name])) for s in terrain_shapes)
    front_set = set(forward)
    return Geometry(tuple(order), tuple(w.name for w in card.wheels if w.name in front_set), tuple(pairs),
                    tuple(points), tuple(ys), shapes=terrain_shapes, piece_y=piece_y,
                    self_pairs=self_pairs(card, body, wheel_bodies, placed, _joint_axes(card, at)),
                    all_shapes=card.urdf.shapes,
                    mirror=tuple(mirror))


def convex_hull_ccw(xy: np.ndarray, tolerance: float = 1e-12) -> list[int]:
    """Indices of the vertices of the convex hull of ``xy`` (n, 2), m, counter-clockwise.

    Andrew's monotone chain: a handful of wheel contacts needs no Qhull, and importing
    scipy.spatial would double the start-up of a 3-D command. A point on an edge (within
    ``tolerance``, m^2 of cross product) is no vertex, as a rover's middle wheel on a
    straight side. The list starts at the front-left-most vertex (largest x, then y).
    """
    pts = np.asarray(xy, dtype=float)
    ranked = sorted(range(len(pts)), key=lambda i: (pts[i, 0], pts[i, 1]))

    def cross(o: int, a: int, b: int) -> float:
        return float((pts[a, 0] - pts[o, 0]) * (pts[b, 1] - pts[o, 1])
                     - (pts[a, 1] - pts[o, 1]) * (pts[b, 0] - pts[o, 0]))

    chains: list[list[int]] = []
    for sequence in (ranked, ranked[::-1]):
        chain: list[int] = []
        for i in sequence:
            while len(chain) >= 2 and cross(chain[-2], chain[-1], i) <= tolerance:
                chain.pop()
            chain.append(i)
        chains.append(chain[:-1])
    hull = chains[0] + chains[1]
    top = max(range(len(hull)), key=lambda k: (round(pts[hull[k], 0], 9), pts[hull[k], 1]))
    return hull[top:] + hull[:top]


def _marker(card: RobotCard, link: str, shaped: set[str]) -> bool:
    """Whether ``link`` is a frame only: fixed to its parent, without mass, shape or [collision] points."""
    joint = card.urdf.parent_joint.get(link)
    return (joint is not None and card.urdf.joints[joint].kind == "fixed" and card.urdf.links[link].mass == 0.0
            and link not in shaped and link not in card.collision_points)


def _hull(card: RobotCard, ground: np.ndarray) -> tuple[list[str], list[str]]:
    """The support polygon's wheels, counter-clockwise, and those a slope ahead can meet first."""
    vertices = convex_hull_ccw(ground[:, :2])
    order = [card.wheels[i].name for i in vertices]  # counter-clockwise in 2-D
    xy = ground[vertices, :2]
    forward = []
    for k in range(len(xy)):
        before, after = xy[k] - xy[k - 1], xy[(k + 1) % len(xy)] - xy[k]
        # Outward normals of a counter-clockwise polygon's edges: (dy, -dx).
        if before[1] > 1e-12 or after[1] > 1e-12:
            forward.append(order[k])
    return order, forward


def placed_shape(at: Placements, shape: CollisionShape) -> PlacedShape:
    """A shape at its world pose on Pinocchio's kinematics (``at`` the
    :class:`dynamics.robot.placements.Placements` of a configuration)."""
    R, o = at.frame_pose(shape.link)
    return place(shape.kind, shape.size, R @ rpy_rotation_np(*shape.rpy), o + R @ np.array(shape.xyz))


def _bodies(card: RobotCard) -> dict[str, str]:
    """Each link's rigid body, named by its topmost link (links joined by fixed joints are one)."""
    out = {}
    for link in card.urdf.order:
        joint = card.urdf.parent_joint.get(link)
        out[link] = out[card.urdf.joints[joint].parent] if joint and card.urdf.joints[joint].kind == "fixed" else link
    return out


def _joint_axes(card: RobotCard, at: Placements) -> dict[str, np.ndarray]:
    """World direction (3,) of each movable joint's axis at ``at`` (the URDF states it in
    the joint's frame, which is its child link's)."""
    return {j.name: at.frame_pose(j.child)[0] @ np.array(j.axis) for j in card.urdf.joints.values()
            if j.kind != "fixed"}
