"""Figures drawn in a forked child: drawn there, errors raised in the parent as one line,
no child left behind whether it drew, failed, was killed or was never given anything."""

from __future__ import annotations

import os
import signal
from pathlib import Path

import pytest

from dynamics.errors import RunError
from dynamics.processes import alive
from studies import figure_process
from studies.figure_process import FigureProcess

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
