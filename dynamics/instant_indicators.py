"""Admissible kinetic energy and active contacts at any instant of a motion.

:func:`dynamics.indicators.evaluate` builds the impact problem at one instant: the front
wheels meeting a slope from flat ground, the robot at rest on its wheels. Here the same
impact problem (:class:`dynamics.impact.ImpactProblem`, solved by the same solvers) and
the same projectors (4.9)-(4.10) are built for any state ``(g, v)`` of the planar model
and any set of wheel contacts, each given by its wheel and the outward terrain normal at
it: the normal under the wheel (a contact it rolls on, unilateral) or the normal of the
contact it is about to make (a new contact, whose normal velocity the impact stops). A
contact row is ``n^T J_c(g)``, ``J_c`` the Jacobian of the wheel centre, as in
:func:`dynamics.model.contact_rows` (the contact point lies on the normal through the
centre, so the spin drops out). At the front wheels' first contact with a slope the
contacts ``front`` (slope normal, new), ``front`` (ground, existing) and ``rear``
(ground, existing) give back :func:`~dynamics.indicators.evaluate`'s T_a exactly.

A later impact, such as the rear wheels reaching the slope while the front wheels are
already on it, is the problem with the rear wheel's slope normal new and the contacts
the robot already has unilateral.
"""

from __future__ import annotations

import dataclasses
import functools
from typing import Sequence

import casadi as ca
import numpy as np

from .buffered import BufferedFunction
from .errors import InputError
from .impact import ImpactProblem
from .indicators import DEFAULT_METHOD, METHODS, admissible_energy, kinetic_energy, lock_rows
from .model import N_COORDS, kinematics, mass_matrix
from .platform import PARAMETER_NAMES, Platform, require_platform

WHEEL_NAMES = ("rear", "front")


@dataclasses.dataclass(frozen=True)
class WheelContact:
    """One wheel contact of the planar model.

    Attributes
    ----------
    name
        A label for reports (``"rear_slope"``...).
    wheel
        ``"rear"`` or ``"front"`` (the lumped wheel pair).
    normal
        Outward unit terrain normal at the contact, (n_x, n_z), shape (2,).
    new
        Whether the contact is being made (the impact stops its normal velocity) rather
        than one the wheel already rests on (unilateral: it may open).
    """

    name: str
    wheel: str
    normal: tuple[float, float]
    new: bool = False


@dataclasses.dataclass(frozen=True)
class InstantIndicators:
    """Energies and active contacts of one state and contact set.

    Attributes
    ----------
    T, Ta, Tc, Ta_ul, T_post
        Kinetic, admissible (joints locked), constrained, unlocked-admissible and
        post-impact kinetic energies, J (as :class:`dynamics.indicators.Indicators`).
    active_contacts
        Names of the contacts carrying an impulse: every new contact and the active
        unilateral ones.
    impulses_Ns
        Normal impulse of each contact per physical wheel (half the lumped value), N s.
    va
        Admissible generalized velocity, shape (9,).
    rows
        Contact rows in the order of the contacts given, shape (k, 9).
    """

    T: float
    Ta: float
    Tc: float
    Ta_ul: float
    T_post: float
    active_contacts: tuple[str, ...]
    impulses_Ns: dict[str, float]
    va: np.ndarray
    rows: np.ndarray


@functools.lru_cache(maxsize=1)
def state_functions() -> ca.Function:
    """``state(g[9], p) -> (M[9x9], J_rear[2x9], J_front[2x9])``: mass matrix and wheel-centre Jacobians."""
    g = ca.SX.sym("g", N_COORDS)
    p = ca.SX.sym("p", len(PARAMETER_NAMES))
    kin = kinematics(g, p)
    jacobians = [ca.jacobian(kin.points[f"{w}_wheel"], g) for w in WHEEL_NAMES]
    return ca.Function("state", [g, p], [mass_matrix(g, p), *jacobians], ["g", "p"], ["M", "J_rear", "J_front"])


@functools.lru_cache(maxsize=1)
def _buffered_state() -> BufferedFunction:
    """:func:`state_functions` with dense outputs, called through numpy buffers (no DM conversions)."""
    f = state_functions()
    g, p = f.sx_in()
    return BufferedFunction(ca.Function("state_dense", [g, p], [ca.densify(o) for o in f(g, p)]))


def contact_row(jacobians: dict[str, np.ndarray], contact: WheelContact) -> np.ndarray:
    """The row ``n^T J_wheel`` (9,) of one contact: normal velocity of its wheel centre, m/s."""
    return np.asarray(contact.normal, dtype=float) @ jacobians[contact.wheel]


def _checked(contacts: Sequence[WheelContact]) -> list[WheelContact]:
    """The contacts, their wheels and normals validated (one-line :class:`InputError`)."""
    out = list(contacts)
    if not out:
        raise InputError("contacts is empty; give at least one wheel contact")
    for c in out:
        if c.wheel not in WHEEL_NAMES:
            raise InputError(f"contact {c.name!r} wheel is {c.wheel!r}; allowed: {', '.join(WHEEL_NAMES)}")
        n = np.asarray(c.normal, dtype=float)
        if n.shape != (2,) or not np.all(np.isfinite(n)) or abs(float(np.linalg.norm(n)) - 1.0) > 1e-9:
            raise InputError(f"contact {c.name!r} normal is {np.asarray(c.normal).tolist()}; "
                             "it must be a finite unit 2-vector (n_x, n_z)")
    return out


def _state(g: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    arrays = []
    for name, value in (("g", g), ("v", v)):
        a = np.asarray(value, dtype=float).ravel()
        if a.shape != (N_COORDS,) or not np.all(np.isfinite(a)):
            raise InputError(f"{name} must be {N_COORDS} finite numbers (x, z, pitch, RE, RS, FS, FE, spins), "
                             f"got {a.size}")
        arrays.append(a)
    return arrays[0], arrays[1]


def instant_indicators(platform: Platform, g: Sequence[float], v: Sequence[float],
                       contacts: Sequence[WheelContact], method: str = DEFAULT_METHOD,
                       spins_locked: bool | None = None,
                       evaluated: tuple[np.ndarray, dict[str, np.ndarray]] | None = None) -> InstantIndicators:
    """T_a and the active contacts of state ``(g, v)`` with the given wheel contacts.

    Parameters
    ----------
    platform
        Vehicle description (its parameters; the lumped planar model).
    g, v
        Generalized coordinates and velocities of :mod:`dynamics.model`, shape (9,) each
        (m, rad; m/s, rad/s).
    contacts
        Wheel contacts with their normals; the new ones form the impact's equality rows,
        the others its unilateral rows.
    method
        Impact solver (:data:`dynamics.indicators.METHODS`).
    spins_locked
        Lock the wheel spins at impact; ``None`` for the platform's convention.
    evaluated
        The mass matrix (9, 9) and the wheel-centre Jacobians (2, 9) by wheel (``"rear"``, ``"front"``)
        at ``g`` where the caller has them already (:func:`state_functions`' values); ``None``: evaluated here.

    Raises
    ------
    InputError
        For a bad state, contact or method.
    ImpactError
        If the impact problem has no consistent solution.
    """
    platform = require_platform(platform)
    if not isinstance(method, str) or method not in METHODS:
        raise InputError(f"impact method is {method!r}; allowed: {', '.join(METHODS)}")
    g, v = _state(g, v)
    contacts = _checked(contacts)
    spins = platform.spins_locked if spins_locked is None else bool(spins_locked)
    if evaluated is None:
        M, J_rear, J_front = _buffered_state()(g, platform.vector())
        jac = {"rear": J_rear, "front": J_front}
    else:
        M, jac = evaluated
    rows = np.array([contact_row(jac, c) for c in contacts])
    new = np.array([c.new for c in contacts])
    problem = ImpactProblem(M=M, A_eq=rows[new], A_ineq=rows[~new], A_lock=lock_rows(True, spins), v1=v)
    impact = METHODS[method](problem)
    held = np.vstack([rows[new], rows[~new][impact.active_ineq]])
    Ta, va = admissible_energy(M, np.vstack([held, problem.A_lock]), v)
    Ta_ul, _ = admissible_energy(M, np.vstack([held, lock_rows(False, spins)]), v)
    T = kinetic_energy(M, v)
    names_new = [c.name for c in contacts if c.new]
    names_old = [c.name for c in contacts if not c.new]
    active = tuple(names_new) + tuple(n for n, on in zip(names_old, impact.active_ineq) if on)
    impulses = dict(zip(names_new, impact.impulse_eq / 2.0)) | dict(zip(names_old, impact.impulse_ineq / 2.0))
    return InstantIndicators(T=T, Ta=Ta, Tc=T - Ta, Ta_ul=Ta_ul, T_post=kinetic_energy(M, impact.v2),
                             active_contacts=active, impulses_Ns={k: float(x) for k, x in impulses.items()},
                             va=va, rows=rows)
