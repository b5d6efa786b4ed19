"""Set-point schedules of a robot card's servo joints over the 3-D optimiser.

The card's counterparts of :mod:`optim.schedulers` (whose fixed schedule and lookup table
they share): the set-point is the card's servo joints, its locked joints in card order
(:func:`dynamics.simulation.card_schedule.servo_joints`), and the optimum at a terrain
angle is :func:`optim.robot_problem.optimise3d`'s on a slope of that angle under both
sides (the angle under the front wheels relative to that under the rear ones, as the
planar schedules answer). The online schedule re-optimises from the current set-point
alone (a warm start: :func:`optim.robot_problem.optimise3d` from that one start), which
costs tens of milliseconds a re-plan: it cannot re-plan at the planar schedule's 100 Hz
(the study measures the rate it sustains).
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from admissible_energy.dynamics.errors import AdmissibleError, InputError
from admissible_energy.dynamics.robot.card import RobotCard
from admissible_energy.dynamics.robot.terrain import Terrain
from admissible_energy.dynamics.simulation.card_schedule import servo_joints

from .loop import OptimisationResult
from .robot_problem import optimise3d
from .schedulers import ONLINE_RANGE_RAD, LookupScheduler, OnlineScheduler


def card_optimal_table(card: RobotCard, angles_rad: Sequence[float], speed_m_s: float | None = None,
                       indicator: str = "Ta") -> LookupScheduler:
    """A :class:`optim.schedulers.LookupScheduler` of the card's servo joints: ``optimise3d``
    (max ``indicator``) on a slope at each of ``angles_rad`` (rad, increasing, at least two).

    Raises
    ------
    InputError
        Fewer than two angles, or angles not increasing; :class:`SolveError` when an
        optimisation fails.
    """
    angles = np.asarray(angles_rad, dtype=float)
    if angles.ndim != 1 or len(angles) < 2 or np.any(np.diff(angles) <= 0.0):
        raise InputError(f"table angles are {angles_rad!r}; give at least two, increasing")
    names = servo_joints(card)
    q = [[optimise3d(card, Terrain(float(a)), indicator=indicator, speed_m_s=speed_m_s).joints[n] for n in names]
         for a in angles]
    return LookupScheduler(angles, np.array(q))


def warm_optimise3d(card: RobotCard, terrain: Terrain, joints_rad: dict[str, float], indicator: str = "Ta",
                    speed_m_s: float | None = None) -> OptimisationResult:
    """Maximise ``indicator`` on ``terrain`` from the joint values ``joints_rad`` (rad) alone
    (:func:`optim.robot_problem.optimise3d` with that one start, continued across contact
    sets), left and right tied on a symmetric terrain (a group's start: its members' mean).

    Raises
    ------
    SolveError
        When the start yields no verified optimum.
    """
    return optimise3d(card, terrain, indicator=indicator, speed_m_s=speed_m_s, starts=[joints_rad])


class CardOnlineScheduler(OnlineScheduler):
    """Re-optimise the card's T_a (or ``indicator``) at each re-plan from the current set-point
    (:func:`warm_optimise3d`), moving at most as far as the servos can before the next re-plan
    (the re-plan of :class:`optim.schedulers.OnlineScheduler`, on the card's optimum).

    Parameters
    ----------
    card
        The robot (coasting: :func:`dynamics.simulation.card_climb.coasting_card`).
    no_load_speed_rad_s, rate_hz
        Servo speed and re-planning rate: a set-point moves at most ``speed / rate`` per re-plan.
    indicator
        The indicator maximised.

    Attributes
    ----------
    failures
        Re-plans whose optimisation failed (the set-point held).
    """

    def __init__(self, card: RobotCard, no_load_speed_rad_s: float, rate_hz: float, indicator: str = "Ta") -> None:
        self.card, self.indicator = card, indicator
        self.names = servo_joints(card)
        self.reach = no_load_speed_rad_s / rate_hz
        self.failures = 0

    def optimum(self, angle_rad: float, start_rad: np.ndarray) -> np.ndarray | None:
        """The optimum at ``angle_rad`` (clamped to :data:`optim.schedulers.ONLINE_RANGE_RAD`)
        solved from ``start_rad`` (set-point order) only, rad; ``None`` if it fails."""
        a = min(max(angle_rad, ONLINE_RANGE_RAD[0]), ONLINE_RANGE_RAD[1])
        joints = dict(zip(self.names, (float(v) for v in start_rad)))
        try:
            found = warm_optimise3d(self.card, Terrain(a), joints, self.indicator)
        except AdmissibleError:
            return None
        return np.array([found.joints[n] for n in self.names])

    def warm_up(self, start_rad: np.ndarray) -> None:
        """Build the solver's NLPs once before a climb (the first solve compiles them)."""
        self.optimum(math.radians(10.0), np.asarray(start_rad, dtype=float))
