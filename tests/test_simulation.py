"""Simulated climbs against closed forms and against the impact model.

- Free rolling on flat ground keeps its energy (nothing does work on a rolling robot).
- The energy bookkeeping closes: with the drive on, the change of T + U equals the
  actuators' work plus the constraint forces' work, to 1 % of the energy before impact;
  flipping the sign of any work term breaks it.
- Coasting with rigid joints, the energy just after impact is T_a of the same state
  within 2 %, the height gain never exceeds T_a, and the contacts that open are the
  impact model's inactive ones (away from the transition angle).
- The event detection finds the instant of impact and the end of compression where the
  physics puts them: the slope force starts at impact, the front wheels' normal velocity
  into the slope is zero at the end of compression.
- A diverging simulation stops with a :class:`SimulationError`; bad input is an
  :class:`InputError`.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from admissible_energy.dynamics.errors import InputError, PoseError, SimulationError
from admissible_energy.dynamics.model import model_functions
from admissible_energy.dynamics.platform import Platform
from admissible_energy.dynamics.simulation import events
from admissible_energy.dynamics.simulation.climb import _settled, simulate_climb
from admissible_energy.dynamics.simulation.energy import energy_book
from admissible_energy.dynamics.simulation.mjcf import Scene
from admissible_energy.dynamics.simulation.parameters import load_parameters
from admissible_energy.dynamics.simulation.robot import WHEELS, build_robot
from admissible_energy.dynamics.simulation.stepper import run

NEUTRAL = np.radians([45.0, 45.0, -45.0, -45.0])
SPEED = 1.13
#: Impact-check cases: configuration (deg) and slope (deg), away from the rear wheel's transition angle.
CASES = [
    ((45.0, 45.0, -45.0, -45.0), 15.0),
    ((45.0, 45.0, -45.0, -45.0), 45.0),
    ((85.0, 70.0, -16.0, 7.7), 25.0),
    ((20.5, 72.0, -72.0, -62.0), 35.0),
    ((60.0, 30.0, -40.0, -20.0), 55.0),
]


@pytest.fixture(scope="module")
def params():
    return load_parameters()


@pytest.fixture(scope="module")
def thesis_climb(platform: Platform, params):
    """The thesis protocol (drive on) on a 30-degree slope, rigid joints, time series kept."""
    return simulate_climb(platform, params, NEUTRAL, math.radians(30.0), drive="thesis")


@pytest.fixture(scope="module")
def coast_climbs(platform: Platform, params):
    return [simulate_climb(platform, params, np.radians(q), math.radians(a), SPEED) for q, a in CASES]


@pytest.mark.parametrize("joints", ["rigid", "servo"])
def test_free_rolling_on_flat_ground_keeps_its_energy(platform: Platform, params, joints: str) -> None:
    robot = build_robot(platform, params, Scene(tuple(NEUTRAL), 0.5, 100.0, joints))
    data = _settled(robot, NEUTRAL)
    _, _, v1, _, _, _ = model_functions(True).impact_numeric(NEUTRAL, platform.vector(), 0.5, SPEED)
    data.qvel[:] = robot.qvel(np.array(v1))
    rec = run(robot, data, 2000, None)
    energy = rec.kinetic + rec.potential
    drift = np.max(np.abs(energy - energy[0])) / energy[0]
    # Rigid: exact rolling. Servo: the joints ring down from the imposed velocity (a few mJ).
    assert drift < (1e-9 if joints == "rigid" else 2e-3)
    assert abs(rec.qvel[-1, 0] - SPEED) < 1e-3
    assert np.max(np.abs(energy_book(robot, rec).closure)) < 1e-6 * energy[0]


def test_energy_bookkeeping_closes_with_the_drive_on(thesis_climb) -> None:
    assert thesis_climb.W_f_run_J > 5.0 * thesis_climb.T_before_J  # the drive did most of the work
    assert thesis_climb.energy_closure_J < 0.01 * thesis_climb.T_before_J


def test_bookkeeping_sees_a_sign_error(platform: Platform, params, thesis_climb) -> None:
    robot = build_robot(platform, params, Scene(tuple(NEUTRAL), math.radians(30.0), 1.0, "rigid", "thesis"))
    book = energy_book(robot, thesis_climb.recording)
    change = book.mechanical - book.mechanical[0]
    for wrong in (change - (-book.drive + book.constraint), change - (book.drive - book.constraint)):
        assert np.max(np.abs(wrong)) > 0.5 * thesis_climb.T_before_J


def test_coasting_energy_after_impact_is_t_a(coast_climbs) -> None:
    for climb in coast_climbs:
        assert climb.status == "ok"
        assert abs(climb.E_after_J - climb.Ta_J) < 0.02 * climb.Ta_J, climb.q_deg
        assert abs(climb.T_before_J - climb.prediction.T_J) < 1e-6 * climb.T_before_J


def test_height_gain_never_exceeds_t_a(coast_climbs) -> None:
    for climb in coast_climbs:
        assert climb.U_g_J <= climb.Ta_J + 0.005 * climb.T_before_J
        assert climb.U_g_J > 0.8 * climb.Ta_J  # and the energy kept is what carries it up


def test_contacts_open_where_the_impact_model_says(coast_climbs) -> None:
    for climb in coast_climbs:
        opened = {name.split("_")[0] + "_ground" for name in climb.contacts_separated}
        assert opened == set(climb.prediction.separated()), (climb.q_deg, climb.angle_deg)


def test_impact_and_compression_end_are_found_where_the_physics_puts_them(platform: Platform, params) -> None:
    angle = math.radians(35.0)
    climb = simulate_climb(platform, params, NEUTRAL, angle, SPEED)
    rec = climb.recording
    k0 = int(round(climb.t_impact_s / rec.dt))
    kce = int(round(climb.t_compression_end_s / rec.dt))
    robot = build_robot(platform, params, Scene(tuple(NEUTRAL), angle, 1.0))
    forces = events.normal_forces(robot, rec)
    front = [i for i, w in enumerate(WHEELS) if w.startswith("front")]
    assert forces[:k0, front, 1].max() == 0.0 < forces[k0, front, 1].min()
    # The front wheels first touch the slope after rolling the 2 mm gap at the approach speed.
    assert abs(climb.t_impact_s - params["protocol.coast_gap_m"] / SPEED) < 2 * rec.dt
    normal = np.array([-math.sin(angle), math.cos(angle)])
    centre_velocity = np.gradient(rec.wheels[:, front, :][:, :, [0, 2]].mean(axis=1), rec.dt, axis=0) @ normal
    approach = SPEED * math.sin(angle)
    assert centre_velocity[k0] < -0.5 * approach
    assert abs(centre_velocity[kce]) < 0.25 * approach
    assert 0 < kce - k0 <= events.COMPRESSION_WINDOW * params["contact.time_constant_s"] / rec.dt


def test_compression_end_is_the_deepest_point() -> None:
    penetration = np.array([0.0, 0.1, 0.3, 0.4, 0.35, 0.2, 0.1, 0.5])
    assert events.compression_end_index(penetration, 1, 5) == 3
    assert events.compression_end_index(penetration, 1, 10) == 7


def test_a_diverging_simulation_stops_with_an_error(platform: Platform, params) -> None:
    stiff = params.replace(servo__shoulder_stiffness_N_m_rad=1e6, servo__elbow_stiffness_N_m_rad=1e6,
                           servo__gear_friction_fraction=0.0, servo__shoulder_rotor_inertia_kg_m2=0.0,
                           servo__elbow_rotor_inertia_kg_m2=0.0, servo__shoulder_torque_N_m=1e4,
                           servo__elbow_torque_N_m=1e4)
    with pytest.raises(SimulationError, match="diverged"):
        simulate_climb(platform, stiff, NEUTRAL, math.radians(30.0), SPEED, joints="servo")


@pytest.mark.parametrize("change, message", [
    ({"drive": "turbo"}, "drive is 'turbo'"),
    ({"joints": "springs"}, "joints is 'springs'"),
    ({"slope_friction": -0.1}, "slope friction"),
    ({"angle_rad": 0.0}, "obstacle angle"),
    ({"speed_m_s": -1.0}, "speed"),
])
def test_bad_input_is_an_input_error(platform: Platform, params, change: dict, message: str) -> None:
    kwargs = {"q_rad": NEUTRAL, "angle_rad": 0.5, "speed_m_s": SPEED, **change}
    with pytest.raises(InputError, match=message):
        simulate_climb(platform, params, **kwargs)


def test_a_configuration_in_the_terrain_is_a_pose_error(platform: Platform, params) -> None:
    # Both limbs point backwards: the body's nose is inside the slope when the wheels touch it
    # (beyond the built-in platform's joint limits, so on limits of a full turn).
    full_turn = platform.replace(joint_limits_rad={j: (-math.pi, math.pi) for j in ("RE", "RS", "FS", "FE")})
    with pytest.raises(PoseError, match="body_box .* into the terrain"):
        simulate_climb(full_turn, params, np.radians([0.0, 0.0, -180.0, 0.0]), 0.5, SPEED)
