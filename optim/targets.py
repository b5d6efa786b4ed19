"""Published reference values: Table 5.1 of the source thesis.

These numbers are *published*, not computed. They are the targets of the calibration
and the reference column of reports; nothing computed is ever read from here.
"""

from __future__ import annotations

import dataclasses

SOURCE = "thesis Table 5.1 (Section 5.1)"


@dataclasses.dataclass(frozen=True)
class PublishedConfiguration:
    """One row of Table 5.1.

    Attributes
    ----------
    name
        ``"default"``, ``"max"`` or ``"min"``.
    q_deg
        Published joint angles [RE, RS, FS, FE], degrees.
    Ta_J
        Published T_a by slope angle in degrees, J.
    """

    name: str
    q_deg: tuple[float, float, float, float]
    Ta_J: dict[float, float]


TABLE_5_1: tuple[PublishedConfiguration, ...] = (
    PublishedConfiguration("default", (45.0, 45.0, -45.0, -45.0), {25.0: 3.64, 35.0: 3.06}),
    PublishedConfiguration("max", (85.0, 70.0, -16.0, 7.7), {25.0: 3.84, 35.0: 3.49}),
    PublishedConfiguration("min", (20.5, 72.0, -72.0, -62.0), {25.0: 3.39, 35.0: 2.76}),
)
#: Slope angle at which the thesis optimised the configurations, degrees.
OPTIMISATION_ANGLE_DEG = 40.0
TABLE_ANGLES_DEG = (25.0, 35.0)


def published(name: str) -> PublishedConfiguration:
    """The published row of configuration ``name``."""
    for row in TABLE_5_1:
        if row.name == name:
            return row
    raise KeyError(name)
