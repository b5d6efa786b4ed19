"""A set-point schedule that prepares for the next impact: the impact-ahead scheduler.

At each re-plan the scheduler predicts the next impact from the state now
(:func:`dynamics.impact_prediction.next_impact`: the rear wheels reaching a slope's foot,
the front wheels reaching a second slope, a wheel meeting a step's edge) and searches the
joint configuration that maximises that impact's predicted T_a
(:func:`dynamics.impact_prediction.predict_impact`: the state at the impact with those
joints, the terrain normals there). The search is bounded by what the servos can reach
in the time left (the set-point now plus or minus the no-load speed times the time left,
within the joint limits) and is done *anytime*: a pattern search on the four joints that
makes :data:`TRIALS` predictions per re-plan, keeping the best configuration
found so far for this impact as the set-point. The servos then move towards it through
the simulation's servo model (rate limit, stiffness, torque limit). Without an impact
ahead (on an arc, past the last corner, or once it is nearer than one re-plan period) the
set-point holds.

At each re-plan the configuration held and its predicted T_a are logged
(:attr:`ImpactAheadScheduler.predictions`): the last one before an impact is the policy's
predicted T_a that the simulated energy after that impact is checked against.
"""

from __future__ import annotations

import dataclasses
import numpy as np

from admissible_energy.dynamics.errors import AdmissibleError
from admissible_energy.dynamics.impact_prediction import NextImpact, next_impact, predict_impact
from admissible_energy.dynamics.platform import Platform
from admissible_energy.dynamics.simulation.schedule import ScheduleState

#: Pattern-search trials per re-plan: one prediction (about 4 ms on one core) fits the 10 ms of 100 Hz.
TRIALS = 1
#: The set-point holds from this time before the predicted impact, s: servos still moving at the
#: impact are not the locked joints of T_a (their motion and work are not in the prediction).
SETTLE_S = 0.05
#: Re-plans after which the best configuration's prediction is renewed from the state then.
REFRESH = 5
#: First and smallest pattern-search step per joint, rad.
FIRST_STEP_RAD, LAST_STEP_RAD = 0.2, 0.005


@dataclasses.dataclass(frozen=True)
class Prediction:
    """One prediction of the scheduler.

    Attributes
    ----------
    t_s
        Time of the re-plan, s.
    wheel, contact_x_m
        The wheel pair meeting the impact and the x of its centre at contact, m.
    time_left_s
        Estimated time to the impact, s.
    q_rad
        Configuration the prediction holds at the impact, rad, shape (4,).
    Ta_J, T_J
        Predicted T_a and kinetic energy just before the impact, J.
    """

    t_s: float
    wheel: str
    contact_x_m: float
    time_left_s: float
    q_rad: np.ndarray
    Ta_J: float
    T_J: float


class ImpactAheadScheduler:
    """Maximise the next impact's predicted T_a within the servos' reach; hold between impacts.

    Parameters
    ----------
    platform
        The robot as simulated (its mass matrix: :func:`dynamics.simulation.climb.simulated_platform`).
    no_load_speed_rad_s
        The servos' no-load speed, rad/s: the reach in the time left.
    rate_hz
        Re-planning rate, Hz (an impact nearer than one period is not prepared for).
    trials
        Pattern-search trials per re-plan (each one prediction).
    settle_s
        Time before the impact from which the set-point holds (the servos settle on it), s.

    Attributes
    ----------
    predictions
        At each re-plan preparing an impact, the configuration held and its predicted T_a
        (:class:`Prediction`), in order.
    failures, evaluations
        Predictions that failed (no pose, no energy left, no impact solution), and all made.
    """

    def __init__(self, platform: Platform, no_load_speed_rad_s: float, rate_hz: float,
                 trials: int = TRIALS, settle_s: float = SETTLE_S) -> None:
        self.platform = platform
        self.speed = float(no_load_speed_rad_s)
        self.period = 1.0 / float(rate_hz)
        self.trials = int(trials)
        self.settle = float(settle_s)
        self.lower, self.upper = platform.joint_bounds_rad()
        self.predictions: list[Prediction] = []
        self.failures, self.evaluations = 0, 0
        self._best_T = np.nan
        self._key: tuple[str, float] | None = None
        self._best: np.ndarray | None = None
        self._best_Ta = -np.inf
        self._step = FIRST_STEP_RAD
        self._move, self._age = 0, 0

    def __call__(self, state: ScheduleState) -> np.ndarray:
        if state.g is None or state.v is None or state.terrain is None:
            raise ValueError("the impact-ahead scheduler needs the planar state and the terrain in its state")
        impact = next_impact(self.platform, state.g, state.v, state.terrain)
        if impact is None:
            return state.setpoint_rad.copy()  # nothing ahead: hold
        key = (impact.wheel, round(float(impact.contact.centre_m[0]), 6))
        if key != self._key:  # a new impact ahead: the search starts from the set-point now
            self._key, self._best, self._best_Ta = key, state.setpoint_rad.copy(), -np.inf
            self._step, self._move = FIRST_STEP_RAD, 0
        if impact.time_left_s <= self.settle + self.period:
            # Settling: the set-point holds; its prediction is renewed from the state now.
            self._best_Ta = self._value(state, impact, self._best)
        else:
            self._search(state, impact)
        self.predictions.append(Prediction(state.t_s, impact.wheel, float(impact.contact.centre_m[0]),
                                           impact.time_left_s, self._best.copy(), self._best_Ta, self._best_T))
        return self._best.copy()

    def _search(self, state: ScheduleState, impact: NextImpact) -> None:
        """:attr:`trials` pattern-search steps within the reach (a fixed number: the run does not depend on
        the machine's speed; its wall time is measured by the servo drive, late re-plans dropped).

        The best so far is valued again when the reach left clips it or its value is
        :data:`REFRESH` re-plans old (a prediction drifts slowly as the state moves on).
        """
        low, high = self._reach(state.setpoint_rad, impact.time_left_s)
        clipped = np.clip(self._best, low, high)
        self._age += 1
        if not np.array_equal(clipped, self._best) or self._age >= REFRESH or not np.isfinite(self._best_Ta):
            self._best, self._age = clipped, 0
            self._best_Ta = self._value(state, impact, self._best)
            return
        for _ in range(self.trials):
            if self._step < LAST_STEP_RAD:
                break
            joint, sign = divmod(self._move, 2)
            trial = self._best.copy()
            trial[joint] = min(max(trial[joint] + (1.0 if sign else -1.0) * self._step, low[joint]), high[joint])
            best_T = self._best_T
            value = self._value(state, impact, trial)
            if value > self._best_Ta:
                self._best, self._best_Ta = trial, value
            else:
                self._best_T = best_T
                self._move += 1
                if self._move == 8:  # no move of any joint improves: a finer step
                    self._move, self._step = 0, self._step / 2.0

    def _reach(self, setpoint: np.ndarray, time_left_s: float) -> tuple[np.ndarray, np.ndarray]:
        """Joint bounds reachable by the impact (no-load speed over the time left, joint limits), rad."""
        reach = self.speed * max(time_left_s - self.settle - self.period, 0.0)
        return np.maximum(setpoint - reach, self.lower), np.minimum(setpoint + reach, self.upper)

    def _value(self, state: ScheduleState, impact: NextImpact, q: np.ndarray) -> float:
        """Predicted T_a of ``impact`` holding ``q`` (logged), J; ``-inf`` if the prediction fails."""
        self.evaluations += 1
        # The joints at the impact: the set-point plus the servos' deflection from their targets now
        # (under the robot's weight the servos sit off their targets; that offset persists).
        held = q + (state.q_rad - state.setpoint_rad)
        try:
            predicted = predict_impact(self.platform, state.g, state.v, held, impact, state.terrain)
        except AdmissibleError:
            self.failures += 1
            return -np.inf
        self._best_T = predicted.indicators.T
        return predicted.Ta

    def last_prediction(self, wheel: str, before_s: float) -> Prediction | None:
        """The policy's last prediction for ``wheel``'s impact made before ``before_s`` (s); ``None`` if none."""
        found = [p for p in self.predictions if p.wheel == wheel and p.t_s < before_s]
        return found[-1] if found else None
