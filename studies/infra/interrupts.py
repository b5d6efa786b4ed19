"""SIGTERM ended as Ctrl-C, and a second signal that ends a command at once.

Python turns SIGINT into :class:`KeyboardInterrupt`, which unwinds the command: the
process backend's workers shut down, the results written so far stay, and the temporary
files and folders (the compiler's, the worker server's) are removed at exit. SIGTERM, the
signal that ``kill``, ``timeout`` and service managers send, ends a Python process without
any of that. Within :func:`terminate_as_interrupt` both raise :class:`Interrupted`, a
:class:`KeyboardInterrupt` that carries the signal's number, so the command line reports
both alike and exits with code 128 plus the number.

The orderly end waits for the workers to finish their task and for the exit handlers. A
second signal while it runs (a user pressing Ctrl-C twice, a service manager that sends
SIGTERM again) does not wait: :func:`end_now` kills this process's worker processes,
removes the files it was writing and its scratch folders, writes the one line and exits.
What it leaves is what a SIGKILL would leave, less the scratch folders: rows of the
results table are complete lines (a resume reads them), files written atomically are
their old or new version. After the command has returned, while the interpreter runs
its exit handlers, any signal ends the process so (:func:`end_now_on_signal`); after the
last exit handler, while the interpreter finalises, signals are ignored
(:func:`ignore_signals_after_exit_handlers`).
"""

from __future__ import annotations

import atexit
import contextlib
import os
import signal
import sys
import threading
import time
from types import FrameType
from typing import Iterator, NoReturn

from admissible_energy.dynamics.processes import alive, remove_orphaned_folders, remove_own_folders

#: The line of an interrupted command (``admissible: `` before it).
INTERRUPTED_LINE = "interrupted; finished results are kept"
#: Signals that end a command as Ctrl-C does.
ENDING_SIGNALS = (signal.SIGINT, signal.SIGTERM)
#: Longest wait for killed workers to be gone before their scratch folders are removed, s.
KILLED_WORKERS_WAIT_S = 2.0

#: Signals received by this process's command, in order.
_RECEIVED: list[int] = []
#: Whether the interrupted line was written (it is written once).
_REPORTED: list[bool] = []
#: Temporary files being written (:mod:`studies.infra.atomic`): removed by :func:`end_now`.
PENDING_FILES: set[str] = set()


class Interrupted(KeyboardInterrupt):
    """A signal that ends a command as Ctrl-C does.

    Parameters
    ----------
    signum
        The signal's number (``signal.SIGTERM``).
    """

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


def report_interrupt(signum: int) -> int:
    """Write the interrupted line to stderr (once per process) and return the exit code
    of a command ended by ``signum``, 128 plus its number."""
    if not _REPORTED:
        _REPORTED.append(True)
        with contextlib.suppress(OSError, ValueError):
            sys.stderr.write(f"admissible: {INTERRUPTED_LINE}\n")
            sys.stderr.flush()
    return 128 + signum


def _interrupt(signum: int, frame: FrameType | None) -> None:
    if _RECEIVED:
        end_now(signum)
    _RECEIVED.append(signum)
    raise Interrupted(signum)


def _end_at_once(signum: int, frame: FrameType | None) -> None:
    end_now(signum)


def end_now(signum: int) -> NoReturn:
    """End this process at once, for the signal ``signum``: kill its worker processes,
    remove the temporary files it was writing and the scratch folders it and its workers
    own, write the interrupted line (unless written) and exit with 128 plus the number,
    without exit handlers (they are what a second signal cuts short)."""
    killed = _kill_workers()
    for path in list(PENDING_FILES):
        with contextlib.suppress(OSError):
            os.unlink(path)
    remove_own_folders()
    deadline = time.monotonic() + KILLED_WORKERS_WAIT_S
    while any(alive(pid) for pid in killed) and time.monotonic() < deadline:
        time.sleep(0.01)
    remove_orphaned_folders()  # the killed workers' compiler folders
    code = report_interrupt(signum)
    with contextlib.suppress(OSError, ValueError):
        sys.stdout.flush()
    os._exit(code)


def _kill_workers() -> list[int]:
    """SIGKILL every process that multiprocessing started for this one (the process
    pool's workers, a local Dask cluster's); their pids."""
    process = sys.modules.get("multiprocessing.process")
    children = getattr(process, "_children", set()) if process is not None else set()
    killed = []
    for child in list(children):
        pid = getattr(getattr(child, "_popen", None), "pid", None)
        if isinstance(pid, int) and pid > 0:
            with contextlib.suppress(OSError):
                os.kill(pid, signal.SIGKILL)
                killed.append(pid)
    return killed


@contextlib.contextmanager
def terminate_as_interrupt(then_end_at_once: bool = False) -> Iterator[None]:
    """Within the block, SIGINT and SIGTERM raise :class:`Interrupted` in the main thread,
    and a second one ends the process at once (:func:`end_now`); on leaving, the previous
    handlers are back, or, with ``then_end_at_once``, every later signal ends the process
    at once (:func:`end_now_on_signal`: installed before the block's handlers are removed,
    so that no signal ever meets Python's default handler, whose uncaught KeyboardInterrupt
    would kill the process with the signal instead of its exit code). Outside the main
    thread (where Python runs no signal handlers) nothing changes."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    _RECEIVED.clear()
    _REPORTED.clear()
    previous = {signum: signal.signal(signum, _interrupt) for signum in ENDING_SIGNALS}
    try:
        yield
    finally:
        if then_end_at_once:
            end_now_on_signal()
        else:
            for signum, handler in previous.items():
                signal.signal(signum, handler)
        _RECEIVED.clear()


def end_now_on_signal() -> None:
    """From now on, SIGINT and SIGTERM end this process at once (:func:`end_now`): for a
    command that has returned, whose exit handlers (joining workers, removing folders)
    must neither hang on a signal nor print a traceback for it."""
    if threading.current_thread() is threading.main_thread():
        for signum in ENDING_SIGNALS:
            signal.signal(signum, _end_at_once)


def ignore_signals_after_exit_handlers() -> None:
    """Ignore SIGINT and SIGTERM once every exit handler registered after this call has run.

    After the exit handlers the interpreter restores the default handlers of the signals
    it handles, and a signal in the milliseconds before the process ends would then kill
    it with the signal (exit code -15 to the parent) instead of the command's code. Called
    first thing in a process's command, so that its handler is registered before any
    other (multiprocessing's) and, exit handlers running last-registered first, runs last.
    """
    atexit.register(_ignore_ending_signals)


def _ignore_ending_signals() -> None:
    if threading.current_thread() is threading.main_thread():
        for signum in ENDING_SIGNALS:
            signal.signal(signum, signal.SIG_IGN)
