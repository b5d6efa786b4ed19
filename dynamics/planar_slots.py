"""How the Pinocchio model's limb joints map to the planar coordinates, and the pitch rotation.

The planar coordinates are those of :mod:`dynamics.model`
(``g = [x, z, pitch, RE, RS, FS, FE, spin_rear, spin_front]``); left and right limb joints
both follow their limb's planar coordinate (:mod:`dynamics.reference`). :class:`PlanarMap`
is the map of a model: planar pose to configuration, planar velocities to its velocity.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

N_COORDS = 9
SIDES = ("left", "right")
#: Side whose joints and wheels give the planar points and Jacobians.
PLANAR_SIDE = "left"
#: Planar coordinate index of each limb joint, by joint name suffix within a limb.
PLANAR_INDEX: dict[str, dict[str, int]] = {
    "rear": {"shoulder": 4, "elbow": 3, "wheel": 7},
    "front": {"shoulder": 5, "elbow": 6, "wheel": 8},
}


@dataclasses.dataclass(frozen=True)
class JointSlot:
    """Where one Pinocchio limb joint sits in q and v, and the planar coordinate it follows.

    Attributes
    ----------
    name
        URDF joint name, e.g. ``"rear_left_shoulder"``.
    idx_q, nq
        Start and size of the joint's block of q (``nq = 2`` for a continuous joint,
        stored as the cosine and sine of its angle).
    idx_v
        Index of the joint's velocity in v.
    coord
        Index of the planar coordinate in g.
    """

    name: str
    idx_q: int
    nq: int
    idx_v: int
    coord: int


def limb_joint_slots(model: pin.Model) -> tuple[JointSlot, ...]:
    """Every limb joint of the model, both sides, with the planar coordinate it follows."""
    slots = []
    for limb, index in PLANAR_INDEX.items():
        for side in SIDES:
            for kind, coord in index.items():
                name = f"{limb}_{side}_{kind}"
                joint = model.joints[model.getJointId(name)]
                slots.append(JointSlot(name, joint.idx_q, joint.nq, joint.idx_v, coord))
    return tuple(slots)


class PlanarMap:
    """Symmetric planar motion of a Pinocchio model of the platform (free-flyer base, the
    limb joints of :func:`limb_joint_slots`): planar pose ``g`` to configuration ``q``,
    planar velocities to velocities ``v = S gdot``.

    Attributes
    ----------
    slots
        Every limb joint with its place in q, v and g.
    revolute_q, revolute_g
        Indices in q and in g of the revolute joints.
    continuous_q, continuous_g
        Indices in q (of the cosine) and in g of the continuous joints (the wheels).
    """

    def __init__(self, model: pin.Model) -> None:
        self.slots: tuple[JointSlot, ...] = limb_joint_slots(model)
        revolute = [s for s in self.slots if s.nq == 1]
        continuous = [s for s in self.slots if s.nq == 2]
        self.revolute_q, self.revolute_g, self.continuous_q, self.continuous_g = (
            np.array([getattr(s, field) for s in group], dtype=int)
            for group in (revolute, continuous) for field in ("idx_q", "coord"))
        self._neutral = pin.neutral(model)
        self._neutral.flags.writeable = False
        # S's constant entries: the pitch rate turns the base about -y; every limb joint
        # follows its planar coordinate.
        template = np.zeros((model.nv, N_COORDS))
        template[4, 2] = -1.0
        template[[s.idx_v for s in self.slots], [s.coord for s in self.slots]] = 1.0
        template.flags.writeable = False
        self._motion_template = template

    def configuration(self, g: ArrayLike) -> np.ndarray:
        """Pinocchio configuration of the symmetric planar pose ``g``.

        Parameters
        ----------
        g
            Planar coordinates, shape (9,): m, m, rad, then rad.

        Returns
        -------
        np.ndarray
            q, shape (nq,): free flyer ``(x, y, z, qx, qy, qz, qw)``, then the joints;
            continuous joints take ``(cos, sin)`` of their angle.
        """
        g = planar_coordinates(g)
        q = self._neutral.copy()
        half = 0.5 * g[2]
        q[0:7] = [g[0], 0.0, g[1], 0.0, -math.sin(half), 0.0, math.cos(half)]
        # Every joint at once (index arrays of the slots): revolute angles, continuous cos and sin.
        q[self.revolute_q] = g[self.revolute_g]
        angles = g[self.continuous_g]
        q[self.continuous_q] = np.cos(angles)
        q[self.continuous_q + 1] = np.sin(angles)
        return q

    def symmetric_motion(self, pitch: float) -> np.ndarray:
        """Map S from planar velocities to Pinocchio velocities, at pitch ``pitch`` (rad).

        Returns
        -------
        np.ndarray
            S, shape (nv, 9): ``v = S gdot`` (see :mod:`dynamics.reference`).
        """
        # The base's linear velocity in its own frame: R^T (xdot, 0, zdot) with R the pitch
        # rotation; its angular velocity -pitch_rate about y. The rest is a constant template.
        c, s = math.cos(pitch), math.sin(pitch)
        S = self._motion_template.copy()
        S[0, 0], S[2, 0], S[0, 1], S[2, 1] = c, -s, s, c
        return S


def planar_coordinates(g: ArrayLike) -> np.ndarray:
    """Planar coordinates as a float array of shape (9,)."""
    g = np.asarray(g, dtype=float).ravel()
    if g.shape != (N_COORDS,):
        raise ValueError(f"planar coordinates must be {N_COORDS} values, got {g.size}")
    return g
