"""Which pairs of a robot's collision shapes the 3-D constraints keep apart.

A pair is checked (its distance kept above ``margins.self_collision_m``) when its shapes
lie on different bodies (links joined by fixed joints are one body) that no joint joins
directly, are not both on wheels (the wheel constraints keep wheels apart), are apart at
the default stance (a pair touching there touches by design, as a hip in its socket),
and no proof rules out that the joints bring them within the margin.

That last test is a proof, not a sample. Where every revolute joint on the kinematic
path between the two shapes turns about one common direction ``n`` and every prismatic
one slides across it, no motion of those joints changes a point's coordinate along
``n`` in the frame of the pair's common ancestor: a rotation about an axis parallel to ``n`` keeps each point's ``n``
coordinate, the axes further down the path stay parallel to ``n``, and the joints above
the pair's common ancestor (the floating base among them) move both shapes as one. So
the shapes' extents along ``n`` at the default stance bound them for good: where these
intervals lie further apart than the margin, the pair can never come closer than that
and is left out. A legged robot whose legs swing in parallel planes (Upkie: hips and
knees about the lateral axis) keeps only the pairs that share a plane: 40 of Upkie's 307
(the rest are at least 17 mm apart along the axis, the margin 5 mm), which makes its NLP
a fifth of the size. A cylinder's extent is that of the capsule holding
it, as :func:`constraints.shapes3d.shape_distance` measures it. A card with a design
parameter written into a joint (``joint.<name>.origin``, ``.rpy`` or ``.axis``) keeps
every pair: the proof is made at the parameters' values; one written into a link's
inertia or a wheel's radius moves no shape. The margin is the one the constraints keep
(:func:`constraints.families.margins`, the ``self collision`` family's).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from admissible_energy.constraints.families import margins
from admissible_energy.constraints.shapes3d import PlacedShape, shape_distance
from admissible_energy.dynamics.robot.card import RobotCard

#: Joint axes whose directions differ by at most this (the norm of their cross product,
#: or of the dot product for a prismatic axis across ``n``) count as parallel (across).
AXIS_TOLERANCE = 1e-9
#: Extents further apart than the margin by less than this keep their pair, m.
GAP_TOLERANCE_M = 1e-9


def self_pairs(card: RobotCard, body: dict[str, str], wheel_bodies: set[str], placed: dict[str, PlacedShape],
               axes: dict[str, np.ndarray]) -> tuple[tuple[str, str], ...]:
    """The pairs of :attr:`RobotCard.urdf`'s shapes kept apart (see the module docstring).

    Parameters
    ----------
    body
        Each link's rigid body (its topmost link).
    wheel_bodies
        Bodies of the wheels.
    placed
        Each shape at the default stance (world frame).
    axes
        World direction (3,) of each movable joint's axis at the default stance.
    """
    joined = {(body[j.parent], body[j.child]) for j in card.urdf.joints.values()}
    shapes = card.urdf.shapes
    moves_joints = any(address.startswith("joint.") for p in card.parameters for address, _ in p.targets)
    margin = self_collision_margin(card)
    out = []
    for i, a in enumerate(shapes):
        for b in shapes[i + 1:]:
            ba, bb = body[a.link], body[b.link]
            if ba == bb or (ba, bb) in joined or (bb, ba) in joined or (ba in wheel_bodies and bb in wheel_bodies):
                continue
            if not float(shape_distance(placed[a.name], placed[b.name])) > 0.0:
                continue  # touching at the default stance (or undefined there): by design
            gap = None if moves_joints else fixed_gap(card, axes, a.link, b.link, placed[a.name], placed[b.name])
            if gap is None or margin is None or gap <= margin + GAP_TOLERANCE_M:
                out.append((a.name, b.name))
    return tuple(out)


def self_collision_margin(card: RobotCard) -> float | None:
    """The distance (m) the constraints keep between a card's shapes (None where no family
    keeps one: every pair is then listed)."""
    return margins(card).get("self collision")


def fixed_gap(card: RobotCard, axes: dict[str, np.ndarray], link_a: str, link_b: str, a: PlacedShape,
              b: PlacedShape) -> float | None:
    """The distance (m) below which no motion of the joints between ``link_a`` and
    ``link_b`` brings shapes ``a`` and ``b`` (placed at the default stance): the gap between
    their extents along the direction those joints cannot move them in; None where there
    is no such direction (or no joint between them)."""
    n = fixed_direction(card, axes, path_joints(card, link_a, link_b))
    if n is None:
        return None
    (a_lo, a_hi), (b_lo, b_hi) = extent(a, n), extent(b, n)
    return max(b_lo - a_hi, a_lo - b_hi)


def path_joints(card: RobotCard, link_a: str, link_b: str) -> list[str]:
    """The movable joints on the kinematic tree's path between two links."""
    chain_a, chain_b = _chain(card, link_a), _chain(card, link_b)
    shared = set(chain_a) & set(chain_b)
    return [j for j in chain_a + chain_b if j not in shared and card.urdf.joints[j].kind != "fixed"]


def _chain(card: RobotCard, link: str) -> list[str]:
    out = []
    while (joint := card.urdf.parent_joint.get(link)) is not None:
        out.append(joint)
        link = card.urdf.joints[joint].parent
    return out


def fixed_direction(card: RobotCard, axes: dict[str, np.ndarray], joints: Sequence[str]) -> np.ndarray | None:
    """The unit direction along which none of ``joints`` moves a point: the common axis of
    the revolute ones where each prismatic one is across it; None if they have none (or
    there is no revolute joint among them)."""
    kinds = {j: card.urdf.joints[j].kind for j in joints}
    turning = [axes[j] for j in joints if kinds[j] in ("revolute", "continuous")]
    sliding = [axes[j] for j in joints if kinds[j] == "prismatic"]
    if not turning:
        return None
    n = turning[0] / np.linalg.norm(turning[0])
    if any(np.linalg.norm(np.cross(u, n)) > AXIS_TOLERANCE for u in turning):
        return None
    if any(abs(float(u @ n)) > AXIS_TOLERANCE for u in sliding):
        return None
    return n


def extent(shape: PlacedShape, n: np.ndarray) -> tuple[float, float]:
    """The interval (m) a placed shape covers along the unit direction ``n``; a cylinder's
    is that of its capsule."""
    centre = float(np.asarray(shape.centre, dtype=float) @ n)
    along = [abs(float(np.asarray(u, dtype=float) @ n)) for u in shape.axes]
    if shape.kind == "box":
        half = sum(h * s for h, s in zip(shape.size, along))
    elif shape.kind in ("cylinder", "capsule"):
        radius, half_length = shape.size
        half = half_length * along[2] + radius
    else:
        half = shape.size[0]
    return centre - half, centre + half
