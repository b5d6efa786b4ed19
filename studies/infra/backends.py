"""Run independent tasks on one machine or a Dask cluster, yielding results as they finish.

Backends:

- ``"serial"``: in this process, in order.
- ``"processes"``: a :class:`concurrent.futures.ProcessPoolExecutor` (default one worker
  per core available to this process). Where the platform has it, workers are forked from
  this process's ``forkserver`` (:mod:`studies.infra.worker_server`), which imports the
  numerical stack once (:data:`~studies.infra.worker_server.WORKER_PRELOAD`); the server lives as long as this process, so later pools start
  their workers in milliseconds. Elsewhere workers are ``spawn``-ed and import it each.
- ``"dask"``: a :class:`distributed.Client` connected to ``scheduler`` (an address such
  as ``tcp://10.0.0.5:8786``), or to a :class:`distributed.LocalCluster` of ``workers``
  single-threaded workers when no address is given.

Tasks and results cross process boundaries by pickling, so both must be plain data
(numbers, strings, tuples, dicts) and the task function a module-level function that
workers can import. Tasks are taken from their iterable as workers free up (a few per
worker in flight), so a large sweep never holds every task at once.

Faults: a process pool whose worker dies (killed, out of memory) is replaced by a fresh
one and the tasks it had not finished are submitted again, at most
:data:`MAX_POOL_RESTARTS` times per run (:class:`RunStats` counts them). How workers
end with the run and what the forkserver leaves behind: :mod:`studies.infra.worker_server`.
"""

from __future__ import annotations

import concurrent.futures
import dataclasses
import itertools
import os
import re
import socket
from concurrent.futures.process import BrokenProcessPool
from typing import Callable, Iterable, Iterator, TypeVar

from admissible_energy.dynamics.errors import InputError, RunError
from admissible_energy.dynamics.processes import process_start_time

# The worker server's names that callers of the backends use.
from .worker_server import (QP_PRELOAD, THREAD_VARIABLES, WORKER_PRELOAD, initialise_worker,  # noqa: F401
                            start_forkserver, worker_context)

BACKENDS = ("serial", "processes", "dask")
#: Times a run replaces a broken process pool before it gives up.
MAX_POOL_RESTARTS = 3
#: Tasks in flight per worker of a process pool.
TASKS_IN_FLIGHT_PER_WORKER = 2

T = TypeVar("T")
R = TypeVar("R")


def available_cores() -> int:
    """Number of cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1


class WorkerLostError(RunError):
    """Workers died more often than :data:`MAX_POOL_RESTARTS` allows in one run."""


@dataclasses.dataclass
class RunStats:
    """What a run had to repeat.

    Attributes
    ----------
    retried
        Tasks submitted again after the pool running them broke.
    pool_restarts
        Broken process pools replaced by fresh ones.
    """

    retried: int = 0
    pool_restarts: int = 0


def check_execution(backend: str, workers: int | None, scheduler: str | None) -> None:
    """Raise :class:`InputError` for an unknown backend, a worker count below 1 or a
    scheduler address that is malformed or given without the dask backend."""
    if backend not in BACKENDS:
        raise InputError(f"backend is {backend!r}; allowed: {', '.join(BACKENDS)}")
    if workers is not None and not (isinstance(workers, int) and not isinstance(workers, bool) and workers >= 1):
        raise InputError(f"number of workers is {workers!r}; it must be a whole number of at least 1")
    if scheduler is not None and backend != "dask":
        raise InputError(f"a scheduler address ({scheduler!r}) needs the dask backend, not {backend!r}")
    if scheduler is not None:
        check_scheduler_reachable(check_scheduler(scheduler))


def run_unordered(
    fn: Callable[[T], R],
    tasks: Iterable[T],
    backend: str = "processes",
    workers: int | None = None,
    scheduler: str | None = None,
    dask_processes: bool = True,
    stats: RunStats | None = None,
) -> Iterator[tuple[T, R]]:
    """Apply ``fn`` to every task, yielding ``(task, result)`` in order of completion.

    Parameters
    ----------
    fn
        Module-level function of one task.
    tasks
        Picklable tasks, taken from the iterable as workers free up.
    backend
        ``"serial"``, ``"processes"`` or ``"dask"``.
    workers
        Worker count (processes, local Dask cluster); default one per available core.
    scheduler
        Dask scheduler address; ``None`` starts a local cluster (dask only).
    dask_processes
        Whether a local Dask cluster's workers are processes (``True``) or threads.
    stats
        Filled in with the tasks retried after a worker died (processes backend).

    Raises
    ------
    InputError
        For an unknown backend, a worker count below 1, a scheduler address without
        the dask backend, or a malformed scheduler address.
    WorkerLostError
        If process pools broke more than :data:`MAX_POOL_RESTARTS` times.

    Notes
    -----
    Closing the generator early (or an exception in ``fn``) cancels the tasks not yet
    started and shuts the workers down.
    """
    check_execution(backend, workers, scheduler)
    n = workers or available_cores()
    stats = RunStats() if stats is None else stats
    if backend == "serial":
        return ((task, fn(task)) for task in tasks)
    if backend == "processes":
        return _processes(fn, iter(tasks), n, stats)
    return _dask(fn, list(tasks), n, scheduler, dask_processes)


_SCHEDULER = re.compile(r"^(tcp|tls|inproc|ucx|ws|wss)://[^\s:/]+(:\d{1,5})$|^[^\s:/]+:\d{1,5}$")


def check_scheduler(address: str) -> str:
    """A Dask scheduler address ``[protocol://]host:port``, or an :class:`InputError` naming it."""
    if not isinstance(address, str) or not _SCHEDULER.match(address.strip()):
        raise InputError(f"--scheduler is {address!r}; expected a Dask scheduler address such as "
                         "tcp://10.0.0.5:8786 (protocol optional, host and port required)")
    port = int(address.rsplit(":", 1)[1])
    if not 0 < port < 65536:
        raise InputError(f"--scheduler is {address!r}; the port must lie in 1..65535")
    return address.strip()


#: Longest wait for a Dask scheduler to accept a connection before a run, s.
SCHEDULER_CONNECT_TIMEOUT_S = 10.0
#: Schemes of scheduler addresses on TCP, whose port a run tries before it starts.
_TCP_SCHEMES = ("tcp", "tls", "ws", "wss")


def check_scheduler_reachable(address: str, timeout_s: float = SCHEDULER_CONNECT_TIMEOUT_S) -> None:
    """Raise :class:`InputError` if nothing accepts a TCP connection at the scheduler's
    host and port: checked before a run makes its folder or table, which a run that
    cannot start would leave behind. Addresses of other transports (inproc, ucx) are left
    to Dask."""
    scheme, _, rest = address.rpartition("://")
    if (scheme or "tcp") not in _TCP_SCHEMES:
        return
    host, port = rest.rsplit(":", 1)
    try:
        with socket.create_connection((host, int(port)), timeout=timeout_s):
            pass
    except OSError as exc:
        reason = exc.strerror or (f"no answer within {timeout_s:g} s" if isinstance(exc, TimeoutError)
                                  else type(exc).__name__)
        raise InputError(f"--scheduler {address!r}: cannot connect to the Dask scheduler: {reason}") from None


def _processes(fn: Callable[[T], R], tasks: Iterator[T], workers: int, stats: RunStats) -> Iterator[tuple[T, R]]:
    first = list(itertools.islice(tasks, workers))
    if not first:
        return
    context = worker_context(fn)
    owner = (os.getpid(), process_start_time(os.getpid()), context.get_start_method() == "spawn")
    pending: list[T] = first
    size = len(first)
    while True:
        pool = concurrent.futures.ProcessPoolExecutor(max_workers=size, mp_context=context,
                                                      initializer=initialise_worker, initargs=owner)
        try:
            yield from _drain(pool, fn, pending, tasks, size * TASKS_IN_FLIGHT_PER_WORKER)
            return
        except _PoolBroke as broke:
            pending = broke.unfinished
            stats.pool_restarts += 1
            stats.retried += len(pending)
            if stats.pool_restarts > MAX_POOL_RESTARTS:
                raise WorkerLostError(f"worker processes died {stats.pool_restarts} times in this run "
                                      f"(at most {MAX_POOL_RESTARTS} restarts); {len(pending)} tasks unfinished")
        finally:
            pool.shutdown(wait=True, cancel_futures=True)


class _PoolBroke(Exception):
    """A worker of the pool died; ``unfinished`` are the tasks to submit again."""

    def __init__(self, unfinished: list) -> None:
        super().__init__(f"{len(unfinished)} tasks unfinished")
        self.unfinished = unfinished


def _drain(pool: concurrent.futures.ProcessPoolExecutor, fn: Callable[[T], R], pending: list[T],
           tasks: Iterator[T], in_flight: int) -> Iterator[tuple[T, R]]:
    """Run ``pending``, then the rest of ``tasks``, keeping ``in_flight`` submitted at once."""
    futures: dict[concurrent.futures.Future, T] = {}
    queue = iter(pending)
    source = itertools.chain(queue, tasks)
    unsent: list[T] = []

    def submit(task: T) -> None:
        # A pool broken by a death not yet seen here refuses the task: keep it to resubmit.
        unsent.append(task)
        futures[pool.submit(fn, task)] = task
        unsent.pop()

    try:
        for task in itertools.islice(source, in_flight):
            submit(task)
        while futures:
            done, _ = concurrent.futures.wait(futures, return_when=concurrent.futures.FIRST_COMPLETED)
            for future in done:
                result = future.result()  # a broken pool raises here, with the task still listed
                yield futures.pop(future), result
                for task in itertools.islice(source, 1):
                    submit(task)
    except BrokenProcessPool:
        unfinished = []
        for future, task in futures.items():
            if future.done() and not isinstance(future.exception(), BrokenProcessPool):
                yield task, future.result()
            else:
                unfinished.append(task)
        raise _PoolBroke(unfinished + unsent + list(queue)) from None


def _dask(fn: Callable[[T], R], tasks: list[T], workers: int, scheduler: str | None,
          processes: bool) -> Iterator[tuple[T, R]]:
    from distributed import Client, LocalCluster, as_completed

    if not tasks:
        return
    cluster = None
    if scheduler is None:
        cluster = LocalCluster(n_workers=min(workers, len(tasks)), threads_per_worker=1, processes=processes,
                               dashboard_address=None)
        client = Client(cluster)
    else:
        try:
            client = Client(scheduler, timeout="30s")
        except (OSError, TimeoutError, ValueError) as exc:
            reason = " ".join(str(exc).split()) or type(exc).__name__
            raise InputError(f"--scheduler {scheduler!r}: cannot connect to the Dask scheduler: {reason}") from None
    try:
        futures = client.map(fn, list(tasks), pure=False)
        owner = {f.key: task for f, task in zip(futures, tasks)}
        for future in as_completed(futures):
            yield owner[future.key], future.result()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
