"""Processes by pid: whether one still runs, a child that the kernel ends with its parent,
and scratch folders that name the process owning them.

A scratch folder of the toolkit is ``<prefix><pid>-<start>-<random>`` in the temporary
folder (``$TMPDIR``), where ``pid`` and ``start`` (its start time, clock ticks since boot,
``0`` where unknown) name the process that made it. The owner removes it when it ends;
one that a killed process could not remove is removed by the next process that sweeps
(:func:`remove_orphaned_folders`), never one whose owner still runs.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import sys
import tempfile
from pathlib import Path

#: Scratch folder of the C compiler's generated code and libraries (:mod:`dynamics.jit`).
JIT_PREFIX = "admissible-jit-"
#: Folder of the worker server's socket (:func:`studies.infra.worker_server.start_forkserver`).
WORKER_SERVER_PREFIX = "admissible-mp-"
#: Every kind of scratch folder the toolkit's processes own.
SCRATCH_PREFIXES = (JIT_PREFIX, WORKER_SERVER_PREFIX)


def alive(pid: int) -> bool:
    """Whether a process with this pid runs; one of another user counts as alive, one that
    is ending (killed, closing its files) or has ended but was not yet reaped by its parent
    (a zombie) does not."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    state, flags = _state(pid)
    return state not in ("Z", "X") and not flags & PF_EXITING


#: The kernel's flag of a process that has begun to exit (``/proc/PID/stat``, field 9).
PF_EXITING = 0x4


def _state(pid: int) -> tuple[str, int]:
    """The process's state letter (``R``, ``S``, ``Z``...) and kernel flags from /proc, or
    ``("", 0)`` where unknown.

    A killed process closes its files (its end of a pipe: what tells the forkserver that
    its owner is gone) before it becomes a zombie; in between only the flags say it is
    ending, and one that is ending owns nothing any more.
    """
    try:
        with open(f"/proc/{pid}/stat", "rb") as handle:
            fields = handle.read().rsplit(b")", 1)[1].split()
        return fields[0].decode(), int(fields[6])
    except (OSError, IndexError, ValueError, UnicodeDecodeError):
        return "", 0


def process_start_time(pid: int) -> str:
    """Start time of process ``pid`` (clock ticks since boot, from /proc), or "" where unknown.

    Together with the pid it names one process: a pid reused after that process died
    comes with another start time.
    """
    try:
        with open(f"/proc/{pid}/stat", "rb") as handle:
            fields = handle.read().rsplit(b")", 1)[1].split()
        return fields[19].decode()
    except (OSError, IndexError, UnicodeDecodeError):
        return ""


def owner_alive(pid: int, start: str = "") -> bool:
    """Whether the process ``pid`` that started at ``start`` (``""``: any time) still runs."""
    return alive(pid) and (not start or process_start_time(pid) in ("", start))


def die_with_parent() -> None:
    """On Linux, have the kernel send SIGKILL to this process when its parent dies
    (``prctl(PR_SET_PDEATHSIG)``); elsewhere nothing."""
    if not sys.platform.startswith("linux"):
        return
    with contextlib.suppress(OSError, AttributeError):
        import ctypes

        pr_set_pdeathsig = 1
        ctypes.CDLL(None, use_errno=True).prctl(pr_set_pdeathsig, signal.SIGKILL, 0, 0, 0)


def make_owned_folder(prefix: str) -> str:
    """A new scratch folder ``<prefix><pid>-<start>-<random>`` of this process (mode 0700)
    in the temporary folder; the caller removes it when the process ends."""
    pid = os.getpid()
    return tempfile.mkdtemp(prefix=f"{prefix}{pid}-{process_start_time(pid) or 0}-")


def folder_owner(name: str, prefix: str) -> tuple[int, str] | None:
    """``(pid, start)`` of the process that owns the scratch folder ``name`` (``start`` is
    "" where the name does not hold it), or ``None`` for a name of no owner."""
    fields = name[len(prefix):].split("-") if name.startswith(prefix) else []
    if len(fields) < 2 or not fields[0].isdigit():
        return None
    start = fields[1] if len(fields) >= 3 and fields[1].isdigit() and fields[1] != "0" else ""
    return int(fields[0]), start


def _scratch_folders(prefixes: tuple[str, ...]) -> list[tuple[os.DirEntry, tuple[int, str]]]:
    """Entries of the temporary folder named as scratch folders of ``prefixes``, each with
    its owner (:func:`folder_owner`); none if the folder cannot be listed."""
    try:
        entries = list(os.scandir(tempfile.gettempdir()))
    except OSError:
        return []
    found = []
    for entry in entries:
        owner = next((folder_owner(entry.name, p) for p in prefixes if entry.name.startswith(p)), None)
        if owner is not None:
            found.append((entry, owner))
    return found


def remove_own_folders(prefixes: tuple[str, ...] = SCRATCH_PREFIXES) -> None:
    """Remove the scratch folders (of ``prefixes``) that this process made: for an end
    that runs no exit handler (:func:`os._exit`)."""
    me = (os.getpid(), process_start_time(os.getpid()))
    for entry, owner in _scratch_folders(prefixes):
        if owner[0] == me[0] and owner[1] in ("", me[1]):
            shutil.rmtree(Path(entry.path), ignore_errors=True)


def remove_orphaned_folders(prefixes: tuple[str, ...] = SCRATCH_PREFIXES) -> None:
    """Remove this user's scratch folders (of ``prefixes``) whose owning process has ended."""
    for entry, owner in _scratch_folders(prefixes):
        try:
            if not entry.is_dir(follow_symlinks=False) or entry.stat(follow_symlinks=False).st_uid != os.getuid():
                continue
        except OSError:
            continue
        if not owner_alive(*owner):
            shutil.rmtree(Path(entry.path), ignore_errors=True)
