"""Pinocchio data per thread, for a model that threads share.

A Pinocchio ``Data`` is the scratch space of its algorithms: two threads running them on
one ``Data`` read each other's results. The references of :mod:`dynamics.reference` and
:mod:`dynamics.robot.reference3d` are built once and shared (their lookups cache them), so
each thread gets its own ``Data``, made on first use, and a pickled copy (sent to a
process worker) leaves the threads' state behind and makes its own.
"""

from __future__ import annotations

import threading

import pinocchio as pin


class ThreadData:
    """Mixin: :attr:`data` of ``self.model`` per thread, kept in ``self._local`` (a
    ``threading.local`` the class's ``__init__`` makes, with whatever else it keeps per
    thread), which pickling drops."""

    model: pin.Model
    _local: threading.local

    @property
    def data(self) -> pin.Data:
        """This thread's Pinocchio data of :attr:`model`."""
        data = getattr(self._local, "data", None)
        if data is None:
            data = self._local.data = self.model.createData()
        return data

    def __getstate__(self) -> dict:
        """Pickled without the threads' state (an unpickled copy makes its own)."""
        return {k: v for k, v in self.__dict__.items() if k != "_local"}

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self._local = threading.local()
