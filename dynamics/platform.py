"""Robot descriptions: a left/right-symmetric four-wheeled vehicle with two-joint limbs.

A platform is read from a TOML file in which every number carries its provenance::

    [body]
    mass_kg = { value = 3.64, provenance = "estimated", source = "total minus limbs" }

Provenance is one of ``published``, ``estimated`` or ``calibrated``; ``source`` says
where the value comes from (a thesis section, a datasheet estimate, a calibration run).

Body and joint quantities describe one physical part. Limb quantities (``rear.*`` and
``front.*``) describe the limb of *one side*; the planar model lumps the left and right
limbs, doubling their masses and inertias.

Frames: side view, x forward, z up, angles positive counter-clockwise. The body frame
origin is the body's reference point; shoulder axes sit at ``(rear_shoulder_x_m,
shoulder_z_m)`` and ``(front_shoulder_x_m, shoulder_z_m)`` in it. A link's ``com_m``
is the distance of its centre of mass from its proximal joint, along the link.

The ``[impact]`` section states the conventions of the impact model
(:class:`ImpactConvention`), each with the thesis passage it follows.
"""

from __future__ import annotations

import dataclasses
import os
import tomllib
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from .errors import PlatformError
from .files import read_small_text, user_path
from .parameters import JOINTS, LIMBS, PARAMETER_INDEX, PARAMETER_NAMES, PROVENANCES, SEGMENTS
from .pending import refuse_half_written
from .platform_checks import check_platform
from .platform_reader import Reader

__all__ = [
    "JOINTS", "LIMBS", "PARAMETER_INDEX", "PARAMETER_NAMES", "PROVENANCES", "SEGMENTS",
    "ImpactConvention", "Platform", "Quantity", "default_platform_path", "load_platform", "parse_platform",
    "read_platform_text", "require_platform", "to_toml", "with_quantities",
]

#: Platform files larger than this are refused before they are read, bytes.
MAX_PLATFORM_BYTES = 1_000_000

#: Platform fields that mirror a quantity of the description, so replace() keeps both in step.
_FIELD_QUANTITIES = {
    "speed_m_s": "approach.speed_m_s",
    "stability_margin_m": "margins.stability_m",
    "collision_margin_m": "margins.collision_m",
    "link_radius_m": "platform.link_radius_m",
    "total_mass_kg": "platform.total_mass_kg",
    "track_width_m": "platform.track_width_m",
}


@dataclasses.dataclass(frozen=True)
class Quantity:
    """A number with its provenance.

    Attributes
    ----------
    value
        The number, in the unit its name states (or a list of numbers, or a choice).
    provenance
        ``"published"``, ``"estimated"`` or ``"calibrated"``.
    source
        Where the number comes from.
    """

    value: Any
    provenance: str
    source: str


@dataclasses.dataclass(frozen=True)
class ImpactConvention:
    """How the wheels enter the impact model; hashable, so functions built from it are cached.

    Attributes
    ----------
    wheels_rolling
        The wheels roll without slip before impact (spin rate ``-v / r``), as when the
        robot drives at the slope (thesis 5.2); otherwise they do not spin.
    spins_locked
        The wheel spins are locked at impact, as the joints are: their lock rows join
        ``A_act`` in the projectors (4.9)-(4.10), so the spin energy counts in T_c. This
        reads thesis 4.1, "if each joint is locked then 6 degrees of freedom will
        remain" (the chassis alone). A lock keeps a rate through the impact, so the
        post-impact velocity still carries the spin: its energy ``T_post`` then exceeds
        T_a. With free spins both are the same.
    """

    wheels_rolling: bool = True
    spins_locked: bool = False


@dataclasses.dataclass(frozen=True)
class Platform:
    """A validated platform description.

    Attributes
    ----------
    name
        Human-readable platform name.
    parameters
        Model parameters by name (see :data:`PARAMETER_NAMES`), SI units.
    total_mass_kg
        Total vehicle mass; the body and the four limbs must add up to it.
    track_width_m
        Lateral distance between left and right limbs (3-D export only).
    outline_m
        Body outline corners in the body frame, shape (k, 2), metres (x, z).
    joint_limits_rad
        Joint limits by joint name (RE, RS, FS, FE), ``(lower, upper)`` in radians.
    speed_m_s
        Approach speed just before impact.
    wheels_rolling
        Whether the wheels roll without slip before impact (spin rate ``-v / r``).
    spins_locked
        Whether the wheel spins are locked at impact (see :class:`ImpactConvention`).
    stability_margin_m
        Horizontal margin kept between the vehicle COM and each wheel contact point.
    collision_margin_m
        Clearance kept between the terrain and every non-wheel surface of the robot: the
        body outline's corners and the links' capsules (:attr:`link_radius_m`), m.
    link_radius_m
        Radius of the capsule that holds each link (servos and brackets included), m: the
        links' thickness, which keeps the joint points ``link_radius_m + collision_margin_m``
        off the terrain and which the simulation's collision capsules take.
    quantities
        Every number of the description with its provenance, by dotted name.
    drive_rotor_inertia_kg_m2
        A drive rotor's inertia, reflected through its gearbox, included in each wheel's
        ``inertia_kg_m2`` (:meth:`with_drive_rotors`); 0 for a description, whose wheels
        are wheels alone (and spin with at most ``m r^2``).
    """

    name: str
    parameters: dict[str, float]
    total_mass_kg: float
    track_width_m: float
    outline_m: np.ndarray
    joint_limits_rad: dict[str, tuple[float, float]]
    speed_m_s: float
    wheels_rolling: bool
    spins_locked: bool
    stability_margin_m: float
    collision_margin_m: float
    link_radius_m: float
    quantities: dict[str, Quantity]
    drive_rotor_inertia_kg_m2: float = 0.0

    @property
    def convention(self) -> ImpactConvention:
        """The impact conventions of this platform."""
        return ImpactConvention(bool(self.wheels_rolling), bool(self.spins_locked))

    def joint_bounds_rad(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper joint limits [RE, RS, FS, FE], rad, each shape (4,)."""
        limits = np.array([self.joint_limits_rad[j] for j in JOINTS], dtype=float)
        return limits[:, 0].copy(), limits[:, 1].copy()

    def vector(self) -> np.ndarray:
        """Model parameters as the vector ``p``, shape (len(PARAMETER_NAMES),)."""
        return np.array([self.parameters[n] for n in PARAMETER_NAMES], dtype=float)

    def replace(self, **changes: Any) -> "Platform":
        """Return a copy with model parameters (by dotted name) or fields replaced.

        Dotted names update :attr:`parameters`; other names replace dataclass fields.
        The copy is validated like a loaded description.
        """
        return self._replaced(changes)._checked()

    def with_drive_rotors(self, rotor_inertia_kg_m2: float) -> "Platform":
        """The platform whose wheel spins each carry a drive rotor, reflected through its
        gearbox: every wheel's ``inertia_kg_m2`` plus ``rotor_inertia_kg_m2``.

        This is the mass matrix of a simulation with the drive engaged, not a description
        of a wheel: the spinning assembly may exceed a wheel's bound ``m r^2`` by the
        rotors, which the copy records (:attr:`drive_rotor_inertia_kg_m2`, kept by
        :meth:`replace`); every other check of a description holds.
        """
        rotor = self.drive_rotor_inertia_kg_m2 + rotor_inertia_kg_m2
        changes: dict[str, Any] = {f"{limb}.wheel.inertia_kg_m2": self.parameters[f"{limb}.wheel.inertia_kg_m2"]
                                   + rotor_inertia_kg_m2 for limb in LIMBS}
        return self._replaced({**changes, "drive_rotor_inertia_kg_m2": rotor})._checked()

    def _checked(self) -> "Platform":
        """This platform, once :func:`dynamics.platform_checks.check_platform` has passed."""
        check_platform(self)
        return self

    def _replaced(self, changes: dict[str, Any]) -> "Platform":
        """:meth:`replace` without its check."""
        params = dict(self.parameters)
        quantities = dict(self.quantities)
        fields: dict[str, Any] = {}
        allowed = {field.name for field in dataclasses.fields(self)}
        for key, value in changes.items():
            if key not in PARAMETER_INDEX and key not in allowed:
                raise PlatformError(f"cannot replace {key!r}: it is neither a model parameter nor a platform field")
            if key in PARAMETER_INDEX or key in _FIELD_QUANTITIES:
                value = _replacement_number(key, value)
            if key == "outline_m":
                value = _outline_array(value)
            if key in PARAMETER_INDEX:
                params[key] = value
            else:
                fields[key] = value
            dotted = key if key in PARAMETER_INDEX else _FIELD_QUANTITIES.get(key)
            if dotted in quantities:
                old = quantities[dotted]
                quantities[dotted] = Quantity(value, old.provenance, old.source)
        if "spins_locked" in fields and "impact.wheel_spins" in quantities:
            old = quantities["impact.wheel_spins"]
            quantities["impact.wheel_spins"] = Quantity("locked" if fields["spins_locked"] else "free",
                                                        old.provenance, old.source)
        return dataclasses.replace(self, parameters=params, quantities=quantities, **fields)

    def lumped_mass_kg(self) -> float:
        """Sum of body and the four limbs' masses, kg."""
        p = self.parameters
        limbs = sum(p[f"{limb}.{part}.mass_kg"] for limb in LIMBS for part in (*SEGMENTS, "wheel"))
        return p["body.mass_kg"] + 2.0 * limbs


def _replacement_number(key: str, value: Any) -> float:
    """``value`` as a float, or a :class:`PlatformError` naming ``key``."""
    try:
        return float(value)
    except (TypeError, ValueError, OverflowError):
        raise PlatformError(f"replacement for {key!r} must be a number, got {value!r}") from None


def _outline_array(value: Any) -> np.ndarray:
    try:
        return np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise PlatformError(f"platform outline_m is {value!r}; it must be (k, 2) corners in metres") from None


def require_platform(value: Any, name: str = "platform") -> Platform:
    """``value`` if it is a :class:`Platform`, else a :class:`PlatformError` naming ``name``."""
    if not isinstance(value, Platform):
        raise PlatformError(f"{name} must be a Platform (see dynamics.platform.load_platform), "
                            f"got {type(value).__name__}")
    return value


def default_platform_path() -> Path:
    """Path of the built-in thesis platform description."""
    return Path(str(resources.files("admissible_energy.dynamics.descriptions.thesis_platform").joinpath("thesis_platform.toml")))


def load_platform(path: str | os.PathLike[str] | None = None) -> Platform:
    """Load and validate a platform description.

    Parameters
    ----------
    path
        TOML file; ``None`` loads the built-in thesis platform. Only regular files of at
        most :data:`MAX_PLATFORM_BYTES` are read.

    Raises
    ------
    PlatformError
        One line naming the offending field, its value and what is allowed (or why the
        file cannot be read).
    """
    path = user_path(path, "platform path", PlatformError) if path is not None else default_platform_path()
    return parse_platform(read_platform_text(path), origin=str(path))


def read_platform_text(path: Path) -> str:
    """The text of a platform file, refusing what is not a regular, small, UTF-8 file
    (:func:`dynamics.files.read_small_text`)."""
    text = read_small_text(path, "platform", MAX_PLATFORM_BYTES, PlatformError)
    refuse_half_written(path, "platform", PlatformError)
    return text


def parse_platform(text: str, origin: str = "<string>") -> Platform:
    """Parse and validate a platform description from TOML text (see :func:`load_platform`)."""
    if not isinstance(text, str):
        raise PlatformError(f"platform text must be a string of TOML, got {type(text).__name__}")
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise PlatformError(f"platform file {origin!r} is not valid TOML: {exc}") from None
    except RecursionError:
        raise PlatformError(f"platform file {origin!r} is not valid TOML: arrays or tables nested too deeply") from None
    reader = Reader(doc)
    fields = reader.fields()
    fields["outline_m"] = np.array(fields["outline_m"], dtype=float)
    platform = Platform(**fields)
    reader.reject_unknown(doc)
    check_platform(platform)
    return platform


_SECTION_ORDER = (
    "platform", "body", "rear.upper", "rear.lower", "rear.wheel",
    "front.upper", "front.lower", "front.wheel", "joint_limits", "approach", "impact", "margins",
)


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, float):
        return repr(float(f"{value:.10g}"))
    if isinstance(value, str):
        return _toml_string(value)
    return repr(value)


def _toml_string(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def to_toml(platform: Platform, header: str = "") -> str:
    """Serialise a platform description, provenance included, to TOML text.

    Parameters
    ----------
    platform
        Description to write; its :attr:`Platform.quantities` give every value and provenance.
    header
        Comment block put first (each line is prefixed with ``# ``).
    """
    lines = [f"# {line}".rstrip() for line in header.splitlines()]
    if lines:
        lines.append("")
    for section in _SECTION_ORDER:
        lines.append(f"[{section}]")
        if section == "platform":
            lines.append(f"name = {_toml_string(platform.name)}")
        for dotted, qty in platform.quantities.items():
            head, _, key = dotted.rpartition(".")
            if head == section:
                lines.append(
                    f"{key} = {{ value = {_toml_value(qty.value)}, provenance = {_toml_string(qty.provenance)}, "
                    f"source = {_toml_string(qty.source)} }}"
                )
        lines.append("")
    return "\n".join(lines)


def with_quantities(platform: Platform, updates: dict[str, Quantity], header: str = "") -> Platform:
    """A copy of ``platform`` with the given quantities (values and provenance) replaced.

    The copy goes through the TOML text and the loader, so it is validated exactly like a
    file; unknown names raise :class:`PlatformError`.
    """
    quantities = dict(platform.quantities)
    for name, qty in updates.items():
        if name not in quantities:
            raise PlatformError(f"platform field {name!r} is not a known field")
        quantities[name] = qty
    copy = dataclasses.replace(platform, quantities=quantities)
    return parse_platform(to_toml(copy, header))
