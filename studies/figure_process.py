"""Figures drawn in a forked process while the parent computes the table they show.

Drawing a study's figures costs about as much as computing its table, and half of it is
importing matplotlib, which the computation does not need. Where ``os.fork`` exists,
:class:`FigureProcess` forks when it is created: the child imports matplotlib while the
parent computes, then draws what the parent sends it (:meth:`FigureProcess.draw`). On
two cores the import is then off the critical path. Where there is no ``fork`` the
parent draws itself, at the same point; the figures and the errors are the same either
way: the first figure that fails ends the drawing, and :meth:`FigureProcess.draw` raises
its :class:`dynamics.errors.RunError` in the parent.

The child ignores ``SIGINT`` (an interrupt is the parent's to handle, which then ends
the child), ends when the parent closes the pipe without sending, and draws nothing once
its parent has gone. It leaves with ``os._exit``: none of the parent's exit handlers run
twice.
"""

from __future__ import annotations

import contextlib
import os
import pickle
import signal
from typing import Any, Callable

from dynamics.errors import AdmissibleError, RunError

#: Set to ``False`` to draw in the parent process (the fallback where ``os.fork`` is missing).
FORK = hasattr(os, "fork")


class FigureProcess:
    """A child process that will draw ``draw(payload)`` once it is given ``payload``.

    Parameters
    ----------
    draw
        Draws and writes the figures of one payload; raises :class:`RunError` (or any
        exception, reported as one) when a figure cannot be drawn.

    Use it as a context manager, so that a child that is never given a payload (the
    computation failed) is ended.
    """

    def __init__(self, draw: Callable[[Any], None]) -> None:
        self._draw = draw
        self._pid: int | None = None
        if not FORK:
            return
        to_child, to_parent = os.pipe(), os.pipe()
        pid = os.fork()
        if pid == 0:
            os.close(to_child[1])
            os.close(to_parent[0])
            _child(draw, to_child[0], to_parent[1], os.getppid())
        os.close(to_child[0])
        os.close(to_parent[1])
        self._pid, self._send, self._receive = pid, to_child[1], to_parent[0]

    def draw(self, payload: Any) -> None:
        """Draw ``payload``'s figures and wait until they are written.

        Raises
        ------
        RunError
            If a figure cannot be drawn, or the child ended without saying so.
        """
        if self._pid is None:
            self._draw(payload)
            return
        try:
            _write_all(self._send, pickle.dumps(payload))
        except OSError:
            pass  # the child has gone; its absence is reported below
        reply = self._finish()
        if not reply:
            raise RunError("the process drawing the figures ended without writing them")
        kind, message = pickle.loads(reply)
        if kind != "done":
            raise RunError(message)

    def _finish(self) -> bytes:
        """Close the pipe to the child, read its reply and reap it."""
        os.close(self._send)
        try:
            reply = _read_all(self._receive)
        finally:
            os.close(self._receive)
            os.waitpid(self._pid, 0)
            self._pid = None
        return reply

    def __enter__(self) -> "FigureProcess":
        return self

    def __exit__(self, *exc: object) -> None:
        if self._pid is not None:
            # Never given a payload (the computation failed or was interrupted).
            with contextlib.suppress(OSError):
                os.kill(self._pid, signal.SIGKILL)
                self._finish()


def _child(draw: Callable[[Any], None], receive: int, send: int, parent: int) -> None:
    """The child's whole life: import matplotlib, wait for the payload, draw, reply, exit."""
    code = 0
    try:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        # A failed import fails the drawing too, which reports it.
        with contextlib.suppress(Exception):
            _import_matplotlib()
        data = _read_all(receive)
        if data and os.getppid() == parent:
            _write_all(send, pickle.dumps(_drawn(draw, pickle.loads(data))))
    except BaseException:  # noqa: BLE001 - nothing may escape into the parent's copy of the stack
        code = 1
    finally:
        os._exit(code)


def _import_matplotlib() -> None:
    """Import matplotlib and its Agg canvas, and load the fonts by drawing some text."""
    import io

    from .figures import new_figure

    fig = new_figure(figsize=(1, 1))
    fig.text(0.5, 0.5, "T_a (J)")
    fig.savefig(io.BytesIO(), format="png", dpi=10)


def _drawn(draw: Callable[[Any], None], payload: Any) -> tuple[str, str]:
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


def _read_all(fd: int) -> bytes:
    chunks = []
    while chunk := os.read(fd, 1 << 16):
        chunks.append(chunk)
    return b"".join(chunks)
