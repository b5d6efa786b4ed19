"""The planar configuration NLPs' definitions: the planar model through :mod:`optim.nlp_builder`.

:mod:`optim.nlp` keeps what is built here on disk (keyed on the code and these functions'
arguments), so a process calls them only where its cache has no entry. The NLP parameter
vector ``P`` (:func:`nlp_parameter_layout`) carries everything numeric: slope angle,
speed, objective sense, platform parameters, margins and body outline. The model is
:class:`dynamics.contact_model.PlanarModel`, one fixed active ground set per NLP; what is
planar here are the decision variables (:class:`PlanarDecision`) and the assembly of the
toolkit's constraint families on the platform's points (:class:`PlanarConstraints`).
"""

from __future__ import annotations

import dataclasses
from typing import Any, Mapping

import casadi as ca

from admissible_energy.constraints import TerrainMargins, all_constraints, families
from admissible_energy.constraints.families import defined_constraints
from admissible_energy.dynamics.contact_model import LINK_RADIUS, ContactSets, ImpactExpressions, PlanarModel
from admissible_energy.dynamics.jit import register_cache
from admissible_energy.dynamics.platform import LIMBS, PARAMETER_INDEX, PARAMETER_NAMES, ImpactConvention, Platform
from admissible_energy.dynamics.symbolic_indicators import ACTIVE_SETS, symbolic_indicators

from .nlp_builder import Built, build, margin_slots, nlp_definition, parameter_layout, per_registry

N_PARAMS = len(PARAMETER_NAMES)
DESIGN_LENGTHS = ("upper", "lower")


#: The contact sets of a planar NLP: the front wheel meets the slope; ``active`` set per NLP.
SLOPE_WHEELS = ("front",)


#: Per outline size: the family registry it was laid out from and the layout (read on every solve).
_LAYOUTS: dict[int, tuple[tuple, dict[str, slice]]] = {}


def nlp_parameter_layout(n_corners: int) -> dict[str, slice]:
    """Slices of the NLP parameter vector ``P`` (:func:`optim.nlp_builder.parameter_layout`
    of the planar model), laid out again whenever the family registry changes."""
    cached = _LAYOUTS.get(n_corners)
    if cached is None or cached[0] is not families.FAMILIES:
        layout = parameter_layout(PlanarModel(n_corners), ContactSets(SLOPE_WHEELS, (False, False)))
        cached = _LAYOUTS[n_corners] = (families.FAMILIES, layout)
    return dict(cached[1])


register_cache(_LAYOUTS.clear)


def design_parameters(p: ca.SX, lengths: ca.SX) -> ca.SX:
    """Parameters ``p`` with the upper and lower link lengths of both limbs set to
    ``lengths = [upper, lower]`` (m), link COMs scaled along."""
    out = ca.SX(p)
    for limb in LIMBS:
        for k, seg in enumerate(DESIGN_LENGTHS):
            i_len, i_com = PARAMETER_INDEX[f"{limb}.{seg}.length_m"], PARAMETER_INDEX[f"{limb}.{seg}.com_m"]
            out[i_com] = p[i_com] / p[i_len] * lengths[k]
            out[i_len] = lengths[k]
    return out


@dataclasses.dataclass(frozen=True)
class PlanarDecision:
    """The planar decision variables: the joint angles [RE, RS, FS, FE] (rad), then in
    ``design`` mode the (upper, lower) link lengths (m), which set the design parameters."""

    design: bool

    def __call__(self, P: ca.SX, layout: Mapping[str, slice]) -> tuple[ca.SX, ca.SX, ca.SX]:
        p = P[layout["p"]]
        q = ca.SX.sym("q", 4)
        x = q
        if self.design:
            lengths = ca.SX.sym("lengths", 2)
            x = ca.vertcat(q, lengths)
            p = design_parameters(p, lengths)
        return x, q, p


@dataclasses.dataclass(frozen=True)
class PlanarConstraints:
    """Stability and terrain clearance on the platform's world points (>= 0 when met), the
    margins those of the families (:mod:`constraints.terrain`, :mod:`constraints.stability`)."""

    n_corners: int
    blocks: tuple = ()

    def __call__(self, e: ImpactExpressions, P: ca.SX, layout: Mapping[str, slice], kept: Mapping[str, Any]
                 ) -> dict[str, Any]:
        p = e.data["p"]
        radii = (p[PARAMETER_INDEX["rear.wheel.radius_m"]], p[PARAMETER_INDEX["front.wheel.radius_m"]])
        margins = TerrainMargins.of(kept, P[layout[LINK_RADIUS]][0])
        return all_constraints(e.points, e.angle, radii, margins, self.n_corners)


@per_registry(8)
def model_expressions(n_corners: int, design: bool, rolling: bool) -> dict:
    """Symbols and model expressions every active set's NLP (and the screening grid) shares:
    ``x``, ``P``, ``p``, ``M``, ``A``, ``v1``, ``points``, ``pose``, and ``built`` (the
    :class:`optim.nlp_builder.Built`), built once per state of the family registry (whose
    margins decide the parameter layout), so the four NLPs of a problem cost one model build."""
    model = PlanarModel(n_corners, ImpactConvention(wheels_rolling=rolling))
    built = build(model, PlanarDecision(design), ContactSets(SLOPE_WHEELS))
    e = built.expressions
    return {"x": built.x, "P": built.P, "p": e.data["p"], "M": e.M, "A": e.A, "v1": e.v1, "points": e.points,
            "pose": e.data["pose"], "built": built}


def _shared(n_corners: int, design: bool, rolling: bool) -> Built:
    """:func:`model_expressions`' build."""
    return model_expressions(n_corners, design, rolling)["built"]


def terrain_constraints(model: dict, n_corners: int) -> dict[str, ca.SX]:
    """Stability and collision constraints (>= 0 when met) of :func:`model_expressions`,
    slope angle and margins from the NLP parameters ``P``, and those of the families with
    their own definitions (:func:`constraints.families.defined_constraints`, symbolic)."""
    P, e = model["P"], model["built"].expressions
    layout = nlp_parameter_layout(n_corners)
    kept = {family: P[layout[slot]][0] for family, slot in margin_slots(Platform).items()}
    out = PlanarConstraints(n_corners)(e, P, layout, kept)
    out.update(defined_constraints(e.points, e.angle, True, kept))
    return out


def problem_definition(indicator: str, active: tuple[bool, bool], n_corners: int, design: bool,
                       convention: ImpactConvention) -> ca.Function:
    """Build the NLP of :func:`optim.nlp.build_nlp` (:func:`optim.nlp_builder.nlp_definition`
    of the planar model): ``(x, P) -> (f, value, g_1, ..., g_m)``, ``f = -sense * value`` the
    objective, ``value`` the indicator (J) and each constraint (``>= 0`` when met) an output
    named after it, the active set's sign conditions (``lcp_...``) last."""
    built = _shared(n_corners, design, convention.wheels_rolling)
    return nlp_definition(PlanarModel(n_corners, convention), PlanarDecision(design), PlanarConstraints(n_corners),
                          indicator, ContactSets(SLOPE_WHEELS, (bool(active[0]), bool(active[1]))), built)


def sign_conditions_definition(n_corners: int, design: bool, convention: ImpactConvention) -> ca.Function:
    """``(x, P) -> s``, shape (4,), of :func:`optim.nlp.sign_function`, built symbolically: the
    smallest LCP sign condition of each candidate active set."""
    built = _shared(n_corners, design, convention.wheels_rolling)
    x, P, e = built.x, built.P, built.expressions
    smallest = []
    for active in ACTIVE_SETS:
        sym = symbolic_indicators(e.M, e.A, e.v1, e.data["pose"], e.com, e.angle, e.mass, active, (),
                                  convention.spins_locked)
        smallest.append(ca.mmin(ca.vertcat(*sym.sign_conditions.values())))
    return ca.Function("sign_conditions", [x, P], [ca.vertcat(*smallest)], {"cse": True})
