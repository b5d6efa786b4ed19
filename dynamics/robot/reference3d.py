"""Pinocchio reference of a robot card: the independent numeric twin of the symbolic 3-D model.

Pinocchio builds the card's URDF (its design-parameter targets written with the given
values) on a free-flyer base and evaluates, with its own algorithms (CRBA, frame
Jacobians, centre of mass), what :mod:`dynamics.robot.model3d` writes symbolically. It
verifies the symbolic model, the resting pose and the optima of the 3-D NLPs.

Coordinates map as follows (:mod:`dynamics.robot.tree` for ours): the free flyer takes the
base position and the quaternion of ``Rz(yaw) Ry(pitch) Rx(roll)``; every movable joint
its angle ``ratio * q[index]`` (continuous joints as cosine and sine). Velocities map by
``v_pin = S v``: Pinocchio's free-flyer velocity is in base axes, so its linear and
angular parts are ``R^T (vx, vy, vz)`` and ``R^T (wx, wy, wz)``; each joint rate is
``ratio * qdot[index]``. Hence ``M = S^T M_pin S`` and a point Jacobian ``J = J_pin S``.
"""

from __future__ import annotations

import functools
import math
import threading
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from ..keyed import Keyed
from ..thread_data import ThreadData
from .card import RobotCard, Wheel
from .card_wheels import FLAT_TREAD_CAMBER
from .tree import layout, numbers
from .collision_shapes import without_geometry
from .urdf_reader import urdf_with_numbers

if TYPE_CHECKING:
    from .placements import Placements


def rpy_rotation(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """``Rz(yaw) Ry(pitch) Rx(roll)``, (3, 3)."""
    return pin.rpy.rpyToMatrix(roll, pitch, yaw)


def _skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


class RobotReference(ThreadData):
    """Pinocchio model of a card at design parameter values ``p``.

    Every method runs Pinocchio on :attr:`data` (scratch space, one per thread, so that a
    shared instance is safe in threads) at the configuration given.

    Parameters
    ----------
    card
        The robot.
    p
        Design parameter values, shape (n_p,); ``None`` for the card's own.
    """

    def __init__(self, card: RobotCard, p: ArrayLike | None = None) -> None:
        self.card = card
        self.layout = layout(card)
        p = card.parameter_vector() if p is None else np.asarray(p, dtype=float)
        values = numbers(card, p)
        changes = {a: float(values[a]) for par in card.parameters for a, _ in par.targets
                   if not a.startswith("wheel.")}
        text = urdf_with_numbers(card.urdf, changes) if changes else card.urdf.text
        self.model: pin.Model = pin.buildModelFromXML(without_geometry(text), pin.JointModelFreeFlyer())
        self._local = threading.local()
        self._frame_ids: dict[str, int] = {}
        self.radius = {w.name: float(values[f"wheel.{w.name}.radius"]) for w in card.wheels}
        self.tyre = {w.name: float(values[f"wheel.{w.name}.tyre_radius"]) for w in card.wheels}
        self.width = {w.name: float(values[f"wheel.{w.name}.width"]) for w in card.wheels}
        self.centre_offset = {w.name: float(values[f"wheel.{w.name}.centre_offset"]) for w in card.wheels}
        self._joints = []
        for name, (index, ratio) in self.layout.joint_coordinate.items():
            joint = self.model.joints[self.model.getJointId(name)]
            self._joints.append((joint.idx_q, joint.nq, joint.idx_v, index, ratio))

    def configuration(self, config: ArrayLike) -> np.ndarray:
        """Pinocchio ``q`` of our configuration (6 + n,)."""
        config = np.asarray(config, dtype=float)
        # A check of one configuration asks for it dozens of times (every frame, wheel and
        # point): the last one is kept, per thread (building it costs 20-40 us in Python).
        key, local = config.tobytes(), self._local
        if getattr(local, "config_key", None) != key:
            local.config_key, local.q = key, self.pinocchio_q(config)
        return local.q.copy()

    def pinocchio_q(self, config: np.ndarray) -> np.ndarray:
        """Pinocchio ``q`` of our configuration ``config`` (6 + n,), built anew (:meth:`configuration`
        keeps the last one): the base position (m), its roll-pitch-yaw as a quaternion (x, y, z, w),
        then each joint's angle (rad, its coupling ratio applied; ``cos, sin`` for a continuous joint)."""
        q = pin.neutral(self.model)
        R = rpy_rotation(*config[3:6])
        q[0:3] = config[0:3]
        q[3:7] = pin.Quaternion(R).coeffs()
        for idx_q, nq, _, index, ratio in self._joints:
            angle = ratio * config[6 + index]
            q[idx_q : idx_q + nq] = [math.cos(angle), math.sin(angle)] if nq == 2 else [angle]
        return q

    def velocity_map(self, config: ArrayLike) -> np.ndarray:
        """``S`` (nv_pin, nv): Pinocchio velocities of our generalized velocities."""
        config = np.asarray(config, dtype=float)
        key, local = config.tobytes(), self._local
        if getattr(local, "map_key", None) != key:  # kept as the configuration is
            local.map_key, local.map = key, self._velocity_map(config)
        return local.map.copy()

    def _velocity_map(self, config: np.ndarray) -> np.ndarray:
        RT = rpy_rotation(*config[3:6]).T
        S = np.zeros((self.model.nv, self.layout.nv))
        S[0:3, 0:3] = RT
        S[3:6, 3:6] = RT
        for _, _, idx_v, index, ratio in self._joints:
            S[idx_v, 6 + index] += ratio
        return S

    def mass_matrix(self, config: ArrayLike) -> np.ndarray:
        """``S^T M_pin S``, (nv, nv), from Pinocchio's CRBA."""
        M = pin.crba(self.model, self.data, self.configuration(config))
        M = np.triu(M) + np.triu(M, 1).T
        S = self.velocity_map(config)
        out = S.T @ M @ S
        return 0.5 * (out + out.T)

    def com(self, config: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """Centre of mass (3,) and its Jacobian (3, nv)."""
        q = self.configuration(config)
        c = pin.centerOfMass(self.model, self.data, q, False).copy()
        J = pin.jacobianCenterOfMass(self.model, self.data, q, False)
        return c, J @ self.velocity_map(config)

    def frame_pose(self, config: ArrayLike, link: str) -> tuple[np.ndarray, np.ndarray]:
        """World rotation (3, 3) and origin (3,) of a link frame."""
        q = self.configuration(config)
        pin.framesForwardKinematics(self.model, self.data, q)
        placement = self.data.oMf[self.model.getFrameId(link, pin.FrameType.BODY)]
        return placement.rotation.copy(), placement.translation.copy()

    def point_jacobian(self, config: ArrayLike, link: str, point: ArrayLike) -> np.ndarray:
        """Jacobian (3, nv) of the velocity of ``link``'s material point at world ``point``."""
        q = self.configuration(config)
        frame = self.model.getFrameId(link, pin.FrameType.BODY)
        J = pin.computeFrameJacobian(self.model, self.data, q, frame, pin.LOCAL_WORLD_ALIGNED)
        origin = self.data.oMf[frame].translation
        J_point = J[:3] - _skew(np.asarray(point, dtype=float) - origin) @ J[3:]
        return J_point @ self.velocity_map(config)

    def wheel_axis(self, config: ArrayLike, wheel: Wheel) -> np.ndarray:
        """World spin axis (3,) of a wheel: the angular column of its spin joint in Pinocchio's Jacobian."""
        q = self.configuration(config)
        frame = self.model.getFrameId(wheel.link, pin.FrameType.BODY)
        J = pin.computeFrameJacobian(self.model, self.data, q, frame, pin.LOCAL_WORLD_ALIGNED)
        return J[3:, self.model.joints[self.model.getJointId(wheel.joint)].idx_v].copy()

    def wheel_centre(self, config: ArrayLike, wheel: Wheel) -> np.ndarray:
        """World position (3,) of a wheel's disc centre: its link frame's origin moved along the
        spin axis of Pinocchio's Jacobian (not the card's axis in the link frame)."""
        _, o = self.frame_pose(config, wheel.link)
        offset = self.centre_offset[wheel.name]
        return o + offset * self.wheel_axis(config, wheel) if offset != 0.0 else o

    def wheel_contact(self, config: ArrayLike, wheel: Wheel, normal: ArrayLike) -> tuple[np.ndarray, float, np.ndarray]:
        """``(point, height, row)`` of a wheel's tyre against a plane of unit ``normal`` (see :mod:`model3d`)."""
        point, height = self.wheel_point(config, wheel, normal)
        return point, height, np.asarray(normal, dtype=float) @ self.point_jacobian(config, wheel.link, point)

    def wheel_point(self, config: ArrayLike, wheel: Wheel, normal: ArrayLike) -> tuple[np.ndarray, float]:
        """``(point, height)`` of :meth:`wheel_contact` without its Jacobian row (a third of its cost)."""
        return self.tyre_point(wheel, self.wheel_centre(config, wheel), self.wheel_axis(config, wheel), normal)

    def tyre_point(self, wheel: Wheel, centre: np.ndarray, axis: np.ndarray, normal: ArrayLike
                   ) -> tuple[np.ndarray, float]:
        """``(point, height)`` of a wheel's tyre lowest along ``normal`` (unit, (3,)) for its disc
        ``centre`` (m, (3,)) and spin ``axis`` (unit, (3,)), world frame."""
        n = np.asarray(normal, dtype=float)
        c, a = centre, axis
        s = float(n @ a)
        n_plane = n - s * a
        r, rho = self.radius[wheel.name], self.tyre[wheel.name]
        flat = self.width[wheel.name] / 2 - rho
        point = (c - (r - rho) * n_plane / np.linalg.norm(n_plane) - flat * math.tanh(s / FLAT_TREAD_CAMBER) * a
                 - rho * n)
        return point, float(n @ point)

    def placements(self, config: ArrayLike) -> Placements:
        """Pinocchio's kinematics at ``config`` computed once, its frames read as asked for
        (:class:`Placements`; the previous one of this thread is then no longer readable)."""
        from .placements import Placements

        local = self._local
        if getattr(local, "placement_data", None) is None:
            local.placement_data, local.placement_count = self.model.createData(), 0
        local.placement_count += 1
        return Placements(self, np.array(config, dtype=float), local.placement_data, local.placement_count)

    def wheel_arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Every wheel's radius, tyre radius and width, m, card order, shape (nw,) each."""
        wheels = self.card.wheels
        return (np.array([self.radius[w.name] for w in wheels]), np.array([self.tyre[w.name] for w in wheels]),
                np.array([self.width[w.name] for w in wheels]))

    def frame_id(self, link: str) -> int:
        """Pinocchio's index of ``link``'s body frame."""
        if link not in self._frame_ids:
            self._frame_ids[link] = self.model.getFrameId(link, pin.FrameType.BODY)
        return self._frame_ids[link]

    def spin_index(self, wheel: Wheel) -> int:
        """Pinocchio's velocity index of a wheel's spin joint."""
        return self.model.joints[self.model.getJointId(wheel.joint)].idx_v

    def placement_count(self) -> int:
        """How many :meth:`placements` this thread has made (the newest is the readable one)."""
        return getattr(self._local, "placement_count", 0)

    def total_mass(self) -> float:
        """Mass of the robot, kg."""
        return float(pin.computeTotalMass(self.model))


@functools.lru_cache(maxsize=8)
def _cached(keyed: Keyed[tuple[RobotCard, np.ndarray]]) -> RobotReference:
    return RobotReference(*keyed.value)


def reference3d_for(card: RobotCard, p: ArrayLike | None = None) -> RobotReference:
    """The reference of a card with parameters ``p`` (default the card's own), built once
    per distinct pair (the 8 most recent; building parses the URDF, about 4 ms). The
    returned instance is shared: its ``data`` is scratch space."""
    values = np.ascontiguousarray(card.parameter_vector() if p is None else p, dtype=float)
    key = (card.model_key(), values.tobytes())
    return _cached(Keyed((card, values), key))
