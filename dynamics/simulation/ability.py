"""The steepest slope a robot climbs: bisection on the slope angle of the until-stall protocol.

A slope counts as climbed when the robot, driven at its speed command from rest
``drive.start_distance_m`` before the slope (:func:`dynamics.simulation.climb.simulate_climb`
with ``drive="until-stall"``), reaches the top of a slope ``protocol.slope_length_m``
long; stalling or slipping back is a failure. The bisection assumes one transition
between the angles climbed and those not climbed; every climb it ran is kept in the
result, so a second transition shows in its list.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Sequence

from ..errors import InputError
from ..platform import Platform
from .climb import simulate_climb
from .parameters import SimulationParameters

#: Default bracket and resolution of the bisection, degrees.
LOWEST_DEG = 5.0
TOLERANCE_DEG = 0.25


@dataclasses.dataclass(frozen=True)
class SteepestResult:
    """The steepest slope climbed, and the climbs that found it.

    Attributes
    ----------
    q_deg
        Configuration [RE, RS, FS, FE], degrees.
    speed_m_s
        The speed command on the front wheel radius, m/s (``None``: the parameters').
    steepest_deg
        Largest angle climbed to the top, degrees (``None``: not even the lowest).
    failed_deg
        Smallest angle not climbed, degrees (``None``: the highest was climbed).
    tolerance_deg
        The bisection's resolution, degrees.
    climbs
        Each climb as ``(angle_deg, outcome, U_g_J, Ta_J)``, in the order run.
    """

    q_deg: tuple[float, ...]
    speed_m_s: float | None
    steepest_deg: float | None
    failed_deg: float | None
    tolerance_deg: float
    climbs: tuple[tuple[float, str, float, float], ...]

    def summary(self) -> dict[str, Any]:
        """JSON-ready summary."""
        out = dataclasses.asdict(self)
        out["q_deg"] = list(self.q_deg)
        out["climbs"] = [{"angle_deg": a, "outcome": o, "U_g_J": u, "Ta_J": t} for a, o, u, t in self.climbs]
        return out


def steepest_slope(platform: Platform, params: SimulationParameters, q_rad: Sequence[float], highest_rad: float,
                   speed_m_s: float | None = None, joints: str = "rigid", slope_friction: float | None = None,
                   lowest_rad: float = math.radians(LOWEST_DEG),
                   tolerance_rad: float = math.radians(TOLERANCE_DEG)) -> SteepestResult:
    """The steepest slope in [``lowest_rad``, ``highest_rad``] climbed to the top (see the module docstring).

    Parameters
    ----------
    platform, params, q_rad, joints, slope_friction
        As :func:`dynamics.simulation.climb.simulate_climb`.
    highest_rad, lowest_rad
        The bracket, rad, ``0 < lowest_rad < highest_rad < pi/2``.
    speed_m_s
        Approach speed: the speed command on the front wheel radius, m/s (``None``: the
        parameters' ``drive.speed_command_rad_s``).
    tolerance_rad
        Bisection stops once the bracket is this narrow, rad.

    Raises
    ------
    InputError, PoseError, SimulationError
        As :func:`dynamics.simulation.climb.simulate_climb`, for any angle tried; a bad bracket.
    """
    if not (0.0 < lowest_rad < highest_rad < math.pi / 2):
        raise InputError(f"steepest-slope bracket is [{math.degrees(lowest_rad):g}, {math.degrees(highest_rad):g}] "
                         "deg; it must satisfy 0 < lowest < highest < 90")
    if not (math.isfinite(tolerance_rad) and tolerance_rad > 0.0):
        raise InputError(f"steepest-slope tolerance is {tolerance_rad!r} rad; it must be positive")
    climbs: list[tuple[float, str, float, float]] = []

    def climbed(angle: float) -> bool:
        r = simulate_climb(platform, params, q_rad, angle, speed_m_s, "until-stall", joints, slope_friction,
                           keep_recording=False)
        climbs.append((math.degrees(angle), r.outcome, r.U_g_J, r.Ta_J))
        return r.outcome == "top"

    q_deg = tuple(math.degrees(v) for v in q_rad)

    def result(steepest: float | None, failed: float | None) -> SteepestResult:
        return SteepestResult(q_deg, speed_m_s, None if steepest is None else math.degrees(steepest),
                              None if failed is None else math.degrees(failed), math.degrees(tolerance_rad),
                              tuple(climbs))

    if climbed(highest_rad):
        return result(highest_rad, None)
    if not climbed(lowest_rad):
        return result(None, lowest_rad)
    lo, hi = lowest_rad, highest_rad
    while hi - lo > tolerance_rad:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if climbed(mid) else (lo, mid)
    return result(lo, hi)
