"""The default search of a 3-D optimisation: rank the screened starts, polish the best until two agree.

The 3-D twin of :mod:`optim.search`. Every start (the joint limits' midpoint and Halton
points, :func:`optim.solve3d.starts3d`; with left and right apart, also the tied optimum)
is evaluated exactly: its resting pose solved and its impact (the indicator's value, J),
and the NLP's constraints at that point (the largest violation of an inequality, m or
rad). The starts are then polished best first: the feasible ones by their value, then
the infeasible ones by how little they violate. The search stops once
:data:`optim.search.AGREEING` polishes reach the same best value, as the planar search
does; at most :data:`POLISHES` are polished. The screening is not one mapped call, as the
planar one is: a 3-D start's indicator needs its resting pose, which is solved by
Gauss-Newton per start (:func:`dynamics.robot.indicators3d.evaluate3d`), the evaluation
the multistart makes of every start anyway.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .search import AGREEING, polish_until_agree  # noqa: F401 (polish_until_agree: used from here)
from .sets3d import touch_equalities

#: Most starts polished (fewer where the polishes agree first).
POLISHES = 4


def screen_order(values: Sequence[float], violations: Sequence[float], sense: float, tolerance: float) -> list[int]:
    """Indices of the starts, best first.

    Parameters
    ----------
    values
        Indicator at each start, J, shape (n,) (NaN where it could not be evaluated).
    violations
        Largest constraint violation at each start (0 when met), m or rad, shape (n,).
    sense
        ``+1`` to maximise, ``-1`` to minimise.
    tolerance
        Violation up to which a start counts as feasible.

    Returns
    -------
    list of int
        The feasible starts by decreasing ``sense * value``, then the infeasible ones by
        increasing violation; starts without a finite value last. Ties keep their order.
    """
    def rank(i: int) -> tuple:
        value, violation = float(values[i]), float(violations[i])
        if not np.isfinite(value):
            return (2, 0.0)
        if violation <= tolerance:
            return (0, -sense * value)
        return (1, violation)

    return sorted(range(len(values)), key=rank)


def screen_starts(problem, evaluated: Sequence[tuple], chains: Sequence[tuple]) -> tuple[list[float], list[float]]:
    """Each evaluated start's indicator (J, from its evaluation) and the largest violation of
    the NLP's inequalities there (m or rad; the equalities hold at an evaluated pose).

    ``problem`` is an optimisation's :class:`optim.solve3d._Problem`; ``evaluated`` its
    ``(index, joints, Indicators3D)`` and ``chains`` its ``(index, x0, ContactSets)`` per start."""
    values, violations = [], []
    for (_, _, ind), (_, x0, sets) in zip(evaluated, chains):
        P = problem.parameters(sets)
        _, g, _ = problem.nlp.values(x0, P)
        lbg, ubg = problem.nlp.bounds(sets.support, touch_equalities(problem.ctx, sets))
        free = lbg < ubg
        excess = np.concatenate([(lbg - g)[free & np.isfinite(lbg)], (g - ubg)[free & np.isfinite(ubg)], [0.0]])
        values.append(float(getattr(ind, problem.indicator)))
        violations.append(float(np.max(excess)) if np.all(np.isfinite(g)) else np.inf)
    return values, violations
