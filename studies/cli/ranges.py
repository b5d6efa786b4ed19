"""Grid ranges of the command line: ``START:STOP:COUNT`` (inclusive, like linspace) or one value."""

from __future__ import annotations

import math

import numpy as np

from admissible_energy.dynamics.errors import InputError
from admissible_energy.dynamics.parameters import LENGTH_RANGE_M
from admissible_energy.dynamics.plausibility import check_angle_deg

_FORM = "START:STOP:COUNT (inclusive, e.g. 20:40:5) or a single number"
#: Most values one range may hold.
MAX_COUNT = 10_000


def parse_range(text: str, option: str) -> tuple[float, ...]:
    """Values of a range argument.

    Parameters
    ----------
    text
        ``"START:STOP:COUNT"`` — ``COUNT`` evenly spaced values from ``START`` to
        ``STOP``, both included — or a single number (``COUNT = 1``).
    option
        Option name for messages, e.g. ``"--angles"``.

    Returns
    -------
    tuple of float
        The values, ascending, shape (COUNT,).

    Raises
    ------
    InputError
        One line naming the option, the value and the allowed form.
    """
    parts = [s.strip() for s in str(text).split(":")]
    if len(parts) == 1:
        return (_number(parts[0], text, option),)
    if len(parts) != 3:
        raise InputError(f"{option} is {text!r}; expected {_FORM}")
    start, stop = _number(parts[0], text, option), _number(parts[1], text, option)
    try:
        count = int(parts[2])
    except ValueError:
        raise InputError(f"{option} is {text!r}; COUNT must be a whole number, got {parts[2]!r}") from None
    if count < 1:
        raise InputError(f"{option} is {text!r}; COUNT must be at least 1, got {count}")
    if count > MAX_COUNT:
        raise InputError(f"{option} is {text!r}; COUNT must be at most {MAX_COUNT}, got {count}")
    if start > stop:
        raise InputError(f"{option} is {text!r}; START ({start:g}) must not exceed STOP ({stop:g})")
    if count == 1 and start != stop:
        raise InputError(f"{option} is {text!r}; COUNT 1 needs START == STOP (or give a single number)")
    if count > 1 and start == stop:
        raise InputError(f"{option} is {text!r}; START equals STOP, so COUNT must be 1")
    return tuple(float(v) for v in np.linspace(start, stop, count))


def parse_bounds(text: str, option: str) -> tuple[float, float]:
    """``"MIN:MAX"`` as a pair of positive numbers with ``MIN <= MAX`` (lengths in m)."""
    parts = [s.strip() for s in str(text).split(":")]
    if len(parts) != 2:
        raise InputError(f"{option} is {text!r}; expected MIN:MAX in metres, e.g. 0.057:0.109")
    lo, hi = (_number(p, text, option) for p in parts)
    if not 0.0 < lo <= hi:
        raise InputError(f"{option} is {text!r}; it needs 0 < MIN <= MAX (metres)")
    check_lengths_m((lo, hi), option)
    return lo, hi


def check_angles_deg(values: tuple[float, ...], option: str) -> tuple[float, ...]:
    """Obstacle angles in degrees, each within :data:`dynamics.parameters.ANGLE_RANGE_DEG`."""
    for v in values:
        check_angle_deg(v, f"{option} value")
    return values


def check_lengths_m(values: tuple[float, ...], option: str) -> tuple[float, ...]:
    """Link lengths in metres, each between a millimetre and ten metres."""
    lo, hi = LENGTH_RANGE_M
    for v in values:
        if not (isinstance(v, (int, float)) and not isinstance(v, bool)):
            raise InputError(f"{option} has {v!r}; link lengths must be numbers of metres")
        if not v > 0.0:
            raise InputError(f"{option} has {v:g}; link lengths must be positive numbers of metres")
        if not lo <= v <= hi:
            raise InputError(f"{option} has {v:g}; link lengths must lie in [{lo:g}, {hi:g}] m")
    return values


def _number(part: str, text: str, option: str) -> float:
    try:
        value = float(part)
    except ValueError:
        raise InputError(f"{option} is {text!r}; {part!r} is not a number (expected {_FORM})") from None
    if not math.isfinite(value):
        raise InputError(f"{option} is {text!r}; {part!r} is not a finite number")
    return value


def named_values(texts: list[str] | tuple[str, ...] | None, option: str, form: str) -> dict[str, str]:
    """Repeated ``NAME=VALUE`` options as ``{name: value text}``, in the order given.

    Raises
    ------
    InputError
        For an item without a name or ``=`` (naming ``form``), or a name given twice.
    """
    out: dict[str, str] = {}
    for text in texts or ():
        name, sep, value = text.partition("=")
        name = name.strip()
        if not sep or not name:
            raise InputError(f"{option} is {text[:60]!r}; expected {form}")
        if name in out:
            raise InputError(f"{option} names {name!r} twice; give each design parameter once")
        out[name] = value
    return out
