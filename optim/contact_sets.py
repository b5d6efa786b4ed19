"""Contact sets of the 3-D configuration NLP: from an evaluation, their neighbours, their names.

A set fixes the masks of :mod:`optim.robot_nlp`: the wheels touching the slope first, the
active ground contacts, the wheels the slope covers and the wheels resting on the ground.
A start's sets are those its evaluation (:func:`dynamics.robot.indicators3d.evaluate3d`)
finds, an independent subset of its active contacts where they are dependent. Where a solution reaches a boundary of its sets, the sets beyond it are solved
from there:

- LCP sign conditions bind: those ground contacts switch between active and not, each
  alone and together (on a symmetric stance both sides' conditions bind at once);
- another wheel reaches the slope (``wheel_clear_<w>``): it touches together with the
  first ones, or alone;
- several wheels touch together and the equality is not implied by symmetry: each of
  them touches alone (the contact made together is a boundary between those sets);
- a lifted wheel reaches the ground (``rest_<w>``): the robot rests on it too, or on it
  instead of one of the others; a rest on every wheel of a robot with more wheels than
  pose unknowns is such a boundary itself, between the stances on fewer wheels.

When left and right are tied on a symmetric slope a wheel and its mirror image move
together, so the sets treat them as one.
"""

from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np

from admissible_energy.dynamics.robot.card import RobotCard
from admissible_energy.dynamics.impact import equality_solution
from admissible_energy.dynamics.robot.indicators3d import Indicators3D, contact_pose, impact_problem, supporting_rows
from admissible_energy.dynamics.robot.rest import pose_unknowns, rest_equations

from .robot_geometry import Geometry
from .robot_nlp import RobotNLP

#: Most ground contacts switched together at one boundary (their combinations are tried).
MAX_SWITCHING = 3
#: Most stances on fewer wheels tried from a rest on every wheel.
MAX_LIFTS = 6
#: Impulses and normal velocities above minus this fraction of the approach speed's scale count as non-negative.
SIGN_TOLERANCE = 1e-9


@dataclasses.dataclass(frozen=True)
class ContactSets:
    """The masks of one NLP solve (1 in the set, 0 out).

    Attributes
    ----------
    first
        Wheels touching the slope first, over the NLP's ``slope_wheels``.
    ground
        Active ground contacts, per wheel (card order).
    covered
        Wheels the slope covers, per wheel.
    support
        Wheels resting on the ground, per wheel.
    """

    first: np.ndarray
    ground: np.ndarray
    covered: np.ndarray
    support: np.ndarray

    def key(self) -> tuple[int, ...]:
        """Hashable identity of the sets."""
        return tuple(np.concatenate([self.first, self.ground, self.covered, self.support]).astype(int))

    def replace(self, **masks: np.ndarray) -> "ContactSets":
        """A copy with some masks replaced."""
        return dataclasses.replace(self, **masks)


@dataclasses.dataclass(frozen=True)
class SetContext:
    """What the sets of one optimisation need to know.

    Attributes
    ----------
    card, nlp, geo
        The robot, its NLP and its constraint structure.
    tied
        Whether left and right are tied on a symmetric slope (mirror images move together).
    """

    card: RobotCard
    nlp: RobotNLP
    geo: Geometry
    tied: bool

    def wheel_class(self, wheel: str) -> set[str]:
        """The wheels that move with ``wheel``: itself, and its mirror image when tied."""
        mirror = self.geo.mirror_of(wheel) if self.tied else None
        return {wheel} | ({mirror} if mirror else set())


def sets_of(ctx: SetContext, ind: Indicators3D, p: np.ndarray) -> ContactSets:
    """The sets an evaluation finds (design parameters ``p``); where its active contacts
    are dependent, with an independent subset of them (:func:`independent_ground`)."""
    wheels = ctx.card.wheels
    first = np.array([1.0 if w in ind.pose.touching else 0.0 for w in ctx.nlp.slope_wheels])
    ground = np.array([1.0 if f"{w.name}/ground" in ind.active_contacts else 0.0 for w in wheels])
    covered = np.array([0.0 if np.isnan(c) else 1.0 for c in ind.pose.clearance_m])
    support = np.array([1.0 if w.name in ind.pose.supporting else 0.0 for w in wheels])
    if not ind.impulses_unique:
        ground = independent_ground(ctx.card, ind, p, ground)
    return ContactSets(first, ground, covered, support)


def independent_ground(card: RobotCard, ind: Indicators3D, p: np.ndarray, ground: np.ndarray) -> np.ndarray:
    """An active ground set with independent rows and the same impact as ``ground``.

    Dependent active rows make the NLP's masked impulse solve singular. The impact's
    momentum change lies in the cone of the active rows, so some independent subset of
    them carries it with impulses of the right sign (Caratheodory's theorem for cones); the
    rows dropped then have zero post-impact normal velocity, which their LCP conditions
    allow. The first such subset, in card order, is returned (``ground`` itself if none is
    found).
    """
    joints = {n: ind.pose.joints[n] for n in card.given}
    pose, data = contact_pose(card, ind.terrain, joints, p, ind.speed_m_s)
    problem = impact_problem(card, pose, data)
    rows = supporting_rows(card, pose)
    active = [k for k, i in enumerate(rows) if ground[i] > 0.5]
    keep = len(active) - ind.rank_deficiency
    scale = max(float(np.max(np.abs(problem.A_eq @ problem.v1), initial=0.0)), 1e-12)
    for subset in itertools.combinations(active, max(keep, 0)):
        mask = np.zeros(len(rows), dtype=bool)
        mask[list(subset)] = True
        stacked = np.vstack([problem.A_eq, problem.A_ineq[mask]])
        if np.linalg.matrix_rank(stacked) < len(stacked):
            continue
        v2, impulses = equality_solution(problem, mask)
        dropped = [k for k in active if k not in subset]
        if (np.all(impulses[len(problem.A_eq):] >= -SIGN_TOLERANCE * scale)
                and np.all(problem.A_ineq[dropped] @ v2 >= -SIGN_TOLERANCE * scale)):
            out = np.zeros_like(ground)
            out[[rows[k] for k in subset]] = 1.0
            return out
    return ground


def touch_equalities(ctx: SetContext, sets: ContactSets) -> np.ndarray:
    """Mask over ``slope_wheels``: the first-contact wheels whose touch is an equality.

    The offset is the first wheels' mean height; the first of them needs no equality, nor
    does a wheel whose mirror image is already in (when tied, their heights are equal).
    """
    out = np.zeros(len(ctx.nlp.slope_wheels))
    held: set[str] = set()
    for k, wheel in enumerate(ctx.nlp.slope_wheels):
        if sets.first[k] < 0.5:
            continue
        if held and wheel not in held:
            out[k] = 1.0
        held |= ctx.wheel_class(wheel)
    return out


def splits(ctx: SetContext, sets: ContactSets) -> list[ContactSets]:
    """The sets in which each class of wheels touching together touches alone (none for a single class)."""
    names = ctx.nlp.slope_wheels
    classes: list[set[str]] = []
    for k, wheel in enumerate(names):
        if sets.first[k] > 0.5 and not any(wheel in c for c in classes):
            classes.append(ctx.wheel_class(wheel) & set(names))
    if len(classes) < 2:
        return []
    return [sets.replace(first=np.array([1.0 if w in c else 0.0 for w in names])) for c in classes]


def lifts(ctx: SetContext, sets: ContactSets) -> list[ContactSets]:
    """Where the robot rests on every wheel but has more wheels than pose unknowns, the
    stances on as many wheels as unknowns, the others lifted (none when tied: the
    symmetric rest is on every wheel); at most :data:`MAX_LIFTS`."""
    wheels = [w.name for w in ctx.card.wheels]
    # A balanced robot's balance is one more equation, and it lifts neither of its two wheels.
    spare = rest_equations(ctx.card) - len(pose_unknowns(ctx.card))
    if ctx.tied or spare < 1 or sets.support.min() < 0.5:
        return []
    out = []
    for lifted in itertools.islice(itertools.combinations(range(len(wheels)), spare), MAX_LIFTS):
        support = sets.support.copy()
        support[list(lifted)] = 0.0
        out.append(sets.replace(support=support, ground=sets.ground * support))
    return out


def neighbours(ctx: SetContext, slack: np.ndarray, sets: ContactSets, tolerance: float) -> list[ContactSets]:
    """The sets beyond each boundary of ``sets`` that a solution with this ``slack`` (per
    constraint, from its bound) reaches (see the module docstring)."""
    wheels = [w.name for w in ctx.card.wheels]
    names = ctx.nlp.slope_wheels
    out: list[ContactSets] = []
    binding = [name for name, value in zip(ctx.nlp.constraint_names, slack) if value <= tolerance]
    switching = [wheels.index(n[4:-7]) for n in binding if n.startswith("lcp_") and n.endswith("/ground")]
    switching = [i for i in switching if sets.support[i] > 0.5]
    for size in range(1, min(len(switching), MAX_SWITCHING) + 1):
        for flip in itertools.combinations(switching, size):
            flipped = sets.ground.copy()
            flipped[list(flip)] = 1.0 - flipped[list(flip)]
            out.append(sets.replace(ground=flipped))
    for name in binding:
        if name.startswith("wheel_clear_") and name[12:] in names:
            joining = ctx.wheel_class(name[12:]) & set(names)
            union = np.maximum(sets.first, [1.0 if w in joining else 0.0 for w in names])
            out.append(sets.replace(first=union))
            out.append(sets.replace(first=np.array([1.0 if w in joining else 0.0 for w in names])))
        elif name.startswith("rest_") and sets.support[wheels.index(name[5:])] < 0.5:
            landing = [wheels.index(w) for w in ctx.wheel_class(name[5:])]
            support = sets.support.copy()
            support[landing] = 1.0
            out.append(sets.replace(support=support))
            for k in np.flatnonzero(sets.support > 0.5):
                if k in landing:
                    continue
                instead = support.copy()
                instead[[wheels.index(w) for w in ctx.wheel_class(wheels[k])]] = 0.0
                ground = sets.ground * instead
                out.append(sets.replace(support=instead, ground=ground))
    if touch_equalities(ctx, sets).any():
        out += splits(ctx, sets)
    return out


def describe(ctx: SetContext, sets: ContactSets) -> str:
    """The sets in words: first contact, active ground contacts, wheels off the ground."""
    wheels = [w.name for w in ctx.card.wheels]
    first = [w for w, on in zip(ctx.nlp.slope_wheels, sets.first) if on > 0.5]
    ground = [w for w, on in zip(wheels, sets.ground) if on > 0.5]
    lifted = [w for w, on in zip(wheels, sets.support) if on < 0.5]
    text = f"first contact {', '.join(first) or 'none'}; active ground {', '.join(ground) or 'none'}"
    return text + (f"; off the ground {', '.join(lifted)}" if lifted else "")


def describe_evaluation(card: RobotCard, ind: Indicators3D) -> str:
    """An evaluation's contacts in the words of :func:`describe`."""
    ground = [c.split("/")[0] for c in ind.active_contacts if c.endswith("/ground")]
    lifted = [w.name for w in card.wheels if w.name not in ind.pose.supporting]
    text = f"first contact {', '.join(ind.pose.touching)}; active ground {', '.join(ground) or 'none'}"
    return text + (f"; off the ground {', '.join(lifted)}" if lifted else "")


def joints_text(card: RobotCard, joints: dict[str, float]) -> str:
    """Joint values as ``[name=deg, leg=m, ...]`` (angles to 3 decimals in degrees, prismatic joints in m)."""
    def one(name: str, value: float) -> str:
        if name in card.urdf.joints and card.urdf.joints[name].kind == "prismatic":
            return f"{name}={value:.6f} m"
        return f"{name}={math.degrees(value):.3f} deg"

    return "[" + ", ".join(one(n, v) for n, v in joints.items()) + "]"
