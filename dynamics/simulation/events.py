"""Events of a recorded climb: impact, end of compression, contacts that open, landings.

- *Impact*: the first step in which a front wheel carries a slope contact force.
- *End of compression*: the step of deepest mean penetration of the front wheels into
  the slope within :data:`COMPRESSION_WINDOW` contact time constants of impact, where
  their normal velocity into the slope is zero: the post-impact condition of the rigid
  impact model, reached here over a few milliseconds of soft contact. (With rigid
  joints this is the first maximum; with servo joints the wheels stop first and the
  body, held by yielding joints, presses them in deeper later: the deepest point is the
  end of the whole robot's compression.)
- *Contacts opened at impact*: ground contacts that carried load before impact and carry
  none at the end of compression (the impact model's inactive contacts, whose wheels
  leave the ground).
- *Second impacts*: a wheel contact that opens after the end of compression, lifts the
  wheel at least :data:`MIN_LIFT_M` off its surface, and closes again (a landing); and
  the first contact of a rear wheel with the slope. The energy each loses is the work
  done against the constraint forces over its own compression (until the wheel stops
  approaching the surface).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..terrain_profile import TerrainProfile
from .mjcf import other_geoms
from .robot import SURFACES, WHEELS, SimRobot
from .stepper import Recording

#: A contact force below this counts as zero, N.
FORCE_ZERO_N = 1e-6
#: A wheel must rise at least this far off a surface for its return to count as a landing, m.
MIN_LIFT_M = 5e-4
#: The end of compression is sought within this many contact time constants after impact.
COMPRESSION_WINDOW = 10
#: Window after impact in which a wheel's lift off the ground is measured, s.
LIFT_WINDOW_S = 0.05


@dataclasses.dataclass(frozen=True)
class Landing:
    """A wheel that left a surface after impact and came down on it again.

    Attributes
    ----------
    wheel, surface
        Which wheel (:data:`WHEELS`) and surface (``ground`` or ``slope``).
    index, end_index
        Steps at which the landing starts and its compression ends.
    """

    wheel: str
    surface: str
    index: int
    end_index: int


def normal_forces(robot: SimRobot, rec: Recording) -> np.ndarray:
    """Normal contact force of each wheel on each surface, N, shape (n, 4, 2)."""
    angle = robot.scene.angle_rad
    normals = np.array([[0.0, 0.0, 1.0], [-math.sin(angle), 0.0, math.cos(angle)]])
    return np.abs(np.einsum("nwsk,sk->nws", rec.sensordata[:, robot.force_index], normals))


def other_contacts(robot: SimRobot, rec: Recording, start: int = 0) -> tuple[str, ...]:
    """``geom_surface`` names of robot geoms other than wheels that touched the terrain from ``start`` on."""
    touched = rec.sensordata[start:, robot.touch_index].max(axis=0, initial=0.0) > 0.0
    return tuple(f"{g}_{s}" for i, g in enumerate(other_geoms()) for j, s in enumerate(SURFACES) if touched[i, j])


def impact_index(forces: np.ndarray) -> int | None:
    """First step with a slope contact force on a front wheel, or ``None``."""
    front = [i for i, w in enumerate(WHEELS) if w.startswith("front")]
    touching = np.flatnonzero(forces[:, front, SURFACES.index("slope")].max(axis=1) > FORCE_ZERO_N)
    return int(touching[0]) if len(touching) else None


def slope_penetration(rec: Recording, angle_rad: float, foot_x_m: float, radius_m: float) -> np.ndarray:
    """Mean penetration of the front wheels into the slope plane, m, shape (n,)."""
    front = [i for i, w in enumerate(WHEELS) if w.startswith("front")]
    centres = rec.wheels[:, front, :].mean(axis=1)
    normal = np.array([-math.sin(angle_rad), math.cos(angle_rad)])
    return radius_m - (centres[:, [0, 2]] - np.array([foot_x_m, 0.0])) @ normal


def profile_penetration(rec: Recording, profile: TerrainProfile, radius_m: float) -> np.ndarray:
    """Mean penetration of the front wheels into a terrain profile above the ground, m,
    shape (n,): the wheel radius less the distance of the centre to the nearest point of
    the terrain (an edge, a face or a chord), as :func:`slope_penetration` is for a plane."""
    front = [i for i, w in enumerate(WHEELS) if w.startswith("front")]
    depth = [radius_m - profile.distance_above_ground(rec.wheels[:, i][:, [0, 2]]) for i in front]
    return np.mean(depth, axis=0)


def compression_end_index(penetration: np.ndarray, start: int, window_steps: int) -> int:
    """Step of deepest penetration within ``window_steps`` from ``start``."""
    return start + int(np.argmax(penetration[start : start + max(window_steps, 1) + 1]))


def opened_at_impact(forces: np.ndarray, impact: int, compression_end: int) -> tuple[str, ...]:
    """``wheel_surface`` names of ground contacts loaded before impact and open at the end of compression."""
    ground = SURFACES.index("ground")
    before = forces[max(impact - 1, 0), :, ground]
    after = forces[compression_end, :, ground]
    return tuple(f"{w}_ground" for i, w in enumerate(WHEELS) if before[i] > FORCE_ZERO_N and after[i] <= FORCE_ZERO_N)


def zero_velocity_fraction(penetration: np.ndarray, compression_end: int) -> float:
    """Fraction of step ``compression_end`` after which the front wheels stop approaching the slope.

    MuJoCo's Euler step is semi-implicit (positions move with the new velocity), so the
    normal velocity into the slope is ``(p[k] - p[k-1]) / dt`` at row ``k``: at least zero
    at the deepest row and at most zero one row later. The force of the deepest row turns
    it over; held over the step, it changes the velocity linearly, and the velocity is
    zero at the returned fraction of that step, in [0, 1].
    """
    k = compression_end
    if k < 1 or k + 1 >= len(penetration):
        return 1.0
    before, after = penetration[k] - penetration[k - 1], penetration[k + 1] - penetration[k]
    if before - after <= 0.0:
        return 1.0
    return float(min(1.0, max(0.0, before / (before - after))))


def impulses(forces: np.ndarray, impact: int, compression_end: int, dt: float, fraction: float) -> dict[str, float]:
    """Contact impulse of each wheel over the compression, N s, by ``wheel_surface``.

    The impulse of the steps from ``impact`` to the deepest row, plus ``fraction`` of that
    row's (:func:`zero_velocity_fraction`): the impulse that brings the front wheels'
    normal velocity into the slope to zero, as the rigid model's does. (All of the deepest
    row's step overshoots into the rebound: with a 2 ms contact resolved in 3 steps it
    added 5-9 % to the slope impulse.) The static load carried before impact is taken off
    (the rigid model's impulse is the impulsive part only), so a contact that unloads has
    a negative impulse.
    """
    static = forces[max(impact - 1, 0)]
    window = forces[impact:compression_end] - static
    total = dt * (window.sum(axis=0) + fraction * (forces[compression_end] - static))
    return {f"{w}_{s}": float(total[i, j]) for i, w in enumerate(WHEELS) for j, s in enumerate(SURFACES)}


def clearance(rec: Recording, angle_rad: float, foot_x_m: float, radii_m: np.ndarray) -> np.ndarray:
    """Distance of each wheel's rim from each surface plane, m, shape (n, 4, 2)."""
    xz = rec.wheels[:, :, [0, 2]]
    ground = xz[:, :, 1]
    slope = (xz - np.array([foot_x_m, 0.0])) @ np.array([-math.sin(angle_rad), math.cos(angle_rad)])
    return np.stack([ground, slope], axis=2) - radii_m[None, :, None]


def profile_clearance(rec: Recording, profile: TerrainProfile, radii_m: np.ndarray) -> np.ndarray:
    """:func:`clearance` on a terrain profile: each wheel's rim from the ground plane and
    from the terrain above it (its nearest point), m, shape (n, 4, 2)."""
    ground = rec.wheels[:, :, 2]
    terrain = np.stack([profile.distance_above_ground(rec.wheels[:, i][:, [0, 2]]) for i in range(len(WHEELS))],
                       axis=1)
    return np.stack([ground, terrain], axis=2) - radii_m[None, :, None]


def landings(forces: np.ndarray, gap: np.ndarray, start: int) -> list[Landing]:
    """Second impacts after ``start`` (see the module docstring); ``gap`` from :func:`clearance`."""
    found = []
    for i, wheel in enumerate(WHEELS):
        for j, surface in enumerate(SURFACES):
            on = forces[start:, i, j] > FORCE_ZERO_N
            changes = np.flatnonzero(np.diff(on.astype(int))) + 1
            for a, b in zip(changes[:-1], changes[1:]):
                if not on[a] and on[b] and gap[start + a : start + b, i, j].max() >= MIN_LIFT_M:
                    found.append(_landing(wheel, surface, start + int(b), gap[:, i, j]))
            first_touch = (wheel.startswith("rear") and surface == "slope" and len(changes) and on[changes[0]]
                           and not on[0])
            if first_touch:
                found.append(_landing(wheel, surface, start + int(changes[0]), gap[:, i, j]))
    return sorted(found, key=lambda landing: landing.index)


def _landing(wheel: str, surface: str, k: int, gap: np.ndarray) -> Landing:
    """The landing at step ``k``, ending where the wheel stops approaching the surface."""
    rising = np.flatnonzero(np.diff(gap[k:]) >= 0.0)
    return Landing(wheel, surface, k, k + int(rising[0]) if len(rising) else len(gap) - 1)


def lift_m(rec: Recording, impact: int) -> dict[str, float]:
    """Largest rise of each rear wheel centre above its height at impact within :data:`LIFT_WINDOW_S`, m."""
    end = min(len(rec), impact + int(round(LIFT_WINDOW_S / rec.dt)) + 1)
    rise = rec.wheels[impact:end, :, 2].max(axis=0) - rec.wheels[impact, :, 2]
    return {w: float(rise[i]) for i, w in enumerate(WHEELS) if w.startswith("rear")}
