"""A set-point schedule that prepares for the next impact: the impact-ahead scheduler.

At each re-plan the scheduler predicts the next impact from the state now
(:func:`dynamics.impact_prediction.next_impact`: the rear wheels reaching a slope's foot,
the front wheels reaching a second slope, a wheel meeting a step's edge) and searches the
joint configuration that maximises that impact's predicted energy after the impact
(:func:`dynamics.impact_prediction.predict_impact`: the state at the impact with those
joints, turning at the rates the servos will have then (:meth:`ImpactAheadScheduler.rates_at`:
the rates now carried over the time left as each servo's free response, its stiffness, back-EMF
damping and inertia those of the simulation parameters), the terrain normals there) under its
joint model:

- ``"servo"`` (the default, for servo-jointed robots): the joints free over the impulse,
  carrying their servos' reflected rotor inertia (the simulation parameters'
  ``servo.*_rotor_inertia_kg_m2``, :func:`dynamics.joint_impact.servo_armature_kg_m2`) and held
  by their gear friction over the contact's time (``servo.gear_friction_fraction``,
  ``contact.time_constant_s``, :func:`dynamics.joint_impact.servo_friction_impulse_N_m_s`): a
  servo's spring carries a few percent of a lock's impulse over the contact's milliseconds
  and its torque a fraction of it (``results/scheduling/impact_models.md``);
- ``"locked"``: T_a, the joints locked over the impulse (rigid joints; selectable for servo
  joints, the policy's earlier model).

:func:`simulated_policy` builds the policy for a simulation, its model following the
simulation's joints (``servo`` joints: ``"servo"``; ``rigid``: ``"locked"``). The search is
bounded by what the servos can reach
in the time left (the set-point now plus or minus the no-load speed times the time left,
within the joint limits) and is done *anytime*: a pattern search on the four joints that
makes :data:`TRIALS` predictions per re-plan, keeping the best configuration
found so far for this impact as the set-point. The servos then move towards it through
the simulation's servo model (rate limit, stiffness, torque limit). Without an impact
ahead (on an arc, past the last corner, or once it is nearer than one re-plan period) the
set-point holds.

Over the last :data:`SETTLE_S` the set-point holds and each re-plan renews its prediction from
the state then; within :data:`APPROACH_S` of the impact, with the servos' model
(:func:`dynamics.servo_approach.approach_model`, servo joints), the state at the impact is no
longer carried there kinematically but integrated through the planar dynamics
(:func:`dynamics.servo_approach.approach_impact`: the servo law with its targets moving on, the
joints' gear friction, the wheels rolling or leaving the terrain): a joint turning at a rad/s or two
a few milliseconds before the impact is driven and braked there, not freely decaying.

At each re-plan the configuration held, its predicted energy after the impact and T_a are
logged (:attr:`ImpactAheadScheduler.predictions`): the last one before an impact is the
policy's prediction that the simulated energy after that impact is checked against.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Sequence

import numpy as np

from admissible_energy.dynamics.errors import AdmissibleError, InputError
from admissible_energy.dynamics.impact_prediction import (NextImpact, check_joints, joint_inertias, next_impact,
                                                          predict_impact, prepare)
from admissible_energy.dynamics.joint_impact import (servo_armature_kg_m2, servo_friction_impulse_N_m_s, servo_gains,
                                                     servo_rates_after)
from admissible_energy.dynamics.model import JOINT_COORDS
from admissible_energy.dynamics.platform import Platform
from admissible_energy.dynamics.servo_approach import ApproachModel, approach_impact, approach_model
from admissible_energy.dynamics.servo_approach import prepare as prepare_approach
from admissible_energy.dynamics.simulation.schedule import ScheduleState

#: The policy's joint model for each joint kind of the simulation (``dynamics.simulation.climb``'s ``joints``).
MODEL_OF_JOINTS = {"servo": "servo", "rigid": "locked"}
#: Pattern-search trials per re-plan: one prediction (about 4 ms on one core) fits the 10 ms of 100 Hz.
TRIALS = 1
#: The set-point holds from this time before the predicted impact, s: servos still moving at the
#: impact are not the locked joints of T_a (their motion and work are not in the prediction).
SETTLE_S = 0.05
#: Within this time of the impact a settling re-plan integrates the motion to it
#: (:func:`dynamics.servo_approach.approach_impact`: the last two or three predictions, the one the impact is
#: met with among them), s; earlier ones carry the state there kinematically (an integration step costs
#: about a tenth of a millisecond, the state at the impact is all that counts).
APPROACH_S = 0.03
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
        Predicted T_a (joints locked) and kinetic energy just before the impact, J.
    E_after_J
        Predicted energy after the impact under the policy's joint model (what it maximises), J.
    landing
        Whether the impact is a wheel that left the terrain landing (not a terrain contact ahead).
    """

    t_s: float
    wheel: str
    contact_x_m: float
    time_left_s: float
    q_rad: np.ndarray
    Ta_J: float
    T_J: float
    E_after_J: float
    landing: bool = False


class ImpactAheadScheduler:
    """Maximise the next impact's predicted energy after it within the servos' reach; hold between impacts.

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
    joints
        The joint model of the prediction: ``"servo"`` (default; free joints with their rotors,
        needs ``armature_kg_m2``) or ``"locked"`` (T_a).
    armature_kg_m2
        The joints' reflected rotor inertias [RE, RS, FS, FE], kg m^2, shape (4,)
        (:func:`dynamics.joint_impact.servo_armature_kg_m2` of the simulation parameters).
    gains
        The servos' stiffness (N m/rad) and damping (N m s) of each joint, shape (4,) each
        (:func:`dynamics.joint_impact.servo_gains`): the joints' rates now are carried to the impact
        as a linear servo's free response (:func:`dynamics.joint_impact.servo_rates_after`) and the
        predicted state turns its joints at them. ``None``: the joints predicted at rest.
    fly
        Follow the robot's flight where its wheels may leave the terrain before the impact
        (:func:`dynamics.impact_prediction.next_impact`'s ``fly``): the impact predicted with the
        wheel in the air, or its landing. ``False``: the wheels kept on their supports.
    friction_impulse_N_m_s
        With ``"servo"``: the joints' dry gear friction impulse bound over an impact, N m s, shape (4,)
        (:func:`dynamics.joint_impact.servo_friction_impulse_N_m_s`); ``None``: frictionless joints.
    approach
        The servos and the wheels' friction of the simulation parameters
        (:func:`dynamics.servo_approach.approach_model`): while the set-point holds before an impact
        (the last :data:`SETTLE_S`) and the impact is within :data:`APPROACH_S`, the state at the impact
        is the planar dynamics' integrated from the state now
        (:func:`dynamics.servo_approach.approach_impact`), not carried there kinematically; ``None``:
        always kinematically.

    Raises
    ------
    InputError
        An unknown joint model, or ``"servo"`` without the armatures.

    Attributes
    ----------
    predictions
        At each re-plan preparing an impact, the configuration held and its predictions
        (:class:`Prediction`), in order.
    failures, evaluations
        Predictions that failed (no pose, no energy left, no impact solution), and all made.
    """

    def __init__(self, platform: Platform, no_load_speed_rad_s: float, rate_hz: float,
                 trials: int = TRIALS, settle_s: float = SETTLE_S, joints: str = "servo",
                 armature_kg_m2: Sequence[float] | None = None,
                 gains: tuple[Sequence[float], Sequence[float]] | None = None, fly: bool = True,
                 friction_impulse_N_m_s: Sequence[float] | None = None,
                 approach: ApproachModel | None = None) -> None:
        self.fly = bool(fly)
        self.approach = approach
        self.friction = None if friction_impulse_N_m_s is None else np.asarray(friction_impulse_N_m_s, dtype=float)
        self.joints = check_joints(joints, armature_kg_m2)
        self.armature = None if armature_kg_m2 is None else np.asarray(armature_kg_m2, dtype=float)
        self.gains = None if gains is None else (np.asarray(gains[0], dtype=float), np.asarray(gains[1], dtype=float))
        self.platform = platform
        self.speed = float(no_load_speed_rad_s)
        self.period = 1.0 / float(rate_hz)
        self.trials = int(trials)
        self.settle = float(settle_s)
        self.lower, self.upper = platform.joint_bounds_rad()
        self.predictions: list[Prediction] = []
        self.failures, self.evaluations = 0, 0
        self._best_aux = (np.nan, np.nan)  # the best's predicted (T, T_a), J
        self._key: tuple[str, float] | None = None
        self._best: np.ndarray | None = None
        self._best_Ta = -np.inf
        self._step = FIRST_STEP_RAD
        self._move, self._age = 0, 0
        self._integrated = False  # whether the best's value is an integrated approach's
        prepare()  # the prediction's Functions built here, not in the first re-plan's period
        if approach is not None:
            prepare_approach()

    def __call__(self, state: ScheduleState) -> np.ndarray:
        if state.g is None or state.v is None or state.terrain is None:
            raise ValueError("the impact-ahead scheduler needs the planar state and the terrain in its state")
        impact = next_impact(self.platform, state.g, state.v, state.terrain, fly=self.fly)
        if impact is None:
            return state.setpoint_rad.copy()  # nothing ahead: hold
        # A landing's point moves with the flight predicted: one search per landing piece (10 cm).
        key = ((impact.wheel + " landing", round(float(impact.contact.point_m[0]), 1)) if impact.landing
               else (impact.wheel, round(float(impact.contact.centre_m[0]), 6)))
        if key != self._key:  # a new impact ahead: the search starts from the set-point now
            self._key, self._best, self._best_Ta = key, state.setpoint_rad.copy(), -np.inf
            self._step, self._move = FIRST_STEP_RAD, 0
        if impact.time_left_s <= self.settle + self.period:
            # Settling: the set-point holds; its prediction is renewed from the state now, the motion to the
            # impact integrated (the servos moving on, the joints' friction, a wheel leaving the terrain).
            self._best_Ta = self._value(state, impact, self._best, integrate=impact.time_left_s <= APPROACH_S)
        else:
            self._search(state, impact)
        self.predictions.append(Prediction(state.t_s, impact.wheel, float(impact.contact.centre_m[0]),
                                           impact.time_left_s, self._best.copy(), self._best_aux[1],
                                           self._best_aux[0], self._best_Ta, impact.landing))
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
        # (A value integrated while settling is not compared with the search's kinematic trials: renewed.)
        if (not np.array_equal(clipped, self._best) or self._age >= REFRESH or not np.isfinite(self._best_Ta)
                or self._integrated):
            self._best, self._age, self._integrated = clipped, 0, False
            self._best_Ta = self._value(state, impact, self._best)
            return
        for _ in range(self.trials):
            if self._step < LAST_STEP_RAD:
                break
            joint, sign = divmod(self._move, 2)
            trial = self._best.copy()
            trial[joint] = min(max(trial[joint] + (1.0 if sign else -1.0) * self._step, low[joint]), high[joint])
            best_aux = self._best_aux
            value = self._value(state, impact, trial)
            if value > self._best_Ta:
                self._best, self._best_Ta = trial, value
            else:
                self._best_aux = best_aux
                self._move += 1
                if self._move == 8:  # no move of any joint improves: a finer step
                    self._move, self._step = 0, self._step / 2.0

    def _reach(self, setpoint: np.ndarray, time_left_s: float) -> tuple[np.ndarray, np.ndarray]:
        """Joint bounds reachable by the impact (no-load speed over the time left, joint limits), rad."""
        reach = self.speed * max(time_left_s - self.settle - self.period, 0.0)
        return np.maximum(setpoint - reach, self.lower), np.minimum(setpoint + reach, self.upper)

    def _value(self, state: ScheduleState, impact: NextImpact, q: np.ndarray, integrate: bool = False) -> float:
        """Predicted energy after ``impact`` holding ``q`` under the policy's joint model (its T and T_a
        logged), J; ``-inf`` if the prediction fails. With ``integrate`` and :attr:`approach`, the state at
        the impact is the planar dynamics' (the servo targets now moving towards ``q``) where it reaches
        the impact (not a landing first) and its impact has a solution, else the kinematic prediction's."""
        self.evaluations += 1
        predicted = None
        if integrate and self.approach is not None and not impact.landing:
            try:
                predicted = approach_impact(self.platform, state.g, state.v, impact, state.terrain, self.approach,
                                            state.setpoint_rad, q, self.joints, self.friction)
            except AdmissibleError:
                # No consistent impact solution at the integrated state, or a step whose impulses did not
                # settle: the kinematic prediction.
                predicted = None
        self._integrated = predicted is not None
        try:
            if predicted is None:
                # The joints at the impact: the set-point plus the servos' deflection from their targets now
                # (under the robot's weight the servos sit off their targets; that offset persists).
                held = q + (state.q_rad - state.setpoint_rad)
                predicted = predict_impact(self.platform, state.g, state.v, held, impact, state.terrain,
                                           joints=self.joints, armature_kg_m2=self.armature,
                                           qdot_rad_s=self.rates_at(state, impact.time_left_s),
                                           friction_impulse_N_m_s=self.friction)
        except AdmissibleError:
            self.failures += 1
            return -np.inf
        self._best_aux = (predicted.indicators.T, predicted.Ta)
        return predicted.energy_after_J

    def rates_at(self, state: ScheduleState, time_left_s: float) -> np.ndarray | None:
        """The joints' rates at the impact, rad/s, (4,): the rates now as the servos' free response
        ``time_left_s`` (s) on (each joint's own inertia at the pose now with its rotors); ``None``
        (at rest) without :attr:`gains`. The response is about the joint's rest now: its motion towards
        a new set-point is the search's (that configuration settled by the impact)."""
        if self.gains is None:
            return None
        inertia = joint_inertias(self.platform, state.g)
        if self.armature is not None:
            inertia = inertia + self.armature
        rates = np.asarray(state.v, dtype=float)[list(JOINT_COORDS)]
        return servo_rates_after(rates, time_left_s, *self.gains, inertia)

    def last_prediction(self, wheel: str, before_s: float) -> Prediction | None:
        """The policy's last prediction for ``wheel``'s impact made before ``before_s`` (s); ``None`` if none."""
        found = [p for p in self.predictions if p.wheel == wheel and p.t_s < before_s]
        return found[-1] if found else None


def simulated_policy(platform: Platform, params: Any, drive: str, joints: str = "servo", model: str | None = None,
                     rate_hz: float = 100.0) -> ImpactAheadScheduler:
    """The impact-ahead policy for a simulated climb of ``platform`` with ``params`` (the simulation
    parameters), ``drive`` and ``joints`` (``"servo"`` or ``"rigid"``): the simulated robot's mass matrix
    (:func:`dynamics.simulation.climb.simulated_platform`), the servos' no-load speed, re-planned at
    ``rate_hz`` (Hz), predicting with ``model`` (``"servo"`` or ``"locked"``; by default
    :data:`MODEL_OF_JOINTS` of ``joints``) and the parameters' rotor inertias; with servo joints the
    servos' gains and, coasting, for the approach's integration, the servos and the wheels' friction
    (:func:`dynamics.servo_approach.approach_model`: its wheels spin free, so a driven climb predicts
    kinematically).

    Raises
    ------
    InputError
        Unknown joints or model.
    """
    from admissible_energy.dynamics.simulation.climb import simulated_platform

    if joints not in MODEL_OF_JOINTS:
        raise InputError(f"joints is {joints!r}; allowed: {', '.join(MODEL_OF_JOINTS)}")
    return ImpactAheadScheduler(simulated_platform(platform, params, drive), params["servo.no_load_speed_rad_s"],
                                rate_hz, joints=MODEL_OF_JOINTS[joints] if model is None else model,
                                armature_kg_m2=servo_armature_kg_m2(params),
                                gains=servo_gains(params) if joints == "servo" else None,
                                friction_impulse_N_m_s=servo_friction_impulse_N_m_s(params),
                                # The approach's wheels spin free: a coasting robot's, not a driven one's.
                                approach=approach_model(params) if joints == "servo" and drive == "coast" else None)
