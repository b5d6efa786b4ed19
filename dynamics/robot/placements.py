"""Pinocchio's kinematics of a robot card at one configuration: computed once, read many times.

A check of one configuration (:func:`optim.feasibility.reference_constraints3d`) reads
dozens of frames, wheel axes and tyre points. Each :class:`dynamics.robot.reference3d.RobotReference`
method runs Pinocchio's forward kinematics again for the one quantity it returns, and the
Python around the call costs ten times Pinocchio's own microsecond. :class:`Placements`
runs Pinocchio once per configuration (the centre of mass, the joint Jacobians with their
forward kinematics, the frame placements, on scratch data of its own) and reads each frame
the first time it is asked for: the same algorithms on the same configuration, hence the
same numbers (to rounding) as the reference's methods, which stay the ones to call for
a single quantity.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from .card import Wheel
from .card_wheels import FLAT_TREAD_CAMBER

if TYPE_CHECKING:
    from .reference3d import RobotReference


class Placements:
    """Pinocchio's kinematics of ``ref``'s model at ``config`` (6 + n,), world frame, m.

    Made by :meth:`RobotReference.placements`, which owns the scratch ``data``: a newer
    one of the same thread reuses it, so an older one refuses further reads (``count``
    is its number among them).
    """

    def __init__(self, ref: RobotReference, config: np.ndarray, data: pin.Data, count: int) -> None:
        self.ref, self.config, self._data, self._count = ref, config, data, count
        q = ref.pinocchio_q(config)
        self._com = pin.centerOfMass(ref.model, data, q, False).copy()
        pin.computeJointJacobians(ref.model, data, q)
        pin.updateFramePlacements(ref.model, data)
        self._frames: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        self._axes: dict[str, np.ndarray] = {}

    def _live(self) -> pin.Data:
        if self.ref.placement_count() != self._count:
            raise RuntimeError("these placements' scratch data was reused by newer placements: read them first")
        return self._data

    def com(self) -> np.ndarray:
        """Centre of mass (3,), m."""
        return self._com.copy()

    def frame_pose(self, link: str) -> tuple[np.ndarray, np.ndarray]:
        """World rotation (3, 3) and origin (3,) of a link frame."""
        R, o = self._pose(link)
        return R.copy(), o.copy()

    def _pose(self, link: str) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`frame_pose`, the kept arrays themselves (not to be changed)."""
        if link not in self._frames:
            placement = self._live().oMf[self.ref.frame_id(link)]
            self._frames[link] = placement.rotation.copy(), placement.translation.copy()
        return self._frames[link]

    def points(self, placed: list[tuple[str, tuple[float, float, float]]]) -> np.ndarray:
        """World positions (k, 3), m, of points ``(link, position in the link frame, m)``."""
        if not placed:
            return np.zeros((0, 3))
        poses = [self._pose(link) for link, _ in placed]
        R = np.stack([pose[0] for pose in poses])
        o = np.stack([pose[1] for pose in poses])
        return o + np.einsum("kij,kj->ki", R, np.array([local for _, local in placed], dtype=float))

    def wheels(self) -> tuple[np.ndarray, np.ndarray]:
        """Every wheel's disc centre (:meth:`wheel_centre`) and spin axis (:meth:`wheel_axis`),
        card order, shapes (nw, 3) and (nw, 3)."""
        if "wheels" not in self._axes:
            wheels = self.ref.card.wheels
            self._axes["wheels"] = np.array([self.wheel_centre(w) for w in wheels])
            self._axes["wheel axes"] = np.array([self.wheel_axis(w) for w in wheels])
        return self._axes["wheels"], self._axes["wheel axes"]

    def tyre_points(self, normal: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """Every wheel's :meth:`wheel_point` at once, card order: points (nw, 3), m, and
        heights ``normal . point`` (nw,), m (the same formula on arrays)."""
        n = np.asarray(normal, dtype=float)
        c, a = self.wheels()
        radius, tyre, width = self.ref.wheel_arrays()
        s = a @ n
        n_plane = n[None, :] - s[:, None] * a
        flat = width / 2 - tyre
        point = (c - (radius - tyre)[:, None] * n_plane / np.linalg.norm(n_plane, axis=1)[:, None]
                 - (flat * np.tanh(s / FLAT_TREAD_CAMBER))[:, None] * a - tyre[:, None] * n[None, :])
        return point, point @ n

    def wheel_axis(self, wheel: Wheel) -> np.ndarray:
        """World spin axis (3,): the angular column of its spin joint in Pinocchio's joint
        Jacobians (world frame; that of the frame Jacobian, world-aligned)."""
        if wheel.name not in self._axes:
            self._axes[wheel.name] = self._live().J[3:, self.ref.spin_index(wheel)].copy()
        return self._axes[wheel.name].copy()

    def wheel_centre(self, wheel: Wheel) -> np.ndarray:
        """World position (3,) of a wheel's disc centre (:meth:`RobotReference.wheel_centre`)."""
        _, o = self.frame_pose(wheel.link)
        offset = self.ref.centre_offset[wheel.name]
        return o + offset * self.wheel_axis(wheel) if offset != 0.0 else o

    def wheel_point(self, wheel: Wheel, normal: ArrayLike) -> tuple[np.ndarray, float]:
        """``(point, height)`` of a wheel's tyre against a plane of unit ``normal``
        (:meth:`RobotReference.wheel_point`)."""
        return self.ref.tyre_point(wheel, self.wheel_centre(wheel), self.wheel_axis(wheel), normal)
