"""Solver chatter goes to a log, not to the user's terminal.

CasADi reports its warnings (a NaN met by an NLP function, a failed QP) through Python's
``sys.stdout``; IPOPT and the SQP are configured to print nothing else. Inside
:func:`quiet_solver` whatever is written to ``sys.stdout`` or ``sys.stderr`` goes to the
logger :data:`LOGGER_NAME` at DEBUG level, line by line. No handler is attached by
default, so the chatter is dropped; a study attaches a file handler to keep it (a sweep
writes ``DIR/sweep.log``).

The redirection replaces the process-wide ``sys.stdout`` for the duration of the block:
solves that must not be interleaved with other output run under a lock (the sweep's
workers do).
"""

from __future__ import annotations

import io
import logging
import sys
import threading

LOGGER_NAME = "admissible.solver"
_LOGGER = logging.getLogger(LOGGER_NAME)

#: Threads of one process take turns at solving: IPOPT's linear solver (the SQP's
#: fallback) is not re-entrant, and :func:`quiet_solver` swaps the process-wide streams.
SOLVER_LOCK = threading.Lock()


class _LogWriter(io.TextIOBase):
    """A text stream whose complete lines become DEBUG records of the solver logger."""

    def __init__(self) -> None:
        self._partial = ""

    def writable(self) -> bool:
        return True

    def write(self, text: str) -> int:
        lines = (self._partial + text).split("\n")
        self._partial = lines.pop()
        for line in lines:
            if line.strip():
                _LOGGER.debug(line)
        return len(text)

    def flush(self) -> None:
        if self._partial.strip():
            _LOGGER.debug(self._partial)
        self._partial = ""


class quiet_solver:  # noqa: N801 (a context manager named as the function it replaced)
    """Within the block, ``sys.stdout`` and ``sys.stderr`` write to the solver logger.

    A class, not a generator-based context manager: an SQP solve takes tens of microseconds
    and ``contextlib``'s two redirections cost five of them.
    """

    __slots__ = ("_saved",)

    def __init__(self) -> None:
        self._saved: list[tuple] = []  # one entry per entering: an instance may be nested in itself

    def __enter__(self) -> None:
        writer = _LogWriter()
        self._saved.append((sys.stdout, sys.stderr, writer))
        sys.stdout = sys.stderr = writer

    def __exit__(self, *exc: object) -> None:
        sys.stdout, sys.stderr, writer = self._saved.pop()
        writer.flush()


def log_to_file(path: str) -> logging.Handler:
    """Keep solver chatter in ``path`` (appended); returns the handler, to remove later."""
    handler = logging.FileHandler(path, encoding="utf-8", delay=True)
    handler.setFormatter(logging.Formatter("%(asctime)s %(process)d %(message)s"))
    _LOGGER.addHandler(handler)
    _LOGGER.setLevel(logging.DEBUG)
    return handler


def stop_logging(handler: logging.Handler) -> None:
    """Detach a handler of :func:`log_to_file` and close its file."""
    _LOGGER.removeHandler(handler)
    handler.close()

