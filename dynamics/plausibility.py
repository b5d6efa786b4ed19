"""Physical plausibility: one set of checks for the planar and the 3-D model.

Joint values, joint limits, speeds, slope angles, masses, lengths, offsets and inertias
are checked here, and only here: the planar model (platform files,
:func:`dynamics.indicators.evaluate`) and the 3-D model (robot cards and their URDFs,
:func:`dynamics.robot.indicators3d.evaluate3d`) call the same functions, so a value one
refuses the other refuses too, with the same range and the same words. The ranges are
those of :mod:`dynamics.parameters`.

Every check raises ``error`` (an :class:`dynamics.errors.InputError` by default; a
description passes :class:`~dynamics.errors.PlatformError` or
:class:`~dynamics.errors.RobotCardError`) with one line that begins with ``subject``,
the name of the field, option or part, then its value and what is allowed.

Inertia. A rigid body's inertia tensor about its centre of mass is symmetric with
principal moments ``I1 <= I2 <= I3`` that are positive and obey the triangle inequality
``I3 <= I1 + I2`` (each moment is the mass-weighted sum of two squared coordinates, so
no moment exceeds the sum of the other two; a thin disc reaches equality). A tensor that
breaks either describes no mass distribution, and the mass matrix built from it may be
indefinite. A radius of gyration ``sqrt(I / m)`` outside :data:`GYRATION_RANGE_M` is no
physical part's either. A wheel's spin inertia is at most ``m r^2`` (a thin ring).
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from .errors import InputError
from .parameters import (
    ANGLE_RANGE_DEG,
    GYRATION_RANGE_M,
    JOINT_LIMIT_RANGE_DEG,
    LENGTH_RANGE_M,
    MARGIN_RANGE_M,
    MASS_RANGE_KG,
    SPEED_LIMIT_M_S,
    SPEED_MIN_M_S,
    STEP_ANGLE_DEG,
)

#: A joint value within this of a limit counts as on it, rad (or m): a limit stated in
#: degrees and a value converted from degrees may differ in the last bits.
LIMIT_TOLERANCE = 1e-9
#: Principal moments are compared to this fraction of the largest one, the rounding of an
#: eigendecomposition being some 1e-16 of it.
INERTIA_TOLERANCE = 1e-9

#: A wheel's spin inertia may exceed ``m r^2`` by this fraction (values printed to 12 digits
#: of a thin ring, ``gamma = 1``).
SPIN_INERTIA_TOLERANCE = 1e-6

#: Corners of a body outline at most (each is a clearance point of the model).
MAX_OUTLINE_CORNERS = 1000
#: Corners and edges of an outline closer than this count as touching, m.
OUTLINE_TOLERANCE_M = 1e-9

ErrorType = type[InputError]


def is_real(value: object) -> bool:
    """Whether ``value`` is a finite int or float (not a bool, and not an int beyond the floats)."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        return False
    try:
        return math.isfinite(value)
    except OverflowError:
        return False


def _text(value: object) -> str:
    """A value for a message: ``%g`` for a number, a cut ``repr`` otherwise."""
    if isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool):
        try:
            return f"{float(value):g}"
        except OverflowError:
            pass
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


def _within(subject: str, value: object, bounds: tuple[float, float], unit: str, error: ErrorType,
            why: str = "", what: str = "it", slack: float = 0.0) -> float:
    lo, hi = bounds
    if not (is_real(value) and lo - slack <= value <= hi + slack):
        raise error(f"{subject} is {_text(value)}; {what} must lie in [{lo:g}, {hi:g}] {unit}{why}")
    return float(value)


# --- what a model is asked ------------------------------------------------------------------------


def check_speed(value: object, subject: str = "speed", error: ErrorType = InputError) -> float:
    """An approach speed in :data:`dynamics.parameters.SPEED_MIN_M_S` to ``SPEED_LIMIT_M_S``, m/s."""
    return _within(subject, value, (SPEED_MIN_M_S, SPEED_LIMIT_M_S), "m/s", error,
                   " (beyond, the rigid-contact impact model does not apply)")


def check_angle_deg(value: object, subject: str = "obstacle angle", step: bool = False,
                    error: ErrorType = InputError, why: str = "", slack: float = 0.0) -> float:
    """An obstacle angle, degrees, in :data:`dynamics.parameters.ANGLE_RANGE_DEG`.

    ``step`` admits a vertical face, :data:`dynamics.parameters.STEP_ANGLE_DEG`, and every
    angle up to it: the 3-D model evaluates one (a step taller than the wheels' contact
    height). The planar model's evaluation checks static stability on the slope and every
    optimisation constrains it; it needs ``tan(angle)``, which grows without bound
    towards 90 degrees, so they stop at the upper end of ``ANGLE_RANGE_DEG``. ``why`` is
    appended to the message of an angle outside that range; ``slack`` (degrees) widens
    the range by the rounding of a conversion.
    """
    lo, hi = ANGLE_RANGE_DEG
    if step:
        return _within(subject, value, (lo, STEP_ANGLE_DEG), "degrees", error,
                       f" in 3-D, up to a vertical step face, which the 3-D model evaluates (the planar model and every "
                       f"optimisation stop at {hi:g}: they check static stability on the slope, which grows without "
                       "bound towards 90)", "the obstacle angle", slack)
    return _within(subject, value, (lo, hi), "degrees", error, why, "the obstacle angle", slack)


def check_angle(angle_rad: object, subject: str = "obstacle angle", step: bool = False,
                error: ErrorType = InputError, why: str = "") -> float:
    """:func:`check_angle_deg` of an angle given in rad; returns it in rad."""
    degrees = math.degrees(angle_rad) if is_real(angle_rad) else angle_rad
    # math.radians(89.9) may come back from degrees a bit above 89.9.
    check_angle_deg(degrees, subject, step, error, why, slack=1e-9)
    return float(angle_rad)


def check_joint_value(subject: str, value: object, limits: tuple[float, float] | None = None,
                      prismatic: bool = False, given_in: str = "rad", where: str = "",
                      error: ErrorType = InputError) -> float:
    """A joint value within one turn (10 m for a prismatic joint) and within ``limits``.

    Parameters
    ----------
    subject
        The joint (or option) for the message.
    value
        The value, in ``given_in`` units (``"rad"`` or ``"deg"``; m for a prismatic joint).
    limits
        ``(lower, upper)`` in rad (m), or ``None`` for the turn alone.
    prismatic
        Whether the value is a length.
    where
        Where the limits are stated, for the message.

    Returns
    -------
    float
        The value in rad (m).
    """
    if not is_real(value):
        raise error(f"{subject} is {_text(value)}; it must be a finite number")
    value = float(value)
    si = value if prismatic or given_in == "rad" else math.radians(value)
    if prismatic:
        shown, travel = f"{value:g} m", LENGTH_RANGE_M[1]
        if abs(si) > travel:
            raise error(f"{subject} is {shown}; a prismatic joint's value must lie in [{-travel:g}, {travel:g}] m")
    else:
        shown = f"{value:g} deg" if given_in == "deg" else f"{math.degrees(value):.6g} deg ({value:.6g} rad)"
        lo_turn, hi_turn = JOINT_LIMIT_RANGE_DEG
        if not math.radians(lo_turn) - LIMIT_TOLERANCE <= si <= math.radians(hi_turn) + LIMIT_TOLERANCE:
            hint = "" if given_in == "deg" else ", given in rad (convert degrees with math.radians)"
            raise error(f"{subject} is {shown}; joint angles must lie in [{lo_turn:g}, {hi_turn:g}] degrees "
                        f"(one turn){hint}")
    if limits is not None and not limits[0] - LIMIT_TOLERANCE <= si <= limits[1] + LIMIT_TOLERANCE:
        lo, hi = limits if prismatic else (math.degrees(limits[0]), math.degrees(limits[1]))
        unit = "m" if prismatic else "deg"
        raise error(f"{subject} is {shown}, outside its limits [{lo:.6g}, {hi:.6g}] {unit}{where}")
    return si


def check_joint_values(names: Sequence[str], values: Sequence[float],
                       limits: Sequence[tuple[float, float]], where: Sequence[str] | None = None,
                       error: ErrorType = InputError) -> None:
    """:func:`check_joint_value` of revolute joints by name, values and limits in rad."""
    for i, (name, value, bounds) in enumerate(zip(names, values, limits)):
        check_joint_value(f"joint {name}", value, bounds, where=where[i] if where else "", error=error)


# --- descriptions -----------------------------------------------------------------------------------


def check_joint_limits(subject: str, lower: object, upper: object, prismatic: bool = False,
                       error: ErrorType = InputError) -> tuple[float, float]:
    """Joint limits in degrees (m for a prismatic joint), finite, increasing, within one turn
    (:data:`dynamics.parameters.JOINT_LIMIT_RANGE_DEG`; 10 m for a prismatic joint)."""
    unit = "m" if prismatic else "degrees"
    if not (is_real(lower) and is_real(upper)):
        raise error(f"{subject} is [{_text(lower)}, {_text(upper)}]; joint limits must be finite numbers of {unit}")
    end_lo, end_hi = (-LENGTH_RANGE_M[1], LENGTH_RANGE_M[1]) if prismatic else JOINT_LIMIT_RANGE_DEG
    # Limits kept in rad come back from degrees a few bits off: 180 deg may read 180.00000000000003.
    slack = LIMIT_TOLERANCE * max(abs(end_lo), abs(end_hi))
    if not (end_lo - slack <= lower and upper <= end_hi + slack):
        turn = "" if prismatic else " (one turn)"
        raise error(f"{subject} is [{lower:g}, {upper:g}]; joint limits must lie in [{end_lo:g}, {end_hi:g}] "
                    f"{unit}{turn}")
    if not lower < upper:
        raise error(f"{subject} is [{lower:g}, {upper:g}]; the lower limit must be below the upper")
    return float(lower), float(upper)


def check_mass(subject: str, value: object, massless: bool = False, error: ErrorType = InputError) -> float:
    """A mass in :data:`dynamics.parameters.MASS_RANGE_KG`, kg (or 0 where ``massless``)."""
    if massless and is_real(value) and value == 0:
        return 0.0
    return _within(subject, value, MASS_RANGE_KG, "kg", error, " (0 for a link without mass)" if massless else "")


def check_length(subject: str, value: object, error: ErrorType = InputError) -> float:
    """A length or radius in :data:`dynamics.parameters.LENGTH_RANGE_M`, m."""
    return _within(subject, value, LENGTH_RANGE_M, "m", error, what="lengths and radii")


def check_offset(subject: str, value: object, error: ErrorType = InputError) -> float:
    """A coordinate (an offset, a point) within ``LENGTH_RANGE_M[1]`` of its frame's origin, m."""
    reach = LENGTH_RANGE_M[1]
    return _within(subject, value, (-reach, reach), "m", error)


def check_margin(subject: str, value: object, error: ErrorType = InputError) -> float:
    """A constraint margin in :data:`dynamics.parameters.MARGIN_RANGE_M`, m."""
    return _within(subject, value, MARGIN_RANGE_M, "m", error)


def check_gyration(subject: str, moment: float, mass: float, error: ErrorType = InputError) -> None:
    """The radius of gyration ``sqrt(moment / mass)`` lies in :data:`GYRATION_RANGE_M`."""
    lo, hi = GYRATION_RANGE_M
    radius = math.sqrt(moment / mass)
    if not lo <= radius <= hi:
        raise error(f"{subject} is {moment:g} kg m^2: with its mass {mass:g} kg the radius of gyration is "
                    f"{radius:g} m; it must lie in [{lo:g}, {hi:g}] m")


def check_principal_moments(subject: str, moments: Sequence[float], mass: float,
                            error: ErrorType = InputError) -> None:
    """Principal moments of inertia about the COM (one for a planar part, three in 3-D), kg m^2:
    positive, within the triangle inequality, each with a plausible radius of gyration.

    ``mass`` 0 (a link without mass) admits only zero moments.
    """
    values = sorted(float(m) for m in moments)
    shown = ", ".join(f"{m:.6g}" for m in values)
    if not all(math.isfinite(m) for m in values):
        raise error(f"{subject} has principal moments [{shown}] kg m^2; they must be finite")
    scale = max(abs(m) for m in values)
    if mass == 0.0:
        if scale > 0.0:
            raise error(f"{subject} has principal moments [{shown}] kg m^2 but no mass; a part without mass has "
                        "no inertia")
        return
    if scale == 0.0:
        raise error(f"{subject} is zero with a mass of {mass:g} kg; a part with mass has positive principal "
                    "moments, a frame neither mass nor inertia (a URDF link that is a frame needs no <inertial>)")
    if not values[0] > INERTIA_TOLERANCE * scale:
        raise error(f"{subject} has principal moments [{shown}] kg m^2; every principal moment must be positive")
    if len(values) == 3 and values[2] > values[0] + values[1] + INERTIA_TOLERANCE * scale:
        raise error(f"{subject} has principal moments [{shown}] kg m^2; the largest exceeds the sum of the other two, "
                    f"{values[0] + values[1]:.6g}, which no mass distribution does (triangle inequality)")
    for moment in values:
        check_gyration(subject if len(values) == 1 else f"{subject} principal moment", moment, mass, error)


def check_spin_inertia(subject: str, moment: float, mass: float, radius_m: float,
                       error: ErrorType = InputError) -> None:
    """A wheel's spin inertia about its axis (through its COM), kg m^2, at most ``m r^2``.

    Every bit of a wheel's mass lies within its radius ``r`` of the spin axis, so its spin
    inertia is at most ``m r^2``, reached by a thin ring (a solid disc has half); about a
    parallel axis through the COM it is smaller still. A reflected motor rotor is not the
    wheel's: it is a drive's inertia, not this bound's.
    """
    bound = mass * radius_m**2
    if not moment <= bound * (1.0 + SPIN_INERTIA_TOLERANCE):
        raise error(f"{subject} is {moment:g} kg m^2; a wheel of {mass:g} kg and radius {radius_m:g} m has a spin "
                    f"inertia of at most m r^2 = {bound:.6g} kg m^2 (a thin ring; a solid disc has half)")


def check_inertia_tensor(subject: str, tensor: np.ndarray, mass: float, error: ErrorType = InputError) -> None:
    """:func:`check_principal_moments` of a symmetric (3, 3) inertia tensor, kg m^2."""
    tensor = np.asarray(tensor, dtype=float)
    if not np.all(np.isfinite(tensor)):
        raise error(f"{subject} has non-finite entries; an inertia tensor is finite")
    check_principal_moments(subject, np.linalg.eigvalsh(tensor), mass, error)


# --- shapes ---------------------------------------------------------------------------------------


def check_reach(subject: str, reach_m: object, error: ErrorType = InputError) -> float:
    """How far a shape (a body outline, a collision shape) extends from its frame's origin,
    m: at most ``LENGTH_RANGE_M[1]``, the bound on every length and offset of a robot."""
    bound = LENGTH_RANGE_M[1]
    if not (is_real(reach_m) and reach_m <= bound):
        raise error(f"{subject} reaches {_text(reach_m)} m from its frame's origin; a robot's shapes reach at most "
                    f"{bound:g} m (the bound on its lengths and offsets)")
    return float(reach_m)


def check_outline(subject: str, corners: np.ndarray, error: ErrorType = InputError) -> None:
    """A body outline: a simple polygon, corners (k, 2) in order, m.

    At least three and at most :data:`MAX_OUTLINE_CORNERS` corners, no corner twice, no two
    edges crossing or touching but where adjacent edges meet (nor folding back onto each
    other), and an area of at least ``LENGTH_RANGE_M[0]`` squared: a polygon that is not
    simple or has no area is the outline of no body.
    """
    key = _outline_key(corners)
    if key in _SIMPLE_OUTLINES:
        return  # this outline passed before: each platform copy (a sweep's lengths) checks the same body
    k = len(corners)
    if not 3 <= k <= MAX_OUTLINE_CORNERS:
        raise error(f"{subject} has {k} corners; a body outline is a polygon of 3 to {MAX_OUTLINE_CORNERS} corners")
    gaps = np.linalg.norm(corners[:, None, :] - corners[None, :, :], axis=2) + np.eye(k)
    i, j = np.unravel_index(int(np.argmin(gaps)), gaps.shape)
    if gaps[i, j] <= OUTLINE_TOLERANCE_M:
        raise error(f"{subject} repeats the corner {_point(corners[i])} (corners {min(i, j)} and {max(i, j)}); each "
                    "corner must appear once")
    edges = np.roll(corners, -1, axis=0) - corners
    for n in range(k):
        turn = edges[n - 1, 0] * edges[n, 1] - edges[n - 1, 1] * edges[n, 0]
        if abs(turn) <= OUTLINE_TOLERANCE_M * np.linalg.norm(edges[n - 1]) and edges[n - 1] @ edges[n] < 0.0:
            raise error(f"{subject} folds back on itself at corner {n} {_point(corners[n])}; the outline must be a "
                        "simple polygon (no edges crossing or overlapping)")
    for a in range(k - 2):
        # Edge a against every edge after it but its neighbours (edge k - 1 neighbours edge 0).
        others = np.arange(a + 2, k if a > 0 else k - 1)
        if not others.size:
            continue
        gaps = _segment_gaps(corners[a], corners[a] + edges[a], corners[others], corners[others] + edges[others])
        b = int(others[int(np.argmin(gaps))])
        if gaps.min() <= OUTLINE_TOLERANCE_M:
            raise error(f"{subject} has edges {a} and {b} crossing (corners {a}-{(a + 1) % k} and {b}-{(b + 1) % k}); "
                        "the outline must be a simple polygon (no edges crossing or overlapping)")
    area = 0.5 * abs(float(np.sum(corners[:, 0] * np.roll(corners[:, 1], -1) - np.roll(corners[:, 0], -1) * corners[:, 1])))
    if area < LENGTH_RANGE_M[0] ** 2:
        raise error(f"{subject} encloses {area:.3g} m^2; a body outline encloses at least {LENGTH_RANGE_M[0] ** 2:g} m^2 "
                    f"({LENGTH_RANGE_M[0] * 1000:g} mm squared)")
    if key is not None:
        if len(_SIMPLE_OUTLINES) >= _OUTLINES_KEPT:
            _SIMPLE_OUTLINES.clear()
        _SIMPLE_OUTLINES.add(key)


#: Outlines that passed :func:`check_outline` (its verdict depends on the corners alone;
#: failures are not kept, so every refusal names its subject); at most :data:`_OUTLINES_KEPT`.
_SIMPLE_OUTLINES: set[tuple[tuple[int, ...], bytes]] = set()
_OUTLINES_KEPT = 64


def _outline_key(corners: np.ndarray) -> tuple[tuple[int, ...], bytes] | None:
    """The corners' shape and float64 bytes, or ``None`` for what is not a float array."""
    if not (isinstance(corners, np.ndarray) and corners.dtype == np.float64):
        return None
    return corners.shape, np.ascontiguousarray(corners).tobytes()


def _point(xz: np.ndarray) -> str:
    return f"({xz[0]:g}, {xz[1]:g})"


def _segment_gaps(p0: np.ndarray, p1: np.ndarray, q0: np.ndarray, q1: np.ndarray) -> np.ndarray:
    """Distances (m) between segment p0-p1 (2,) and each segment q0-q1 (n, 2): 0 where they cross."""

    def side(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
        return (b[..., 0] - a[..., 0]) * (c[..., 1] - a[..., 1]) - (b[..., 1] - a[..., 1]) * (c[..., 0] - a[..., 0])

    crossing = (np.sign(side(p0, p1, q0)) * np.sign(side(p0, p1, q1)) < 0) & \
               (np.sign(side(q0, q1, p0)) * np.sign(side(q0, q1, p1)) < 0)
    ends = [_point_gaps(q0, p0, p1), _point_gaps(q1, p0, p1),
            _point_gaps(np.broadcast_to(p0, q0.shape), q0, q1), _point_gaps(np.broadcast_to(p1, q0.shape), q0, q1)]
    return np.where(crossing, 0.0, np.min(ends, axis=0))


def _point_gaps(x: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distances (m) of points x (n, 2) from segments a-b ((2,) or (n, 2))."""
    ab = np.broadcast_to(b - a, x.shape)
    t = np.clip(np.sum((x - a) * ab, axis=-1) / np.maximum(np.sum(ab * ab, axis=-1), 1e-300), 0.0, 1.0)
    return np.linalg.norm(x - (a + t[..., None] * ab), axis=-1)
