"""The names of the indicators a planar configuration NLP can optimise, in one place.

Importable without CasADi: the command line lists them as choices before it loads a model.
"""

from __future__ import annotations

#: Impact indicators (J): T_a, T_a-COM, T_a-ul (thesis 4.4).
IMPACT_INDICATORS: tuple[str, ...] = ("Ta", "Ta_com", "Ta_ul")
#: The predicted driven climb energy U_climb (J) of :mod:`dynamics.climb_indicator`.
CLIMB = "climb"
#: Every indicator a planar NLP (optimise, sweep, design) and the batch evaluation take.
PLANAR_INDICATORS: tuple[str, ...] = IMPACT_INDICATORS + (CLIMB,)
