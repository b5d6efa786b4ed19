"""Names of the optimisation problems the toolkit poses, importable without the solvers."""

from __future__ import annotations

#: Senses of an optimisation: maximise or minimise.
OBJECTIVES: tuple[str, ...] = ("max", "min")
from admissible_energy.dynamics.indicator_names import IMPACT_INDICATORS, PLANAR_INDICATORS

#: Indicators a planar NLP can optimise: T_a, T_a-COM, T_a-ul and the predicted climb U_climb (J).
INDICATORS: tuple[str, ...] = PLANAR_INDICATORS
#: Indicators a robot card's 3-D NLP can optimise (J).
INDICATORS_3D: tuple[str, ...] = IMPACT_INDICATORS
#: Most deterministic starts one optimisation may take.
MAX_STARTS = 1000
#: Deterministic starts of a planar optimisation (the screened grid points come on top).
DEFAULT_STARTS = 8
#: Deterministic starts of a 3-D optimisation. Its landscape has more local optima and no
#: screening grid: on the thesis card at 35 deg (six terrains, differential locked and
#: unlocked) 8 starts missed the best optimum by up to 0.08 J in 5 of 12 problems; 16 and
#: 24 starts find the same optima.
DEFAULT_STARTS_3D = 16
