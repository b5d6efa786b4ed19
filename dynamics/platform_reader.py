"""Reading a platform description's TOML tree: every field, its kind and its provenance.

Every number is a table ``{ value = ..., provenance = ..., source = ... }``; the reader
records each field it consumes, so that anything left over is reported as unknown.
"""

from __future__ import annotations

import math
from typing import Any

from .errors import PlatformError
from .parameters import JOINTS, PARAMETER_NAMES, POSITIVE_SUFFIXES, PROVENANCES, WHEEL_SPIN_CHOICES
from .plausibility import check_joint_limits, check_margin


class Reader:
    """Reads the TOML tree of a platform, recording every field it consumes.

    Parameters
    ----------
    doc
        The parsed TOML document.
    """

    def __init__(self, doc: dict[str, Any]) -> None:
        self.doc = doc
        self.known: set[str] = set()
        self.quantities: dict[str, Any] = {}

    def quantity(self, dotted: str, kind: str = "number") -> Any:
        """The value of the field ``dotted`` (checked to be of ``kind``), recording its provenance."""
        from .platform import Quantity

        node = self._node(dotted)
        for key in node:
            if key not in ("value", "provenance", "source"):
                raise PlatformError(
                    f"platform field {dotted!r} has unknown key {key!r}; allowed: value, provenance, source"
                )
        for key in ("value", "provenance", "source"):
            if key not in node:
                raise PlatformError(f"platform field {dotted}.{key} is missing")
        provenance, source = node["provenance"], node["source"]
        if not isinstance(provenance, str) or provenance not in PROVENANCES:
            raise PlatformError(
                f"platform field {dotted}.provenance is {provenance!r}; allowed: {', '.join(PROVENANCES)}"
            )
        if not isinstance(source, str) or not source.strip():
            raise PlatformError(f"platform field {dotted}.source must be a non-empty string, got {source!r}")
        value = check_kind(dotted, node["value"], kind)
        self.quantities[dotted] = Quantity(value, provenance, source)
        return value

    def _node(self, dotted: str) -> dict[str, Any]:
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
                f"got {_short(node)}"
            )
        return node

    def text(self, dotted: str) -> str:
        """A plain string field (not a quantity), such as the platform's name."""
        section, key = dotted.split(".")
        table = self.doc.get(section, {})
        value = table.get(key) if isinstance(table, dict) else None
        self.known.update({section, dotted})
        if not isinstance(value, str) or not value.strip():
            raise PlatformError(f"platform field {dotted!r} must be a non-empty string, got {_short(value)}")
        if len(value.splitlines()) != 1 or not value.isprintable():
            raise PlatformError(f"platform field {dotted!r} must be one line of printable text, got {_short(value)}")
        return value

    def fields(self) -> dict[str, Any]:
        """Keyword arguments of :class:`dynamics.platform.Platform` read from the tree."""
        params = {name: self.quantity(name) for name in PARAMETER_NAMES}
        limits = {}
        for joint in JOINTS:
            lo, hi = self.quantity(f"joint_limits.{joint}_deg", kind="pair")
            limits[joint] = (math.radians(lo), math.radians(hi))
        spins = self.quantity("impact.wheel_spins", kind="spins")
        return dict(
            name=self.text("platform.name"),
            parameters=params,
            total_mass_kg=self.quantity("platform.total_mass_kg"),
            track_width_m=self.quantity("platform.track_width_m"),
            link_radius_m=self.quantity("platform.link_radius_m"),
            outline_m=self.quantity("body.outline_m", kind="points"),
            joint_limits_rad=limits,
            speed_m_s=self.quantity("approach.speed_m_s"),
            wheels_rolling=self.quantity("approach.wheels_rolling", kind="bool"),
            spins_locked=spins == "locked",
            stability_margin_m=self.quantity("margins.stability_m"),
            collision_margin_m=self.quantity("margins.collision_m"),
            quantities=self.quantities,
        )

    def reject_unknown(self, node: dict[str, Any], prefix: str = "") -> None:
        """Raise :class:`PlatformError` for the first field of ``node`` that was not read."""
        for key, child in node.items():
            dotted = f"{prefix}{key}"
            if dotted in self.quantities:
                continue
            if dotted not in self.known:
                raise PlatformError(f"platform field {_short(dotted)} is not a known field")
            if isinstance(child, dict):
                self.reject_unknown(child, dotted + ".")


def _short(value: Any, limit: int = 80) -> str:
    """``repr(value)``, cut to ``limit`` characters so that an error stays one short line."""
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def is_number(x: Any) -> bool:
    """Whether ``x`` is a finite int or float (not a bool)."""
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        return False
    try:
        return math.isfinite(x)
    except OverflowError:  # an integer beyond the range of floats
        return False


def check_kind(dotted: str, value: Any, kind: str) -> Any:
    """``value`` checked (and converted) for a field of ``kind``; :class:`PlatformError` otherwise.

    Kinds: ``number`` (finite; sign rules by the field's unit suffix), ``bool``, ``pair``
    (joint limits in degrees, ``[lower, upper]`` inside [-180, 180]), ``points`` (outline
    corners ``[[x, z], ...]`` in metres) and ``spins`` (one of
    :data:`dynamics.parameters.WHEEL_SPIN_CHOICES`).
    """
    if kind == "number":
        return _check_number(dotted, value)
    if kind == "bool":
        if not isinstance(value, bool):
            raise PlatformError(f"platform field {dotted}.value must be true or false, got {_short(value)}")
        return value
    if kind == "pair":
        return _check_limits(dotted, value)
    if kind == "points":
        ok = isinstance(value, list) and len(value) >= 1
        ok = ok and all(isinstance(pt, list) and len(pt) == 2 and all(is_number(x) for x in pt) for pt in value)
        if not ok:
            raise PlatformError(
                f"platform field {dotted}.value must be a list of [x, z] points in metres, got {_short(value)}")
        return [[float(x) for x in pt] for pt in value]
    if kind == "spins":
        if value not in WHEEL_SPIN_CHOICES:
            raise PlatformError(
                f"platform field {dotted}.value is {_short(value)}; allowed: {', '.join(WHEEL_SPIN_CHOICES)}")
        return value
    raise AssertionError(kind)


def _check_number(dotted: str, value: Any) -> float:
    if not is_number(value):
        raise PlatformError(f"platform field {dotted}.value must be a finite number, got {_short(value)}")
    value = float(value)
    if dotted.endswith((*POSITIVE_SUFFIXES, "speed_m_s", "track_width_m")) and value <= 0.0:
        raise PlatformError(f"platform field {dotted}.value is {value}; it must be positive")
    if dotted.startswith("margins."):
        check_margin(f"platform field {dotted}.value", value, PlatformError)
    return value


def _check_limits(dotted: str, value: Any) -> list[float]:
    if not (isinstance(value, list) and len(value) == 2 and all(is_number(x) for x in value)):
        raise PlatformError(f"platform field {dotted}.value must be [lower, upper] in degrees, got {_short(value)}")
    lo, hi = check_joint_limits(f"platform field {dotted}.value", float(value[0]), float(value[1]), error=PlatformError)
    return [lo, hi]
