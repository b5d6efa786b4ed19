"""The robot's pose at first contact: resting on flat ground, then meeting the slope.

Resting pose: :mod:`dynamics.robot.rest` (on every wheel, or on the statically stable
subset of them that can touch the ground).

First contact. The robot drives along +x towards the slope; translating it until a wheel
touches the slope plane is the same as setting the plane's offset ``d`` to the lowest
``n . point`` over the wheels the slope covers (its ``side``). Those within
:data:`TOUCH_TOLERANCE_M` of it touch first: one wheel on a yawed slope, both front
wheels when a symmetric robot meets an unyawed one. A wheel off the ground may meet the
slope first.

Tolerances. A wheel touches a plane (the slope at first contact, the ground at rest) when
it is within :data:`TOUCH_TOLERANCE_M` of it. The configuration NLPs state the same
contacts as constraints, met to their feasibility tolerance (1e-8 m); a wheel they keep
off a plane stays :data:`SEPARATION_M` from it. Solver accuracy, touching and keeping
apart are thus an order of magnitude apart each, and the contacts of an NLP's solution
are the ones its re-evaluation finds.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Mapping

import numpy as np

from ..errors import InputError, PoseError
from ..plausibility import check_joint_value
from .card import RobotCard
from .terrain import Terrain
from .tree import layout

#: A wheel within this of a plane touches it, m: the slope at first contact (those within
#: it of the nearest wheel touch together) and the ground at rest.
TOUCH_TOLERANCE_M = 1e-7
#: Residual the resting-pose solve reaches, m; a wheel further than POSE_TOLERANCE_M from
#: the ground is off it.
SOLVE_TOLERANCE_M = 1e-13
POSE_TOLERANCE_M = TOUCH_TOLERANCE_M
#: Distance a configuration NLP keeps a wheel it holds off a plane from it, m.
SEPARATION_M = 1e-6


@dataclasses.dataclass(frozen=True)
class ContactPose:
    """The robot on flat ground at the instant a wheel meets the slope.

    Attributes
    ----------
    config
        Configuration (6 + n,) in the layout of :mod:`dynamics.robot.tree`.
    joints
        Angle of every given and settled joint, rad (m for prismatic), by name.
    slope_offset_m
        Offset ``d`` of the slope plane ``n . x = d``, m.
    touching
        Wheels on the slope at first contact.
    clearance_m
        Each wheel's distance from the slope plane, m (0 for those touching; NaN for
        wheels the slope does not cover).
    supporting
        Wheels on the ground (every wheel, unless the robot rests on some of them).
    """

    config: np.ndarray
    joints: dict[str, float]
    slope_offset_m: float
    touching: tuple[str, ...]
    clearance_m: np.ndarray
    supporting: tuple[str, ...]


def check_joint_name(card: RobotCard, name: str) -> tuple[str, ...]:
    """The joints that ``name`` sets: a given joint of the card, or the members of a group.

    Raises
    ------
    InputError
        For a name that is neither (checked before any value is: an unknown name has no
        kind, revolute or prismatic, that its value could be checked against).
    """
    members = card.groups.get(name, (name,))
    if not all(member in card.given for member in members):
        raise InputError(f"{name!r} is not a configurable joint or group of {card.name!r}; allowed: "
                         f"{', '.join((*card.groups, *card.given))}")
    return tuple(members)


def resolve_joints(card: RobotCard, values: Mapping[str, float] | None = None,
                   within_limits: bool = False) -> dict[str, float]:
    """Every given joint's value (rad, or m), from joint or group names; defaults for the rest.

    Each value must lie within one turn (10 m for a prismatic joint) and, with
    ``within_limits``, within the joint's limits in the card: the checks of
    :func:`dynamics.plausibility.check_joint_value`, which the planar
    :func:`dynamics.indicators.evaluate` makes against a platform's limits.

    Raises
    ------
    InputError
        For a name that is neither a given joint nor a group, or a value that is not a
        finite number, beyond one turn or outside the joint's limits.
    """
    out = card.default_configuration()
    for name, value in (values or {}).items():
        try:
            value = float(value)
        except (TypeError, ValueError):
            raise InputError(f"joint {name!r} value is {value!r}; it must be a number") from None
        if not math.isfinite(value):
            raise InputError(f"joint {name!r} value is {value!r}; it must be finite")
        members = check_joint_name(card, name)
        for member in members:
            spec = card.joints[member]
            prismatic = card.urdf.joints[member].kind == "prismatic"
            subject = f"joint {member!r}" + (f" (group {name!r})" if member != name else "")
            where = f" (the card's joints.{member}.limits_{'m' if prismatic else 'deg'})"
            check_joint_value(subject, value, spec.limits_rad if within_limits else None, prismatic, where=where)
            out[member] = value
    return out


def configuration_vector(card: RobotCard, joints: Mapping[str, float]) -> np.ndarray:
    """Configuration (6 + n,) with the base at the origin and the given joints set (settling ones at 0)."""
    lay = layout(card)
    config = np.zeros(6 + lay.n)
    for name, value in joints.items():
        config[6 + lay.coordinate_index(name)] = value
    return config


def joint_text(card: RobotCard, joints: Mapping[str, float]) -> str:
    """A configuration for messages: ``configuration [name=45 deg, leg=0.02 m, ...]``."""
    def one(name: str, value: float) -> str:
        prismatic = name in card.urdf.joints and card.urdf.joints[name].kind == "prismatic"
        return f"{name}={value:.4g} m" if prismatic else f"{name}={math.degrees(value):.4g} deg"

    return "configuration [" + ", ".join(one(k, v) for k, v in joints.items()) + "]"


def check_wheel_overlap(card: RobotCard, centres: np.ndarray, axes: np.ndarray, joints: Mapping[str, float]) -> None:
    """Raise :class:`PoseError` if two wheels' discs overlap (closer in their plane than their radii).

    Every pair at once (``d`` from wheel ``i``'s centre to ``j``'s, across and along ``i``'s
    axis): a pose check runs at every verification, and a Python loop over the pairs cost more
    than the rest of the pose's kinematics.
    """
    d = centres[:, None, :] - centres[:, :, None]  # d[:, i, j] = centre j - centre i, m
    across_signed = np.einsum("kij,ki->ij", d, axes)
    along = np.linalg.norm(d - across_signed[None] * axes[:, :, None], axis=0)
    widths = np.array([w.width_m for w in card.wheels])
    radii = np.array([w.radius_m for w in card.wheels])
    overlap = ((np.abs(across_signed) < (widths[:, None] + widths[None, :]) / 2)
               & (along < radii[:, None] + radii[None, :]))
    pairs = np.argwhere(np.triu(overlap, 1))  # row-major: the first pair in card order
    if len(pairs):
        i, j = (int(k) for k in pairs[0])
        wi, wj = card.wheels[i], card.wheels[j]
        raise PoseError(f"{joint_text(card, joints)} makes wheels {wi.name!r} and "
                        f"{wj.name!r} overlap: centres {along[i, j]:.4f} m apart in their plane, at least "
                        f"{wi.radius_m + wj.radius_m:.4f} m (the sum of the radii) is needed")


def first_contact(card: RobotCard, terrain: Terrain, heights: np.ndarray, centres: np.ndarray
                  ) -> tuple[float, tuple[str, ...], np.ndarray]:
    """Slope offset ``d`` (m), the wheels touching first and every wheel's clearance (m).

    ``heights`` are the wheels' ``n . point`` for the slope normal, ``centres`` their
    centres as columns (3, nw).
    """
    covered = np.array([terrain.covers(float(centres[1, i])) for i in range(len(card.wheels))])
    if not covered.any():
        raise PoseError(f"the {terrain.side} slope covers none of the wheels of {card.name!r}")
    offset = float(np.min(heights[covered]))
    clearance = np.where(covered, heights - offset, np.nan)
    touching = tuple(w.name for w, c in zip(card.wheels, clearance) if np.isfinite(c) and c <= TOUCH_TOLERANCE_M)
    return offset, touching, clearance


def given_joints(card: RobotCard, config: np.ndarray) -> dict[str, float]:
    """Given and settled joint values of a configuration, by name."""
    lay = layout(card)
    return {n: float(config[6 + lay.coordinate_index(n)]) for n in (*card.given, *card.settling)}
