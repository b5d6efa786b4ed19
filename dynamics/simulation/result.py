"""What one simulated climb measured, beside what the toolkit predicts for it."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

from ..terrain_profile import TerrainProfile
from .mjcf import Scene
from .schedule import ScheduleLog
from .stepper import Recording


@dataclasses.dataclass(frozen=True)
class Prediction:
    """The toolkit's indicators for the simulated state at impact.

    Attributes
    ----------
    q_deg
        Joint angles the simulated robot has at impact (servo joints deflect), degrees.
    speed_m_s
        Forward speed of the body at impact, m/s.
    T_J, Ta_J, Ta_com_J, Ta_ul_J
        Pre-impact, admissible, admissible-along-slope-at-COM and unlocked-admissible
        kinetic energies with free wheel spins, J.
    Ta_locked_J, T_post_locked_J
        T_a and the post-impact kinetic energy with the wheel spins locked at impact, J.
    matching, matching_J
        Which of them a protocol's energy after impact compares with, and its value
        (coasting: T_a with free spins; speed-controlled drive: T_post with locked spins).
    active_contacts
        Contacts carrying an impulse in the impact model (free spins).
    impulses_Ns
        Impulse per physical wheel at each planar contact, N s.
    separation_speed_m_s
        Post-impact normal velocity of each wheel at its ground contact (free spins), m/s:
        positive for a wheel the impact lifts, zero for an active contact.
    """

    q_deg: tuple[float, ...]
    speed_m_s: float
    T_J: float
    Ta_J: float
    Ta_com_J: float
    Ta_ul_J: float
    Ta_locked_J: float
    T_post_locked_J: float
    matching: str
    matching_J: float
    active_contacts: tuple[str, ...]
    impulses_Ns: dict[str, float]
    separation_speed_m_s: dict[str, float]

    def separated(self) -> tuple[str, ...]:
        """Ground contacts the impact model predicts to open (inactive), planar names."""
        return tuple(c for c in ("front_ground", "rear_ground") if c not in self.active_contacts)


@dataclasses.dataclass(frozen=True)
class SecondImpact:
    """A wheel that left a surface after impact and landed on it again.

    Attributes
    ----------
    wheel, surface
        Which wheel (``rear_left``...) and surface (``ground``, ``slope``).
    t_s
        Time of the landing, s.
    energy_lost_J
        Work done against the constraint forces over the landing's compression, J.
    """

    wheel: str
    surface: str
    t_s: float
    energy_lost_J: float


@dataclasses.dataclass(frozen=True)
class RunEvents:
    """What every simulated climb records after its own measurements: the planar
    :class:`ClimbResult` and a robot card's :class:`dynamics.simulation.card_result.CardClimbResult`
    (each lists it first among its bases, so that these fields follow its own).

    Attributes
    ----------
    other_contacts
        Robot geoms other than wheels that touched the terrain (``<geom>_<surface>``).
    energy_closure_J
        Largest error of the energy bookkeeping over the run, J.
    t_impact_s, t_compression_end_s, t_top_s, duration_s
        Times of impact, end of compression, highest point and the end of the run, s.
    steps, wall_s
        Steps simulated and wall time of the whole climb (build, settle, run, analysis), s.
    """

    other_contacts: tuple[str, ...]
    energy_closure_J: float
    t_impact_s: float
    t_compression_end_s: float
    t_top_s: float
    duration_s: float
    steps: int
    wall_s: float


@dataclasses.dataclass(frozen=True)
class _PlanarMeasures:
    """The planar climb's own measurements: the first fields of :class:`ClimbResult`, documented there."""

    q_deg: tuple[float, ...]
    angle_deg: float
    drive: str
    joints: str
    timestep_s: float
    slope_foot_x_m: float
    slope_friction: float | None
    status: str
    outcome: str
    speed_m_s: float
    T_before_J: float
    T_after_J: float
    E_after_J: float
    E_settled_J: float
    prediction: Prediction
    height_gain_m: float
    U_g_J: float
    W_f_J: float
    W_f_run_J: float
    W_servo_J: float
    W_c_J: float
    W_joint_friction_J: float
    T_top_J: float
    contacts_separated: tuple[str, ...]
    rear_lift_m: dict[str, float]
    impulses_Ns: dict[str, float]
    second_impacts: tuple[SecondImpact, ...]


@dataclasses.dataclass(frozen=True)
class ClimbResult(RunEvents, _PlanarMeasures):
    """One simulated climb.

    Attributes
    ----------
    q_deg, angle_deg
        Configuration [RE, RS, FS, FE] and slope angle, degrees.
    drive, joints, timestep_s
        Protocol (``coast``, ``thesis``, ``until-stall``), joint model (``rigid``,
        ``servo``), timestep (s).
    slope_foot_x_m, slope_friction
        World x of the slope's foot (m) and the slope's friction coefficient (``None``:
        the parameters').
    status
        ``ok``, or ``unfinished`` when the highest point was not reached in the allowed time.
    outcome
        How the run ended (:data:`dynamics.simulation.stop.OUTCOMES`): ``rolled back``,
        ``at rest`` or ``tumbled`` past the highest point; driving until stall, ``top``,
        ``stalled`` or ``slipped back``; ``unfinished``.
    speed_m_s
        Forward speed of the body at impact, m/s.
    T_before_J
        Kinetic energy when the slope contact starts, J.
    T_after_J
        Kinetic energy when the slope contact's compression ends, J.
    E_after_J
        ``T_after`` plus the potential energy gained during the compression, minus the
        actuators' work in it: the energy the impact left, J.
    E_settled_J
        The same, :data:`dynamics.simulation.climb.SETTLED_AFTER_S` after the end of
        compression (after the soft contact's rebound), J.
    prediction
        The toolkit's indicators for the same state.
    height_gain_m, U_g_J
        Rise of the centre of mass from the start of the run (at rest, settled) to its
        highest point, m, and ``m g dh``, J (the thesis's U_g, 5.4).
    W_f_J
        Work of the wheel drives from the end of compression to the highest point, J:
        the wheel work of the energy balance from just after impact (thesis eq. 4.14,
        ``U_g - W_f = T_a + W_c`` with ``W_c <= 0``, where U_g counts from the start).
    W_f_run_J
        Work of the wheel drives summed over the whole run, from the start at rest to its
        end, J: the thesis's measured W_f (5.4, motor torque times wheel speed summed over
        the manoeuvre), with which ``U_g - W_f`` is always negative.
    W_servo_J, W_c_J, W_joint_friction_J
        Work of the servos, of the terrain's contact forces (normal and friction: the
        thesis's W_c) and of the servo gearboxes' friction from the end of compression to
        the highest point, J.
    T_top_J
        Kinetic energy at the highest point, J.
    contacts_separated
        Wheel ground contacts (``rear_left_ground``...) open at the end of compression.
    rear_lift_m
        Largest rise of each rear wheel in the 50 ms after impact, m.
    impulses_Ns
        Contact impulse of each wheel on each surface over the compression (from impact
        to the instant the front wheels stop approaching the slope), static load taken
        off, N s (``front_left_slope``...).
    second_impacts
        Landings after the impact.
    other_contacts, energy_closure_J, t_impact_s, t_compression_end_s, t_top_s, duration_s, steps, wall_s
        What every climb records (:class:`RunEvents`); the other contacts are geoms such
        as ``body_box_slope``.
    recording
        The time series, when kept.
    terrain
        The terrain profile climbed, ``None`` for the single slope (its summary then has no
        ``terrain`` key).
    schedule
        What a set-point schedule did (:class:`dynamics.simulation.schedule.ScheduleLog`),
        ``None`` when the servos held the configuration.
    """

    recording: Recording | None = dataclasses.field(default=None, repr=False, compare=False)
    terrain: TerrainProfile | None = dataclasses.field(default=None, repr=False)
    schedule: ScheduleLog | None = dataclasses.field(default=None, repr=False, compare=False)

    @property
    def Ta_J(self) -> float:
        """The toolkit's T_a (free spins) for the same state, J."""
        return self.prediction.Ta_J

    def scene(self) -> Scene:
        """The scene the climb was simulated in."""
        return Scene(tuple(math.radians(v) for v in self.q_deg), math.radians(self.angle_deg), self.slope_foot_x_m,
                     self.joints, "coast" if self.drive == "coast" else "thesis", self.slope_friction, self.terrain)

    def summary(self) -> dict[str, Any]:
        """JSON-ready summary: every field but the recording, the prediction flattened."""
        extra: dict[str, Any] = {}
        if self.schedule is not None:  # a fixed climb's summary is as it was
            extra["schedule"] = self.schedule.summary()
        if self.terrain is not None:  # the single slope's summary is as it was
            extra["terrain"] = {"kind": self.terrain.kind, "sizes": dict(self.terrain.sizes)}
        extra["second_impacts"] = [dataclasses.asdict(s) for s in self.second_impacts]
        return json_summary(self, ("terrain", "schedule"), extra, ("q_deg", "contacts_separated", "other_contacts"),
                            ("q_deg", "active_contacts"), {"separated": list(self.prediction.separated())})


def json_summary(result: Any, omit: tuple[str, ...], extra: dict[str, Any], lists: tuple[str, ...],
                 prediction_lists: tuple[str, ...], prediction_extra: dict[str, Any] | None = None) -> dict[str, Any]:
    """JSON-ready summary of a climb result (planar or a robot card's: :mod:`dynamics.simulation.card_result`).

    Every field of the dataclass ``result`` but its recording, its prediction and ``omit``,
    in field order, then ``extra`` (its keys replace fields of the same name in place); the
    ``lists`` fields as lists; ``Ta_J``; and ``prediction``: the prediction's fields (its
    ``prediction_lists`` as lists) and ``prediction_extra``.
    """
    out = {f.name: getattr(result, f.name) for f in dataclasses.fields(result)
           if f.name not in ("recording", "prediction", *omit)}
    out.update(extra)
    for key in lists:
        out[key] = list(out[key])
    pred = dataclasses.asdict(result.prediction)
    for key in prediction_lists:
        pred[key] = list(pred[key])
    pred.update(prediction_extra or {})
    out["Ta_J"] = result.prediction.Ta_J
    out["prediction"] = pred
    return out
