"""Figures drawn in a forked process while the parent computes the numbers they show.

Drawing a study's figures costs about as much as computing its table, and half of it is
importing matplotlib, which the computation does not need. On Linux :class:`FigureProcess`
forks when it is created: the child imports matplotlib while the parent computes, then
draws what the parent sends it (:meth:`FigureProcess.draw`). On two cores the import is
then off the critical path. Elsewhere (no ``fork``, or one that is unsafe after the
numerical libraries started their threads, as on macOS) the parent draws itself, at the
same point. The figures and the errors are the same either way: the first figure that
fails ends the drawing, and :meth:`FigureProcess.draw` raises it in the parent as one
:class:`dynamics.errors.RunError`.

The child ignores ``SIGINT`` (an interrupt is the parent's to handle: it kills the child
and reaps it), dies with its parent (``PR_SET_PDEATHSIG``), ends when the parent closes
the pipe without sending, and leaves with ``os._exit``, so none of the parent's exit
handlers run twice.
"""

from __future__ import annotations

import contextlib
import os
import pickle
import select
import signal
import sys
import time
import warnings
from typing import Any, Callable

from admissible_energy.dynamics.errors import AdmissibleError, RunError
from admissible_energy.dynamics.processes import die_with_parent

#: Whether figures are drawn in a forked child (Linux); ``False`` draws in the parent.
FORK = sys.platform.startswith("linux") and hasattr(os, "fork")
#: Longest wait for the child's figures, s (they take about a second): a child that hangs
#: is killed and the run fails instead of waiting for ever.
DRAW_TIMEOUT_S = 300.0


class FigureProcess:
    """A child process that will draw ``draw(payload)`` once it is given ``payload``.

    Parameters
    ----------
    draw
        Draws and writes the figures of one payload; raises :class:`RunError` (or any
        exception, reported as one) when a figure cannot be drawn.

    Use it as a context manager, so that a child that is never given a payload (the
    computation failed or was interrupted) is ended.
    """

    def __init__(self, draw: Callable[[Any], None]) -> None:
        self._draw = draw
        self._pid: int | None = None
        self._send: int | None = None
        self._receive: int | None = None
        if not FORK:
            return
        to_child, to_parent = os.pipe(), os.pipe()
        with warnings.catch_warnings():
            # Python 3.12+ warns on forking a process with threads (the BLAS pool's): the
            # child never uses them, it imports matplotlib and draws.
            warnings.simplefilter("ignore", DeprecationWarning)
            pid = os.fork()
        if pid == 0:
            os.close(to_child[1])
            os.close(to_parent[0])
            _child(draw, to_child[0], to_parent[1])
        os.close(to_child[0])
        os.close(to_parent[1])
        self._pid, self._send, self._receive = pid, to_child[1], to_parent[0]

    def draw(self, payload: Any) -> None:
        """Draw ``payload``'s figures and wait until they are written.

        Raises
        ------
        RunError
            If a figure cannot be drawn, the child ended without saying so, or it did not
            finish within :data:`DRAW_TIMEOUT_S`.
        """
        if self._pid is None:
            kind, message = _drawn(self._draw, payload)
        else:
            with contextlib.suppress(OSError):  # the child has gone; its silence is reported below
                _write_all(self._send, pickle.dumps(payload))
            self._close("_send")
            try:
                reply = _read_all(self._receive, time.monotonic() + DRAW_TIMEOUT_S)
            except TimeoutError:
                self._end(kill=True)
                raise RunError(f"the process drawing the figures did not finish within {DRAW_TIMEOUT_S:g} s; "
                               "it was stopped") from None
            except BaseException:  # interrupted while the child draws: it must not write on
                self._end(kill=True)
                raise
            self._end(kill=False)
            if not reply:
                raise RunError("the process drawing the figures ended without writing them")
            kind, message = pickle.loads(reply)
        if kind != "done":
            raise RunError(message)

    def _close(self, name: str) -> None:
        fd = getattr(self, name)
        setattr(self, name, None)
        if fd is not None:
            os.close(fd)

    def _end(self, kill: bool) -> None:
        """Close the pipes and reap the child; killed first if it is not done (an error
        or an interrupt in the parent), so that it writes nothing more."""
        pid, self._pid = self._pid, None
        self._close("_send")
        self._close("_receive")
        if pid is None:
            return
        if kill:
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGKILL)
        # os.waitpid retries by itself after a signal whose handler returns (PEP 475).
        try:
            os.waitpid(pid, 0)
        except ChildProcessError:
            pass
        except BaseException:
            # Interrupted while waiting for a child that is still drawing: end it, reap it.
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGKILL)
            os.waitpid(pid, 0)
            raise

    def __enter__(self) -> "FigureProcess":
        return self

    def __exit__(self, *exc: object) -> None:
        self._end(kill=True)


def _child(draw: Callable[[Any], None], receive: int, send: int) -> None:
    """The child's whole life: import matplotlib, wait for the payload, draw, reply, exit."""
    code = 0
    try:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        die_with_parent()
        # A failed import fails the drawing too, which reports it.
        with contextlib.suppress(Exception):
            _import_matplotlib()
        data = _read_all(receive)
        if data:
            _write_all(send, pickle.dumps(_drawn(draw, pickle.loads(data))))
    except BaseException:  # noqa: BLE001 - nothing may escape into the parent's copy of the stack
        code = 1
    finally:
        os._exit(code)


def _import_matplotlib() -> None:
    """Import matplotlib and its Agg canvas, and load the fonts by drawing some text."""
    import io

    from admissible_energy.studies.figures import new_figure

    fig = new_figure(figsize=(1, 1))
    fig.text(0.5, 0.5, "T_a (J)")
    fig.savefig(io.BytesIO(), format="png", dpi=10)


def _drawn(draw: Callable[[Any], None], payload: Any) -> tuple[str, str]:
    """``("done", "")``, or ``("error", message)`` for the figure that failed."""
    try:
        draw(payload)
    except AdmissibleError as exc:
        return "error", str(exc)
    except Exception as exc:  # a figure failing in any way is the run's failure, reported in one line
        return "error", f"the figures could not be drawn: {type(exc).__name__}: {exc}"
    return "done", ""


def _write_all(fd: int, data: bytes) -> None:
    view = memoryview(data)
    while view:
        view = view[os.write(fd, view):]


def _read_all(fd: int, deadline: float | None = None) -> bytes:
    """Everything until the writer closes; :class:`TimeoutError` past ``deadline`` (monotonic s)."""
    chunks = []
    while True:
        if deadline is not None:
            remaining = deadline - time.monotonic()
            if remaining <= 0 or not select.select([fd], [], [], remaining)[0]:
                raise TimeoutError
        chunk = os.read(fd, 1 << 16)
        if not chunk:
            return b"".join(chunks)
        chunks.append(chunk)
