"""Terrain profiles: continuity, angles, normals, the next contact ahead, bad input."""

import math

import numpy as np
import pytest

from admissible_energy.dynamics import terrain_profile as tp
from admissible_energy.dynamics.errors import InputError

PROFILES = {
    "slope": {"angle_deg": 30.0, "foot_x_m": 0.2},
    "plateau": {"angle_deg": 25.0, "height_m": 0.15},
    "arc": {"radius_m": 0.6, "end_angle_deg": 50.0},
    "step": {"height_m": 0.08},
    "two-slopes": {"angle_deg": 10.0, "length_m": 0.4, "second_angle_deg": 35.0},
    "flat": {},
}


@pytest.mark.parametrize("kind", PROFILES)
def test_pieces_join_without_a_gap(kind):
    profile = tp.build(kind, PROFILES[kind])
    for before, after in zip(profile.pieces[:-1], profile.pieces[1:]):
        assert after.x0_m == pytest.approx(before.x1_m, abs=1e-12)
        assert after.z0_m == pytest.approx(before.z1_m, abs=1e-12)
        # each piece's own formula reaches the next piece's start
        if not before.vertical and math.isfinite(before.x1_m):
            assert before.height(before.x1_m) == pytest.approx(after.z0_m, abs=1e-12)


@pytest.mark.parametrize("kind", ["slope", "plateau", "arc", "two-slopes", "flat"])
def test_height_is_continuous_and_its_slope_is_the_angle(kind):
    profile = tp.build(kind, PROFILES[kind])
    xs = np.linspace(-0.5, 1.5, 2001)
    z = np.array([profile.height(x) for x in xs])
    assert np.max(np.abs(np.diff(z))) < 1e-3 * 2.0 / 1.0  # no jump over a 1 mm step in x
    h = 1e-7
    for x in np.linspace(-0.4, 1.4, 37):
        if any(abs(x - p.x0_m) < 1e-5 for p in profile.pieces):
            continue
        derivative = (profile.height(x + h) - profile.height(x - h)) / (2 * h)
        assert math.atan(derivative) == pytest.approx(profile.angle(x), abs=1e-6)
        n = profile.normal(x)
        assert n @ np.array([1.0, derivative]) == pytest.approx(0.0, abs=1e-6)  # normal to the surface
        assert n[1] > 0 and np.linalg.norm(n) == pytest.approx(1.0)


def test_arc_angle_rises_from_zero_to_its_end_angle():
    profile = tp.build("arc", {"radius_m": 0.6, "end_angle_deg": 50.0})
    arc = profile.pieces[1]
    xs = np.linspace(arc.x0_m, arc.x1_m, 50)
    angles = np.array([profile.angle(x) for x in xs])
    assert angles[0] == pytest.approx(0.0, abs=1e-12)
    assert angles[-1] == pytest.approx(math.radians(50.0), abs=1e-9)
    assert np.all(np.diff(angles) > 0)
    # on the circle: distance to the centre is the radius
    cx, cz = arc.centre()
    assert all(math.hypot(x - cx, profile.height(x) - cz) == pytest.approx(0.6) for x in xs)
    assert profile.next_contact(-1.0, 0.1) is None  # tangent-continuous: no impact


def test_step_height_and_vertical_face():
    profile = tp.build("step", {"height_m": 0.08, "foot_x_m": 0.3})
    assert profile.height(0.2999) == 0.0 and profile.height(0.3) == 0.08 and profile.height(1.0) == 0.08
    face = profile.pieces[1]
    assert face.vertical and face.angle(0.3) == pytest.approx(math.pi / 2)
    assert profile.angle(0.3) == 0.0  # the later piece at a junction: the top


def test_next_contact_on_a_slope_touches_both_surfaces():
    profile = tp.build("slope", {"angle_deg": 30.0})
    c = profile.next_contact(-1.0, 0.1)
    assert c.centre_m[1] == pytest.approx(0.1)  # still on the ground
    assert (c.centre_m - c.point_m) @ c.normal == pytest.approx(0.1)
    assert c.point_m[1] == pytest.approx(profile.height(c.point_m[0]))
    np.testing.assert_allclose(c.normal, [-0.5, math.sqrt(3) / 2])
    assert not c.edge


def test_low_step_is_met_at_its_edge_and_high_step_on_its_face():
    low = tp.build("step", {"height_m": 0.05}).next_contact(-1.0, 0.1)
    assert low.edge and np.allclose(low.point_m, [0.0, 0.05])
    assert math.degrees(low.angle_rad) == pytest.approx(60.0)  # acos((r - h) / r) with r = 2h
    assert np.linalg.norm(low.centre_m - low.point_m) == pytest.approx(0.1)
    high = tp.build("step", {"height_m": 0.3}).next_contact(-1.0, 0.1)
    assert not high.edge and math.degrees(high.angle_rad) == pytest.approx(90.0)


def test_two_slopes_give_two_contacts_in_order():
    profile = tp.build("two-slopes", PROFILES["two-slopes"])
    first = profile.next_contact(-1.0, 0.1)
    second = profile.next_contact(first.centre_m[0] + 1e-6, 0.1)
    assert math.degrees(first.angle_rad) == pytest.approx(10.0)
    assert math.degrees(second.angle_rad) == pytest.approx(35.0)
    np.testing.assert_allclose(second.support_normal, tp.normal_of(math.radians(10.0)))
    assert profile.next_contact(second.centre_m[0] + 1e-6, 0.1) is None
    # a plateau's top is convex: no second contact
    plateau = tp.build("plateau", PROFILES["plateau"])
    assert plateau.next_contact(plateau.next_contact(-1, 0.1).centre_m[0] + 1e-6, 0.1) is None


@pytest.mark.parametrize("kind, sizes, words", [
    ("ramp", {}, "terrain is 'ramp'"),
    ("slope", {}, "needs angle_rad"),
    ("slope", {"angle_deg": 95.0}, "angle_deg"),
    ("slope", {"angle_rad": 0.0}, "angle_rad"),
    ("plateau", {"angle_deg": 30.0, "height_m": -0.1}, "height_m"),
    ("arc", {"radius_m": float("nan"), "end_angle_deg": 45.0}, "radius_m"),
    ("step", {"height_m": "tall"}, "height_m must be a number"),
    ("step", {"height_m": 0.1, "width_m": 1.0}, "no size 'width_m'"),
    ("two-slopes", {"angle_deg": 10, "length_m": 0.4, "second_angle_deg": 35, "foot_x_m": 1e9}, "foot_x_m"),
])
def test_bad_terrain_is_refused_with_one_line_naming_the_field(kind, sizes, words):
    with pytest.raises(InputError, match=words) as err:
        tp.build(kind, sizes)
    assert "\n" not in str(err.value)


def test_wheel_larger_than_the_arc_is_refused():
    with pytest.raises(InputError, match="radius_m"):
        tp.build("arc", {"radius_m": 0.05, "end_angle_deg": 60}).next_contact(0.0, 0.1)
