"""Figures drawn in a forked child: drawn there, errors raised in the parent as one line,
no child left behind whether it drew, failed, was killed or was never given anything."""

from __future__ import annotations

import os
import signal
from pathlib import Path

import pytest

from admissible_energy.dynamics.errors import RunError
from admissible_energy.dynamics.processes import alive
from admissible_energy.studies.infra import figure_process
from admissible_energy.studies.infra.figure_process import FigureProcess

pytestmark = pytest.mark.skipif(not figure_process.FORK, reason="needs os.fork")


def _write_pid(path: Path) -> None:
    path.write_text(str(os.getpid()))


def test_the_child_draws_what_it_is_sent(tmp_path: Path) -> None:
    out = tmp_path / "pid.txt"
    with FigureProcess(_write_pid) as figures:
        child = figures._pid
        figures.draw(out)
    assert int(out.read_text()) == child != os.getpid()
    assert not alive(child)


def test_a_failed_figure_is_the_parents_one_line_error(tmp_path: Path) -> None:
    def fail(_: object) -> None:
        raise ValueError("no font")

    with FigureProcess(fail) as figures, pytest.raises(RunError) as info:
        figures.draw(None)
    assert str(info.value) == "the figures could not be drawn: ValueError: no font"


def test_a_run_error_keeps_its_message(tmp_path: Path) -> None:
    def fail(_: object) -> None:
        raise RunError("figure 'x.png' could not be drawn: OSError: disk full")

    with FigureProcess(fail) as figures, pytest.raises(RunError, match=r"^figure 'x.png' could not be drawn"):
        figures.draw(None)


def test_a_killed_child_is_reported(tmp_path: Path) -> None:
    with FigureProcess(_write_pid) as figures:
        os.kill(figures._pid, signal.SIGKILL)
        with pytest.raises(RunError, match="ended without writing them"):
            figures.draw(tmp_path / "pid.txt")
    assert not (tmp_path / "pid.txt").exists()


def test_a_child_never_given_anything_is_ended(tmp_path: Path) -> None:
    with pytest.raises(KeyboardInterrupt), FigureProcess(_write_pid) as figures:
        child = figures._pid
        raise KeyboardInterrupt
    assert not alive(child)
    assert list(tmp_path.iterdir()) == []


def test_without_fork_the_parent_draws(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setattr(figure_process, "FORK", False)
    with FigureProcess(_write_pid) as figures:
        figures.draw(tmp_path / "pid.txt")
    assert int((tmp_path / "pid.txt").read_text()) == os.getpid()


def test_without_fork_a_failed_figure_is_the_same_one_line_error(monkeypatch: pytest.MonkeyPatch) -> None:
    def fail(_: object) -> None:
        raise ValueError("no font")

    monkeypatch.setattr(figure_process, "FORK", False)
    with FigureProcess(fail) as figures, pytest.raises(RunError) as info:
        figures.draw(None)
    assert str(info.value) == "the figures could not be drawn: ValueError: no font"


def _slow_write(path: Path) -> None:
    import time

    time.sleep(0.8)
    path.write_text("late")


def test_an_interrupt_while_the_child_draws_ends_it_at_once(tmp_path: Path) -> None:
    import time

    def interrupt(*_: object) -> None:
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGALRM, interrupt)
    out = tmp_path / "late.txt"
    try:
        with FigureProcess(_slow_write) as figures:
            child = figures._pid
            signal.setitimer(signal.ITIMER_REAL, 0.2)
            with pytest.raises(KeyboardInterrupt):
                figures.draw(out)
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
    assert not alive(child)
    # A child left to finish would write its file 0.8 s into the drawing.
    time.sleep(1.0)
    assert not out.exists()


_ORPHAN = """
import os, sys, time
from pathlib import Path
sys.path.insert(0, {root!r})
from tests.test_figure_process import _slow_write
from admissible_energy.studies.infra.figure_process import FigureProcess
figures = FigureProcess(_slow_write)
print(figures._pid, flush=True)
figures.draw(Path({out!r}))
"""


def test_a_child_dies_with_its_killed_parent(tmp_path: Path) -> None:
    import subprocess
    import sys
    import time

    out = tmp_path / "late.txt"
    root = str(Path(__file__).resolve().parents[1])
    parent = subprocess.Popen([sys.executable, "-c", _ORPHAN.format(root=root, out=str(out))],
                              stdout=subprocess.PIPE, text=True, cwd=root)
    child = int(parent.stdout.readline())
    time.sleep(0.3)
    parent.kill()
    parent.wait()
    time.sleep(1.0)
    assert _gone(child)
    assert not out.exists()


def _gone(pid: int) -> bool:
    """Ended: no such process, or a zombie its new parent has not reaped yet."""
    try:
        with open(f"/proc/{pid}/stat", encoding="ascii") as handle:
            return handle.read().rsplit(")", 1)[1].split()[0] == "Z"
    except FileNotFoundError:
        return True


def test_a_child_that_hangs_is_stopped_and_reported(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    import time

    monkeypatch.setattr(figure_process, "DRAW_TIMEOUT_S", 0.3)
    out = tmp_path / "late.txt"
    with FigureProcess(_slow_write) as figures:
        child = figures._pid
        with pytest.raises(RunError, match=r"did not finish within 0.3 s; it was stopped$"):
            figures.draw(out)
    assert not alive(child)
    time.sleep(1.0)
    assert not out.exists()
