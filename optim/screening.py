"""Coarse-grid screening of the joint space for multistart.

Optima of T_a often sit in corners of the joint-limit box or against a constraint, and
the basin an interior start falls into need not hold the best of them. Before the NLPs
run, the indicator and the feasibility constraints are evaluated on a coarse grid that
includes the limits themselves, in one mapped CasADi call (closed-form indicator with the
LCP's active-set selection, :mod:`dynamics.batch`). The best feasible grid points, kept
at least one grid step apart, become extra starts. Where the coarse grid has too few
feasible points (steep slopes leave a small feasible region), a grid twice as fine is
screened instead.
"""

from __future__ import annotations

import functools
import itertools
import threading
import weakref

import casadi as ca
import numpy as np

from admissible_energy.constraints.families import definitions_key
from admissible_energy.dynamics.batch import indicator_expression
from admissible_energy.dynamics.buffered import BufferedFunction
from admissible_energy.dynamics.jit import compiled, stored
from admissible_energy.dynamics.platform import JOINTS, ImpactConvention, Platform

from .nlp_builder import margin_slots, per_registry
from .nlp_definitions import model_expressions, sign_conditions_definition, terrain_constraints

POINTS_PER_AXIS = 5
#: Grid of the second pass, when the first finds fewer feasible points than starts wanted.
FINE_POINTS_PER_AXIS = 9
SCREENED_STARTS = 4


def grid(platform: Platform, per_axis: int = POINTS_PER_AXIS) -> np.ndarray:
    """Full grid over the joint-limit box, limits included. Shape (per_axis^4, 4), rad;
    read-only (shared by every platform with the same limits)."""
    return box_grid(_joint_axes(platform, per_axis))


def _joint_axes(platform: Platform, points: int) -> tuple[tuple[float, float, int], ...]:
    """``(lower, upper, points)`` of each joint's limits, rad."""
    return tuple((float(lo), float(hi), points) for lo, hi in (platform.joint_limits_rad[j] for j in JOINTS))


@functools.lru_cache(maxsize=32)
def box_grid(axes: tuple[tuple[float, float, int], ...]) -> np.ndarray:
    """Every combination of ``n`` evenly spaced values from ``lo`` to ``hi`` (both included)
    of each axis ``(lo, hi, n)``, the last axis fastest (C order): shape (prod n, number of
    axes); read-only (shared by every caller with the same axes)."""
    x = np.array(list(itertools.product(*(np.linspace(lo, hi, n) for lo, hi, n in axes))))
    x.flags.writeable = False
    return x


@per_registry(8)
def screen_function(n_corners: int, n: int, indicator: str, convention: ImpactConvention,
                    jit: bool = False, design: bool = False) -> BufferedFunction:
    """``(x (k, n), P) -> [value (1, n), g (m, n), ranked (1, n), signs (4, n)]``, ``x`` the
    NLP's decision variables of ``n`` configurations (the joint angles, rad; with ``design``
    the upper and lower link lengths, m, after them: ``k = 6``): the
    indicator (closed form with the LCP's active-set selection, NaN where none is
    consistent), the ``m`` terrain constraints (stability, collision; >= 0 when met) of
    ``n`` configurations, the indicator where the configuration is feasible (every
    constraint met, the value finite), NaN elsewhere, and the smallest LCP sign condition
    of each active set (:func:`optim.nlp.sign_function`'s, which tells the search the NLP
    to start from), in one call. ``P`` is the NLP parameter vector (:func:`optim.nlp.nlp_parameter_layout`); the
    constraints are the NLP's own expressions. With ``jit`` the map is compiled (``-O3``,
    cached on disk); without, the Function comes from the disk cache too, not compiled
    (:func:`dynamics.jit.stored`). Kept per state of the family registry, in the process
    and on disk (the families' definitions and the margins' entries of ``P`` in its key),
    as the NLPs are."""
    name = f"screen_{'design_' if design else ''}{indicator}"
    key = repr((int(n_corners), indicator, convention, definitions_key(), tuple(margin_slots(Platform).items()),
                *(("design",) if design else ())))

    def build(extra: dict) -> ca.Function:
        model = model_expressions(n_corners, design, convention.wheels_rolling)
        # In design mode p holds the lengths of x (the design NLP's parameters).
        x, P, p = model["x"], model["P"], model["p"]
        terrain = ca.vertcat(*terrain_constraints(model, n_corners).values())
        value = indicator_expression(x[:len(JOINTS)], p, P[0], P[1], indicator, convention)
        # A NaN constraint (undefined geometry) fails its comparison: infeasible.
        feasible = ca.logic_and(ca.mmin(terrain >= 0.0), ca.fabs(value) < np.inf)
        ranked = ca.if_else(feasible, value, np.nan)
        signs = sign_conditions_definition(n_corners, design, convention)(x, P)
        return ca.Function(name, [x, P], [value, terrain, ranked, signs], {"cse": True, **extra})

    mapped = f"{name}_{n}"
    if jit:
        # The map compiled with the point's code: a loop in C, not CasADi's virtual machine
        # calling the compiled point n times (a quarter of the call's time at 256 points).
        return BufferedFunction(compiled(mapped, repr((key, int(n))), lambda extra: mapped_points(build(extra), n),
                                         ("-O3",)))
    return BufferedFunction(mapped_points(stored(name, key, lambda: build({})), n))


def mapped_points(one: ca.Function, n: int) -> ca.Function:
    """``one`` (a point's Function of ``(q, P)``) over ``n`` points, the columns of ``q``,
    ``P`` shared."""
    return one.map(f"{one.name()}_{n}", "serial", n, [1], [])


class GridScreen:
    """:func:`screen_function` evaluated on one grid through buffers bound once.

    The grid (2,500 numbers at 5 per joint) is copied into the input buffer only when a
    call brings another grid; the results are views of the output buffers, valid until
    the next call in the same thread (:func:`screened_starts` reads them at once). Buffers
    belong to one thread.
    """

    def __init__(self, function: ca.Function) -> None:
        self.function = function
        self._local = threading.local()

    def __call__(self, q: np.ndarray, P: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(values (n,), g (m, n), ranked (n,), signs (4, n))`` at the grid ``q`` (n, k) of
        the NLP's variables and parameters ``P`` (:func:`screen_function`'s outputs)."""
        local = self._local
        if not hasattr(local, "run"):
            f = self.function
            local.flat = [np.zeros(f.nnz_in(i)) for i in range(2)] + [np.zeros(f.nnz_out(i)) for i in range(4)]
            local.buffer, local.run = f.buffer()
            for i in range(2):
                local.buffer.set_arg(i, memoryview(local.flat[i]))
            for i in range(4):
                local.buffer.set_res(i, memoryview(local.flat[2 + i]))
            local.grid = None
        q_in, P_in, values, g, ranked, signs = local.flat
        if local.grid is not q:
            # Column-major (k, n): each configuration in a row of q.
            q_in[:] = np.ravel(q)
            local.grid = q
        P_in[:] = P
        local.run()
        if local.buffer.ret() != 0:
            local.grid = None
            raise RuntimeError(f"evaluation of CasADi Function {self.function.name()!r} failed")
        n = len(q)
        return values, g.reshape((-1, n), order="F"), ranked, signs.reshape((-1, n), order="F")


#: The :class:`GridScreen` of each :func:`screen_function` result, kept as long as that is
#: (emptying that cache forgets these too).
_SCREENS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def grid_screen(n_corners: int, n: int, indicator: str, convention: ImpactConvention, jit: bool = False,
                design: bool = False) -> GridScreen:
    """:func:`screen_function`'s map as a :class:`GridScreen`."""
    function = screen_function(n_corners, n, indicator, convention, jit, design)
    screen = _SCREENS.get(function)
    if screen is None:
        screen = _SCREENS[function] = GridScreen(function.function)
    return screen


def screened_starts(platform: Platform, P: np.ndarray, sense: float, indicator: str = "Ta",
                    count: int = SCREENED_STARTS,
                    per_axis: int = POINTS_PER_AXIS, jit: bool = False, reserve: int = 0) -> np.ndarray:
    """The ``count`` best feasible grid points for ``sense * indicator``, shape (k, 4), rad,
    then up to ``reserve`` next best (the same first ``count`` whatever ``reserve``).

    Parameters
    ----------
    platform
        Vehicle description (limits, margins, outline).
    P
        NLP parameter vector of the problem (:func:`optim.solve.nlp_parameters`: slope
        angle, speed, platform parameters, margins).
    sense
        +1 to maximise, -1 to minimise.
    indicator
        ``"Ta"``, ``"Ta_com"`` or ``"Ta_ul"``.
    count
        Number of starts wanted (fewer if fewer grid points are feasible).
    per_axis
        Grid points per joint (a finer grid of :data:`FINE_POINTS_PER_AXIS` follows if
        this one has fewer than ``count`` feasible points).
    jit
        Evaluate the grid with compiled code (:func:`screen_function`).
    reserve
        Further points wanted after the ``count`` best, in the same order (the finer grid
        is screened only where the coarse one has fewer than ``count``).
    """
    return screened(platform, P, sense, indicator, count, per_axis, jit, reserve)[0]


def screened(platform: Platform, P: np.ndarray, sense: float, indicator: str = "Ta", count: int = SCREENED_STARTS,
             per_axis: int = POINTS_PER_AXIS, jit: bool = False, reserve: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """:func:`screened_starts`'s points (k, 4), rad, and the smallest LCP sign condition of
    each active set at each (k, 4) (:func:`optim.nlp.sign_function`'s values there)."""
    q = grid(platform, per_axis)
    _, _, ranked, signs = grid_screen(len(platform.outline_m), len(q), indicator, platform.convention, jit)(q, P)
    chosen = _distinct(best_first(ranked, sense), per_axis, count + reserve)
    if len(chosen) < count and per_axis < FINE_POINTS_PER_AXIS:
        return screened(platform, P, sense, indicator, count, FINE_POINTS_PER_AXIS, jit, reserve)
    return q[chosen].reshape(-1, 4), signs[:, chosen].T.reshape(-1, 4)


def best_first(ranked: np.ndarray, sense: float) -> np.ndarray:
    """Indices of the feasible points of a screen's ``ranked`` row (NaN: infeasible), best
    first for ``sense * indicator``."""
    order = np.argsort(-sense * ranked)  # NaN sorts last
    return order[:np.count_nonzero(ranked == ranked)]


def _distinct(order: np.ndarray, per_axis: int, wanted: int) -> list[int]:
    """The first ``wanted`` grid indices of ``order`` that are each more than one grid step
    (along some joint) from every one taken before: greedy, best first. Each point taken
    blocks its 3^4 neighbourhood on the grid (indices, not angles: the grid is regular)."""
    blocked = np.zeros(per_axis ** 4 + 1, dtype=bool)  # the last entry: outside the grid
    near = _neighbours(per_axis)
    chosen: list[int] = []
    # A walk down the order in Python: at a few hundred feasible points it costs half of a
    # numpy pass over the remaining candidates per point taken.
    for i in order.tolist():
        if len(chosen) >= wanted:
            break
        if not blocked[i]:
            chosen.append(i)
            blocked[near[i]] = True
    return chosen


@functools.lru_cache(maxsize=8)
def _neighbours(per_axis: int) -> np.ndarray:
    """Flat indices of the 3^4 grid points at most one step from each point of :func:`grid`
    along every joint (itself included; ``per_axis^4``, one past the grid, where a
    neighbour would lie outside it). Shape (per_axis^4, 81)."""
    index = np.array(list(itertools.product(range(per_axis), repeat=4)))
    offsets = np.array(list(itertools.product((-1, 0, 1), repeat=4)))
    near = index[:, None, :] + offsets[None, :, :]
    inside = np.all((near >= 0) & (near < per_axis), axis=2)
    out = np.where(inside, near @ (per_axis ** np.arange(3, -1, -1)), per_axis ** 4)
    out.flags.writeable = False
    return out


#: Points per link-length axis of the design grid (the joints keep :data:`DESIGN_JOINT_POINTS`).
DESIGN_LENGTH_POINTS = 3
DESIGN_JOINT_POINTS = 4


def design_grid(platform: Platform, length_bounds: tuple[tuple[float, float], tuple[float, float]]) -> np.ndarray:
    """The grid over the joint-limit box and the (upper, lower) link-length bounds (m), limits
    included (:data:`DESIGN_JOINT_POINTS` per joint, :data:`DESIGN_LENGTH_POINTS` per length):
    shape (n, 6), the design NLP's variables; read-only."""
    return box_grid(_design_axes(platform, length_bounds))


def _design_axes(platform: Platform, length_bounds: tuple[tuple[float, float], tuple[float, float]]
                 ) -> tuple[tuple[float, float, int], ...]:
    """:func:`design_grid`'s axes ``(lower, upper, points)``: the joints (rad), then the lengths (m)."""
    lengths = tuple((float(lo), float(hi), DESIGN_LENGTH_POINTS) for lo, hi in length_bounds)
    return _joint_axes(platform, DESIGN_JOINT_POINTS) + lengths


def design_screened(platform: Platform, P: np.ndarray, sense: float, indicator: str,
                    length_bounds: tuple[tuple[float, float], tuple[float, float]], count: int,
                    reserve: int = 0, jit: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """The ``count`` (then up to ``reserve`` more) best feasible points of :func:`design_grid`
    for ``sense * indicator``, more than one grid step apart along some variable, shape (k, 6)
    (rad, then m), and each one's smallest LCP sign condition per active set (k, 4): the
    starts of the design NLP, as :func:`screened` gives the configuration NLP's."""
    axes = _design_axes(platform, length_bounds)
    x = box_grid(axes)
    _, _, ranked, signs = grid_screen(len(platform.outline_m), len(x), indicator, platform.convention, jit, True)(x, P)
    chosen = distinct_on_grid(best_first(ranked, sense), tuple(n for _, _, n in axes), count + reserve)
    return x[chosen].reshape(-1, x.shape[1]), signs[:, chosen].T.reshape(-1, 4)


def distinct_on_grid(order: np.ndarray, shape: tuple[int, ...], wanted: int) -> list[int]:
    """The first ``wanted`` flat indices of ``order`` (into a grid of ``shape``, C order) that
    are each more than one grid step, along some axis, from every one taken before (greedy,
    best first): :func:`_distinct` on any grid. That one looks the neighbours up in a table,
    an order of magnitude faster on the planar search's hot path; on the design grid the
    table would hold 3^6 entries a point, and the walk's cost is small beside its NLP solves."""
    taken: list[tuple[int, ...]] = []
    chosen: list[int] = []
    # A walk down the order on Python ints, each index's grid position found only when it is
    # reached: the walk ends after a few dozen points, and numpy's per-call cost on these
    # small arrays would be most of its time.
    for flat in np.asarray(order).tolist():
        if len(chosen) >= wanted:
            break
        at, rest = [], flat
        for size in reversed(shape):
            rest, digit = divmod(rest, size)
            at.append(digit)
        if all(max(abs(a - b) for a, b in zip(at, other)) > 1 for other in taken):
            taken.append(tuple(at))
            chosen.append(flat)
    return chosen
