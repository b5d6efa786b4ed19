"""Feasibility constraints, checked against values worked out by hand on constructed points.

The NLP and the verification of an optimum share one copy of the constraint formulas
(:mod:`constraints`), so comparing the two cannot find an error in a formula. These tests
compute each constraint independently: hand arithmetic on point sets built for the
purpose, the slope support point from an explicit rotation of the vehicle, and the
property that raising a margin by d lowers exactly the constraints that hold it by d.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from admissible_energy.constraints import TerrainMargins, all_constraints, collision_constraints, joint_limit_constraints, \
    stability_constraints

THETA = math.radians(30.0)
TAN, SIN, COS = math.tan(THETA), math.sin(THETA), math.cos(THETA)
R_REAR, R_FRONT = 0.04, 0.05

#: A vehicle on flat ground: wheel centres at their radius, joints and corners above.
POINTS = {
    "rear_wheel": np.array([-0.20, R_REAR]),
    "front_wheel": np.array([0.22, R_FRONT]),
    "vehicle_com": np.array([0.03, 0.12]),
    "rear_shoulder": np.array([-0.15, 0.16]),
    "rear_elbow": np.array([-0.21, 0.11]),
    "front_shoulder": np.array([0.15, 0.16]),
    "front_elbow": np.array([0.26, 0.12]),
    "corner_0": np.array([-0.19, 0.10]),
    "corner_1": np.array([0.19, 0.21]),
}


def test_stability_by_hand() -> None:
    c = stability_constraints(POINTS, THETA, 0.01)
    support = 0.03 - 0.12 * TAN  # where the vertical through the COM meets the contact line on the slope
    assert c["stability_flat_rear"] == pytest.approx(0.03 + 0.20 - 0.01, abs=1e-15)
    assert c["stability_flat_front"] == pytest.approx(0.22 - 0.03 - 0.01, abs=1e-15)
    assert c["stability_slope_rear"] == pytest.approx(support + 0.20 - 0.01, abs=1e-15)
    assert c["stability_slope_front"] == pytest.approx(0.22 - support - 0.01, abs=1e-15)


def test_slope_support_point_from_a_rotated_vehicle() -> None:
    """Stand the vehicle on the slope (rotate it by theta about the rear contact point) and
    drop the vertical from its COM onto the contact line: its distance along the line from
    the rear contact is the slope-rear stability value plus the margin."""
    rear_contact = np.array([POINTS["rear_wheel"][0], 0.0])
    rot = np.array([[COS, -SIN], [SIN, COS]])
    com = rear_contact + rot @ (POINTS["vehicle_com"] - rear_contact)
    along = rot @ np.array([1.0, 0.0])
    # The vertical x = com_x meets the line rear_contact + s * along where s * cos(theta) = com_x - rear_x.
    s = (com[0] - rear_contact[0]) / along[0]
    c = stability_constraints(POINTS, THETA, 0.0)
    assert c["stability_slope_rear"] == pytest.approx(s, abs=1e-14)
    front_s = POINTS["front_wheel"][0] - rear_contact[0]
    assert c["stability_slope_front"] == pytest.approx(front_s - s, abs=1e-14)


#: Radius of the links' capsules in these tests, m.
LINK_RADIUS = 0.012


def test_collision_by_hand() -> None:
    c = collision_constraints(POINTS, THETA, (R_REAR, R_FRONT), 0.005, n_corners=2, link_radius_m=LINK_RADIUS)
    # The slope plane touches the front wheel: it passes through the point one radius from
    # the wheel centre against the slope normal n = (-sin, cos).
    n = np.array([-SIN, COS])
    on_plane = POINTS["front_wheel"] - R_FRONT * n
    for name in ("rear_shoulder", "rear_elbow", "front_shoulder", "front_elbow", "corner_0", "corner_1"):
        x, z = POINTS[name]
        # A joint is a capsule's axis end: its surface is the link radius nearer the terrain.
        kept = 0.005 + (LINK_RADIUS if name.endswith(("shoulder", "elbow")) else 0.0)
        assert c[f"clear_ground_{name}"] == pytest.approx(z - kept, abs=1e-15)
        distance = -SIN * (x - on_plane[0]) + COS * (z - on_plane[1])
        assert c[f"clear_slope_{name}"] == pytest.approx(distance - kept, abs=1e-15), name
    rear = POINTS["rear_wheel"]
    rear_gap = -SIN * (rear[0] - on_plane[0]) + COS * (rear[1] - on_plane[1]) - R_REAR
    assert c["clear_slope_rear_wheel"] == pytest.approx(rear_gap - 0.005, abs=1e-15)
    assert c["wheel_separation"] == pytest.approx(0.22 + 0.20 - R_REAR - R_FRONT - 0.005, abs=1e-15)


@pytest.mark.parametrize("height, feasible", [(0.008, False), (0.020, True)])
def test_a_joint_keeps_its_capsule_clear(height: float, feasible: bool) -> None:
    """A link of radius 12 mm about an elbow 8 mm above the ground is 4 mm into it: with a
    5 mm clearance that configuration is infeasible; 20 mm up, its surface is 8 mm clear."""
    points = dict(POINTS, rear_elbow=np.array([-0.21, height]))
    c = all_constraints(points, THETA, (R_REAR, R_FRONT), TerrainMargins(0.01, 0.005, LINK_RADIUS), 2)
    assert c["clear_ground_rear_elbow"] == pytest.approx(height - LINK_RADIUS - 0.005, abs=1e-15)
    assert bool(min(c.values()) >= 0.0) is feasible
    # A body corner as low is the body's surface itself: it keeps the clearance alone.
    corner = dict(POINTS, corner_0=np.array([-0.19, height]))
    assert all_constraints(corner, THETA, (R_REAR, R_FRONT), TerrainMargins(0.01, 0.005, LINK_RADIUS), 2
                           )["clear_ground_corner_0"] == pytest.approx(height - 0.005, abs=1e-15)


def test_a_point_on_the_slope_plane_has_zero_clearance() -> None:
    """Independent geometry: a point on the slope plane, one wheel radius in front of the
    front wheel's contact point along the plane, has zero slope clearance."""
    n = np.array([-SIN, COS])
    contact = POINTS["front_wheel"] - R_FRONT * n
    points = dict(POINTS, front_elbow=contact + 0.07 * np.array([COS, SIN]))
    c = collision_constraints(points, THETA, (R_REAR, R_FRONT), 0.0, n_corners=2, link_radius_m=0.0)
    assert c["clear_slope_front_elbow"] == pytest.approx(0.0, abs=1e-15)
    above = dict(POINTS, front_elbow=contact + 0.03 * n)
    assert collision_constraints(above, THETA, (R_REAR, R_FRONT), 0.0, 2, 0.0)["clear_slope_front_elbow"] == \
        pytest.approx(0.03, abs=1e-15)


def test_a_rear_wheel_touching_the_slope_has_zero_clearance() -> None:
    n = np.array([-SIN, COS])
    contact = POINTS["front_wheel"] - R_FRONT * n
    rear_on_slope = contact + 0.3 * np.array([COS, SIN]) + R_REAR * n
    c = collision_constraints(dict(POINTS, rear_wheel=rear_on_slope), THETA, (R_REAR, R_FRONT), 0.0, 2, 0.0)
    assert c["clear_slope_rear_wheel"] == pytest.approx(0.0, abs=1e-15)


def test_wheels_just_touching_have_zero_separation() -> None:
    touching = dict(POINTS, front_wheel=np.array([-0.20 + R_REAR + R_FRONT, R_FRONT]))
    assert collision_constraints(touching, THETA, (R_REAR, R_FRONT), 0.0, 2, 0.0)["wheel_separation"] == \
        pytest.approx(0.0, abs=1e-15)


def test_joint_limits_by_hand() -> None:
    limits = {"RE": (-0.1, 1.5), "RS": (0.3, 1.2), "FS": (-1.2, -0.3), "FE": (-1.5, 0.1)}
    c = joint_limit_constraints([0.2, 1.25, -0.5, -1.6], limits)
    expected = {"RE_lower": 0.3, "RE_upper": 1.3, "RS_lower": 0.95, "RS_upper": -0.05, "FS_lower": 0.7,
                "FS_upper": 0.2, "FE_lower": -0.1, "FE_upper": 1.7}
    assert c.keys() == expected.keys()
    for name, value in expected.items():
        assert c[name] == pytest.approx(value, abs=1e-15), name


@pytest.mark.parametrize("which", ["stability_m", "collision_m", "link_radius_m"])
def test_raising_a_margin_lowers_exactly_its_constraints(which: str) -> None:
    """Raising a margin by d lowers every constraint that keeps that margin by exactly d
    and leaves the others unchanged; the links' radius is kept by the joints' clearances alone."""
    d = 0.0123
    base = TerrainMargins(0.01, 0.005, LINK_RADIUS)
    raised = TerrainMargins(*(getattr(base, f) + d * (f == which) for f in ("stability_m", "collision_m", "link_radius_m")))
    before = all_constraints(POINTS, THETA, (R_REAR, R_FRONT), base, 2)
    after = all_constraints(POINTS, THETA, (R_REAR, R_FRONT), raised, 2)
    family = {"stability_m": ("stability_",), "collision_m": ("clear_", "wheel_separation"),
              "link_radius_m": ("clear_ground_rear_", "clear_ground_front_", "clear_slope_rear_s",
                                "clear_slope_rear_e", "clear_slope_front_")}[which]
    for name in before:
        shift = d if name.startswith(family) else 0.0
        assert after[name] == pytest.approx(before[name] - shift, abs=1e-15), name
    assert sum(name.startswith(family) for name in before) >= 4


def test_optimum_binding_constraint_moves_with_its_margin(platform) -> None:
    """At the maximum, the rear slope stability binds; raise its margin by d and the same
    configuration misses it by d (on the Pinocchio reference kinematics)."""
    from admissible_energy.optim.solve import optimise, reference_constraints

    result = optimise(platform, "max", math.radians(40.0))
    assert "stability_slope_rear" in result.binding_constraints
    d = 0.004
    stricter = platform.replace(stability_margin_m=platform.stability_margin_m + d)
    before = reference_constraints(platform, result.q_rad, result.angle_rad)
    after = reference_constraints(stricter, result.q_rad, result.angle_rad)
    assert after["stability_slope_rear"] == pytest.approx(before["stability_slope_rear"] - d, abs=1e-12)
    moved = optimise(stricter, "max", math.radians(40.0))
    assert moved.value_J <= result.value_J + 1e-9
    assert reference_constraints(stricter, moved.q_rad, moved.angle_rad)["stability_slope_rear"] >= -1e-9


def test_the_nlp_and_the_verification_keep_the_platform_s_capsules_clear(platform) -> None:
    """The NLP's clearance constraints (its parameter vector from the platform) are the
    verification's on the Pinocchio reference, and a thicker link lowers exactly the joint
    points' clearances by the difference in both."""
    import casadi as ca

    from admissible_energy.optim.nlp_definitions import model_expressions, terrain_constraints
    from admissible_energy.optim.solve import nlp_parameters, reference_constraints

    q = np.radians([45.0, 45.0, -45.0, -45.0])
    angle = math.radians(35.0)
    n = len(platform.outline_m)
    model = model_expressions(n, False, platform.wheels_rolling)
    cons = terrain_constraints(model, n)
    f = ca.Function("terrain", [model["x"], model["P"]], [ca.vertcat(*cons.values())])
    d = 0.004
    thicker = platform.replace(link_radius_m=platform.link_radius_m + d)
    values = {}
    for which in (platform, thicker):
        nlp = dict(zip(cons, f(q, nlp_parameters(which, angle, which.speed_m_s, 1.0)).full().ravel()))
        ref = reference_constraints(which, q, angle)
        for name, value in nlp.items():
            assert value == pytest.approx(ref[name], abs=1e-9), name
        values[which.link_radius_m] = nlp
    joints = ("rear_shoulder", "rear_elbow", "front_shoulder", "front_elbow")
    for name, before in values[platform.link_radius_m].items():
        shift = d if name.startswith("clear_") and name.endswith(joints) else 0.0
        assert values[thicker.link_radius_m][name] == pytest.approx(before - shift, abs=1e-12), name
    # The elbow's height less its capsule and the clearance, by hand on the reference's points.
    from admissible_energy.dynamics.reference import reference_for

    elbow = reference_for(platform).world_points(q)["rear_elbow"]
    assert values[platform.link_radius_m]["clear_ground_rear_elbow"] == pytest.approx(
        elbow[1] - platform.link_radius_m - platform.collision_margin_m, abs=1e-9)
