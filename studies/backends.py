"""Run independent tasks on one machine or a Dask cluster, yielding results as they finish.

Backends:

- ``"serial"``: in this process, in order.
- ``"processes"``: a :class:`concurrent.futures.ProcessPoolExecutor` with ``spawn``
  workers (default one per core available to this process).
- ``"dask"``: a :class:`distributed.Client` connected to ``scheduler`` (an address such
  as ``tcp://10.0.0.5:8786``), or to a :class:`distributed.LocalCluster` of ``workers``
  single-threaded workers when no address is given.

Tasks and results cross process boundaries by pickling, so both must be plain data
(numbers, strings, tuples, dicts) and the task function a module-level function that
workers can import.
"""

from __future__ import annotations

import concurrent.futures
import multiprocessing
import os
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


def single_threaded_numerics() -> None:
    """Worker initializer: one thread per numerical library unless the environment says otherwise.

    It runs before a spawned worker imports numpy (tasks import it when unpickled), which
    is when the libraries read these variables.
    """
    for name in THREAD_VARIABLES:
        os.environ.setdefault(name, "1")


def _processes(fn: Callable[[T], R], tasks: Sequence[T], workers: int) -> Iterator[tuple[T, R]]:
    context = multiprocessing.get_context("spawn")
    pool = concurrent.futures.ProcessPoolExecutor(max_workers=min(workers, len(tasks)), mp_context=context,
                                                  initializer=single_threaded_numerics)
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
