"""The system C compiler the JIT of :mod:`dynamics.jit` calls: whether there is one that works.

A compiler is one that answers ``gcc --version`` (exit status 0, a version number on its
first line) within :data:`COMPILER_TIMEOUT_S`. Where there is none, or where it failed to
compile, link or load a Function in this process and a Function of one operation too
(:func:`mark_failed`), CasADi's virtual machine runs the same Functions, uncompiled
(:func:`dynamics.jit.compiled`).
:func:`default_jit` says whether to compile by default: where a compiler answers and
``ADMISSIBLE_JIT`` is not off.
"""

from __future__ import annotations

import functools
import os
import re
import shutil
import subprocess

from .environment import setting

#: Longest wait for ``gcc --version``, s (a compiler answers in milliseconds).
COMPILER_TIMEOUT_S = 10.0
#: A version number on the first line of ``gcc --version`` ("gcc (Debian 12.2.0-14) 12.2.0").
_VERSION = re.compile(r"\d+\.\d+")
#: Compilers of this process that failed to compile a Function: not called again.
_FAILED: set[str] = set()


def jit_available() -> str:
    """Empty if Functions can be compiled here, else the reason."""
    gcc, _, reason = _compiler(_search_path())
    if not reason and gcc in _FAILED:
        return f"no working compiler: gcc at {gcc} failed to compile a Function in this process"
    return reason


def gcc_path() -> str:
    """The path of the gcc on ``PATH`` (empty where there is none)."""
    return _compiler(_search_path())[0]


def gcc_version() -> str:
    """The first line of ``gcc --version`` (empty where no compiler answers): part of the
    name of every compiled cache entry."""
    return _compiler(_search_path())[1]


def mark_failed(gcc: str) -> None:
    """Record that the compiler at ``gcc`` failed to compile a Function: it is not called
    again in this process (:func:`jit_available` says so)."""
    _FAILED.add(gcc)


def _search_path() -> str:
    """Where ``gcc`` is looked for: the folders of ``PATH`` (searched, not parsed)."""
    return os.environ.get("PATH", os.defpath)


@functools.lru_cache(maxsize=4)
def _compiler(path: str) -> tuple[str, str, str]:
    """``(gcc, first line of its --version, "")`` for the gcc on ``path``, or
    ``(gcc, "", reason)`` where there is none or it does not answer as a compiler."""
    # Once per PATH: searching it and asking the compiler take milliseconds, a compiled
    # optimisation about as long.
    gcc = shutil.which("gcc", path=path) or ""
    if not gcc:
        return "", "", "no gcc on PATH (the C compiler CasADi's shell JIT calls)"
    try:
        done = subprocess.run([gcc, "--version"], capture_output=True, check=False, timeout=COMPILER_TIMEOUT_S,
                              stdin=subprocess.DEVNULL)
    except subprocess.TimeoutExpired:
        return gcc, "", f"gcc at {gcc} did not answer --version within {COMPILER_TIMEOUT_S:g} s"
    except (OSError, subprocess.SubprocessError) as exc:
        return gcc, "", f"gcc at {gcc} cannot be run ({getattr(exc, 'strerror', None) or exc})"
    lines = done.stdout.decode("utf-8", errors="replace").splitlines()
    first = lines[0].strip() if lines else ""
    if done.returncode != 0:
        return gcc, "", f"gcc at {gcc} exits with status {done.returncode} for --version"
    if not _VERSION.search(first):
        return gcc, "", f"gcc at {gcc} prints no version number for --version (first line {first[:40]!r})"
    return gcc, first, ""


def compiler_problem() -> str:
    """Why the gcc on PATH cannot compile, where there is one that does not answer as a
    compiler; empty where it does, or where there is none (the usual case without a C
    toolchain, which needs no mention)."""
    return jit_available() if gcc_path() else ""


def default_jit() -> bool:
    """Whether to compile by default: a compiler answers and ``ADMISSIBLE_JIT`` is not off
    (an :class:`~dynamics.errors.InputError` for a value that is not a yes or no)."""
    return setting("ADMISSIBLE_JIT") is not False and not jit_available()
