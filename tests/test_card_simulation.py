"""MuJoCo models of robot cards against the 3-D model, and their simulated impacts against T_a.

- The MJCF of a card is the modelled robot: MuJoCo's joint-space mass matrix and centre of
  mass at the contact pose, mapped to the 3-D model's velocities, equal the symbolic
  model's, on every shipped robot at random configurations and design parameters; locked
  joints are welded (no MuJoCo coordinate) with rigid joints and servo-held otherwise.
- Impact check: coasting, rigid joints, a stiff frictionless contact (the impact model's
  normal impulses): the energy just after impact is T_a within 2 %, on a few cases per
  shipped robot by default and on at least 95 % of at least 100 per robot under ``slow``.
- A coupled joint keeps its ratio through a climb; a one-sided slope meets the wheels over
  its side only; the bookkeeping closes.
- Where a card's simulation parameters come from, and their schema.
"""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import mujoco
import numpy as np
import pytest

from admissible_energy.dynamics.errors import InputError, PoseError
from admissible_energy.dynamics.robot.card import card_path, load_card
from admissible_energy.dynamics.robot.indicators3d import contact_pose
from admissible_energy.dynamics.robot.terrain import Terrain
from admissible_energy.dynamics.simulation.card_climb import normal_forces, simulate_card_climb
from admissible_energy.dynamics.simulation.card_mjcf import CardScene, card_mjcf_text
from admissible_energy.dynamics.simulation.card_robot import build_card_robot
from admissible_energy.dynamics.simulation.parameters import (card_parameters_path, load_card_parameters,
                                                               load_parameters, parse_parameters, servo_of, to_toml)
from admissible_energy.studies.validation.robots import (MAX_DRAWS, _drawn_case, configurations, grid_of,
                                                        shipped_robots)

ROBOTS = shipped_robots()
SEED = 20250611
FRICTIONLESS = {"contact__friction": 0.0}


@pytest.fixture(scope="module")
def cards() -> dict:
    return {name: load_card(name) for name in ROBOTS}


@pytest.fixture(scope="module")
def params() -> dict:
    return {name: load_card_parameters(card_path(name)) for name in ROBOTS}


def _random_cases(card, n: int, seed: int) -> list[tuple[dict, np.ndarray, Terrain]]:
    """Random joint values within the limits and design parameters within +-20 %, with a contact pose."""
    rng = np.random.default_rng(seed)
    cases = []
    while len(cases) < n:
        joints = {j: float(rng.uniform(*card.joints[j].limits_rad)) for j in card.given}
        p = card.parameter_vector() * rng.uniform(0.8, 1.2, len(card.parameters))
        terrain = Terrain(math.radians(rng.uniform(10.0, 60.0)), math.radians(rng.uniform(-40.0, 40.0)))
        try:
            contact_pose(card, terrain, joints, p)
        except (InputError, PoseError):
            continue
        cases.append((joints, p, terrain))
    return cases


@pytest.mark.parametrize("robot", ROBOTS)
@pytest.mark.parametrize("joint_model", ["free", "rigid"])
def test_mujoco_mass_matrix_and_com_are_the_3d_model_s(cards: dict, params: dict, robot: str,
                                                      joint_model: str) -> None:
    card = cards[robot]
    for joints, p, terrain in _random_cases(card, 4, SEED):
        pose, data = contact_pose(card, terrain, joints, p)
        scene = CardScene(tuple(pose.config), terrain, pose.slope_offset_m, joint_model, tuple(p))
        sim = build_card_robot(card, params[robot], scene)
        state = mujoco.MjData(sim.model)
        state.qpos[:] = sim.qpos(pose.config)
        mujoco.mj_forward(sim.model, state)
        M = np.zeros((sim.model.nv, sim.model.nv))
        mujoco.mj_fullM(sim.model, state, M)
        S = sim.velocity_map(pose.config)
        kept = np.flatnonzero(np.abs(S).sum(axis=0) > 0.0)
        mapped = (S.T @ M @ S)[np.ix_(kept, kept)]
        assert np.max(np.abs(mapped - data.M[np.ix_(kept, kept)])) < 1e-12 * np.max(np.abs(data.M))
        assert np.max(np.abs(state.subtree_com[1] - data.com)) < 1e-12
        assert abs(sim.model.body_mass.sum() - data.total_mass_kg) < 1e-12 * data.total_mass_kg
        # Rigid joints weld every locked joint (and its coupled followers): only the rest move.
        moving = {n for n, j in card.joints.items()
                  if joint_model == "free" or (card.joints[j.leader].role if j.role == "coupled" else j.role) != "locked"}
        assert set(sim.joints) == moving
        assert sim.model.nv == 6 + len(moving)


def test_random_trees_with_every_joint_kind_are_the_3d_model_s_in_mujoco(tmp_path: Path) -> None:
    """Revolute, continuous, prismatic and fixed joints at random axes, full inertia tensors in
    rotated frames, a coupled pair, wheels off their link origins: MuJoCo's mass matrix, COM,
    wheel centres and axes equal Pinocchio's at random configurations and design parameters."""
    from random_robots import random_robot

    from admissible_energy.dynamics.robot.reference3d import RobotReference
    from admissible_energy.dynamics.robot.tree import layout

    rng = np.random.default_rng(SEED)
    estimates = load_card_parameters("rocker_bogie")
    for k in range(3):
        folder = tmp_path / f"tree{k}"
        folder.mkdir()
        card = load_card(random_robot(rng, folder, n_joints=6 + k, n_wheels=2 + k))
        assert {j.kind for j in card.urdf.joints.values()} >= {"revolute", "continuous", "prismatic", "fixed"}
        for _ in range(3):
            n = layout(card).n
            config = np.concatenate([rng.uniform(-1, 1, 3), rng.uniform(-1.0, 1.0, 3), rng.uniform(-1.5, 1.5, n)])
            # An inertia moment scaled alone may break the triangle inequality, which MuJoCo refuses.
            scale = [1.0 if any(".inertia." in a for a, _ in par.targets) else rng.uniform(0.7, 1.3)
                     for par in card.parameters]
            p = card.parameter_vector() * np.array(scale)
            ref = RobotReference(card, p)
            sim = build_card_robot(card, estimates, CardScene(tuple(config), Terrain(0.5), 1.0, "free", tuple(p)))
            state = mujoco.MjData(sim.model)
            state.qpos[:] = sim.qpos(config)
            mujoco.mj_forward(sim.model, state)
            M = np.zeros((sim.model.nv, sim.model.nv))
            mujoco.mj_fullM(sim.model, state, M)
            S = sim.velocity_map(config)
            expected = ref.mass_matrix(config)
            assert np.max(np.abs(S.T @ M @ S - expected)) < 1e-12 * np.max(np.abs(expected))
            assert np.max(np.abs(state.subtree_com[1] - ref.com(config)[0])) < 1e-12
            for wheel in card.wheels:
                geom = sim.wheel_geom(wheel.name)
                assert np.allclose(state.geom_xpos[geom], ref.wheel_centre(config, wheel), atol=1e-12)
                assert np.allclose(state.geom_xmat[geom].reshape(3, 3)[:, 2], ref.wheel_axis(config, wheel),
                                   atol=1e-12)


def test_servo_joints_are_actuated_towards_the_configuration(cards: dict, params: dict) -> None:
    card = cards["thesis_platform"]
    terrain = Terrain(math.radians(30.0))
    pose, _ = contact_pose(card, terrain)
    sim = build_card_robot(card, params["thesis_platform"], CardScene(tuple(pose.config), terrain, 1.0, "servo"))
    locked = [n for n, j in card.joints.items() if j.role == "locked"]
    assert sim.model.nu == len(locked)
    targets = dict(zip((sim.model.actuator(int(a)).name.removeprefix("servo_") for a in sim.servo_actuators),
                       sim.servo_targets))
    assert targets == pytest.approx({n: v for n, v in pose.joints.items() if n in locked}, abs=1e-15)
    elbow = servo_of(params["thesis_platform"], "rear_left_elbow")
    assert elbow.torque == params["thesis_platform"]["servo.elbow_torque_N_m"]
    assert servo_of(params["thesis_platform"], "differential_left").torque == \
        params["thesis_platform"]["servo.shoulder_torque_N_m"]
    assert servo_of(params["rocker_bogie"], "front_left_knee").stiffness == params["rocker_bogie"][
        "servo.stiffness_N_m_rad"]


#: Impact-check cases of the default suite: (angle, yaw) in degrees, default configuration.
QUICK_CASES = ((30.0, 0.0), (45.0, 20.0), (20.0, -35.0))
#: A balanced robot's: the shallow slopes it meets wheel first (its ankles reach beyond its tyres).
BALANCED_QUICK_CASES = ((10.0, 0.0), (15.0, 10.0), (12.5, -20.0))


@pytest.mark.parametrize("robot", ROBOTS)
def test_energy_after_impact_is_t_a(cards: dict, params: dict, robot: str) -> None:
    frictionless = params[robot].replace(**FRICTIONLESS)
    for angle, yaw in BALANCED_QUICK_CASES if cards[robot].balanced else QUICK_CASES:
        result = simulate_card_climb(cards[robot], frictionless, Terrain(math.radians(angle), math.radians(yaw)),
                                     until="impact", keep_recording=False)
        assert abs(result.error) < 0.02, (robot, angle, yaw, result.error)
        assert abs(result.T_before_J - result.prediction.T_J) < 1e-3 * result.T_before_J
        assert set(result.slope_wheels) == set(result.prediction.touching)
        assert result.other_contacts == ()


@pytest.mark.slow
@pytest.mark.parametrize("robot", ROBOTS)
def test_energy_after_impact_is_t_a_on_at_least_95_percent_of_100_cases(cards: dict, params: dict,
                                                                        robot: str) -> None:
    """The study's full grid of the robot (a balanced one's shallower), a case whose set-up
    fails drawn again (:func:`studies.validation.robots._drawn_case`)."""
    card = cards[robot]
    frictionless = params[robot].replace(**FRICTIONLESS)
    n, angles, yaws = grid_of(card, "full")
    errors = []
    for c, joints in enumerate(configurations(card, n, SEED)):
        for a, angle in enumerate(angles):
            for y, yaw in enumerate(yaws):
                row = _drawn_case(card, frictionless, joints, angle, yaw, np.random.default_rng([SEED, c, a, y]))
                assert row["outcome"] != "failed", row
                if row["outcome"] == "ok":
                    errors.append(row["error"])
    errors = np.abs(errors)
    assert len(errors) >= 100
    assert np.mean(errors <= 0.02) >= 0.95, np.sort(errors)[-10:]


def test_a_coupled_joint_keeps_its_ratio_and_the_books_close(cards: dict, params: dict) -> None:
    """The rover's rockers are one passive joint and its mirror (ratio -1): climbing a yawed
    slope turns them, the right always minus the left."""
    card = cards["rocker_bogie"]
    result = simulate_card_climb(card, params["rocker_bogie"], Terrain(math.radians(30.0), math.radians(25.0)))
    rec = result.recording
    sim = build_card_robot(card, params["rocker_bogie"], result.scene)
    left, right = (rec.qpos[:, sim.joints[n][0]] for n in ("rocker_left", "rocker_right"))
    assert np.max(np.abs(left)) > 0.01
    assert np.max(np.abs(right + left)) < 1e-3 * np.max(np.abs(left))
    assert result.status == "ok" and result.height_gain_m > 0.0
    assert result.energy_closure_J < 0.01 * result.T_before_J
    assert result.U_g_J <= result.Ta_J


def test_a_one_sided_slope_meets_the_wheels_over_its_side_only(cards: dict, params: dict) -> None:
    card = cards["thesis_platform"]
    result = simulate_card_climb(card, params["thesis_platform"], Terrain(math.radians(30.0), 0.0, "left"))
    sim = build_card_robot(card, params["thesis_platform"], result.scene)
    forces = normal_forces(sim, result.recording)[:, :, 1]
    distance = result.recording.sensordata[:, sim.distance_index]
    for i, wheel in enumerate(sim.wheel_names):
        if wheel.endswith("right"):
            assert forces[:, i].max() == 0.0
    front_right = sim.wheel_names.index("front_right")
    # The right front wheel runs on under the slope's plane, which is not there for it.
    assert distance[:, front_right].min() < -0.01
    assert forces[:, sim.wheel_names.index("front_left")].max() > 0.0


def test_the_mjcf_describes_the_scene(cards: dict, params: dict) -> None:
    card = cards["rocker_bogie"]
    terrain = Terrain(math.radians(30.0), math.radians(10.0), "right")
    pose, _ = contact_pose(card, terrain)
    text = card_mjcf_text(card, params["rocker_bogie"], CardScene(tuple(pose.config), terrain, 0.1, "rigid"))
    model = mujoco.MjModel.from_xml_string(text)
    slope = model.geom("slope")
    assert np.allclose(model.geom_pos[slope.id], 0.1 * terrain.normal)
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, model.geom_quat[slope.id])
    assert np.allclose(R.reshape(3, 3)[:, 2], terrain.normal)
    # Only the right side's geoms carry the one-sided slope's collision bit.
    for wheel in card.wheels:
        bits = int(model.geom_contype[model.geom(f"wheel_{wheel.name}").id])
        assert bool(bits & int(model.geom_conaffinity[slope.id])) == wheel.name.endswith("right")
    assert model.neq == 1 and model.eq_data[0][1] == pytest.approx(-1.0)
    with pytest.raises(InputError, match="joints is 'springs'"):
        card_mjcf_text(card, params["rocker_bogie"], CardScene(tuple(pose.config), terrain, 0.1, "springs"))
    with pytest.raises(InputError, match="slope friction is -1"):
        card_mjcf_text(card, params["rocker_bogie"], CardScene(tuple(pose.config), terrain, 0.1, slope_friction=-1.0))


def test_a_part_in_the_terrain_is_a_pose_error(cards: dict, params: dict) -> None:
    """Shoulders turned up past the limits put the thesis platform's body corners on the ground."""
    joints = {"RS": math.radians(-80.0), "FS": math.radians(80.0), "RE": math.radians(90.0),
              "FE": math.radians(-90.0)}
    with pytest.raises(PoseError, match="into the terrain"):
        simulate_card_climb(cards["thesis_platform"], params["thesis_platform"], Terrain(math.radians(30.0)), joints)


def test_where_a_card_s_simulation_parameters_come_from(tmp_path: Path) -> None:
    assert card_parameters_path(card_path("thesis_platform")).name == "thesis_simulation.toml"
    assert load_card_parameters(card_path("thesis_platform")).schema == "platform"
    estimates = load_card_parameters(card_path("rocker_bogie"))
    assert card_parameters_path(card_path("rocker_bogie")).name == "simulation_estimates.toml"
    assert estimates.schema == "card"
    assert {q.provenance for q in estimates.quantities.values()} == {"estimated"}
    # A card's own simulation.toml beside it takes precedence.
    folder = tmp_path / "rover"
    shutil.copytree(card_path("rocker_bogie").parent, folder)
    (folder / "simulation.toml").write_text(to_toml(estimates.replace(contact__friction=0.5)))
    assert load_card_parameters(folder / "card.toml")["contact.friction"] == 0.5
    assert parse_parameters(to_toml(estimates), schema="card") == estimates
    # --sim-params of the other schema is told apart by its servo section.
    thesis_file = card_parameters_path(card_path("thesis_platform"))
    assert load_card_parameters(card_path("rocker_bogie"), thesis_file) == load_parameters(thesis_file)


@pytest.mark.parametrize("change, message", [
    (lambda t: t.replace("[servo]", "[servo]\ncolour = { value = 1.0, provenance = \"estimated\", source = \"x\" }"),
     "simulation parameter servo.colour is not known"),
    (lambda t: "\n".join(line for line in t.splitlines() if not line.startswith("torque_N_m")),
     "simulation parameter 'servo.torque_N_m' is missing"),
    (lambda t: t.replace("value = 400.0", "value = -4.0"), "servo.stiffness_N_m_rad is -4; it must lie in"),
])
def test_a_bad_card_parameters_file_is_refused(tmp_path: Path, change, message: str) -> None:
    text = change(card_parameters_path(card_path("rocker_bogie")).read_text())
    with pytest.raises(InputError, match=message):
        parse_parameters(text, schema="any")


@pytest.mark.parametrize("robot", ["rocker_bogie", "thesis_platform"])
def test_a_coasting_climb_ends_past_its_top_not_when_its_energy_is_low(cards: dict, params: dict, robot: str) -> None:
    """Kinetic energy below 0.5 % of that at impact comes while the robot still rises
    (0.2-0.3 mm here): the climb goes on to its highest point, and U_g is measured there."""
    from admissible_energy.dynamics.simulation.stop import MIN_CLIMB_S, REST_FRACTION

    result = simulate_card_climb(cards[robot], params[robot], Terrain(math.radians(25.0), 0.0))
    rec = result.recording
    k0 = int(np.searchsorted(rec.t, result.t_impact_s))
    low = next(k for k in range(k0, len(rec))
               if rec.t[k] >= result.t_impact_s + MIN_CLIMB_S and rec.kinetic[k] < REST_FRACTION * rec.kinetic[k0])
    top = rec.com[k0:, 2].max()
    assert rec.com[k0 : low + 1, 2].max() < top - 1e-4
    mass = sum(link.mass for link in cards[robot].urdf.links.values())
    assert result.U_g_J == pytest.approx(mass * 9.81 * (top - rec.com[0, 2]), rel=1e-3)


def test_a_case_whose_set_up_fails_is_drawn_again(cards: dict, params: dict) -> None:
    """The impact check draws another configuration where the robot cannot take the set-up
    (Upkie's default has its ankle in a 30-degree slope) and counts the draws it rejected;
    a case that fits keeps its configuration."""
    card = cards["upkie"]
    frictionless = params["upkie"].replace(**FRICTIONLESS)
    fits = _drawn_case(card, frictionless, {}, 10.0, 0.0, np.random.default_rng(1))
    assert fits["outcome"] == "ok" and fits["rejected_draws"] == 0 and fits["joints_deg"] == "default"
    redrawn = _drawn_case(card, frictionless, {}, 30.0, 0.0, np.random.default_rng(1))
    assert redrawn["rejected_draws"] >= 1 and redrawn["joints_deg"] != "default"
    assert redrawn["outcome"] == "ok" or redrawn["rejected_draws"] == MAX_DRAWS
