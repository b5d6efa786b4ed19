"""MuJoCo as the toolkit runs it: its OpenGL variable checked first, its log kept out of the working folder.

- ``MUJOCO_GL`` chooses MuJoCo's OpenGL backend; MuJoCo reads it when it is imported and
  an unknown value makes that import raise a ``RuntimeError`` with a traceback.
  :func:`check_gl_variable` reads it before MuJoCo is imported and raises a one-line
  :class:`~dynamics.errors.InputError` naming the variable, its value and the values
  MuJoCo accepts on this system. Where it is unset and there is no display, a headless
  backend is chosen (:func:`choose_headless_gl`) instead of GLFW, which would print
  warnings about the missing display.
- MuJoCo appends every warning no handler takes (an unstable acceleration outside a
  stepped run, a model compiler's note) to ``MUJOCO_LOG.TXT`` in the working folder and
  prints it on the console: a run from a checkout would leave the file in the
  repository, and the printed text would break a command's one-line errors and its JSON
  output. :func:`route_log` points MuJoCo's log file (its ``mjLogConfig``) at
  a file of this process in the temporary folder (:func:`log_path`; forked workers
  append to it), prints nothing, and removes the file when the process ends. The
  toolkit needs none of the text: a diverged simulation is detected from MuJoCo's warning
  counters (:func:`dynamics.simulation.stepper.check_state`) and reported in one line.

Both run when :mod:`dynamics.simulation` is imported, before any of its modules imports MuJoCo.
"""

from __future__ import annotations

import atexit
import contextlib
import os
import sys
import tempfile
from pathlib import Path
from typing import MutableMapping

from ..environment import setting

#: The file MuJoCo logs to, once :func:`route_log` has run here or in the process this one was forked from.
_routed: Path | None = None


def check_gl_variable() -> None:
    """Raise an :class:`InputError` if ``MUJOCO_GL`` holds a value MuJoCo's import would
    refuse (parsed where every environment value is, :mod:`dynamics.environment`)."""
    setting("MUJOCO_GL")


def log_path() -> Path | None:
    """The file MuJoCo logs to (``None`` before :func:`route_log`); a forked worker's is its parent's."""
    return _routed


def route_log() -> Path:
    """Point MuJoCo's log at a file of this process in the temporary folder, with nothing
    printed; returns the path.

    MuJoCo creates the file only when it logs something. Forked workers inherit the
    setting and append to the same file; the process that routed the log removes the
    file when it ends (a forkserver's workers end before their server does).
    """
    import mujoco

    global _routed
    path = Path(tempfile.gettempdir()) / f"admissible-mujoco-{os.getpid()}.log"
    config = mujoco.MjLogConfig.get()
    config.logto_console = False
    config.logto_file = True
    config.logfile = str(path)
    config.set()
    # A forked child inherits this handler; it must leave its parent's file alone.
    atexit.register(_remove, path, os.getpid())
    _routed = path
    return path


def _remove(path: Path, owner: int) -> None:
    if os.getpid() == owner:
        with contextlib.suppress(OSError):
            path.unlink()


#: Headless OpenGL backends of MuJoCo on Linux, most capable first, with their library.
HEADLESS_GL = (("egl", "EGL"), ("osmesa", "OSMesa"))


def choose_headless_gl(environ: MutableMapping[str, str] | None = None) -> str | None:
    """Where ``MUJOCO_GL`` is unset on Linux and there is no display (neither ``DISPLAY``
    nor ``WAYLAND_DISPLAY``), set it to the first backend of :data:`HEADLESS_GL` whose
    library is installed, else to ``disable`` (no rendering: an animation is drawn with
    matplotlib); returns the value set, or ``None`` where nothing changed.

    MuJoCo's default backend, GLFW, needs a display: without one it prints two warnings
    on stderr before it fails, and a command's output is no place for them. MuJoCo reads
    the variable when it is imported, so this runs before (:func:`prepare`).
    """
    environ = os.environ if environ is None else environ
    if not sys.platform.startswith("linux") or environ.get("MUJOCO_GL", "").strip():
        return None
    if environ.get("DISPLAY") or environ.get("WAYLAND_DISPLAY"):
        return None
    import ctypes.util

    value = next((name for name, library in HEADLESS_GL if ctypes.util.find_library(library)), "disable")
    environ["MUJOCO_GL"] = value
    return value


def prepare() -> None:
    """Check ``MUJOCO_GL`` (choosing a headless backend where it is unset and there is no
    display) and route MuJoCo's log, once per process tree (see the module docstring)."""
    check_gl_variable()
    if "mujoco" not in sys.modules:
        choose_headless_gl()
    if _routed is None:
        route_log()
