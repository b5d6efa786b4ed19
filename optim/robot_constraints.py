"""The 3-D NLP's inequalities, symbolic: what :func:`optim.robot_nlp.build_nlp3d` constrains.

The families are those of :mod:`constraints.families` (their expressions in
:mod:`constraints.robot3d` and :mod:`constraints.shapes3d`, the ones the verification
evaluates numerically on Pinocchio's placements, :func:`optim.feasibility.reference_constraints3d`),
here on the CasADi model with the contact sets as parameters: a constraint that does not
apply to a set (an edge of a support polygon the resting wheels do not span, a point or
a shape's piece the slope does not cover, a wheel touching first) reads a constant slack.
The families with their own definitions are added by :func:`optim.nlp_builder.nlp_definition`.
The collision shapes enter piece by piece, each piece a smooth constraint (the cylinder's
square root kept off zero by :data:`SMOOTHING`, which errs on the safe side by at most
``radius * 1e-4``).
"""

from __future__ import annotations

import dataclasses
from typing import Any, Mapping

import casadi as ca

from admissible_energy.constraints.robot3d import (camber_constraints_3d, clearance_constraints_3d,
                                                   stability_constraints_3d, wheel_constraints_3d)
from admissible_energy.constraints.shapes3d import (piece_count, place, plane_clearance_constraints,
                                                    self_collision_constraints)
from admissible_energy.dynamics.contact_model import ImpactExpressions
from admissible_energy.dynamics.robot.card import RobotCard
from admissible_energy.dynamics.robot.collision_shapes import rpy_rotation_np
from admissible_energy.dynamics.robot.pose import SEPARATION_M

from .robot_geometry import Geometry

#: Added under the square root of a cylinder's reach, ``r sqrt(1 - (n . a)^2 + SMOOTHING)``,
#: so that its derivative stays bounded where the axis meets the plane square on.
SMOOTHING = 1e-8


def _support_stability(com: ca.SX, hull: list[tuple[str, ca.SX]], support: ca.SX, index: dict[str, int], angle: ca.SX,
                       yaw: ca.SX, margin: ca.SX) -> dict[str, ca.SX]:
    """Stability constraints on the edges of the resting wheels' support polygon.

    An edge a -> b (counter-clockwise around the hull) is one of the polygon's when a and b
    rest and every hull wheel between them is lifted; the others read a constant slack.
    With every wheel resting these are the hull's own edges.
    """
    out: dict[str, ca.SX] = {}
    n = len(hull)
    for i in range(n):
        for step in range(1, max(n - 1, 2)):
            j = (i + step) % n
            (a, pa), (b, pb) = hull[i], hull[j]
            on = support[index[a]] * support[index[b]]
            for k in range(1, step):
                on = on * (1 - support[index[hull[(i + k) % n][0]]])
            pair = stability_constraints_3d(com, [(a, pa), (b, pb)], angle, yaw, margin)
            for kind in ("flat", "slope"):
                name = f"stability_{kind}_{a}_{b}"
                out[name] = on * pair[name] + (1 - on)
    return out


@dataclasses.dataclass(frozen=True)
class RobotConstraints:
    """The toolkit's families on a card's 3-D model (:func:`robot_constraints`), for
    :func:`optim.nlp_builder.nlp_definition`; ``blocks`` the parameter entries they add:
    the collision points' coverage and that of the collision shapes' pieces."""

    card: RobotCard
    geo: Geometry

    @property
    def blocks(self) -> tuple[tuple[str, int], ...]:
        n_pieces = sum(piece_count(shape.kind) for shape in self.geo.shapes)
        return (("points", len(self.geo.points)), ("pieces", n_pieces))

    def __call__(self, e: ImpactExpressions, P: ca.SX, layout: Mapping[str, slice], kept: Mapping[str, Any]
                 ) -> dict[str, Any]:
        d = e.data
        return robot_constraints(self.card, self.geo, d, e.points, d["normal"], d["offset"], P, layout,
                                 d["first_all"], P[layout["covered"]], P[layout["support"]], e.angle, d["yaw"], kept)


def robot_constraints(card: RobotCard, geo: Geometry, data: Mapping[str, Any], points: Mapping[str, Any],
                      normal: ca.SX, offset: ca.SX, P: ca.SX, lay_P: Mapping[str, slice], f: ca.SX, c: ca.SX,
                      support: ca.SX, angle: ca.SX, yaw: ca.SX, kept: Mapping[str, Any]) -> dict[str, ca.SX]:
    """Every inequality of the toolkit's families in the 3-D NLP (>= 0 when met) by name,
    symbolic: stability on the resting wheels' support polygon, clearance of points and
    shapes, wheels apart and off the slope, camber.

    Parameters
    ----------
    data
        The model's symbolic impact data (:func:`dynamics.robot.functions3d.symbolic_impact`).
    points
        The clearance points' world positions by name (m), as the model gives them.
    normal, offset
        The slope's unit normal and its height offset (m) along it.
    P, lay_P
        The NLP parameters and their layout (:func:`optim.robot_nlp.parameter_layout`).
    f, c, support
        Masks over the wheels: first contact with the slope, covered by the slope, resting.
    angle, yaw
        The slope's angle and yaw, rad.
    kept
        The margins by family name, m (entries of ``P``).
    """
    kin = data["kin"]
    stability_m, collision_m = kept["stability"], kept["terrain clearance"]
    index = {w.name: i for i, w in enumerate(card.wheels)}
    hull = [(w, data["p_ground"][:, index[w]]) for w in geo.hull]
    com = data["com"]
    if card.balanced:
        # Both wheels always on the ground: the COM's support point within their segment.
        out = stability_constraints_3d(com, hull, angle, yaw, stability_m, segment=True)
    else:
        out = _support_stability(com, hull, support, index, angle, yaw, stability_m)
    points = {name: points[name] for name in geo.point_names}
    covered_points = P[lay_P["points"]]
    clear = clearance_constraints_3d(points, {n: True for n in points}, normal, offset, collision_m)
    for k, name in enumerate(geo.point_names):
        slope = f"clear_slope_{name}"
        clear[slope] = covered_points[k] * clear[slope] + (1 - covered_points[k])
    out.update(clear)
    out.update(_shape_constraints(card, geo, data, normal, offset, P, lay_P, kept))
    h = data["h_slope"]
    apart = [c[i] * (1 - f[i]) for i in range(len(card.wheels))]
    clearance = {w.name: apart[i] * (h[i] - offset - SEPARATION_M) + 1 - apart[i] for i, w in enumerate(card.wheels)}
    pairs = []
    for a, b in geo.pairs:
        d = data["centres"][:, index[b]] - data["centres"][:, index[a]]
        axis = data["axes"][:, index[a]]
        in_plane = d - ca.dot(d, axis) * axis
        radii = kin.values[f"wheel.{a}.radius"] + kin.values[f"wheel.{b}.radius"]
        pairs.append((a, b, ca.sqrt(ca.dot(in_plane, in_plane)), radii))
    out.update(wheel_constraints_3d(clearance, pairs, collision_m))
    limits = P[lay_P["camber"]]
    out.update(camber_constraints_3d({w.name: data["axes"][:, i] for i, w in enumerate(card.wheels)},
                                     {w.name: limits[i] for i, w in enumerate(card.wheels)}))
    return out


def _shape_constraints(card: RobotCard, geo: Geometry, data: Mapping[str, Any], normal: ca.SX, offset: ca.SX,
                       P: ca.SX, lay_P: Mapping[str, slice], kept: Mapping[str, Any]) -> dict[str, ca.SX]:
    """The collision shapes' pieces off the terrain (a piece not over the slope reads a
    constant slack there) and the pairs of shapes apart."""
    if not geo.all_shapes:
        return {}
    kin, R = data["kin"], data["R"]
    placed = {}
    for shape in geo.all_shapes:
        rotation = R @ kin.R[shape.link] @ ca.DM(rpy_rotation_np(*shape.rpy))
        placed[shape.name] = place(shape.kind, shape.size, rotation,
                                   data["to_world"](kin.o[shape.link] + kin.R[shape.link] @ ca.DM(shape.xyz)))
    on_terrain = {shape.name: placed[shape.name] for shape in geo.shapes}
    everywhere = {shape.name: (True,) * piece_count(shape.kind) for shape in geo.shapes}
    collision_m = kept["terrain clearance"]
    pieces = plane_clearance_constraints(on_terrain, everywhere, normal, offset, collision_m, SMOOTHING)
    coverage = P[lay_P["pieces"]]
    out, k = {}, 0
    for shape in geo.shapes:
        for i, value in enumerate(pieces[f"clear_ground_shape_{shape.name}"]):
            out[f"clear_ground_shape_{shape.name}/{i}"] = value
        for i, value in enumerate(pieces[f"clear_slope_shape_{shape.name}"]):
            out[f"clear_slope_shape_{shape.name}/{i}"] = coverage[k + i] * value + (1 - coverage[k + i])
        k += piece_count(shape.kind)
    out.update(self_collision_constraints(placed, geo.self_pairs, kept["self collision"]))
    return out
