"""Just-in-time compilation of CasADi Functions with the system C compiler (optional).

CasADi's shell JIT writes C code for a Function, compiles it with ``gcc`` and loads the
library: evaluations run three to four times faster than CasADi's virtual machine, after
a compile of a second or more per Function in every process (CasADi keeps no cache).
The files go to one scratch folder per process, removed at exit once the caches holding
the compiled Functions (registered with :func:`register_cache`) are cleared. A solver's
(``nlpsol``) generated C goes to the working directory whatever its options say, so
solvers are built inside :func:`in_jit_folder`.
"""

from __future__ import annotations

import atexit
import contextlib
import functools
import gc
import os
import shutil
import tempfile
import threading
from typing import Callable, Iterator, Sequence

_CACHES: list[Callable[[], None]] = []
_CHDIR_LOCK = threading.Lock()


def jit_available() -> str:
    """Empty if Functions can be compiled here, else the reason."""
    return "" if shutil.which("gcc") else "no gcc on PATH (the C compiler CasADi's shell JIT calls)"


def register_cache(clear: Callable[[], None]) -> None:
    """Have ``clear`` (a cache's ``cache_clear``) called at exit, before the folder goes."""
    _CACHES.append(clear)


def jit_options(name: str, flags: Sequence[str] = ("-O3",)) -> dict:
    """CasADi options that compile a Function (or a solver's Functions) with ``gcc flags``.

    CasADi's own clean-up is off: it would look for the sources of solvers in the working
    directory of the moment; the folder goes as a whole at exit instead.
    """
    return {"jit": True, "compiler": "shell", "jit_name": name, "jit_cleanup": False,
            "jit_options": {"flags": list(flags), "verbose": False, "directory": _jit_folder() + os.sep}}


@contextlib.contextmanager
def in_jit_folder() -> Iterator[None]:
    """Within the block, the working directory is the JIT folder (one thread at a time):
    build compiled solvers here, so that their generated C lands in the folder."""
    with _CHDIR_LOCK:
        previous = os.getcwd()
        os.chdir(_jit_folder())
        try:
            yield
        finally:
            os.chdir(previous)


@functools.cache
def _jit_folder() -> str:
    """Per-process scratch folder of the generated C and libraries, removed at exit."""
    folder = tempfile.mkdtemp(prefix="admissible-jit-")
    atexit.register(_remove_jit_folder, folder)
    return folder


def _remove_jit_folder(folder: str) -> None:
    """Drop the cached compiled Functions, then the folder with everything in it."""
    for clear in _CACHES:
        clear()
    gc.collect()
    shutil.rmtree(folder, ignore_errors=True)
