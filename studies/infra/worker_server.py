"""The worker server: the forkserver that the process backend's workers are forked from.

The server is started once per process (:func:`start_forkserver`) and imports the
numerical stack and the task's modules (:data:`WORKER_PRELOAD`) before it forks any
worker, with single-threaded numerical libraries that the workers inherit. Each worker
ignores Ctrl-C (the run's owner handles it) and watches the owner: it exits when the
owner is gone or has ended and waits to be reaped, so killing the owner (even with
SIGKILL) leaves no worker behind; on Linux the kernel also kills a worker whose parent,
the server, dies.

The server's socket lies in a folder of the process that started it
(:data:`dynamics.processes.WORKER_SERVER_PREFIX`, named by its pid and start time) in the
temporary folder, instead of multiprocessing's anonymous ``pymp-*`` that no later run
could tell from a live one's. The owner removes it at exit (also after Ctrl-C or
SIGTERM, which the command line turns into an orderly exit); after a SIGKILL of the owner
the server, which ends once the owner and its workers are gone, removes it; a folder
whose owner and server were both killed is removed by the next run
(:func:`dynamics.processes.remove_orphaned_folders`).
"""

from __future__ import annotations

import atexit
import contextlib
import multiprocessing
import multiprocessing.context
import multiprocessing.util
import os
import shutil
import signal
import sys
import threading
import time
from typing import Callable, Iterator, Sequence

from admissible_energy.dynamics.environment import THREAD_VARIABLES, setting
from admissible_energy.dynamics.processes import (WORKER_SERVER_PREFIX, die_with_parent, make_owned_folder,
                                                 owner_alive, remove_orphaned_folders)

#: How often a worker checks that the process that started the run is still alive, s.
WATCHDOG_PERIOD_S = 0.5
#: Longest path of a socket, bytes with the final NUL (104 on macOS, 108 on Linux).
SOCKET_PATH_LIMIT = 104

#: Modules the forkserver imports before it forks any worker: the numerical libraries and
#: the toolkit modules a task runs (a few seconds of imports, paid once per process instead
#: of once per worker). Missing ones are skipped; a worker imports whatever else it needs.
#: Nothing is built here: CasADi NLPs are built (and cached) in the worker that solves them.
#: The impact QP's libraries (scipy.sparse, clarabel: 0.12 s) are not among them: a planar
#: evaluation or optimisation enumerates the impact's active sets and never loads them. A module whose tasks evaluate
#: through the QP (3-D optimisation, simulated climbs, the calibration's checks) names them
#: in its ``WORKER_PRELOAD_EXTRA`` (:data:`QP_PRELOAD`), which the forkserver adds.
#: This module is among them: the server removes, at its exit, what a killed owner left.
#: The toolkit's version (``_version``: the digest of its files, which names the compiled
#: Functions on disk) is computed here once, not in every worker before its first task.
WORKER_PRELOAD = (
    "numpy", "casadi", "pinocchio",
    *(f"admissible_energy.{name}" for name in (
        "studies.infra.worker_server", "_version", "dynamics.platform", "dynamics.model", "dynamics.impact",
        "dynamics.indicators", "dynamics.reference", "constraints", "optim.nlp", "optim.solve", "optim.link_lengths")),
)

#: What tasks that solve the impact QP (:func:`dynamics.impact.solve_qp`) add to the preload.
QP_PRELOAD = ("scipy.sparse", "clarabel")

_FORKSERVER_LOCK = threading.Lock()


def single_threaded_numerics() -> None:
    """One thread per numerical library (:data:`THREAD_VARIABLES`) unless the environment
    says otherwise: tasks are small linear algebra and the workers already fill the cores
    (Dask's nanny does the same).

    It runs before a spawned worker imports numpy (tasks import it when unpickled), which
    is when the libraries read these variables. Workers forked from the forkserver need
    none: they inherit the server's environment and its libraries, already loaded with it
    (see :func:`worker_context`).
    """
    for name in THREAD_VARIABLES:
        if setting(name) is None:
            os.environ[name] = "1"


def initialise_worker(owner_pid: int, owner_start: str, spawned: bool) -> None:
    """Worker initializer: die with the run's owner, ignore Ctrl-C (the owner handles it),
    and (spawned workers) single-threaded numerics."""
    if spawned:
        single_threaded_numerics()
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    die_with_parent()
    threading.Thread(target=_watch_owner, args=(owner_pid, owner_start), name="owner-watchdog", daemon=True).start()


def _watch_owner(pid: int, start: str) -> None:
    while owner_alive(pid, start):
        time.sleep(WATCHDOG_PERIOD_S)
    os._exit(1)


@contextlib.contextmanager
def single_threaded_environment() -> Iterator[None]:
    """Within the block, :data:`THREAD_VARIABLES` not set (or empty) in this process's
    environment are ``"1"``; on leaving, each is as it was. Processes started inside the
    block (the forkserver) keep the setting; this process's own thread pools, already
    created, do not change."""
    before = {name: os.environ.get(name) for name in THREAD_VARIABLES if setting(name) is None}
    for name in before:
        os.environ[name] = "1"
    # A command killed with SIGKILL leaves the resource tracker to clean up after it; its
    # "leaked semaphore" warning would land on the user's terminal after the fact.
    if "PYTHONWARNINGS" not in os.environ:
        before["PYTHONWARNINGS"] = None
        os.environ["PYTHONWARNINGS"] = "ignore::UserWarning:multiprocessing.resource_tracker"
    try:
        yield
    finally:
        for name, value in before.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value


def worker_context(fn: Callable) -> multiprocessing.context.BaseContext:
    """The multiprocessing context of the process pool for tasks of ``fn``.

    ``forkserver`` where available: the server is started (once per process) with
    :data:`WORKER_PRELOAD`, ``fn``'s module and that module's ``WORKER_PRELOAD_EXTRA``
    (if it has one) to import, and with single-threaded numerical
    libraries, which its forked workers inherit. Otherwise ``spawn``.
    """
    if "forkserver" not in multiprocessing.get_all_start_methods():
        return multiprocessing.get_context("spawn")
    module = getattr(fn, "__module__", None)
    extra = getattr(sys.modules.get(module or ""), "WORKER_PRELOAD_EXTRA", ())
    return start_forkserver(module, tuple(extra))


def start_forkserver(module: str | None = None, extra: Sequence[str] = ()) -> multiprocessing.context.BaseContext:
    """Start (once per process) the forkserver that workers are forked from, preloading
    :data:`WORKER_PRELOAD`, ``extra`` and ``module``; returns its context. Its imports run
    in the server process, so a caller may start it early and go on with its own work."""
    from multiprocessing import forkserver

    context = multiprocessing.get_context("forkserver")
    from multiprocessing import resource_tracker

    with _FORKSERVER_LOCK:
        _own_socket_folder()
        context.set_forkserver_preload([*WORKER_PRELOAD, *extra,
                                         *([module] if module not in (None, "__main__") else [])])
        with single_threaded_environment():
            resource_tracker.ensure_running()
            forkserver.ensure_running()
    return context


def _own_socket_folder() -> None:
    """Have multiprocessing put this process's sockets (the forkserver's) in a folder named
    by this process (:func:`dynamics.processes.make_owned_folder`), removed at exit, instead
    of an anonymous ``pymp-*`` that no later run could tell from a live one.

    Multiprocessing takes its folder from the process's ``_config["tempdir"]``
    (``multiprocessing.util.get_temp_dir``); where the process has no such mapping, or it
    names a folder made before, nothing changes.
    """
    config = getattr(multiprocessing.current_process(), "_config", None)
    if not isinstance(config, dict):
        return
    current = config.get("tempdir")
    ours = current is not None and os.path.basename(current).startswith(WORKER_SERVER_PREFIX)
    if current is not None and not (ours and not os.path.isdir(current)):
        return  # multiprocessing's own folder, or ours still in place
    remove_orphaned_folders()
    folder = make_owned_folder(WORKER_SERVER_PREFIX)
    if len(os.path.join(folder, "listener-12345678")) >= SOCKET_PATH_LIMIT:
        # Under a long TMPDIR the socket's name would not fit: multiprocessing's own,
        # shorter folder it is (not removed after a SIGKILL, as before).
        os.rmdir(folder)
        return
    multiprocessing.util.Finalize(None, _remove_socket_folder, args=(folder, os.getpid()), exitpriority=-100)
    config["tempdir"] = folder


def _remove_socket_folder(folder: str, owner: int) -> None:
    """Remove the socket folder (only in the process that made it, not in a forked child)."""
    if os.getpid() == owner:
        shutil.rmtree(folder, ignore_errors=True)


# Run at the exit of every process that imports this module, the forkserver among them
# (WORKER_PRELOAD): its exit follows its owner's and workers', so after a SIGKILL of the
# owner it removes the folders the owner and its workers could not.
atexit.register(remove_orphaned_folders)


