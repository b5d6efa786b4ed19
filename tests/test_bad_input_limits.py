"""Bad input beyond malformed values: implausible robots, absurd sizes, non-finite results.

Each command-line case gives exit code 2 and one line naming the field or option, the
value and what is allowed; the Python API raises an error derived from AdmissibleError
(never a TypeError or AttributeError from deep inside). Configurations that can be
evaluated but are not feasible are evaluated and marked.
"""

from __future__ import annotations

import json
import os
import math
from pathlib import Path
from typing import Any, Callable

import numpy as np
import pytest

from badinput import EVALUATE, OPTIMISE, UNUSED_DIR, Bad, argv_of, assert_one_line_error, bad_platform, set_, wide_limits
from admissible_energy.dynamics.errors import AdmissibleError, InputError, PlatformError
from admissible_energy.dynamics.indicators import evaluate
from admissible_energy.dynamics.platform import Platform, load_platform
from admissible_energy.dynamics.batch import evaluate_batch
from admissible_energy.optim.calibration import calibrate
from admissible_energy.optim.link_design import optimise_design
from admissible_energy.optim.feasibility import check_feasibility
from admissible_energy.optim.nearest import nearest_optimum
from admissible_energy.optim.solve import optimise
from admissible_energy.studies.infra.provenance import versions
from admissible_energy.studies.sweep import SweepSpec, run_sweep

SWEEP = ("--output", UNUSED_DIR, "--no-plots")

def _light_body(doc: dict[str, Any]) -> dict[str, Any]:
    """A body of 0.5 kg (the total lightened alike), lighter than the 3-D card's two rockers."""
    body = doc["body"]
    doc["platform"]["total_mass_kg"]["value"] -= body["mass_kg"]["value"] - 0.5
    body["mass_kg"]["value"], body["pitch_inertia_kg_m2"]["value"] = 0.5, 0.005
    return doc


PLAUSIBILITY_CASES = [
    bad_platform("wheel radius 1e-30 m", set_("rear.wheel.radius_m.value", 1e-30),
                 "rear.wheel.radius_m is 1e-30; lengths and radii must lie in [0.001, 10] m"),
    bad_platform("link 20 m long", set_("front.lower.length_m.value", 20.0),
                 "front.lower.length_m is 20; lengths and radii must lie in [0.001, 10] m"),
    bad_platform("joint limits beyond a turn", set_("joint_limits.RE_deg.value", [200.0, 300.0]),
                 "joint_limits.RE_deg.value is [200, 300]; joint limits must lie in [-180, 180] degrees"),
    bad_platform("body COM 100 m ahead", set_("body.com_x_m.value", 100.0),
                 "body.com_x_m is 100 m; the body COM must lie within 0.1 m of the body outline's bounding box"),
    bad_platform("margin of 5 m", set_("margins.stability_m.value", 5.0),
                 "margins.stability_m.value is 5; it must lie in [0, 1] m"),
    bad_platform("speed 1e6 m/s", set_("approach.speed_m_s.value", 1e6), "speed_m_s is 1e+06; it must lie in [0.001, 100] m/s"),
    bad_platform("name with a NUL", set_("platform.name", "robot\x00x"), "'platform.name' must be one line of printable text"),
    bad_platform("unknown spin convention", set_("impact.wheel_spins.value", "spinning"),
                 "impact.wheel_spins.value is 'spinning'; allowed: locked, free"),
    bad_platform("part heavier than the robot", set_("rear.upper.mass_kg.value", 7.0),
                 "rear.upper.mass_kg' is 7 kg, more than the total mass"),
    bad_platform("body inertia 1e300", set_("body.pitch_inertia_kg_m2.value", 1e300),
                 "body.pitch_inertia_kg_m2' is 1e+300 kg m^2", "radius of gyration"),
    bad_platform("wheel inertia 1e-300", set_("rear.wheel.inertia_kg_m2.value", 1e-300),
                 "rear.wheel.inertia_kg_m2' is 1e-300 kg m^2", "must lie in [0.0001, 10] m"),
    bad_platform("speed 1e-300 m/s", set_("approach.speed_m_s.value", 1e-300), "speed_m_s is 1e-300; it must lie in [0.001, 100]"),
    bad_platform("name over two lines", set_("platform.name", "robot\u2028two"), "must be one line of printable text"),
    bad_platform("wheel of a microgram", set_("rear.wheel.mass_kg.value", 1e-9),
                 "platform parameter 'rear.wheel.mass_kg' is 1e-09; it must lie in [0.001, 10000] kg"),
    bad_platform("wheel inertia 1 kg m^2 on 26 g", set_("rear.wheel.inertia_kg_m2.value", 1.0),
                 "platform parameter 'rear.wheel.inertia_kg_m2' is 1 kg m^2; a wheel of 0.0261902 kg and radius 0.045 m "
                 "has a spin inertia of at most m r^2 = 5.30351e-05 kg m^2"),
    bad_platform("outline a bow tie", set_("body.outline_m.value", [[-0.19, -0.05], [0.19, 0.05], [0.19, -0.05], [-0.19, 0.05]]),
                 "platform body.outline_m has edges 0 and 2 crossing (corners 0-1 and 2-3); the outline must be a "
                 "simple polygon"),
    bad_platform("outline repeats a corner", set_("body.outline_m.value", [[-0.19, -0.05], [0.19, -0.05], [0.19, -0.05],
                                                                          [0.19, 0.05], [-0.19, 0.05]]),
                 "platform body.outline_m repeats the corner (0.19, -0.05) (corners 1 and 2); each corner must appear once"),
    bad_platform("outline on a line", set_("body.outline_m.value", [[-0.19, 0.0], [0.19, 0.0], [0.0, 0.0]]),
                 "platform body.outline_m folds back on itself at corner 0 (-0.19, 0)"),
    bad_platform("outline of a square micrometre", set_("body.outline_m.value", [[0.0, 0.0], [1e-3, 0.0], [0.0, 1e-3]]),
                 "platform body.outline_m encloses 5e-07 m^2; a body outline encloses at least 1e-06 m^2"),
    bad_platform("outline of two corners", set_("body.outline_m.value", [[-0.19, 0.0], [0.19, 0.0]]),
                 "platform body.outline_m has 2 corners; a body outline is a polygon of 3 to 1000 corners"),
    bad_platform("shoulder 9.9 m ahead", set_("body.front_shoulder_x_m.value", 9.9),
                 "platform parameter body.front_shoulder_x_m is 9.9 m; the shoulder axes must lie within 0.1 m of the "
                 "body outline's bounding box, [-0.29, 0.29] m"),
    bad_platform("thesis-card with a shoulder 9.9 m ahead", set_("body.front_shoulder_x_m.value", 9.9),
                 "body.front_shoulder_x_m is 9.9 m", command=("thesis-card", "--output", UNUSED_DIR)),
    bad_platform("thesis-card with a body lighter than its rockers", _light_body,
                 "the two rockers of the 3-D card (2 x 0.3 kg, shoulder servos at the shoulder axes) exceed its mass 0.5 kg",
                 command=("thesis-card", "--output", UNUSED_DIR)),
    bad_platform("shoulders 100 m above the body", set_("body.shoulder_z_m.value", 100.0),
                 "platform parameter body.shoulder_z_m is 100; it must lie in [-10, 10] m"),
]

CLI_CASES = [
    Bad("joint angle 1000 deg", ("evaluate", "--q", "1000,45,-45,-45", "--angle", "25"),
        ("--q value for RE is 1000 deg; joint angles must lie in [-180, 180] degrees (one turn)",)),
    Bad("speed 1e200", (*EVALUATE, "--speed", "1e200"), ("--speed is 1e+200; it must lie in [0.001, 100] m/s",)),
    Bad("speed 1e154 as JSON", (*EVALUATE, "--speed", "1e154", "--json"), ("--speed is 1e+154",)),
    Bad("a billion angles", ("sweep", "--angles", "20:40:1000000000", *SWEEP),
        ("--angles is '20:40:1000000000'; COUNT must be at most 10000",)),
    Bad("a grid too large", ("sweep", "--angles", "20:40:1000", "--upper-link", "0.06:0.1:1000", "--lower-link", "0.1",
                             *SWEEP), ("the sweep grid has 1000000 points; at most 100000",)),
    Bad("a trillion starts", ("sweep", "--angles", "30", "--starts", "1000000000000", *SWEEP),
        ("--starts is 1000000000000; it must be a whole number from 1 to 1000",)),
    Bad("optimise a trillion starts", (*OPTIMISE, "--starts", "1000000000000"), ("--starts is 1000000000000",)),
    Bad("link of 1e300 m", ("sweep", "--angles", "30", "--upper-link", "1e300", *SWEEP),
        ("--upper-link has 1e+300; link lengths must lie in [0.001, 10] m",)),
    Bad("design bounds of 10 to 100 m", ("design", "--angles", "40", "--upper-bounds", "10:100"),
        ("--upper-bounds has 100; link lengths must lie in [0.001, 10] m",)),
    Bad("design grid of a million", ("design", "--angles", "30:40:2", "--grid", "1000000"), ("--grid is 1000000",)),
    Bad("negative angle range", ("sweep", "--angles", "-10:40:5", *SWEEP),
        ("--angles value is -10; the obstacle angle must lie in [0.1, 89.9] degrees",)),
    Bad("platform is /dev/zero", (*EVALUATE, "--platform", "/dev/zero"), ("'/dev/zero' is not a regular file",)),
    Bad("scheduler without a port", ("sweep", "--angles", "30", "--backend", "dask", "--scheduler", "foo", *SWEEP),
        ("--scheduler is 'foo'; expected a Dask scheduler address",)),
    Bad("table-5-1 into an empty path", ("table-5-1", "--output", ""), ("--output is empty",)),
    Bad("sweep into an empty path", ("sweep", "--angles", "30", "--output", ""), ("--output is empty",)),
    Bad("urdf to an empty path", ("urdf", "--output", ""), ("--output is empty",)),
    Bad("angle of 1e-310 deg", (*EVALUATE[:-1], "1e-310"), ("--angle is 1e-310; the obstacle angle must lie in [0.1, 89.9]",)),
    Bad("angle 89.99 deg", (*EVALUATE[:-1], "89.99"), ("--angle is 89.99",)),
    Bad("angle minus infinity", (*EVALUATE[:-1], "-inf"), ("--angle must be a finite number, got '-inf'",)),
    Bad("angle of 5000 digits", (*EVALUATE[:-1], "9" * 5000), ("--angle must be a finite number, got '99999",)),
    Bad("empty platform path", (*EVALUATE, "--platform", ""), ("--platform is empty ('' names nothing)",)),
    Bad("seed -1", ("validate", "--grid", "tiny", "--seed", "-1", "--output", UNUSED_DIR),
        ("--seed is -1; it must be a whole number from 0 to 4294967295",)),
    Bad("seed 2^32", ("validate", "--grid", "tiny", "--seed", str(2**32), "--output", UNUSED_DIR),
        ("--seed is 4294967296; it must be a whole number from 0 to 4294967295",)),
    Bad("empty ensemble file", (*EVALUATE, "--ensemble", ""), ("--ensemble is empty ('' names nothing)",)),
    Bad("empty robot", (*EVALUATE, "--robot", ""), ("--robot is empty ('' names nothing)",)),
    Bad("passive joints only a comma", (*EVALUATE, "--passive", ","), ("--passive is empty (',' names nothing)",)),
    Bad("sweep of blank angles", ("sweep", "--angles", " ", *SWEEP), ("--angles is empty (' ' names nothing); give a value",)),
    Bad("speed with the thesis drive", ("simulate", "--q", "45,45,-45,-45", "--angle", "25", "--drive", "thesis",
                                        "--speed", "0.5"),
        ("--speed 0.5 is refused with --drive thesis", "leave out --speed, or use --drive coast")),
]


@pytest.fixture
def big_platform_file(write_platform: Callable, builtin_text: str) -> Path:
    return write_platform(builtin_text + "# " + "x" * 1_100_000 + "\n")


@pytest.mark.parametrize("case", PLAUSIBILITY_CASES + CLI_CASES, ids=[c.name for c in PLAUSIBILITY_CASES + CLI_CASES])
def test_one_line_and_exit_2(case: Bad, run_cli: Callable, tmp_path: Path, write_platform: Callable,
                             builtin_doc: dict[str, Any]) -> None:
    run = run_cli(argv_of(case, tmp_path, write_platform, builtin_doc))
    assert_one_line_error(run.code, run.out, run.err, case)


@pytest.mark.parametrize("mutation", [set_("body.front_shoulder_x_m.value", 9.9), _light_body],
                         ids=["shoulder 9.9 m ahead", "body lighter than its rockers"])
def test_thesis_card_of_a_bad_platform_makes_no_folder(mutation, run_cli: Callable, tmp_path: Path,
                                                       write_platform: Callable, builtin_doc: dict[str, Any]) -> None:
    out = tmp_path / "card"
    run = run_cli(["thesis-card", "--output", str(out), "--platform", str(write_platform(mutation(builtin_doc)))])
    assert run.code == 2 and run.err.count("\n") == 1 and not out.exists(), run.err


def test_platform_file_too_large(run_cli: Callable, big_platform_file: Path) -> None:
    run = run_cli([*EVALUATE, "--platform", str(big_platform_file)])
    assert_one_line_error(run.code, run.out, run.err, Bad("", (), ("bytes; at most 1000000 are allowed",)))


def test_the_ensemble_option_alone_is_the_built_in_ensemble(run_cli: Callable) -> None:
    """``--ensemble`` without a file still means the built-in ensemble; only an empty file
    name given with it is refused."""
    run = run_cli([*EVALUATE, "--ensemble", "--json"])
    assert run.code == 0, run.err
    assert json.loads(run.out)["members"] > 1


def test_the_count_in_the_readme_is_the_count_of_cases() -> None:
    """The README's Errors section states how many bad-input and fault cases are tested:
    the case tables here and in test_bad_input, and every test of the fault modules and
    of the other bad-input modules."""
    import test_bad_input_environment
    import test_bad_input_paths
    import test_calibration_files
    import test_faults
    import test_faults_climbs
    import test_faults_signals
    import test_outputs
    from test_bad_input import ALL_CASES, API_CASES

    tables = len(ALL_CASES) + len(API_CASES) + len(PLAUSIBILITY_CASES) + len(CLI_CASES) + len(API_CASES_2)
    modules = (test_faults, test_faults_climbs, test_faults_signals, test_outputs, test_bad_input_environment, test_bad_input_paths,
               test_calibration_files)
    faults = sum(_cases(fn) for module in modules for name, fn in vars(module).items() if name.startswith("test_"))
    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text(encoding="utf-8")
    assert f"{tables + faults} bad-input and fault cases" in readme
    assert f"| bad input and faults | {tables + faults} cases" in readme


def _cases(test: Callable) -> int:
    """Number of cases of a test function: the product of its parametrisations' sizes."""
    count = 1
    for mark in getattr(test, "pytestmark", []):
        if mark.name == "parametrize":
            count *= len(mark.args[1])
    return count


# --- evaluated but marked -------------------------------------------------------------------------------


def test_a_configuration_inside_the_ground_is_evaluated_and_marked(run_cli: Callable, write_platform: Callable,
                                                                   builtin_doc: dict[str, Any]) -> None:
    """Within the joint limits (here a full turn) a configuration that is not feasible is
    evaluated, and marked."""
    wide = ["--platform", str(write_platform(wide_limits()(builtin_doc)))]
    run = run_cli(["evaluate", "--q=-180,-180,-180,-90", "--angle", "25", "--json", *wide])
    assert run.code == 0, run.err
    payload = json.loads(run.out)
    assert payload["feasible"] is False
    violated = payload["violated_constraints"]
    assert "clear_ground_front_shoulder" in violated and violated["clear_ground_front_shoulder"] > 0.05
    assert all(v > 0 for v in violated.values())
    table = run_cli(["evaluate", "--q=-180,-180,-180,-90", "--angle", "25", *wide])
    assert table.code == 0
    assert table.err.count("\n") == 1 and table.err.startswith("admissible: warning: configuration is not feasible")
    worst = max(violated, key=violated.get)
    assert f"({len(violated)} constraints violated: {worst} by {violated[worst]:.3g}" in table.err
    assert "T_a" in table.out


def test_the_neutral_configuration_is_feasible(run_cli: Callable) -> None:
    payload = json.loads(run_cli([*EVALUATE, "--json"]).out)
    assert payload["feasible"] is True and payload["violated_constraints"] == {}


def test_violation_amounts_are_those_of_the_constraints(platform: Platform) -> None:
    """A joint pushed 10 deg past its upper limit is reported 10 deg (in rad) past it."""
    hi = platform.joint_limits_rad["RS"][1]
    q = [math.radians(45), hi + math.radians(10), math.radians(-45), math.radians(-45)]
    result = check_feasibility(platform, q, math.radians(25))
    assert not result.feasible
    assert result.violations["RS_upper"] == pytest.approx(math.radians(10), abs=1e-12)


# --- Python API -----------------------------------------------------------------------------------------

Q = [math.radians(v) for v in (45, 45, -45, -45)]
API_CASES_2: list[tuple[str, Callable[[Platform], Any], type[AdmissibleError], str]] = [
    ("load_platform of a number", lambda p: load_platform(5), PlatformError, "platform path must be a file name"),
    ("evaluate without a platform", lambda p: evaluate(None, Q, 0.4), PlatformError, "platform must be a Platform"),
    ("optimise without a platform", lambda p: optimise(None, "max", 0.7), PlatformError, "platform must be a Platform"),
    ("design without a platform", lambda p: optimise_design(None, [0.7]), PlatformError, "platform must be a Platform"),
    ("calibrate without a platform", lambda p: calibrate(None), PlatformError, "base must be a Platform"),
    ("nearest optimum of no result", lambda p: nearest_optimum(p, None, Q), InputError, "result must be an OptimisationResult"),
    ("degrees given as radians", lambda p: evaluate(p, [45, 45, -45, -45], 0.4), InputError, "given in rad (convert degrees with math.radians)"),
    ("speed beyond 100 m/s", lambda p: evaluate(p, Q, 0.4, 1e154), InputError, "speed is 1e+154; it must lie in [0.001, 100] m/s"),
    ("starts beyond the limit", lambda p: optimise(p, "max", 0.7, n_starts=10**12), InputError, "from 1 to 1000"),
    ("replace with a NUL name", lambda p: p.replace(name="a\x00b"), PlatformError, "one line of printable text"),
    ("replace a radius of 1e-30", lambda p: p.replace(**{"rear.wheel.radius_m": 1e-30}), PlatformError, "[0.001, 10] m"),
    ("feasibility without a platform", lambda p: check_feasibility(None, Q, 0.4), PlatformError, "must be a Platform"),
    ("batch without a platform", lambda p: evaluate_batch(None, [Q], 0.4), PlatformError, "must be a Platform"),
    ("batch of text", lambda p: evaluate_batch(p, "abc", 0.4), InputError, "(n, 4) array"),
    ("batch of wrong shape", lambda p: evaluate_batch(p, np.zeros((2, 3)), 0.4), InputError, "shape (n, 4)"),
    ("batch angle as text", lambda p: evaluate_batch(p, [Q], "abc"), InputError, "obstacle angle must be a number"),
    ("batch angle of 5 rad", lambda p: evaluate_batch(p, [Q], 5.0), InputError, "obstacle angle must lie in"),
    ("batch speed negative", lambda p: evaluate_batch(p, [Q], 0.4, -1.0), InputError, "speed is -1; it must lie in"),
    ("batch in degrees", lambda p: evaluate_batch(p, [[100.0] * 4], 0.4), InputError, "joint RE of configuration 0 is 5729.58 deg (100 rad); joint angles must lie in [-180, 180] degrees (one turn)"),
    ("batch of no workers", lambda p: evaluate_batch(p, [Q], 0.4, workers=0), InputError, "workers is 0"),
    ("batch workers as text", lambda p: evaluate_batch(p, [Q], 0.4, workers="2"), InputError, "workers is '2'"),
    ("batch unknown indicator", lambda p: evaluate_batch(p, [Q], 0.4, indicator="T"), InputError, "indicator is 'T'"),
    ("method as a list", lambda p: evaluate(p, Q, 0.4, method=[]), InputError, "impact method is []"),
    ("angles beyond floats", lambda p: evaluate(p, [10**400] * 4, 0.4), InputError, "joint angles must be 4 numbers"),
    ("angle as a bool", lambda p: evaluate(p, Q, True), InputError, "obstacle angle must be a number, got True"),
    ("speed as a bool", lambda p: evaluate(p, Q, 0.4, True), InputError, "speed must be a number, got True"),
    ("path with a NUL", lambda p: load_platform("a\0b"), PlatformError, "is not a file name"),
    ("a Platform as its path", lambda p: load_platform(p), PlatformError, "got Platform"),
    ("solvers None", lambda p: optimise(p, "max", 0.7, solvers=None), InputError, "solvers must be names"),
    ("nearest tolerance as text", lambda p: nearest_optimum(p, None, Q, tolerance_J="x"), InputError, "tolerance_J"),
    ("design bounds as text", lambda p: optimise_design(p, [0.7], upper_bounds_m="ab"), InputError, "pair (min, max)"),
    ("design bounds of three", lambda p: optimise_design(p, [0.7], upper_bounds_m=(1, 2, 3)), InputError, "pair"),
    ("design bounds None", lambda p: optimise_design(p, [0.7], lower_bounds_m=None), InputError, "pair"),
    ("design tolerance as text", lambda p: optimise_design(p, [0.7], length_tol_m="x"), InputError, "length tolerance"),
    ("design starts True", lambda p: optimise_design(p, [0.7], n_starts=True), InputError, "number of starts is True"),
    ("sweep of no spec", lambda p: run_sweep(None, UNUSED_DIR), InputError, "spec must be a SweepSpec"),
    ("sweep into None", lambda p: run_sweep(SweepSpec((30.0,), (0.1,), (0.1,)), None), InputError, "output_dir"),
    ("sweep into ''", lambda p: run_sweep(SweepSpec((30.0,), (0.1,), (0.1,)), ""), InputError, "output_dir"),
    ("sweep angles as text", lambda p: run_sweep(SweepSpec(("30",), (0.1,), (0.1,)), UNUSED_DIR),
     InputError, "--angles value is '30'"),
    ("sweep angles a number", lambda p: run_sweep(SweepSpec(30.0, (0.1,), (0.1,)), UNUSED_DIR),
     InputError, "--angles must be a sequence"),
    ("sweep platform a number", lambda p: run_sweep(SweepSpec((30.0,), (0.1,), (0.1,), platform_path=5),
                                                    UNUSED_DIR), InputError, "--platform must be a file name"),
    ("sweep workers as text", lambda p: run_sweep(SweepSpec((30.0,), (0.1,), (0.1,), n_starts=1),
                                                  UNUSED_DIR, backend="serial", workers="2"),
     InputError, "number of workers is '2'"),
]


@pytest.mark.parametrize(("call", "error", "message"), [c[1:] for c in API_CASES_2], ids=[c[0] for c in API_CASES_2])
def test_api_errors(platform: Platform, call: Callable, error: type[AdmissibleError], message: str) -> None:
    with pytest.raises(error) as info:
        call(platform)
    assert message in str(info.value) and "\n" not in str(info.value)
    assert not os.path.exists(UNUSED_DIR), "bad input created the output folder"


# --- reproducibility ------------------------------------------------------------------------------------


def test_version_lists_the_toolkit_and_its_solvers(run_cli: Callable) -> None:
    run = run_cli(["--version"])
    assert run.code == 0 and run.err == ""
    lines = run.out.splitlines()
    names = [line.split(" ")[0] for line in lines]
    assert names[:4] == ["admissible-energy", "casadi", "pinocchio", "clarabel"]
    assert len(lines) == len(versions()) + 1
    assert all(len(line.split()) >= 2 for line in lines)
    import importlib.metadata

    assert lines[-1] == f"mujoco (simulation) {importlib.metadata.version('mujoco')}"


def test_solver_chatter_never_reaches_the_terminal(platform: Platform, capfd: pytest.CaptureFixture[str]) -> None:
    """A problem whose NLP functions meet NaN (a slope of 89.9 deg) makes CasADi warn;
    the warnings go to the solver log, not to stdout or stderr."""
    capfd.readouterr()
    with pytest.raises(AdmissibleError):
        optimise(platform.replace(collision_margin_m=0.9), "max", math.radians(89.9), n_starts=1, screen=False)
    captured = capfd.readouterr()
    assert captured.out == "" and captured.err == ""


def test_no_nan_reaches_a_json_result(monkeypatch: pytest.MonkeyPatch, run_cli: Callable) -> None:
    """Were an indicator non-finite, the command says so in one line (exit 1) instead of printing NaN."""
    import admissible_energy.dynamics.indicators as indicators

    original = indicators.indicators_from_data

    def broken(*args: Any, **kwargs: Any):
        energies, impact, va = original(*args, **kwargs)
        return {**energies, "Ta_com": math.nan}, impact, va

    monkeypatch.setattr(indicators, "indicators_from_data", broken)
    run = run_cli([*EVALUATE, "--json"])
    assert run.code == 1 and run.out == ""
    assert run.err.count("\n") == 1 and "Ta_com is nan, not a finite number" in run.err


def test_numpy_integers_are_whole_numbers_of_starts(platform: Platform, tmp_path: Path) -> None:
    summary = run_sweep(SweepSpec((40.0,), (0.1,), (0.1,), n_starts=np.int64(1)), tmp_path, backend="serial",
                        progress=False, plots=False)
    assert summary.failed == 0


def test_a_platform_file_with_a_byte_order_mark_loads(write_platform: Callable, builtin_text: str) -> None:
    assert load_platform(write_platform(("\ufeff" + builtin_text).encode("utf-8"))).name == load_platform().name


def test_urdf_to_standard_output(run_cli: Callable) -> None:
    from admissible_energy.dynamics.urdf import urdf_text

    run = run_cli(["urdf", "--output", "-"])
    assert run.code == 0 and run.out == urdf_text(load_platform())


def test_a_library_that_fails_to_load_is_one_line(monkeypatch: pytest.MonkeyPatch, run_cli: Callable) -> None:
    import admissible_energy.studies.cli as cli

    def broken(args):
        raise ImportError("libcasadi.so: failed to map segment from shared object")

    parser = cli.build_parser
    monkeypatch.setattr(cli, "build_parser", lambda: _with_func(parser(), broken))
    run = run_cli(EVALUATE)
    assert run.code == 1 and run.err.count("\n") == 1 and "a library failed to load" in run.err


def _with_func(parser, func):
    parser.set_defaults(func=func)
    for action in parser._subparsers._group_actions:
        for sub in action.choices.values():
            sub.set_defaults(func=func)
    return parser


def test_unprintable_text_for_the_terminal_is_escaped(tmp_path: Path, builtin_text: str) -> None:
    import subprocess
    import sys

    path = tmp_path / "platform.toml"
    path.write_text(builtin_text.replace('name = "thesis', 'name = "Thèse'), encoding="utf-8")
    env = {**__import__("os").environ, "PYTHONIOENCODING": "ascii"}
    done = subprocess.run([sys.executable, "-m", "admissible_energy.studies.cli", *EVALUATE, "--platform", str(path)],
                          capture_output=True, text=True, env=env, cwd=Path(__file__).resolve().parents[1])
    assert done.returncode == 0, done.stderr
    assert "Th\\xe8se" in done.stdout and "Traceback" not in done.stderr


@pytest.mark.parametrize("value", ["0.5", b"0.5"])
def test_a_number_given_as_text_is_refused_from_python(platform, value) -> None:
    from admissible_energy.dynamics.indicators import evaluate

    with pytest.raises(InputError, match="obstacle angle must be a number, got "):
        evaluate(platform, [0.7, 0.7, -0.7, -0.7], value)


def test_one_quiet_solver_nested_in_itself_restores_the_streams() -> None:
    import sys

    from admissible_energy.dynamics.solver_output import quiet_solver

    before = sys.stdout, sys.stderr
    quiet = quiet_solver()
    with quiet:
        with quiet:
            print("chatter")
        assert sys.stdout is not before[0]
    assert (sys.stdout, sys.stderr) == before
