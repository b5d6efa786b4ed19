"""Pinocchio reference model of the platform: the independent numeric twin of the CasADi model.

Pinocchio builds the 3-D robot of the URDF export (:mod:`dynamics.urdf`) on a free-flyer
base; restricted to left/right-symmetric planar motion it reproduces the planar model of
:mod:`dynamics.model` through code that shares none of that model's kinematics. It
verifies numeric results of the symbolic model: contact pose, world points, mass matrix
and contact rows.

Planar coordinates are those of :mod:`dynamics.model`::

    g = [x, z, pitch, RE, RS, FS, FE, spin_rear, spin_front]

A pose ``g`` maps to the Pinocchio configuration ``q``: the free flyer sits at
``(x, 0, z)`` turned by ``pitch`` about -y (counter-clockwise in the x-z side view), and
left and right limb joints both take the planar joint angle. Symmetric planar motion is
the map ``S`` (nv x 9) from planar velocities to Pinocchio velocities: the free flyer's
linear and angular velocities are expressed in the base frame, so they are
``R^T (xdot, 0, zdot)`` and ``R^T (0, -pitchdot, 0)``; left and right joints both take
the planar joint rate. Planar quantities are the x and z components of world quantities
of the left limbs (the right limbs mirror them).
"""

from __future__ import annotations

import functools
import math
import threading

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from .errors import PoseError
from .keyed import Keyed
from .planar_slots import N_COORDS, PLANAR_SIDE, JointSlot, PlanarMap, planar_coordinates
from .platform import JOINTS, LIMBS, Platform
from .reference_model import platform_model
from .thread_data import ThreadData

#: World x and z rows of a 3-D position or linear Jacobian.
_XZ = [0, 2]
_CACHE_SIZE = 8


class PinocchioReference(ThreadData):
    """Pinocchio model of a platform's URDF export, evaluated at planar coordinates.

    Every method runs Pinocchio's algorithms on :attr:`data`, which is scratch space:
    its content after a call belongs to that call's configuration. Each thread has its
    own (the instance is shared, :func:`reference_for`; threads of a sweep verify at once).

    Parameters
    ----------
    platform
        The platform to model.
    model
        Its Pinocchio model, by default :func:`dynamics.reference_model.platform_model`'s
        (equal to the one parsed from the platform's URDF, without the parse).

    Attributes
    ----------
    model, data
        Pinocchio model (free flyer, 8 revolute and 4 continuous joints) and its data.
    radii_m
        Rear and front wheel radii, m.
    outline_m
        Body outline corners in the body frame, shape (k, 2), m (x, z).
    planar
        The map between planar coordinates and the model's (:class:`dynamics.planar_slots.PlanarMap`).
    slots
        Every limb joint with its place in q, v and g.
    """

    def __init__(self, platform: Platform, model: pin.Model | None = None) -> None:
        self.model: pin.Model = platform_model(platform) if model is None else model
        self._local = threading.local()
        self.radii_m: tuple[float, float] = (
            platform.parameters["rear.wheel.radius_m"],
            platform.parameters["front.wheel.radius_m"],
        )
        self.outline_m: np.ndarray = np.array(platform.outline_m, dtype=float).reshape(-1, 2)
        self.planar = PlanarMap(self.model)
        self.slots: tuple[JointSlot, ...] = self.planar.slots
        self._joint_id: dict[str, int] = {
            f"{limb}_{kind}": self.model.getJointId(f"{limb}_{PLANAR_SIDE}_{kind}")
            for limb in LIMBS
            for kind in ("shoulder", "elbow", "wheel")
        }

    @functools.cached_property
    def _wheel_frames(self) -> dict[str, int]:
        """Pinocchio frame of each limb's planar-side wheel."""
        return {limb: self.model.getFrameId(f"{limb}_{PLANAR_SIDE}_wheel_link", pin.FrameType.BODY) for limb in LIMBS}

    @functools.cached_property
    def _outline_body(self) -> np.ndarray:
        """Body outline corners' (x, z) in body coordinates, shape (k, 2), m."""
        out = np.array(self.outline_m, dtype=float).reshape(-1, 2)
        out.flags.writeable = False
        return out

    def configuration(self, g: ArrayLike) -> np.ndarray:
        """Pinocchio configuration (nq,) of the symmetric planar pose ``g`` (9,)
        (:meth:`dynamics.planar_slots.PlanarMap.configuration`)."""
        return self.planar.configuration(g)

    def symmetric_motion(self, pitch: float) -> np.ndarray:
        """Map S (nv, 9) from planar velocities to Pinocchio velocities at pitch ``pitch``, rad
        (:meth:`dynamics.planar_slots.PlanarMap.symmetric_motion`)."""
        return self.planar.symmetric_motion(pitch)

    @functools.cached_property
    def _lower_triangle(self) -> tuple[np.ndarray, np.ndarray]:
        """Indices below the diagonal of an (nv, nv) matrix."""
        return np.tril_indices(self.model.nv, -1)

    def mass_matrix(self, g: ArrayLike) -> np.ndarray:
        """Planar generalized mass matrix ``S^T M S``, shape (9, 9), kg and kg m^2 blocks.

        Parameters
        ----------
        g
            Planar coordinates, shape (9,).
        """
        g = planar_coordinates(g)
        M = pin.crba(self.model, self.data, self.configuration(g))
        # Some Pinocchio versions fill only the upper triangle.
        M = np.triu(M) + np.triu(M, 1).T
        S = self.symmetric_motion(g[2])
        planar = S.T @ M @ S
        # The product is symmetric up to rounding; return it exactly symmetric.
        return 0.5 * (planar + planar.T)

    def wheel_jacobians(self, g: ArrayLike) -> dict[str, np.ndarray]:
        """Planar Jacobians of the left wheel centres, by limb (``"rear"``, ``"front"``).

        Parameters
        ----------
        g
            Planar coordinates, shape (9,).

        Returns
        -------
        dict[str, np.ndarray]
            Each (2, 9): world (x, z) velocity of the wheel centre, m/s, per unit planar
            velocity.
        """
        g = planar_coordinates(g)
        q = self.configuration(g)
        S = self.symmetric_motion(g[2])
        pin.computeJointJacobians(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)
        out = {}
        for limb in LIMBS:
            frame = self.model.getFrameId(f"{limb}_{PLANAR_SIDE}_wheel_link", pin.FrameType.BODY)
            J = pin.getFrameJacobian(self.model, self.data, frame, pin.LOCAL_WORLD_ALIGNED)
            out[limb] = J[_XZ] @ S
        return out

    def contact_pose(self, q_joints: ArrayLike) -> np.ndarray:
        """Planar coordinates at the onset of contact, shape (9,).

        Both wheel centres rest at their radius above flat ground, x = 0 and zero wheel
        spins (the convention of :func:`dynamics.model.contact_pose`).

        Parameters
        ----------
        q_joints
            Joint angles ``[RE, RS, FS, FE]``, shape (4,), rad.

        Raises
        ------
        PoseError
            The wheel centres are too close for both wheels to touch flat ground.
        """
        q_joints = _joint_angles(q_joints)
        return self._pose_of_wheels(q_joints, *self._body_frame_wheels(q_joints))

    def world_points(self, q_joints: ArrayLike) -> dict[str, np.ndarray]:
        """Named world points at the contact pose, each (2,) m (x, z).

        Parameters
        ----------
        q_joints
            Joint angles ``[RE, RS, FS, FE]``, shape (4,), rad.

        Returns
        -------
        dict[str, np.ndarray]
            ``rear_shoulder``, ``rear_elbow``, ``rear_wheel``, ``front_shoulder``,
            ``front_elbow``, ``front_wheel`` (left limb joints), ``vehicle_com`` and
            ``corner_0`` ... (body outline corners).
        """
        return self.world_points_at(self.contact_pose(q_joints))

    def world_points_at(self, g: ArrayLike) -> dict[str, np.ndarray]:
        """:meth:`world_points` at planar coordinates ``g`` already solved (the contact pose)."""
        q = self.configuration(g)
        pin.forwardKinematics(self.model, self.data, q)
        points = self._joint_points()
        points["vehicle_com"] = pin.centerOfMass(self.model, self.data, q, False)[_XZ]
        points.update(self._corners())
        return points

    def contact_rows(self, g: ArrayLike, theta: float) -> np.ndarray:
        """Contact-normal Jacobian rows, shape (3, 9): front_slope, front_ground, rear_ground.

        Parameters
        ----------
        g
            Planar coordinates, shape (9,).
        theta
            Slope angle, rad.

        Returns
        -------
        np.ndarray
            Each row maps planar velocities to a wheel centre's velocity (m/s) along the
            terrain normal: ``n_s = (-sin theta, cos theta)`` for the front wheel on the
            slope, ``(0, 1)`` for each wheel on the ground.
        """
        J = self.wheel_jacobians(g)
        slope_normal = np.array([-math.sin(theta), math.cos(theta)])
        return np.vstack([slope_normal @ J["front"], J["front"][1], J["rear"][1]])

    def impact_data(self, q_joints: ArrayLike, theta: float) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                                     dict[str, np.ndarray]]:
        """Contact pose, mass matrix, contact rows and world points in one pass of Pinocchio.

        The same values as :meth:`contact_pose`, :meth:`mass_matrix`, :meth:`contact_rows`
        and :meth:`world_points` (to rounding), from one kinematics pass for all: the
        verification of an optimum needs each of them once, and the Python around
        Pinocchio's calls is most of its time. The pass is made with the base at the
        origin, unpitched: the wheel centres there give the contact pose; the mass matrix of
        a free-flyer base in its own frame does not depend on the base's placement; every
        point and Jacobian of the pose is the body-frame one carried by the base's rotation
        ``R`` and height (``J = R J_body`` for the linear rows in world-aligned axes).

        Returns
        -------
        g, M, A, points
            Planar pose (9,), mass matrix (9, 9), contact rows (3, 9) and world points.
        """
        q_joints = _joint_angles(q_joints)
        M, front, rear, body = self.body_frame_pass(q_joints)
        M = np.array(M)
        g = self._pose_of_wheels(q_joints, body[self.wheel_rows[0], _XZ], body[self.wheel_rows[1], _XZ])
        # The pitch rotation R (by the pitch about -y: counter-clockwise in the x-z view) of every
        # point's (x, z), the outline corners below the body points, in one product: on these small
        # arrays numpy's per-call cost is most of the time.
        c, s = math.cos(g[2]), math.sin(g[2])
        xz = np.concatenate([body[:, ::2], self._outline_body]) @ np.array([[c, s], [-s, c]])
        xz[:, 1] += g[1]
        points = dict(zip(self.point_names, xz))
        S = self.symmetric_motion(g[2])
        lower = self._lower_triangle
        M[lower] = M.T[lower]  # some Pinocchio versions fill only the upper triangle
        planar = S.T @ M @ S
        # Rows x and z of each wheel's linear Jacobian in world-aligned body axes, then carried by R
        # and projected on the contact normals (the slope's for the front wheel, the ground's for
        # both) in one product: A = C [J_front,x; J_front,z; J_rear,x; J_rear,z] S.
        ct, st = math.cos(theta), math.sin(theta)
        C = np.array([[ct * s - st * c, ct * c + st * s, 0.0, 0.0], [s, c, 0.0, 0.0], [0.0, 0.0, s, c]])
        A = C @ (np.concatenate([front[_XZ], rear[_XZ]]) @ S)
        return g, 0.5 * (planar + planar.T), A, points

    def body_frame_pass(self, q_joints: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """One pass of Pinocchio with the base at the origin, unpitched, the limb joints at
        ``q_joints`` (4,), rad: what :meth:`impact_data` (and
        :class:`dynamics.reference_impact.ReferenceImpact`) turn into the contact pose.

        Returns
        -------
        M, front, rear, points
            The mass matrix (nv, nv; its upper triangle is filled), the left front and rear
            wheel frames' Jacobians (6, nv; world-aligned), and the points of
            :attr:`point_names` but the corners (joints, then the vehicle COM), (k, 3), m.
            ``M`` may be Pinocchio's own storage: it is valid until the next pass.
        """
        model, data = self.model, self.data
        q = self._body_zero.copy()
        q[self.planar.revolute_q] = q_joints[self._revolute_joints]
        M = pin.crba(model, data, q)
        # computeJointJacobians runs the forward kinematics the points are read from.
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        oMi = data.oMi
        points = np.array([oMi[jid].translation for jid in self._point_joints]
                          + [pin.centerOfMass(model, data, pin.KinematicLevel.POSITION, False)])
        frames = self._wheel_frames
        front, rear = (pin.getFrameJacobian(model, data, frames[limb], pin.LOCAL_WORLD_ALIGNED) for limb in ("front", "rear"))
        return M, front, rear, points

    @functools.cached_property
    def _body_zero(self) -> np.ndarray:
        """Configuration (nq,) with the base at the origin, unpitched, every joint and spin at
        zero (:meth:`impact_data` sets the joints)."""
        q = self.configuration(np.zeros(N_COORDS))
        q.flags.writeable = False
        return q

    @functools.cached_property
    def _revolute_joints(self) -> np.ndarray:
        """Index in ``[RE, RS, FS, FE]`` of each revolute slot's joint (planar coordinate less 3)."""
        coords = self.planar.revolute_g
        # impact_data sets the revolute slots alone (the wheels' continuous spins stay at zero):
        # a shoulder or elbow of another kind would silently keep its neutral angle.
        if sorted(set(coords.tolist())) != [3, 4, 5, 6]:
            raise ValueError(f"the limb joints must be revolute; the revolute ones follow coordinates "
                             f"{sorted(set(coords.tolist()))}, not [3, 4, 5, 6]")
        return coords - 3

    @functools.cached_property
    def _point_joints(self) -> tuple[int, ...]:
        """Pinocchio joint of every named joint point, in :attr:`point_names` order."""
        return tuple(self._joint_id.values())

    @functools.cached_property
    def point_names(self) -> tuple[str, ...]:
        """Names of :meth:`impact_data`'s points: the joints, the vehicle COM, the outline corners."""
        return (*self._joint_id, "vehicle_com", *(f"corner_{i}" for i in range(len(self.outline_m))))

    @functools.cached_property
    def wheel_rows(self) -> tuple[int, int]:
        """Rows of the rear and front wheel centres among :attr:`_point_joints`."""
        names = list(self._joint_id)
        return names.index("rear_wheel"), names.index("front_wheel")

    def _pose_of_wheels(self, q_joints: np.ndarray, rear: np.ndarray, front: np.ndarray) -> np.ndarray:
        """Planar pose (9,) that rests both wheels on flat ground, from their centres (x, z) in
        the body frame, m (:meth:`contact_pose`)."""
        # Python floats: on two-vectors numpy's per-call cost is most of the time.
        (rx, rz), (fx, fz) = rear.tolist(), front.tolist()
        dx, dz = fx - rx, fz - rz
        r_rear, r_front = self.radii_m
        distance = math.hypot(dx, dz)
        ratio = (r_front - r_rear) / distance
        if not abs(ratio) <= 1.0:
            raise no_pose_error(q_joints, distance, r_front - r_rear)
        pitch = math.asin(ratio) - math.atan2(dz, dx)
        z = r_rear - (math.sin(pitch) * rx + math.cos(pitch) * rz)
        return np.array([0.0, z, pitch, *q_joints.tolist(), 0.0, 0.0])

    def _body_frame_wheels(self, q_joints: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Left rear and front wheel centres (x, z), m, at base pose zero and pitch zero."""
        g_body = np.concatenate([[0.0, 0.0, 0.0], q_joints, [0.0, 0.0]])
        pin.forwardKinematics(self.model, self.data, self.configuration(g_body))
        # Indexing with a list copies: nothing refers to the scratch data afterwards.
        oMi = self.data.oMi
        return tuple(oMi[jid].translation[_XZ] for jid in self._wheel_joints)

    @functools.cached_property
    def _wheel_joints(self) -> tuple[int, ...]:
        """Pinocchio joint of each limb's planar-side wheel, :data:`LIMBS` order."""
        return tuple(self._joint_id[f"{limb}_wheel"] for limb in LIMBS)

    def _joint_points(self) -> dict[str, np.ndarray]:
        """World (x, z) of the left limb joints, from the current joint placements."""
        oMi = self.data.oMi
        return {name: oMi[jid].translation[_XZ] for name, jid in self._joint_id.items()}

    def _corners(self) -> dict[str, np.ndarray]:
        """World (x, z) of the outline corners, from the current base placement."""
        base = self.data.oMi[1]
        return {
            f"corner_{i}": base.act(np.array([cx, 0.0, cz]))[_XZ]
            for i, (cx, cz) in enumerate(self.outline_m)
        }


def no_pose_error(q_joints: np.ndarray, distance_m: float, radius_difference_m: float) -> PoseError:
    """The error of joint angles (4,), rad, whose wheel centres, ``distance_m`` apart, cannot
    both rest on flat ground (the radii differ by more)."""
    return PoseError(f"joint angles {q_joints.tolist()} rad put the wheel centres {distance_m:.4g} m apart; "
                     f"both wheels touch flat ground only if that exceeds the radius difference "
                     f"{abs(radius_difference_m):.4g} m")


def _joint_angles(q_joints: ArrayLike) -> np.ndarray:
    """Joint angles [RE, RS, FS, FE] as a float array of shape (4,)."""
    q = np.asarray(q_joints, dtype=float).ravel()
    if q.shape != (len(JOINTS),):
        raise ValueError(f"joint angles must be {len(JOINTS)} values {list(JOINTS)}, got {q.size}")
    return q


def _model_key(platform: Platform) -> tuple:
    """Every value the Pinocchio model of a platform depends on."""
    outline = np.ascontiguousarray(platform.outline_m, dtype=float)
    limits = tuple(platform.joint_limits_rad[j] for j in JOINTS)
    return platform.vector().tobytes(), outline.shape, outline.tobytes(), float(platform.track_width_m), limits


@functools.lru_cache(maxsize=_CACHE_SIZE)
def _cached_reference(keyed: Keyed[Platform]) -> PinocchioReference:
    return PinocchioReference(keyed.value)


def reference_for(platform: Platform) -> PinocchioReference:
    """The Pinocchio reference of a platform, built once per distinct platform.

    Platforms are unhashable; the cache (the 8 most recent) is keyed on the parameter
    vector, the outline, the track width and the joint limits, which together fix the
    URDF's kinematics and inertias. The returned instance is shared: its ``data`` is
    scratch space, one per thread.

    Parameters
    ----------
    platform
        The platform to model.
    """
    return _cached_reference(Keyed(platform, _model_key(platform)))
