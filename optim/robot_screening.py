"""Screening of a robot card's joint space: resting pose, contact sets, indicator and
constraints of many joint configurations in one mapped CasADi call.

For each screened configuration ``q`` (the joint variables of :mod:`optim.robot_nlp`) the
function built here, unrolled in CasADi, does what :func:`dynamics.robot.indicators3d.evaluate3d`
does by Gauss-Newton and a QP, on the NLP's own expressions (its ``definition``):

- the resting pose on every wheel: :data:`NEWTON_STEPS` Newton steps on the rest equations
  (the wheels' heights and, for a balanced card, the balance) from the base lowered onto
  the ground; the residual left says whether it converged;
- the first contact: the covered slope wheels within :data:`TOUCH_TOLERANCE_M` of the
  lowest one;
- the impact's active ground set: from no ground contact active, the contact whose LCP
  sign condition fails most is switched, one a round, for as many rounds as there are
  wheels and :data:`LCP_SWITCHES` more; where a condition still fails the set is not
  consistent and the point is not ranked;
- the indicator and the NLP's inequalities with those sets.

With left and right apart (the NLP's variables single joints of the card's groups) the same
call also screens the configurations with them tied (:func:`tied_points`), of which the best
is polished besides the box's best (:data:`TIED_POLISHES`).

Only cards whose rest is square (as many rest equations as pose unknowns: every shipped
card) are screened; a robot that rests on some of its wheels is left to the multistart.
The screen is a ranking, not a result: every point polished is solved by the NLP and its
solution verified as any other (:func:`optim.robot_verification.verify_candidate`).
"""

from __future__ import annotations

import dataclasses
import functools
import itertools

import casadi as ca
import numpy as np

from admissible_energy.dynamics.buffered import BufferedFunction
from admissible_energy.dynamics.jit import compiled, register_cache, stored
from admissible_energy.dynamics.robot.indicators3d import evaluate3d
from admissible_energy.dynamics.robot.pose import TOUCH_TOLERANCE_M

from .feasibility import VIOLATION_TOLERANCE
from .robot_nlp import RobotNLP, Variables, parameter_layout, variables
from .contact_sets import ContactSets
from .problems import DEFAULT_STARTS_3D
from .starts import box_starts, halton

#: Newton steps of the unrolled resting pose, and the fractions of a step tried in turn.
NEWTON_STEPS = 12
STEP_SCALES = (1.0, 0.5, 0.25, 0.125)
#: Rounds of switching a ground contact beyond one per wheel.
LCP_SWITCHES = 3
#: A screened pose whose rest residual exceeds this (m) did not converge.
REST_TOLERANCE_M = 1e-9
#: Screened configurations at most (with the multistart's starts, a full grid where it fits, else
#: Halton points; the vertices where they fit). 128: with the 256 vertices of 8 joint variables
#: in (384) the best points polished were vertices and missed interior optima (its sizing).
SCREEN_POINTS = 128
#: With left and right apart, the best distinct configurations with them tied polished besides
#: (:func:`tied_points`, screened in the same call; 81 on the thesis card), as the asymmetric
#: multistart adds the tied optimum as a start. Without them the screen of the thesis card's 8
#: joint variables held nothing within 0.46 of the box (along some joint) of the multistart's
#: optimum on the one-sided 35 deg slope with the differential unlocked (next to the tied
#: vertex with every leg folded), and the search ended 0.006 J short. Ranked with the others
#: instead, the tied points took polishes from their better basins: 4 misses in the sizing.
TIED_POLISHES = 1
#: Compiler flags of the compiled screen.
JIT_FLAGS = ("-O1",)
#: Screened points polished are more than this fraction of the joint box apart (along some joint).
SPACING = 0.25


@dataclasses.dataclass(frozen=True)
class Screen:
    """The screened configurations and what the mapped call found there.

    Attributes
    ----------
    q
        Joint variables, (n, k) rad.
    pose
        Pose unknowns (height m, roll and pitch rad, settling joints rad), (n, nz).
    value
        The indicator, J, (n,) (NaN where the rest did not converge or the sets are not consistent).
    first, ground
        First-contact mask over the NLP's slope wheels (n, ns) and active ground mask (n, nw).
    feasible
        Whether the rest converged within the pose bounds, the sets are consistent and
        every inequality of the NLP holds (to ``tolerance``), (n,).
    violation
        The largest violation of an inequality, m or rad (0 where all hold; ``inf`` where
        the rest did not converge or the sets are not consistent), (n,).
    """

    q: np.ndarray
    pose: np.ndarray
    value: np.ndarray
    first: np.ndarray
    ground: np.ndarray
    feasible: np.ndarray
    violation: np.ndarray


def screen_points(lower: np.ndarray, upper: np.ndarray, budget: int = SCREEN_POINTS) -> np.ndarray:
    """Configurations of the box ``[lower, upper]`` (k,), shape (n, k): the multistart's
    deterministic starts (:func:`optim.starts.box_starts`: the midpoint, then Halton points
    in the central 80 %), then the full grid of three levels (limits and midpoint) where
    ``3^k`` fits in ``budget``; else the vertices (the optima of an indicator often sit
    there) where ``2^k`` fits, then Halton points over the whole box up to ``budget``."""
    k = len(lower)
    starts = (box_starts(lower, upper, DEFAULT_STARTS_3D) - lower) / np.where(upper > lower, upper - lower, 1.0)
    parts = [starts]
    if 3 ** k <= budget - len(starts):
        parts.append(np.array(list(itertools.product((0.0, 0.5, 1.0), repeat=k))))
    else:
        if 2 ** k < budget - len(starts):
            parts.append(np.array(list(itertools.product((0.0, 1.0), repeat=k))))
        taken = sum(len(p) for p in parts)
        parts.append(halton(max(budget - taken, 0), k))
    return lower + np.vstack(parts) * (upper - lower)


def tied_points(card, var: Variables, budget: int = SCREEN_POINTS) -> np.ndarray:
    """The configurations of the joint variables ``var`` (single joints, left and right apart)
    with every joint group's members equal: the 3-level grid (the group's limits, the
    intersection of its members', and their midpoint) of the groups' variables (and of the
    joints in none), shape (3^m, k) rad; none (shape (0, k)) where ``var`` already ties the
    groups, the card has none or ``3^m`` passes ``budget``."""
    k = var.n_joint
    tied = variables(card, True)
    m = tied.n_joint
    if not card.groups or m == k or 3 ** m > budget:
        return np.zeros((0, k))
    group = [next(g for g, members in enumerate(tied.members) if joints[0] in members)
             for joints in var.members[:k]]
    unit = np.array(list(itertools.product((0.0, 0.5, 1.0), repeat=m)))
    values = tied.lower[:m] + unit * (tied.upper[:m] - tied.lower[:m])
    return values[:, group]


def with_tied(q: np.ndarray, extra: np.ndarray) -> np.ndarray:
    """``q`` (n, k) followed by the rows of ``extra`` (e, k) not already in it (within 1e-12 rad)."""
    if not len(extra):
        return q
    new = [row for row in extra if not np.any(np.all(np.abs(q - row) <= 1e-12, axis=1))]
    return np.vstack([q, *new]) if new else q


def _replaced(P: ca.SX, where: slice, value: ca.SX) -> ca.SX:
    return ca.vertcat(P[: where.start], value, P[where.stop:])


def _rest_pose(q: ca.SX, P: ca.SX, nz: int, nr: int, nw: int, constraints) -> ca.SX:
    """The pose unknowns (nz,) at rest, from the base lowered onto the ground: Newton's
    method on the ``nr`` rest equations (the first rows of ``constraints(z)``), unrolled."""
    unknowns = ca.SX.sym("z", nz)
    rest = constraints(unknowns)[:nr]
    size = ca.Function("size", [q, unknowns, P], [ca.norm_inf(rest)])
    step = ca.Function("step", [q, unknowns, P], [-ca.solve(ca.jacobian(rest, unknowns), rest), ca.norm_inf(rest)])
    z = ca.SX.zeros(nz)
    z[0] = -ca.sum1(constraints(z)[:nw]) / nw  # the wheels' heights are linear in the base's
    for _ in range(NEWTON_STEPS):
        dz, now = step(q, z, P)
        # Backtracking as the Gauss-Newton of :mod:`dynamics.robot.rest` does: the longest
        # of the steps tried that lowers the residual (a balanced robot's pitch is far from 0).
        chosen = z + STEP_SCALES[-1] * dz
        for scale in reversed(STEP_SCALES[:-1]):
            trial = z + scale * dz
            chosen = ca.if_else(size(q, trial, P) < now, trial, chosen)
        z = chosen
    return z


def _build(nlp: RobotNLP, lay: dict[str, slice], wheels: list[str], lcp_ground: list[int], others: list[int],
           extra: dict) -> ca.Function:
    """``(q, P) -> (pose, value, residual, lcp, worst, first, ground)`` of one configuration."""
    definition = nlp.definition
    nj, nz = nlp.variables.n_joint, nlp.n_x - nlp.variables.n_joint
    ns, nr = len(nlp.slope_wheels), nlp.n_rest
    q, P = ca.SX.sym("q", nj), ca.SX.sym("P", definition.size1_in(1))
    e0 = ca.DM.zeros(ns)
    e0[0] = 1.0

    def call(z: ca.SX, f: ca.SX, m: ca.SX) -> tuple[ca.SX, ca.SX]:
        out = definition(ca.vertcat(q, z), _replaced(_replaced(P, lay["first"], f), lay["ground"], m))
        return out[1], ca.vertcat(*out[3:])

    z = _rest_pose(q, P, nz, nr, len(wheels), lambda z: call(z, e0, P[lay["support"]])[1])
    # Each slope wheel's height above the first one's, then the covered ones at the lowest.
    _, g = call(z, e0, P[lay["support"]])
    residual = ca.mmax(ca.fabs(g[:nr]))
    heights = g[nr:nr + ns]
    covered = P[lay["covered"]][[wheels.index(w) for w in nlp.slope_wheels]]
    lowest = ca.mmin(ca.if_else(covered > 0.5, heights, 1e9 * ca.DM.ones(ns)))
    f = covered * ca.if_else(heights - lowest <= TOUCH_TOLERANCE_M, ca.DM.ones(ns), ca.DM.zeros(ns))
    # From no ground contact active (every contact active is singular for a body resting on
    # more wheels than its rows' rank allows), adding the one whose approach is worst.
    m = ca.SX.zeros(len(wheels))
    for _ in range(LCP_SWITCHES + len(wheels)):
        # The most violated condition switches, one contact a round (switching every
        # violated one at once can cycle between two inconsistent sets).
        conditions = call(z, f, m)[1][lcp_ground]
        worst = ca.mmin(conditions)
        switch = ca.if_else((conditions <= worst) * (worst < 0.0), ca.DM.ones(len(wheels)), ca.DM.zeros(len(wheels)))
        m = m + switch * (1.0 - 2.0 * m)
    value, g = call(z, f, m)
    lcp = ca.mmin(g[lcp_ground]) if lcp_ground else ca.SX(1.0)
    worst = ca.mmin(g[others])
    return ca.Function("screen_point", [q, P], [z, value, residual, lcp, worst, f, m], {"cse": True, **extra})


@functools.lru_cache(maxsize=16)
def _mapped(nlp: RobotNLP, layout: tuple[tuple[str, int, int], ...], n: int, jit: bool) -> BufferedFunction:
    """The mapped screen of ``n`` points: the point's Function compiled with ``jit`` (gcc
    :data:`JIT_FLAGS`), else on CasADi's virtual machine; either from the disk cache where
    built before."""
    names = nlp.constraint_names
    wheels = [name[5:] for name in names[:nlp.n_wheels]]
    lcp_ground = [names.index(f"lcp_{w}/ground") for w in wheels]
    # Every inequality but the ground contacts' sign conditions (the slope's included).
    others = [i for i in range(nlp.n_rest + len(nlp.slope_wheels), len(names)) if i not in lcp_ground]
    lay = {name: slice(a, b) for name, a, b in layout}
    key = repr((nlp.key, NEWTON_STEPS, LCP_SWITCHES, TOUCH_TOLERANCE_M))
    if jit:
        one = compiled("screen_point", key, lambda extra: _build(nlp, lay, wheels, lcp_ground, others, extra),
                       JIT_FLAGS)
    else:
        one = stored("screen_point", key, lambda: _build(nlp, lay, wheels, lcp_ground, others, {}))
    return BufferedFunction(one.map(f"screen3d_{n}", "serial", n, [1], []))


register_cache(_mapped.cache_clear)


def screen(nlp: RobotNLP, layout: dict[str, slice], P: np.ndarray, q: np.ndarray, tolerance: float,
           jit: bool = False) -> Screen:
    """Screen the configurations ``q`` (n, k) rad with the NLP parameters ``P`` (layout
    :func:`optim.robot_nlp.parameter_layout`; their masks: the wheels the slope covers and
    every wheel resting; the first-contact and ground masks are found per point); an
    inequality counts as met down to ``-tolerance``; ``jit``: compiled (:func:`_mapped`)."""
    key = tuple((name, s.start, s.stop) for name, s in layout.items())
    pose, value, residual, lcp, worst, first, ground = _mapped(nlp, key, len(q), bool(jit))(np.ascontiguousarray(q.T), P)
    n = len(q)
    pose = np.reshape(pose, (-1, n), order="F").T
    first = np.reshape(first, (-1, n), order="F").T
    ground = np.reshape(ground, (-1, n), order="F").T
    value, residual, lcp, worst = (np.ravel(a) for a in (value, residual, lcp, worst))
    var = nlp.variables
    inside = np.all((pose >= var.lower[var.n_joint:]) & (pose <= var.upper[var.n_joint:]), axis=1)
    rested = (residual <= REST_TOLERANCE_M) & inside & np.all(np.isfinite(pose), axis=1)
    consistent = rested & (lcp >= -tolerance) & np.isfinite(value)
    # NaN constraints (undefined geometry) fail the comparison: infeasible.
    feasible = consistent & (worst >= -tolerance)
    violation = np.where(consistent & np.isfinite(worst), np.maximum(-worst, 0.0), np.inf)
    return Screen(q, pose, np.where(consistent, value, np.nan), first, ground, feasible, violation)


def best_distinct(scr: Screen, sense: float, count: int, lower: np.ndarray, upper: np.ndarray,
                  spacing: float) -> list[int]:
    """Indices of up to ``count`` screened points, each more than ``spacing`` (a fraction of
    the box, along some joint) from every one taken before: the feasible ones by best
    ``sense * value`` first, then (where fewer are feasible, as on a steep slope) the
    consistent infeasible ones by least violation, which the NLP may still bring to a
    feasible optimum, as it does a multistart's infeasible start."""
    ranked = np.flatnonzero(scr.feasible)
    order = list(ranked[np.argsort(-sense * scr.value[ranked], kind="stable")])
    rest = np.flatnonzero(~scr.feasible & np.isfinite(scr.violation))
    order += list(rest[np.argsort(scr.violation[rest], kind="stable")])
    span = np.where(upper > lower, upper - lower, 1.0)
    unit = (scr.q - lower) / span
    chosen: list[int] = []
    for i in order:
        if all(np.max(np.abs(unit[i] - unit[j])) > spacing for j in chosen):
            chosen.append(int(i))
            if len(chosen) >= count:
                break
    return chosen


def screenable(nlp: RobotNLP) -> bool:
    """Whether the card's rest is square (as many rest equations as pose unknowns), which the screen needs."""
    return nlp.n_rest == nlp.n_x - nlp.variables.n_joint


def _rows(scr: Screen, rows: slice) -> Screen:
    """The screened points ``rows`` of ``scr``."""
    return Screen(*(getattr(scr, f.name)[rows] for f in dataclasses.fields(Screen)))


def screened_starts(problem, count: int, budget: int | None = None, spacing: float | None = None
                    ) -> list[tuple[np.ndarray, ContactSets]]:
    """The starts of a 3-D search: ``(x0, ContactSets)`` of up to ``count`` best distinct
    feasible screened points of the joint box (:func:`screen_points`), best first, then of
    the :data:`TIED_POLISHES` best distinct of the configurations with left and right tied
    (:func:`tied_points`, those not among the box's), screened in the same call.

    ``problem`` is a :class:`optim.robot_problem.RobotProblem` (its NLP, terrain and the
    parameters of a set). The slope covers the wheels it covers at the joint limits'
    midpoint (on a slope of both sides, every wheel); every wheel rests. ``budget`` and
    ``spacing`` default to :data:`SCREEN_POINTS` and :data:`SPACING`.
    """
    budget = SCREEN_POINTS if budget is None else budget
    spacing = SPACING if spacing is None else spacing
    nlp, card = problem.nlp, problem.card
    var = nlp.variables
    lower, upper = var.lower[: var.n_joint], var.upper[: var.n_joint]
    nw = len(card.wheels)
    covered = np.ones(nw)
    if problem.terrain.side != "both":
        ind = evaluate3d(card, problem.terrain, problem.joints((lower + upper) / 2), problem.speed, problem.p)
        covered = np.array([0.0 if np.isnan(c) else 1.0 for c in ind.pose.clearance_m])
    base = ContactSets(np.eye(len(nlp.slope_wheels))[0], np.zeros(nw), covered, np.ones(nw))
    layout = parameter_layout(card, problem.geo, len(nlp.slope_wheels))
    box = screen_points(lower, upper, budget)
    q = with_tied(box, tied_points(card, var, budget)) if TIED_POLISHES else box
    scr = screen(nlp, layout, problem.parameters(base), q, VIOLATION_TOLERANCE, problem.jit)
    n = len(box)
    chosen = best_distinct(_rows(scr, slice(0, n)), problem.sense, count, lower, upper, spacing)
    if len(q) > n:
        tied = _rows(scr, slice(n, None))
        chosen += [n + i for i in best_distinct(tied, problem.sense, TIED_POLISHES, lower, upper, spacing)]
    out = []
    for i in chosen:
        sets = base.replace(first=scr.first[i], ground=scr.ground[i])
        out.append((np.concatenate([scr.q[i], scr.pose[i]]), sets))
    return out
