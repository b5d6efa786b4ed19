"""The signals of a simulated climb that the thesis's experiments measured (5.3-5.4).

The physical robot was filmed from the side at 5000 fps (its wheel centres and three
points of its main body tracked) and logged its drive currents and encoder speeds; the
simulation has the true values of the same quantities. :class:`ClimbSignals` holds them
as the planar side view sees them (x forward, z up, angles counter-clockwise), with what
the thesis's analysis needed to turn them into energies: the total mass, the robot's
pitch inertia about its centre of mass and the centre of mass in the body frame, both in
the configuration at rest (the thesis took them from its model of that configuration).
:mod:`dynamics.simulation.noise` measures them as the thesis did.

The signals are stored as one ``.npz`` file per climb (:meth:`ClimbSignals.save`), so a
study can draw measurement noise many times without simulating again.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import mujoco
import numpy as np

from .energy import energy_book
from .result import ClimbResult
from .robot import SimRobot


@dataclasses.dataclass(frozen=True)
class ClimbSignals:
    """True signals of one simulated climb, one row per simulation step.

    Attributes
    ----------
    t
        Time, s, shape (n,).
    body_pose
        Main body origin x, z (m) and pitch (rad, counter-clockwise), shape (n, 3).
    com
        Robot centre of mass x, z, m, shape (n, 2).
    wheels
        Wheel centres x, z in :data:`dynamics.simulation.robot.WHEELS` order (rear left, rear right, front left, front right), m, shape (n, 4, 2).
    wheel_torque, wheel_rate
        Drive torque (N m) and wheel joint rate (rad/s) of each wheel, shape (n, 4).
    kinetic, potential
        Kinetic energy and potential energy gained since the start, J, shape (n,).
    work_drive, work_servo
        Work done so far by the wheel drives and the suspension servos, J, shape (n,).
    body_points
        Three tracked points of the main body in the body frame, x, z, m, shape (3, 2).
    com_in_body
        Centre of mass in the body frame at rest, x, z, m, shape (2,).
    mass_kg, pitch_inertia_kg_m2
        Total mass, kg, and pitch inertia about the centre of mass at rest, kg m^2.
    t_impact_s
        True instant of the front wheels' first contact with the slope, s.
    """

    t: np.ndarray
    body_pose: np.ndarray
    com: np.ndarray
    wheels: np.ndarray
    wheel_torque: np.ndarray
    wheel_rate: np.ndarray
    kinetic: np.ndarray
    potential: np.ndarray
    work_drive: np.ndarray
    work_servo: np.ndarray
    body_points: np.ndarray
    com_in_body: np.ndarray
    mass_kg: float
    pitch_inertia_kg_m2: float
    t_impact_s: float

    def save(self, path: str | Path) -> None:
        """Write the signals to ``path`` (``.npz``, compressed)."""
        with open(path, "wb") as handle:
            np.savez_compressed(handle, **{f.name: np.asarray(getattr(self, f.name))
                                           for f in dataclasses.fields(self)})

    @classmethod
    def load(cls, path: str | Path) -> "ClimbSignals":
        """Read signals written by :meth:`save`."""
        with np.load(path) as data:
            values = {f.name: data[f.name] for f in dataclasses.fields(cls)}
        for name in ("mass_kg", "pitch_inertia_kg_m2", "t_impact_s"):
            values[name] = float(values[name])
        return cls(**values)


def rotate(pitch: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Body-frame points ``(..., k, 2)`` turned by ``pitch`` (rad, shape (...)) in the x-z plane."""
    c, s = np.cos(pitch)[..., None], np.sin(pitch)[..., None]
    x, z = points[..., 0], points[..., 1]
    return np.stack([c * x - s * z, s * x + c * z], axis=-1)


def body_pose(qpos: np.ndarray) -> np.ndarray:
    """Body x, z and pitch of MuJoCo configurations ``qpos`` (n, nq); shape (n, 3).

    The free joint's quaternion turns the body by ``pitch`` about -y
    (:meth:`dynamics.simulation.robot.SimRobot.qpos`)."""
    pitch = -2.0 * np.arctan2(qpos[:, 5], qpos[:, 3])
    return np.column_stack([qpos[:, 0], qpos[:, 2], pitch])


def tracked_body_points(robot: SimRobot) -> np.ndarray:
    """Three points of the body outline a camera tracks: rear top, front top, bottom centre; (3, 2), m."""
    outline = robot.platform.outline_m
    lo, hi = outline.min(axis=0), outline.max(axis=0)
    return np.array([[lo[0], hi[1]], [hi[0], hi[1]], [0.5 * (lo[0] + hi[0]), lo[1]]])


def pitch_inertia(model: mujoco.MjModel, qpos: np.ndarray) -> tuple[float, np.ndarray]:
    """The pitch inertia (kg m^2) about the centre of mass, and the centre of mass x, z (m), at ``qpos``."""
    data = mujoco.MjData(model)
    data.qpos[:] = qpos
    mujoco.mj_forward(model, data)
    mass = model.body_mass[1:]
    centre = (mass[:, None] * data.xipos[1:]).sum(axis=0) / mass.sum()
    rot = data.ximat[1:].reshape(-1, 3, 3)
    # The y-y element of R diag(I) R^T, plus the parallel-axis term in the x-z plane.
    own = np.einsum("bj,bj->b", rot[:, 1, :] ** 2, model.body_inertia[1:])
    offset = data.xipos[1:] - centre
    return float(np.sum(own + mass * (offset[:, 0] ** 2 + offset[:, 2] ** 2))), centre[[0, 2]]


def climb_signals(robot: SimRobot, result: ClimbResult) -> ClimbSignals:
    """The signals of ``result`` (simulated with its recording kept) on ``robot``."""
    rec = result.recording
    if rec is None:
        raise ValueError("the climb was simulated without keeping its recording")
    book = energy_book(robot, rec)
    pose = body_pose(rec.qpos)
    inertia, centre = pitch_inertia(robot.model, rec.qpos[0])
    com_in_body = rotate(-pose[0, 2], (centre - pose[0, :2])[None, :])[0]
    return ClimbSignals(
        t=rec.t.copy(), body_pose=pose, com=rec.com[:, [0, 2]].copy(), wheels=rec.wheels[:, :, [0, 2]].copy(),
        wheel_torque=rec.f_actuator[:, robot.wheel_dofs].copy(), wheel_rate=rec.qvel[:, robot.wheel_dofs].copy(),
        kinetic=rec.kinetic.copy(), potential=rec.potential - rec.potential[0], work_drive=book.drive.copy(),
        work_servo=book.servo.copy(), body_points=tracked_body_points(robot), com_in_body=com_in_body,
        mass_kg=float(robot.model.body_mass.sum()), pitch_inertia_kg_m2=inertia, t_impact_s=result.t_impact_s)
