"""CasADi Functions called through preallocated numpy buffers.

An ordinary call of a CasADi Function from Python converts every argument to a ``DM``
and every result back: about 10-40 us per array, which for the small functions here is
ten to forty times the evaluation itself. :class:`BufferedFunction` binds numpy arrays
to the Function's inputs and outputs once (``Function.buffer``) and then only copies
numbers in and out, so a call costs a few microseconds plus the evaluation.

Buffers belong to one thread; each thread gets its own on first use.
"""

from __future__ import annotations

import threading
from typing import Callable, Sequence

import casadi as ca
import numpy as np


class BufferedFunction:
    """A CasADi Function with dense inputs and outputs, evaluated through numpy buffers.

    Parameters
    ----------
    function
        The Function. Its inputs must be dense; sparse outputs are densified.
    raise_on_failure
        Raise :class:`RuntimeError` when an evaluation reports failure. Solvers pass
        ``False`` and read :meth:`succeeded` instead (a failed solve is a result).
    returned
        How many of the leading outputs a call returns (default all): a solver's caller
        reads ``x``, ``f`` and ``g``, and copying its multipliers too costs as much as
        reading them.

    Notes
    -----
    Calling returns new arrays (copies of the output buffers), shaped like the
    Function's outputs; a (n, 1) output comes back as shape (n,).
    """

    def __init__(self, function: ca.Function, raise_on_failure: bool = True, returned: int | None = None) -> None:
        for i in range(function.n_in()):
            if function.nnz_in(i) != function.numel_in(i):
                raise ValueError(f"input {function.name_in(i)!r} of {function.name()!r} is sparse; "
                                 "a buffered call needs dense inputs")
        if any(function.nnz_out(i) != function.numel_out(i) for i in range(function.n_out())):
            function = _densified(function)
        self.function = function
        self._in_shapes = [function.size_in(i) for i in range(function.n_in())]
        self._out_shapes = [_shape(function.size_out(i)) for i in range(function.n_out())][:returned]
        # Inputs copied as given: float arrays of the input's length (vectors and (n, 1) columns).
        self._plain = [shape[1] == 1 for shape in self._in_shapes]
        self._local = threading.local()
        self._raise = raise_on_failure

    def __call__(self, *args: np.ndarray | float) -> list[np.ndarray]:
        """Evaluate at ``args`` (one per input, any shape with the input's number of
        entries, column-major for matrices, or a scalar that fills the input); returns one
        array per output."""
        if len(args) != len(self._in_shapes):
            raise TypeError(f"{self.function.name()!r} takes {len(self._in_shapes)} arguments, got {len(args)}")
        inputs, outputs, evaluate = self._buffers()
        for i, (buffer, value, plain) in enumerate(zip(inputs, args, self._plain)):
            if plain and type(value) is np.ndarray and value.dtype == np.float64 and value.shape == buffer.shape:
                buffer[:] = value  # the common case, without ravel's per-call cost
                continue
            flat = np.ravel(value, order="F") if not plain else np.ravel(value)
            if flat.dtype == object:  # None (or text) among the numbers: numpy would store NaN
                raise TypeError(f"argument {i} of {self.function.name()!r} holds {value!r:.60}, not numbers")
            if flat.size != buffer.size and np.ndim(value) != 0:  # a scalar fills the input, as in CasADi
                raise TypeError(f"argument {i} of {self.function.name()!r} has {flat.size} numbers, not {buffer.size}")
            buffer[:] = flat
        evaluate()
        if self._raise and not self.succeeded():
            raise RuntimeError(f"evaluation of CasADi Function {self.function.name()!r} failed")
        return [out.copy() if len(shape) == 1 else out.reshape(shape, order="F").copy()
                for out, shape in zip(outputs, self._out_shapes)]

    def _buffers(self) -> tuple[Sequence[np.ndarray], Sequence[np.ndarray], Callable[[], None]]:
        local = self._local
        if not hasattr(local, "evaluate"):
            f = self.function
            local.inputs = [np.zeros(f.nnz_in(i)) for i in range(f.n_in())]
            local.outputs = [np.zeros(f.nnz_out(i)) for i in range(f.n_out())]
            local.buffer, local.evaluate = f.buffer()
            for i, array in enumerate(local.inputs):
                local.buffer.set_arg(i, memoryview(array))
            for i, array in enumerate(local.outputs):
                local.buffer.set_res(i, memoryview(array))
        return local.inputs, local.outputs, local.evaluate

    def succeeded(self) -> bool:
        """Whether this thread's last evaluation reported success."""
        self._buffers()
        return self._local.buffer.ret() == 0

    def raw_stats(self) -> dict:
        """This thread's last evaluation's statistics as CasADi gives them (its counters
        accumulate over calls; see :meth:`stats`)."""
        self._buffers()
        return self._local.buffer.stats()

    def stats(self) -> dict:
        """Statistics of this thread's last evaluation (solvers: status, iterations, timings).

        A buffer keeps one solver memory across calls, so CasADi's call counters and
        timers (``n_call_*``, ``t_wall_*``, ``t_proc_*``) accumulate; they are returned as
        differences from the previous reading in this thread, which is the last
        evaluation's when ``stats`` is read after every call.

        Raises
        ------
        RuntimeError
            Before the first evaluation, or where CasADi has none to give.
        """
        self._buffers()
        raw = self._local.buffer.stats()
        counters = {k: v for k, v in raw.items() if k.startswith(_COUNTERS) and isinstance(v, (int, float))}
        previous = getattr(self._local, "counters", {})
        self._local.counters = counters
        return {**raw, **{k: v - previous.get(k, 0) for k, v in counters.items()}}


_COUNTERS = ("n_call_", "t_wall_", "t_proc_")


def _densified(function: ca.Function) -> ca.Function:
    """``function`` with every output made dense (structural zeros stored)."""
    inputs = function.mx_in()
    outputs = [ca.densify(o) for o in function.call(inputs)]
    return ca.Function(function.name() + "_dense", inputs, outputs, function.name_in(), function.name_out())


def _shape(size: tuple[int, int]) -> tuple[int, ...]:
    """Output shape: vectors flat, matrices (rows, columns)."""
    rows, cols = size
    return (rows,) if cols == 1 else (rows, cols)
