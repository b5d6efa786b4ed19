"""What a fresh process imports: the command line's start-up pays only for what it runs.

Each check runs a fresh interpreter (the modules a process has imported cannot be
unloaded) and reads its ``sys.modules`` after the work; no check is timed.
"""

from __future__ import annotations

import json
import subprocess
import sys
from typing import Sequence

import numpy as np
import pytest

from conftest import ROOT

#: The numerical stack: a planar evaluation needs it, the parser and the package do not.
NUMERICS = ("numpy", "casadi", "pinocchio")
#: Libraries of other parts of the toolkit (the QP solvers, MuJoCo, the figures and
#: tables, the distributed backend), which a planar evaluation or optimisation never uses.
FOREIGN = ("clarabel", "cvxpy", "scipy.sparse", "mujoco", "matplotlib", "pandas", "dask")
#: Study modules: none is imported to build the parser.
STUDIES = ("table_5_1", "calibration_study", "cli.sweep_command", "sweep", "design_study", "benchmark.runner", "robot3d_study",
           "simulate", "validation.grid", "validation.runner", "cli.ensemble_commands", "robot_sweep", "schedule_study")


def test_the_study_modules_named_exist() -> None:
    """A renamed module would leave its old name here, and the checks below would pass
    whatever the command imports."""
    import importlib.util

    missing = [name for name in STUDIES if importlib.util.find_spec(f"admissible_energy.studies.{name}") is None]
    assert not missing


def _imported_after(code: str) -> set[str]:
    """The modules a fresh interpreter holds after running ``code`` (whose own output goes
    to stderr, so that stdout carries only the list)."""
    probe = ("import contextlib, json, sys\n"
             "with contextlib.redirect_stdout(sys.stderr):\n"
             + "".join(f"    {line}\n" for line in code.splitlines())
             + "print(json.dumps(sorted(sys.modules)))\n")
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert done.returncode == 0, done.stderr
    return set(json.loads(done.stdout.splitlines()[-1]))


def _after_command(argv: Sequence[str]) -> set[str]:
    """The modules ``admissible argv`` has imported when it returns (exit code 0 expected)."""
    return _imported_after("from admissible_energy.studies.cli import main\n"
                           f"code = main({list(argv)!r})\n"
                           "assert code == 0, code")


def _loaded(modules: set[str], names: Sequence[str]) -> list[str]:
    return [name for name in names if name in modules]


def test_importing_the_package_loads_no_numerics() -> None:
    modules = _imported_after("import admissible_energy\nadmissible_energy.__all__")
    assert not _loaded(modules, NUMERICS + FOREIGN)


def test_the_parser_and_every_help_import_no_study_and_no_numerics() -> None:
    """``--help`` of every subcommand lists its options, declared without the modules that
    run the subcommand."""
    modules = _imported_after(
        "from admissible_energy.studies.cli import build_parser\n"
        "parser = build_parser()\n"
        "parser.format_help()\n"
        "for sub in parser._subparsers._group_actions[0].choices.values():\n"
        "    sub.format_help()\n")
    assert not _loaded(modules, NUMERICS + FOREIGN)
    assert not _loaded(modules, tuple(f"admissible_energy.studies.{name}" for name in STUDIES))


@pytest.mark.parametrize(("command", "options"), [
    ("evaluate", ("--q", "--angle", "--speed", "--platform", "--json", "--robot", "--yaw", "--ensemble")),
    ("optimise", ("--objective", "--indicator", "--starts", "--asymmetric", "--ensemble")),
    ("sweep", ("--angles", "--upper-link", "--backend", "--scheduler", "--repair", "--robot", "--yaws", "--locked")),
    ("design", ("--robust", "--upper-bounds", "--grid", "--ensemble")),
    ("table-5-1", ("--output", "--platform", "--ensemble")),
    ("calibrate", ("--base", "--write-platform", "--ensemble-size")),
    ("simulate", ("--drive", "--joints", "--slope-friction", "--animate", "--renderer")),
    ("validate", ("--grid", "--parts", "--seed", "--no-report")),
    ("benchmark", ("--output", "--quick")),
])
def test_the_help_of_a_subcommand_lists_its_options(run_cli, command: str, options: tuple[str, ...]) -> None:
    run = run_cli([command, "--help"])
    assert run.code == 0 and run.err == ""
    for option in options:
        assert option in run.out, (command, option)


def test_the_validation_sizes_the_parser_offers_are_the_studys() -> None:
    from admissible_energy.studies.infra import backends
    from admissible_energy.studies.cli import commands
    from admissible_energy.studies import validation
    from admissible_energy.studies.validation.grid import GRIDS

    assert tuple(GRIDS) == validation.GRID_NAMES
    assert commands.BACKENDS == backends.BACKENDS


def test_a_planar_evaluation_imports_neither_qp_solvers_nor_other_parts() -> None:
    modules = _after_command(["evaluate", "--q", "45,45,-45,-45", "--angle", "25", "--json"])
    assert not _loaded(modules, FOREIGN)
    assert not _loaded(modules, tuple(f"admissible_energy.studies.{name}" for name in STUDIES))


def test_a_planar_optimisation_imports_neither_qp_solvers_nor_other_parts() -> None:
    modules = _after_command(["optimise", "--objective", "max", "--angle", "40", "--starts", "1", "--json"])
    assert not _loaded(modules, FOREIGN)


#: What a 3-D command may use of :data:`FOREIGN`: Clarabel solves its impact QP where the
#: active contacts are not found directly (:mod:`dynamics.impact_active`; its matrices handed
#: over without scipy.sparse, its support polygon without scipy.spatial).
USED_IN_3D = ("clarabel",)


@pytest.mark.parametrize("argv", [
    ["evaluate", "--robot", "thesis_platform", "--q", "default", "--angle", "35", "--json"],
    ["optimise", "--robot", "thesis_platform", "--objective", "max", "--angle", "35", "--starts", "2", "--json"],
])
def test_a_3d_command_imports_neither_scipy_nor_other_parts(argv: list[str]) -> None:
    modules = _after_command(argv)
    assert "admissible_energy.dynamics.impact_active" in modules, "the command did not solve a 3-D impact"
    assert not _loaded(modules, tuple(n for n in FOREIGN if n not in USED_IN_3D) + ("scipy.spatial",))
    assert not _loaded(modules, tuple(f"admissible_energy.studies.{name}" for name in STUDIES))


def _clear_function_caches() -> None:
    """Forget every Function this process built or loaded (the next use goes to the disk)."""
    from admissible_energy.dynamics import model
    from admissible_energy.optim import nlp, nlp_definitions, screening, solve

    for cached in (nlp.build_nlp, nlp.sign_function, nlp_definitions.model_expressions, screening.screen_function,
                   model.model_functions, solve._nlps):
        cached.cache_clear()


@pytest.fixture
def fresh_function_cache(tmp_path, monkeypatch):
    """An empty disk cache of built Functions, and none of them in this process."""
    monkeypatch.setenv("ADMISSIBLE_JIT_CACHE", str(tmp_path))
    _clear_function_caches()
    yield tmp_path
    monkeypatch.undo()
    _clear_function_caches()


def test_the_3d_model_functions_come_from_the_disk_cache(fresh_function_cache) -> None:
    """A card's four 3-D model Functions are built once, kept on disk, and the next process
    (here: this one with its cache cleared) loads them, building no expression, with the
    same values."""
    from unittest import mock

    from admissible_energy.dynamics.robot import functions3d
    from admissible_energy.dynamics.robot.card import load_card

    card = load_card("rocker_bogie")
    functions3d._cached.cache_clear()
    built = functions3d.robot_functions(card)
    assert len(list(fresh_function_cache.glob("robot3d_*.casadi"))) == 4
    functions3d._cached.cache_clear()
    with mock.patch.object(functions3d, "_symbolic_functions", side_effect=AssertionError("built again")):
        loaded = functions3d.robot_functions(card)
    functions3d._cached.cache_clear()
    config = np.linspace(-0.2, 0.3, built.impact.function.size1_in(0))
    p, normal = card.parameter_vector(), np.array([-0.5, 0.0, np.sqrt(0.75)])
    for a, b in zip(built.impact(config, p, normal, 0.8), loaded.impact(config, p, normal, 0.8)):
        assert np.array_equal(a, b)
    assert np.array_equal(built.ground(config, p)[1], loaded.ground(config, p)[1])


def test_an_optimisation_from_the_cache_builds_no_symbolic_model(fresh_function_cache, platform,
                                                                 monkeypatch) -> None:
    """The second process (here: the same one with its caches cleared) finds the model,
    the screening grid, the sign conditions and every NLP it solves on disk, builds none
    of them, and loads only the NLPs it solves."""
    import math

    from admissible_energy.dynamics import jit, model
    from admissible_energy.optim import nlp, nlp_definitions, screening
    from admissible_energy.optim.solve import optimise

    first = optimise(platform, "max", math.radians(40.0), n_starts=2)
    _clear_function_caches()

    def no_symbolic_build(*args, **kwargs):
        raise AssertionError("the symbolic model was built although the disk cache holds it")

    for module, name in ((nlp_definitions, "model_expressions"), (screening, "model_expressions"),
                         (model, "_impact_function")):
        monkeypatch.setattr(module, name, no_symbolic_build)
    loaded, solved = [], []
    load, build_solver = jit._load, nlp.build_solver
    monkeypatch.setattr(jit, "_load", lambda path: loaded.append(path.name.split("-")[0]) or load(path))
    monkeypatch.setattr(nlp, "build_solver", lambda name, *a, **k: solved.append(name) or build_solver(name, *a, **k))
    again = optimise(platform, "max", math.radians(40.0), n_starts=2)

    assert again.value_J == first.value_J and np.array_equal(again.q_rad, first.q_rad)
    assert {"sign_conditions", "screen_Ta"} <= set(loaded), loaded
    definitions = {name.removesuffix("_definition") for name in loaded if name.endswith("_definition")}
    assert solved and definitions == {name.rsplit("_", 1)[0] for name in solved}, (definitions, solved)


def test_the_key_of_a_compiled_solver_needs_no_symbolic_problem(monkeypatch) -> None:
    """The compiled SQP is looked up by the NLP's arguments, its plugin and options: the
    symbolic problem is built only when the cache has no entry (when ``build`` runs)."""
    import casadi as ca

    from admissible_energy.optim import nlp

    asked = []

    def cache_hit(name, key, build, flags, solver=False):
        asked.append((name, key, tuple(flags), solver))
        x = ca.SX.sym("x")
        return ca.Function(name, [x], [x])

    def problem():
        raise AssertionError("the symbolic problem was built for a solver in the cache")

    monkeypatch.setattr(nlp, "compiled", cache_hit)
    nlp.build_solver("nlp_Ta_01_jit_sqpmethod", "sqpmethod", problem, "the NLP's arguments", True, ("-O1",))
    options = nlp.SOLVER_OPTIONS["sqpmethod"]()
    assert asked == [("nlp_Ta_01_jit_sqpmethod", nlp.solver_cache_key("the NLP's arguments", "sqpmethod", options),
                      ("-O1",), True)]


def test_a_3d_optimisation_from_the_cache_builds_no_symbolic_nlp(fresh_function_cache, monkeypatch) -> None:
    """The 3-D NLP's definition is kept on disk: the next process (here: this one with its
    NLPs forgotten) loads it, builds no symbolic model, and finds the same optimum to the bit."""
    import math

    from admissible_energy.dynamics import jit
    from admissible_energy.dynamics.robot.card import load_card
    from admissible_energy.dynamics.robot.terrain import Terrain
    from admissible_energy.optim import robot_nlp
    from admissible_energy.optim.robot_problem import optimise3d

    card, terrain = load_card(), Terrain(math.radians(35.0))
    robot_nlp.clear_nlp3d_cache()
    first = optimise3d(card, terrain, "max", n_starts=2)
    assert list(fresh_function_cache.glob("nlp3d_Ta_sym_definition-*.casadi"))
    robot_nlp.clear_nlp3d_cache()

    def no_symbolic_build(*args, **kwargs):
        raise AssertionError("the 3-D NLP was built although the disk cache holds it")

    monkeypatch.setattr(robot_nlp, "problem_definition", no_symbolic_build)
    loaded, load = [], jit._load
    monkeypatch.setattr(jit, "_load", lambda path: loaded.append(path.name.split("-")[0]) or load(path))
    again = optimise3d(card, terrain, "max", n_starts=2)
    robot_nlp.clear_nlp3d_cache()
    assert "nlp3d_Ta_sym_definition" in loaded
    assert again.value_J == first.value_J and again.variables == first.variables
