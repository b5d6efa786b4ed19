"""How well the impact models predict the energy after an impact with servo joints: first impacts,
then the impact-ahead schedule's later ones.

The must-show of the schedule study: the impact-ahead policy's predicted energy after a later
impact equals the simulated energy after it *within the tolerance established for first
impacts* with the same joint model (:data:`MODELS`): ``locked`` (T_a, the joints locked over
the impulse) or ``servo`` (the joints free over it carrying their servos' rotors and held by
their gear friction over the contact's time, :mod:`dynamics.joint_impact`). With servo joints
the locked model's tolerance is not the rigid-jointed validation's 2 %: the servos yield
during the few milliseconds of a compression, which T_a's locked joints leave out. This module measures each model's
tolerance and judges the policy predicting with that model against it:

- *first impacts* (:func:`first_impacts`): coasting climbs, rigid and servo joints, over the
  configurations the schedules hold: each terrain's start (the fixed schedule's, and the
  lookup's and online's first set-point), a grid of :data:`GRID_DEG` around it, and the
  lookup's configurations every :data:`LOOKUP_STEP_DEG` each on a slope of its own angle (what
  the lookup and the online objective hold there); at the study's coasting speeds. The error is the simulated energy
  after the impact (:attr:`dynamics.simulation.result.ClimbResult.E_after_J`) over the model's
  energy after it from the simulated state at impact (spins free), less one;
- *later impacts* (:func:`later_impacts`): coasting climbs with the impact-ahead schedule at
  :data:`CHECK_SPEEDS` on the study's terrains, one policy per model; each later impact the schedule
  prepared and the robot met is checked (:func:`dynamics.simulation.second_impact.contact_impact`): the
  energy after it against the policy's last predicted energy after it (the must-show), and the share
  of that miss that is the model's (the model at the simulated state) and the prediction's.

The tolerance (:func:`tolerance`) is the 95th percentile of the servo first impacts' |error| under a model,
over all of them and within bands of the share of kinetic energy the impact takes
(:data:`LOSS_BANDS`): with servo joints the miss grows with that share, so a later impact is
judged against the first impacts of its band (the bands are of T_a's loss for both models).
"""

from __future__ import annotations

import dataclasses
import math
from typing import TYPE_CHECKING, Any, Mapping, Sequence

import numpy as np

from admissible_energy.dynamics.errors import AdmissibleError
from admissible_energy.dynamics.joint_impact import (PREDICTION_MODELS, joint_impact, servo_armature_kg_m2,
                                                     servo_friction_impulse_N_m_s, state_energy_after)

if TYPE_CHECKING:
    from admissible_energy.dynamics.platform import Platform
    from admissible_energy.dynamics.simulation.parameters import SimulationParameters
    from admissible_energy.dynamics.simulation.result import ClimbResult
    from admissible_energy.dynamics.simulation.schedule import ScheduleLog
    from admissible_energy.optim.impact_ahead import Prediction
    from admissible_energy.optim.schedulers import LookupScheduler

#: A terrain of the study: (label, kind, first slope angle deg or None, sizes, short name).
Terrain = tuple[str, str, float | None, Mapping[str, float], str]

#: Grid step around each terrain's start configuration, deg (each joint alone, both ways).
GRID_DEG = 5.0
#: Coasting speeds of the later-impact check, m/s (the study's 1.13 and 2.5 among them).
CHECK_SPEEDS = (1.13, 1.5, 2.0, 2.5, 3.0)
#: The percentile that makes the tolerance.
PERCENTILE = 95.0
#: Bands of the share of kinetic energy an impact takes (1 - T_a / T): with servo joints the miss grows
#: with it, so a later impact is judged against the first impacts of its band.
LOSS_BANDS = (0.0, 0.05, 0.1, 0.2, 0.5, 1.0)
#: Step of the lookup's configurations simulated between its table's first and last angle, deg (the
#: table's entries and the interpolated ones halfway: the lookup holds both).
LOOKUP_STEP_DEG = 2.5
#: A band's tolerance needs at least this many first impacts.
MIN_CASES = 5
#: The joint models the prediction is judged with (:data:`dynamics.joint_impact.PREDICTION_MODELS`).
MODELS = ("locked", "servo")


@dataclasses.dataclass(frozen=True)
class FirstImpact:
    """One first impact: where, with what, and how far the simulated energy after it is from T_a.

    Attributes
    ----------
    source
        ``"start <terrain>"``, ``"grid <terrain>"`` or ``"lookup"`` (a table entry on a slope of its angle).
    terrain, joints
        Terrain short name (or ``slope <angle> deg``) and ``"rigid"`` or ``"servo"``.
    speed_m_s
        Approach speed, m/s.
    q_deg
        Configuration [RE, RS, FS, FE], deg.
    T_J, Ta_J, E_after_J
        Kinetic energy and T_a (spins free) of the simulated state at impact, and the simulated
        energy after it, J.
    E_servo_J
        The servo model's energy after the impact (free joints with their rotors, spins free) of
        the same simulated state, J.
    """

    source: str
    terrain: str
    joints: str
    speed_m_s: float
    q_deg: tuple[float, ...]
    T_J: float
    Ta_J: float
    E_after_J: float
    E_servo_J: float

    @property
    def loss(self) -> float:
        """Share of the kinetic energy the impact model takes, ``1 - Ta_J / T_J``."""
        return 1.0 - self.Ta_J / self.T_J

    @property
    def error(self) -> float:
        """``E_after_J / Ta_J - 1``: the locked model's error."""
        return self.E_after_J / self.Ta_J - 1.0

    @property
    def servo_error(self) -> float:
        """``E_after_J / E_servo_J - 1``: the servo model's error."""
        return self.error_of("servo")

    def error_of(self, model: str) -> float:
        """The error of ``model`` (:data:`MODELS`): ``E_after_J`` over its energy after, less one."""
        return self.error if model == "locked" else self.E_after_J / self.E_servo_J - 1.0


@dataclasses.dataclass(frozen=True)
class LaterImpact:
    """One later impact of an impact-ahead climb: the policy's prediction and the simulation.

    Attributes
    ----------
    terrain, speed_m_s
        Terrain short name and approach speed, m/s.
    model
        The policy's joint model (:data:`MODELS`).
    wheel, contact_x_m
        The wheel pair meeting it and the x of its centre at contact, m.
    lead_s
        Time from the policy's last prediction to the simulated impact, s.
    T_predicted_J, T_simulated_J
        Kinetic energy before the impact, predicted and simulated, J.
    Ta_predicted_J
        The policy's last predicted T_a, J.
    Ta_model_J
        T_a of the simulated state just before the impact, J.
    E_after_J
        Simulated energy after the impact (as the first impacts'), J.
    E_predicted_J
        The policy's last predicted energy after the impact under its model, J.
    E_model_J
        The policy's model's energy after the impact of the simulated state just before it (the
        model without the prediction), J.
    """

    terrain: str
    speed_m_s: float
    model: str
    wheel: str
    contact_x_m: float
    lead_s: float
    T_predicted_J: float
    T_simulated_J: float
    Ta_predicted_J: float
    Ta_model_J: float
    E_after_J: float
    E_predicted_J: float
    E_model_J: float

    @property
    def error(self) -> float:
        """The must-show's error: ``E_after_J / E_predicted_J - 1``."""
        return self.E_after_J / self.E_predicted_J - 1.0

    @property
    def loss(self) -> float:
        """Share of the kinetic energy the policy's prediction has the impact take, ``1 - Ta / T``."""
        return 1.0 - self.Ta_predicted_J / self.T_predicted_J

    @property
    def model_error(self) -> float:
        """The model's share: ``E_after_J / E_model_J - 1``."""
        return self.E_after_J / self.E_model_J - 1.0

    @property
    def prediction_error(self) -> float:
        """The prediction's share: ``E_predicted_J / E_model_J - 1``."""
        return self.E_predicted_J / self.E_model_J - 1.0


def first_impact_configurations(platform: Platform, table: LookupScheduler, terrains: Sequence[Terrain],
                                table_angles_deg: Sequence[float]) -> list[tuple[str, str, str, Mapping[str, float],
                                                                                 float | None, np.ndarray]]:
    """``(source, terrain name, kind, sizes, angle rad or None, q rad)`` of every first impact to simulate.

    The arc is left out of the terrains' starts: its first contact is a chord of half a
    degree, no impact (its start is a table entry, among the lookup's).
    """
    from admissible_energy.dynamics.simulation.terrain_scene import contact_angle

    radius = platform.parameters["front.wheel.radius_m"]
    lower, upper = platform.joint_bounds_rad()
    out = []
    for _, kind, angle_deg, sizes, short in terrains:
        if kind == "arc":
            continue
        angle = None if angle_deg is None else math.radians(angle_deg)
        start = table.at(contact_angle(kind, sizes, angle, radius))
        out.append((f"start {short}", short, kind, sizes, angle, start))
        for joint in range(4):
            for sign in (-1.0, 1.0):
                q = start.copy()
                q[joint] = min(max(q[joint] + sign * math.radians(GRID_DEG), lower[joint]), upper[joint])
                if not np.allclose(q, start):
                    out.append((f"grid {short}", short, kind, sizes, angle, q))
    for angle_deg in np.arange(min(table_angles_deg), max(table_angles_deg) + 1e-9, LOOKUP_STEP_DEG):
        angle = math.radians(float(angle_deg))
        out.append(("lookup", f"slope {angle_deg:g} deg", "slope", {}, angle, table.at(angle)))
    return out


def first_impacts(platform: Platform, params: SimulationParameters, table: LookupScheduler,
                  terrains: Sequence[Terrain], table_angles_deg: Sequence[float],
                  speeds: Sequence[float]) -> tuple[list[FirstImpact], int]:
    """Every first impact of :func:`first_impact_configurations` at ``speeds`` (m/s), rigid and servo
    joints; and the number of climbs that failed (a configuration that meets the slope with a limb)."""
    from admissible_energy.dynamics.simulation.climb import simulate_climb

    armature = servo_armature_kg_m2(params)
    out, failed = [], 0
    for source, name, kind, sizes, angle, q in first_impact_configurations(platform, table, terrains,
                                                                          table_angles_deg):
        for speed in speeds:
            for joints in ("rigid", "servo"):
                try:
                    climb = simulate_climb(platform, params, q, angle, speed, joints=joints, terrain=kind,
                                           terrain_sizes=sizes or None)
                except AdmissibleError:
                    failed += 1
                    continue
                out.append(FirstImpact(source, name, joints, speed, tuple(np.degrees(q).round(3)),
                                       climb.prediction.T_J, climb.prediction.Ta_J, climb.E_after_J,
                                       first_servo_energy(platform, params, climb, armature)))
    return out, failed


def first_servo_energy(platform: Platform, params: SimulationParameters, climb: ClimbResult,
                       armature_kg_m2: np.ndarray) -> float:
    """The servo model's energy after a ``climb``'s first impact (J), from the state its T_a is of: the
    simulated configuration and speed at impact on the impact's slope (spins free; the joints' gear
    friction of ``params``)."""
    from admissible_energy.dynamics.model import model_functions
    from admissible_energy.dynamics.simulation.climb import simulated_platform

    sim = simulated_platform(platform, params, climb.drive)
    p = climb.prediction
    M, A, v1, *_ = (np.array(x) for x in model_functions(sim.wheels_rolling).impact_numeric(
        np.radians(p.q_deg), sim.vector(), math.radians(climb.angle_deg), p.speed_m_s))
    return joint_impact(M, A[:1], A[1:], v1.ravel(), PREDICTION_MODELS["servo"], armature_kg_m2,
                        servo_friction_impulse_N_m_s(params))[0]


def later_impact_records(platform: Platform, params: SimulationParameters, climb: ClimbResult, scheduler: Any,
                         terrain_name: str, speed_m_s: float) -> list[LaterImpact]:
    """The later impacts an impact-ahead ``scheduler`` prepared in a coasting ``climb`` and the robot met."""
    return [record for record, _ in later_impact_checks(platform, params, climb, scheduler, terrain_name, speed_m_s)]


def later_impact_checks(platform: Platform, params: SimulationParameters, climb: ClimbResult, scheduler: Any,
                        terrain_name: str, speed_m_s: float) -> list[tuple[LaterImpact, Any]]:
    """:func:`later_impact_records` with each record's contact check
    (:class:`dynamics.simulation.second_impact.SecondImpactCheck`: the simulated state it was predicted at)."""
    from admissible_energy.dynamics.simulation.robot import build_robot
    from admissible_energy.dynamics.simulation.schedule import terrain_of
    from admissible_energy.dynamics.simulation.second_impact import contact_impact

    # The impacts after the first one's compression (the first re-plan may predict the first impact itself).
    # A landing's prediction is of no terrain contact: not checked here.
    predictions = [p for p in getattr(scheduler, "predictions", [])
                   if p.t_s > climb.t_compression_end_s and not getattr(p, "landing", False)]
    if climb.drive != "coast" or not predictions:
        return []
    terrain = terrain_of(build_robot(platform, params, climb.scene()), climb.slope_foot_x_m)
    model = scheduler.joints
    armature = servo_armature_kg_m2(params)
    out = []
    # By x, then wheel: both wheel pairs meet the same corner at the same x (a set's order would decide).
    for wheel, x in sorted({(p.wheel, p.contact_x_m) for p in predictions}, key=lambda k: (k[1], k[0])):
        contact = terrain.next_contact(x - 1e-9, platform.parameters[f"{wheel}.wheel.radius_m"])
        check = contact_impact(platform, params, climb, wheel, contact) if contact is not None else None
        if check is None:
            continue
        # The last prediction for this impact made before the simulated state it is checked at, of a
        # configuration put in force (a late re-plan's set-point is dropped: its prediction is of none).
        last = held([p for p in predictions if (p.wheel, p.contact_x_m) == (wheel, x) and p.t_s < check.t_s + 1e-9],
                    climb.schedule)
        if last:
            p = last[-1]
            out.append((LaterImpact(terrain_name, speed_m_s, model, wheel, x, check.t_s - p.t_s, p.T_J,
                                    check.T_before_J, p.Ta_J, check.prediction.Ta, check.E_after_J, p.E_after_J,
                                    _model_energy(scheduler.platform, check, model, armature,
                                                  servo_friction_impulse_N_m_s(params))), check))
    return out


def _model_energy(platform: Platform, check: Any, model: str, armature_kg_m2: np.ndarray,
                  friction_impulse_N_m_s: np.ndarray) -> float:
    """``model``'s energy after the impact of the simulated state ``check`` read (spins free; the servo
    model with the joints' rotors and gear friction), J."""
    if model == "locked":
        return float(check.prediction.Ta)
    g, v, contacts = check.state
    return state_energy_after(platform, g, v, contacts, PREDICTION_MODELS[model], armature_kg_m2,
                              friction_impulse_N_m_s)


def held(predictions: list[Prediction], log: ScheduleLog) -> list[Prediction]:
    """The ``predictions`` (:class:`optim.impact_ahead.Prediction`) whose configuration the re-plan that
    made them put in force: its set-point in ``log`` (:class:`dynamics.simulation.schedule.ScheduleLog`) at
    the same time. A re-plan over its period is dropped, the previous set-point holding: its
    prediction is of a configuration the servos are not sent to."""
    out = []
    for p in predictions:
        i = int(np.argmin(np.abs(log.t_s - p.t_s)))
        if abs(float(log.t_s[i]) - p.t_s) < 1e-9 and np.allclose(log.requested_rad[i], p.q_rad, rtol=0.0, atol=1e-12):
            out.append(p)
    return out


def later_impacts(platform: Platform, params: SimulationParameters, table: LookupScheduler,
                  terrains: Sequence[Terrain], speeds: Sequence[float],
                  models: Sequence[str] = MODELS) -> tuple[list[LaterImpact], int]:
    """Later impacts of impact-ahead coasting climbs (servo joints) on ``terrains`` at ``speeds`` (m/s),
    each from the terrain's start configuration, the policy predicting with each of ``models``; and the
    number of climbs that failed."""
    records, failed = [], 0
    for model in models:
        pairs, n = later_impact_pairs(platform, params, table, terrains, speeds, model=model)
        records += [record for record, _ in pairs]
        failed += n
    return records, failed


def later_impact_pairs(platform: Platform, params: SimulationParameters, table: LookupScheduler,
                       terrains: Sequence[Terrain], speeds: Sequence[float],
                       model: str = "servo") -> tuple[list[tuple[LaterImpact, Any]], int]:
    """:func:`later_impacts` of the policy predicting with ``model`` with each record's contact check
    (:func:`later_impact_checks`)."""
    from admissible_energy.dynamics.simulation.climb import simulate_climb
    from admissible_energy.dynamics.simulation.terrain_scene import contact_angle
    from admissible_energy.optim.impact_ahead import simulated_policy

    radius = platform.parameters["front.wheel.radius_m"]
    out, failed = [], 0
    for _, kind, angle_deg, sizes, short in terrains:
        angle = None if angle_deg is None else math.radians(angle_deg)
        start = table.at(contact_angle(kind, sizes, angle, radius))
        for speed in speeds:
            policy = simulated_policy(platform, params, "coast", "servo", model=model)
            try:
                climb = simulate_climb(platform, params, start, angle, speed, joints="servo", terrain=kind,
                                       terrain_sizes=sizes, scheduler=policy)
            except AdmissibleError:
                failed += 1
                continue
            out.extend(later_impact_checks(platform, params, climb, policy, short, speed))
    return out, failed


def distribution(errors: list[float]) -> dict[str, float]:
    """``n``, signed ``median``, |error| at :data:`PERCENTILE` (``p95``), and the ``worst`` (signed, largest |error|)."""
    e = np.asarray(errors, dtype=float)
    if not len(e):
        return {"n": 0, "median": math.nan, "p95": math.nan, "worst": math.nan}
    return {"n": len(e), "median": float(np.median(e)), "p95": float(np.percentile(np.abs(e), PERCENTILE)),
            "worst": float(e[np.argmax(np.abs(e))])}


def tolerance(first: list[FirstImpact], joints: str = "servo", band: tuple[float, float] | None = None,
              model: str = "locked") -> float:
    """The tolerance of ``joints``' first impacts (in a ``band`` of :attr:`FirstImpact.loss`, or all) under
    ``model`` (:data:`MODELS`): the :data:`PERCENTILE` of their |error|; ``nan`` for fewer than
    :data:`MIN_CASES` in the band."""
    errors = [f.error_of(model) for f in first
              if f.joints == joints and (band is None or band[0] <= f.loss < band[1])]
    return distribution(errors)["p95"] if len(errors) >= MIN_CASES else math.nan


def band_of(loss: float) -> tuple[float, float]:
    """The :data:`LOSS_BANDS` band holding ``loss``."""
    for low, high in zip(LOSS_BANDS[:-1], LOSS_BANDS[1:]):
        if low <= loss < high:
            return low, high
    return LOSS_BANDS[-2], LOSS_BANDS[-1]
