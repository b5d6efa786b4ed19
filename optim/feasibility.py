"""Is a configuration feasible? The feasibility constraints of one configuration, checked.

:func:`dynamics.indicators.evaluate` (planar) and
:func:`dynamics.robot.indicators3d.evaluate3d` (a robot card in 3-D) compute the indicators
of any configuration with a contact pose, feasible or not: a user may want T_a of a
configuration that tips over, or that lies beyond today's joint limits.
:func:`check_feasibility` and :func:`check_feasibility3d` say whether the configuration
meets the constraints an optimum must meet, on the Pinocchio reference kinematics, and by
how much each violated constraint is missed; :func:`judge` is the one verdict of both.
The constraints come in the families of :mod:`constraints.families` (stability, terrain
clearance, self collision, camber, joint limits), whose margins the NLPs read there too.
The 3-D constraints (:func:`reference_constraints3d`), all on Pinocchio's frame placements:

- ``stability_flat_<a>_<b>``, ``stability_slope_<a>_<b>``: the COM's support point inside
  each edge of the support polygon, on the flat and on the slope;
- ``clear_ground_<p>``, ``clear_slope_<p>``: every joint and collision point off the ground
  and, where the slope covers it, off the slope;
- ``clear_ground_shape_<shape>``, ``clear_slope_shape_<shape>``: every URDF collision shape (but the
  wheels') off them, its own distance to the plane;
- ``self_clear_<a>_<b>``: shapes of links that no joint joins kept apart;
- ``wheel_clear_<w>``, ``wheel_gap_<a>_<b>``: wheels not touching first off the slope, and
  wheels of one side apart;
- ``<joint>_lower``, ``<joint>_upper``: the joint limits of the card;
- ``base_pitch_lower``, ``base_pitch_upper``: the base's pitch within the card's
  ``base_pitch_limits_deg``, where it states them.
"""

from __future__ import annotations

import dataclasses
import math
from typing import TYPE_CHECKING, Sequence

import numpy as np

from admissible_energy.constraints import TerrainMargins, all_constraints, joint_limit_constraints
from admissible_energy.constraints.families import defined_constraints, margins
from admissible_energy.constraints.robot3d import (camber_constraints_3d, clearance_constraints_3d,
                                                   stability_constraints_3d, wheel_constraints_3d)
from admissible_energy.constraints.shapes3d import plane_clearance_constraints, self_collision_constraints
from admissible_energy.dynamics.indicators import as_number, check_inputs
from admissible_energy.dynamics.parameters import ANGLE_RANGE_DEG
from admissible_energy.dynamics.platform import Platform, require_platform
from admissible_energy.dynamics.reference import reference_for

if TYPE_CHECKING:
    from admissible_energy.dynamics.robot.card import RobotCard
    from admissible_energy.dynamics.robot.indicators3d import Indicators3D

    from .robot_geometry import Geometry

#: A constraint counts as met down to this violation (m, or rad for joint limits); an
#: optimum is verified to it too (:mod:`optim.solve`).
VIOLATION_TOLERANCE = 1e-6


def reference_constraints(platform: Platform, q_rad: np.ndarray, angle_rad: float) -> dict[str, float]:
    """Every feasibility constraint (>= 0 when met) on the Pinocchio reference kinematics."""
    return constraints_at(platform, reference_for(platform).world_points(q_rad), q_rad, angle_rad)


def constraints_at(platform: Platform, points: dict[str, np.ndarray], q_rad: np.ndarray,
                   angle_rad: float) -> dict[str, float]:
    """:func:`reference_constraints` from world points (m) already computed on the reference."""
    radii = (platform.parameters["rear.wheel.radius_m"], platform.parameters["front.wheel.radius_m"])
    kept = margins(platform)
    values = all_constraints(points, angle_rad, radii, TerrainMargins.of(kept, platform.link_radius_m),
                             len(platform.outline_m))
    values.update(joint_limit_constraints(q_rad, platform.joint_limits_rad))
    values.update(defined_constraints(points, angle_rad, False, kept))
    return {k: float(v) for k, v in values.items()}


def reference_constraints3d(card: RobotCard, geo: Geometry, ind: Indicators3D, p: np.ndarray | None = None
                            ) -> dict[str, float]:
    """Every 3-D constraint (>= 0 when met, m or rad) on Pinocchio's kinematics at the pose of ``ind``."""
    # The 3-D model's modules (and the QP solvers they load) only where a 3-D model is checked:
    # a planar check or optimisation loads none of them.
    from admissible_energy.dynamics.robot.reference3d import reference3d_for
    from admissible_energy.dynamics.robot.terrain import GROUND_NORMAL

    from .robot_geometry import placed_shape

    p = card.parameter_vector() if p is None else np.asarray(p, dtype=float)
    ref = reference3d_for(card, p)
    config, terrain = ind.pose.config, ind.terrain
    # Pinocchio run once at the pose, every frame below read from it.
    at = ref.placements(config)
    com, normal, names = at.com(), terrain.normal, [w.name for w in card.wheels]
    ground = dict(zip(names, at.tyre_points(GROUND_NORMAL)[0]))
    # The support polygon is that of the wheels the robot rests on (a tripod when one is lifted).
    support = [(w, ground[w]) for w in geo.hull if w in ind.pose.supporting]
    kept = margins(card)
    out = stability_constraints_3d(com, support, terrain.angle_rad, terrain.yaw_rad, kept["stability"],
                                   segment=card.balanced)
    heights = dict(zip(names, (float(h) for h in at.tyre_points(normal)[1])))
    offset = float(np.mean([heights[w] for w in ind.pose.touching]))
    points = dict(zip((name for name, _, _ in geo.points), at.points([(link, local) for _, link, local in geo.points])))
    covered = {name: terrain.covers(y) for (name, _, _), y in zip(geo.points, geo.point_y)}
    out.update(clearance_constraints_3d(points, covered, normal, offset, kept["terrain clearance"]))
    placed = {shape.name: placed_shape(at, shape) for shape in geo.all_shapes}
    on_terrain = {shape.name: placed[shape.name] for shape in geo.shapes}
    pieces = plane_clearance_constraints(on_terrain, geo.covered_pieces(terrain), normal, offset,
                                         kept["terrain clearance"])
    out.update({name: min(values) for name, values in pieces.items()})
    out.update(self_collision_constraints(placed, geo.self_pairs, kept["self collision"]))
    centres, spin = (dict(zip(names, rows)) for rows in at.wheels())
    clearance = {w: (heights[w] - offset if terrain.covers(centres[w][1]) and w not in ind.pose.touching else 1.0)
                 for w in names}
    pairs = []
    for a, b in geo.pairs:
        d = centres[b] - centres[a]
        pairs.append((a, b, float(np.linalg.norm(d - (d @ spin[a]) * spin[a])), ref.radius[a] + ref.radius[b]))
    out.update(wheel_constraints_3d(clearance, pairs, kept["terrain clearance"]))
    # The spin axis from the wheel frame's placement, not from the Jacobian the contacts use.
    axes = {w.name: at.frame_pose(w.link)[0] @ np.asarray(w.axis) for w in card.wheels}
    out.update(camber_constraints_3d(axes, {w.name: w.camber_limit_rad for w in card.wheels}))
    out.update(defined_constraints({**points, "vehicle_com": com}, terrain.angle_rad, False, kept))
    for name in card.given:
        lo, hi = card.joints[name].limits_rad
        value = ind.pose.joints[name]
        out[f"{name}_lower"], out[f"{name}_upper"] = value - lo, hi - value
    if card.pitch_limits_rad is not None:
        lo, hi = card.pitch_limits_rad
        out["base_pitch_lower"], out["base_pitch_upper"] = config[4] - lo, hi - config[4]
    return {k: float(v) for k, v in out.items()}


@dataclasses.dataclass(frozen=True)
class Feasibility:
    """The feasibility of one configuration at one slope angle.

    Attributes
    ----------
    feasible
        Whether every constraint holds (within :data:`VIOLATION_TOLERANCE`).
    violations
        Violated constraints by name, each with the amount it is missed by (m, or rad
        for joint limits), largest first.
    not_checked
        What was not checked and why, one line each (``feasible`` is then that of the
        rest): static stability on a slope steeper than the models check it on.
    """

    feasible: bool
    violations: dict[str, float]
    not_checked: tuple[str, ...] = ()


def judge(values: dict[str, float], not_checked: tuple[str, ...] = ()) -> Feasibility:
    """The feasibility that constraint ``values`` (>= 0 when met, m or rad) make: every one
    within :data:`VIOLATION_TOLERANCE`, the violated ones by how much, largest first."""
    missed = {name: -value for name, value in values.items() if value < -VIOLATION_TOLERANCE}
    ordered = dict(sorted(missed.items(), key=lambda item: -item[1]))
    return Feasibility(not ordered, ordered, not_checked)


def check_feasibility(platform: Platform, q_rad: Sequence[float], angle_rad: float) -> Feasibility:
    """Check the feasibility constraints of joint angles ``q_rad`` (rad) on a slope of
    ``angle_rad`` (rad).

    Raises
    ------
    InputError, PoseError
        For invalid input or a configuration without a contact pose.
    """
    platform = require_platform(platform)
    angle_rad = as_number("obstacle angle", angle_rad)
    q = check_inputs(q_rad, angle_rad, platform.speed_m_s)
    return judge(reference_constraints(platform, np.asarray(q), angle_rad))


def check_feasibility3d(card: RobotCard, ind: Indicators3D, p: np.ndarray | None = None) -> Feasibility:
    """The feasibility of the configuration evaluated in ``ind`` (the card's design
    parameters, or ``p``): :func:`judge` of every constraint of
    :func:`reference_constraints3d`. On a slope steeper than the upper end of
    :data:`dynamics.parameters.ANGLE_RANGE_DEG` (a step face, which only the 3-D evaluation
    takes) static stability on the slope is left out, and ``not_checked`` says so."""
    from .robot_geometry import geometry

    values = reference_constraints3d(card, geometry(card), ind, p)
    not_checked: tuple[str, ...] = ()
    steepest = ANGLE_RANGE_DEG[1]
    if math.degrees(ind.terrain.angle_rad) > steepest + 1e-9:
        # The COM's support point on the slope moves by its height times tan(angle), which
        # grows without bound towards a vertical face: the constraint says nothing there.
        values = {name: value for name, value in values.items() if not name.startswith("stability_slope_")}
        not_checked = (f"static stability on the slope: not checked beyond {steepest:g} deg (it grows without bound "
                       "towards a vertical face)",)
    return judge(values, not_checked)
