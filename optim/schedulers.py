"""Set-point schedules for a climb: fixed, a lookup of optimal configurations, online re-optimisation.

Each is a :class:`dynamics.simulation.schedule.Scheduler`: called with the state at a
re-plan, it returns the servo set-points, rad: the planar platform's [RE, RS, FS, FE], or a
robot card's servo joints (its locked joints in card order), whose optima come from the 3-D
optimiser (:func:`setpoint_optimum`). The terrain angle a
schedule answers is the angle under the front wheels relative to that under the rear
ones (:attr:`ScheduleState.relative_angle_rad`): the obstacle angle of the impact model
(the rear wheels on the vehicle's ground). The impact model takes angles in (0, pi/2);
a relative angle outside the range a schedule covers is clamped into it (on flat ground
or past a crest the schedule keeps preparing for the gentlest slope it knows).

T_a is quadratic in the approach speed, so its maximiser does not depend on the speed:
the schedules optimise at the platform's speed, not the state's.

The lookup and the online schedule maximise one of :data:`OBJECTIVES`: ``"Ta"`` (the
impact's admissible kinetic energy) or ``"climb"`` (the predicted driven-climb energy
U_climb of :mod:`dynamics.climb_indicator`, a driven robot's objective: it predicts where
the speed-controlled climb of a slope at that angle ends, not what an impact leaves).
"""

from __future__ import annotations

import dataclasses
import math
import time
from typing import Sequence

import numpy as np

from admissible_energy.dynamics.errors import AdmissibleError, InputError
from admissible_energy.dynamics.indicator_names import CLIMB
from admissible_energy.dynamics.platform import Platform
from admissible_energy.dynamics.robot.card import RobotCard
from admissible_energy.dynamics.simulation.schedule import ScheduleState

from .solve import optimise

#: Relative angles the online schedule re-optimises within, rad (the impact model's range, kept off its ends).
ONLINE_RANGE_RAD = (math.radians(2.0), math.radians(80.0))
#: Indicators the lookup and online schedules maximise (names of the indicator registry).
OBJECTIVES = ("Ta", CLIMB)


def check_objective(objective: str) -> str:
    """``objective`` if it is one of :data:`OBJECTIVES`; else a one-line :class:`InputError`."""
    if objective not in OBJECTIVES:
        raise InputError(f"schedule objective is {objective!r}; allowed: {', '.join(OBJECTIVES)}")
    return objective


@dataclasses.dataclass(frozen=True)
class FixedScheduler:
    """The same set-point throughout: ``q_rad`` [RE, RS, FS, FE], rad, shape (4,)."""

    q_rad: tuple[float, ...]

    def __call__(self, state: ScheduleState) -> np.ndarray:
        return np.array(self.q_rad, dtype=float)


@dataclasses.dataclass(frozen=True)
class LookupScheduler:
    """Optimal configurations tabulated against the terrain angle, interpolated joint by joint.

    Attributes
    ----------
    angles_rad
        Table angles, rad, increasing, shape (k,).
    q_rad
        Optimal set-point at each angle, rad, shape (k, n): the planar platform's
        [RE, RS, FS, FE] (n = 4), a card's servo joints (:func:`setpoint_optimum`).
    """

    angles_rad: np.ndarray
    q_rad: np.ndarray

    def at(self, angle_rad: float) -> np.ndarray:
        """The interpolated set-point at ``angle_rad`` (clamped to the table), rad, shape (n,)."""
        a = min(max(angle_rad, float(self.angles_rad[0])), float(self.angles_rad[-1]))
        return np.array([np.interp(a, self.angles_rad, self.q_rad[:, j]) for j in range(self.q_rad.shape[1])])

    def __call__(self, state: ScheduleState) -> np.ndarray:
        return self.at(state.relative_angle_rad)


def setpoint_optimum(robot: Platform | RobotCard, angle_rad: float, indicator: str = "Ta",
                     start_rad: np.ndarray | None = None, speed_m_s: float | None = None) -> np.ndarray:
    """The set-point maximising ``indicator`` on a slope of ``angle_rad`` (rad), rad: the planar
    platform's [RE, RS, FS, FE] (:func:`optim.solve.optimise`), a card's servo joints, its locked
    joints in card order (:func:`optim.robot_problem.optimise3d` on a slope under both sides);
    from ``start_rad`` alone (set-point order) where given, else from the optimiser's own search.

    Raises
    ------
    AdmissibleError
        Bad input, or no verified optimum.
    """
    if not _is_card(robot):
        if start_rad is None:
            return optimise(robot, "max", angle_rad, indicator=indicator, speed_m_s=speed_m_s).q_rad
        return optimise(robot, "max", angle_rad, indicator=indicator, speed_m_s=speed_m_s,
                        starts=np.asarray(start_rad, dtype=float)[None, :], screen=False).q_rad
    from admissible_energy.dynamics.robot.terrain import Terrain
    from admissible_energy.dynamics.simulation.card_schedule import servo_joints

    from .robot_problem import optimise3d

    names = servo_joints(robot)
    starts = None if start_rad is None else [dict(zip(names, (float(v) for v in start_rad)))]
    found = optimise3d(robot, Terrain(float(angle_rad)), indicator=indicator, speed_m_s=speed_m_s, starts=starts)
    return np.array([found.joints[n] for n in names])


def _is_card(robot: object) -> bool:
    return isinstance(robot, RobotCard)


def optimal_table(robot: Platform | RobotCard, angles_rad: Sequence[float], speed_m_s: float | None = None,
                  objective: str = "Ta") -> LookupScheduler:
    """A :class:`LookupScheduler` of :func:`setpoint_optimum` (max ``objective``,
    :data:`OBJECTIVES`) at each of ``angles_rad`` (rad), planar platform or robot card.

    Raises
    ------
    InputError
        Fewer than two angles, angles not increasing, or an unknown objective.
    SolveError
        The optimisation failed at one of the angles.
    """
    angles = np.asarray(angles_rad, dtype=float)
    if angles.ndim != 1 or len(angles) < 2 or np.any(np.diff(angles) <= 0.0):
        raise InputError(f"table angles are {angles_rad!r}; give at least two, increasing")
    indicator = check_objective(objective)
    q = np.array([setpoint_optimum(robot, float(a), indicator, speed_m_s=speed_m_s) for a in angles])
    return LookupScheduler(angles, q)


class OnlineScheduler:
    """Re-optimise T_a (or ``objective``) at each re-plan from the current set-point (warm start), moving at
    most as far as the servos can before the next re-plan.

    Parameters
    ----------
    robot
        The robot optimised: the planar platform, or a robot card (its servo joints; coasting:
        :func:`dynamics.simulation.card_climb.coasting_card`). A card re-plans warm
        (:class:`optim.robot_replan.WarmReplan3D`: one compiled NLP solve from the previous
        optimum with its contact sets, verified at the new state); where that fails or does
        not verify, the full 3-D optimiser from the current set-point (counted in
        :attr:`fallbacks`). :meth:`warm_up` gives it its first optimum before a climb.
    q0_rad
        The first set-point (warm start), rad, shape (n,).
    no_load_speed_rad_s, rate_hz
        Servo speed and re-planning rate: a set-point moves at most ``speed / rate`` per re-plan.
    objective
        The indicator maximised (:data:`OBJECTIVES`).

    Attributes
    ----------
    failures
        Re-plans whose optimisation failed (the set-point held).
    fallbacks
        A card's re-plans that ran the full optimiser (no warm optimum yet, or the warm
        re-plan failed or did not verify); their reasons in :attr:`warm_failures`.
    cpu_s
        A card's processor time of each re-plan, s (its wall time, which the simulation
        logs, adds any wait for the processor).
    """

    def __init__(self, robot: Platform | RobotCard, q0_rad: Sequence[float], no_load_speed_rad_s: float,
                 rate_hz: float, objective: str = "Ta") -> None:
        self.robot = robot
        self.indicator = check_objective(objective)
        self.start = np.array(q0_rad, dtype=float)
        self.reach = no_load_speed_rad_s / rate_hz
        self.failures = 0
        self.fallbacks = 0
        self.warm_failures: list[str] = []
        self.cpu_s: list[float] = []
        self.warm = None
        if _is_card(robot):
            from admissible_energy.dynamics.simulation.card_schedule import servo_joints

            from .robot_replan import WarmReplan3D

            self.warm = WarmReplan3D(robot, servo_joints(robot), self.indicator)

    def optimum(self, angle_rad: float, start_rad: np.ndarray) -> np.ndarray | None:
        """The objective's optimum at ``angle_rad``: a card's warm re-plan (the full optimiser
        from ``start_rad`` where it fails), the planar optimum solved from ``start_rad`` only;
        ``None`` if it fails."""
        a = min(max(angle_rad, ONLINE_RANGE_RAD[0]), ONLINE_RANGE_RAD[1])
        if self.warm is None:
            try:
                return setpoint_optimum(self.robot, a, self.indicator, start_rad)
            except AdmissibleError:
                return None
        from .robot_replan import replan_or_none

        t0 = time.thread_time()
        try:
            outcome = replan_or_none(self.warm, a)
            if outcome.q_rad is not None:
                return outcome.q_rad
            self.fallbacks += 1
            self.warm_failures.append(outcome.reason)
            try:
                found = self.warm.seed(a, start_rad)
            except AdmissibleError:
                return None
            return np.array([found.joints[n] for n in self.warm.names])
        finally:
            self.cpu_s.append(time.thread_time() - t0)

    def warm_up(self, angle_rad: float) -> None:
        """Build the solver's NLPs once before a climb (the first solve compiles them, seconds);
        a card's warm re-plan gets its first optimum at ``angle_rad`` (rad) from the first
        set-point (neither counted)."""
        if self.warm is None:
            self.optimum(angle_rad, self.start)
            return
        a = min(max(angle_rad, ONLINE_RANGE_RAD[0]), ONLINE_RANGE_RAD[1])
        self.warm.seed(a, self.start)
        self.warm.replan(a)  # loads the compiled solver

    def __call__(self, state: ScheduleState) -> np.ndarray:
        target = self.optimum(state.relative_angle_rad, state.setpoint_rad)
        if target is None:
            self.failures += 1
            return state.setpoint_rad.copy()
        return state.setpoint_rad + np.clip(target - state.setpoint_rad, -self.reach, self.reach)
