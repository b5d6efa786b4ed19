"""Robot cards: a URDF and what URDF cannot say, every number with its provenance.

A card is a TOML file beside its URDF::

    [robot]
    name = "..."
    urdf = "robot.urdf"                      # relative to the card

    [provenance]                             # every URDF number, by address pattern
    "link.*.mass" = { provenance = "estimated", source = "..." }

    [wheels.front_left]                      # a wheel: its link and its tyre
    link = "front_left_wheel_link"
    radius_m = { value = 0.045, provenance = "published", source = "..." }
    width_m = { value = 0.03, provenance = "estimated", source = "..." }
    # tyre_radius_m = {...}                  # optional: edges rounded (0: sharp cylinder, width/2: torus)
    # centre_offset_m = {...}                # optional: disc centre from the link origin along the axis
    # camber_limit_deg = {...}               # optional: largest tilt from the vertical (default 30)
    # (a <cylinder> collision shape on the wheel link gives radius, width and centre instead)

    [joints.front_left_shoulder]             # every movable URDF joint has a role
    role = "locked"                          # locked | passive | coupled | spin
    limits_deg = { value = [-72, -16], ... } # joints whose angle is given
    default_deg = { value = -45, ... }

    [joints.differential_left]
    role = "passive"
    pose = "settle"                          # solved so the wheels rest on the ground

    [joints.differential_right]
    role = "coupled"
    leader = "differential_left"
    ratio = { value = -1.0, ... }            # q = ratio * q_leader

    [groups]                                 # named joint groups (a positional --q)
    FS = ["front_left_shoulder", "front_right_shoulder"]

    [approach]  speed_m_s, wheels_rolling, balanced and base_pitch_limits_deg (optional)
    [impact]    wheel_spins = "free" | "locked"
    [margins]   stability_m, collision_m, self_collision_m (optional)
    [parameters.upper_length_m]              # design parameters, kept symbolic
    value = 0.1, provenance, source, targets = ["joint.x_elbow.origin.x", "0.2 * link.x_upper.com.x"]
    [collision.body]  points_m = { value = [[x, y, z], ...], ... }   # clearance points

Roles, at impact: ``locked`` joints keep their rate (the suspension servos); ``passive``
joints are free (a differential, a rocker-bogie pivot); a ``coupled`` joint follows its
leader with a fixed ratio (the two sides of a differential, ratio -1); ``spin`` is a
wheel's axle, locked or free as ``[impact] wheel_spins`` says. Wheels: see
:mod:`dynamics.robot.card_wheels`.

A robot on two wheels (a wheel-legged biped) cannot rest statically: ``[approach]
balanced = true`` says that it meets the slope balanced by its controller, driving at
constant speed with its centre of mass above the line through its wheels' ground contacts
(:mod:`dynamics.robot.pose`). A balanced card has exactly two wheels.
``base_pitch_limits_deg`` bounds the base's pitch in every optimisation (the fall pitch of
a balancing controller, say), within (-90, 90) degrees.

The URDF's collision shapes keep ``margins.collision_m`` off the terrain and, between links
no joint joins, ``margins.self_collision_m`` apart (default :data:`DEFAULT_SELF_COLLISION_M`);
``[collision]`` points add clearance points where the URDF has no shapes. Every check raises
:class:`dynamics.errors.RobotCardError` with one line naming the field and value. The
numbers keep to a platform file's ranges (:mod:`dynamics.plausibility`): joint limits
within one turn (10 m for a prismatic joint), speed, wheel sizes, margins and points.
"""

from __future__ import annotations

import dataclasses
import math
import os
import tomllib
from importlib import resources
from pathlib import Path
from typing import Mapping

import numpy as np

from ..errors import RobotCardError
from ..files import absolute, read_small_text, user_path
from ..platform import ImpactConvention, Quantity
from ..plausibility import check_joint_limits, check_length, check_margin, check_speed
from .card_checks import (check_coupling, check_groups, check_points, check_spins, provenance_patterns, read_balance,
                          read_pitch_limits)
from .card_reader import CardReader
from .card_wheels import Wheel, read_wheel
from .urdf_reader import MAX_URDF_BYTES, Urdf, read_urdf

ROLES = ("locked", "passive", "coupled", "spin")
POSES = ("given", "settle")
MAX_CARD_BYTES = 1_000_000
#: Card value and URDF number at a parameter's target agree to this (relative), or the card is refused.
TARGET_TOLERANCE = 1e-12
#: Distance kept between the collision shapes of two links when the card states no ``margins.self_collision_m``, m.
DEFAULT_SELF_COLLISION_M = 0.005


@dataclasses.dataclass(frozen=True)
class JointSpec:
    """A movable joint's role. ``limits_rad`` and ``default_rad`` are set for given joints."""

    name: str
    role: str
    pose: str
    limits_rad: tuple[float, float] | None
    default_rad: float | None
    leader: str | None
    ratio: float


@dataclasses.dataclass(frozen=True)
class DesignParameter:
    """A design parameter: one value written into URDF numbers, ``number = factor * value``."""

    name: str
    value: float
    targets: tuple[tuple[str, float], ...]


@dataclasses.dataclass(frozen=True)
class RobotCard:
    """A validated robot description (see the module docstring).

    Attributes
    ----------
    name
        Robot name.
    urdf
        The parsed URDF.
    wheels
        Wheels in card order.
    joints
        Role of every movable URDF joint, in URDF order.
    groups
        Named groups of given joints, in card order.
    speed_m_s, wheels_rolling, spins_locked
        Approach speed and impact conventions.
    balanced
        Whether the robot meets the slope balanced on its two wheels (its base pitch
        solved so that its COM lies above their contact line) rather than resting.
    pitch_limits_rad
        Range of the base's pitch at first contact that every optimisation keeps to (the
        pitch beyond which a balanced robot's controller has lost it), rad; ``None``: none.
    stability_margin_m, collision_margin_m, self_collision_margin_m
        Margins of the feasibility constraints (the last between links' shapes), m.
    parameters
        Design parameters, in card order (the vector ``p`` of the symbolic model).
    collision_points
        Clearance points by link, each (k, 3) in the link frame, m.
    quantities
        Every number of the card with its provenance, by dotted name.
    provenance
        ``(pattern, provenance, source)`` of the URDF's numbers, in card order.
    warnings
        What the card cannot be refused for but a user should hear (a wheel's disc
        possibly off its link origin: :mod:`dynamics.robot.card_wheels`), one line each.
    """

    name: str
    urdf: Urdf
    wheels: tuple[Wheel, ...]
    joints: dict[str, JointSpec]
    groups: dict[str, tuple[str, ...]]
    speed_m_s: float
    wheels_rolling: bool
    spins_locked: bool
    stability_margin_m: float
    collision_margin_m: float
    parameters: tuple[DesignParameter, ...]
    collision_points: dict[str, np.ndarray]
    quantities: dict[str, Quantity]
    provenance: tuple[tuple[str, str, str], ...]
    self_collision_margin_m: float = DEFAULT_SELF_COLLISION_M
    warnings: tuple[str, ...] = ()
    balanced: bool = False
    pitch_limits_rad: tuple[float, float] | None = None

    @property
    def convention(self) -> ImpactConvention:
        """The impact conventions of this robot."""
        return ImpactConvention(self.wheels_rolling, self.spins_locked)

    @property
    def given(self) -> tuple[str, ...]:
        """Joints whose angle is part of a configuration (locked or passive, pose given)."""
        return tuple(n for n, j in self.joints.items() if j.role in ("locked", "passive") and j.pose == "given")

    @property
    def settling(self) -> tuple[str, ...]:
        """Joints the resting pose solves for."""
        return tuple(n for n, j in self.joints.items() if j.role in ("locked", "passive") and j.pose == "settle")

    def parameter_vector(self) -> np.ndarray:
        """Design parameter values as the vector ``p``, shape (n_p,)."""
        return np.array([p.value for p in self.parameters], dtype=float)

    def model_key(self) -> tuple:
        """What the models, NLPs and constraint structures built from this card depend on,
        hashable (a cache key): the URDF, wheels, joints (roles, limits, poses,
        couplings), groups, conventions, balance, design parameters, collision shapes (a
        mesh's bounding box comes from its file) and collision points; not the name, speed,
        margins, camber limits or provenance, which enter as numbers."""
        points = tuple((link, np.shape(p), np.ascontiguousarray(p, dtype=float).tobytes())
                       for link, p in self.collision_points.items())
        return (self.urdf.text, tuple(w.shape for w in self.wheels), tuple(self.joints.items()),
                tuple(self.groups.items()), self.wheels_rolling, self.spins_locked, self.parameters, points,
                self.urdf.shapes, self.balanced, self.pitch_limits_rad)

    def with_roles(self, roles: Mapping[str, str]) -> "RobotCard":
        """A copy with joints switched between ``locked`` and ``passive`` (at impact)."""
        joints = dict(self.joints)
        for name, role in roles.items():
            if name not in joints:
                raise RobotCardError(f"joint {name!r} is not a movable joint of {self.name!r}; "
                                     f"joints: {', '.join(joints)}")
            if role not in ("locked", "passive") or joints[name].role not in ("locked", "passive"):
                raise RobotCardError(f"joint {name!r} has role {joints[name].role!r}; only locked and passive "
                                     f"joints switch, to locked or passive (asked: {role!r})")
            joints[name] = dataclasses.replace(joints[name], role=role)
        return dataclasses.replace(self, joints=joints)

    def with_convention(self, spins_locked: bool | None = None, wheels_rolling: bool | None = None) -> "RobotCard":
        """A copy with other impact conventions."""
        return dataclasses.replace(
            self, spins_locked=self.spins_locked if spins_locked is None else bool(spins_locked),
            wheels_rolling=self.wheels_rolling if wheels_rolling is None else bool(wheels_rolling))

    def default_configuration(self) -> dict[str, float]:
        """Default angle (rad or m) of every given joint."""
        return {n: float(self.joints[n].default_rad) for n in self.given}


def builtin_card_path(name: str = "thesis_platform") -> Path:
    """Path of a card shipped with the toolkit (``thesis_platform``, ``rocker_bogie``, ``upkie``)."""
    folder = Path(str(resources.files("admissible_energy.dynamics.descriptions")))
    shipped = sorted(p.name for p in folder.iterdir() if (p / "card.toml").is_file())
    # The name is looked up among the shipped folders, never opened as given: a name longer
    # than a file name may be would fail in the file system with no word of --robot.
    if name not in shipped:
        raise RobotCardError(f"no built-in robot {name[:60]!r}; built-in: {', '.join(shipped)}")
    return folder / name / "card.toml"


def card_path(path: str | Path | None = None) -> Path:
    """The card file :func:`load_card` reads for ``path``: the file itself, a built-in robot's
    card for a name without ``.toml`` that is no path at all (not even a dangling or looping
    link), the thesis platform's for ``None``."""
    if path is None:
        return builtin_card_path()
    path = user_path(path, "card path", RobotCardError)
    if not path.name.endswith(".toml") and len(path.parts) == 1 and not os.path.lexists(path):
        return builtin_card_path(str(path))
    return path


def load_card(path: str | Path | None = None) -> RobotCard:
    """Load and validate a robot card.

    Parameters
    ----------
    path
        The card's TOML file, or the name of a built-in robot (``"thesis_platform"``,
        ``"rocker_bogie"``, ``"upkie"``: a name without ``.toml`` that is not an existing path), or
        ``None`` for the thesis platform's 3-D card.
    """
    path = card_path(path)
    text = read_small_text(path, "card", MAX_CARD_BYTES, RobotCardError)
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise RobotCardError(f"card {str(path)!r} is not valid TOML: {exc}") from None
    reader = CardReader(doc, str(path))
    urdf_name = user_path(reader.text("robot.urdf"), f"card {str(path)!r}: robot.urdf", RobotCardError)
    urdf_path = absolute(path.parent / urdf_name)
    urdf = read_urdf(read_small_text(urdf_path, "URDF", MAX_URDF_BYTES, RobotCardError), str(urdf_path))
    return parse_card(reader, urdf)


def parse_card(reader: CardReader, urdf: Urdf) -> RobotCard:
    """Build and validate a card from its TOML reader and its parsed URDF."""
    name = reader.text("robot.name")
    provenance = provenance_patterns(reader, urdf)
    joints = _joints(reader, urdf)
    read = [read_wheel(reader, urdf, joints, w, provenance) for w in reader.table("wheels")]
    wheels = tuple(wheel for wheel, _ in read)
    check_spins(wheels, joints, reader.origin)
    groups = {g: tuple(reader.names(f"groups.{g}")) for g in reader.table("groups", required=False)}
    check_groups(groups, joints, reader.origin)
    where = f"card {reader.origin!r}:"
    card = RobotCard(
        name=name, urdf=urdf, wheels=wheels, joints=joints, groups=groups,
        speed_m_s=check_speed(reader.quantity("approach.speed_m_s"), f"{where} approach.speed_m_s", RobotCardError),
        wheels_rolling=reader.quantity("approach.wheels_rolling", "bool"),
        spins_locked=reader.quantity("impact.wheel_spins", "choice:locked|free") == "locked",
        stability_margin_m=check_margin(f"{where} margins.stability_m", reader.quantity("margins.stability_m"),
                                        RobotCardError),
        collision_margin_m=check_margin(f"{where} margins.collision_m", reader.quantity("margins.collision_m"),
                                        RobotCardError),
        parameters=(), collision_points=_collision(reader, urdf), quantities={}, provenance=provenance,
        self_collision_margin_m=(check_margin(f"{where} margins.self_collision_m",
                                              reader.quantity("margins.self_collision_m"), RobotCardError)
                                 if reader.has("margins.self_collision_m") else DEFAULT_SELF_COLLISION_M),
        warnings=tuple(w for _, found in read for w in found),
        balanced=read_balance(reader, wheels), pitch_limits_rad=read_pitch_limits(reader),
    )
    parameters = tuple(_parameter(reader, card, n) for n in reader.table("parameters", required=False))
    reader.reject_unknown()
    return dataclasses.replace(card, parameters=parameters, quantities=dict(reader.quantities))


def _joints(reader: CardReader, urdf: Urdf) -> dict[str, JointSpec]:
    table = reader.table("joints")
    movable = [n for n, j in urdf.joints.items() if j.kind != "fixed"]
    for name in table:
        if name not in urdf.joints:
            raise RobotCardError(f"card {reader.origin!r}: joints.{name} names a joint the URDF does not have")
        if urdf.joints[name].kind == "fixed":
            raise RobotCardError(f"card {reader.origin!r}: joints.{name} is a fixed joint in the URDF; only "
                                 "movable joints take a role")
    out = {}
    for name in movable:
        if name not in table:
            raise RobotCardError(f"card {reader.origin!r}: URDF joint {name!r} has no role; add [joints.{name}] "
                                 f"role = {' | '.join(ROLES)}")
        out[name] = _joint_spec(reader, name, urdf)
    for spec in out.values():
        check_coupling(spec, out, urdf, reader.origin)
    return out


def _joint_spec(reader: CardReader, name: str, urdf: Urdf) -> JointSpec:
    key = f"joints.{name}"
    role = reader.text(f"{key}.role", ROLES)
    pose = reader.text(f"{key}.pose", POSES, default="given") if role in ("locked", "passive") else "given"
    if role not in ("locked", "passive") and reader.has(f"{key}.pose"):
        raise RobotCardError(f"card {reader.origin!r}: {key}.pose is set, but a {role} joint takes no pose")
    limits = default = None
    unit = 1.0 if urdf.joints[name].kind == "prismatic" else math.pi / 180.0
    suffix = "m" if unit == 1.0 else "deg"
    if role in ("locked", "passive") and pose == "given":
        lo, hi = check_joint_limits(f"card {reader.origin!r}: {key}.limits_{suffix}",
                                    *reader.quantity(f"{key}.limits_{suffix}", "pair"), unit == 1.0, RobotCardError)
        value = reader.quantity(f"{key}.default_{suffix}")
        if not lo <= value <= hi:
            raise RobotCardError(f"card {reader.origin!r}: {key}.default_{suffix} is {value:g}, outside its "
                                 f"limits [{lo:g}, {hi:g}]")
        limits, default = (lo * unit, hi * unit), value * unit
    leader, ratio = None, 1.0
    if role == "coupled":
        leader = reader.text(f"{key}.leader")
        ratio = reader.quantity(f"{key}.ratio")
        if ratio == 0.0:
            raise RobotCardError(f"card {reader.origin!r}: {key}.ratio is 0; a coupled joint needs a non-zero ratio")
    return JointSpec(name, role, pose, limits, default, leader, ratio)



def _collision(reader: CardReader, urdf: Urdf) -> dict[str, np.ndarray]:
    out = {}
    for link in reader.table("collision", required=False):
        if link not in urdf.links:
            raise RobotCardError(f"card {reader.origin!r}: [collision.{link}] names a link the URDF does not have")
        out[link] = np.array(reader.quantity(f"collision.{link}.points_m", "points"), dtype=float)
        check_points(f"card {reader.origin!r}: collision.{link}.points_m", out[link])
    return out


def _parameter(reader: CardReader, card: RobotCard, name: str) -> DesignParameter:
    key = f"parameters.{name}"
    value = reader.quantity(key, "number", extra=("targets",))
    raw = reader.table(key).get("targets")
    if not isinstance(raw, list) or not raw or not all(isinstance(t, str) for t in raw):
        raise RobotCardError(f"card {reader.origin!r}: {key}.targets must be a non-empty list of addresses")
    targets = []
    for text in raw:
        factor, address = _target(text, f"card {reader.origin!r}: {key}.targets")
        stated = target_number(card, address)
        if abs(stated - factor * value) > TARGET_TOLERANCE * max(1.0, abs(stated)):
            raise RobotCardError(f"card {reader.origin!r}: {key} = {value:g} gives {address} = {factor * value:g}, "
                                 f"but the description says {stated:g}")
        targets.append((address, factor))
    return DesignParameter(name, value, tuple(targets))


def _target(text: str, what: str) -> tuple[float, str]:
    factor, sep, address = text.partition("*")
    if not sep:
        return 1.0, text.strip()
    try:
        return float(factor), address.strip()
    except ValueError:
        raise RobotCardError(f"{what}: {text!r} must be 'ADDRESS' or 'FACTOR * ADDRESS'") from None


def target_number(card: RobotCard, address: str) -> float:
    """The number a card states at ``address``: a URDF address or ``wheel.<name>.radius|tyre_radius``."""
    if address.startswith("wheel."):
        parts = address.split(".")
        wheel = next((w for w in card.wheels if len(parts) == 3 and w.name == parts[1]), None)
        if wheel is None or parts[2] not in ("radius", "tyre_radius"):
            raise RobotCardError(f"address {address!r} is not wheel.<name>.radius or wheel.<name>.tyre_radius "
                                 f"of a wheel of the card ({', '.join(w.name for w in card.wheels)})")
        return wheel.radius_m if parts[2] == "radius" else wheel.tyre_radius_m
    return card.urdf.number(address)
