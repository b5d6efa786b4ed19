"""The verification of a 3-D optimisation's candidates, which does not reuse the NLP, and the
error of an optimisation none of whose candidates verifies.

A candidate (:class:`Candidate`: a converged solve of the NLP of :mod:`optim.robot_nlp`,
found by :mod:`optim.robot_problem`) counts only if its joints, evaluated anew, give the
NLP's answer (:func:`verify_candidate`): the resting pose solved again by Gauss-Newton and
the impact by the QP (:func:`dynamics.robot.indicators3d.evaluate3d`), the pose within
:data:`POSE_TOLERANCE` of the NLP's and the indicator within
:data:`optim.loop.VALUE_TOLERANCE` of its value, and every constraint re-evaluated on
Pinocchio's kinematics (:func:`optim.feasibility.reference_constraints3d`) met within
:data:`optim.feasibility.VIOLATION_TOLERANCE`. Where none verifies, :func:`failure_error`
names the best solution found (or the start closest to feasible) and why.
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING, Sequence

import numpy as np

from admissible_energy.dynamics.errors import AdmissibleError, SolveError
from admissible_energy.dynamics.robot.indicators3d import evaluate3d

from .contact_sets import ContactSets, describe, describe_evaluation, joints_text
from .feasibility import VIOLATION_TOLERANCE, reference_constraints3d
from .loop import VALUE_TOLERANCE, Rejection, agrees, binding, worst_violation
from .nlp import NLPSolve
from .robot_nlp import RobotNLP

if TYPE_CHECKING:
    from .robot_problem import RobotProblem

#: NLP and independent pose agree to this, m or rad.
POSE_TOLERANCE = 1e-6


@dataclasses.dataclass(frozen=True)
class Candidate:
    """A converged NLP solve: its indicator value (J), the solve, its order (the start's number, then
    the solve's among that start's continuations; ties in value go to the lower), its contact sets and the NLP's
    pose at its solution (6 + n,), the configuration the verification's re-solved pose must match."""

    value: float
    run: NLPSolve
    order: tuple[int, int]
    sets: ContactSets
    config: np.ndarray


def joint_values(nlp: RobotNLP, x: np.ndarray) -> dict[str, float]:
    """Every given joint's value (rad) for the NLP's variables ``x`` (a group's members take
    its variable's value)."""
    var = nlp.variables
    return {j: float(x[k]) for k, members in enumerate(var.members) for j in members}


def verify_candidate(problem: RobotProblem, cand: Candidate) -> tuple | Rejection:
    """``(Indicators3D, joints (rad), worst violation, binding constraints)`` of ``cand``
    evaluated anew, or the :class:`optim.loop.Rejection` saying which test it failed."""
    joints = joint_values(problem.nlp, cand.run.x)
    try:
        ind = evaluate3d(problem.card, problem.terrain, joints, problem.speed, problem.p)
    except AdmissibleError as exc:
        return Rejection(f"re-evaluation failed: {exc}")
    gap = float(np.max(np.abs(cand.config - ind.pose.config)))
    if gap > POSE_TOLERANCE:
        return Rejection(f"NLP pose differs from the solved resting pose by {gap:.3g}", ind)
    recomputed = getattr(ind, problem.indicator)
    if not agrees(recomputed, cand.value, VALUE_TOLERANCE):
        return Rejection(f"impact QP gives {problem.indicator} = {recomputed:.9f} J, NLP {cand.value:.9f} J", ind)
    cons = reference_constraints3d(problem.card, problem.geo, ind, problem.p)
    violation, worst = worst_violation(cons)
    if violation > VIOLATION_TOLERANCE:
        return Rejection(f"constraint {worst} violated by {violation:.3g} on Pinocchio's kinematics", ind)
    return ind, joints, violation, binding(cons)


def failure_error(problem: RobotProblem, head: str, candidates: list[Candidate], failures: Sequence[Rejection],
                  evaluated: list[tuple], start_errors: list[str]) -> SolveError:
    """The error of an optimisation without a verified optimum: the best configuration
    found, its contact sets, the NLP's and the impact QP's values, and the reason."""
    name = problem.indicator
    if candidates:
        best, why = candidates[0], failures[0]
        joints = joints_text(problem.card, joint_values(problem.nlp, best.run.x))
        text = (f"{head}: the best solution found, {joints}, has NLP {name} = {best.value:.9f} J "
                f"({describe(problem.ctx, best.sets)})")
        if why.evaluation is not None:
            text += (f" and impact QP {name} = {getattr(why.evaluation, name):.9f} J "
                     f"({describe_evaluation(problem.card, why.evaluation)})")
        return SolveError(f"{text}; {why.reason}", status="failed")
    if not evaluated:
        return SolveError(f"{head}: no start could be evaluated ({start_errors[0]})",
                          status="Infeasible_Problem_Detected")
    scored = []
    for k, q, ind in evaluated:
        cons = reference_constraints3d(problem.card, problem.geo, ind, problem.p)
        worst = min(cons, key=cons.get)
        scored.append((cons[worst], -k, worst, ind))
    slack, _, worst, ind = max(scored, key=lambda item: item[:2])
    where = (f"{joints_text(problem.card, ind.pose.joints)}, has impact QP {name} = {getattr(ind, name):.9f} J "
             f"({describe_evaluation(problem.card, ind)})")
    if slack >= -VIOLATION_TOLERANCE:
        return SolveError(f"{head}: no NLP solve converged, though a start, {where} and meets every constraint",
                          status="failed")
    return SolveError(f"{head}: no NLP solve converged (the constraints may admit no configuration); the start "
                      f"closest to meeting them, {where} and violates {worst} by {-slack:.3g}",
                      status="Infeasible_Problem_Detected")
