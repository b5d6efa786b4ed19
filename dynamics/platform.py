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
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from .errors import PlatformError

PROVENANCES = ("published", "estimated", "calibrated")
LIMBS = ("rear", "front")
SEGMENTS = ("upper", "lower")
JOINTS = ("RE", "RS", "FS", "FE")

_LINK_FIELDS = ("length_m", "mass_kg", "com_m", "inertia_kg_m2")
_WHEEL_FIELDS = ("radius_m", "mass_kg", "inertia_kg_m2")
_BODY_FIELDS = (
    "mass_kg",
    "com_x_m",
    "com_z_m",
    "pitch_inertia_kg_m2",
    "rear_shoulder_x_m",
    "front_shoulder_x_m",
    "shoulder_z_m",
)

#: Names of the model parameters, in the order of the parameter vector ``p`` that the
#: symbolic model takes. SI units, as the suffixes say.
PARAMETER_NAMES: tuple[str, ...] = (
    *(f"body.{f}" for f in _BODY_FIELDS),
    *(
        name
        for limb in LIMBS
        for name in (
            *(f"{limb}.{seg}.{f}" for seg in SEGMENTS for f in _LINK_FIELDS),
            *(f"{limb}.wheel.{f}" for f in _WHEEL_FIELDS),
        )
    ),
)
PARAMETER_INDEX: dict[str, int] = {name: i for i, name in enumerate(PARAMETER_NAMES)}

#: Platform fields that mirror a quantity of the description, so replace() keeps both in step.
_FIELD_QUANTITIES = {
    "speed_m_s": "approach.speed_m_s",
    "stability_margin_m": "margins.stability_m",
    "collision_margin_m": "margins.collision_m",
    "total_mass_kg": "platform.total_mass_kg",
    "track_width_m": "platform.track_width_m",
}
_POSITIVE_SUFFIXES = ("mass_kg", "inertia_kg_m2", "length_m", "radius_m")
_TOTAL_MASS_TOLERANCE_KG = 1e-3


@dataclasses.dataclass(frozen=True)
class Quantity:
    """A number with its provenance.

    Attributes
    ----------
    value
        The number, in the unit its name states (or a list of numbers).
    provenance
        ``"published"``, ``"estimated"`` or ``"calibrated"``.
    source
        Where the number comes from.
    """

    value: Any
    provenance: str
    source: str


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
    stability_margin_m
        Horizontal margin kept between the vehicle COM and each wheel contact point.
    collision_margin_m
        Clearance kept between the terrain and every non-wheel point of the robot.
    quantities
        Every number of the description with its provenance, by dotted name.
    """

    name: str
    parameters: dict[str, float]
    total_mass_kg: float
    track_width_m: float
    outline_m: np.ndarray
    joint_limits_rad: dict[str, tuple[float, float]]
    speed_m_s: float
    wheels_rolling: bool
    stability_margin_m: float
    collision_margin_m: float
    quantities: dict[str, Quantity]

    def vector(self) -> np.ndarray:
        """Model parameters as the vector ``p``, shape (len(PARAMETER_NAMES),)."""
        return np.array([self.parameters[n] for n in PARAMETER_NAMES], dtype=float)

    def replace(self, **changes: Any) -> "Platform":
        """Return a copy with model parameters (by dotted name) or fields replaced.

        Dotted names update :attr:`parameters`; other names replace dataclass fields.
        The copy is validated like a loaded description.
        """
        params = dict(self.parameters)
        quantities = dict(self.quantities)
        fields: dict[str, Any] = {}
        allowed = {field.name for field in dataclasses.fields(self)}
        for key, value in changes.items():
            if key not in PARAMETER_INDEX and key not in allowed:
                raise PlatformError(f"cannot replace {key!r}: it is neither a model parameter nor a platform field")
            if key in PARAMETER_INDEX or key in _FIELD_QUANTITIES:
                value = _replacement_number(key, value)
            if key in PARAMETER_INDEX:
                params[key] = value
            else:
                fields[key] = value
            dotted = key if key in PARAMETER_INDEX else _FIELD_QUANTITIES.get(key)
            if dotted in quantities:
                old = quantities[dotted]
                quantities[dotted] = Quantity(value, old.provenance, old.source)
        copy = dataclasses.replace(self, parameters=params, quantities=quantities, **fields)
        _check_physics(copy)
        return copy

    def lumped_mass_kg(self) -> float:
        """Sum of body and the four limbs' masses, kg."""
        p = self.parameters
        limbs = sum(p[f"{limb}.{part}.mass_kg"] for limb in LIMBS for part in (*SEGMENTS, "wheel"))
        return p["body.mass_kg"] + 2.0 * limbs


def _replacement_number(key: str, value: Any) -> float:
    """``value`` as a float, or a :class:`PlatformError` naming ``key``."""
    try:
        return float(value)
    except (TypeError, ValueError):
        raise PlatformError(f"replacement for {key!r} must be a number, got {value!r}") from None


def default_platform_path() -> Path:
    """Path of the built-in thesis platform description."""
    return Path(str(resources.files("dynamics.platforms").joinpath("thesis_platform.toml")))


def load_platform(path: str | Path | None = None) -> Platform:
    """Load and validate a platform description.

    Parameters
    ----------
    path
        TOML file; ``None`` loads the built-in thesis platform.

    Raises
    ------
    PlatformError
        One line naming the offending field, its value and what is allowed.
    """
    path = Path(path) if path is not None else default_platform_path()
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise PlatformError(f"platform file {str(path)!r} cannot be read: {exc.strerror}") from None
    except UnicodeDecodeError as exc:
        raise PlatformError(f"platform file {str(path)!r} is not UTF-8 text (byte {exc.start} cannot be decoded)") from None
    return parse_platform(text, origin=str(path))


def parse_platform(text: str, origin: str = "<string>") -> Platform:
    """Parse and validate a platform description from TOML text (see :func:`load_platform`)."""
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise PlatformError(f"platform file {origin!r} is not valid TOML: {exc}") from None
    except RecursionError:
        raise PlatformError(f"platform file {origin!r} is not valid TOML: arrays or tables nested too deeply") from None
    reader = _Reader(doc)
    platform = reader.platform()
    reader.reject_unknown(doc, "")
    _check_physics(platform)
    return platform


class _Reader:
    """Reads the TOML tree, recording every field it consumes."""

    def __init__(self, doc: dict[str, Any]) -> None:
        self.doc = doc
        self.known: set[str] = set()
        self.quantities: dict[str, Quantity] = {}

    def quantity(self, dotted: str, kind: str = "number") -> Any:
        node: Any = self.doc
        parts = dotted.split(".")
        for i, part in enumerate(parts):
            if not isinstance(node, dict) or part not in node:
                raise PlatformError(f"platform field {dotted!r} is missing")
            node = node[part]
            self.known.add(".".join(parts[: i + 1]))
        if not isinstance(node, dict):
            raise PlatformError(
                f"platform field {dotted!r} must be a table {{ value = ..., provenance = ..., source = ... }}, "
                f"got {node!r}"
            )
        for key in node:
            if key not in ("value", "provenance", "source"):
                raise PlatformError(
                    f"platform field {dotted!r} has unknown key {key!r}; allowed: value, provenance, source"
                )
        for key in ("value", "provenance", "source"):
            if key not in node:
                raise PlatformError(f"platform field {dotted}.{key} is missing")
        provenance, source = node["provenance"], node["source"]
        if provenance not in PROVENANCES:
            raise PlatformError(
                f"platform field {dotted}.provenance is {provenance!r}; allowed: {', '.join(PROVENANCES)}"
            )
        if not isinstance(source, str) or not source.strip():
            raise PlatformError(f"platform field {dotted}.source must be a non-empty string, got {source!r}")
        value = _check_kind(dotted, node["value"], kind)
        self.quantities[dotted] = Quantity(value, provenance, source)
        return value

    def text(self, dotted: str) -> str:
        section, key = dotted.split(".")
        table = self.doc.get(section, {})
        value = table.get(key) if isinstance(table, dict) else None
        self.known.update({section, dotted})
        if not isinstance(value, str) or not value.strip():
            raise PlatformError(f"platform field {dotted!r} must be a non-empty string, got {value!r}")
        return value

    def platform(self) -> Platform:
        params = {name: self.quantity(name) for name in PARAMETER_NAMES}
        limits = {}
        for joint in JOINTS:
            lo, hi = self.quantity(f"joint_limits.{joint}_deg", kind="pair")
            if not lo < hi:
                raise PlatformError(
                    f"platform field joint_limits.{joint}_deg is [{lo}, {hi}]; the lower limit must be below the upper"
                )
            limits[joint] = (math.radians(lo), math.radians(hi))
        return Platform(
            name=self.text("platform.name"),
            parameters=params,
            total_mass_kg=self.quantity("platform.total_mass_kg"),
            track_width_m=self.quantity("platform.track_width_m"),
            outline_m=np.array(self.quantity("body.outline_m", kind="points"), dtype=float),
            joint_limits_rad=limits,
            speed_m_s=self.quantity("approach.speed_m_s"),
            wheels_rolling=self.quantity("approach.wheels_rolling", kind="bool"),
            stability_margin_m=self.quantity("margins.stability_m"),
            collision_margin_m=self.quantity("margins.collision_m"),
            quantities=self.quantities,
        )

    def reject_unknown(self, node: dict[str, Any], prefix: str) -> None:
        for key, child in node.items():
            dotted = f"{prefix}{key}"
            if dotted in self.quantities:
                continue
            if dotted not in self.known:
                raise PlatformError(f"platform field {dotted!r} is not a known field")
            if isinstance(child, dict):
                self.reject_unknown(child, dotted + ".")


def _check_kind(dotted: str, value: Any, kind: str) -> Any:
    def is_number(x: Any) -> bool:
        if isinstance(x, bool) or not isinstance(x, (int, float)):
            return False
        try:
            return math.isfinite(x)
        except OverflowError:  # an integer beyond the range of floats
            return False

    if kind == "number":
        if not is_number(value):
            raise PlatformError(f"platform field {dotted}.value must be a finite number, got {value!r}")
        value = float(value)
        if dotted.endswith(_POSITIVE_SUFFIXES) and value <= 0.0:
            raise PlatformError(f"platform field {dotted}.value is {value}; it must be positive")
        if dotted.endswith(("speed_m_s", "track_width_m")) and value <= 0.0:
            raise PlatformError(f"platform field {dotted}.value is {value}; it must be positive")
        if dotted.startswith("margins.") and value < 0.0:
            raise PlatformError(f"platform field {dotted}.value is {value}; it must be zero or positive")
        return value
    if kind == "bool":
        if not isinstance(value, bool):
            raise PlatformError(f"platform field {dotted}.value must be true or false, got {value!r}")
        return value
    if kind == "pair":
        if not (isinstance(value, list) and len(value) == 2 and all(is_number(x) for x in value)):
            raise PlatformError(f"platform field {dotted}.value must be [lower, upper] in degrees, got {value!r}")
        return [float(x) for x in value]
    if kind == "points":
        ok = isinstance(value, list) and len(value) >= 1
        ok = ok and all(isinstance(pt, list) and len(pt) == 2 and all(is_number(x) for x in pt) for pt in value)
        if not ok:
            raise PlatformError(f"platform field {dotted}.value must be a list of [x, z] points in metres, got {value!r}")
        return value
    raise AssertionError(kind)


def _check_physics(platform: Platform) -> None:
    """Cross-field checks: positivity, link COMs on their links, consistent total mass."""
    _check_fields(platform)
    p = platform.parameters
    for name in PARAMETER_NAMES:
        if not math.isfinite(p[name]):
            raise PlatformError(f"platform parameter {name!r} is {p[name]}; it must be a finite number")
        if name.endswith(_POSITIVE_SUFFIXES) and not p[name] > 0.0:
            raise PlatformError(f"platform parameter {name!r} is {p[name]}; it must be positive")
    for limb in LIMBS:
        for seg in SEGMENTS:
            com, length = p[f"{limb}.{seg}.com_m"], p[f"{limb}.{seg}.length_m"]
            if not 0.0 <= com <= length:
                raise PlatformError(
                    f"platform parameter {limb}.{seg}.com_m is {com}; it must lie on the link, in [0, {length}]"
                )
    if not p["body.rear_shoulder_x_m"] < p["body.front_shoulder_x_m"]:
        raise PlatformError(
            f"platform parameter body.rear_shoulder_x_m ({p['body.rear_shoulder_x_m']}) must be behind "
            f"body.front_shoulder_x_m ({p['body.front_shoulder_x_m']})"
        )
    lumped = platform.lumped_mass_kg()
    if abs(lumped - platform.total_mass_kg) > _TOTAL_MASS_TOLERANCE_KG:
        raise PlatformError(
            f"platform masses add up to {lumped:.4f} kg but platform.total_mass_kg is "
            f"{platform.total_mass_kg:.4f} kg; they must agree within {_TOTAL_MASS_TOLERANCE_KG} kg"
        )


def _check_fields(platform: Platform) -> None:
    """Checks of the non-parameter fields, which :meth:`Platform.replace` may change."""
    for name in ("total_mass_kg", "track_width_m", "speed_m_s"):
        value = getattr(platform, name)
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0.0):
            raise PlatformError(f"platform {name} is {value!r}; it must be a positive number")
    for name in ("stability_margin_m", "collision_margin_m"):
        value = getattr(platform, name)
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0.0):
            raise PlatformError(f"platform {name} is {value!r}; it must be zero or a positive number")
    if not isinstance(platform.wheels_rolling, (bool, np.bool_)):
        raise PlatformError(f"platform wheels_rolling is {platform.wheels_rolling!r}; it must be True or False")
    for joint in JOINTS:
        lo, hi = platform.joint_limits_rad.get(joint, (math.nan, math.nan))
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise PlatformError(f"platform joint limits of {joint} are ({lo}, {hi}) rad; need finite lower < upper")
    try:
        outline = np.asarray(platform.outline_m, dtype=float)
    except (TypeError, ValueError):
        raise PlatformError(f"platform outline_m is {platform.outline_m!r}; it must be (k, 2) corners in metres") from None
    if outline.ndim != 2 or outline.shape[0] < 1 or outline.shape[1] != 2 or not np.all(np.isfinite(outline)):
        raise PlatformError(f"platform outline_m has shape {outline.shape}; it must be finite (k, 2) corners, k >= 1")


_SECTION_ORDER = (
    "platform", "body", "rear.upper", "rear.lower", "rear.wheel",
    "front.upper", "front.lower", "front.wheel", "joint_limits", "approach", "margins",
)


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, float):
        return repr(float(f"{value:.10g}"))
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
