"""How the Pinocchio model's limb joints map to the planar coordinates, and the pitch rotation.

The planar coordinates are those of :mod:`dynamics.model`
(``g = [x, z, pitch, RE, RS, FS, FE, spin_rear, spin_front]``); left and right limb joints
both follow their limb's planar coordinate (:mod:`dynamics.reference`).
"""

from __future__ import annotations

import dataclasses

import pinocchio as pin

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
