"""The competent batch baseline: one Pinocchio pass per configuration, then T_a of every
configuration at once with numpy.

What a strong user writes without the toolkit to evaluate T_a over many configurations:
a single pass over them computes each contact pose, mass matrix (CRBA) and contact rows
(frame Jacobians), the only parts Pinocchio cannot batch; the impact and T_a are then
vectorised over the configurations: the locked mass matrix factorised once per
configuration in one stacked solve, the four candidate contact sets tried on all
configurations at once, each configuration taking the first set whose LCP sign
conditions hold (the rule of the fd peer, :class:`studies.benchmark.peers.PinocchioPoint`).
"""

from __future__ import annotations

import math
import time

import numpy as np

from admissible_energy.dynamics.errors import AdmissibleError
from admissible_energy.dynamics.platform import Platform

from .peers import PinocchioPoint
from .solves import Problem

LABEL = "Pinocchio one-pass loop + numpy-vectorised impact and T_a"
#: Sign conditions hold to this, N s and m/s (as the fd peer's).
SIGN_TOLERANCE = 1e-9
CANDIDATE_ROWS = ([0], [0, 1], [0, 2], [0, 1, 2])


def _pass(point: PinocchioPoint, q: np.ndarray, angle_rad: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mass matrices (n, 9, 9), contact rows (n, 3, 9) and which poses exist (n,)."""
    n = len(q)
    M, A, ok = np.zeros((n, 9, 9)), np.zeros((n, 3, 9)), np.zeros(n, dtype=bool)
    ref = point.ref
    for i, qi in enumerate(q):
        try:
            g = ref.contact_pose(qi)
            M[i], A[i], ok[i] = ref.mass_matrix(g), ref.contact_rows(g, angle_rad), True
        except AdmissibleError:
            M[i], A[i] = np.eye(9), np.eye(3, 9)  # harmless stand-ins, masked out below
    return M, A, ok


def _admissible(point: PinocchioPoint, M: np.ndarray, A: np.ndarray) -> np.ndarray:
    """T_a (J) of every configuration (NaN where no candidate set is consistent)."""
    f = point.free
    Mf, Af = M[:, f][:, :, f], A[:, :, f]
    v1 = point.v1[f]
    X = np.linalg.solve(Mf, np.swapaxes(Af, 1, 2))  # M_ff^-1 A_f^T for every configuration
    start = (np.broadcast_to(v1, (len(M), len(f))) if not point.platform.spins_locked
             else np.linalg.solve(Mf, (M @ point.v1)[:, f][..., None])[..., 0])
    values, done = np.full(len(M), math.nan), np.zeros(len(M), dtype=bool)
    for rows in CANDIDATE_ROWS:
        Ar, Xr = Af[:, rows], X[:, :, rows]
        W = Ar @ Xr
        impulses = np.linalg.solve(W, -(Ar @ v1)[..., None])[..., 0]
        v2 = v1 + (Xr @ impulses[..., None])[..., 0]
        others = [i for i in (1, 2) if i not in rows]
        ok = np.all(impulses >= -SIGN_TOLERANCE, axis=1)
        if others:
            ok &= np.all(np.einsum("nrk,nk->nr", Af[:, others], v2) >= -SIGN_TOLERANCE, axis=1)
        va = v2 if not point.platform.spins_locked else start + (
            Xr @ np.linalg.solve(W, -(Ar @ start[..., None])))[..., 0]
        new = ok & ~done
        values[new] = 0.5 * np.einsum("ni,nij,nj->n", va, Mf, va)[new]
        done |= ok
    return values


def vectorised_ta(platform: Platform, q: np.ndarray, angle_deg: float) -> tuple[float, float, np.ndarray]:
    """Wall and process CPU time (s) of the baseline over ``q`` (n, 4), and T_a (J, NaN where undefined)."""
    point = PinocchioPoint(platform, Problem("max", angle_deg))
    c0, t0 = time.process_time(), time.perf_counter()
    M, A, ok = _pass(point, q, math.radians(angle_deg))
    values = _admissible(point, M, A)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    return wall, cpu, np.where(ok, values, math.nan)
