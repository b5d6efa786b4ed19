"""When a simulated climb ends, and how: the stop rule of each protocol and its outcome.

Before impact, every protocol ends if a part other than the front wheels touches the
slope first, or if nothing touches it in time (:data:`NO_IMPACT_S` coasting, the drive's
run time for the thesis's protocol, ``protocol.max_time_s`` driving until stall).

After impact (and :data:`MIN_CLIMB_S`; for the thesis's protocol, after its drive stops):

- ``coast`` and ``thesis`` end once the centre of mass has passed its highest point:
  fallen :data:`FALL_STOP_M` below it while moving back (``rolled back``), fallen
  :data:`TUMBLE_STOP_M` whatever it does (``tumbled``), or come to rest with its centre of
  mass no longer rising (``at rest``: kinetic energy below :data:`REST_FRACTION` of the
  energy at impact and no new height for :data:`REST_WINDOW_S`). Kinetic energy alone
  ends a climb short of its top: a robot still rolling up with 0.5 % of its energy rises
  a further 0.3 mm (0.4 % of U_g in the thesis's minimum-T_a configuration at 25 degrees).
- ``until-stall`` (the drive held at its speed command) ends once the front wheels'
  contact points are ``protocol.slope_length_m`` up the slope (``top``), once the robot
  slips back (fallen :data:`FALL_STOP_M` below its highest point while moving back:
  ``slipped back``; or :data:`TUMBLE_STOP_M`: ``tumbled``), or once its centre of mass
  has reached no new height for :data:`REST_WINDOW_S` (``stalled``: the wheels may
  still spin).

On a terrain profile whose last piece is flat (a plateau, a step's top), every protocol
also ends once all wheels are on that top and the centre of mass has reached no new
height for :data:`REST_WINDOW_S` (``top``): the robot would roll on at its height.

A run that reaches none of these within ``protocol.max_time_s`` is ``unfinished``.
"""

from __future__ import annotations

import math

import numpy as np

from . import events
from .robot import WHEELS, SimRobot
from .stepper import CHECK_EVERY, Recording

#: Fall below the highest point that ends a climb moving back (its x lower than
#: :data:`RECEDE_STEPS` steps before), m.
FALL_STOP_M = 1e-3
RECEDE_STEPS = 10
#: Fall below the highest point that ends a climb whatever it does (the robot tumbled), m.
TUMBLE_STOP_M = 0.05
#: At rest: kinetic energy below this fraction of the energy before impact ...
REST_FRACTION = 0.005
#: ... and no new height (by more than :data:`TOP_TOLERANCE_M`) over this long, s, m.
REST_WINDOW_S = 0.1
TOP_TOLERANCE_M = 1e-6
#: Time after impact before a climb may end, s.
MIN_CLIMB_S = 0.03
#: A coasting climb whose front wheels have not touched the slope after this long fails, s.
NO_IMPACT_S = 0.2
#: How a run may end (see the module docstring).
OUTCOMES = ("rolled back", "at rest", "tumbled", "top", "stalled", "slipped back", "no impact", "unfinished")


class StopRule:
    """The stop rule of a protocol, called every few steps by :func:`dynamics.simulation.stepper.run`.

    Parameters
    ----------
    robot
        The simulated robot (its parameters give run time, slope length and time limit).
    drive
        ``coast``, ``thesis`` or ``until-stall``.
    foot_x_m
        World x of the slope's foot, m.

    Attributes
    ----------
    outcome
        How the run ended (:data:`OUTCOMES`); ``unfinished`` until it has.
    """

    def __init__(self, robot: SimRobot, drive: str, foot_x_m: float) -> None:
        params = robot.params
        self.robot, self.drive, self.foot = robot, drive, foot_x_m
        self.run_time = params["drive.run_time_s"] if drive == "thesis" else 0.0
        self.deadline = {"coast": NO_IMPACT_S, "thesis": self.run_time}.get(drive, params["protocol.max_time_s"])
        self.slope_length = params["protocol.slope_length_m"]
        self.front = [i for i, w in enumerate(WHEELS) if w.startswith("front")]
        self.impact_t: float | None = None
        self.outcome = "unfinished"
        terrain = robot.scene.terrain
        last = None if terrain is None else terrain.pieces[-1]
        #: Start of a flat top the robot may climb onto, m (``None``: none).
        self.top_x = last.x0_m if last is not None and last.angle0_rad == 0.0 and len(terrain.pieces) > 2 else None

    def __call__(self, rec: Recording, k: int) -> bool:
        if self.impact_t is None:
            return self._before_impact(rec, k)
        if rec.t[k] < max(self.impact_t + MIN_CLIMB_S, self.run_time):
            return False
        impact_k = int(np.searchsorted(rec.t[: k + 1], self.impact_t))
        self.outcome = self._outcome(rec, impact_k, k)
        return self.outcome != "unfinished"

    def _before_impact(self, rec: Recording, k: int) -> bool:
        recent = rec.sensordata[max(0, k - CHECK_EVERY) : k + 1]
        if np.abs(recent[:, self.robot.force_index[self.front, 1]]).max(initial=0.0) > events.FORCE_ZERO_N:
            self.impact_t = float(rec.t[k])
            return False
        # Another part of the robot reached the slope first, or nothing did in time.
        ended = bool(recent[:, self.robot.touch_index[:, 1]].max(initial=0.0) > 0.0 or rec.t[k] > self.deadline)
        if ended:
            self.outcome = "no impact"
        return ended

    def _outcome(self, rec: Recording, impact_k: int, k: int) -> str:
        z = rec.com[: k + 1, 2]
        below = z[impact_k:].max() - z[k]
        back = k - RECEDE_STEPS
        receding = back >= impact_k and rec.com[k, 0] < rec.com[back, 0]
        driven = self.drive == "until-stall"
        if driven and self._up_the_slope(rec, k) >= self.slope_length:
            return "top"
        if self.top_x is not None and rec.wheels[k, :, 0].min() > self.top_x and not rising(rec, impact_k, k):
            return "top"
        if below > FALL_STOP_M and receding:
            return "slipped back" if driven else "rolled back"
        if below > TUMBLE_STOP_M:
            return "tumbled"
        if driven:
            return "stalled" if not rising(rec, impact_k, k) else "unfinished"
        at_rest = rec.kinetic[k] < REST_FRACTION * rec.kinetic[impact_k] and not rising(rec, impact_k, k)
        return "at rest" if at_rest else "unfinished"

    def _up_the_slope(self, rec: Recording, k: int) -> float:
        """Distance of the front wheels' contact points up the slope from its foot, m (mean of the two)."""
        angle = self.robot.scene.angle_rad
        centres = rec.wheels[k, self.front]
        return float(np.mean((centres[:, 0] - self.foot) * math.cos(angle) + centres[:, 2] * math.sin(angle)))


def rising(rec: Recording, impact_k: int, k: int) -> bool:
    """Whether the centre of mass reached a new height (by :data:`TOP_TOLERANCE_M`) in the last :data:`REST_WINDOW_S`."""
    window = int(round(REST_WINDOW_S / rec.dt))
    if k - window < impact_k:
        return window > 0
    z = rec.com[: k + 1, 2]
    start = k - window
    return bool(z[start : k + 1].max() - z[impact_k : start + 1].max() > TOP_TOLERANCE_M)
