"""What one simulated climb of a robot card measured, beside what the 3-D model predicts for it."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

from ..robot.terrain import Terrain
from .card_mjcf import CardScene
from .result import RunEvents, json_summary
from .schedule import ScheduleLog
from .stepper import Recording


@dataclasses.dataclass(frozen=True)
class CardPrediction:
    """The 3-D model's indicators for the simulated climb (:func:`dynamics.robot.indicators3d.evaluate3d`).

    Attributes
    ----------
    speed_m_s
        Forward speed of the base at impact in the simulation, m/s (the energies below
        are the model's at that speed: they scale with its square).
    T_J, Ta_J, Tc_J, Ta_com_J, Ta_ul_J, T_post_J
        Pre-impact, admissible, constrained, admissible-along-the-fall-line-at-COM,
        unlocked-admissible and post-impact kinetic energies with the wheel spins free
        (the coasting robot's), J.
    touching
        Wheels the slope meets first.
    active_contacts
        Contacts carrying an impulse (``<wheel>/slope``, ``<wheel>/ground``).
    """

    speed_m_s: float
    T_J: float
    Ta_J: float
    Tc_J: float
    Ta_com_J: float
    Ta_ul_J: float
    T_post_J: float
    touching: tuple[str, ...]
    active_contacts: tuple[str, ...]


@dataclasses.dataclass(frozen=True)
class _CardMeasures:
    """A card climb's own measurements: the first fields of :class:`CardClimbResult`, documented there."""

    robot: str
    terrain: Terrain
    joints_deg: dict[str, float]
    roles: dict[str, str]
    joint_model: str
    timestep_s: float
    slope_offset_m: float
    status: str
    T_before_J: float
    T_after_J: float
    E_after_J: float
    E_settled_J: float
    error: float
    prediction: CardPrediction
    slope_wheels: tuple[str, ...]
    height_gain_m: float
    U_g_J: float
    T_top_J: float


@dataclasses.dataclass(frozen=True)
class CardClimbResult(RunEvents, _CardMeasures):
    """One simulated coasting climb of a robot card.

    Attributes
    ----------
    robot
        The card's name.
    terrain
        The slope.
    joints_deg
        Given and settled joint values of the contact pose, degrees (m for prismatic joints).
    roles
        Role at impact of every locked and passive joint.
    joint_model, timestep_s
        ``rigid`` or ``servo``, and the timestep (s).
    slope_offset_m
        Offset ``d`` of the simulated slope plane ``n . x = d``, m.
    status
        ``ok``, or ``unfinished`` when the run ended (``protocol.max_time_s``) before its
        highest point.
    T_before_J, T_after_J
        Kinetic energy when the slope contact starts and when its compression ends, J.
    E_after_J
        ``T_after`` plus the potential energy gained during the compression, minus the
        servos' work in it: the energy the impact left, J.
    E_settled_J
        The same :data:`dynamics.simulation.climb.SETTLED_AFTER_S` later (after the soft
        contact's rebound), J.
    error
        ``E_after / T_a - 1``.
    prediction
        The 3-D model's indicators for the same robot and terrain.
    slope_wheels
        Wheels carrying a slope force at the end of compression.
    height_gain_m, U_g_J, T_top_J
        Rise of the centre of mass from the start to its highest point (m), ``m g dh``
        (J) and the kinetic energy there (J); at the end of the run for an impact-only run.
    other_contacts, energy_closure_J, t_impact_s, t_compression_end_s, t_top_s, duration_s, steps, wall_s
        What every climb records (:class:`dynamics.simulation.result.RunEvents`).
    scene
        The scene simulated (configuration, terrain, slope offset, joint model).
    recording
        The time series, when kept.
    schedule
        What a set-point schedule did (:class:`dynamics.simulation.schedule.ScheduleLog`),
        ``None`` when the servos held the contact pose's joints.
    """

    scene: CardScene
    recording: Recording | None = dataclasses.field(default=None, repr=False, compare=False)
    schedule: ScheduleLog | None = dataclasses.field(default=None, repr=False, compare=False)

    @property
    def Ta_J(self) -> float:
        """The 3-D model's T_a (free spins) for the same climb, J."""
        return self.prediction.Ta_J

    def summary(self) -> dict[str, Any]:
        """JSON-ready summary: every field but the recording, the terrain in degrees."""
        extra = {"angle_deg": math.degrees(self.terrain.angle_rad), "yaw_deg": math.degrees(self.terrain.yaw_rad),
                 "side": self.terrain.side, "model": "3-D"}
        if self.schedule is not None:  # a held climb's summary is as it was
            extra["schedule"] = self.schedule.summary()
        return json_summary(self, ("terrain", "scene", "schedule"), extra, ("slope_wheels", "other_contacts"),
                            ("touching", "active_contacts"))
