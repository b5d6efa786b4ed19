"""The ``simulate`` and ``mjcf`` subcommands: output, files, animation, bad input, failed climbs
(diverged, unresolved, unfinished), output paths, ``MUJOCO_GL`` and where MuJoCo logs."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import mujoco
import numpy as np
import pytest
from PIL import Image

from admissible_energy.dynamics.simulation.climb import simulate_climb
from admissible_energy.dynamics.simulation.parameters import load_parameters, to_toml
from admissible_energy.dynamics.simulation.robot import build_robot
from admissible_energy.studies.animation import write_animation

from conftest import ROOT, admissible_command

REQUIRED_KEYS = {"T_before_J", "T_after_J", "Ta_J", "height_gain_m", "U_g_J", "W_f_J", "contacts_separated",
                 "impulses_Ns", "second_impacts", "wall_s"}


def test_json_summary_has_the_required_keys(run_cli) -> None:
    run = run_cli(["simulate", "--q", "45,45,-45,-45", "--angle", "35", "--speed", "1.13", "--json"])
    assert run.code == 0, run.err
    summary = json.loads(run.out)
    assert REQUIRED_KEYS <= set(summary)
    assert summary["drive"] == "coast" and summary["joints"] == "rigid"
    assert abs(summary["E_after_J"] - summary["Ta_J"]) < 0.02 * summary["Ta_J"]
    assert "rear_left_ground" in summary["contacts_separated"]  # 35 degrees: above the rear wheel's transition


def test_output_writes_series_summary_and_figure(run_cli, tmp_path: Path) -> None:
    run = run_cli(["simulate", "--q", "45,45,-45,-45", "--angle", "30", "--output", str(tmp_path)])
    assert run.code == 0, run.err
    lines = (tmp_path / "climb.csv").read_text().splitlines()
    header = lines[0].split(",")
    assert {"t_s", "com_z_m", "T_J", "U_J", "N_front_left_slope_N", "closure_J"} <= set(header)
    summary = json.loads((tmp_path / "climb.json").read_text())
    assert len(lines) - 1 == summary["steps"]
    assert Image.open(tmp_path / "climb.png").size[0] > 500
    assert "T_a" in run.out and "wrote" in run.out


def test_matplotlib_animation_is_written_headless(platform, tmp_path: Path) -> None:
    params = load_parameters()
    result = simulate_climb(platform, params, np.radians([45.0, 45.0, -45.0, -45.0]), math.radians(40.0), 1.13)
    robot = build_robot(platform, params, result.scene())
    used = write_animation(robot, result, tmp_path / "climb.gif", renderer="matplotlib", max_frames=3)
    assert used == "matplotlib"
    image = Image.open(tmp_path / "climb.gif")
    assert image.n_frames == 3


@pytest.mark.parametrize("argv, message", [
    (["simulate", "--q", "45,45,-45", "--angle", "30"], "--q needs 4"),
    (["simulate", "--q", "45,45,-45,-45", "--angle", "95"], "--angle is 95"),
    (["simulate", "--q", "45,45,-45,-45", "--angle", "30", "--drive", "turbo"], "invalid choice"),
    (["simulate", "--q", "45,45,-45,-45", "--angle", "30", "--speed", "-1"], "--speed is -1"),
    (["simulate", "--q", "45,45,-45,-45", "--angle", "30", "--timestep", "1"], "--timestep is 1"),
    (["simulate", "--q", "45,45,-45,-45", "--angle", "30", "--animate", "x.avi"], "must end in .gif"),
    (["simulate", "--q", "0,0,-180,0", "--angle", "30"], "into the terrain"),
    (["mjcf", "--output", "/proc/no-such-folder/robot.xml"], "--output '/proc/no-such-folder' cannot be created"),
])
def test_bad_input_is_one_line_and_exit_2(run_cli, argv: list[str], message: str) -> None:
    run = run_cli(argv)
    assert run.code == 2
    assert message in run.err and run.err.count("\n") == 1 and "Traceback" not in run.err


def test_a_configuration_in_the_terrain_is_one_line_and_exit_2(run_cli, write_platform, builtin_doc) -> None:
    """Within the joint limits (here a full turn), a body in the terrain is refused."""
    from badinput import wide_limits

    path = write_platform(wide_limits()(builtin_doc))
    run = run_cli(["simulate", "--q", "0,0,-180,0", "--angle", "30", "--platform", str(path)])
    assert run.code == 2
    assert "into the terrain" in run.err and run.err.count("\n") == 1 and "Traceback" not in run.err


def test_diverged_simulation_exits_1(run_cli, tmp_path: Path) -> None:
    stiff = load_parameters().replace(servo__shoulder_stiffness_N_m_rad=1e6, servo__elbow_stiffness_N_m_rad=1e6,
                                      servo__gear_friction_fraction=0.0, servo__shoulder_rotor_inertia_kg_m2=0.0,
                                      servo__elbow_rotor_inertia_kg_m2=0.0, servo__shoulder_torque_N_m=1e4,
                                      servo__elbow_torque_N_m=1e4)
    path = tmp_path / "stiff.toml"
    path.write_text(to_toml(stiff))
    run = run_cli(["simulate", "--q", "45,45,-45,-45", "--angle", "30", "--joints", "servo", "--sim-params", str(path)])
    assert run.code == 1
    assert "diverged" in run.err and run.err.count("\n") == 1 and run.out == ""


def test_mjcf_loads_with_its_keyframe_on_the_ground(run_cli, tmp_path: Path) -> None:
    path = tmp_path / "robot.xml"
    run = run_cli(["mjcf", "--output", str(path), "--q", "85,70,-16,7.7", "--angle", "40", "--joints", "servo",
                   "--drive", "thesis"])
    assert run.code == 0, run.err
    model = mujoco.MjModel.from_xml_path(str(path))
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    mujoco.mj_forward(model, data)
    wheels = [model.body(f"{w}_wheel_link").id for w in ("rear_left", "front_right")]
    assert np.allclose(data.xpos[wheels, 2], 0.045, atol=1e-9)
    assert model.nu == 12  # 8 servos and 4 drives


# --- failed climbs, output paths and MuJoCo's environment -------------------------------------------------

SIMULATE = ["simulate", "--q", "45,45,-45,-45", "--angle", "30"]


def _one_line(run, code: int, *parts: str) -> None:
    """Exit ``code``, one error line holding ``parts``, no traceback."""
    assert "Traceback" not in run.out + run.err
    assert run.code == code, run.err
    assert run.err.startswith("admissible: error: ") and run.err.count("\n") == 1, run.err
    for part in parts:
        assert part in run.err, run.err


def test_an_unresolved_impact_is_a_failed_run_that_leaves_nothing(run_cli, tmp_path: Path) -> None:
    """A timestep as long as the contact puts impact and end of compression in one step:
    T_after would be T_before. It is a failed climb, and the folders made for its outputs go."""
    run = run_cli([*SIMULATE, "--speed", "3", "--timestep", "0.002", "--output", str(tmp_path / "new" / "climb")])
    _one_line(run, 1, "the impact is not resolved", "0 steps of 2 ms (at least 1 needed)",
              "kinetic energy did not change", "--timestep 0.0005", "integrator.timestep_s")
    assert run.out == "" and list(tmp_path.iterdir()) == []


def test_an_unresolved_impact_is_a_simulation_error(platform) -> None:
    from admissible_energy.dynamics.errors import SimulationError, UnresolvedError

    coarse = load_parameters().replace(integrator__timestep_s=0.002)
    with pytest.raises(UnresolvedError, match="0 steps of 2 ms") as info:
        simulate_climb(platform, coarse, np.radians([45.0, 45.0, -45.0, -45.0]), math.radians(30.0), 3.0)
    assert isinstance(info.value, SimulationError)


def _short_protocol(tmp_path: Path) -> Path:
    """Simulation parameters whose climbs run out of time 50 ms in, before their highest point."""
    path = tmp_path / "short.toml"
    path.write_text(to_toml(load_parameters().replace(protocol__max_time_s=0.05)))
    return path


def test_an_unfinished_climb_is_a_failed_run_that_keeps_what_it_measured(run_cli, tmp_path: Path) -> None:
    """Out of simulated time before the highest point: exit 1 with one line saying what was
    not reached and what to change; like a sweep's failed point, the results are still
    printed and written, marked unfinished."""
    params = _short_protocol(tmp_path)
    run = run_cli([*SIMULATE, "--sim-params", str(params), "--json"])
    _one_line(run, 1, "the climb had not passed its highest point after 0.05 s of simulated time",
              "give a longer protocol.max_time_s in a --sim-params file, or a lower --speed")
    assert json.loads(run.out)["status"] == "unfinished"
    text = run_cli([*SIMULATE, "--sim-params", str(params), "--output", str(tmp_path / "out")])
    _one_line(text, 1, "had not passed its highest point")
    assert "(unfinished)" in text.out and "wrote" in text.out
    assert json.loads((tmp_path / "out" / "climb.json").read_text())["status"] == "unfinished"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out", "short.toml"]


def test_every_destination_is_checked_before_the_simulation(monkeypatch: pytest.MonkeyPatch, run_cli,
                                                             tmp_path: Path) -> None:
    """An unwritable animation folder (one the permission bits call writable for a superuser)
    is refused before anything is simulated, and the --output folder made for it is removed."""
    import admissible_energy.dynamics.simulation.climb as climb

    def never(*args, **kwargs):
        raise AssertionError("simulated before the destinations were checked")

    monkeypatch.setattr(climb, "simulate_climb", never)
    out = tmp_path / "new" / "out"
    run = run_cli([*SIMULATE, "--output", str(out), "--animate", "/sys/climb.gif"])
    _one_line(run, 2, "--animate '/sys' is not writable")
    assert list(tmp_path.iterdir()) == []
    run = run_cli([*SIMULATE, "--output", ""])
    _one_line(run, 2, "--output is empty")
    run = run_cli([*SIMULATE, "--animate", ""])
    _one_line(run, 2, "--animate is empty ('' names nothing)")


def test_mjcf_creates_a_missing_folder_as_the_other_commands_do(run_cli, tmp_path: Path) -> None:
    path = tmp_path / "new" / "deeper" / "robot.xml"
    run = run_cli(["mjcf", "--output", str(path)])
    assert run.code == 0, run.err
    assert mujoco.MjModel.from_xml_path(str(path)).nu == 0  # simulate's defaults: rigid joints, coasting
    bad = run_cli(["mjcf", "--output", str(tmp_path / "other" / "robot.xml"), "--q", "90,100,-100,-90"])
    _one_line(bad, 2, "so the wheels do not overlap")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["new"]


def _command(argv: list[str], cwd: Path, **env: str) -> subprocess.CompletedProcess:
    return subprocess.run([*admissible_command(), *argv], capture_output=True, text=True, timeout=120, cwd=cwd,
                          env={**os.environ, **env})


@pytest.mark.parametrize("argv", [SIMULATE, ["mjcf", "--output", "robot.xml"], ["validate", "--grid", "tiny"]],
                         ids=["simulate", "mjcf", "validate"])
def test_an_unknown_mujoco_gl_is_one_line(argv: list[str], tmp_path: Path) -> None:
    """MuJoCo's own import would raise with a traceback; the variable is checked first."""
    done = _command(argv, tmp_path, MUJOCO_GL="nonsense")
    assert done.returncode == 2 and done.stdout == "" and "Traceback" not in done.stderr
    assert done.stderr.count("\n") == 1
    assert done.stderr.startswith("admissible: error: environment variable MUJOCO_GL is 'nonsense'; allowed: egl, ")
    assert "unset" in done.stderr
    assert list(tmp_path.iterdir()) == []


def test_an_animation_without_a_display_prints_nothing_on_stderr(tmp_path: Path) -> None:
    """MUJOCO_GL unset and no display: a headless backend is chosen (GLFW would print two
    warnings about the missing display), and the animation is written."""
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "DISPLAY", "WAYLAND_DISPLAY")}
    done = subprocess.run([*admissible_command(), *SIMULATE, "--animate", "climb.gif"], capture_output=True,
                          text=True, timeout=120, cwd=tmp_path, env=env)
    assert done.returncode == 0 and done.stderr == "", done.stderr
    assert "wrote climb.gif (" in done.stdout and (tmp_path / "climb.gif").stat().st_size > 0


@pytest.mark.parametrize(("environ", "chosen"), [
    ({}, True), ({"MUJOCO_GL": "glfw"}, False), ({"DISPLAY": ":0"}, False), ({"WAYLAND_DISPLAY": "wayland-0"}, False),
], ids=["headless", "chosen by the user", "X display", "Wayland display"])
def test_a_headless_backend_is_chosen_only_without_a_display_or_a_choice(environ: dict, chosen: bool) -> None:
    from admissible_energy.dynamics.simulation.engine import HEADLESS_GL, choose_headless_gl

    env = dict(environ)
    value = choose_headless_gl(env)
    if not sys.platform.startswith("linux") or not chosen:
        assert value is None and env == environ
    else:
        assert value in (*(name for name, _ in HEADLESS_GL), "disable") and env["MUJOCO_GL"] == value


_WARN = """
import multiprocessing
import admissible_energy.dynamics.simulation as simulation
import mujoco

def warn(array):
    model = mujoco.MjModel.from_xml_string('<mujoco><worldbody><body><freejoint/><geom size="0.1"/></body></worldbody></mujoco>')
    data = mujoco.MjData(model)
    getattr(data, array)[0] = float("nan")
    # Warnings outside any stepped run, with no handler of the toolkit's.
    mujoco.mj_checkPos(model, data) if array == "qpos" else mujoco.mj_checkVel(model, data)

if __name__ == "__main__":
    warn("qpos")
    worker = multiprocessing.get_context("fork").Process(target=warn, args=("qvel",))
    worker.start()
    worker.join()
    path = simulation.engine.log_path()
    text = path.read_text()
    print(path, "QPOS" in text, "QVEL" in text, worker.exitcode)
"""


def test_mujoco_logs_nowhere_in_the_working_folder_and_cleans_up(tmp_path: Path) -> None:
    """MuJoCo's warnings, a forked worker's too, go to a file of the process in the
    temporary folder, removed when it ends; nothing in the working folder, nothing printed."""
    script = tmp_path / "warn.py"
    script.write_text(_WARN)
    done = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert done.returncode == 0 and done.stderr == "", done.stderr
    path, parent_logged, worker_logged, worker_code = done.stdout.split()
    assert (parent_logged, worker_logged, worker_code) == ("True", "True", "0")
    assert Path(path).parent == Path(tempfile.gettempdir()) and not Path(path).exists()  # removed at the end
    assert [p.name for p in tmp_path.iterdir()] == ["warn.py"]


def test_no_log_file_is_tracked_at_the_repository_root() -> None:
    try:
        done = subprocess.run(["git", "ls-files"], capture_output=True, text=True, timeout=60, cwd=ROOT)
    except OSError:
        pytest.skip("git is not installed")
    if done.returncode != 0:
        pytest.skip("not a git checkout")
    logs = [name for name in done.stdout.splitlines() if "/" not in name and name.lower().endswith((".txt", ".log"))]
    assert logs == []
