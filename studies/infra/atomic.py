"""Atomic writes: a results file is either its old version or its complete new one.

Each writer writes to a temporary file in the destination folder, flushes it to disk,
and renames it over the destination, then flushes the folder, so an interrupted run (even
a power cut) never leaves a truncated table or figure. A destination that is a symbolic
link is written through the link (the link stays); one that is not a regular file (a
folder, a FIFO, a device) is refused. An existing file keeps its permissions; a new one
gets the usual ``0666 & ~umask``.

Temporary files are named ``.<name>.<pid>.<random>.tmp<suffix>``: a run killed before
its rename leaves one behind, and the next write to the same destination removes those
of processes that are no longer running.
"""

from __future__ import annotations

import contextlib
import errno
import glob
import os
import stat
import tempfile
from pathlib import Path
from typing import Callable, Iterator

from admissible_energy.dynamics.errors import AdmissibleError, InputError, RunError
from admissible_energy.dynamics.files import user_path
from admissible_energy.dynamics.processes import alive

from .interrupts import PENDING_FILES


@contextlib.contextmanager
def atomic_path(path: str | Path, option: str = "") -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success move it to ``path`` atomically.

    Parameters
    ----------
    path
        Destination file.
    option
        The command-line option that named ``path``, for error messages.

    Raises
    ------
    InputError
        If the destination exists and is not a regular file (or a link to one).
    """
    path = _destination(_file_name(path, option), option)
    try:
        _record_created(new_folders(path.parent))
        path.parent.mkdir(parents=True, exist_ok=True)
        remove_stale_temporaries(path)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.{os.getpid()}.", suffix=".tmp" + path.suffix,
                                   dir=path.parent)
    except OSError as exc:
        raise _write_error(exc, path, option) from None
    os.close(fd)
    PENDING_FILES.add(tmp)  # removed by an end at once (a second signal) too
    try:
        os.chmod(tmp, _mode_for(path))
        yield Path(tmp)
        _fsync_file(tmp)
        sync_folder(path.parent)
        os.replace(tmp, path)
        sync_folder(path.parent)
    except OSError as exc:
        _discard(tmp)
        raise _write_error(exc, path, option) from None
    except BaseException:
        _discard(tmp)
        raise
    finally:
        PENDING_FILES.discard(tmp)


#: OS errors of a machine out of room (or failing), not of a bad path.
_RUNTIME_ERRNOS = (errno.ENOSPC, errno.EDQUOT, errno.EIO, errno.EFBIG, errno.EMFILE, errno.ENFILE)


def _write_error(exc: OSError, path: Path, option: str) -> AdmissibleError:
    """The one-line error of a failed write to ``path``: the machine's fault (exit 1) or
    the path's (exit 2), naming the option and the destination, never the temporary file."""
    named = f"{option} {str(path)!r}" if option else repr(str(path))
    reason = exc.strerror or str(exc)
    if exc.errno in _RUNTIME_ERRNOS:
        return RunError(f"{named} could not be written: {reason}; the previous version of the file is kept")
    return InputError(f"{named} cannot be written: {reason}")


def _discard(tmp: str) -> None:
    with contextlib.suppress(OSError):
        os.unlink(tmp)


def _file_name(path: str | Path, option: str) -> Path:
    """``path`` as a file's path; one that ends in a separator (``newdir/``) names a
    folder, which :class:`~pathlib.Path` would silently turn into a file of that name."""
    text = os.fspath(path) if isinstance(path, (str, os.PathLike)) else path
    if isinstance(text, str) and text.endswith(tuple(filter(None, (os.sep, os.altsep)))):
        named = f"{option} {text!r}" if option else repr(text)
        raise InputError(f"{named} ends in {text[-1]!r}, so it names a folder; give a file name")
    return user_path(path, option or "output path")


def _destination(path: Path, option: str) -> Path:
    """``path`` itself, or the file a symbolic link points to; refuses non-regular files
    and names that are no file names."""
    path = user_path(path, option or "output path")
    named = f"{option} {str(path)!r}" if option else repr(str(path))
    if path.is_symlink():
        path = Path(os.path.realpath(path))
    try:
        info = path.stat()
    except FileNotFoundError:
        return path
    except OSError as exc:
        raise InputError(f"{named} cannot be written: {exc.strerror}") from None
    if not stat.S_ISREG(info.st_mode):
        raise InputError(f"{named} exists and is not a regular file; give a file name")
    return path


def _mode_for(path: Path) -> int:
    """The permissions of the existing file, or ``0666 & ~umask`` for a new one."""
    with contextlib.suppress(FileNotFoundError):
        return stat.S_IMODE(path.stat().st_mode)
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


def remove_stale_temporaries(path: Path) -> list[Path]:
    """Remove the temporary files of ``path`` left by processes no longer running."""
    removed = []
    for tmp in path.parent.glob(f".{glob.escape(path.name)}.*.*.tmp*"):
        pid = tmp.name[len(path.name) + 2 :].split(".", 1)[0]
        if pid.isdigit() and not _running(int(pid)):
            with contextlib.suppress(FileNotFoundError):
                tmp.unlink()
                removed.append(tmp)
    return removed


def remove_stale_temporaries_in(folder: Path) -> list[Path]:
    """Remove every temporary file in ``folder`` left by a process no longer running."""
    removed = []
    for tmp in Path(folder).glob(".*.tmp*"):
        stem = tmp.name[: tmp.name.rfind(".tmp")]
        parts = stem.rsplit(".", 2)  # ".<name>", "<pid>", "<random>"
        if len(parts) == 3 and parts[1].isdigit() and not _running(int(parts[1])) and tmp.is_file():
            with contextlib.suppress(FileNotFoundError):
                tmp.unlink()
                removed.append(tmp)
    return removed


def _running(pid: int) -> bool:
    # Another thread of this process may be writing it.
    return pid == os.getpid() or alive(pid)


def _fsync_file(name: str) -> None:
    fd = os.open(name, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def sync_folder(folder: Path) -> None:
    """Flush a folder's entries (a rename, a removal) to disk, where the file system allows it."""
    with contextlib.suppress(OSError):  # some file systems cannot sync a folder
        fd = os.open(folder, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def write_text(path: str | Path, text: str, option: str = "") -> None:
    """Write ``text`` to ``path`` atomically (UTF-8)."""
    with atomic_path(path, option) as tmp:
        tmp.write_text(text, encoding="utf-8")


def write_with(path: str | Path, writer: Callable[[Path], None], option: str = "") -> None:
    """Call ``writer(tmp_path)`` and move the result to ``path`` atomically."""
    with atomic_path(path, option) as tmp:
        writer(tmp)


def output_folder(path: str | Path, option: str = "--output") -> Path:
    """Create (if needed) and return a writable output folder.

    Checked before a run starts, so a bad path fails at once and not after the work.

    Raises
    ------
    InputError
        If the path is empty, or the folder cannot be created or written, naming
        ``option`` and the path.
    """
    if not str(path).strip():
        raise InputError(f"{option} is empty; give a folder name (for example results)")
    folder = user_path(path, option)
    try:
        _record_created(new_folders(folder))
        folder.mkdir(parents=True, exist_ok=True)
    except FileExistsError:
        # The name is taken by what is not a folder: a file, or a link that loops or dangles.
        try:
            os.stat(folder)
            reason = "it exists and is not a folder"
        except OSError as exc:
            reason = exc.strerror
        raise InputError(f"{option} {str(folder)!r} cannot be created: {reason}") from None
    except OSError as exc:
        raise InputError(f"{option} {str(folder)!r} cannot be created: {exc.strerror}") from None
    if not os.access(folder, os.W_OK | os.X_OK):
        raise InputError(f"{option} {str(folder)!r} is not writable")
    # Temporary files (a write or a probe) of runs killed in this folder go first.
    remove_stale_temporaries_in(folder)
    _probe(folder, option)
    return folder


def _probe(folder: Path, option: str) -> None:
    """Create and remove a file in ``folder``: the permission bits do not tell (a superuser
    passes ``os.access`` in ``/proc``, on a read-only mount). The name is a temporary
    file's, so one left by a killed run is removed by the next (:func:`remove_stale_temporaries_in`)."""
    try:
        fd, name = tempfile.mkstemp(prefix=f".write-check.{os.getpid()}.", suffix=".tmp", dir=folder)
    except OSError as exc:
        if exc.errno in _RUNTIME_ERRNOS:
            raise RunError(f"{option} {str(folder)!r} cannot be written: {exc.strerror}") from None
        raise InputError(f"{option} {str(folder)!r} is not writable: {exc.strerror}") from None
    os.close(fd)
    _discard(name)


def new_folders(path: str | Path) -> list[Path]:
    """The folders of ``path`` (``path`` included) that do not exist yet, outermost first:
    what :func:`output_folder` will create, for :func:`remove_empty` to take back."""
    if "\0" in str(path):
        return []  # no path at all: output_folder refuses it, creating nothing
    folder = Path(os.path.abspath(path))
    missing = []
    while not os.path.lexists(folder) and folder != folder.parent:
        missing.append(folder)
        folder = folder.parent
    return missing[::-1]


def remove_empty(folders: list[Path]) -> None:
    """Remove ``folders`` innermost first, each only if empty: the folders a run created
    for outputs it then did not write, because it failed."""
    for folder in sorted(folders, key=lambda f: len(Path(os.path.abspath(f)).parts), reverse=True):
        with contextlib.suppress(OSError):
            folder.rmdir()


#: Folders made by :func:`output_folder` and :func:`atomic_path` within each enclosing
#: :func:`empty_folders_removed_on_failure` block, innermost block last.
_CREATED: list[list[Path]] = []


def _record_created(folders: list[Path]) -> None:
    """Note ``folders`` (about to be made) in the innermost enclosing block."""
    if _CREATED:
        _CREATED[-1].extend(folders)


@contextlib.contextmanager
def empty_folders_removed_on_failure() -> Iterator[None]:
    """Within the block, the output folders that are made are noted; if the block fails
    (bad input found after a folder was made, a failed run, an interrupt), those still
    empty are removed: a refused run leaves no new empty folder behind."""
    created: list[Path] = []
    _CREATED.append(created)
    try:
        yield
    except BaseException:
        remove_empty(created)
        raise
    finally:
        _CREATED.remove(created)


def output_file(path: str | Path, option: str = "--output") -> Path:
    """Check a file to be written: a non-empty name, a folder that can be created and
    written, and no existing non-regular file in the way (see :func:`atomic_path`)."""
    if not str(path).strip():
        raise InputError(f"{option} is empty; give a file name")
    file = _file_name(path, option)
    output_folder(file.parent if str(file.parent) else ".", option)
    _check_replaceable(_destination(file, option), option)
    return file


def _check_replaceable(path: Path, option: str) -> None:
    """Refuse an existing file that cannot be replaced although its folder is writable:
    one marked immutable or append-only (``chattr +i``, ``+a``), or on a read-only file
    system. Opening it for writing, which changes nothing, fails with ``EPERM`` or
    ``EROFS`` for those; a file that is merely read-only (``EACCES``) is replaced by the
    rename all the same."""
    try:
        fd = os.open(path, os.O_WRONLY | os.O_NONBLOCK)
    except FileNotFoundError:
        return
    except OSError as exc:
        if exc.errno in (errno.EPERM, errno.EROFS):
            raise InputError(f"{option} {str(path)!r} cannot be replaced: {exc.strerror} (an immutable or "
                             "append-only file, or a read-only file system)") from None
        return
    os.close(fd)
