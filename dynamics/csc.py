"""Small matrices in compressed sparse column form, as Clarabel takes them, without scipy.

The impact QP (:mod:`dynamics.impact`) hands Clarabel its mass matrix and contact rows
in CSC form. Clarabel reads such a matrix by the attribute names of a
``scipy.sparse.csc_matrix`` (``data``, ``indices``, ``indptr``, ``shape``, ``nnz`` and the
two format flags) and nothing else of scipy; importing ``scipy.sparse`` only for them
would add about a quarter of a second to the start-up of every 3-D command.
"""

from __future__ import annotations

import dataclasses
import functools
import threading

import numpy as np


@dataclasses.dataclass(frozen=True)
class Csc:
    """A matrix in compressed sparse column form, sorted and without duplicates, as
    Clarabel reads one: the attributes of a ``scipy.sparse.csc_matrix`` it takes.

    Attributes
    ----------
    data
        Stored values (nnz,), overwritten in place on each use.
    indices
        Row of each stored value (nnz,).
    indptr
        Start of each column in ``data`` (n + 1,).
    shape
        ``(m, n)``.
    """

    data: np.ndarray
    indices: np.ndarray
    indptr: np.ndarray
    shape: tuple[int, int]
    has_sorted_indices: bool = True
    has_canonical_format: bool = True

    @property
    def nnz(self) -> int:
        """Number of stored values."""
        return len(self.data)


def dense_csc(A: np.ndarray) -> Csc:
    """``A`` (m, n) as a CSC matrix with every entry stored."""
    m, n = A.shape
    matrix = csc_template(m, n, False)
    matrix.data[:] = A.ravel(order="F")
    return matrix


def upper_csc(M: np.ndarray) -> Csc:
    """The upper triangle of the square ``M`` as a CSC matrix (Clarabel's form of ``P``)."""
    matrix = csc_template(M.shape[0], M.shape[1], True)
    matrix.data[:] = M[_upper_pattern(M.shape[0])]
    return matrix


def csc_template(m: int, n: int, upper: bool) -> Csc:
    """A CSC matrix of the given pattern whose values are overwritten on every use.

    Clarabel copies the values it is given, so one matrix per pattern and thread is enough
    (building a scipy matrix cost about 50 us of format checks, several times the rest of
    a small solve).
    """
    return _template_of_thread(m, n, upper, threading.get_ident())


@functools.lru_cache(maxsize=64)
def _template_of_thread(m: int, n: int, upper: bool, thread: int) -> Csc:
    """:func:`csc_template` of one thread (a thread that ended leaves its entry to the
    next thread given the same identifier)."""
    if upper:
        rows, _ = _upper_pattern(n)
        indptr = np.concatenate([[0], np.cumsum(np.arange(1, n + 1))])
    else:
        rows, indptr = np.tile(np.arange(m), n), np.arange(0, m * n + 1, m)
    return Csc(np.zeros(len(rows)), rows.astype(np.int64), indptr.astype(np.int64), (m, n))


@functools.lru_cache(maxsize=8)
def _upper_pattern(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Row and column indices of the upper triangle of an (n, n) matrix, column by column."""
    cols = np.concatenate([np.full(j + 1, j) for j in range(n)])
    rows = np.concatenate([np.arange(j + 1) for j in range(n)])
    return rows, cols
