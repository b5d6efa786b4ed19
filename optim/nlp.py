"""Configuration NLPs: maximise or minimise an indicator under the feasibility constraints.

One smooth NLP per candidate set of active ground contacts (see
:mod:`optim.indicators_sx`): its objective is the indicator for that set and its
constraints are stability, collision, and the LCP's sign conditions that make the set
the consistent one. Solving each set and keeping the best verified optimum handles the
discontinuity of the active set exactly, without smoothing.

The NLP is built with CasADi SX and solved by IPOPT with exact derivatives. Everything
numeric (slope angle, speed, platform parameters, margins, outline) is an NLP parameter,
so each process builds one solver per active set and reuses it for every problem.

Decision variables: the joint angles ``[RE, RS, FS, FE]`` (rad), and with
``design=True`` also the upper and lower link lengths (m, shared by front and rear
limbs; each link's COM keeps its fractional position along the link).
"""

from __future__ import annotations

import dataclasses
import functools

import casadi as ca

from constraints import TerrainMargins, all_constraints
from dynamics.model import contact_pose, symbolic_impact_data, world_points
from dynamics.platform import LIMBS, PARAMETER_INDEX, PARAMETER_NAMES

from .indicators_sx import symbolic_indicators

N_PARAMS = len(PARAMETER_NAMES)
DESIGN_LENGTHS = ("upper", "lower")


@dataclasses.dataclass(frozen=True)
class ConfigurationNLP:
    """A built NLP and the layout of its vectors.

    Attributes
    ----------
    solver
        CasADi ``nlpsol`` (IPOPT) with ``g(x, P) >= 0``.
    constraint_names
        Name of every entry of ``g``.
    n_x
        Number of decision variables (4, or 6 with design lengths).
    evaluate
        Function ``(x, P) -> (value, g)``: objective indicator (J, unsigned) and constraints.
    """

    solver: ca.Function
    constraint_names: tuple[str, ...]
    n_x: int
    evaluate: ca.Function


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


def _total_mass(p: ca.SX) -> ca.SX:
    limbs = sum(p[PARAMETER_INDEX[f"{limb}.{part}.mass_kg"]] for limb in LIMBS for part in ("upper", "lower", "wheel"))
    return p[PARAMETER_INDEX["body.mass_kg"]] + 2 * limbs


@functools.lru_cache(maxsize=64)
def build_nlp(indicator: str, active: tuple[bool, bool], n_corners: int, design: bool = False,
              rolling: bool = True) -> ConfigurationNLP:
    """Build (once per process) the NLP for one indicator and one active set.

    Parameters
    ----------
    indicator
        ``"Ta"``, ``"Ta_com"`` or ``"Ta_ul"``.
    active
        Active ground contacts (front_ground, rear_ground).
    n_corners
        Number of body outline corners.
    design
        Whether the link lengths are decision variables too.
    rolling
        Whether the wheels roll before impact.
    """
    layout = nlp_parameter_layout(n_corners)
    P = ca.SX.sym("P", layout["outline"].stop)
    theta, speed, sense = P[0], P[1], P[2]
    p = P[layout["p"]]
    q = ca.SX.sym("q", 4)
    x = q
    if design:
        lengths = ca.SX.sym("lengths", 2)
        x = ca.vertcat(q, lengths)
        p = design_parameters(p, lengths)
    outline_flat = P[layout["outline"]]
    outline = [(outline_flat[2 * i], outline_flat[2 * i + 1]) for i in range(n_corners)]
    M, A, v1 = symbolic_impact_data(q, p, theta, speed, rolling)
    pts = world_points(q, p, outline)
    g_pose = contact_pose(q, p)
    sym = symbolic_indicators(M, A, v1, g_pose, pts["vehicle_com"], theta, _total_mass(p), active)
    radii = (p[PARAMETER_INDEX["rear.wheel.radius_m"]], p[PARAMETER_INDEX["front.wheel.radius_m"]])
    margins = TerrainMargins(P[layout["stability_m"]][0], P[layout["collision_m"]][0])
    cons = all_constraints(pts, theta, radii, margins, n_corners)
    cons.update(sym.sign_conditions)
    names = tuple(cons)
    g = ca.vertcat(*cons.values())
    value = sym.values[indicator]
    solver = ca.nlpsol(
        f"nlp_{indicator}_{int(active[0])}{int(active[1])}",
        "ipopt",
        {"x": x, "p": P, "f": -sense * value, "g": g},
        _ipopt_options(),
    )
    evaluate = ca.Function("evaluate", [x, P], [value, g])
    return ConfigurationNLP(solver, names, int(x.numel()), evaluate)


def _ipopt_options() -> dict:
    return {
        "print_time": False,
        "ipopt.print_level": 0,
        "ipopt.sb": "yes",
        "ipopt.tol": 1e-9,
        "ipopt.constr_viol_tol": 1e-9,
        "ipopt.max_iter": 300,
        # Bounds are joint limits: do not let IPOPT relax them.
        "ipopt.bound_relax_factor": 0.0,
        # Optima of T_a often sit on joint limits; the default initial barrier (0.1) pulls
        # the first iterates so far inside that they fall into another basin.
        "ipopt.mu_init": 1e-4,
    }
