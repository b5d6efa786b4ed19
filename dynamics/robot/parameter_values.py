"""Values of a card's design parameters given by the user, checked against the card.

A card's ``[parameters]`` are kept symbolic in the 3-D model (the vector ``p``), so any
value can be evaluated; not every value describes a robot the card still describes.
The card states joint limits, collision shapes, inertias and margins for the robot it
was written for, so a design parameter may move within a decade of the card's value
(:data:`SCALE_RANGE`), keeping its sign; and a design must still describe wheels that
can exist: a radius or mass that a parameter sets leaves each wheel's spin inertia at most
``m r^2`` (:func:`check_wheels`), as the card reader checks the card's own values.
"""

from __future__ import annotations

import math
from typing import Mapping

import numpy as np

from ..errors import InputError
from ..plausibility import check_spin_inertia
from .card import RobotCard
from .card_wheels import spin_moment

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
    check_wheels(card, dict(zip(names, p)), option)
    return p


def check_wheels(card: RobotCard, values: Mapping[str, float], option: str = "--param") -> None:
    """Each wheel's spin inertia at most ``m r^2`` with the radii and masses that the design
    parameters ``values`` (every parameter of the card, by name) set; :class:`InputError`
    naming the option, the wheel and the bound otherwise."""
    for wheel in card.wheels:
        radius, mass = wheel.radius_m, card.urdf.links[wheel.link].mass
        for parameter in card.parameters:
            for address, factor in parameter.targets:
                if address == f"wheel.{wheel.name}.radius":
                    radius = factor * values[parameter.name]
                elif address == f"link.{wheel.link}.mass":
                    mass = factor * values[parameter.name]
        shown = ", ".join(f"{n} = {v:g}" for n, v in values.items())
        check_spin_inertia(f"{option} ({shown}): the spin inertia of wheel {wheel.name!r}", spin_moment(card.urdf, wheel.link, np.array(wheel.axis)),
                           mass, radius)
