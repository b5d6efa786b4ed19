"""Published reference values: Table 5.1 and the contact transition of Section 5.2.

These numbers are *published*, not computed. They are the data of the calibration and
the reference column of reports; nothing computed is ever read from here. Each comes
with the precision it is printed to: a printed value stands for every value that rounds
to it (T_a to 0.01 J, so +-0.005 J; an angle to its last digit).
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
#: Half the last printed digit of Table 5.1's T_a values, J.
TA_HALF_WIDTH_J = 0.005
#: Agreement the calibrated platform is held to: T_a within this fraction of the table,
#: and optimised configurations within this in every joint of the published ones, deg.
TA_AGREEMENT = 0.01
OPTIMUM_AGREEMENT_DEG = 5.0
#: Half the last printed digit of each published joint angle [RE, RS, FS, FE], degrees.
Q_HALF_WIDTH_DEG: dict[str, tuple[float, float, float, float]] = {
    "default": (0.5, 0.5, 0.5, 0.5),
    "max": (0.5, 0.5, 0.5, 0.05),
    "min": (0.05, 0.5, 0.5, 0.5),
}

#: Section 5.2: in the neutral configuration the rear wheel-ground contact is predicted
#: active below this slope angle and inactive above it, degrees (independent of speed).
TRANSITION_ANGLE_DEG = 27.2
TRANSITION_HALF_WIDTH_DEG = 0.05
TRANSITION_SOURCE = "thesis Section 5.2 (neutral configuration, rear wheel-ground contact)"
#: Section 5.2: the range of slopes over which the neutral configuration's front
#: wheel-slope contact is predicted active and its front wheel-ground contact inactive, degrees.
NEUTRAL_CONTACT_RANGE_DEG = (20.0, 40.0)


def published(name: str) -> PublishedConfiguration:
    """The published row of configuration ``name``."""
    for row in TABLE_5_1:
        if row.name == name:
            return row
    raise KeyError(name)
