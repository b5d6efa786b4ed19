"""The URDF export describes the same robot as the planar CasADi model.

Pinocchio builds the 3-D robot from the URDF text; restricted to left/right-symmetric
planar motion it must reproduce the planar model's mass matrix, wheel-centre positions
and Jacobians, total mass and centre of mass, at random configurations of random
platforms (link lengths, COM positions along the links, body COM offset).

Planar poses map to Pinocchio configurations, and planar velocities to Pinocchio
velocities (the map ``S``, nv x 9), as :mod:`dynamics.reference` defines: the free flyer
turned by pitch about -y, left and right joints both at the planar joint angle and rate.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from pathlib import Path

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest

from admissible_energy.dynamics.model import kinematics, mass_matrix, vehicle_com
from admissible_energy.dynamics.platform import JOINTS, LIMBS, PARAMETER_NAMES, Platform, load_platform
from admissible_energy.dynamics.planar_slots import SIDES
from admissible_energy.dynamics.reference import PinocchioReference
from admissible_energy.dynamics.urdf import urdf_text

from conftest import random_links_and_com

SEED = 20240917
N_CASES = 24
RTOL = 1e-9


@dataclasses.dataclass(frozen=True)
class Case:
    """A platform and planar coordinates ``g`` (9,) to compare the two models at."""

    platform: Platform
    g: np.ndarray


@dataclasses.dataclass(frozen=True)
class PlanarValues:
    """Planar model quantities at one configuration, as numpy arrays."""

    mass_matrix: np.ndarray
    wheel_position: dict[str, np.ndarray]
    wheel_jacobian: dict[str, np.ndarray]
    com: np.ndarray


@dataclasses.dataclass(frozen=True)
class Robot:
    """Pinocchio reference of the URDF export, and model data of its own at configuration ``q``."""

    reference: PinocchioReference
    model: pin.Model
    data: pin.Data
    q: np.ndarray
    S: np.ndarray


def _random_platform(rng: np.random.Generator, base: Platform) -> Platform:
    """Base platform with random link lengths (COMs scaled along) and body COM offset."""
    return base.replace(**random_links_and_com(rng, base))


def _random_coordinates(rng: np.random.Generator, platform: Platform) -> np.ndarray:
    """Random g: base position and pitch, joint angles within limits, wheel spins."""
    joints = [rng.uniform(*platform.joint_limits_rad[j]) for j in JOINTS]
    x, z = rng.uniform(-1.0, 1.0, 2)
    pitch = rng.uniform(-math.pi, math.pi)
    spins = rng.uniform(-math.pi, math.pi, 2)
    return np.array([x, z, pitch, *joints, *spins])


def _cases() -> list[Case]:
    rng = np.random.default_rng(SEED)
    base = load_platform()
    cases = []
    for _ in range(N_CASES):
        platform = _random_platform(rng, base)
        cases.append(Case(platform, _random_coordinates(rng, platform)))
    return cases


CASES = _cases()


@functools.lru_cache(maxsize=1)
def _planar_function() -> ca.Function:
    """Planar model as one numeric function of (g, p)."""
    g = ca.SX.sym("g", 9)
    p = ca.SX.sym("p", len(PARAMETER_NAMES))
    pts = kinematics(g, p).points
    outputs = [mass_matrix(g, p), vehicle_com(g, p)]
    for limb in LIMBS:
        outputs += [pts[f"{limb}_wheel"], ca.jacobian(pts[f"{limb}_wheel"], g)]
    return ca.Function("planar", [g, p], outputs)


def _planar_values(case: Case) -> PlanarValues:
    M, com, rear, J_rear, front, J_front = (
        np.array(v, dtype=float) for v in _planar_function()(case.g, case.platform.vector())
    )
    return PlanarValues(
        mass_matrix=M,
        wheel_position={"rear": rear.ravel(), "front": front.ravel()},
        wheel_jacobian={"rear": J_rear, "front": J_front},
        com=com.ravel(),
    )


@functools.lru_cache(maxsize=N_CASES)
def _robot(index: int) -> Robot:
    case = CASES[index]
    reference = PinocchioReference(case.platform)
    model = reference.model
    data = model.createData()
    q = reference.configuration(case.g)
    pin.forwardKinematics(model, data, q)
    pin.updateFramePlacements(model, data)
    return Robot(reference, model, data, q, reference.symmetric_motion(case.g[2]))


def _wheel_frame(model: pin.Model, limb: str, side: str) -> int:
    return model.getFrameId(f"{limb}_{side}_wheel_link", pin.FrameType.BODY)


def relative_error(actual: np.ndarray, expected: np.ndarray) -> float:
    """Norm of the difference over the norm of the expected value."""
    return float(np.linalg.norm(actual - expected) / np.linalg.norm(expected))


def test_dimensions() -> None:
    """Free flyer (7, 6), eight revolute joints and four continuous wheel joints."""
    model = _robot(0).model
    assert (model.nq, model.nv) == (7 + 8 + 4 * 2, 6 + 8 + 4)
    assert all(model.existFrame(f"{limb}_{side}_wheel_link") for limb in LIMBS for side in SIDES)


@pytest.mark.parametrize("index", range(N_CASES))
def test_mass_matrix(index: int) -> None:
    """S^T M_pin S equals the planar mass matrix."""
    robot, case = _robot(index), CASES[index]
    planar = _planar_values(case)
    assert relative_error(robot.reference.mass_matrix(case.g), planar.mass_matrix) < RTOL


@pytest.mark.parametrize("index", range(N_CASES))
def test_wheel_centres(index: int) -> None:
    """Wheel centres and their x-z Jacobians (times S) equal the planar model's."""
    robot, case = _robot(index), CASES[index]
    planar = _planar_values(case)
    for limb in LIMBS:
        for side, sign in zip(SIDES, (1.0, -1.0)):
            frame = _wheel_frame(robot.model, limb, side)
            position = robot.data.oMf[frame].translation
            assert position[1] == pytest.approx(sign * case.platform.track_width_m / 2.0, abs=1e-12)
            assert relative_error(position[[0, 2]], planar.wheel_position[limb]) < RTOL
            J = pin.computeFrameJacobian(robot.model, robot.data, robot.q, frame, pin.LOCAL_WORLD_ALIGNED)
            assert relative_error(J[[0, 2]] @ robot.S, planar.wheel_jacobian[limb]) < RTOL
            assert np.abs(J[1] @ robot.S).max() < 1e-12
        J_planar = robot.reference.wheel_jacobians(case.g)[limb]
        assert relative_error(J_planar, planar.wheel_jacobian[limb]) < RTOL


@pytest.mark.parametrize("index", range(N_CASES))
def test_mass_and_centre_of_mass(index: int) -> None:
    """Total mass equals the lumped mass; the COM lies on the symmetry plane at the planar COM."""
    robot, case = _robot(index), CASES[index]
    total = pin.computeTotalMass(robot.model)
    assert total == pytest.approx(case.platform.lumped_mass_kg(), rel=1e-12)
    com = pin.centerOfMass(robot.model, robot.data, robot.q)
    assert abs(com[1]) < 1e-12
    assert relative_error(com[[0, 2]], _planar_values(case).com) < RTOL


def test_urdf_command_writes_the_text(tmp_path: Path, run_cli) -> None:
    """The written file holds the URDF text, replacing a stale one, keeping its mode, and
    no temporary file is left behind."""
    path = tmp_path / "robot.urdf"
    path.write_text("stale", encoding="utf-8")
    path.chmod(0o640)
    assert run_cli(["urdf", "--output", str(path)]).code == 0
    assert path.read_text(encoding="utf-8") == urdf_text(load_platform())
    assert [p.name for p in tmp_path.iterdir()] == ["robot.urdf"]
    assert path.stat().st_mode & 0o777 == 0o640
