"""Tyres: contacts against closed forms and sampled shapes, the thin disc at zero camber, disc centres, camber limits.

- A cambered cylinder, rounded cylinder and torus on a plane: the symbolic model's and
  the Pinocchio reference's nearest points against the closed forms and against the
  shape's own lowest point, found by sampling its rims (no support formula involved).
- Zero camber (a symmetric stance on an unyawed slope): every tyre gives the thin disc's
  indicators, the planar model's, to 1e-9.
- A URDF whose wheel frames sit 4.8 cm inboard of the discs (their COMs 4.8 cm along the
  axis, as published URDFs often have it) gives the centred URDF's T_a when the card
  states the offset or a collision cylinder places the disc, and a warning otherwise.
- A camber limit holds at the optima (camber from Pinocchio's frame placements).
"""

from __future__ import annotations

import dataclasses
import json
import math
import shutil
import xml.etree.ElementTree as ET
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from admissible_energy.dynamics.indicators import evaluate
from admissible_energy.dynamics.platform import JOINTS, Platform
from admissible_energy.dynamics.robot import model3d as m3
from admissible_energy.dynamics.robot.card import RobotCard, builtin_card_path, load_card
from admissible_energy.dynamics.robot.indicators3d import evaluate3d
from admissible_energy.dynamics.robot.reference3d import RobotReference, reference3d_for
from admissible_energy.dynamics.robot.terrain import GROUND_NORMAL, Terrain
from admissible_energy.dynamics.robot.tree import layout

from test_planar_equivalence import ENERGIES, _cases

SEED = 20250310
RADIUS, WIDTH = 0.05, 0.04
#: Tyre radius of each shape: sharp-edged cylinder, rounded edges, torus.
SHAPES = {"cylinder": 0.0, "rounded": 0.01, "torus": WIDTH / 2}
#: Inboard shift of the wheel frames of the off-centre URDF, m (the quadruped's was 4.8 cm).
SHIFT_M = 0.048
ENERGY_TOLERANCE = 1e-9

ONE_WHEEL_URDF = """<?xml version="1.0"?>
<robot name="one wheel">
  <link name="base"><inertial><origin xyz="0 0 0"/><mass value="1.0"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <link name="wheel"><inertial><origin xyz="0 0 0"/><mass value="0.1"/>
    <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0002" iyz="0" izz="0.0001"/></inertial></link>
  <joint name="axle" type="continuous"><parent link="base"/><child link="wheel"/>
    <origin xyz="0.1 0.2 -0.1"/><axis xyz="0 1 0"/></joint>
</robot>
"""


def _q(value: float) -> str:
    return f'{{ value = {value!r}, provenance = "estimated", source = "test" }}'


def _one_wheel(folder: Path, tyre_radius: float) -> RobotCard:
    folder.mkdir()
    (folder / "robot.urdf").write_text(ONE_WHEEL_URDF, encoding="utf-8")
    (folder / "card.toml").write_text(
        '[robot]\nname = "one wheel"\nurdf = "robot.urdf"\n[provenance]\n"*" = { provenance = "estimated", '
        f'source = "test" }}\n[wheels.w]\nlink = "wheel"\nradius_m = {_q(RADIUS)}\nwidth_m = {_q(WIDTH)}\n'
        f'tyre_radius_m = {_q(tyre_radius)}\n[joints.axle]\nrole = "spin"\n[approach]\nspeed_m_s = {_q(1.0)}\n'
        'wheels_rolling = { value = true, provenance = "estimated", source = "test" }\n[impact]\n'
        'wheel_spins = { value = "free", provenance = "estimated", source = "test" }\n[margins]\n'
        f"stability_m = {_q(0.0)}\ncollision_m = {_q(0.0)}\n", encoding="utf-8")
    return load_card(folder / "card.toml")


@pytest.fixture(scope="module")
def one_wheel(tmp_path_factory: pytest.TempPathFactory) -> dict[str, tuple[RobotCard, ca.Function]]:
    root = tmp_path_factory.mktemp("one_wheel")
    out = {}
    for name, tyre in SHAPES.items():
        card = _one_wheel(root / name, tyre)
        config, n = ca.SX.sym("c", 6 + layout(card).n), ca.SX.sym("n", 3)
        contact = m3.wheel_contact(m3.kinematics(card, config), card, card.wheels[0], n)
        out[name] = card, ca.Function("contact", [config, n], [contact.point, contact.height])
    return out


def _sampled_lowest(centre: np.ndarray, axis: np.ndarray, tyre: float, normal: np.ndarray) -> float:
    """The tyre's lowest ``normal . x``, by sampling: the core cylinder's two rims (radius R - rho, at
    +-(w/2 - rho) along the axis) every 30 microradians, less the rounding rho."""
    e1 = np.cross(axis, [1.0, 0.0, 0.0] if abs(axis[0]) < 0.9 else [0.0, 1.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(axis, e1)
    phi = np.linspace(0.0, 2 * np.pi, 200_001)
    rim = (RADIUS - tyre) * (np.outer(np.cos(phi), e1) + np.outer(np.sin(phi), e2))
    lowest = min(float(np.min((centre + side * (WIDTH / 2 - tyre) * axis + rim) @ normal)) for side in (-1.0, 1.0))
    return lowest - tyre


@pytest.mark.parametrize("shape", list(SHAPES))
def test_cambered_contact_is_the_closed_form(shape: str, one_wheel: dict) -> None:
    """On the ground, a camber gamma (the base rolled) puts the contact at the closed form
    c + (R - rho) (0, sin g, -cos g) - (w/2 - rho) sign(g) (0, cos g, sin g) - rho (0, 0, 1)."""
    card, f = one_wheel[shape]
    rho = SHAPES[shape]
    ref = RobotReference(card)
    for gamma in np.radians([-40.0, -7.0, 1.5, 12.0, 55.0]):
        config = np.zeros(6 + layout(card).n)
        config[3] = gamma
        centre = ref.frame_pose(config, "wheel")[1]
        expected = (centre + (RADIUS - rho) * np.array([0.0, math.sin(gamma), -math.cos(gamma)])
                    - (WIDTH / 2 - rho) * np.sign(gamma) * np.array([0.0, math.cos(gamma), math.sin(gamma)])
                    - rho * GROUND_NORMAL)
        point, height = (np.array(v).ravel() for v in f(config, GROUND_NORMAL))
        np.testing.assert_allclose(point, expected, atol=1e-14)
        assert height[0] == pytest.approx(centre[2] - (RADIUS - rho) * math.cos(gamma)
                                          - (WIDTH / 2 - rho) * abs(math.sin(gamma)) - rho, abs=1e-14)
        ref_point, ref_height, _ = ref.wheel_contact(config, card.wheels[0], GROUND_NORMAL)
        np.testing.assert_allclose(ref_point, expected, atol=1e-14)


@pytest.mark.parametrize("shape", list(SHAPES))
def test_contact_is_the_sampled_lowest_point_of_the_shape(shape: str, one_wheel: dict) -> None:
    card, f = one_wheel[shape]
    ref = RobotReference(card)
    rng = np.random.default_rng(SEED)
    checked = 0
    while checked < 8:
        config = np.concatenate([rng.uniform(-1, 1, 3), rng.uniform(-np.pi, np.pi, 3), rng.uniform(-np.pi, np.pi, 1)])
        normal = rng.normal(size=3)
        normal /= np.linalg.norm(normal)
        axis = ref.wheel_axis(config, card.wheels[0])
        if abs(normal @ axis) < math.sin(math.radians(1.0)):
            continue  # within a degree of zero camber the contact is the smoothed one (the next test)
        checked += 1
        centre = ref.frame_pose(config, "wheel")[1]
        point, height = (np.array(v).ravel() for v in f(config, normal))
        assert height[0] == pytest.approx(_sampled_lowest(centre, axis, SHAPES[shape], normal), abs=1e-10)
        assert height[0] == pytest.approx(float(normal @ point), abs=1e-15)
        assert ref.wheel_contact(config, card.wheels[0], normal)[1] == pytest.approx(height[0], abs=1e-14)


@pytest.mark.parametrize("shape", list(SHAPES))
def test_upright_contact_is_the_thin_discs(shape: str, one_wheel: dict) -> None:
    """Zero camber: the nearest point is the thin disc's, c - R n, for any pitch and yaw."""
    card, f = one_wheel[shape]
    ref = RobotReference(card)
    for pitch, yaw in ((0.0, 0.0), (0.7, -0.4), (-1.2, 2.5)):
        config = np.zeros(6 + layout(card).n)
        config[4], config[5] = pitch, yaw
        centre = ref.frame_pose(config, "wheel")[1]
        point, height = (np.array(v).ravel() for v in f(config, GROUND_NORMAL))
        np.testing.assert_allclose(point, centre - RADIUS * GROUND_NORMAL, atol=1e-14)
        np.testing.assert_allclose(ref.wheel_contact(config, card.wheels[0], GROUND_NORMAL)[0], point, atol=1e-14)


def _tyres(card: RobotCard, width: float, tyre: float) -> RobotCard:
    return dataclasses.replace(card, wheels=tuple(dataclasses.replace(w, width_m=width, tyre_radius_m=tyre)
                                                  for w in card.wheels))


#: Tyres of the thesis card at zero camber: its own 3 cm cylinder, a wide one, a torus, rounded edges.
THESIS_TYRES = {"card": None, "wide_cylinder": (0.2, 0.0), "torus": (0.06, 0.03), "rounded": (0.06, 0.01)}


@pytest.mark.parametrize("tyre", list(THESIS_TYRES))
def test_zero_camber_gives_the_planar_thin_disc(tyre: str, platform: Platform) -> None:
    card = load_card()
    if THESIS_TYRES[tyre] is not None:
        card = _tyres(card, *THESIS_TYRES[tyre])
    worst = 0.0
    for q, theta, speed, p, planar in _cases(platform, card, False)[:25]:
        ours = evaluate3d(card, Terrain(theta), dict(zip(JOINTS, q)), speed, p)
        for name in ENERGIES:
            worst = max(worst, abs(getattr(ours, name) - getattr(planar, name)) / max(1.0, abs(getattr(planar, name))))
    assert worst < ENERGY_TOLERANCE


def test_zero_camber_rover_tyres_give_the_thin_disc() -> None:
    """The rover's 8 cm cylinders and a torus give a near-zero-width disc's indicators in symmetric stances."""
    card = load_card("rocker_bogie")
    thin = _tyres(card, 1e-12, 0.0)
    for knee in np.radians([-25.0, 0.0, 30.0]):
        for angle in np.radians([20.0, 50.0]):
            reference = evaluate3d(thin, Terrain(angle), {"knee": knee})
            for other in (card, _tyres(card, 0.1, 0.05)):
                ind = evaluate3d(other, Terrain(angle), {"knee": knee})
                for name in ENERGIES:
                    assert getattr(ind, name) == pytest.approx(getattr(reference, name), abs=ENERGY_TOLERANCE)
                assert ind.active_contacts == reference.active_contacts


def test_camber_changes_the_indicators() -> None:
    """The tyre is not a disc: in an asymmetric stance (the body rolled) its width moves the contacts."""
    card = load_card()
    joints, terrain = {"rear_left_shoulder": 0.5, "rear_right_shoulder": 1.0}, Terrain(0.6, 0.3)
    thin, wide = evaluate3d(_tyres(card, 1e-12, 0.0), terrain, joints), evaluate3d(card, terrain, joints)
    assert abs(thin.pose.config[3]) > math.radians(2)
    assert abs(wide.Ta - thin.Ta) > 1e-3 * thin.Ta


# --- the disc centre -------------------------------------------------------------------------------------


def _off_centre(folder: Path, variant: str) -> Path:
    """The thesis card with its wheel frames SHIFT_M inboard of the discs, the discs placed by ``variant``:
    ``card`` (centre_offset_m), ``cylinder`` (a collision cylinder; radius and width left to it) or ``none``."""
    shutil.copytree(builtin_card_path("thesis_platform").parent, folder, ignore=shutil.ignore_patterns("__pycache__"))
    root = ET.parse(folder / "robot.urdf").getroot()
    card = (folder / "card.toml").read_text(encoding="utf-8")
    for wheel in ("rear_left", "rear_right", "front_left", "front_right"):
        side = 1.0 if "left" in wheel else -1.0  # outboard is +y on the left, the axis is -y on both sides
        shift = -side * SHIFT_M  # the frame moves inboard; the disc stays
        joint = root.find(f"joint[@name='{wheel}_wheel']/origin")
        xyz = [float(v) for v in joint.get("xyz").split()]
        joint.set("xyz", f"{xyz[0]!r} {xyz[1] + shift!r} {xyz[2]!r}")
        link = root.find(f"link[@name='{wheel}_wheel_link']")
        link.find("inertial/origin").set("xyz", f"0.0 {-shift!r} 0.0")
        header = f"[wheels.{wheel}]\nlink = \"{wheel}_wheel_link\"\n"
        if variant == "card":
            # The disc lies side * SHIFT_M along y from the frame: -side * SHIFT_M along the axis (-y).
            card = card.replace(header, header + f"centre_offset_m = {_q(-side * SHIFT_M)}\n")
        elif variant == "cylinder":
            collision = ET.SubElement(link, "collision")
            ET.SubElement(collision, "origin", xyz=f"0.0 {-shift!r} 0.0", rpy=f"{math.pi / 2!r} 0 0")
            ET.SubElement(ET.SubElement(collision, "geometry"), "cylinder", radius="0.045", length="0.03")
            start = card.index(header)
            end = card.index("\n\n", start)
            card = card[:start] + header.rstrip("\n") + card[end:]
    (folder / "robot.urdf").write_text(ET.tostring(root, encoding="unicode"), encoding="utf-8")
    (folder / "card.toml").write_text(card, encoding="utf-8")
    return folder / "card.toml"


@pytest.fixture(scope="module")
def off_centre(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("off_centre")
    return {variant: _off_centre(root / variant, variant) for variant in ("card", "cylinder", "none")}


#: Stances and terrains of the disc-centre checks: symmetric, asymmetric (the body rolled), yawed, one-sided.
CENTRE_CASES = (({}, Terrain(math.radians(30))),
                ({"rear_left_shoulder": 0.5, "rear_right_shoulder": 1.0}, Terrain(0.6, 0.3)),
                ({"FS": -1.0, "front_right_elbow": -0.9}, Terrain(math.radians(45), math.radians(-20), "right")))


@pytest.mark.parametrize("variant", ["card", "cylinder"])
def test_a_placed_disc_gives_the_centred_urdfs_indicators(variant: str, off_centre: dict[str, Path]) -> None:
    centred, shifted = load_card(), load_card(off_centre[variant])
    assert shifted.warnings == ()
    assert [w.radius_m for w in shifted.wheels] == [w.radius_m for w in centred.wheels]
    assert [w.width_m for w in shifted.wheels] == [w.width_m for w in centred.wheels]
    for joints, terrain in CENTRE_CASES:
        a, b = evaluate3d(centred, terrain, joints), evaluate3d(shifted, terrain, joints)
        for name in ENERGIES:
            assert getattr(b, name) == pytest.approx(getattr(a, name), rel=1e-9, abs=1e-12), (name, joints)
        assert a.active_contacts == b.active_contacts and a.pose.touching == b.pose.touching


def test_the_collision_cylinders_numbers_carry_provenance(off_centre: dict[str, Path]) -> None:
    card = load_card(off_centre["cylinder"])
    radius = card.quantities["wheels.front_left.radius_m"]
    assert radius.value == 0.045 and radius.provenance == "calibrated"
    assert radius.source.startswith("URDF link.front_left_wheel_link.collision.radius: ")
    assert card.quantities["wheels.front_left.centre_offset_m"].value == pytest.approx(-SHIFT_M, abs=1e-15)
    assert card.quantities["wheels.front_right.centre_offset_m"].value == pytest.approx(SHIFT_M, abs=1e-15)


def test_an_unplaced_disc_is_warned_about(off_centre: dict[str, Path]) -> None:
    centred, shifted = load_card(), load_card(off_centre["none"])
    assert len(shifted.warnings) == 4
    assert all("lies" in w and "along the spin axis" in w and "centre_offset_m" in w for w in shifted.warnings)
    assert "link 'front_left_wheel_link'" in shifted.warnings[2] and f"lies {-SHIFT_M:+.4g} m" in shifted.warnings[2]
    joints, terrain = CENTRE_CASES[1]
    a, b = evaluate3d(centred, terrain, joints), evaluate3d(shifted, terrain, joints)
    assert abs(b.Ta - a.Ta) > 1e-3 * a.Ta  # the discs sit 4.8 cm inboard of where they are


def test_the_warning_reaches_stderr_and_json(off_centre: dict[str, Path], run_cli) -> None:
    argv = ["evaluate", "--robot", str(off_centre["none"]), "--q", "default", "--angle", "30"]
    for json_output in (True, False):
        run = run_cli([*argv, "--json"] if json_output else argv)
        assert run.code == 0, run.err
        lines = run.err.splitlines()
        assert len(lines) == 4 and all(line.startswith("admissible: warning: wheel ") for line in lines), run.err
        if json_output:
            assert json.loads(run.out)["warnings"] == [line.removeprefix("admissible: warning: ") for line in lines]
    placed = run_cli(["evaluate", "--robot", str(off_centre["card"]), "--q", "default", "--angle", "30", "--json"])
    assert placed.code == 0 and placed.err == "" and json.loads(placed.out)["warnings"] == []


# --- camber limits in the optimisation ---------------------------------------------------------------------


def _cambers(card: RobotCard, config: np.ndarray) -> dict[str, float]:
    """Each wheel's tilt from the vertical, rad, from Pinocchio's placement of its frame."""
    ref = reference3d_for(card)
    out = {}
    for w in card.wheels:
        rotation, _ = ref.frame_pose(config, w.link)
        axis = rotation @ np.array(card.urdf.joints[w.joint].axis)
        out[w.name] = math.asin(min(1.0, abs(float(axis[2]))))
    return out


def test_optima_keep_the_camber_limit() -> None:
    from admissible_energy.optim.feasibility import VIOLATION_TOLERANCE
    from admissible_energy.optim.robot_problem import optimise3d

    card, terrain = load_card(), Terrain(math.radians(35), math.radians(30))
    free = optimise3d(card, terrain, "max")
    assert max(_cambers(card, free.indicators.pose.config).values()) <= math.radians(30) + VIOLATION_TOLERANCE
    limit = math.radians(4.0)
    assert max(_cambers(card, free.indicators.pose.config).values()) > limit + 0.05  # the default limit lets it roll
    strict = dataclasses.replace(card, wheels=tuple(dataclasses.replace(w, camber_limit_rad=limit)
                                                    for w in card.wheels))
    best = optimise3d(strict, terrain, "max")
    cambers = _cambers(strict, best.indicators.pose.config)
    assert max(cambers.values()) <= limit + VIOLATION_TOLERANCE
    assert {f"camber_{w}" for w in cambers} <= set(best.binding_constraints)
    assert best.value_J < free.value_J
