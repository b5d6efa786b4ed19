"""A Function compiled into a shared library of its own, kept in the cache, loaded with ``external``.

A serialised JIT-compiled Function (CasADi's ``jit_serialize: embed``) carries its
symbolic graph beside its machine code: loading one reads and rebuilds the graph, about
11 ms per MB (a Newton polish's Function, with the Hessians of T_a, is 4 to 10 MB: 40 to
110 ms, in every process that uses it), and writes the library back into the scratch
folder of the process that compiled it before loading it there, which another process
may have removed as an orphan meanwhile. Here the Function's C code
(:class:`casadi.CodeGenerator`) is compiled by ``gcc`` into a shared library written
atomically into the cache; a process loads it where it lies with :func:`casadi.external`
(``dlopen``: about a millisecond, nothing written anywhere). Solvers (``nlpsol``) are not
plain Functions and keep the serialised form (:func:`dynamics.jit.compiled`).
"""

from __future__ import annotations

import contextlib
import os
import subprocess
import tempfile
from collections.abc import Sequence
from pathlib import Path

import casadi as ca

#: Longest a compile may take, s (the largest here take a few seconds).
COMPILE_TIMEOUT_S = 600.0


class CompileError(RuntimeError):
    """gcc failed to compile or link a Function's C code (its message: gcc's last lines)."""


def load_library(name: str, path: Path) -> ca.Function | None:
    """The Function ``name`` of the library at ``path``, or None where there is none or it
    cannot be loaded (a file of another machine, half-written by a killed run)."""
    if not path.is_file():
        return None
    try:
        function = ca.external(name, str(path))
    except RuntimeError:
        return None
    with contextlib.suppress(OSError):
        os.utime(path)  # the time of last use, by which old entries are removed
    return function


def compile_library(name: str, function: ca.Function, path: Path, gcc: str, flags: Sequence[str]) -> ca.Function:
    """Compile ``function`` (renamed ``name`` where it is named otherwise) with ``gcc
    flags`` into the shared library ``path`` (written atomically: a process loading it
    meanwhile finds the old file or the whole new one) and load it from there.

    Raises
    ------
    CompileError
        Where gcc fails (the caller falls back to the virtual machine).
    """
    function = _named(name, function)
    path.parent.mkdir(parents=True, exist_ok=True)
    # The scratch folder beside the entry: the final rename stays on one file system.
    with tempfile.TemporaryDirectory(dir=path.parent, prefix=f".{name}-") as scratch:
        source = Path(scratch) / f"{name}.c"
        generator = ca.CodeGenerator(source.name)
        generator.add(function)
        generator.generate(scratch + os.sep)
        library = Path(scratch) / f"{name}.so"
        _run([gcc, *flags, "-shared", "-fPIC", "-o", str(library), str(source), "-lm"])
        if not library.is_file():  # a compiler that exits 0 and writes nothing
            raise CompileError(f"gcc wrote no library for {name!r}")
        os.replace(library, path)
    loaded = load_library(name, path)
    if loaded is None:
        raise CompileError(f"the library gcc made for {name!r} does not load")
    return loaded


def _named(name: str, function: ca.Function) -> ca.Function:
    """``function`` under the name ``name`` (the symbol :func:`casadi.external` looks up)."""
    if function.name() == name:
        return function
    inputs = function.sx_in() if function.is_a("SXFunction") else function.mx_in()
    return ca.Function(name, inputs, function.call(inputs), function.name_in(), function.name_out(), {"cse": True})


def _run(command: list[str]) -> None:
    try:
        done = subprocess.run(command, capture_output=True, check=False, timeout=COMPILE_TIMEOUT_S,
                              stdin=subprocess.DEVNULL)
    except (OSError, subprocess.SubprocessError) as exc:
        raise CompileError(f"gcc could not be run: {exc}") from exc
    if done.returncode != 0:
        tail = done.stderr.decode("utf-8", errors="replace").strip().splitlines()[-3:]
        raise CompileError(f"gcc exited with status {done.returncode}: {' | '.join(tail)}")
