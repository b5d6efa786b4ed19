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
#: Prefix of a compile's scratch folder in the cache (hidden; a killed compile's is removed
#: later by :func:`remove_stale_scratch`).
SCRATCH_PREFIX = ".compiling-"


class CompileError(RuntimeError):
    """gcc failed to compile or link a Function's C code (its message: gcc's last lines)."""


class CodegenError(CompileError):
    """CasADi could not generate C code for a Function (a fault of that Function alone)."""


def load_library(name: str, path: Path) -> ca.Function | None:
    """The Function ``name`` of the library at ``path``, or None where there is none or it
    cannot be loaded (a file of another machine, one cut short: an ELF file shorter than
    its own section table says, which ``dlopen`` would map and then fault on)."""
    if not path.is_file() or not _complete(path):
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
    path.parent.mkdir(parents=True, exist_ok=True)
    # The scratch folder beside the entry: the final rename stays on one file system.
    with tempfile.TemporaryDirectory(dir=path.parent, prefix=f"{SCRATCH_PREFIX}{name}-") as scratch:
        source = Path(scratch) / f"{name}.c"
        try:
            generator = ca.CodeGenerator(source.name)
            generator.add(_named(name, function))
            generator.generate(scratch + os.sep)
        except RuntimeError as exc:
            raise CodegenError(f"no C code for {name!r}: {str(exc).strip().splitlines()[-1:]}") from exc
        library = Path(scratch) / f"{name}.so"
        _run([gcc, *flags, "-shared", "-fPIC", "-o", str(library), str(source), "-lm"])
        if not library.is_file():  # a compiler that exits 0 and writes nothing
            raise CompileError(f"gcc wrote no library for {name!r}")
        with open(library, "rb") as written:
            os.fsync(written.fileno())  # whole on disk before it is given the entry's name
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


def _complete(path: Path) -> bool:
    """Whether a 64-bit ELF file is as long as its section header table says (files of any
    other kind pass: ``dlopen`` refuses them cleanly)."""
    try:
        with open(path, "rb") as f:
            header = f.read(64)
        size = path.stat().st_size
    except OSError:
        return False
    if header[:4] != b"\x7fELF":
        return True
    if len(header) < 64:
        return False
    if header[4] != 2:  # 32-bit: not checked
        return True
    order = "little" if header[5] == 1 else "big"
    table = int.from_bytes(header[0x28:0x30], order)
    entry, count = int.from_bytes(header[0x3A:0x3C], order), int.from_bytes(header[0x3C:0x3E], order)
    return size >= table + entry * count


def remove_stale_scratch(folder: Path) -> None:
    """Remove compile scratch folders in ``folder`` older than :data:`COMPILE_TIMEOUT_S`
    (left by a compile killed before it ended)."""
    import shutil
    import time

    for entry in folder.glob(f"{SCRATCH_PREFIX}*"):
        with contextlib.suppress(OSError):
            if time.time() - entry.stat().st_mtime > COMPILE_TIMEOUT_S:
                shutil.rmtree(entry, ignore_errors=True)
