"""Published results of the thesis's experiments (Sections 5.2-5.4), the reference the
simulated study is set beside. These numbers are *published*, not computed."""

from __future__ import annotations

SOURCE = "thesis Sections 5.2-5.4 (experiments with the physical robot)"

#: Slope angle above which the impact model predicts the rear wheel to lift (neutral configuration), degrees.
TRANSITION_ANGLE_DEG = 27.2
#: High-speed video: the rear wheel stays on the ground at these angles, degrees ...
REAR_STAYS_DEG = (23.0, 25.0)
#: ... and lifts at these.
REAR_LIFTS_DEG = (30.0, 35.0, 40.0)

#: Average error of the measured energy after impact against each indicator (5.3), fraction.
IMPACT_ERRORS = {"T_a": 0.087, "T_a-ul": 0.1255, "T_a-COM": 0.174}

#: Correlations over the nine averaged runs of 5.4: (indicator, height energy) -> R^2 or a description.
#: The thesis's W_f is the wheel work summed over the whole run (its U_g - W_f is always negative).
MANOEUVRE_CORRELATIONS: dict[tuple[str, str], str] = {
    ("T_a", "U_g"): "only mildly positive",
    ("T_a", "U_g - W_f (whole run)"): "R^2 = 0.920",
    ("T_a-COM", "U_g"): "R^2 = 0.921",
    ("T_a-COM", "U_g - W_f (whole run)"): "none",
    ("T_a-ul", "U_g"): "weaker than T_a-COM",
    ("T_a-ul", "U_g - W_f (whole run)"): "none",
}
