"""Values of a card's design parameters given by the user, checked against the card.

A card's ``[parameters]`` are kept symbolic in the 3-D model (the vector ``p``), so any
value can be evaluated; not every value describes a robot the card still describes.
The card states joint limits, collision shapes, inertias and margins for the robot it
was written for, so a design parameter may move within a decade of the card's value
(:data:`SCALE_RANGE`), keeping its sign.
"""

from __future__ import annotations

import math
from typing import Mapping

import numpy as np

from ..errors import InputError
from .card import RobotCard

#: Least and greatest ratio of a given value to the card's.
SCALE_RANGE = (0.1, 10.0)


def parameter_names(card: RobotCard) -> tuple[str, ...]:
    """The card's design parameters, in card order."""
    return tuple(p.name for p in card.parameters)


def check_parameter_value(card: RobotCard, name: str, value: float, option: str = "--param") -> float:
    """``value`` of the design parameter ``name``, or :class:`InputError` naming the option,
    the parameter, the value and the allowed range."""
    names = parameter_names(card)
    if name not in names:
        listed = ", ".join(names) if names else "none"
        raise InputError(f"{option} names {name[:60]!r}, not a design parameter of card {card.name!r} "
                         f"(its [parameters]: {listed})")
    stated = card.parameters[names.index(name)].value
    if not math.isfinite(value):
        raise InputError(f"{option} {name} is {value!r}; it must be a finite number")
    low, high = sorted(s * stated for s in SCALE_RANGE)
    if stated == 0.0 or not low <= value <= high:
        raise InputError(f"{option} {name} is {value:g}; allowed {low:g} to {high:g} (a decade either side of the "
                         f"card's {stated:g}, same sign: the card's limits and shapes describe that robot)")
    return float(value)


def parameter_vector(card: RobotCard, values: Mapping[str, float], option: str = "--param") -> np.ndarray:
    """The vector ``p`` (shape (n_p,)) of the card with ``values`` in place of the card's,
    each checked by :func:`check_parameter_value`."""
    p = card.parameter_vector()
    names = parameter_names(card)
    for name, value in values.items():
        checked = check_parameter_value(card, name, value, option)
        p[names.index(name)] = checked
    return p
