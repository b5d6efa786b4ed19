"""Counting the NLP solves that fall back from the SQP to IPOPT.

Every NLP solve of the toolkit, planar or 3-D, goes through :func:`optim.nlp.solve_in_turn`
(the SQP first, IPOPT where the SQP does not converge). Within :func:`counting_solves`,
each call's attempts are logged, so a caller can say how many of a call's NLP solves fell
back. The counting wraps a function, so it runs apart from the timed calls.
"""

from __future__ import annotations

import contextlib
import dataclasses
from typing import Any, Iterator
from unittest import mock


@dataclasses.dataclass
class SolveCount:
    """NLP solves made inside a :func:`counting_solves` block.

    Attributes
    ----------
    solves
        NLP solves.
    fallbacks
        Solves in which IPOPT ran (the SQP, tried first, did not converge).
    """

    solves: int = 0
    fallbacks: int = 0

    def text(self) -> str:
        """``"k of n"``: fallbacks of the NLP solves."""
        return f"{self.fallbacks} of {self.solves}"


@contextlib.contextmanager
def counting_solves() -> Iterator[SolveCount]:
    """Within the block, count the NLP solves of :mod:`optim.nlp` (planar and 3-D: one
    solve path) and those in which IPOPT ran."""
    from admissible_energy.optim import nlp

    count = SolveCount()
    original = nlp.solve_in_turn

    def counted(*args: Any, **kwargs: Any) -> Any:
        run = original(*args, **kwargs)
        count.solves += 1
        # The SQP and IPOPT may run in one call or, after a retry of the SQP elsewhere, in two.
        count.fallbacks += any(plugin == "ipopt" for plugin, _ in run.attempts)
        return run

    with mock.patch.object(nlp, "solve_in_turn", counted):
        yield count
