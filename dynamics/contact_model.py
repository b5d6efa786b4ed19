"""One model interface: what the planar and the 3-D model give an NLP, as CasADi expressions.

A :class:`ContactModel` turns a configuration and design parameters (CasADi symbols or
expressions) into the data every configuration NLP reads (:class:`ImpactExpressions`):
the impact data (mass matrix, contact rows of the candidate contacts, pre-impact
velocity), the centre of mass and total mass, the named world points the constraint
families read, and the equalities that place the configuration on the terrain; it names
the blocks of the NLP parameter vector it reads (:meth:`ContactModel.parameter_blocks`)
and applies its indicators' closed forms to a contact-set specification
(:class:`ContactSets`). :mod:`optim.nlp_builder` builds every NLP from these.

Two implementations:

- :class:`PlanarModel`: the planar platform (:mod:`dynamics.model`), its contact pose
  a closed form of the joint angles; the active ground set fixed per NLP (one NLP per set,
  closed forms of :mod:`dynamics.symbolic_indicators`).
- :class:`RobotModel`: a robot card in 3-D (:mod:`dynamics.robot.functions3d`), built
  once from the card (:func:`robot_model`) and holding its coordinate layout, its compiled
  functions and its Pinocchio reference (both loaded on first use); the contact sets are masks in the parameter vector
  (one NLP for every set, the masked closed forms of :mod:`dynamics.robot.symbolic3d`).

Which sets are fixed and which are parameters is data of :class:`ContactSets`, not a
second construction.
"""

from __future__ import annotations

import dataclasses
import functools
from typing import TYPE_CHECKING, Any, Mapping, Protocol, Sequence, runtime_checkable

import casadi as ca

from .climb_indicator import symbolic_climb
from .indicator_names import CLIMB
from .jit import register_cache
from .keyed import Keyed
from .model import CONTACTS, contact_pose, symbolic_impact_data, total_mass, world_points
from .platform import PARAMETER_NAMES, ImpactConvention, Platform
from .symbolic_indicators import symbolic_indicators

if TYPE_CHECKING:
    from .robot.card import RobotCard
    from .robot.functions3d import RobotFunctions
    from .robot.reference3d import RobotReference
    from .robot.tree import Layout

#: The planar NLP parameter vector's entry of the links' capsule radius (m,
#: :attr:`dynamics.platform.Platform.link_radius_m`).
LINK_RADIUS = "link_radius_m"

#: One block of an NLP parameter vector: its name and length.
Block = tuple[str, int]


@dataclasses.dataclass(frozen=True)
class ContactSets:
    """Which contact sets an NLP takes and how.

    Attributes
    ----------
    slope
        The wheels that may meet the slope first (planar: ``("front",)``).
    active
        The ground contacts carrying an impulse, fixed for the NLP (planar: front ground,
        rear ground); ``None`` where the sets are masks in the parameter vector (3-D:
        first contact, active ground, covered, resting), one NLP then covering every set.
    """

    slope: tuple[str, ...]
    active: tuple[bool, ...] | None = None


@dataclasses.dataclass(frozen=True)
class ImpactExpressions:
    """What a model gives an NLP at one configuration, as CasADi expressions.

    Attributes
    ----------
    M
        Mass matrix, (nv, nv), kg and kg m^2.
    A
        Contact-normal rows of the candidate contacts, (nc, nv): the slope's, then the
        ground's; named by ``rows``.
    rows
        Name of each row of ``A``.
    v1
        Pre-impact generalized velocity, (nv,).
    com
        Centre of mass, m (planar (2,), 3-D (3,), world).
    mass
        Total mass, kg.
    angle
        Slope angle, rad.
    points
        Named world points the constraint families read (m, last component the height),
        ``vehicle_com`` among them.
    equalities
        Equalities (``= 0`` or set per solve) placing the configuration on the terrain, by
        name (3-D: rest and touch; planar: none, the contact pose is closed form).
    outputs
        Further outputs of the NLP's definition after ``f`` and ``value`` (3-D: ``config``).
    data
        The model's own intermediate expressions, for its constraint assembly.
    """

    M: Any
    A: Any
    rows: tuple[str, ...]
    v1: Any
    com: Any
    mass: Any
    angle: Any
    points: Mapping[str, Any]
    equalities: Mapping[str, Any]
    outputs: Mapping[str, Any]
    data: Mapping[str, Any]


@runtime_checkable
class ContactModel(Protocol):
    """The interface the planar and the 3-D model implement (see the module docstring)."""

    #: The class whose instances hold the model's numbers and margins (platform or card).
    margin_source: type

    def parameter_blocks(self, margins: Sequence[str], contacts: ContactSets) -> tuple[Block, ...]:
        """Blocks of the NLP parameter vector, in order, the margins' ``margins`` among them."""
        ...

    def expressions(self, config: Any, p: Any, P: Any, layout: Mapping[str, slice],
                    contacts: ContactSets) -> ImpactExpressions:
        """The expressions at configuration ``config`` with design parameters ``p``."""
        ...

    def indicator(self, e: ImpactExpressions, indicator: str, P: Any, layout: Mapping[str, slice],
                  contacts: ContactSets) -> tuple[Any, dict[str, Any]]:
        """The indicator ``indicator`` (J) for ``contacts`` and its sign conditions
        (``lcp_...``, ``>= 0`` where the sets are the consistent ones)."""
        ...


@dataclasses.dataclass(frozen=True)
class PlanarModel:
    """The planar platform's model (see the module docstring).

    Attributes
    ----------
    n_corners
        Number of body outline corners (their coordinates are NLP parameters).
    convention
        How the wheels enter the impact.
    """

    n_corners: int
    convention: ImpactConvention = ImpactConvention()

    @property
    def margin_source(self) -> type:
        return Platform

    def parameter_blocks(self, margins: Sequence[str], contacts: ContactSets) -> tuple[Block, ...]:
        """Slope angle, speed, sense, the platform's parameters, the margins, the links'
        capsule radius (``link_radius_m``, m), the outline."""
        return (("theta", 1), ("speed", 1), ("sense", 1), ("p", len(PARAMETER_NAMES)),
                *((name, 1) for name in margins), (LINK_RADIUS, 1), ("outline", 2 * self.n_corners))

    def expressions(self, config: Any, p: Any, P: Any, layout: Mapping[str, slice],
                    contacts: ContactSets) -> ImpactExpressions:
        """``config`` the joint angles [RE, RS, FS, FE], rad (4,); the pose is their closed form."""
        theta, speed = P[layout["theta"]][0], P[layout["speed"]][0]
        outline_flat = P[layout["outline"]]
        outline = [(outline_flat[2 * i], outline_flat[2 * i + 1]) for i in range(self.n_corners)]
        M, A, v1 = symbolic_impact_data(config, p, theta, speed, self.convention.wheels_rolling)
        points = world_points(config, p, outline)
        return ImpactExpressions(M, A, CONTACTS, v1, points["vehicle_com"], total_mass(p), theta, points, {}, {},
                                 {"pose": contact_pose(config, p), "p": p})

    def indicator(self, e: ImpactExpressions, indicator: str, P: Any, layout: Mapping[str, slice],
                  contacts: ContactSets) -> tuple[Any, dict[str, Any]]:
        """The closed form of the fixed active set ``contacts.active``."""
        if contacts.active is None:
            raise ValueError("the planar model takes one fixed active set per NLP")
        pose = e.data["pose"]
        wanted = () if indicator == CLIMB else (indicator,)
        sym = symbolic_indicators(e.M, e.A, e.v1, pose, e.com, e.angle, e.mass, tuple(contacts.active), wanted,
                                  self.convention.spins_locked)
        # The climb does not depend on the active set; its sign conditions only split the
        # configuration space among the sets' NLPs, as for the impact indicators.
        value = symbolic_climb(pose, e.data["p"], e.angle) if indicator == CLIMB else sym.values[indicator]
        return value, dict(sym.sign_conditions)


@dataclasses.dataclass(frozen=True)
class RobotModel:
    """A robot card's 3-D model, built once from the card (:func:`robot_model`).

    Attributes
    ----------
    card
        The robot card.
    layout
        Where each joint sits in the configuration and velocity vectors.
    points
        The clearance points ``(name, link, local position (m))`` whose world positions the
        constraint families read.
    """

    card: RobotCard
    layout: Layout
    points: tuple[tuple[str, str, tuple[float, float, float]], ...]

    @functools.cached_property
    def functions(self) -> RobotFunctions:
        """The model's compiled functions (:func:`dynamics.robot.functions3d.robot_functions`,
        loaded on first use: an NLP's symbolic build needs none of them)."""
        from .robot.functions3d import robot_functions

        return robot_functions(self.card)

    @functools.cached_property
    def reference(self) -> RobotReference:
        """The Pinocchio reference at the card's design parameters (loaded on first use)."""
        from .robot.reference3d import reference3d_for

        return reference3d_for(self.card)

    @property
    def margin_source(self) -> type:
        from .robot.card import RobotCard

        return RobotCard

    def free(self, joints_locked: bool = True) -> list[int]:
        """Velocity indices free at impact: the base, passive joints, spins when free (and
        every joint when ``joints_locked`` is False)."""
        locked = set()
        for name, spec in self.card.joints.items():
            if (joints_locked and spec.role == "locked") or (self.card.spins_locked and spec.role == "spin"):
                locked.add(self.layout.velocity_index(name))
        return [i for i in range(self.layout.nv) if i not in locked]

    def parameter_blocks(self, margins: Sequence[str], contacts: ContactSets) -> tuple[Block, ...]:
        """Angle, yaw, speed, sense, the margins, the design parameters and the wheel masks:
        first contact (over ``contacts.slope``), active ground, covered, resting; camber limits."""
        nw = len(self.card.wheels)
        return (("angle", 1), ("yaw", 1), ("speed", 1), ("sense", 1), *((name, 1) for name in margins),
                ("p", len(self.card.parameters)), ("first", len(contacts.slope)), ("ground", nw),
                ("covered", nw), ("support", nw), ("camber", nw))

    def _candidates(self, contacts: ContactSets) -> list[int]:
        return [i for i, w in enumerate(self.card.wheels) if w.name in contacts.slope]

    def expressions(self, config: Any, p: Any, P: Any, layout: Mapping[str, slice],
                    contacts: ContactSets) -> ImpactExpressions:
        """``config`` the configuration (6 + n,); the slope's offset follows from the first-contact mask."""
        from .robot.functions3d import symbolic_impact

        card = self.card
        angle, yaw, speed = P[layout["angle"]][0], P[layout["yaw"]][0], P[layout["speed"]][0]
        f = P[layout["first"]]
        normal = ca.vertcat(-ca.sin(angle) * ca.cos(yaw), -ca.sin(angle) * ca.sin(yaw), ca.cos(angle))
        data = dict(symbolic_impact(card, config, p, normal, speed, body_frame=True))
        candidates = self._candidates(contacts)
        # The slope's offset: the mean slope height of the wheels touching it first.
        offset = ca.dot(f, data["h_slope"][candidates]) / ca.sum1(f)
        A = ca.vertcat(data["A_slope"][candidates, :], data["A_ground"])
        rows = (tuple(f"{card.wheels[i].name}/slope" for i in candidates)
                + tuple(f"{w.name}/ground" for w in card.wheels))
        kin = data["kin"]
        points = {name: data["to_world"](kin.o[link] + kin.R[link] @ ca.DM(local)) for name, link, local in self.points}
        points["vehicle_com"] = data["com"]
        rest_names = tuple(f"rest_{w.name}" for w in card.wheels) + (("balance",) if card.balanced else ())
        equalities = dict(zip(rest_names, ca.vertsplit(data["rest"])))
        equalities.update({f"touch_{card.wheels[i].name}": data["h_slope"][i] - offset for i in candidates})
        first_all = ca.SX.zeros(len(card.wheels))
        first_all[candidates] = f
        data.update(normal=normal, offset=offset, yaw=yaw, first_all=first_all, candidates=candidates)
        return ImpactExpressions(data["M"], A, rows, data["v1"], data["com"], data["total_mass"], angle, points,
                                 equalities, {"config": config}, data)

    def indicator(self, e: ImpactExpressions, indicator: str, P: Any, layout: Mapping[str, slice],
                  contacts: ContactSets) -> tuple[Any, dict[str, Any]]:
        """The masked closed form: first contact and active ground from the parameter vector."""
        from .robot.symbolic3d import masked_indicators

        if contacts.active is not None:
            raise ValueError("the 3-D model takes its contact sets as masks in the parameter vector")
        card, angle, yaw = self.card, e.angle, e.data["yaw"]
        f, m, s = P[layout["first"]], P[layout["ground"]], P[layout["support"]]
        uphill = ca.vertcat(ca.cos(angle) * ca.cos(yaw), ca.cos(angle) * ca.sin(yaw), ca.sin(angle))
        spins = [self.layout.velocity_index(w.joint) for w in card.wheels]
        # A lifted wheel's ground row carries no condition (m is 0 there: no impulse either).
        sym = masked_indicators(e.M, e.A, e.v1, ca.vertcat(f, m), ca.vertcat(f, s), self.free(), spins,
                                e.data["J_com"], uphill, e.mass, card.spins_locked and card.wheels_rolling,
                                self.free(joints_locked=False), (indicator,))
        return sym.values[indicator], {f"lcp_{r}": sym.conditions[i] for i, r in enumerate(e.rows)}


@functools.lru_cache(maxsize=16)
def _robot_model(keyed: Keyed[tuple]) -> RobotModel:
    from .robot.tree import layout

    card, points = keyed.value
    return RobotModel(card, layout(card), points)


register_cache(_robot_model.cache_clear)


def robot_model(card: RobotCard, points: Sequence[tuple[str, str, tuple[float, float, float]]]) -> RobotModel:
    """The 3-D model of ``card`` with clearance ``points``, built once per process and card model."""
    points = tuple((n, link, tuple(float(v) for v in local)) for n, link, local in points)
    return _robot_model(Keyed((card, points), (card.model_key(), points)))
