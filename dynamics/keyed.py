"""Unhashable values (platforms, robot cards: they hold dicts and arrays) as cache keys.

A :class:`Keyed` carries a value and a hashable key that says everything a cached result
depends on; it is hashed and compared by the key alone, so ``functools.lru_cache`` can
cache on it while the cached function reads the value.
"""

from __future__ import annotations

from collections.abc import Hashable
from typing import Generic, TypeVar

T = TypeVar("T")


class Keyed(Generic[T]):
    """``value`` hashed and compared by ``key``.

    Parameters
    ----------
    value
        What the cached function needs.
    key
        Everything its result depends on (hashable).
    """

    __slots__ = ("value", "key")

    def __init__(self, value: T, key: Hashable) -> None:
        self.value, self.key = value, key

    def __hash__(self) -> int:
        return hash(self.key)

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Keyed) and other.key == self.key
