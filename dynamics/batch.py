"""Batch evaluation of an indicator as one CasADi Function over many configurations.

The impact at the onset of contact has four candidate sets of active ground contacts
(:data:`dynamics.symbolic_indicators.ACTIVE_SETS`). For each set the indicator has a closed form
(:func:`dynamics.symbolic_indicators.symbolic_indicators`), and the LCP's sign conditions say
whether the set is the consistent one: impulses of its contacts non-negative, normal
velocities of the other ground contacts non-negative. The batch function evaluates all
four closed forms and selects with ``if_else`` the first consistent set, trying sets in
the order of :func:`dynamics.impact.solve_enumeration` (fewest active contacts first).

Ties and degenerate cases:

- A sign condition counts as met down to ``-CONSISTENCY_TOLERANCE * v_n``, ``v_n`` the
  normal approach speed of the slope contact (m/s): the test of
  :func:`dynamics.impact.solve_enumeration`, which solves at unit approach speed. On
  the boundary between two sets an impulse or a separating velocity is zero, both sets
  pass, and the first in the order wins; the indicator is continuous across the
  boundary, so the two closed forms agree there.
- Dependent active rows make a set's linear solve singular; its impulses come out
  non-finite, every comparison with them is false and the set counts as inconsistent.
- If no set is consistent, or the contact pose is rejected by the checks of
  :func:`dynamics.indicators.check_pose` (wheel centres too far apart in height for both
  wheels to touch, a body pitch of 90 deg or more either way, or the front wheel less
  than the sum of the radii ahead of the rear one), the value is NaN. The function never
  raises; callers that need an error raise on NaN.

Inputs are not validated: the slope angle must lie in (0, pi/2) rad and the speed must
be positive, as :func:`dynamics.indicators.check_inputs` requires. :func:`evaluate_batch`
validates them, and joint angles within one turn; it does not hold them to the joint
limits, as :func:`dynamics.indicators.evaluate` does, because the screening grids it
evaluates span the limits by construction.
"""

from __future__ import annotations

import functools
import math

import casadi as ca
import numpy as np

from .errors import InputError
from .indicator_names import CLIMB, PLANAR_INDICATORS
from .indicators import as_number
from .jit import compiled, register_cache, stored
from .model import contact_pose, symbolic_impact_data, total_mass, vehicle_com, wheel_centres
from .platform import JOINTS, PARAMETER_INDEX, PARAMETER_NAMES, ImpactConvention, Platform, require_platform
from .plausibility import check_angle, check_joint_value, check_speed
from .climb_indicator import symbolic_climb
from .symbolic_indicators import symbolic_indicators

INDICATORS = PLANAR_INDICATORS
#: Sets of active ground contacts (front_ground, rear_ground), in the order they are tried.
SELECTION_ORDER: tuple[tuple[bool, bool], ...] = ((False, False), (True, False), (False, True), (True, True))
#: Tolerance of the LCP sign conditions relative to the approach speed (that of the enumeration solver).
CONSISTENCY_TOLERANCE = 1e-9


def _all_nonnegative(conditions: list[ca.SX], tolerance: ca.SX) -> ca.SX:
    """1 where every condition is ``>= -tolerance``, else 0 (also for NaN conditions)."""
    met = ca.SX(1)
    for c in conditions:
        met = ca.logic_and(met, c >= -tolerance)
    return met


def _pose_valid(q: ca.SX, p: ca.SX) -> ca.SX:
    """1 where the contact pose exists, the body pitches less than 90 deg either way and
    the wheels do not overlap (the checks of :func:`dynamics.indicators.check_pose`), else 0."""
    g = contact_pose(q, p)
    wheels = wheel_centres(g, p)
    radii = p[PARAMETER_INDEX["rear.wheel.radius_m"]] + p[PARAMETER_INDEX["front.wheel.radius_m"]]
    gap = wheels[0, 1] - wheels[0, 0]
    # NaN (no contact pose) fails both comparisons.
    return ca.logic_and(ca.fabs(g[2]) < math.pi / 2, gap >= radii)


def indicator_expression(q: ca.SX, p: ca.SX, theta: ca.SX, speed: ca.SX, indicator: str = "Ta",
                         convention: ImpactConvention = ImpactConvention()) -> ca.SX:
    """The indicator of the consistent active set, as one SX expression (NaN if none).

    Parameters
    ----------
    q
        Joint angles [RE, RS, FS, FE], shape (4,), rad.
    p
        Model parameters in :data:`dynamics.platform.PARAMETER_NAMES` order.
    theta
        Slope angle, rad.
    speed
        Approach speed, m/s.
    indicator
        ``"Ta"``, ``"Ta_com"``, ``"Ta_ul"`` or ``"climb"`` (J; :data:`INDICATORS`).
    convention
        How the wheels enter the impact (rolling before, spins locked or free).
    """
    if indicator not in INDICATORS:
        raise InputError(f"indicator is {indicator!r}; allowed: {', '.join(INDICATORS)}")
    M, A, v1 = symbolic_impact_data(q, p, theta, speed, convention.wheels_rolling)
    g = contact_pose(q, p)
    if indicator == CLIMB:
        # The climb does not depend on the impact's active set.
        return ca.if_else(_pose_valid(q, p), symbolic_climb(g, p, theta), math.nan)
    com = vehicle_com(g, p)
    tolerance = CONSISTENCY_TOLERANCE * ca.fabs(A[0, :] @ v1)
    value = ca.SX(math.nan)
    for active in reversed(SELECTION_ORDER):
        sym = symbolic_indicators(M, A, v1, g, com, theta, total_mass(p), active, (indicator,),
                                  convention.spins_locked)
        consistent = _all_nonnegative(list(sym.sign_conditions.values()), tolerance)
        value = ca.if_else(consistent, sym.values[indicator], value)
    return ca.if_else(_pose_valid(q, p), value, math.nan)


@functools.lru_cache(maxsize=8)
def batch_function(indicator: str = "Ta", convention: ImpactConvention = ImpactConvention(),
                   jit: bool = False) -> ca.Function:
    """CasADi Function ``(q[4], p[np], theta, speed) -> value`` of one configuration.

    Common subexpressions are eliminated. Map it over columns with
    :func:`mapped_function`, which keeps ``p`` shared. From the disk cache where this
    code built it before (:func:`dynamics.jit.compiled`, :func:`dynamics.jit.stored`).

    Parameters
    ----------
    indicator
        One of :data:`INDICATORS`; the value is in J, NaN where no active set
        is consistent or the pose is undefined.
    convention
        How the wheels enter the impact (rolling before, spins locked or free).
    jit
        Compile the function to machine code with the system C compiler (CasADi
        ``"shell"`` JIT, ``-O3``); needs ``gcc`` on the PATH.
    """
    name = f"batch_{indicator}"
    key = repr((indicator, convention))

    def build(extra: dict) -> ca.Function:
        q = ca.SX.sym("q", 4)
        p = ca.SX.sym("p", len(PARAMETER_NAMES))
        theta = ca.SX.sym("theta")
        speed = ca.SX.sym("speed")
        value = indicator_expression(q, p, theta, speed, indicator, convention)
        return ca.Function(name, [q, p, theta, speed], [value], ["q", "p", "theta", "speed"], [indicator],
                           {"cse": True, **extra})

    return compiled(name, key, build, ("-O3",)) if jit else stored(name, key, lambda: build({}))


@functools.lru_cache(maxsize=16)
def mapped_function(n: int, workers: int = 1, indicator: str = "Ta", convention: ImpactConvention = ImpactConvention(),
                    jit: bool = False) -> ca.Function:
    """:func:`batch_function` mapped over ``n`` columns of ``q``.

    The mapped function takes ``q`` of shape (4, n), ``p`` once (shared by every
    column: it is not copied per column, which would cost more than the evaluation),
    ``theta`` and ``speed`` either once or as (1, n) rows, and returns a (1, n) row of
    values.

    Parameters
    ----------
    n
        Number of configurations per call; a multiple of ``workers``.
    workers
        1 for a serial map; more for ``workers`` threads, each running a serial map over
        its ``n / workers`` consecutive columns.
    indicator, convention, jit
        As for :func:`batch_function`.

    Raises
    ------
    InputError
        If ``n`` is not a positive multiple of ``workers``.
    """
    if n < 1 or workers < 1 or n % workers:
        raise InputError(f"{n} configurations cannot be split evenly over {workers} threads")
    f = batch_function(indicator, convention, jit)
    shared = [1]  # p
    serial = f.map(f"{f.name()}_serial_{n // workers}", "serial", n // workers, shared, [])
    return serial if workers == 1 else serial.map(workers, "thread", workers)


def evaluate_batch(platform: Platform, q_rad: np.ndarray, angle_rad: float, speed_m_s: float | None = None,
                   indicator: str = "Ta", workers: int = 1, jit: bool = False) -> np.ndarray:
    """Indicator of many configurations of one platform meeting one slope.

    Parameters
    ----------
    platform
        Vehicle description.
    q_rad
        Joint angles, shape (n, 4), rad, columns [RE, RS, FS, FE].
    angle_rad
        Slope angle, rad, in (0, pi/2).
    speed_m_s
        Approach speed, m/s; defaults to the platform's.
    indicator
        ``"Ta"``, ``"Ta_com"`` or ``"Ta_ul"``.
    workers
        Threads of the map (1: serial). The configurations are padded to a multiple of
        ``workers`` by repeating the last one; the padding is dropped from the result.
    jit
        Use the compiled function (see :func:`batch_function`).

    Returns
    -------
    np.ndarray
        Shape (n,), J; NaN where the pose is undefined or no active set is consistent.
    """
    platform = require_platform(platform)
    try:
        q = np.atleast_2d(np.asarray(q_rad, dtype=float))
    except (TypeError, ValueError, OverflowError):
        raise InputError(f"joint angles must be an (n, 4) array of numbers in rad, got {str(q_rad)[:60]!r}") from None
    if q.ndim != 2 or q.shape[1] != 4 or q.shape[0] < 1:
        raise InputError(f"joint angles must have shape (n, 4) with n >= 1, got {q.shape}")
    if not np.all(np.isfinite(q)):
        raise InputError("joint angles must be finite numbers of rad")
    beyond = np.argwhere(np.abs(q) > math.pi)
    if len(beyond):
        row, column = beyond[0]
        check_joint_value(f"joint {JOINTS[column]} of configuration {row}", q[row, column])
    if not (isinstance(workers, (int, np.integer)) and not isinstance(workers, bool) and workers >= 1):
        raise InputError(f"workers is {workers!r}; it must be a whole number of at least 1")
    angle_rad = as_number("obstacle angle", angle_rad)
    check_angle(angle_rad)
    speed = platform.speed_m_s if speed_m_s is None else as_number("speed", speed_m_s)
    check_speed(speed)
    n = q.shape[0]
    padded = np.vstack([q, np.repeat(q[-1:], -n % workers, axis=0)])
    f = mapped_function(len(padded), workers, indicator, platform.convention, jit)
    out = f(ca.DM(padded.T), platform.vector(), float(angle_rad), speed)
    return np.asarray(out.full()).ravel()[:n]


register_cache(mapped_function.cache_clear)
register_cache(batch_function.cache_clear)
