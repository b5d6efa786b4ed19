"""The 3-D NLP's inequalities, symbolic: what :func:`optim.robot_nlp.build_nlp3d` constrains.

The families are those of :mod:`constraints.families` (their expressions in
:mod:`constraints.robot3d` and :mod:`constraints.shapes3d`, the ones the verification
evaluates numerically on Pinocchio's placements, :func:`optim.feasibility.reference_constraints3d`),
here on the CasADi model with the contact sets as parameters: a constraint that does not
apply to a set (an edge of a support polygon the resting wheels do not span, a point or
a shape's piece the slope does not cover, a wheel touching first) reads a constant slack.
The collision shapes enter piece by piece, each piece a smooth constraint (the cylinder's
square root kept off zero by :data:`SMOOTHING`, which errs on the safe side by at most
``radius * 1e-4``).
"""

from __future__ import annotations

import casadi as ca

from admissible_energy.constraints.families import defined_constraints
from admissible_energy.constraints.robot3d import (camber_constraints_3d, clearance_constraints_3d,
                                                   stability_constraints_3d, wheel_constraints_3d)
from admissible_energy.constraints.shapes3d import (piece_count, place, plane_clearance_constraints,
                                                    self_collision_constraints)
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


def robot_constraints(card: RobotCard, geo: Geometry, data: dict, normal: ca.SX, offset: ca.SX, P: ca.SX, lay_P: dict,
                      f: ca.SX, c: ca.SX, support: ca.SX, angle: ca.SX, yaw: ca.SX) -> dict[str, ca.SX]:
    """Every inequality of the 3-D NLP (>= 0 when met) by name, symbolic: stability on the
    resting wheels' support polygon, clearance of points and shapes, wheels apart and
    off the slope, camber; and those of the families with their own definitions
    (:func:`constraints.families.defined_constraints`, symbolic).

    Parameters
    ----------
    data
        The model's symbolic impact data (:func:`dynamics.robot.functions3d.symbolic_impact`).
    normal, offset
        The slope's unit normal and its height offset (m) along it.
    P, lay_P
        The NLP parameters and their layout (:func:`optim.robot_nlp.parameter_layout`).
    f, c, support
        Masks over the wheels: first contact with the slope, covered by the slope, resting.
    angle, yaw
        The slope's angle and yaw, rad.
    """
    kin = data["kin"]
    stability_m, collision_m = P[lay_P["stability_m"]][0], P[lay_P["collision_m"]][0]
    index = {w.name: i for i, w in enumerate(card.wheels)}
    hull = [(w, data["p_ground"][:, index[w]]) for w in geo.hull]
    com = data["com"]
    if card.balanced:
        # Both wheels always on the ground: the COM's support point within their segment.
        out = stability_constraints_3d(com, hull, angle, yaw, stability_m, segment=True)
    else:
        out = _support_stability(com, hull, support, index, angle, yaw, stability_m)
    points = {name: data["to_world"](kin.o[link] + kin.R[link] @ ca.DM(local)) for name, link, local in geo.points}
    covered_points = P[lay_P["points"]]
    clear = clearance_constraints_3d(points, {n: True for n in points}, normal, offset, collision_m)
    for k, name in enumerate(geo.point_names):
        slope = f"clear_slope_{name}"
        clear[slope] = covered_points[k] * clear[slope] + (1 - covered_points[k])
    out.update(clear)
    out.update(_shape_constraints(card, geo, data, normal, offset, P, lay_P))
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
    out.update(defined_constraints({**points, "vehicle_com": com}, angle, symbolic=True))
    return out


def _shape_constraints(card: RobotCard, geo: Geometry, data: dict, normal: ca.SX, offset: ca.SX, P: ca.SX,
                       lay_P: dict) -> dict[str, ca.SX]:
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
    collision_m = P[lay_P["collision_m"]][0]
    pieces = plane_clearance_constraints(on_terrain, everywhere, normal, offset, collision_m, SMOOTHING)
    coverage = P[lay_P["pieces"]]
    out, k = {}, 0
    for shape in geo.shapes:
        for i, value in enumerate(pieces[f"clear_ground_shape_{shape.name}"]):
            out[f"clear_ground_shape_{shape.name}/{i}"] = value
        for i, value in enumerate(pieces[f"clear_slope_shape_{shape.name}"]):
            out[f"clear_slope_shape_{shape.name}/{i}"] = coverage[k + i] * value + (1 - coverage[k + i])
        k += piece_count(shape.kind)
    out.update(self_collision_constraints(placed, geo.self_pairs, P[lay_P["self_collision_m"]][0]))
    return out
