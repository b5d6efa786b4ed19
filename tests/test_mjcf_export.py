"""The exported MJCF is complete: joint limits, the gearmotor's torque-speed line, simulate's defaults and slope."""

from __future__ import annotations

import math
from pathlib import Path

import mujoco
import numpy as np
import pytest

from admissible_energy.dynamics.platform import Platform
from admissible_energy.dynamics.simulation.climb import simulate_climb
from admissible_energy.dynamics.simulation.drive import SpeedController
from admissible_energy.dynamics.simulation.impact_check import slope_foot_x
from admissible_energy.dynamics.simulation.mjcf import Scene, mjcf_text
from admissible_energy.dynamics.simulation.parameters import drive_envelope, load_parameters, tyre_changes
from admissible_energy.dynamics.simulation.robot import WHEELS

NEUTRAL = (45.0, 45.0, -45.0, -45.0)


def _export(run_cli, path: Path, *options: str) -> tuple[mujoco.MjModel, str]:
    run = run_cli(["mjcf", "--output", str(path), "--angle", "30", *options])
    assert run.code == 0, run.err
    return mujoco.MjModel.from_xml_path(str(path)), path.read_text()


def _without_keyframe(text: str) -> str:
    return text[:text.index("  <keyframe>")] + "</mujoco>\n"


def test_hinges_carry_the_platform_s_joint_limits(run_cli, tmp_path: Path, platform: Platform) -> None:
    model, _ = _export(run_cli, tmp_path / "servo.xml", "--joints", "servo")
    names = {"rear_shoulder": "RS", "rear_elbow": "RE", "front_shoulder": "FS", "front_elbow": "FE"}
    hinges = 0
    for limb in ("rear", "front"):
        for side in ("left", "right"):
            for kind in ("shoulder", "elbow"):
                joint = model.joint(f"{limb}_{side}_{kind}")
                assert np.allclose(joint.range, platform.joint_limits_rad[names[f"{limb}_{kind}"]], atol=1e-12)
                # Bounds of the optimisation, stated but not enforced as stops (mjcf module docstring).
                assert model.jnt_limited[joint.id] == 0
                hinges += 1
    assert hinges == 8


def test_the_drive_is_the_gearmotor_s_torque_speed_line(run_cli, tmp_path: Path) -> None:
    params = load_parameters()
    tau_max, slope = drive_envelope(params)
    model, _ = _export(run_cli, tmp_path / "driven.xml", "--drive", "thesis")
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    for w in WHEELS:
        act = model.actuator(f"{w}_drive")
        assert model.actuator_ctrllimited[act.id] == 1
        assert np.allclose(act.ctrlrange, [-tau_max, tau_max], atol=1e-12) and tau_max > 0
    wheel = model.jnt_dofadr[model.joint("front_left_wheel").id]
    actuator = model.actuator("front_left_drive").id
    for rate, ctrl in ((0.0, 10.0), (-25.0, 10.0), (-25.0, -10.0), (30.0, 0.3 * tau_max)):
        data.qvel[:] = 0.0
        data.qvel[wheel] = rate
        data.ctrl[:] = 0.0
        data.ctrl[actuator] = ctrl
        mujoco.mj_forward(model, data)
        # Beyond the supply fraction the command is clamped; the back-EMF slope then bends the line.
        expected = max(-tau_max, min(tau_max, ctrl)) - slope * rate
        assert data.qfrc_actuator[wheel] == pytest.approx(expected, abs=1e-12)
    # The free speed at full supply: the line reaches zero torque there (12 V, stall torque / slope).
    free = params["drive.stall_torque_N_m"] / slope
    assert free == pytest.approx(params["drive.free_speed_rad_s"], rel=1e-12)


def test_the_controller_s_torque_is_the_actuator_s(run_cli, tmp_path: Path) -> None:
    params = load_parameters()
    model, _ = _export(run_cli, tmp_path / "driven.xml", "--drive", "thesis")
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    dofs = [model.jnt_dofadr[model.joint(f"{w}_wheel").id] for w in WHEELS]
    acts = [model.actuator(f"{w}_drive").id for w in WHEELS]
    data.qvel[dofs] = [-3.0, -3.0, -30.0, -30.0]
    data.ctrl[acts] = SpeedController(params, 4).voltage(0.0, data.qvel[dofs], 5e-4)
    mujoco.mj_forward(model, data)
    assert np.allclose(data.qfrc_actuator[dofs], SpeedController(params, 4).torque(0.0, data.qvel[dofs], 5e-4),
                       atol=1e-12)


def test_mjcf_defaults_are_simulate_s(run_cli, tmp_path: Path, platform: Platform) -> None:
    params = load_parameters()
    _, text = _export(run_cli, tmp_path / "default.xml")
    q = tuple(math.radians(v) for v in NEUTRAL)
    angle = math.radians(30.0)
    scene = Scene(q, angle, slope_foot_x(platform, q, angle) + params["protocol.coast_gap_m"], "rigid", "coast")
    assert _without_keyframe(text) == mjcf_text(platform, params, scene)


def test_the_exported_model_is_the_one_simulate_runs(run_cli, tmp_path: Path, platform: Platform) -> None:
    params = load_parameters()
    params = params.replace(**{n.replace(".", "__"): v for n, v in tyre_changes(params)})
    q = [math.radians(v) for v in NEUTRAL]
    result = simulate_climb(platform, params, q, math.radians(30.0), None, "thesis", "servo", keep_recording=False)
    model, text = _export(run_cli, tmp_path / "thesis.xml", "--joints", "servo", "--drive", "thesis",
                          "--contact", "tyre")
    assert _without_keyframe(text) == mjcf_text(platform, params, result.scene())
    # The slope where simulate put it: drive.start_distance_m ahead of the front wheels, not the coasting gap.
    slope = model.geom("slope")
    assert slope.pos[0] == pytest.approx(result.slope_foot_x_m, abs=1e-12)
    assert result.slope_foot_x_m - slope_foot_x(platform, q, math.radians(30.0)) == pytest.approx(
        params["drive.start_distance_m"], abs=1e-12)
    assert model.geom_solref[slope.id][0] == pytest.approx(params["tyre.time_constant_s"])


def test_the_link_capsules_are_the_platform_s(platform: Platform) -> None:
    """Every link capsule has the platform's link radius, the one the optimiser keeps clear,
    and follows it when the platform's changes."""
    params = load_parameters()
    for radius in (platform.link_radius_m, 0.02):
        model = mujoco.MjModel.from_xml_string(mjcf_text(platform.replace(link_radius_m=radius), params,
                                                         Scene(tuple(math.radians(a) for a in NEUTRAL), 0.5)))
        capsules = [model.geom(i) for i in range(model.ngeom) if model.geom(i).name.endswith("_capsule")]
        assert len(capsules) == 8
        assert all(g.size[0] == pytest.approx(radius, abs=1e-12) for g in capsules)


def test_the_simulation_parameters_refuse_a_link_radius() -> None:
    """The links' radius is the platform's: a simulation file stating one is refused, naming the field."""
    from admissible_energy.dynamics.errors import InputError
    from admissible_energy.dynamics.simulation.parameters import default_parameters_path, parse_parameters

    text = default_parameters_path().read_text().replace(
        "[geometry]\n", '[geometry]\nlink_radius_m = { value = 0.012, provenance = "estimated", source = "x" }\n')
    with pytest.raises(InputError, match="platform.link_radius_m gives it"):
        parse_parameters(text)
