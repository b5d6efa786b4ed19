"""Later impacts of a climb, each predicted from the simulated state before it.

In a coasting climb the front wheels meet the slope first (the impact of
:func:`dynamics.indicators.evaluate`); if the robot keeps enough energy, its rear wheels
later reach the slope's foot while the front wheels roll on the slope. That is a second
impact: the rear wheel's slope contact is made (its normal velocity is stopped), the
contacts the robot then rests on (rear wheels on the ground, front wheels on the slope)
are unilateral. Its prediction is :func:`dynamics.instant_indicators.instant_indicators`
for the planar state the simulation has at the step before the rear wheels touch the
slope; the simulated energy after it is the energy at the end of the rear wheels'
compression (where they stop approaching the slope), corrected for the potential energy
gained and the actuators' work over it, as the first-impact validation compares. On two slopes in sequence the
front wheels, rolling on the first, meet the second in the same way (:func:`corner_impact`).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..instant_indicators import InstantIndicators, WheelContact, instant_indicators
from ..platform import Platform
from ..terrain_profile import Contact, normal_of, segment_distance
from . import events
from .climb import simulated_platform
from .energy import energy_book
from .parameters import SimulationParameters
from .result import ClimbResult
from .robot import SURFACES, WHEELS, SimRobot, build_robot
from .stepper import Recording


@dataclasses.dataclass(frozen=True)
class SecondImpactCheck:
    """The rear wheels' slope impact of one simulated climb, predicted and simulated.

    Attributes
    ----------
    t_s
        Time of the step before the rear wheels touch the slope, s.
    T_before_J
        Simulated kinetic energy at that step, J.
    T_after_J
        Simulated kinetic energy at the end of the rear wheels' compression, J.
    E_after_J
        ``T_after_J`` plus the potential energy gained since the step before impact, less the
        actuators' work over the same steps (the energy after impact the first-impact
        validation compares), J.
    prediction
        The impact model for that state (spins free: a coasting robot's).
    contacts
        Names of the contacts given to the model (``rear_slope`` new, the touching others).
    state
        The planar state ``(g, v)`` the model was given, shape (9,) each (m, rad; m/s, rad/s),
        and its wheel contacts: what another impact model of the same instant needs.
    """

    t_s: float
    T_before_J: float
    T_after_J: float
    E_after_J: float
    prediction: InstantIndicators
    contacts: tuple[str, ...]
    state: tuple[np.ndarray, np.ndarray, tuple[WheelContact, ...]] | None = None

    @property
    def error(self) -> float:
        """Relative error of the simulated energy after impact (gravity-corrected) against T_a."""
        return self.E_after_J / self.prediction.Ta - 1.0


def _check(robot: SimRobot, rec: Recording, k: int, end: int, prediction: InstantIndicators,
           contacts: list[WheelContact], state: tuple[np.ndarray, np.ndarray] | None = None) -> SecondImpactCheck:
    """The check of an impact at step ``k`` whose compression ends at step ``end``.

    The energy after it is booked as the first impact's (:func:`dynamics.simulation.climb`'s
    ``E_after_J``): the kinetic energy at the end of compression plus the potential energy
    gained since ``k``, less the actuators' (servos' and drive's) work over it. Servo joints
    work during a compression: left in, that work would count as energy the impact kept.
    """
    book = energy_book(robot, rec)
    work = book.drive + book.servo
    after = float(book.mechanical[end] - rec.potential[k] - (work[end] - work[k]))
    return SecondImpactCheck(float(rec.t[k]), float(rec.kinetic[k]), float(rec.kinetic[end]), after, prediction,
                             tuple(c.name for c in contacts),
                             None if state is None else (state[0], state[1], tuple(contacts)))


def planar_state(robot: SimRobot, qpos: np.ndarray, qvel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Planar coordinates and velocities (9,) of a MuJoCo state (the inverse of
    :meth:`SimRobot.qpos` and :meth:`SimRobot.qvel` for a symmetric planar state)."""
    w, y = float(qpos[3]), float(qpos[5])
    g = np.zeros(9)
    g[0], g[1], g[2] = qpos[0], qpos[2], 2.0 * math.atan2(-y, w)
    g[3:7] = robot.scene.q_rad  # rigid joints are welded at the scene's angles
    by_coord: dict[int, list[float]] = {}
    for slot in robot.slots:
        by_coord.setdefault(slot.coord, []).append(float(qpos[slot.qpos]))
    for coord, values in by_coord.items():
        g[coord] = float(np.mean(values))
    v, *_ = np.linalg.lstsq(robot.motion_map(), np.asarray(qvel, dtype=float), rcond=None)
    return g, v


def rear_slope_impact(platform: Platform, params: SimulationParameters, result: ClimbResult,
                      touch_gap_m: float = 1e-4) -> SecondImpactCheck | None:
    """The rear wheels' first slope impact of a coasting climb of the single slope; ``None`` if
    they never reach the slope. With servo joints the state read back holds the measured
    joint angles and rates (the servos' deflection and motion included).

    Parameters
    ----------
    platform, params
        The robot and parameters the climb was simulated with.
    result
        A climb kept with its recording (``keep_recording=True``).
    touch_gap_m
        A wheel within this distance of a surface at the step before impact counts as
        resting on it (its contact joins the model's unilateral contacts), m.
    """
    if result.recording is None or result.drive != "coast" or result.terrain is not None:
        raise ValueError("the second-impact check needs a coasting climb of the single slope kept with its recording")
    angle = math.radians(result.angle_deg)
    robot = build_robot(platform, params, result.scene())
    rec = result.recording
    landing = _rear_slope_landing(robot, rec, angle, result)
    if landing is None:
        return None
    k = landing.index
    g, v = planar_state(robot, rec.qpos[k], rec.qvel[k])
    contacts = _contacts(robot, rec, k, angle, result.slope_foot_x_m, touch_gap_m)
    prediction = instant_indicators(simulated_platform(platform, params, "coast"), g, v, contacts,
                                    spins_locked=False)
    end = landing.end_index
    return _check(robot, rec, k, end, prediction, contacts, (g, v))


def _radii(robot: SimRobot) -> np.ndarray:
    return np.array([robot.platform.parameters[f"{w.split('_')[0]}.wheel.radius_m"] for w in WHEELS])


def _rear_slope_landing(robot: SimRobot, rec: Recording, angle: float, result: ClimbResult) -> events.Landing | None:
    """The first slope touch of a rear wheel after the first impact's compression."""
    forces = events.normal_forces(robot, rec)
    gap = events.clearance(rec, angle, result.slope_foot_x_m, _radii(robot))
    start = int(round(result.t_compression_end_s / rec.dt)) + 1
    found = [x for x in events.landings(forces, gap, start) if x.wheel.startswith("rear") and x.surface == "slope"]
    return found[0] if found else None


def _contacts(robot: SimRobot, rec: Recording, k: int, angle: float, foot: float, touch_gap_m: float) -> list[WheelContact]:
    """The rear wheels' new slope contact and the contacts resting at step ``k``."""
    gap = events.clearance(rec.truncated(k + 1), angle, foot, _radii(robot))[k]
    normals = {"ground": normal_of(0.0), "slope": normal_of(angle)}
    contacts = [WheelContact("rear_slope", "rear", tuple(normals["slope"]), new=True)]
    for wheel in ("rear", "front"):
        for j, surface in enumerate(SURFACES):
            if wheel == "rear" and surface == "slope":
                continue
            rows = [i for i, w in enumerate(WHEELS) if w.startswith(wheel)]
            if float(np.min(gap[rows, j])) <= touch_gap_m:
                contacts.append(WheelContact(f"{wheel}_{surface}", wheel, tuple(normals[surface])))
    return contacts


def corner_impact(platform: Platform, params: SimulationParameters, result: ClimbResult,
                  touch_gap_m: float = 1e-4) -> SecondImpactCheck | None:
    """The front wheels meeting the second slope of a ``two-slopes`` climb (coasting, rigid
    joints, kept with its recording); ``None`` if they never reach it.

    The new contact is the front wheels' on the second slope; the unilateral ones are the
    contacts resting at the step before (front wheels on the first slope, rear wheels on
    the ground or the first slope).
    """
    terrain = result.terrain
    if (result.recording is None or result.drive != "coast" or result.joints != "rigid" or terrain is None
            or terrain.kind != "two-slopes"):
        raise ValueError("the corner check needs a coasting, rigid-jointed two-slopes climb kept with its recording")
    robot = build_robot(platform, params, result.scene())
    rec = result.recording
    radii = _radii(robot)
    surfaces = {"ground": (np.array([-1e3, 0.0]), np.array([terrain.pieces[0].x1_m, 0.0]))}
    for name, piece in (("slope", terrain.pieces[1]), ("second_slope", terrain.pieces[2])):
        start = np.array([piece.x0_m, piece.z0_m])
        end = (np.array([piece.x1_m, piece.z1_m]) if math.isfinite(piece.x1_m)
               else start + 100.0 * np.array([math.cos(piece.angle0_rad), math.sin(piece.angle0_rad)]))
        surfaces[name] = (start, end)
    gaps = {name: np.stack([segment_distance(rec.wheels[:, i][:, [0, 2]], *ends) - radii[i]
                            for i in range(len(WHEELS))], axis=1) for name, ends in surfaces.items()}
    front = [i for i, w in enumerate(WHEELS) if w.startswith("front")]
    touching = np.flatnonzero(gaps["second_slope"][:, front].min(axis=1) < 0.0)
    if not len(touching):
        return None
    k = int(touching[0])
    approach = gaps["second_slope"][k:, front].mean(axis=1)
    rising = np.flatnonzero(np.diff(approach) >= 0.0)
    end = k + int(rising[0]) if len(rising) else len(rec) - 1
    g, v = planar_state(robot, rec.qpos[k], rec.qvel[k])
    normals = {"ground": normal_of(0.0), "slope": normal_of(terrain.pieces[1].angle0_rad),
               "second_slope": normal_of(terrain.pieces[2].angle0_rad)}
    contacts = [WheelContact("front_second_slope", "front", tuple(normals["second_slope"]), new=True)]
    for wheel in ("rear", "front"):
        rows = [i for i, w in enumerate(WHEELS) if w.startswith(wheel)]
        for surface in ("ground", "slope"):
            if float(gaps[surface][k, rows].min()) <= touch_gap_m:
                contacts.append(WheelContact(f"{wheel}_{surface}", wheel, tuple(normals[surface])))
    prediction = instant_indicators(simulated_platform(platform, params, "coast"), g, v, contacts,
                                    spins_locked=False)
    return _check(robot, rec, k, end, prediction, contacts, (g, v))


def contact_impact(platform: Platform, params: SimulationParameters, result: ClimbResult, wheel: str,
                   contact: Contact, touch_gap_m: float = 1e-4) -> SecondImpactCheck | None:
    """The impact of ``wheel`` (``"rear"`` or ``"front"``) with a terrain profile's ``contact``
    (:meth:`dynamics.terrain_profile.TerrainProfile.next_contact`: a concave corner's later
    line, or a step's edge) after the first impact of a coasting climb kept with its
    recording; ``None`` if the wheel never touches it.

    The state is the first step the pair's nearer wheel is inside the contact's line (or
    within a radius of the edge); the new contact's normal is the line's, or from the edge to
    that wheel pair's centre then. The resting contacts are the profile's pieces either wheel
    pair is within ``touch_gap_m`` of (m), but the new contact's own.
    """
    from .schedule import terrain_of  # the schedule module imports this one lazily: no cycle at import

    if result.recording is None or result.drive != "coast":
        raise ValueError("the contact check needs a coasting climb kept with its recording")
    robot = build_robot(platform, params, result.scene())
    terrain, rec = terrain_of(robot, result.slope_foot_x_m), result.recording
    radius = float(_radii(robot)[[i for i, w in enumerate(WHEELS) if w.startswith(wheel)][0]])
    centres = {w: rec.wheels[:, [i for i, n in enumerate(WHEELS) if n.startswith(w)]][:, :, [0, 2]]
               for w in ("rear", "front")}
    point = np.asarray(contact.point_m, dtype=float)
    if contact.edge:
        gap = np.linalg.norm(centres[wheel] - point, axis=2).min(axis=1) - radius
    else:
        gap = ((centres[wheel] - point) @ np.asarray(contact.normal)).min(axis=1) - radius
    start = int(round(result.t_compression_end_s / rec.dt)) + 1
    touching = np.flatnonzero(gap[start:] < 0.0)
    if not len(touching):
        return None
    k = start + int(touching[0])
    rising = np.flatnonzero(np.diff(gap[k:]) >= 0.0)
    end = k + int(rising[0]) if len(rising) else len(rec) - 1
    centre = centres[wheel][k].mean(axis=0)
    normal = (centre - point) / float(np.linalg.norm(centre - point)) if contact.edge else np.asarray(contact.normal)
    contacts = [WheelContact(f"{wheel}_new", wheel, tuple(float(x) for x in normal), new=True)]
    for w in ("rear", "front"):
        for i, piece in enumerate(terrain.pieces):
            a = np.array([piece.x1_m - 100.0 if math.isinf(piece.x0_m) else piece.x0_m, piece.z0_m])
            b = (np.array([piece.x1_m, piece.z1_m]) if math.isfinite(piece.x1_m)
                 else a + 100.0 * np.array([math.cos(piece.angle0_rad), math.sin(piece.angle0_rad)]))
            d = segment_distance(centres[w][k], a, b)
            if w == wheel and _is_new(piece, contact, d, centres[w][k], point):
                continue
            if float(d.min()) - radius <= touch_gap_m:
                contacts.append(WheelContact(f"{w}_piece{i}", w, tuple(normal_of(piece.angle0_rad))))
    g, v = planar_state(robot, rec.qpos[k], rec.qvel[k])
    prediction = instant_indicators(simulated_platform(platform, params, "coast"), g, v, contacts, spins_locked=False)
    return _check(robot, rec, k, end, prediction, contacts, (g, v))


def _is_new(piece, contact: Contact, distance: np.ndarray, centres: np.ndarray, point: np.ndarray) -> bool:
    """Whether ``piece`` is the new contact's: the corner's later line (its normal), or a piece whose
    nearest point to the wheels is the edge."""
    if contact.edge:
        return bool(np.all(np.abs(distance - np.linalg.norm(centres - point, axis=1)) < 1e-6))
    return bool(np.allclose(normal_of(piece.angle0_rad), contact.normal, atol=1e-9))
