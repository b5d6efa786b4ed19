"""The robot at rest on flat ground: on every wheel, or on those that can carry it.

The given joint angles fix the shape of the robot except for its settling joints (a
passive differential, rocker-bogie pivots: ``pose = "settle"`` in the card). The unknowns
are the base height, roll and pitch and the settling joints' angles (x, y and yaw stay 0:
the robot heads along +x); a wheel rests on the ground ``z = 0`` when its lowest point
lies on it. They are solved by Gauss-Newton on the wheels' heights to 1e-13 m.

On every wheel. With as many wheels as unknowns the pose is generically unique (a
four-wheeled robot with a differential, a six-wheeled rocker-bogie). With more wheels
than unknowns every wheel reaches the ground only where the shape allows it (a
four-wheeled robot without suspension in a mirror-symmetric stance).

On some of them. Where not every wheel can reach the ground, the robot rests on as many
wheels as there are unknowns, the others off the ground (for four wheels and no
suspension: a tripod). Of those stances, the ones that leave no wheel inside the ground
are the faces of the wheels' lower hull; the robot stands on the one whose support
polygon (the convex hull of its contact points seen from above) holds the centre of
mass, as a table with one short leg settles on the three legs the centre of mass lies
over. Where several do (a centre of mass over the edge two of them share), the one that
holds it furthest inside is taken. Where none does the robot tips over: the pose is
refused, naming the stance that came closest. For settling joints the centre-of-mass
test is the rigid body's (a passive joint's own balance is not checked).

Balanced. Two wheels fix the height and the roll but not the pitch: such a robot (a
wheel-legged biped) cannot rest, and stands only while its controller balances it. A card
with ``[approach] balanced = true`` meets the slope in the state that controller holds at
constant speed on flat ground: the COM above the line through the two ground contacts, so
that gravity has no moment about it. That distance, zero, is one more rest equation, the
one that fixes the pitch; every indicator then follows from the impact model as for any
robot (the controller's torques are finite, so they impart no impulse in the instant of
impact).
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from typing import Mapping

import numpy as np

from ..errors import PoseError
from .card import RobotCard
from .functions3d import robot_functions
from .pose import POSE_TOLERANCE_M, SOLVE_TOLERANCE_M, configuration_vector, joint_text
from .tree import layout

MAX_ITERATIONS = 50


@dataclasses.dataclass(frozen=True)
class RestingPose:
    """The robot at rest on flat ground.

    Attributes
    ----------
    config
        Configuration (6 + n,) in the layout of :mod:`dynamics.robot.tree`.
    supporting
        Wheels on the ground, in card order.
    stability_margin_m
        Distance of the centre of mass's vertical projection inside the support polygon
        of the supporting wheels, m, where the robot rests on some of its wheels (NaN when
        it rests on every wheel: that margin is a feasibility constraint, not part of the pose).
    """

    config: np.ndarray
    supporting: tuple[str, ...]
    stability_margin_m: float = math.nan


def pose_unknowns(card: RobotCard) -> list[int]:
    """Configuration indices the resting pose solves for: height, roll, pitch, settling joints."""
    lay = layout(card)
    return [2, 3, 4] + [6 + lay.coordinate_index(j) for j in card.settling]


def rest_equations(card: RobotCard) -> int:
    """Number of rest equations of :func:`robot_functions`' ``ground``: one per wheel and,
    for a balanced card, the balance (the last)."""
    return len(card.wheels) + (1 if card.balanced else 0)


def rest_pose(card: RobotCard, joints: Mapping[str, float], p: np.ndarray | None = None) -> np.ndarray:
    """Configuration (6 + n,) of the robot at rest (:func:`resting_pose`)."""
    return resting_pose(card, joints, p).config


def resting_pose(card: RobotCard, joints: Mapping[str, float], p: np.ndarray | None = None) -> RestingPose:
    """The robot at rest on flat ground (see the module docstring), solved at every call
    (nothing is kept from one call to the next: a timed re-plan pays for its pose).

    Raises
    ------
    PoseError
        If the pose is undetermined (fewer wheels than unknowns, the balance counting as
        one more for a balanced card), does not converge, tips the base beyond 90 degrees,
        leaves a balanced robot unbalanced, or has no statically stable rest.
    """
    p = card.parameter_vector() if p is None else np.asarray(p, dtype=float)
    unknowns = pose_unknowns(card)
    wheels = len(card.wheels)
    equations = rest_equations(card)
    if equations < len(unknowns):
        balance = ("; a robot on two wheels stands only balanced: state [approach] balanced = true in its card"
                   if wheels == 2 and len(unknowns) == 3 and not card.balanced else "")
        raise PoseError(f"the resting pose of {card.name!r} is undetermined: {wheels} wheels cannot fix "
                        f"{len(unknowns)} unknowns (height, roll, pitch and {len(unknowns) - 3} settling joints)"
                        f"{balance}")
    ground = robot_functions(card).ground
    where = joint_text(card, joints)
    start = configuration_vector(card, joints)
    residuals, _ = ground(start, p)
    start[2] = -float(np.mean(residuals[:wheels]))
    config, residuals = _settle(ground, start, p, unknowns, list(range(equations)))
    heights = residuals[:wheels]
    if not np.all(np.isfinite(config)) or not np.all(np.isfinite(residuals)):
        raise PoseError(f"{where} has no resting pose with every wheel on flat ground")
    if float(np.max(np.abs(heights))) <= POSE_TOLERANCE_M:
        if card.balanced and abs(residuals[-1]) > POSE_TOLERANCE_M:
            raise PoseError(f"{where} cannot balance on flat ground: its centre of mass stays {residuals[-1]:+.4g} m "
                            "from the line through the wheels' ground contacts")
        _check_tilt(where, config)
        return RestingPose(config, tuple(w.name for w in card.wheels))
    worst = int(np.argmax(np.abs(heights)))
    every = (f"wheel {card.wheels[worst].name!r} stays {heights[worst]:+.4g} m from it with every wheel down")
    if equations == len(unknowns):
        raise PoseError(f"{where} cannot rest with every wheel on flat ground: {every} (let a joint settle, or "
                        "change the angles)")
    return _rest_on_some(card, p, config, unknowns, where, every)


def _rest_on_some(card: RobotCard, p: np.ndarray, start: np.ndarray, unknowns: list[int], where: str,
                  every: str) -> RestingPose:
    """The statically stable rest on ``len(unknowns)`` of the wheels, the others off the ground."""
    functions = robot_functions(card)
    names = [w.name for w in card.wheels]
    stances: dict[tuple[str, ...], RestingPose] = {}
    for rows in itertools.combinations(range(len(names)), len(unknowns)):
        config, heights = _settle(functions.ground, start, p, unknowns, list(rows))
        if not (np.all(np.isfinite(config)) and np.all(np.isfinite(heights))):
            continue
        _, jacobian = functions.ground(config, p)
        determined = np.linalg.matrix_rank(jacobian[np.ix_(list(rows), unknowns)]) == len(unknowns)
        on_ground = float(np.max(np.abs(heights[list(rows)]))) <= POSE_TOLERANCE_M
        # A stance that puts another wheel inside the ground is not a face of the lower hull.
        if not (determined and on_ground and float(np.min(heights)) >= -POSE_TOLERANCE_M):
            continue
        if max(abs(config[3]), abs(config[4])) >= math.pi / 2:
            continue
        supporting = tuple(n for n, h in zip(names, heights) if h <= POSE_TOLERANCE_M)
        if supporting not in stances:
            points, com = functions.support(config, p)
            margin = support_margin(points[:2, [names.index(n) for n in supporting]], com[:2])
            stances[supporting] = RestingPose(config, supporting, margin)
    if not stances:
        raise PoseError(f"{where} has no resting pose on flat ground: {every}, and no {len(unknowns)} of its "
                        f"{len(names)} wheels carry it with the others off the ground")
    best = max(stances.values(), key=lambda s: s.stability_margin_m)  # the first of equals, in card order
    if not best.stability_margin_m >= -POSE_TOLERANCE_M:
        raise PoseError(f"{where} has no statically stable rest on flat ground: {every}, and on every stance that "
                        f"keeps the others off it the centre of mass lies outside the support polygon (on "
                        f"{', '.join(best.supporting)}, the closest, {-best.stability_margin_m:.4g} m outside)")
    return best


def support_margin(points_xy: np.ndarray, com_xy: np.ndarray) -> float:
    """Signed distance (m) of ``com_xy`` (2,) inside the convex hull of ``points_xy`` (2, k):
    the least distance to the hull's edge lines, positive inside, negative outside
    (the largest excess over an edge line); ``-inf`` if the points are collinear."""
    ring = _hull(np.asarray(points_xy, dtype=float).T)
    if len(ring) < 3:
        return -math.inf
    margins = []
    for a, b in zip(ring, np.roll(ring, -1, axis=0)):
        edge = b - a
        # Counter-clockwise ring: inside is to the left of each edge.
        margins.append(float(edge[0] * (com_xy[1] - a[1]) - edge[1] * (com_xy[0] - a[0])) / float(np.hypot(*edge)))
    return min(margins)


def _hull(pts: np.ndarray) -> np.ndarray:
    """Convex hull (counter-clockwise, Andrew's monotone chain) of points (k, 2)."""
    order = sorted(map(tuple, pts))
    if len(order) < 3:
        return np.array(order)

    def half(points: list) -> list:
        chain: list = []
        for q in points:
            while len(chain) >= 2 and _cross(chain[-2], chain[-1], q) <= 1e-15:
                chain.pop()
            chain.append(q)
        return chain

    lower, upper = half(order), half(order[::-1])
    return np.array(lower[:-1] + upper[:-1])


def _cross(o: tuple, a: tuple, b: tuple) -> float:
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def _settle(ground, config: np.ndarray, p: np.ndarray, unknowns: list[int], rows: list[int]
            ) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Newton (least squares where over-determined) on the heights of ``rows`` from ``config``.

    The heights and Jacobian of the step the line search takes are those of the next
    iteration: each configuration is evaluated once.
    """
    config = config.copy()
    heights, jac = ground(config, p)
    index, columns = np.asarray(rows), np.asarray(unknowns)
    block, square = np.ix_(index, columns), len(rows) == len(unknowns)
    for _ in range(MAX_ITERATIONS):
        error = float(np.abs(heights[index]).max())  # NaN where any height is
        if not math.isfinite(error) or error <= SOLVE_TOLERANCE_M:
            break
        step = _step(jac[block], -heights[index], square)
        taken = _line_search(ground, config, p, columns, index, step, error)
        if taken is None:
            if len(rows) > len(unknowns):  # the least-squares rest of too many wheels: no step lowers it
                break
            config = config.copy()
            config[columns] += step / 16.0
            heights, jac = ground(config, p)
        else:
            config, heights, jac = taken
    return config, heights


def _step(jacobian: np.ndarray, rhs: np.ndarray, square: bool) -> np.ndarray:
    """The Gauss-Newton step: the solution where square (an LU solve, a fifth of a least-squares
    one's cost), the least-squares one where over-determined or where the square block is singular."""
    if square:
        try:
            return np.linalg.solve(jacobian, rhs)
        except np.linalg.LinAlgError:
            pass
    return np.linalg.lstsq(jacobian, rhs, rcond=None)[0]


def _line_search(ground, config: np.ndarray, p: np.ndarray, columns: np.ndarray, index: np.ndarray,
                 step: np.ndarray, error: float) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """The first of the shortening steps that lowers the (finite) ``error``: configuration, heights, Jacobian."""
    for scale in (1.0, 0.5, 0.25, 0.125, 0.0625):
        trial = config.copy()
        trial[columns] += scale * step
        heights, jac = ground(trial, p)
        # A NaN or infinite height makes the maximum NaN or infinite: never below a finite error.
        if float(np.abs(heights[index]).max()) < error:
            return trial, heights, jac
    return None


def _check_tilt(where: str, config: np.ndarray) -> None:
    if max(abs(config[3]), abs(config[4])) >= math.pi / 2:
        raise PoseError(f"{where} rests with the base rolled {math.degrees(config[3]):.4g} deg and pitched "
                        f"{math.degrees(config[4]):.4g} deg, beyond +-90 deg")
