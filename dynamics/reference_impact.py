"""The verification's impact from one Pinocchio pass, in one compiled Function.

An optimum is verified on the Pinocchio reference (:mod:`optim.verification`): one pass of
Pinocchio at the unpitched body pose (:meth:`dynamics.reference.PinocchioReference.body_frame_pass`)
gives the mass matrix, the wheel frames' Jacobians, the joint points and the COM;
:meth:`~dynamics.reference.PinocchioReference.impact_data` turns them into the contact pose,
the planar mass matrix ``S^T M S``, the contact rows and the world points with numpy, and
:func:`dynamics.impact_sets.solve_sets` enumerates the contact sets. Each of those steps is
a few small numpy operations whose per-call cost, not their arithmetic, is most of a
verification's time. :class:`ReferenceImpact` does the same arithmetic on the pass's
numbers in one generated C function: the pose that rests both wheels on the ground, the
pitch rotation of the points, the planar mass matrix and contact rows, and every contact
set of :func:`dynamics.impact_sets.build_function` (embedded, the same expressions). The
kinematics stay Pinocchio's and the enumeration the one written apart from the NLPs', so
the check still shares nothing with what it checks; the numpy path
(:meth:`~dynamics.reference.PinocchioReference.impact_data`) is the cross-check in the tests.
"""

from __future__ import annotations

import dataclasses
import functools
import threading

import casadi as ca
import numpy as np

from .impact_sets import DEPENDENT_RATIO, N_COORDS
from .impact_sets import build_function as sets_function
from .jit import compiled, register_cache, stored
from .reference import PinocchioReference, no_pose_error


@dataclasses.dataclass(frozen=True)
class Structure:
    """What the Function's shape depends on: the Pinocchio model's size and where its
    wheels, limb joints and points are (every planar platform of one topology shares it,
    and with it one compiled Function).

    Attributes
    ----------
    nv
        Pinocchio velocity dimension (the mass matrix is nv x nv).
    wheel_rows
        Rows of the rear and front wheel centres among the pass's points.
    motion
        The constant entries of S (:meth:`PinocchioReference.symmetric_motion` at pitch 0),
        as (row, column, value); the pitch's four entries are set symbolically.
    points, corners
        Points of the pass (the joint points, then the vehicle COM) and outline corners.
    """

    nv: int
    wheel_rows: tuple[int, int]
    motion: tuple[tuple[int, int, float], ...]
    points: int
    corners: int

    @classmethod
    def of(cls, reference: PinocchioReference) -> Structure:
        """The structure of a platform's reference."""
        S = reference.symmetric_motion(0.0)
        rows, cols = np.nonzero(S)
        names = reference.point_names
        return cls(int(reference.model.nv), reference.wheel_rows,
                   tuple((int(r), int(c), float(S[r, c])) for r, c in zip(rows, cols)),
                   names.index("vehicle_com") + 1, len(reference.outline_m))


class Layout:
    """Entries of the Function's one output, for a :class:`Structure` (points, corners)."""

    G = slice(0, N_COORDS)
    #: ``(r_front - r_rear) / distance`` (a pose exists where it is within [-1, 1]) and the distance, m.
    RATIO, DISTANCE = N_COORDS, N_COORDS + 1

    def __init__(self, structure: Structure) -> None:
        start = N_COORDS + 2
        n_points = structure.points + structure.corners
        self.points = slice(start, start + 2 * n_points)
        self.mass = slice(self.points.stop, self.points.stop + N_COORDS * N_COORDS)
        self.sets = slice(self.mass.stop, None)


def build_function(structure: Structure, spins_locked: bool, options: dict) -> ca.Function:
    """``reference_impact(M, front, rear, points, q, theta, v1, shape) -> out``.

    Inputs: the pass's mass matrix (nv, nv; its upper triangle read), wheel Jacobians
    (6, nv each), points (k, 3) m; the joint angles (4,) rad, the slope angle rad, the
    pre-impact velocity (9,); ``shape``: the rear and front wheel radii (m), then the outline
    corners' (x, z) in the body frame, m. The output: :class:`Layout`'s entries (the pose
    (9,), the pose's ratio and distance, the world points (x, z) point after point, the
    planar mass matrix (column-major), then the contact sets as
    :func:`dynamics.impact_sets.build_function` gives them, column-major).
    """
    nv, k, n_corners = structure.nv, structure.points, structure.corners
    M_in, front, rear = ca.SX.sym("M", nv, nv), ca.SX.sym("front", 6, nv), ca.SX.sym("rear", 6, nv)
    body, q = ca.SX.sym("points", k, 3), ca.SX.sym("q", 4)
    theta, v1, shape = ca.SX.sym("theta"), ca.SX.sym("v1", N_COORDS), ca.SX.sym("shape", 2 + 2 * n_corners)
    r_rear, r_front = shape[0], shape[1]
    # The contact pose (PinocchioReference._pose_of_wheels): the pitch that rests both wheels on the ground.
    rear_row, front_row = structure.wheel_rows
    rx, rz, fx, fz = body[rear_row, 0], body[rear_row, 2], body[front_row, 0], body[front_row, 2]
    dx, dz = fx - rx, fz - rz
    distance = ca.sqrt(dx * dx + dz * dz)
    ratio = (r_front - r_rear) / distance
    pitch = ca.asin(ratio) - ca.atan2(dz, dx)
    c, s = ca.cos(pitch), ca.sin(pitch)
    z = r_rear - (s * rx + c * rz)
    g = ca.vertcat(0.0, z, pitch, q, 0.0, 0.0)
    outline = ca.reshape(shape[2:], 2, n_corners).T
    xz = ca.vertcat(ca.horzcat(body[:, 0], body[:, 2]), outline) @ ca.vertcat(ca.horzcat(c, s), ca.horzcat(-s, c))
    xz[:, 1] += z
    S = ca.SX.zeros(nv, N_COORDS)
    for row, col, value in structure.motion:
        S[row, col] = value
    S[0, 0], S[2, 0], S[0, 1], S[2, 1] = c, -s, s, c
    upper = ca.triu(M_in)
    M_full = upper + upper.T - ca.diag(ca.diag(M_in))
    planar = S.T @ M_full @ S
    planar = 0.5 * (planar + planar.T)
    ct, st = ca.cos(theta), ca.sin(theta)
    C = ca.vertcat(ca.horzcat(ct * s - st * c, ct * c + st * s, 0.0, 0.0), ca.horzcat(s, c, 0.0, 0.0),
                   ca.horzcat(0.0, 0.0, s, c))
    A = C @ (ca.vertcat(front[0, :], front[2, :], rear[0, :], rear[2, :]) @ S)
    sets = sets_function(spins_locked, {})(planar, A, v1)
    out = ca.vertcat(g, ratio, distance, ca.vec(xz.T), ca.vec(planar), ca.vec(sets))
    return ca.Function("reference_impact", [M_in, front, rear, body, q, theta, v1, shape], [out],
                       ["M", "front", "rear", "points", "q", "theta", "v1", "shape"], ["out"],
                       {"cse": True, **options})


@dataclasses.dataclass(frozen=True)
class ReferenceImpactData:
    """One configuration's contact pose and impact on the Pinocchio reference.

    Attributes
    ----------
    g
        Contact pose (9,): m, m, rad, then rad.
    M
        Planar mass matrix ``S^T M S`` (9, 9).
    points
        World points (x, z), m, by :attr:`PinocchioReference.point_names`.
    sets
        Every contact set's impact (rows of :class:`dynamics.impact_sets.Layout`, a column
        per set): what :func:`dynamics.impact_sets.select_set` chooses from.
    """

    g: np.ndarray
    M: np.ndarray
    points: dict[str, np.ndarray]
    sets: np.ndarray


class ReferenceImpact:
    """The Function of :func:`build_function` for one platform's reference, called through
    numpy buffers (buffers belong to one thread).

    Parameters
    ----------
    reference
        The platform's Pinocchio reference.
    spins_locked
        Whether the wheel spins are locked at impact.
    jit
        Compile the Function (``-O1``, kept in the disk cache of :mod:`dynamics.jit`), else
        CasADi's virtual machine.
    """

    def __init__(self, reference: PinocchioReference, spins_locked: bool, jit: bool = True) -> None:
        self.reference = reference
        structure = Structure.of(reference)
        self.function = _function(structure, bool(spins_locked), bool(jit))
        self.layout = Layout(structure)
        self._shape = np.concatenate([reference.radii_m, np.asarray(reference.outline_m, dtype=float).ravel()])
        self._names = reference.point_names
        self._local = threading.local()

    def __call__(self, q_joints: np.ndarray, theta: float, v1: np.ndarray) -> ReferenceImpactData:
        """The pose and impact at joint angles ``q_joints`` (4,), rad, on a slope of ``theta``
        rad, from pre-impact velocity ``v1`` (9,).

        Raises
        ------
        PoseError
            Where the wheel centres cannot both rest on flat ground.
        """
        q_joints = np.asarray(q_joints, dtype=float)
        local = self._local
        if not hasattr(local, "run"):
            self._bind(local)
        M, front, rear, points = self.reference.body_frame_pass(q_joints)
        local.M[:], local.front[:], local.rear[:], local.points[:] = M, front, rear, points
        local.q[:], local.theta[:], local.v1[:] = q_joints, theta, v1
        local.run()
        if local.buffer.ret() != 0:
            raise RuntimeError(f"evaluation of CasADi Function {self.function.name()!r} failed")
        out, layout = local.out.copy(), self.layout
        ratio, distance = out[Layout.RATIO], out[Layout.DISTANCE]
        if not abs(ratio) <= 1.0:
            # The radii's difference as impact_data states it (ratio * distance is NaN where the
            # distance is, and only equal to it to rounding elsewhere).
            r_rear, r_front = self.reference.radii_m
            raise no_pose_error(q_joints, float(distance), r_front - r_rear)
        return ReferenceImpactData(out[Layout.G], out[layout.mass].reshape(N_COORDS, N_COORDS),
                                   dict(zip(self._names, out[layout.points].reshape(-1, 2))),
                                   out[layout.sets].reshape(-1, 4, order="F"))

    def _bind(self, local: threading.local) -> None:
        f = self.function
        flat = [np.zeros(f.nnz_in(i)) for i in range(f.n_in())]
        local.out = np.zeros(f.nnz_out(0))
        local.buffer, local.run = f.buffer()
        for i, array in enumerate(flat):
            local.buffer.set_arg(i, memoryview(array))
        local.buffer.set_res(0, memoryview(local.out))
        # Column-major views of the flat buffers: assigning to them lays the numbers out.
        views = [array.reshape(f.size_in(i), order="F") for i, array in enumerate(flat)]
        local.M, local.front, local.rear, local.points = views[:4]
        local.q, local.theta, local.v1 = flat[4], flat[5], flat[6]
        # The buffer holds pointers, not the arrays: every one must live as long as it.
        local.shape = flat[7]
        local.shape[:] = self._shape


@functools.lru_cache(maxsize=8)
def _function(structure: Structure, spins_locked: bool, jit: bool) -> ca.Function:
    name = f"reference_impact_{'spins_locked' if spins_locked else 'spins_free'}"
    key = repr(("reference_impact", structure, spins_locked, DEPENDENT_RATIO))
    build = functools.partial(build_function, structure, spins_locked)
    return compiled(name, key, build, ("-O1",)) if jit else stored(name, key, lambda: build({}))


@functools.lru_cache(maxsize=8)
def reference_impact(reference: PinocchioReference, spins_locked: bool, jit: bool = True) -> ReferenceImpact:
    """The :class:`ReferenceImpact` of a platform's reference (:func:`dynamics.reference.reference_for`),
    built once per reference."""
    return ReferenceImpact(reference, spins_locked, jit)


register_cache(_function.cache_clear)
register_cache(reference_impact.cache_clear)
