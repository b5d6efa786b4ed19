"""Compiled CasADi Functions of a robot card's 3-D model, built once per robot structure.

``ground(config, p) -> (residuals[nr], jacobian[nr x (6+n)])``: height of each tyre's
lowest point above the ground ``z = 0`` and, for a balanced card, the horizontal distance
of the COM from the line through the two wheels' ground contacts (``nr = nw + 1``), with
their derivative with respect to the configuration (the resting-pose solve).

``support(config, p) -> (points[3 x nw], com[3])``: each wheel's lowest point and the
robot's centre of mass, world (the static stability of a rest on some of the wheels).

``impact(config, p, normal[3], speed) -> M, A_ground, A_slope, h_slope, v1, com, J_com,
centres, axes``: mass matrix (nv, nv); contact rows of every wheel on the ground and on a
plane of unit ``normal`` (nw, nv); each wheel's height ``normal . point`` (nw,); the
pre-impact velocity (nv,): the robot translating at ``speed`` along +x, joints still,
wheels rolling on the ground when the card says so; COM (3,) and its Jacobian (3, nv);
wheel (disc) centres and spin axes as columns (3, nw).
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib

import casadi as ca

from ..buffered import BufferedFunction
from ..jit import stored
from ..keyed import Keyed
from . import model3d as m3
from .card import RobotCard
from .terrain import GROUND_NORMAL
from .model3d import rpy_matrix
from .tree import layout, parameter_symbols


@dataclasses.dataclass(frozen=True)
class RobotFunctions:
    """The compiled functions of one robot structure (see the module docstring)."""

    ground: BufferedFunction
    impact: BufferedFunction
    support: BufferedFunction
    total_mass: BufferedFunction


def structure_key(card: RobotCard) -> tuple:
    """What the model's expressions depend on: URDF, wheels, couplings, parameter targets, rolling, balance."""
    couplings = tuple((n, j.leader, j.ratio) for n, j in card.joints.items() if j.role == "coupled")
    targets = tuple((p.name, p.targets) for p in card.parameters)
    return (card.urdf.text, tuple(w.shape for w in card.wheels), couplings, targets, card.wheels_rolling,
            card.balanced)


def balance_residual(com: ca.SX, contacts: list[ca.SX]) -> ca.SX:
    """Horizontal distance (m) of the COM from the line through two ground contact points,
    positive to the left of the first towards the second: zero for a robot balanced on its
    two wheels, where gravity has no moment about that line (driving at constant speed,
    rolling resistance neglected)."""
    a, b = contacts
    ex, ey = b[0] - a[0], b[1] - a[1]
    return (ex * (com[1] - a[1]) - ey * (com[0] - a[0])) / ca.sqrt(ex * ex + ey * ey)


def symbolic_impact(card: RobotCard, config: ca.SX, p: ca.SX, normal: ca.SX, speed: ca.SX,
                    body_frame: bool = False) -> dict:
    """The impact data of :func:`robot_functions` as SX of the given symbols or expressions.

    With ``body_frame`` the generalized velocities take the base's twist in *base* axes
    (its origin's velocity and its angular velocity, both resolved in the base frame)
    instead of world axes: the kinematics then run with the base at the identity and
    depend on the joints only, the base's orientation entering through the normals
    ``R^T n`` alone, which makes much smaller derivatives for an NLP. Energies and
    projections do not depend on the velocity coordinates. ``M``, the contact rows and
    ``v1`` are then in those coordinates; heights, COM, its Jacobian (world velocity of
    the COM), centres, axes and contact points stay in the world.
    """
    R = rpy_matrix(config[3], config[4], config[5]) if body_frame else ca.SX.eye(3)
    origin = config[0:3] if body_frame else ca.SX.zeros(3)
    local = ca.vertcat(ca.SX.zeros(6), config[6:]) if body_frame else config
    kin = m3.kinematics(card, local, p)
    lay = kin.layout
    up, n = R.T @ ca.DM(GROUND_NORMAL), R.T @ normal
    ground = [m3.wheel_contact(kin, card, w, up) for w in card.wheels]
    slope = [m3.wheel_contact(kin, card, w, n) for w in card.wheels]
    v1 = ca.SX.zeros(lay.nv)
    velocity = R.T @ ca.vertcat(speed, 0, 0)
    v1[0:3] = velocity
    if card.wheels_rolling:
        for w, contact in zip(card.wheels, ground):
            v1[lay.velocity_index(w.joint)] = m3.rolling_spin(kin, card, w, velocity, contact.point)
    com, J_com = m3.com(kin)
    to_world = (lambda x: origin + R @ x)
    h_ground = ca.vertcat(*(ca.dot(ca.DM(GROUND_NORMAL), origin) + c.height for c in ground))
    # The rest equations: every wheel on the ground and, balanced, the COM over their contact line.
    rest = h_ground
    if card.balanced:
        rest = ca.vertcat(h_ground, balance_residual(to_world(com), [to_world(c.point) for c in ground]))
    return {
        "M": m3.mass_matrix(kin),
        "A_ground": ca.vertcat(*(c.row for c in ground)),
        "A_slope": ca.vertcat(*(c.row for c in slope)),
        "h_ground": h_ground, "rest": rest,
        "h_slope": ca.vertcat(*(ca.dot(normal, origin) + c.height for c in slope)),
        "v1": v1, "com": to_world(com), "J_com": R @ J_com,
        "centres": ca.horzcat(*(to_world(m3.wheel_centre(kin, card, w)) for w in card.wheels)),
        "axes": ca.horzcat(*(R @ m3.wheel_axis(kin, card, w) for w in card.wheels)),
        "total_mass": m3.total_mass(kin),
        "p_ground": ca.horzcat(*(to_world(c.point) for c in ground)),
        "kin": kin, "to_world": to_world, "R": R,
    }


IMPACT_OUTPUTS = ("M", "A_ground", "A_slope", "h_slope", "v1", "com", "J_com", "centres", "axes")


def _symbolic_functions(card: RobotCard) -> dict[str, ca.Function]:
    """The four Functions of the module docstring, built from the card's expressions."""
    lay = layout(card)
    config = ca.SX.sym("config", 6 + lay.n)
    p = parameter_symbols(card)
    normal = ca.SX.sym("normal", 3)
    speed = ca.SX.sym("speed")
    data = symbolic_impact(card, config, p, normal, speed)
    rest = data["rest"]
    return {
        "ground": ca.Function("ground", [config, p], [rest, ca.jacobian(rest, config)], ["config", "p"],
                              ["residuals", "jacobian"], {"cse": True}),
        "impact": ca.Function("impact", [config, p, normal, speed], [data[k] for k in IMPACT_OUTPUTS],
                              ["config", "p", "normal", "speed"], list(IMPACT_OUTPUTS), {"cse": True}),
        "support": ca.Function("support", [config, p], [data["p_ground"], data["com"]], ["config", "p"],
                               ["points", "com"], {"cse": True}),
        "total_mass": ca.Function("total_mass", [p], [data["total_mass"]]),
    }


def _functions(card: RobotCard) -> RobotFunctions:
    # Building the expressions takes about 0.2 s, a third of a 3-D evaluation's start-up:
    # they are kept on disk (dynamics.jit.stored), keyed on the card's structure, and built
    # only where the cache has none (then all four at once).
    key = hashlib.sha256(repr(structure_key(card)).encode("utf-8")).hexdigest()
    built: dict[str, ca.Function] = {}

    def function(name: str) -> ca.Function:
        def build() -> ca.Function:
            if not built:
                built.update(_symbolic_functions(card))
            return built[name]

        return stored(f"robot3d_{name}", key, build)

    return RobotFunctions(BufferedFunction(function("ground")), BufferedFunction(function("impact")),
                          BufferedFunction(function("support")), BufferedFunction(function("total_mass")))


@functools.lru_cache(maxsize=16)
def _cached(keyed: Keyed[RobotCard]) -> RobotFunctions:
    return _functions(keyed.value)


def robot_functions(card: RobotCard) -> RobotFunctions:
    """The compiled functions of a card's structure (built on first use in each process)."""
    return _cached(Keyed(card, structure_key(card)))
