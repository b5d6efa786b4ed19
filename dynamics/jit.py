"""Just-in-time compilation of CasADi Functions with the system C compiler, and a disk
cache of built Functions, compiled or not.

CasADi's shell JIT writes C code for a Function, compiles it with ``gcc`` and loads the
library: evaluations run three to four times faster than CasADi's virtual machine, after
seconds of compiling. CasADi keeps nothing between processes; :func:`compiled` does: a
plain Function's C code is compiled into a shared library kept in a cache folder, which
the next process loads where it lies in about a millisecond (:mod:`dynamics.jit_library`);
a solver (``nlpsol``, whose Functions CasADi compiles itself) is saved serialised, with
its machine code embedded, and loads in a few tens of milliseconds. A Function is
compiled once per machine, not once per process. :func:`stored` keeps a
Function that is not compiled the same way: building the symbolic model in Python takes
tens of milliseconds, loading what it built about one.

An entry is named by what decides it without building it: the toolkit's code (its
version, :data:`admissible_energy._version.__version__`, whose digest covers every file
it ships), the versions of CasADi and, for compiled code, gcc and the flags, and the
arguments of the build (an indicator, an active set, a convention...). So a process that
finds its Functions in the cache builds no symbolic model at all. Entries of the
:data:`KEEP_CODE_STATES` states of the code used last are kept, older ones removed when a
new one is written.

The cache lives in ``$ADMISSIBLE_JIT_CACHE``, else ``$XDG_CACHE_HOME/admissible/jit``,
else ``~/.cache/admissible/jit`` (see :mod:`dynamics.environment`); a file that cannot be
read is built again. ``ADMISSIBLE_JIT_CACHE=0`` keeps nothing: every process builds (and
compiles) what it uses, as where the same files hold different code (a mutation test's
mutants). A plain Function is compiled in a hidden scratch folder beside its entry (removed
when it is done, or by a later compile where a killed one left it); a solver's scratch
files, and the libraries kept nowhere, go to one folder per process, removed at exit
once the caches holding compiled Functions (registered with :func:`register_cache`) are
cleared (and, for a process killed before, by the next one:
:func:`dynamics.processes.remove_orphaned_folders`). A solver's (``nlpsol``) generated C
goes to the working directory whatever its options say, so solvers are built inside
:func:`in_jit_folder`.

Where no compiler answers, or where it fails to compile, link or load a Function
(:mod:`dynamics.compiler`), CasADi's virtual machine runs the same Function, uncompiled;
what the compiler writes to stderr is not shown. A compiler that fails on one Function
but compiles a Function of one operation is sound: only that Function runs uncompiled,
and the compiler stays in use for the others (and for ``jit=True``).
"""

from __future__ import annotations

import atexit
import contextlib
import gc
import hashlib
import os
import shutil
import tempfile
import threading
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path

import casadi as ca

from .compiler import gcc_path, gcc_version, jit_available, mark_failed
from .environment import setting
from .jit_library import CodegenError, CompileError, compile_library, load_library, remove_stale_scratch
from .processes import JIT_PREFIX, make_owned_folder, remove_orphaned_folders

_FOLDERS: dict[int, str] = {}
_CACHES: list[Callable[[], None]] = []
_CHDIR_LOCK = threading.Lock()


def register_cache(clear: Callable[[], None]) -> None:
    """Have ``clear`` (a cache's ``cache_clear``) called at exit, before the folder goes,
    and by :func:`clear_caches`."""
    _CACHES.append(clear)


def clear_caches() -> None:
    """Empty every registered in-process cache (built NLPs, screening maps ...), so that
    what is built next sees the registries as they are now (a constraint family added after
    the process built its NLPs, :mod:`constraints.families`); the disk cache stays."""
    for clear in _CACHES:
        clear()


def jit_options(name: str, flags: Sequence[str] = ("-O3",)) -> dict:
    """CasADi options that compile a Function (or a solver's Functions) with ``gcc flags``.

    CasADi's own clean-up is off: it would look for the sources of solvers in the working
    directory of the moment; the folder goes as a whole at exit instead.
    """
    # Serialised, a compiled Function carries its machine code (so it loads without gcc);
    # the compiler's own clean-up is off: the scratch folder goes as a whole at exit.
    return {"jit": True, "compiler": "shell", "jit_name": name, "jit_cleanup": False, "jit_serialize": "embed",
            "jit_options": {"flags": list(flags), "verbose": False, "cleanup": False,
                            "directory": _jit_folder() + os.sep}}


#: Bumped when the way cache entries are named or stored changes.
CACHE_FORMAT = "3"
#: Entries of this many states of the code (the most recently used) are kept per name.
KEEP_CODE_STATES = 4


def cache_folder() -> Path | None:
    """Where built Functions are kept (None: nowhere, ``ADMISSIBLE_JIT_CACHE=0``); an
    :class:`~dynamics.errors.InputError` for a folder variable that is not an absolute path."""
    folder = setting("ADMISSIBLE_JIT_CACHE")
    if folder is False:
        return None
    if folder is not None:
        return folder
    base = setting("XDG_CACHE_HOME") or Path(os.path.expanduser("~")) / ".cache"
    return base / "admissible" / "jit"


def code_version() -> str:
    """The toolkit's version, ``RELEASE+c<digest of the shipped files>``: entries built by
    other code are never loaded."""
    from admissible_energy._version import __version__

    return __version__


def entry_path(name: str, key: str, flags: Sequence[str] | None) -> Path | None:
    """The cache file of the Function ``name`` built with ``key``, compiled with ``gcc
    flags`` (``None``: not compiled); None where nothing is kept.

    The file name holds the code's digest (to tell the states of the code apart when old
    entries are removed) and the SHA-256 of everything that decides the Function.
    """
    folder = cache_folder()
    if folder is None:
        return None
    version = code_version()
    compiler = f"{gcc_version()} {' '.join(flags)}" if flags is not None else "not compiled"
    digest = hashlib.sha256("\0".join([CACHE_FORMAT, version, ca.__version__, compiler, name, key])
                            .encode("utf-8")).hexdigest()
    # Compiled entries say so in their name (they carry machine code; the others do not).
    kind = ".compiled" if flags is not None else ""
    return folder / f"{name}-{version.rpartition('+c')[2] or 'unknown'}-{digest[:32]}{kind}.casadi"


def compiled(name: str, key: str, build: Callable[[dict], ca.Function], flags: Sequence[str] = ("-O1",),
             solver: bool = False) -> ca.Function:
    """The Function ``build(options)`` compiled with ``gcc flags``, from the disk cache when
    it was compiled before.

    Parameters
    ----------
    name
        Name of the compiled code (and of the cache file).
    key
        Everything besides the toolkit's code, the library versions and the flags that
        decides the Function: the arguments of its build (for example the indicator and
        the active set of an NLP, the solver plugin and its options). ``build`` runs only
        when the cache has no entry for it.
    build
        Builds the Function from the JIT options it is given (merged into its own).
    flags
        Compiler flags.
    solver
        Whether ``build`` makes an ``nlpsol`` (built inside :func:`in_jit_folder`).

    Notes
    -----
    Where no compiler answers (:func:`jit_available`), or the compiler fails on this
    Function, the result is ``build({})``: the same Function on CasADi's virtual machine,
    which is not kept on disk; a compiler that failed once is not called again.
    """
    if jit_available():
        return build({})
    gcc = gcc_path()
    path = entry_path(name, key, flags)
    if not solver:
        return _library(name, key, path, build, gcc, flags)
    function = _load(path)
    if function is not None:
        return function
    options = jit_options(name, flags)
    try:
        with in_jit_folder() if solver else contextlib.nullcontext(), _compiler_output_hidden():
            function = build(options)
    except RuntimeError:
        # A compiler that answers --version but cannot compile (no C library headers, a
        # broken installation, one that exits 0 and writes no library): CasADi fails to
        # compile, link or load. The virtual machine computes the same values; a fault
        # of the Function itself raises again from the uncompiled build.
        uncompiled = build({})
        _failed_on(gcc, flags)
        return uncompiled
    _save(function, path)
    return function


def _library(name: str, key: str, path: Path | None, build: Callable[[dict], ca.Function], gcc: str,
             flags: Sequence[str]) -> ca.Function:
    """A plain Function compiled into a shared library of its own (:mod:`dynamics.jit_library`)
    at the entry's path (``.so`` for ``.casadi``), or in this process's scratch folder where
    nothing is kept or the cache cannot be written (named by the entry's digest: a library
    once loaded at a path is the one every later load there returns); the virtual machine's
    where gcc or CasADi's code generation fails on it."""
    where = path.with_suffix(".so") if path is not None else _scratch_library(name, key, flags)
    function = load_library(name, where)
    if function is not None:
        return function
    built = build({})
    try:
        try:
            function = compile_library(name, built, where, gcc, flags)
        except OSError:  # an unwritable cache: kept for this process only
            return compile_library(name, built, _scratch_library(name, key, flags), gcc, flags)
    except CodegenError:
        return built  # a fault of this Function's code generation, not of the compiler
    except (CompileError, OSError):
        _failed_on(gcc, flags)
        return built
    if path is not None:
        _remove_old_entries(where)
        remove_stale_scratch(where.parent)
    return function


#: Whether each compiler compiles a Function of one operation (probed after a failure).
_PROBED: dict[str, bool] = {}


def _failed_on(gcc: str, flags: Sequence[str]) -> None:
    """After a Function failed to compile: the compiler is marked failed for this process
    (:func:`dynamics.compiler.mark_failed`) only where it cannot compile a Function of one
    operation either. A compiler that does is sound, the failure that Function's own (one
    too large for it: a robot NLP of hundreds of collision pairs took CasADi's solver
    build minutes and then failed), which runs on the virtual machine while every other
    Function is still compiled."""
    if gcc not in _PROBED:
        x = ca.SX.sym("x")
        try:
            compile_library("compiler_probe", ca.Function("compiler_probe", [x], [2.0 * x]),
                            _scratch_library("compiler_probe", gcc, flags), gcc, flags)
            _PROBED[gcc] = True
        except (CodegenError, CompileError, OSError):
            _PROBED[gcc] = False
    if not _PROBED[gcc]:
        mark_failed(gcc)

def _scratch_library(name: str, key: str, flags: Sequence[str]) -> Path:
    """Where a library kept nowhere goes: this process's scratch folder (made only then, not
    by a process that loads its libraries from the cache), named by a digest of what decides
    the Function."""
    digest = hashlib.sha256("\0".join([code_version(), name, key, *flags]).encode("utf-8")).hexdigest()[:24]
    return Path(_jit_folder()) / f"{name}-{digest}.so"


@contextlib.contextmanager
def _compiler_output_hidden() -> Iterator[None]:
    """Within the block, what is written to this process's stderr (file descriptor 2: the
    compiler that CasADi runs inherits it) goes to a scratch file, dropped on leaving:
    compiler warnings and errors are no output of the toolkit's (a failed compile falls
    back to the virtual machine)."""
    try:
        saved = os.dup(2)
    except OSError:
        yield
        return
    try:
        with tempfile.TemporaryFile(dir=_jit_folder()) as sink:
            os.dup2(sink.fileno(), 2)
            try:
                yield
            finally:
                os.dup2(saved, 2)
    finally:
        os.close(saved)


def stored(name: str, key: str, build: Callable[[], ca.Function]) -> ca.Function:
    """The Function ``build()`` (not compiled), from the disk cache when it was built before.

    ``name`` and ``key`` as for :func:`compiled`: ``key`` holds the arguments of the build,
    which runs only when the cache has no entry for them.
    """
    path = entry_path(name, key, None)
    function = _load(path)
    if function is None:
        function = build()
        _save(function, path)
    return function


#: Times a cache entry is read before it counts as unreadable (see :func:`_load`).
LOAD_ATTEMPTS = 3


def _load(path: Path | None) -> ca.Function | None:
    """The Function saved at ``path``, or None where there is none or it cannot be read.

    A compiled entry carries its library, which CasADi writes back, at every load, into the
    scratch folder of the process that compiled it (the path is part of the entry) before it
    loads it. That process has ended, so any toolkit process that starts meanwhile may remove
    the folder as an orphan (:func:`dynamics.processes.remove_orphaned_folders`) between the
    write and the load, and the load fails although the entry is sound. On a machine where
    such processes start often, that turned loads into compiles of seconds; so a failed read
    is tried again, :data:`LOAD_ATTEMPTS` times in all, before the entry is built anew.
    """
    if path is None or not path.is_file():
        return None
    for attempt in range(LOAD_ATTEMPTS):
        try:
            function = ca.Function.load(str(path))
            break
        except RuntimeError:
            if attempt == LOAD_ATTEMPTS - 1:
                return None  # unreadable (half-written by a killed run, another platform): built again
    with contextlib.suppress(OSError):
        os.utime(path)  # the time of last use, by which old entries are removed
    return function


def _save(function: ca.Function, path: Path | None) -> None:
    """Save ``function`` to ``path`` atomically, then remove the entries of the same name
    built by states of the code not among the last :data:`KEEP_CODE_STATES` used; a cache
    that cannot be written (or none) is skipped."""
    if path is None:
        return
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
        os.close(fd)
        function.save(tmp)
        os.replace(tmp, path)
    except (OSError, RuntimeError):
        with contextlib.suppress(OSError, UnboundLocalError):
            os.unlink(tmp)
        return
    _remove_old_entries(path)


def _remove_old_entries(path: Path) -> None:
    """Remove the entries named like ``path`` of all but the :data:`KEEP_CODE_STATES`
    states of the code used last (an entry's modification time is its last use)."""
    name = path.name.rsplit("-", 2)[0]
    last_use: dict[str, float] = {}
    entries: list[tuple[Path, str]] = []
    for entry in path.parent.glob(f"{name}-*-*"):
        parts = entry.name.rsplit("-", 2)
        if parts[0] != name or entry.suffix not in (".casadi", ".so"):
            continue
        try:
            used = entry.stat().st_mtime
        except OSError:
            continue
        entries.append((entry, parts[1]))
        last_use[parts[1]] = max(used, last_use.get(parts[1], used))
    kept = set(sorted(last_use, key=last_use.get, reverse=True)[:KEEP_CODE_STATES])
    kept.add(path.name.rsplit("-", 2)[1])
    for entry, state in entries:
        if state not in kept:
            with contextlib.suppress(OSError):
                entry.unlink()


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


def _jit_folder() -> str:
    """Per-process scratch folder of the generated C and libraries, removed at exit.

    Pool workers end without running ``atexit`` handlers, so the removal is also a
    multiprocessing finaliser; folders of processes that died without either (``kill -9``)
    are removed by the next process that makes one (the owner's pid and start time are in
    the name, :func:`dynamics.processes.make_owned_folder`). A forked child makes its own
    folder and never removes its parent's.
    """
    pid = os.getpid()
    if pid not in _FOLDERS:
        remove_orphaned_folders((JIT_PREFIX,))
        folder = make_owned_folder(JIT_PREFIX)
        atexit.register(_remove_jit_folder, folder, pid)
        import multiprocessing.util  # only where something is compiled

        multiprocessing.util.Finalize(None, _remove_jit_folder, args=(folder, pid), exitpriority=0)
        _FOLDERS[pid] = folder
    return _FOLDERS[pid]


def _remove_jit_folder(folder: str, owner: int) -> None:
    """Drop the cached compiled Functions, then the folder with everything in it (only in
    the process that made it)."""
    if os.getpid() != owner:
        return
    for clear in _CACHES:
        clear()
    gc.collect()
    shutil.rmtree(folder, ignore_errors=True)
