"""The configuration NLPs' symbolic construction: model expressions, constraints, definitions.

:mod:`optim.nlp` keeps what is built here on disk (keyed on the code and these functions'
arguments), so a process calls them only where its cache has no entry. The NLP parameter
vector ``P`` (:func:`nlp_parameter_layout`) carries everything numeric: slope angle,
speed, objective sense, platform parameters, margins and body outline.
"""

from __future__ import annotations

import functools

import casadi as ca

from admissible_energy.constraints import TerrainMargins, all_constraints
from admissible_energy.constraints.families import defined_constraints
from admissible_energy.dynamics.model import contact_pose, symbolic_impact_data, total_mass, world_points
from admissible_energy.dynamics.platform import LIMBS, PARAMETER_INDEX, PARAMETER_NAMES, ImpactConvention
from admissible_energy.dynamics.climb_indicator import symbolic_climb
from admissible_energy.dynamics.indicator_names import CLIMB
from admissible_energy.dynamics.symbolic_indicators import symbolic_indicators

N_PARAMS = len(PARAMETER_NAMES)
DESIGN_LENGTHS = ("upper", "lower")


def nlp_parameter_layout(n_corners: int) -> dict[str, slice]:
    """Slices of the NLP parameter vector ``P``."""
    layout = {"theta": slice(0, 1), "speed": slice(1, 2), "sense": slice(2, 3)}
    layout["p"] = slice(3, 3 + N_PARAMS)
    start = 3 + N_PARAMS
    layout["stability_m"] = slice(start, start + 1)
    layout["collision_m"] = slice(start + 1, start + 2)
    layout["outline"] = slice(start + 2, start + 2 + 2 * n_corners)
    return layout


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


@functools.lru_cache(maxsize=8)
def model_expressions(n_corners: int, design: bool, rolling: bool) -> dict:
    """Symbols and model expressions every active set's NLP (and the screening grid) shares:
    ``x``, ``P``, ``p``, ``M``, ``A``, ``v1``, ``points``, ``pose`` (built once, so the four
    NLPs of a problem cost one model build)."""
    layout = nlp_parameter_layout(n_corners)
    P = ca.SX.sym("P", layout["outline"].stop)
    p = P[layout["p"]]
    q = ca.SX.sym("q", 4)
    x = q
    if design:
        lengths = ca.SX.sym("lengths", 2)
        x = ca.vertcat(q, lengths)
        p = design_parameters(p, lengths)
    outline_flat = P[layout["outline"]]
    outline = [(outline_flat[2 * i], outline_flat[2 * i + 1]) for i in range(n_corners)]
    M, A, v1 = symbolic_impact_data(q, p, P[0], P[1], rolling)
    return {"x": x, "P": P, "p": p, "M": M, "A": A, "v1": v1, "points": world_points(q, p, outline),
            "pose": contact_pose(q, p)}


def terrain_constraints(model: dict, n_corners: int) -> dict[str, ca.SX]:
    """Stability and collision constraints (>= 0 when met) of :func:`model_expressions`,
    slope angle and margins from the NLP parameters ``P``, and those of the families with
    their own definitions (:func:`constraints.families.defined_constraints`, symbolic)."""
    P, p = model["P"], model["p"]
    layout = nlp_parameter_layout(n_corners)
    radii = (p[PARAMETER_INDEX["rear.wheel.radius_m"]], p[PARAMETER_INDEX["front.wheel.radius_m"]])
    margins = TerrainMargins(P[layout["stability_m"]][0], P[layout["collision_m"]][0])
    out = all_constraints(model["points"], P[0], radii, margins, n_corners)
    out.update(defined_constraints(model["points"], P[0], symbolic=True))
    return out


def problem_definition(indicator: str, active: tuple[bool, bool], n_corners: int, design: bool,
                       convention: ImpactConvention) -> ca.Function:
    """Build the NLP of :func:`optim.nlp.build_nlp` symbolically: ``(x, P) -> (f, value, g_1, ...,
    g_m)``, ``f = -sense * value`` the objective, ``value`` the indicator (J) and each
    constraint (``>= 0`` when met) an output named after it."""
    model = model_expressions(n_corners, design, convention.wheels_rolling)
    x, P, p, M, A, v1, pts, g_pose = (model[k] for k in ("x", "P", "p", "M", "A", "v1", "points", "pose"))
    theta, sense = P[0], P[2]
    wanted = () if indicator == CLIMB else (indicator,)
    sym = symbolic_indicators(M, A, v1, g_pose, pts["vehicle_com"], theta, total_mass(p), active, wanted,
                              convention.spins_locked)
    cons = terrain_constraints(model, n_corners)
    # The climb does not depend on the active set; its sign conditions only split the
    # configuration space among the four NLPs, as for the impact indicators.
    cons.update(sym.sign_conditions)
    value = symbolic_climb(g_pose, p, theta) if indicator == CLIMB else sym.values[indicator]
    return ca.Function("definition", [x, P], [-sense * value, value, *cons.values()], ["x", "p"],
                       ["f", "value", *cons])


def sign_conditions_definition(n_corners: int, design: bool, convention: ImpactConvention) -> ca.Function:
    """``(x, P) -> s``, shape (4,), of :func:`optim.nlp.sign_function`, built symbolically: the
    smallest LCP sign condition of each candidate active set."""
    from admissible_energy.dynamics.symbolic_indicators import ACTIVE_SETS

    model = model_expressions(n_corners, design, convention.wheels_rolling)
    x, P, p, M, A, v1, pts, g_pose = (model[k] for k in ("x", "P", "p", "M", "A", "v1", "points", "pose"))
    smallest = []
    for active in ACTIVE_SETS:
        sym = symbolic_indicators(M, A, v1, g_pose, pts["vehicle_com"], P[0], total_mass(p), active, (),
                                  convention.spins_locked)
        smallest.append(ca.mmin(ca.vertcat(*sym.sign_conditions.values())))
    return ca.Function("sign_conditions", [x, P], [ca.vertcat(*smallest)], {"cse": True})
