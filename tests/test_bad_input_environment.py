"""The environment the toolkit reads: every variable parsed strictly, and a C compiler that fails.

A value outside a variable's accepted spellings stops any command at once with one line
naming the variable, the value and the spellings (exit code 2), before anything is
written. A ``gcc`` on PATH that fails (exits non-zero for ``--version``, prints no
version, or cannot compile) is treated as no compiler: the sweep's solvers run on
CasADi's virtual machine, with one warning line where ``gcc --version`` already fails.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Callable, Iterator

import pytest

from admissible_energy import _version
from admissible_energy.dynamics import compiler, environment, jit
from badinput import EVALUATE, UNUSED_DIR, Bad, assert_one_line_error
from admissible_energy.dynamics.environment import EnvironmentValueError, setting
from admissible_energy.studies.infra.worker_server import single_threaded_environment

SWEEP = ("sweep", "--angles", "30", "--upper-link", "0.1", "--lower-link", "0.1", "--starts", "1",
         "--backend", "serial", "--no-plots", "--output", UNUSED_DIR)
FLAG = "allowed: 1/0, true/false, yes/no, on/off (any case), or unset"

@pytest.fixture
def private_tmp() -> Iterator[Path]:
    """A temporary folder of the test's own (TMPDIR of the commands it runs)."""
    folder = Path(tempfile.mkdtemp(prefix="adm-", dir="/tmp"))
    yield folder
    shutil.rmtree(folder, ignore_errors=True)


BAD_VALUES = [
    ("ADMISSIBLE_JIT", "maybe", FLAG),
    ("ADMISSIBLE_JIT", "2", FLAG),
    ("ADMISSIBLE_JIT", " off", FLAG),
    ("ADMISSIBLE_JIT", "offf", FLAG),
    ("ADMISSIBLE_JIT_CACHE", "relative/cache", "allowed: an absolute folder path, or 0 (keep nothing), or unset"),
    ("XDG_CACHE_HOME", ".cache", "allowed: an absolute folder path, or unset"),
    ("OMP_NUM_THREADS", "abc", "allowed: a whole number from 1 to 1024, or unset"),
    ("OPENBLAS_NUM_THREADS", "0", "allowed: a whole number from 1 to 1024"),
    ("MKL_NUM_THREADS", "-1", "allowed: a whole number from 1 to 1024"),
    ("OMP_NUM_THREADS", "4.5", "allowed: a whole number from 1 to 1024"),
    ("OMP_NUM_THREADS", "99999999999", "allowed: a whole number from 1 to 1024"),
    ("OPENBLAS_NUM_THREADS", "1025", "allowed: a whole number from 1 to 1024"),
]


@pytest.mark.parametrize("command", [EVALUATE, SWEEP], ids=["evaluate", "sweep"])
@pytest.mark.parametrize(("name", "value", "allowed"), BAD_VALUES, ids=[f"{n}={v!r}" for n, v, _ in BAD_VALUES])
def test_a_bad_value_is_one_line_naming_the_variable(name: str, value: str, allowed: str, command: tuple[str, ...],
                                                     run_cli: Callable, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(name, value)
    run = run_cli(command)
    assert_one_line_error(run.code, run.out, run.err, Bad("", (), (f"environment variable {name} is {value!r}", allowed)))
    assert not os.path.exists(UNUSED_DIR), "bad input created the output folder"


@pytest.mark.parametrize(("value", "meaning"), [
    ("1", True), ("0", False), ("true", True), ("FALSE", False), ("Yes", True), ("no", False), ("ON", True),
    ("off", False), ("", None),
])
def test_yes_and_no_in_every_spelling(value: str, meaning: bool | None, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("ADMISSIBLE_JIT", value)
    assert setting("ADMISSIBLE_JIT") is meaning
    if meaning is False:
        assert compiler.default_jit() is False


#: Reads of the environment outside dynamics/environment.py, each for a reason: a value
#: that is searched, not parsed, a value kept to be put back, and the release-build switch
#: that setuptools reads through _version.py alone, before any dependency is installed.
RAW_READS = {
    "_version.py": ['os.environ.get("ADMISSIBLE_RELEASE_BUILD")'],
    "dynamics/compiler.py": ['os.environ.get("PATH", os.defpath)'],
    "studies/infra/worker_server.py": ["os.environ.get(name)"],
}
_READ = re.compile(r"os\.environ\.get\([^)]*\)|os\.getenv\([^)]*\)|os\.environ\[[^\]]+\](?!\s*=[^=])")


def test_every_variable_the_toolkit_reads_is_parsed_in_one_place() -> None:
    """No module reads a value from ``os.environ`` but dynamics/environment.py, bar the
    reads of :data:`RAW_READS`; a read planted elsewhere makes this test fail."""
    root = Path(__file__).resolve().parents[1]
    found: dict[str, list[str]] = {}
    # The package's own modules only: a checkout may hold a virtual environment (.venv/).
    for path in _version.shipped_files(root):
        relative = path.relative_to(root).as_posix()
        if path.suffix != ".py" or relative == "dynamics/environment.py":
            continue
        reads = _READ.findall(path.read_text(encoding="utf-8"))
        if reads:
            found[relative] = reads
    assert found == RAW_READS
    assert set(environment.VARIABLES) >= {"ADMISSIBLE_JIT", "ADMISSIBLE_JIT_CACHE", *environment.THREAD_VARIABLES}


@pytest.mark.parametrize("value", ["off", "false", "No"])
def test_a_sweep_with_jit_off_compiles_nothing(value: str, tmp_path: Path, private_tmp: Path) -> None:
    """In a fresh process (whose caches hold no compiled solver), with an empty cache."""
    cache = tmp_path / "cache"
    env = {**os.environ, "ADMISSIBLE_JIT": value, "ADMISSIBLE_JIT_CACHE": str(cache), "TMPDIR": str(private_tmp)}
    argv = [sys.executable, "-m", "admissible_energy.studies.cli", *SWEEP[:-1], str(tmp_path / "sweep")]
    done = subprocess.run(argv, env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0 and done.stderr == "", done.stderr
    # The cache may keep Functions that are not compiled; no compiled one.
    assert not cache.exists() or list(cache.glob("*.compiled.casadi")) == [], "a compiled Function was saved"
    assert os.listdir(private_tmp) == []


def test_an_empty_thread_count_is_unset_and_kept(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("OMP_NUM_THREADS", "")
    with single_threaded_environment():
        assert os.environ["OMP_NUM_THREADS"] == "1"
    assert os.environ["OMP_NUM_THREADS"] == ""


def test_the_error_derives_from_input_error(monkeypatch: pytest.MonkeyPatch) -> None:
    from admissible_energy.dynamics.errors import InputError

    monkeypatch.setenv("ADMISSIBLE_JIT", "perhaps")
    with pytest.raises(EnvironmentValueError) as info:
        compiler.default_jit()
    assert isinstance(info.value, InputError) and "\n" not in str(info.value)


# --- a C compiler that fails ----------------------------------------------------------------------------

#: Shell scripts standing for ``gcc``, the line the sweep warns with (``None``: no line).
FAKE_COMPILERS = [
    ("exits 1", "exit 1", "exits with status 1 for --version"),
    ("prints garbage", "echo 'no compiler here'", "prints no version number for --version"),
    ("prints bytes", r"printf '\377\376\n'", "prints no version number for --version"),
    ("cannot compile", 'if [ "$1" = --version ]; then echo "gcc (fake) 12.2.0"; exit 0; fi; exit 1', None),
    ("writes no library", 'if [ "$1" = --version ]; then echo "gcc (fake) 12.2.0"; exit 0; fi; '
                          'echo "fake: cannot write the library" >&2; exit 0', None),
]


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="a shell script as gcc")
@pytest.mark.parametrize(("script", "warning"), [c[1:] for c in FAKE_COMPILERS], ids=[c[0] for c in FAKE_COMPILERS])
def test_a_failing_compiler_is_no_compiler(script: str, warning: str | None, private_tmp: Path, tmp_path: Path) -> None:
    """The sweep runs uncompiled on the process backend (the workers meet the compiler
    too), saves nothing to the cache and leaves nothing in its temporary folder."""
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    gcc = bin_dir / "gcc"
    gcc.write_text(f"#!/bin/sh\n{script}\n")
    gcc.chmod(0o755)
    cache = tmp_path / "cache"
    env = {**os.environ, "PATH": f"{bin_dir}{os.pathsep}{os.environ.get('PATH', '')}", "TMPDIR": str(private_tmp),
           "ADMISSIBLE_JIT_CACHE": str(cache)}
    argv = [sys.executable, "-m", "admissible_energy.studies.cli", "sweep", "--angles", "30:40:2", "--upper-link",
            "0.1", "--lower-link", "0.1", "--starts", "1", "--backend", "processes", "--workers", "2", "--no-plots",
            "--output", str(tmp_path / "sweep")]
    done = subprocess.run(argv, env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert "Traceback" not in done.stderr and "2 tasks (0 resumed, 2 run, 0 without a verified optimum)" in done.stdout
    if warning is None:
        assert done.stderr == ""
    else:
        assert done.stderr.count("\n") == 1 and done.stderr.startswith(f"admissible: warning: gcc at {gcc} {warning}")
    assert not cache.exists() or list(cache.glob("*.compiled.casadi")) == []
    assert os.listdir(private_tmp) == []


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="a shell script as gcc")
def test_a_compile_that_fails_falls_back_to_the_virtual_machine(tmp_path: Path,
                                                                monkeypatch: pytest.MonkeyPatch) -> None:
    import casadi as ca
    import numpy as np

    gcc = tmp_path / "gcc"
    gcc.write_text(f"#!/bin/sh\n{FAKE_COMPILERS[3][1]}\n")
    gcc.chmod(0o755)
    monkeypatch.setenv("PATH", f"{tmp_path}{os.pathsep}{os.environ.get('PATH', '')}")
    monkeypatch.setenv("ADMISSIBLE_JIT_CACHE", str(tmp_path / "cache"))
    monkeypatch.setattr(compiler, "_FAILED", set())
    assert compiler.jit_available() == ""

    def build(options: dict) -> ca.Function:
        x = ca.SX.sym("x", 2)
        return ca.Function("cubic", [x], [ca.sumsqr(x) * x[0]], options)

    function = jit.compiled("cubic", "fails", build)
    assert float(function(np.array([1.0, 2.0]))) == pytest.approx(5.0)
    assert "failed to compile" in compiler.jit_available() and compiler.default_jit() is False
    assert not (tmp_path / "cache").exists() or list((tmp_path / "cache").iterdir()) == []


@pytest.mark.parametrize(("value", "count"), [("1", 1), ("1024", 1024), ("0064", 64)])
def test_thread_counts_within_the_range_are_read(value: str, count: int) -> None:
    assert setting("OMP_NUM_THREADS", {"OMP_NUM_THREADS": value}) == count


def test_a_function_that_fails_to_compile_leaves_a_sound_compiler_in_use(tmp_path: Path,
                                                                        monkeypatch: pytest.MonkeyPatch) -> None:
    """A Function the real gcc fails on (here: its library call made to fail; in use, a robot
    NLP too large for CasADi's solver build) runs on the virtual machine, and only it: the
    compiler still compiles the next Function, and ``jit=True`` is still accepted."""
    import casadi as ca
    import numpy as np

    from admissible_energy.dynamics import jit_library
    from admissible_energy.optim.loop import check_jit

    if compiler.jit_available():
        pytest.skip(f"needs a working compiler: {compiler.jit_available()}")
    monkeypatch.setenv("ADMISSIBLE_JIT_CACHE", str(tmp_path / "cache"))
    monkeypatch.setattr(compiler, "_FAILED", set())
    monkeypatch.setattr(jit, "_PROBED", {})
    real = jit_library.compile_library

    def failing_on_big(name, function, path, gcc, flags):
        if name.startswith("too_big"):
            raise jit_library.CompileError("gcc exited with status 1: out of memory")
        return real(name, function, path, gcc, flags)

    monkeypatch.setattr(jit, "compile_library", failing_on_big)

    def build(name: str):
        def make(options: dict) -> ca.Function:
            x = ca.SX.sym("x", 2)
            return ca.Function(name, [x], [ca.sumsqr(x) * x[0]], options)
        return make

    big = jit.compiled("too_big", "fails", build("too_big"))
    assert float(big(np.array([1.0, 2.0]))) == pytest.approx(5.0) and big.class_name() == "SXFunction"
    assert compiler.jit_available() == ""
    check_jit(True)
    small = jit.compiled("small", "compiles", build("small"))
    assert small.class_name() != "SXFunction" and float(small(np.array([1.0, 2.0]))) == pytest.approx(5.0)

    def solver_build(options: dict) -> ca.Function:
        if options:
            raise RuntimeError("CasADi: the generated code failed to compile")
        return build("solver")({})

    assert float(jit.compiled("too_big_solver", "fails", solver_build, solver=True)(np.array([1.0, 2.0]))) == 5.0
    assert compiler.jit_available() == ""
