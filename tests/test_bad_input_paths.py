"""Paths that are no file names or lead nowhere: a NUL byte, a symbolic link that loops.

The robot card's ``robot.urdf``, ``--robot`` itself and every other file option give one
line naming the path and the problem, exit code 2, no traceback, and create nothing.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path
from typing import Callable

import pytest

from badinput import EVALUATE, UNUSED_DIR, Bad, assert_one_line_error
from admissible_energy.dynamics.errors import RobotCardError
from admissible_energy.dynamics.robot.card import builtin_card_path, load_card

ROBOT = ("evaluate", "--q", "knee=0", "--angle", "30", "--robot")
LOOP = "Too many levels of symbolic links"


def _card(tmp_path: Path, urdf: str) -> Path:
    """A copy of the rover's card whose ``robot.urdf`` is ``urdf`` (TOML string syntax)."""
    folder = tmp_path / "rover"
    shutil.copytree(builtin_card_path("rocker_bogie").parent, folder, ignore=shutil.ignore_patterns("__pycache__"))
    card = folder / "card.toml"
    text = card.read_text(encoding="utf-8")
    assert 'urdf = "robot.urdf"' in text
    card.write_text(text.replace('urdf = "robot.urdf"', f"urdf = {urdf}"), encoding="utf-8")
    return card


def _loop(folder: Path, name: str) -> Path:
    link = folder / name
    link.symlink_to(name)
    return link


def _urdf_loop(tmp: Path) -> Path:
    card = _card(tmp, '"looping.urdf"')
    _loop(card.parent, "looping.urdf")
    return card


def _urdf_in_a_looping_folder(tmp: Path) -> Path:
    card = _card(tmp, '"meshes/robot.urdf"')
    _loop(card.parent, "meshes")
    return card


URDF_CASES = [
    ("URDF a symlink loop", _urdf_loop, ("URDF file", "looping.urdf' cannot be read: " + LOOP)),
    ("URDF name with a NUL", lambda tmp: _card(tmp, r'"robot\u0000.urdf"'),
     ("robot.urdf 'robot\\x00.urdf' is not a file name (it holds a NUL byte)",)),
    ("URDF in a looping folder", _urdf_in_a_looping_folder, ("robot.urdf' cannot be read: " + LOOP,)),
    ("--robot a symlink loop", lambda tmp: _loop(tmp, "card.toml"), ("card file", "card.toml' cannot be read: " + LOOP)),
    ("--robot a looping name", lambda tmp: _loop(tmp, "rover"), ("card file", "rover' cannot be read: " + LOOP)),
    ("--robot with a NUL", lambda tmp: str(tmp / "card\0.toml"), ("card path", "is not a file name (it holds a NUL byte)")),
]


@pytest.mark.parametrize(("make", "message"), [c[1:] for c in URDF_CASES], ids=[c[0] for c in URDF_CASES])
def test_a_robot_path_that_leads_nowhere(make: Callable[[Path], Path | str], message: tuple[str, ...], tmp_path: Path,
                                         run_cli: Callable) -> None:
    card = make(tmp_path)
    before = sorted(p.name for p in tmp_path.rglob("*"))
    with pytest.raises(RobotCardError) as info:
        load_card(card)
    assert all(part in str(info.value) for part in message) and "\n" not in str(info.value), info.value
    run = run_cli([*ROBOT, str(card)])
    assert_one_line_error(run.code, run.out, run.err, Bad("", (), message))
    sweep = run_cli(["sweep", "--robot", str(card), "--angles", "30", "--backend", "serial", "--output", UNUSED_DIR])
    assert_one_line_error(sweep.code, sweep.out, sweep.err, Bad("", (), message))
    assert sorted(p.name for p in tmp_path.rglob("*")) == before
    assert not os.path.exists(UNUSED_DIR)


NUL = "bad\0name"
SWEEP = ("sweep", "--angles", "30", "--upper-link", "0.1", "--lower-link", "0.1", "--starts", "1", "--backend",
         "serial", "--no-plots")
OTHER_CASES = [
    Bad("sweep --output", (*SWEEP, "--output", NUL), ("--output 'bad\\x00name' is not a file name (it holds a NUL byte)",)),
    Bad("sweep --platform", (*SWEEP, "--output", UNUSED_DIR, "--platform", NUL), ("platform path 'bad\\x00name'",)),
    Bad("simulate --sim-params", ("simulate", "--q", "45,45,-45,-45", "--angle", "25", "--sim-params", NUL),
        ("simulation parameters path 'bad\\x00name' is not a file name",)),
    Bad("simulate --output", ("simulate", "--q", "45,45,-45,-45", "--angle", "25", "--output", NUL),
        ("--output 'bad\\x00name' is not a file name",)),
    Bad("mjcf --output", ("mjcf", "--output", NUL), ("--output 'bad\\x00name' is not a file name",)),
    Bad("thesis-card --output", ("thesis-card", "--output", NUL), ("--output 'bad\\x00name' is not a file name",)),
    Bad("table-5-1 --output", ("table-5-1", "--output", NUL), ("--output 'bad\\x00name' is not a file name",)),
    Bad("validate --output", ("validate", "--grid", "tiny", "--output", NUL), ("--output 'bad\\x00name' is not a file name",)),
    Bad("evaluate --ensemble", (*EVALUATE, "--ensemble", NUL), ("ensemble path 'bad\\x00name' is not a file name",)),
    Bad("sweep into a looping folder", (*SWEEP, "--output", "{tmp}/loop"), ("--output", "loop' cannot be created: " + LOOP)),
    Bad("sweep into a file", (*SWEEP, "--output", "{tmp}/file"), ("--output", "file' cannot be created: it exists and "
                                                                 "is not a folder")),
    Bad("urdf into a new folder", ("urdf", "--output", "{tmp}/newdir/"),
        ("--output", "newdir/' ends in '/', so it names a folder; give a file name",)),
    Bad("mjcf into a new folder", ("mjcf", "--output", "{tmp}/new/dir/"), ("dir/' ends in '/', so it names a folder",)),
]


@pytest.mark.parametrize("case", OTHER_CASES, ids=[c.name for c in OTHER_CASES])
def test_every_file_option_names_a_path_that_leads_nowhere(case: Bad, tmp_path: Path, run_cli: Callable) -> None:
    _loop(tmp_path, "loop")
    (tmp_path / "file").write_text("")
    run = run_cli([a.replace("{tmp}", str(tmp_path)) for a in case.argv])
    assert_one_line_error(run.code, run.out, run.err, case)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file", "loop"]
    assert not os.path.exists(UNUSED_DIR)
