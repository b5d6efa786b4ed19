"""Settings the toolkit reads from the environment, each parsed strictly in one place.

``ADMISSIBLE_JIT`` (yes/no)
    Compile the sweeps' solvers with the C compiler (default yes, where one answers).
``ADMISSIBLE_JIT_CACHE`` (folder, or ``0``)
    Where built and compiled Functions are kept; ``0`` keeps none.
``XDG_CACHE_HOME`` (folder)
    The user's cache folder; the default cache is ``admissible/jit`` in it.
``OMP_NUM_THREADS``, ``OPENBLAS_NUM_THREADS``, ``MKL_NUM_THREADS`` (counts)
    Threads of the numerical libraries in each worker process (default 1: the workers
    fill the cores).
``MUJOCO_GL`` (OpenGL backend)
    MuJoCo's rendering backend, read by MuJoCo itself when it is imported (an unknown
    value makes that import fail with a traceback): checked here first, against the
    values MuJoCo accepts on this operating system.

A yes/no is one of ``1/0``, ``true/false``, ``yes/no``, ``on/off`` in any case; a folder
an absolute path; a count a whole number from 1 to :data:`MAX_THREADS` (1024) written in digits. An empty
variable counts as unset. Anything else is an :class:`EnvironmentValueError` (an
:class:`~dynamics.errors.InputError`: exit code 2 on the command line) naming the
variable, its value and the accepted spellings; nothing falls back silently to a default.
"""

from __future__ import annotations

import dataclasses
import os
import platform
from pathlib import Path
from typing import Callable, Mapping, Union

from .errors import InputError

#: Spellings of a yes/no, lower case, and what each means.
FLAG_SPELLINGS = {"1": True, "0": False, "true": True, "false": False, "yes": True, "no": False,
                  "on": True, "off": False}
#: Thread counts of the numerical libraries, read once a worker process imports them.
THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
#: Largest thread count accepted: beyond it the libraries would try to start more threads
#: than any machine has cores (and fail, or exhaust the memory, in each worker).
MAX_THREADS = 1024

#: ``MUJOCO_GL`` values MuJoCo accepts everywhere (after lower-casing and stripping, as it
#: does): its default backend, or rendering turned off ...
GL_ANY_SYSTEM = ("glfw", "enable", "enabled", "on", "true", "1", "disable", "disabled", "off", "false", "0")
#: ... and the backends it accepts on one operating system.
GL_BY_SYSTEM = {"Linux": ("egl", "osmesa", "glx"), "Windows": ("wgl",), "Darwin": ("cgl",)}

Value = Union[bool, Path, int, str]


class EnvironmentValueError(InputError):
    """An environment variable the toolkit reads holds a value it does not accept."""


@dataclasses.dataclass(frozen=True)
class Kind:
    """How the value of one kind of variable is read.

    Attributes
    ----------
    accepted
        The accepted spellings, as the error message lists them.
    parse
        The value of a spelling, or ``None`` for a spelling not accepted.
    """

    accepted: str
    parse: Callable[[str], Value | None]


def _flag(text: str) -> bool | None:
    return FLAG_SPELLINGS.get(text.lower())


def _folder(text: str) -> Path | None:
    # A relative folder would follow the working directory, which the compiler's
    # solvers change while they are built (dynamics.jit.in_jit_folder).
    return Path(text) if os.path.isabs(text) else None


def _cache(text: str) -> Path | bool | None:
    # False: keep nothing (a value of its own, not a spelling of "no").
    return False if text == "0" else _folder(text)


def _count(text: str) -> int | None:
    # Digits only, and few of them: int() of thousands of digits is refused by Python itself.
    if not (text.isascii() and text.isdigit() and len(text) <= len(str(MAX_THREADS))):
        return None
    return int(text) if 1 <= int(text) <= MAX_THREADS else None


def _gl(text: str) -> str | None:
    value = text.lower().strip()
    return value if value in GL_ANY_SYSTEM + GL_BY_SYSTEM.get(platform.system(), ()) else None


FLAG = Kind("1/0, true/false, yes/no, on/off (any case)", _flag)
FOLDER = Kind("an absolute folder path", _folder)
COUNT = Kind(f"a whole number from 1 to {MAX_THREADS}", _count)
CACHE = Kind("an absolute folder path, or 0 (keep nothing)", _cache)
GL = Kind(", ".join(GL_BY_SYSTEM.get(platform.system(), ()) + ("glfw",)) + ", disable (no rendering)", _gl)

#: Every variable the toolkit reads, with its kind.
VARIABLES: dict[str, Kind] = {
    "ADMISSIBLE_JIT": FLAG,
    "ADMISSIBLE_JIT_CACHE": CACHE,
    "XDG_CACHE_HOME": FOLDER,
    **{name: COUNT for name in THREAD_VARIABLES},
    "MUJOCO_GL": GL,
}


def setting(name: str, environ: Mapping[str, str] | None = None) -> Value | None:
    """The value of the environment variable ``name`` (one of :data:`VARIABLES`), or
    ``None`` where it is unset or empty.

    Raises
    ------
    EnvironmentValueError
        For a value that is not one of the variable's accepted spellings.
    """
    kind = VARIABLES[name]
    text = (os.environ if environ is None else environ).get(name, "")
    if text == "":
        return None
    value = kind.parse(text)
    if value is None:
        shown = text if len(text) <= 60 else text[:57] + "..."
        raise EnvironmentValueError(f"environment variable {name} is {shown!r}; allowed: {kind.accepted}, "
                                    "or unset")
    return value


def check_environment(environ: Mapping[str, str] | None = None) -> None:
    """Read every variable of :data:`VARIABLES`; the first bad one raises
    :class:`EnvironmentValueError`. Run before any work, so that a bad value stops a
    command at once instead of in its workers."""
    for name in VARIABLES:
        setting(name, environ)
