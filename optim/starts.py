"""Deterministic starts of the configuration NLPs: the joint limits' midpoint, then
Halton points, and the validation of starts a caller gives."""

from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np

from admissible_energy.dynamics.errors import InputError
from admissible_energy.dynamics.platform import JOINTS, Platform


def halton(n: int, dim: int) -> np.ndarray:
    """First ``n`` points of the Halton sequence in [0, 1)^dim (deterministic starts):
    dimension ``j`` in base the ``j``-th prime."""
    primes = _primes(dim)
    out = np.zeros((n, dim))
    for j, base in enumerate(primes):
        for i in range(n):
            f, k, x = 1.0, i + 1, 0.0
            while k:
                f /= base
                x += f * (k % base)
                k //= base
            out[i, j] = x
    return out


def _primes(count: int) -> list[int]:
    """The first ``count`` primes."""
    out: list[int] = []
    candidate = 2
    while len(out) < count:
        if all(candidate % p for p in out if p * p <= candidate):
            out.append(candidate)
        candidate += 1
    return out


def default_starts(platform: Platform, n_starts: int) -> np.ndarray:
    """Deterministic starts inside the joint limits: the limits' midpoint, then Halton
    points in the central 80 % of each range. Shape (n_starts, 4), rad."""
    return box_starts(*platform.joint_bounds_rad(), n_starts)


def box_starts(lo: np.ndarray, hi: np.ndarray, n_starts: int, central: np.ndarray | None = None) -> np.ndarray:
    """``n_starts`` points of the box ``[lo, hi]``: its midpoint, then Halton points, in the
    central 80 % of the range along the coordinates ``central`` marks (all by default)
    and over the whole range along the others. Shape (n_starts, len(lo))."""
    dim = len(lo)
    unit = np.vstack([np.full((1, dim), 0.5), halton(max(n_starts - 1, 0), dim)])
    band = np.ones(dim, dtype=bool) if central is None else np.asarray(central, dtype=bool)
    unit[1:, band] = 0.1 + 0.8 * unit[1:, band]
    return lo + unit[:n_starts] * (hi - lo)


def check_starts(starts: np.ndarray) -> np.ndarray:
    """Explicit starts as a finite (k, 4) array, k >= 1, or an :class:`InputError`."""
    try:
        out = np.atleast_2d(np.asarray(starts, dtype=float))
    except (TypeError, ValueError):
        raise InputError("starts must be a (k, 4) array of joint angles in rad") from None
    if out.ndim != 2 or out.shape[0] < 1 or out.shape[1] != len(JOINTS) or not np.all(np.isfinite(out)):
        raise InputError(f"starts have shape {out.shape}; they must be finite, shape (k, 4) with k >= 1")
    return out


def check_joint_starts(members: Sequence[Sequence[str]], starts: Sequence[Mapping[str, float]]) -> np.ndarray:
    """The 3-D NLP's joint variables of each start, rad, shape (k, len(members)): per variable,
    the mean of its ``members``' values (one joint, or a group tied left and right).

    Raises
    ------
    InputError
        No start, a start that is not a mapping, lacks a joint of ``members`` or holds a
        value that is not a finite number.
    """
    if isinstance(starts, Mapping) or len(starts) < 1:
        raise InputError("starts must be a non-empty sequence of {joint name: angle in rad} mappings")
    rows = []
    for k, start in enumerate(starts):
        if not isinstance(start, Mapping):
            raise InputError(f"start {k} is {type(start).__name__}; give a mapping of joint names to angles in rad")
        missing = [j for group in members for j in group if j not in start]
        if missing:
            raise InputError(f"start {k} lacks the joint {missing[0]!r}; it must name every joint the optimiser "
                             f"sets: {', '.join(j for m in members for j in m)}")
        try:
            row = [float(np.mean([float(start[j]) for j in group])) for group in members]
        except (TypeError, ValueError):
            raise InputError(f"start {k} holds a value that is not a number") from None
        if not np.all(np.isfinite(row)):
            raise InputError(f"start {k} holds a value that is not finite; give angles in rad")
        rows.append(row)
    return np.array(rows)
