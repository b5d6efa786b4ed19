"""The impulses of one time step of a planar robot on its wheels: contacts, their friction, joint friction.

A velocity-level (Moreau) step of :mod:`dynamics.servo_approach` moves from the free velocity
``v_free`` (gravity, the velocity terms and the servos' torques over the step) to the velocity after
the step's impulses ``v = v_free + M^-1 A^T lambda`` on the rows ``A`` (:func:`step_rows`):

- each wheel near the terrain: its normal velocity at least the gap's closing in the step
  (``lambda_n >= 0``, complementary), and its tread's slip along the terrain, the friction impulse
  within Coulomb's cone ``|lambda_t| <= mu lambda_n`` and against the slip at its bound;
- each joint: its rate held by the gears' dry friction, the impulse within the friction torque times
  the step.

:func:`step_impulses` solves the complementarity problem by active sets: each impulse held (its row's
velocity at its target), open (a contact leaving: zero) or at its bound, the states updated until the
solution satisfies them, starting from the last step's (a rolling robot keeps them).
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from .errors import SimulationError
from .impact_flight import NEAR_M, WHEELS
from .model import JOINT_COORDS, N_COORDS

#: Updates of the impulses' states at most in a step (one or two settle a rolling robot's).
ACTIVE_SET_ITERATIONS = 12
#: The coordinates each wheel's absolute angle adds (:func:`dynamics.model.kinematics`): its rate
#: is this row times the velocity.
WHEEL_ANGLE_ROWS = {"rear": (2, 3, 4, 7), "front": (2, 5, 6, 8)}
#: Each joint coordinate's rate as a row of the velocity.
_JOINT_ROWS = np.eye(N_COORDS)[list(JOINT_COORDS)]


def step_rows(near: list[tuple], radii: Sequence[float], jacobians: tuple[np.ndarray, np.ndarray], dt: float,
          joint_bounds: np.ndarray | None) -> tuple[np.ndarray, list[tuple]]:
    """The step's constraint rows (k, 9) and what each is: ``("n", bound, key)`` a wheel's normal velocity
    (at least ``bound``, m/s: the gap closed in the step), ``("t", normal index, key)`` its slip, with
    Coulomb's bound, ``("j", bound, key)`` a joint's rate held by its friction impulse up to ``bound`` (N m s;
    ``joint_bounds`` ``None``: no joint rows). ``key`` names the impulse for the next step's warm start."""
    rows, kinds = [], []
    for i, w in enumerate(WHEELS):
        gap, nx, nz = near[i][0], near[i][1], near[i][2]
        if gap >= NEAR_M:
            continue
        J = jacobians[i]
        rows.append(nx * J[0] + nz * J[1])
        # Moreau's: a gap may close within the step, a closed contact keeps its normal velocity >= 0 (no push
        # out of a penetration: its velocity would be the state's, and a millimetre per second counts here).
        kinds.append(("n", -max(gap, 0.0) / dt, ("n", w)))
        slip = nz * J[0] - nx * J[1]  # along the tangent (n_z, -n_x), plus the tread's motion r * spin rate
        slip[list(WHEEL_ANGLE_ROWS[w])] += radii[i]
        rows.append(slip)
        kinds.append(("t", len(rows) - 2, ("t", w)))
    if joint_bounds is not None:
        rows.extend(_JOINT_ROWS)
        kinds.extend(("j", float(b), ("j", k)) for k, b in enumerate(joint_bounds))
    return np.array(rows).reshape(-1, N_COORDS), kinds


def step_impulses(M: np.ndarray, v_free: np.ndarray, rows: np.ndarray, kinds: list[tuple], mu: float,
                  warm: dict, MinvAT: np.ndarray | None = None) -> np.ndarray:
    """The velocity (9,) after the step's impulses on ``rows`` (k, 9) of ``kinds`` (:func:`step_rows`) from
    ``v_free`` (9,), ``M`` the mass matrix (9, 9), ``mu`` Coulomb's coefficient: normal impulses >= 0 and
    complementary to the normal velocity's bound, friction impulses within their bounds and against the
    slip where they reach them. Each impulse is *held* (its row's velocity kept at its target: a contact
    made, a tread rolling, a joint stuck) or *at a bound* (a contact open: 0; a slip, a joint sliding:
    the bound against it); the states are updated until the solution satisfies them all, starting from
    the last step's (``warm``, updated: a rolling robot keeps them from step to step). ``MinvAT``:
    ``M^-1 rows^T`` (9, k) if already solved for.

    Raises
    ------
    SimulationError
        The states did not settle within :data:`ACTIVE_SET_ITERATIONS` updates (the impact-ahead
        policy then predicts kinematically).
    """
    if not len(rows):
        return v_free
    A = rows
    if MinvAT is None:
        MinvAT = np.linalg.solve(M, A.T)
    W = A @ MinvAT
    free = A @ v_free
    targets = np.array([kind[1] if kind[0] == "n" else 0.0 for kind in kinds])
    state = np.array([warm.get(kind[2], 0) for kind in kinds], dtype=float)  # 0 held, -1/+1 at bound, 2 open
    n = len(kinds)
    lam = np.zeros(n)
    settled = False
    for _ in range(ACTIVE_SET_ITERATIONS):
        lam = _solve_states(W, free, targets, kinds, mu, state)
        residual = free + W @ lam - targets
        new = state.copy()
        for i, kind in enumerate(kinds):
            if kind[0] == "n":
                if state[i] == 0:
                    new[i] = 2.0 if lam[i] < 0.0 else 0.0
                else:
                    new[i] = 0.0 if residual[i] < -1e-12 else 2.0
                continue
            bound = mu * max(lam[kind[1]], 0.0) if kind[0] == "t" else kind[1]
            if state[i] == 0:
                if abs(lam[i]) > bound + 1e-12:
                    new[i] = math.copysign(1.0, lam[i])
            elif residual[i] * state[i] > 1e-12:  # at its bound, yet the row's velocity would turn back
                new[i] = 0.0
        if np.array_equal(new, state):
            settled = True
            break
        state = new
    if not settled:
        # The last iterate may leave a contact closing or a friction impulse outside its cone.
        raise SimulationError(f"the step's contact and friction impulses did not settle in "
                              f"{ACTIVE_SET_ITERATIONS} active-set rounds")
    warm.clear()
    warm.update({kind[2]: float(s) for kind, s in zip(kinds, state)})
    return v_free + MinvAT @ lam


def _solve_states(W: np.ndarray, free: np.ndarray, targets: np.ndarray, kinds: list[tuple], mu: float,
                  state: np.ndarray) -> np.ndarray:
    """The impulses with each one held (state 0: its row's velocity at its target), open (2: zero) or at its
    bound (-1, +1: a joint's bound, or Coulomb's times its normal impulse: a column of that normal's)."""
    lam = np.zeros(len(kinds))
    unknown, coupled = [], []
    for i, kind in enumerate(kinds):
        if kind[0] == "n":
            if state[i] == 0:
                unknown.append(i)
        elif kind[0] == "t":
            if state[kind[1]] == 0:
                (unknown if state[i] == 0 else coupled).append(i)
        elif state[i] == 0:
            unknown.append(i)
        else:
            lam[i] = state[i] * kind[1]
    if not unknown:
        return lam
    B = W[:, unknown]
    for i in coupled:  # a slip's impulse: its bound's sign times mu times its normal impulse
        B[:, unknown.index(kinds[i][1])] += state[i] * mu * W[:, i]
    rhs = (targets - free - W @ lam)[unknown]
    try:
        sol = np.linalg.solve(B[unknown], rhs)
    except np.linalg.LinAlgError:  # dependent rows (two held contacts fixing the same motion)
        sol = np.linalg.lstsq(B[unknown], rhs, rcond=None)[0]
    lam[unknown] = sol
    for i in coupled:
        lam[i] = state[i] * mu * lam[kinds[i][1]]
    return lam
