"""3-D configuration NLPs of any robot card: one smooth NLP, contact sets as parameters.

Decision variables ``x = [joint variables, pose unknowns]``: the given joints (or, for a
symmetric problem, the card's joint groups, left and right together), then the base
height, roll, pitch and the settling joints. The resting pose is not solved inside the
NLP: the wheels' heights above the ground (and, for a balanced card, the COM's distance
from the wheels' contact line, ``balance``: :mod:`dynamics.robot.rest`) are equality
constraints, so the NLP moves the pose with the joints (the simultaneous approach; exact
derivatives throughout).

The slope's offset follows from the first-contact set ``f`` (a mask over the wheels, a
parameter): the mean slope height of the wheels in ``f``, each of which touches it
(``touch_<w>``, an equality, left out where symmetry or the robot's shape implies it:
:meth:`RobotNLP.independent`). The other covered wheels stay
:data:`dynamics.robot.pose.SEPARATION_M` off the slope plane (``wheel_clear_<w>``), so the
wheels a solution has touching first are the ones its evaluation finds: a set's supremum
where another wheel just reaches the slope is approached, not attained, and the
simultaneous contact there is a set of its own. The impact's active ground set ``m`` is a
parameter too, and the indicator is the masked closed form of
:mod:`dynamics.robot.symbolic3d`, whose sign conditions (``lcp_<row>``) say where the masks
are the consistent sets.

The resting wheels are a mask ``s`` (:mod:`dynamics.robot.rest`): a wheel in ``s`` rests
on the ground (``rest_<w>``, an equality), one outside it is ``SEPARATION_M`` above it
and has no ground contact at impact (its row carries neither impulse nor condition);
the support polygon of the stability constraints is that of the wheels in ``s`` (every
edge between hull wheels with only lifted ones between them, the others reading a
constant slack); a rest equality the others imply is left out too. Which rows are
equalities is set per solve, by the bounds of ``g`` (:meth:`RobotNLP.bounds`). One NLP per robot structure, roles, convention, indicator and
symmetry therefore covers every contact set, which keeps the build to one CasADi
expression and one solver of each kind.

Parameters ``P`` (:func:`parameter_layout`): slope angle and yaw (rad), speed (m/s),
sense (+1 maximise, -1 minimise), stability, collision and self-collision margins (m),
the design parameters, the wheel masks ``f`` (first contact, over the wheels that may
meet the slope first), ``m`` (active ground), ``c`` (covered by the slope), ``s`` (resting
on the ground), the wheels' camber limits (rad), the collision points' coverage and that of the collision shapes'
pieces.

The collision shapes (:mod:`constraints.shapes3d`) enter piece by piece, each piece a
smooth constraint (``clear_ground_shape_<shape>/<k>``; the cylinder's square root kept off zero
by :data:`optim.robot_constraints.SMOOTHING`, which errs on the safe side by at most ``radius * 1e-4``), and
each pair of shapes kept apart as one constraint (``self_clear_<a>_<b>``).
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
from typing import Mapping

import casadi as ca
import numpy as np

from admissible_energy.constraints.families import definitions_key
from admissible_energy.dynamics.buffered import BufferedFunction
from admissible_energy.dynamics.contact_model import ContactSets, RobotModel, robot_model
from admissible_energy.dynamics.jit import register_cache, stored
from admissible_energy.dynamics.keyed import Keyed
from admissible_energy.dynamics.robot.card import RobotCard
from admissible_energy.dynamics.robot.pose import SEPARATION_M

from .robot_geometry import Geometry, geometry
from .nlp import SOLVERS, ConfigurationNLP
from .nlp_builder import margin_slots, nlp_definition, per_registry
from .nlp_builder import parameter_layout as builder_layout
from .robot_constraints import RobotConstraints

#: What the 3-D NLPs change in the SQP's options. Their residuals after convergence hover at
#: a floor set by the rounding of the pose and contact equalities: primal 1e-8 to 3e-8 and
#: dual 1e-6 to 3e-5 (J per rad or m) once the step is below 1e-7, so at the planar 1e-8 the
#: first solve from every deterministic start ran out of iterations on a converged point
#: and went to IPOPT (16 of 37 solves at 35 deg, yaw 30). Above the floor the SQP stops there;
#: the value, verified independently, agrees to 1e-11 J.
SQP_OPTIONS = {"tol_pr": 1e-7, "tol_du": 1e-5}
#: Bounds of the pose unknowns: height (m), roll and pitch (rad), settling joints (rad).
POSE_BOUNDS = ((0.0, 10.0), (-1.5, 1.5), (-1.5, 1.5))
SETTLE_BOUND_RAD = 1.5
#: Equality gradients whose normalised singular values fall below this fraction of the largest are dependent.
RANK_TOLERANCE = 1e-8


@dataclasses.dataclass(frozen=True)
class Variables:
    """The decision variables' meaning.

    Attributes
    ----------
    names
        Joint or group name of each joint variable.
    members
        The joints each variable sets.
    lower, upper
        Bounds of every decision variable (joint variables then pose unknowns).
    n_joint
        Number of joint variables.
    """

    names: tuple[str, ...]
    members: tuple[tuple[str, ...], ...]
    lower: np.ndarray
    upper: np.ndarray
    n_joint: int


def variables(card: RobotCard, symmetric: bool) -> Variables:
    """Joint variables (groups when ``symmetric``) and pose unknowns, with bounds (the
    pitch's within the card's ``base_pitch_limits_deg``)."""
    names, members = [], []
    grouped = set()
    if symmetric:
        for group, joints in card.groups.items():
            names.append(group)
            members.append(joints)
            grouped.update(joints)
    for joint in card.given:
        if joint not in grouped:
            names.append(joint)
            members.append((joint,))
    lower = [max(card.joints[j].limits_rad[0] for j in m) for m in members]
    upper = [min(card.joints[j].limits_rad[1] for j in m) for m in members]
    pose = list(POSE_BOUNDS) + [(-SETTLE_BOUND_RAD, SETTLE_BOUND_RAD)] * len(card.settling)
    if card.pitch_limits_rad is not None:
        pose[2] = (max(pose[2][0], card.pitch_limits_rad[0]), min(pose[2][1], card.pitch_limits_rad[1]))
    return Variables(tuple(names), tuple(members), np.array(lower + [b[0] for b in pose]),
                     np.array(upper + [b[1] for b in pose]), len(names))


def parameter_layout(card: RobotCard, geo: Geometry, n_slope: int) -> dict[str, slice]:
    """Slices of the NLP parameter vector ``P`` (``n_slope`` wheels may meet the slope first):
    :func:`optim.nlp_builder.parameter_layout` of the card's model and constraints."""
    contacts = ContactSets(tuple(f"slope_{k}" for k in range(n_slope)))
    return builder_layout(robot_model(card, geo.points), contacts, RobotConstraints(card, geo).blocks)


def configuration(model: RobotModel, var: Variables, x: ca.SX) -> ca.SX:
    """The configuration (6 + n,) the decision variables describe (x = y = yaw = 0, spins 0)."""
    lay, card = model.layout, model.card
    config = ca.SX.zeros(6 + lay.n)
    for k, joints in enumerate(var.members):
        for joint in joints:
            config[6 + lay.coordinate_index(joint)] = x[k]
    pose = x[var.n_joint:]
    config[2], config[3], config[4] = pose[0], pose[1], pose[2]
    for k, joint in enumerate(card.settling):
        config[6 + lay.coordinate_index(joint)] = pose[3 + k]
    return config


@dataclasses.dataclass(frozen=True)
class RobotDecision:
    """The 3-D decision variables (:class:`Variables`) and the configuration they set; the
    design parameters from ``P``."""

    model: RobotModel
    variables: Variables

    def __call__(self, P: ca.SX, layout: Mapping[str, slice]) -> tuple[ca.SX, ca.SX, ca.SX]:
        x = ca.SX.sym("x", len(self.variables.lower))
        return x, configuration(self.model, self.variables, x), P[layout["p"]]


class RobotNLP(ConfigurationNLP):
    """A 3-D configuration NLP: the one NLP object of :class:`optim.nlp.ConfigurationNLP`
    (its solvers built on first use, solved in turn by :meth:`ConfigurationNLP.solve`) made
    from its definition (:func:`problem_definition`, from the disk cache where this code built
    it before), with the equalities of the 3-D model set per solve.

    Attributes
    ----------
    key
        Digest of what decides the NLP besides the code (the key of its compiled solver).
    variables
        Meaning and bounds of ``x``.
    constraint_names
        Name of every entry of ``g``: ``rest_<w>`` per wheel, ``balance`` for a balanced
        card (always an equality), ``touch_<w>`` per wheel that may meet the slope first,
        then the inequalities ``>= 0``; :meth:`bounds` gives the bounds of each solve.
    slope_wheels
        The wheels that may meet the slope first (the entries of ``f``).
    model
        The card's model the NLP is built on (:class:`dynamics.contact_model.RobotModel`:
        layout, compiled functions, Pinocchio reference), for what works with the NLP.
    values
        ``values(x, P) -> [value (1,), g, config]`` through numpy buffers.
    """

    def __init__(self, name: str, key: str, definition: ca.Function, slope_wheels: tuple[str, ...],
                 var: Variables, model: RobotModel, jit: bool = False) -> None:
        # -O0: compiling in seconds what -O1 takes over a minute for, at most of its speed.
        super().__init__(name, key, lambda: definition, jit, {SOLVERS[0]: SQP_OPTIONS}, ("-O0",))
        self.variables = var
        self.model = model
        self._names = tuple(definition.name_out()[3:])
        self.slope_wheels = slope_wheels
        self.n_wheels = sum(n.startswith("rest_") for n in self._names)
        # The rest equations: the wheels' and, balanced, the balance after them.
        self.n_rest = self.n_wheels + ("balance" in self._names)
        self._equality_jacobian: BufferedFunction | None = None

    @functools.cached_property
    def _symbolic(self) -> dict[str, ca.SX]:
        """The definition called on fresh symbols: ``x``, ``p``, ``f``, ``value``, ``g``,
        ``config``."""
        definition = self.definition
        x, P = ca.SX.sym("x", definition.size1_in(0)), ca.SX.sym("P", definition.size1_in(1))
        f, value, config, *g = definition(x, P)
        return {"x": x, "p": P, "f": f, "g": ca.vertcat(*g), "value": value, "config": config}

    @property
    def problem(self) -> dict[str, ca.SX]:
        """The symbolic problem ``x``, ``p``, ``f``, ``g``, ``value`` (the definition called on
        fresh symbols)."""
        return {k: self._symbolic[k] for k in ("x", "p", "f", "g", "value")}

    @functools.cached_property
    def evaluate(self) -> ca.Function:
        """``(x, P) -> (value, g, config)``: the indicator (J), the constraints and the
        configuration."""
        sym = self._symbolic
        return ca.Function("evaluate", [sym["x"], sym["p"]], [sym["value"], sym["g"], sym["config"]])

    @property
    def constraint_names(self) -> tuple[str, ...]:
        return self._names

    @property
    def n_x(self) -> int:
        return len(self.variables.lower)

    def bounds(self, support: np.ndarray, touch: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Bounds ``lbg``, ``ubg`` of ``g`` for the wheels resting on the ground ``support``
        (a mask over the wheels: rest equalities, the others at least ``SEPARATION_M`` above
        it) and the slope-touch equalities ``touch`` (a mask over :attr:`slope_wheels`;
        the other ``touch_`` rows are free)."""
        nw, nr, ns = self.n_wheels, self.n_rest, len(self.slope_wheels)
        lbg = np.zeros(len(self.constraint_names))
        ubg = np.full(len(self.constraint_names), np.inf)
        on = np.asarray(support, dtype=float) > 0.5
        lbg[:nw] = np.where(on, 0.0, SEPARATION_M)
        ubg[:nw] = np.where(on, 0.0, np.inf)
        ubg[nw:nr] = 0.0  # the balance
        equal = np.asarray(touch, dtype=float) > 0.5
        lbg[nr:nr + ns] = np.where(equal, 0.0, -np.inf)
        ubg[nr:nr + ns] = np.where(equal, 0.0, np.inf)
        return lbg, ubg

    def independent(self, x: np.ndarray, P: np.ndarray, bounds: tuple[np.ndarray, np.ndarray]
                    ) -> tuple[np.ndarray, np.ndarray]:
        """``bounds`` with each equality that the ones before it imply at ``x`` left free.

        Symmetry or the robot's shape can make an equality hold wherever the others do
        (the touch of a front wheel whose partner rests on the ground beside it, on an
        unyawed slope); stated again it makes the equalities' Jacobian rank-deficient, and
        the solvers then stall or stop at points that are not optima. An equality row whose
        gradient lies in the span of the earlier ones' (singular values below
        :data:`RANK_TOLERANCE` of the largest) is dropped.
        """
        lbg, ubg = bounds[0].copy(), bounds[1].copy()
        rows = [i for i in range(self.n_rest + len(self.slope_wheels)) if lbg[i] == ubg[i]]
        if self._equality_jacobian is None:
            sym = self._symbolic
            g = sym["g"][: self.n_rest + len(self.slope_wheels)]
            self._equality_jacobian = BufferedFunction(ca.Function(
                "equality_jacobian", [sym["x"], sym["p"]], [ca.jacobian(g, sym["x"])]))
        jac = self._equality_jacobian(x, P)[0]
        kept: list[int] = []
        for i in rows:
            trial = jac[kept + [i]]
            norms = np.linalg.norm(trial, axis=1, keepdims=True)
            sigma = np.linalg.svd(trial / np.where(norms > 0, norms, 1.0), compute_uv=False)
            if int(np.sum(sigma > RANK_TOLERANCE * sigma[0])) == len(trial):
                kept.append(i)
            else:
                lbg[i], ubg[i] = -np.inf, np.inf
        return lbg, ubg

    def slack(self, g: np.ndarray, lbg: np.ndarray) -> np.ndarray:
        """Each constraint's distance from its lower bound (``inf`` for a free row)."""
        return np.where(np.isfinite(lbg), g - lbg, np.inf)


def build_nlp3d(card: RobotCard, indicator: str = "Ta", symmetric: bool = False,
                slope_wheels: tuple[str, ...] | None = None, jit: bool = False) -> RobotNLP:
    """The NLP of a card (cached per process by :meth:`RobotCard.model_key`, the pairs of
    shapes kept apart, indicator, symmetry and the wheels that may meet the slope first,
    default those of :attr:`optim.robot_geometry.Geometry.front`). With ``jit`` its SQP is compiled
    (:mod:`dynamics.jit`: seconds, once per machine; each solve is then four to five
    times faster)."""
    geo = geometry(card)
    wheels = geo.front if slope_wheels is None else tuple(slope_wheels)
    # The self-collision margin decides which pairs are checked (optim.self_pairs).
    return _build(Keyed(card, (card.model_key(), geo.self_pairs, indicator, symmetric, wheels, definitions_key(),
                               bool(jit))))


@per_registry(16)
def _build(keyed: Keyed[RobotCard]) -> RobotNLP:
    card = keyed.value
    _, _, indicator, symmetric, slope_wheels, _, jit = keyed.key
    var = variables(card, symmetric)
    # What decides the NLP besides the code: the card's model (its URDF, joints, shapes...), the
    # pairs of shapes kept apart, the indicator, the symmetry, the slope's wheels, the families
    # defined outside :mod:`constraints` (by name and definition) and the margins' entries of P.
    key = hashlib.sha256(repr((*keyed.key[:-1], tuple(margin_slots(RobotCard).items()))).encode("utf-8")).hexdigest()
    name = f"nlp3d_{indicator}_{'sym' if symmetric else 'full'}"
    # The symbolic model takes a sixth of a second to build; its Function loads from the
    # disk cache in a hundredth (the planar NLPs' definitions are kept the same way).
    definition = stored(f"{name}_definition", key,
                        lambda: problem_definition(card, indicator, var, tuple(slope_wheels)))
    return RobotNLP(f"{name}{'_jit' if jit else ''}", key, definition, tuple(slope_wheels), var,
                    robot_model(card, geometry(card).points), jit)


def problem_definition(card: RobotCard, indicator: str, var: Variables, slope_wheels: tuple[str, ...]
                       ) -> ca.Function:
    """``(x, P) -> (f, value, config, g_1, ..., g_m)``: the objective (``-sense`` times the
    indicator, J), the indicator (J), the configuration and the constraints, each output
    named (``f``, ``value``, ``config``, then :attr:`RobotNLP.constraint_names`):
    :func:`optim.nlp_builder.nlp_definition` of the card's model, the contact sets masks in ``P``."""
    geo = geometry(card)
    model = robot_model(card, geo.points)
    # The slope's candidates in the card's wheel order, as the parameter vector's mask is.
    slope = tuple(w.name for w in card.wheels if w.name in slope_wheels)
    return nlp_definition(model, RobotDecision(model, var), RobotConstraints(card, geo), indicator, ContactSets(slope))



def clear_nlp3d_cache() -> None:
    """Forget the 3-D NLPs this process built (:func:`build_nlp3d`); the disk cache of their
    definitions stays (the next build loads its definition from it where it holds one)."""
    _build.cache_clear()


register_cache(_build.cache_clear)
