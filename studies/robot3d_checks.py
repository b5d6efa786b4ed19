"""Checks of the 3-D model, computed for the report: Pinocchio agreement and planar equivalence.

- Pinocchio: for each shipped robot, random configurations and random design parameter
  values (each within +-30 % of the card's): the largest relative difference between the
  symbolic model and Pinocchio in the mass matrix (CRBA), the COM and its Jacobian, and
  every wheel's contact row against a random plane.
- Planar equivalence: the thesis platform's 3-D card with the differential locked, in
  random symmetric configurations meeting unyawed slopes at random angles and speeds,
  against the planar model, both wheel-spin conventions: the largest difference in the
  energies (J) and per-wheel impulses (N s), and whether the active contacts agree.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from admissible_energy.dynamics.errors import PoseError
from admissible_energy.dynamics.indicators import evaluate
from admissible_energy.dynamics.platform import JOINTS, Platform
from admissible_energy.dynamics.robot import model3d as m3
from admissible_energy.dynamics.robot.card import RobotCard
from admissible_energy.dynamics import indicator_names
from admissible_energy.dynamics.robot.indicators3d import evaluate3d
from admissible_energy.dynamics.robot.reference3d import RobotReference
from admissible_energy.dynamics.robot.terrain import Terrain
from admissible_energy.dynamics.robot.tree import layout, parameter_symbols

CONTACT_MAP = {"front_slope": ("front_left/slope", "front_right/slope"),
               "front_ground": ("front_left/ground", "front_right/ground"),
               "rear_ground": ("rear_left/ground", "rear_right/ground")}
ENERGIES = tuple(name for name, _ in indicator_names.ENERGIES)


def pinocchio_agreement(card: RobotCard, n: int = 20, seed: int = 1) -> dict[str, float]:
    """Largest relative difference per quantity over ``n`` random configurations and parameters."""
    lay = layout(card)
    config, p, normal = ca.SX.sym("c", 6 + lay.n), parameter_symbols(card), ca.SX.sym("n", 3)
    kin = m3.kinematics(card, config, p)
    c, J = m3.com(kin)
    rows = ca.vertcat(*(m3.wheel_contact(kin, card, w, normal).row for w in card.wheels))
    f = ca.Function("model", [config, p, normal], [m3.mass_matrix(kin), c, J, rows])
    rng = np.random.default_rng(seed)
    worst = {"mass matrix": 0.0, "COM": 0.0, "COM Jacobian": 0.0, "contact rows": 0.0}
    for _ in range(n):
        x = np.concatenate([rng.uniform(-1, 1, 3), rng.uniform(-np.pi, np.pi, 3), rng.uniform(-1.5, 1.5, lay.n)])
        pv = card.parameter_vector() * rng.uniform(0.7, 1.3, len(card.parameters))
        nv = rng.normal(size=3)
        nv /= np.linalg.norm(nv)
        ref = RobotReference(card, pv)
        M, com, J_com, A = (np.array(v) for v in f(x, pv, nv))
        com_ref, J_ref = ref.com(x)
        A_ref = np.array([ref.wheel_contact(x, w, nv)[2] for w in card.wheels])
        for key, ours, theirs in (("mass matrix", M, ref.mass_matrix(x)), ("COM", com.ravel(), com_ref),
                                  ("COM Jacobian", J_com, J_ref), ("contact rows", A, A_ref)):
            worst[key] = max(worst[key], float(np.max(np.abs(ours - theirs)) / max(1.0, np.max(np.abs(theirs)))))
    return worst


def planar_equivalence(platform: Platform, card: RobotCard, spins_locked: bool, n: int = 100,
                       seed: int = 2) -> dict[str, float]:
    """Largest energy (J) and impulse (N s) differences and active-contact agreement over ``n`` cases."""
    card = card.with_convention(spins_locked=spins_locked)
    planar_platform = platform.replace(spins_locked=spins_locked)
    rng = np.random.default_rng(seed + int(spins_locked))
    lo = np.array([platform.joint_limits_rad[j][0] for j in JOINTS])
    hi = np.array([platform.joint_limits_rad[j][1] for j in JOINTS])
    energy, impulse, same, cases = 0.0, 0.0, 0, 0
    while cases < n:
        q = rng.uniform(lo, hi)
        theta, speed = rng.uniform(math.radians(5), math.radians(85)), rng.uniform(0.3, 3.0)
        try:
            planar = evaluate(planar_platform, q, theta, speed)
        except PoseError:
            continue
        ours = evaluate3d(card, Terrain(theta), dict(zip(JOINTS, q)), speed)
        cases += 1
        energy = max(energy, max(abs(getattr(ours, k) - getattr(planar, k)) for k in ENERGIES))
        impulse = max(impulse, max(abs(ours.impulses_Ns[c] - v) for k, v in planar.impulses_Ns.items()
                                   for c in CONTACT_MAP[k]))
        same += set(ours.active_contacts) == {c for k in planar.active_contacts for c in CONTACT_MAP[k]}
    return {"cases": cases, "energy_J": energy, "impulse_Ns": impulse, "same_contacts": same}
