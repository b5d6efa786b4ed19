"""Run independent tasks on one machine or a Dask cluster, yielding results as they finish.

Backends:

- ``"serial"``: in this process, in order.
- ``"processes"``: a :class:`concurrent.futures.ProcessPoolExecutor` (default one worker
  per core available to this process). Where the platform has it, workers are forked from
  this process's ``forkserver``, which imports the numerical stack once
  (:data:`WORKER_PRELOAD`); the server lives as long as this process, so later pools start
  their workers in milliseconds. Elsewhere workers are ``spawn``-ed and import it each.
- ``"dask"``: a :class:`distributed.Client` connected to ``scheduler`` (an address such
  as ``tcp://10.0.0.5:8786``), or to a :class:`distributed.LocalCluster` of ``workers``
  single-threaded workers when no address is given.

Tasks and results cross process boundaries by pickling, so both must be plain data
(numbers, strings, tuples, dicts) and the task function a module-level function that
workers can import.
"""

from __future__ import annotations

import concurrent.futures
import contextlib
import multiprocessing
import os
import threading
from typing import Callable, Iterator, Sequence, TypeVar

from dynamics.errors import InputError

BACKENDS = ("serial", "processes", "dask")

T = TypeVar("T")
R = TypeVar("R")


def available_cores() -> int:
    """Number of cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1


def run_unordered(
    fn: Callable[[T], R],
    tasks: Sequence[T],
    backend: str = "processes",
    workers: int | None = None,
    scheduler: str | None = None,
    dask_processes: bool = True,
) -> Iterator[tuple[T, R]]:
    """Apply ``fn`` to every task, yielding ``(task, result)`` in order of completion.

    Parameters
    ----------
    fn
        Module-level function of one task.
    tasks
        Picklable tasks.
    backend
        ``"serial"``, ``"processes"`` or ``"dask"``.
    workers
        Worker count (processes, local Dask cluster); default one per available core.
    scheduler
        Dask scheduler address; ``None`` starts a local cluster (dask only).
    dask_processes
        Whether a local Dask cluster's workers are processes (``True``) or threads.

    Raises
    ------
    InputError
        For an unknown backend, a worker count below 1 or a scheduler address without
        the dask backend.

    Notes
    -----
    Closing the generator early (or an exception in ``fn``) cancels the tasks not yet
    started and shuts the workers down.
    """
    if backend not in BACKENDS:
        raise InputError(f"backend is {backend!r}; allowed: {', '.join(BACKENDS)}")
    if workers is not None and workers < 1:
        raise InputError(f"number of workers is {workers}; it must be at least 1")
    if scheduler is not None and backend != "dask":
        raise InputError(f"a scheduler address ({scheduler!r}) needs the dask backend, not {backend!r}")
    n = workers or available_cores()
    if not tasks:
        return iter(())
    if backend == "serial":
        return ((task, fn(task)) for task in tasks)
    if backend == "processes":
        return _processes(fn, tasks, n)
    return _dask(fn, tasks, n, scheduler, dask_processes)


#: Thread pools of the numerical libraries, one thread in each worker process: tasks are
#: small linear algebra and the workers already fill the cores (Dask's nanny does the same).
THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")

#: Modules the forkserver imports before it forks any worker: the numerical libraries and
#: the toolkit modules a task runs (a few seconds of imports, paid once per process instead
#: of once per worker). Missing ones are skipped; a worker imports whatever else it needs.
#: Nothing is built here: CasADi NLPs are built (and cached) in the worker that solves them.
WORKER_PRELOAD = (
    "numpy", "scipy.sparse", "casadi", "pinocchio", "clarabel",
    "dynamics.platform", "dynamics.model", "dynamics.impact", "dynamics.indicators", "dynamics.reference",
    "constraints", "optim.nlp", "optim.solve", "optim.design",
)

_FORKSERVER_LOCK = threading.Lock()


def single_threaded_numerics() -> None:
    """Worker initializer: one thread per numerical library unless the environment says otherwise.

    It runs before a spawned worker imports numpy (tasks import it when unpickled), which
    is when the libraries read these variables. Workers forked from the forkserver need
    none: they inherit the server's environment and its libraries, already loaded with it
    (see :func:`worker_context`).
    """
    for name in THREAD_VARIABLES:
        os.environ.setdefault(name, "1")


@contextlib.contextmanager
def single_threaded_environment() -> Iterator[None]:
    """Within the block, :data:`THREAD_VARIABLES` not set in this process's environment are
    ``"1"``; on leaving, those are removed again. Processes started inside the block (the
    forkserver) keep the setting; this process's own thread pools, already created, do not
    change."""
    added = [name for name in THREAD_VARIABLES if name not in os.environ]
    for name in added:
        os.environ[name] = "1"
    try:
        yield
    finally:
        for name in added:
            os.environ.pop(name, None)


def worker_context(fn: Callable) -> multiprocessing.context.BaseContext:
    """The multiprocessing context of the process pool for tasks of ``fn``.

    ``forkserver`` where available: the server is started (once per process) with
    :data:`WORKER_PRELOAD` and ``fn``'s module to import, and with single-threaded numerical
    libraries, which its forked workers inherit. Otherwise ``spawn``.
    """
    if "forkserver" not in multiprocessing.get_all_start_methods():
        return multiprocessing.get_context("spawn")
    return start_forkserver(getattr(fn, "__module__", None))


def start_forkserver(module: str | None = None) -> multiprocessing.context.BaseContext:
    """Start (once per process) the forkserver that workers are forked from, preloading
    :data:`WORKER_PRELOAD` and ``module``; returns its context. Its imports run in the
    server process, so a caller may start it early and go on with its own work."""
    from multiprocessing import forkserver

    context = multiprocessing.get_context("forkserver")
    with _FORKSERVER_LOCK:
        context.set_forkserver_preload([*WORKER_PRELOAD, *([module] if module not in (None, "__main__") else [])])
        with single_threaded_environment():
            forkserver.ensure_running()
    return context


def _processes(fn: Callable[[T], R], tasks: Sequence[T], workers: int) -> Iterator[tuple[T, R]]:
    context = worker_context(fn)
    initializer = single_threaded_numerics if context.get_start_method() == "spawn" else None
    pool = concurrent.futures.ProcessPoolExecutor(max_workers=min(workers, len(tasks)), mp_context=context,
                                                  initializer=initializer)
    try:
        futures = {pool.submit(fn, task): task for task in tasks}
        for future in concurrent.futures.as_completed(futures):
            yield futures[future], future.result()
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _dask(fn: Callable[[T], R], tasks: Sequence[T], workers: int, scheduler: str | None,
          processes: bool) -> Iterator[tuple[T, R]]:
    from distributed import Client, LocalCluster, as_completed

    cluster = None
    if scheduler is None:
        cluster = LocalCluster(n_workers=min(workers, len(tasks)), threads_per_worker=1, processes=processes,
                               dashboard_address=None)
        client = Client(cluster)
    else:
        try:
            client = Client(scheduler, timeout="30s")
        except (OSError, TimeoutError) as exc:
            raise InputError(f"cannot connect to the Dask scheduler at {scheduler!r}: {exc}") from None
    try:
        futures = client.map(fn, list(tasks), pure=False)
        owner = {f.key: task for f, task in zip(futures, tasks)}
        for future in as_completed(futures):
            yield owner[future.key], future.result()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
