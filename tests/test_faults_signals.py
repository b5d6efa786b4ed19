"""A process-backend sweep ended by a signal, and what its processes leave in the temporary folder.

Ctrl-C (SIGINT) and SIGTERM end the command alike: one line, ``admissible: interrupted;
finished results are kept``, exit code 128 plus the signal's number, the rows written so
far kept. After any end, SIGKILL included, no process of the run remains and its private
temporary folder (``TMPDIR``, set by each test) is empty: the worker server's socket folder
and the compiler's scratch folders are gone. Folders that killed runs left are removed by
the next run, never a live run's.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import uuid
from pathlib import Path
from typing import Iterator

import pytest

from test_faults import GRID, _marked, _rows_written, _wait

from admissible_energy.dynamics.processes import JIT_PREFIX, WORKER_SERVER_PREFIX, alive, process_start_time

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")

INTERRUPTED = "admissible: interrupted; finished results are kept\n"


@pytest.fixture
def private_tmp() -> Iterator[Path]:
    """A temporary folder of the test's own, short enough for a socket path in it (108 bytes)."""
    folder = Path(tempfile.mkdtemp(prefix="adm-", dir="/tmp"))
    yield folder
    shutil.rmtree(folder, ignore_errors=True)


def _sweep(out: Path, platform_file: Path, starts: str = "2") -> list[str]:
    return [sys.executable, "-m", "admissible_energy.studies.cli", "sweep", *GRID, "--starts", starts,
            "--backend", "processes", "--workers", "2", "--platform", str(platform_file), "--no-plots",
            "--output", str(out)]


@pytest.fixture(scope="module")
def platform_file(tmp_path_factory) -> Path:
    from admissible_energy.dynamics.platform import default_platform_path

    path = tmp_path_factory.mktemp("platform") / "platform.toml"
    shutil.copy(default_platform_path(), path)
    return path


@pytest.mark.parametrize(("signum", "code", "err"), [
    (signal.SIGINT, 130, INTERRUPTED),
    (signal.SIGTERM, 143, INTERRUPTED),
    (signal.SIGKILL, -signal.SIGKILL, ""),
], ids=["SIGINT", "SIGTERM", "SIGKILL"])
def test_a_signal_ends_a_sweep_leaving_its_rows_and_nothing_else(signum: int, code: int, err: str,
                                                                  platform_file: Path, private_tmp: Path,
                                                                  tmp_path: Path) -> None:
    """The command is stopped after its first rows, given the signal and let go on: the
    signal is the first thing it meets, with most of the grid still to do. Its output is
    read to the end before it is reaped (as a shell's pipeline does), which a worker that
    waited for its owner to be reaped would block for ever."""
    mark = f"admissible-signal-{uuid.uuid4().hex}"
    out = tmp_path / "sweep"
    env = {**os.environ, "TMPDIR": str(private_tmp), "ADMISSIBLE_FAULT_MARK": mark}
    proc = subprocess.Popen(_sweep(out, platform_file), env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    try:
        assert _wait(lambda: _rows_written(out) >= 1 or proc.poll() is not None), "the sweep wrote no rows"
        os.kill(proc.pid, signal.SIGSTOP)
        before = _rows_written(out)
        assert proc.poll() is None and before < 126, "the sweep finished before it could be interrupted"
        os.kill(proc.pid, signum)
        os.kill(proc.pid, signal.SIGCONT)
        stdout, stderr = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == code, stderr
    assert stderr == err and stdout == ""
    assert _wait(lambda: not _marked(mark), timeout=15.0), f"processes left behind: {_marked(mark)}"
    assert sorted(os.listdir(private_tmp)) == [], "left in the temporary folder"
    kept = _rows_written(out)
    assert before <= kept < 126
    resumed = subprocess.run(_sweep(out, platform_file), env=env, capture_output=True, text=True, timeout=300)
    assert resumed.returncode == 0 and resumed.stderr == "", resumed.stderr
    assert f"126 tasks ({kept} resumed, {126 - kept} run" in resumed.stdout
    assert _wait(lambda: not _marked(mark), timeout=15.0)
    assert sorted(os.listdir(private_tmp)) == []


def test_folders_of_killed_runs_are_removed_by_the_next_run_and_live_ones_kept(platform_file: Path,
                                                                                private_tmp: Path,
                                                                                tmp_path: Path) -> None:
    """A run removes the socket and scratch folders of runs that ended without removing
    them (owner gone, or its pid now another process's), and keeps those of live runs and
    every folder it cannot tell the owner of."""
    finished = subprocess.Popen(["true"])
    finished.wait()
    me, started = os.getpid(), process_start_time(os.getpid())
    dead = [f"{WORKER_SERVER_PREFIX}{finished.pid}-{started}-abcdefgh", f"{JIT_PREFIX}{finished.pid}-0-abcdefgh",
            f"{WORKER_SERVER_PREFIX}{me}-{int(started) + 1}-abcdefgh"]  # the pid reused by another process
    kept = [f"{WORKER_SERVER_PREFIX}{me}-{started}-abcdefgh", f"{JIT_PREFIX}{me}-abcdefgh", "pymp-abcdefgh",
            f"{WORKER_SERVER_PREFIX}notapid-abcdefgh"]
    for name in dead + kept:
        (private_tmp / name).mkdir()
        (private_tmp / name / "listener-abcdefgh").write_text("")
    run = subprocess.run(_sweep(tmp_path / "sweep", platform_file, starts="1"), env={**os.environ, "TMPDIR": str(private_tmp)}, capture_output=True, text=True, timeout=300)
    assert run.returncode == 0 and run.stderr == "", run.stderr
    assert sorted(os.listdir(private_tmp)) == sorted(kept)


def test_a_process_that_ended_but_is_not_reaped_is_not_alive() -> None:
    """An ended child its parent has not yet waited for (a zombie) still has its pid; it is
    no longer running, so nothing waits on it (workers for their owner, clean-up of its files)."""
    pid = os.posix_spawn("/bin/true", ["true"], dict(os.environ))
    try:
        assert _wait(lambda: _state(pid) == "Z", timeout=30.0)
        assert not alive(pid)
    finally:
        os.waitpid(pid, 0)
    assert alive(os.getpid())


def _state(pid: int) -> str:
    with open(f"/proc/{pid}/stat", "rb") as handle:
        return handle.read().rsplit(b")", 1)[1].split()[0].decode()


@pytest.mark.parametrize(("signum", "code"), [(signal.SIGINT, 130), (signal.SIGTERM, 143)], ids=["SIGINT", "SIGTERM"])
def test_a_second_signal_ends_a_sweep_at_once(signum: int, code: int, platform_file: Path, private_tmp: Path,
                                              tmp_path: Path) -> None:
    """A second signal 50 ms after the first, while the orderly end waits for the workers,
    ends the command at once: one line, the exit code of the signal, no process or
    folder of it left, its rows resumable."""
    mark = f"admissible-signal-{uuid.uuid4().hex}"
    out = tmp_path / "sweep"
    env = {**os.environ, "TMPDIR": str(private_tmp), "ADMISSIBLE_FAULT_MARK": mark}
    proc = subprocess.Popen(_sweep(out, platform_file), env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    try:
        assert _wait(lambda: _rows_written(out) >= 1 or proc.poll() is not None), "the sweep wrote no rows"
        assert proc.poll() is None, "the sweep finished before it could be interrupted"
        os.kill(proc.pid, signum)
        time.sleep(0.05)
        os.kill(proc.pid, signum)
        stdout, stderr = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == code, stderr
    assert stderr == INTERRUPTED and stdout == ""
    assert _wait(lambda: not _marked(mark), timeout=15.0), f"processes left behind: {_marked(mark)}"
    assert _wait(lambda: os.listdir(private_tmp) == [], timeout=15.0), os.listdir(private_tmp)
    kept = _rows_written(out)
    resumed = subprocess.run(_sweep(out, platform_file), env=env, capture_output=True, text=True, timeout=300)
    assert resumed.returncode == 0 and resumed.stderr == "", resumed.stderr
    assert f"126 tasks ({kept} resumed, {126 - kept} run" in resumed.stdout


#: Ctrl-C as the command line loads: a KeyboardInterrupt raised where it first imports a module.
_INTERRUPT_AT_IMPORT = """
import runpy, sys
AT = [sys.argv[1]]
class Interrupt:
    def find_spec(self, name, path=None, target=None):
        if name in AT:
            AT.clear()
            raise KeyboardInterrupt
sys.meta_path.insert(0, Interrupt())
sys.argv = ["admissible", "evaluate", "--q", "45,45,-45,-45", "--angle", "25"]
runpy.run_module("admissible_energy", run_name="__main__", alter_sys=True)
"""


@pytest.mark.parametrize("module", ["admissible_energy.studies.cli", "admissible_energy.studies.infra.interrupts",
                                    "admissible_energy.dynamics.environment", "admissible_energy.studies.cli.commands",
                                    "admissible_energy.dynamics.indicators"])
def test_ctrl_c_while_the_command_loads_is_one_line(module: str) -> None:
    """Whenever Ctrl-C comes, before the command's handlers are in place too: one line,
    exit code 130, no traceback."""
    done = subprocess.run([sys.executable, "-c", _INTERRUPT_AT_IMPORT, module], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 130 and done.stderr == INTERRUPTED, done.stderr


#: What the ``admissible`` script that pip writes does, with Ctrl-C as it imports a module.
_SCRIPT_INTERRUPTED_AT_IMPORT = _INTERRUPT_AT_IMPORT.replace(
    'runpy.run_module("admissible_energy", run_name="__main__", alter_sys=True)',
    "from {module} import {function}\nsys.exit({function}())")


@pytest.mark.parametrize("module", ["admissible_energy.studies.cli", "admissible_energy.studies.cli.commands"])
def test_ctrl_c_while_the_installed_script_loads_is_one_line(module: str) -> None:
    """The console script's target loads the command line itself, so Ctrl-C while it
    imports is one line too (a script importing the command line directly would print a
    traceback)."""
    import tomllib

    from conftest import ROOT

    target = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]["scripts"]["admissible"]
    where, function = target.split(":")
    script = _SCRIPT_INTERRUPTED_AT_IMPORT.format(module=where, function=function)
    done = subprocess.run([sys.executable, "-c", script, module], capture_output=True, text=True, timeout=120)
    assert done.returncode == 130 and done.stderr == INTERRUPTED, done.stderr


#: An exit handler registered as the command runs (as multiprocessing's is), which
#: signals the process and then waits.
_EXIT_HANDLER_SIGNAL = """
import atexit, os, runpy, signal, sys, time
AT = ["admissible_energy.dynamics.indicators"]
class Register:
    def find_spec(self, name, path=None, target=None):
        if name in AT:
            AT.clear()
            atexit.register(lambda: (os.kill(os.getpid(), signal.{signal}), time.sleep({sleep_s})))
sys.meta_path.insert(0, Register())
sys.argv = ["admissible", "evaluate", "--q", "45,45,-45,-45", "--angle", "25"]
runpy.run_module("admissible_energy", run_name="__main__", alter_sys=True)
"""


def test_a_signal_while_the_command_exits_is_one_line() -> None:
    """SIGINT while the interpreter runs its exit handlers (after the command's output):
    the process ends at once, with one line and exit code 130, instead of a traceback
    from the handler it cut short."""
    done = subprocess.run([sys.executable, "-c", _EXIT_HANDLER_SIGNAL.format(signal="SIGINT", sleep_s=60)],
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 130 and done.stderr == INTERRUPTED, done.stderr
    assert "T_a" in done.stdout


def test_a_signal_after_the_last_exit_handler_is_ignored() -> None:
    """SIGTERM once every exit handler of the command has run, as the interpreter
    finalises (where it would restore the default handler and die of the signal, exit
    code -15): ignored, the process ends with the command's own code and output."""
    script = ("import atexit, os, runpy, signal, sys, time\n"
              "atexit.register(lambda: (os.kill(os.getpid(), signal.SIGTERM), time.sleep(1.0)))\n"
              "sys.argv = ['admissible', 'evaluate', '--q', '45,45,-45,-45', '--angle', '25']\n"
              "runpy.run_module('admissible_energy', run_name='__main__', alter_sys=True)\n")
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0 and done.stderr == "", (done.returncode, done.stderr)
    assert "T_a" in done.stdout


def test_a_killed_calibration_leaves_no_worker_server_folder(private_tmp: Path, tmp_path: Path) -> None:
    """SIGKILL of the calibration's own process alone, its workers at work, three times:
    each time the worker server, which outlives it, removes its socket folder. (A killed
    process closes its end of the server's pipe before it is a zombie; the server, woken
    by that, must not take it for alive.)"""
    from test_faults import _parent

    for attempt in range(3):
        mark = f"admissible-calibrate-{uuid.uuid4().hex}"
        env = {**os.environ, "TMPDIR": str(private_tmp), "ADMISSIBLE_FAULT_MARK": mark}
        argv = [sys.executable, "-m", "admissible_energy.studies.cli", "calibrate", "--output",
                str(tmp_path / f"run{attempt}"), "--workers", "2", "--ensemble-size", "2"]
        proc = subprocess.Popen(argv, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        try:
            def working() -> bool:
                return proc.poll() is not None or any(_parent(pid) not in (proc.pid, os.getpid())
                                                      for pid in _marked(mark) if pid != proc.pid)

            assert _wait(working), "no worker started"
            assert proc.poll() is None, "the calibration ended before it could be killed"
            time.sleep(0.1 * attempt)
            os.kill(proc.pid, signal.SIGKILL)
            proc.wait()
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
        assert _wait(lambda: not _marked(mark), timeout=15.0), f"processes left behind: {_marked(mark)}"
        assert _wait(lambda: os.listdir(private_tmp) == [], timeout=10.0), os.listdir(private_tmp)


def test_a_process_that_is_ending_is_not_alive() -> None:
    """The kernel's flag of a process that has begun to exit counts as its end."""
    from admissible_energy.dynamics import processes

    assert processes.alive(os.getpid())
    real = processes._state
    try:
        processes._state = lambda pid: ("R", processes.PF_EXITING | 0x40)
        assert not processes.alive(os.getpid())
    finally:
        processes._state = real
