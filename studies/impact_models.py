"""Which impact model predicts a servo-jointed impact: the schedule study's impacts under three joint models.

The schedule study (:mod:`studies.impact_tolerance`) measures how far the simulated energy
after an impact with servo joints departs from T_a, which locks the joints over the
impulse. Here the same impacts, first and later, are simulated again (the same
configurations, terrains and speeds, servo joints) and each is predicted, from the same
simulated state, by the joint models of :mod:`dynamics.joint_impact`:

- ``locked``: T_a (the study's prediction);
- ``free``: the joints passive over the impulse;
- ``free-rotor``: passive, each joint carrying its servos' rotors reflected through the
  gearboxes (``servo.*_rotor_inertia_kg_m2``; two servos a joint in the lumped planar model).

Which of the two free models the parameters call for is stated from their numbers, not
fitted to the energies (:func:`physics_numbers`): the share of a lock's impulse a servo's
spring can carry over the contact time, and the angular impulse a servo can exert at all
over it (stall torque, which clamps its spring and back-EMF damping together, plus gear
friction, times the contact time) against the impulse the
locked model's lock carries. The contact time is ``contact.time_constant_s``, longer than
the simulated compressions (about 1.5 ms against 2 ms), so both numbers err towards locked.

The cases are cached in ``impact_models_cases.csv`` (:func:`write_cases`); the report,
``impact_models.md``, is written from that file (:mod:`studies.impact_models_report`).
Run: ``python -m admissible_energy.studies.impact_models [--output DIR] [--cached]``.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import math
import sys
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from admissible_energy.dynamics.errors import AdmissibleError
from admissible_energy.dynamics.joint_impact import (JOINT_MODELS, SERVO_CLASS, SIDES, joint_impact,
                                                     servo_armature_kg_m2, spring_impulse_share)
from admissible_energy.dynamics.platform import JOINTS


@dataclasses.dataclass(frozen=True)
class ModelCase:
    """One servo-jointed impact, simulated, and its energy after impact under each joint model.

    Attributes
    ----------
    impact
        ``"first"`` or ``"later"``.
    source, terrain
        Where the case comes from (the study's source, or the later impact's wheel) and the terrain.
    speed_m_s
        Approach speed of the climb, m/s.
    T_J, E_after_J
        Simulated kinetic energy just before the impact and energy after it (as the study's), J.
    study_Ta_J
        The study's T_a of the same state (the locked model as the simulation reported it), J.
    locked_J, free_J, free_rotor_J
        Energy after the impact under :data:`dynamics.joint_impact.JOINT_MODELS`, J.
    lock_impulse_ratio
        Largest |angular impulse| of a joint lock in the locked model, per servo, over what the
        servo can exert over the contact time (:func:`physics_numbers`); > 1: it cannot hold.
    """

    impact: str
    source: str
    terrain: str
    speed_m_s: float
    T_J: float
    E_after_J: float
    study_Ta_J: float
    locked_J: float
    free_J: float
    free_rotor_J: float
    lock_impulse_ratio: float

    @property
    def loss(self) -> float:
        """Share of the kinetic energy the locked model takes, ``1 - locked_J / T_J`` (the study's bands)."""
        return 1.0 - self.locked_J / self.T_J

    def error(self, model: str) -> float:
        """``E_after_J`` over the energy ``model`` (:data:`JOINT_MODELS`) predicts, less one."""
        return self.E_after_J / getattr(self, f"{model.replace('-', '_')}_J") - 1.0


#: Reflected rotor inertia of each joint coordinate (:func:`dynamics.joint_impact.servo_armature_kg_m2`).
armature_kg_m2 = servo_armature_kg_m2


def servo_impulse_Nms(params: Any) -> np.ndarray:
    """Largest angular impulse one servo of each joint [RE, RS, FS, FE] exerts over the contact time, N m s:
    (stall torque + gear friction) times ``contact.time_constant_s``."""
    t = params["contact.time_constant_s"]
    return np.array([(1.0 + params["servo.gear_friction_fraction"]) * params[f"servo.{SERVO_CLASS[j]}_torque_N_m"] * t
                     for j in JOINTS])


def physics_numbers(params: Any) -> dict[str, float]:
    """The numbers that say whether the servo joints act locked or free over the impulse.

    ``spring_share_<class>``: :func:`dynamics.joint_impact.spring_impulse_share` of a servo's
    stiffness against its rotor's inertia alone (the smallest inertia the joint has: the
    largest share) over ``contact.time_constant_s``; ``servo_impulse_<class>_Nms``: what a
    servo can exert over that time (:func:`servo_impulse_Nms`); ``contact_time_s``.
    """
    t = params["contact.time_constant_s"]
    out = {"contact_time_s": t}
    for kind in ("shoulder", "elbow"):
        out[f"spring_share_{kind}"] = spring_impulse_share(params[f"servo.{kind}_stiffness_N_m_rad"],
                                                           params[f"servo.{kind}_rotor_inertia_kg_m2"], t)
        out[f"servo_impulse_{kind}_Nms"] = ((1.0 + params["servo.gear_friction_fraction"])
                                            * params[f"servo.{kind}_torque_N_m"] * t)
    return out


def model_energies(M: np.ndarray, A_eq: np.ndarray, A_ineq: np.ndarray, v1: np.ndarray,
                   params: Any) -> tuple[dict[str, float], float]:
    """Energy after the impact (J) under each of :data:`JOINT_MODELS`, and the locked model's
    largest lock impulse per servo over :func:`servo_impulse_Nms` (dimensionless)."""
    energies, ratio = {}, math.nan
    for model in JOINT_MODELS:
        energy, result = joint_impact(M, A_eq, A_ineq, v1, model, armature_kg_m2(params))
        energies[model] = energy
        if model == "locked":
            ratio = float(np.max(np.abs(result.impulse_lock[: len(JOINTS)]) / SIDES / servo_impulse_Nms(params)))
    return energies, ratio


def first_cases(platform: Any, params: Any, table: Any, terrains: Sequence, table_angles_deg: Sequence[float],
                speeds: Sequence[float]) -> tuple[list[ModelCase], int]:
    """The study's first impacts with servo joints (:func:`studies.impact_tolerance.first_impact_configurations`),
    simulated again; each predicted from its simulated state at impact. Also the climbs that failed."""
    from .impact_tolerance import first_impact_configurations

    out, failed = [], 0
    for source, name, kind, sizes, angle, q in first_impact_configurations(platform, table, terrains, table_angles_deg):
        for speed in speeds:
            try:
                out.append(first_case(platform, params, source, name, kind, sizes, angle, q, speed))
            except AdmissibleError:
                failed += 1
    return out, failed


def first_case(platform: Any, params: Any, source: str, name: str, kind: str, sizes: Any, angle_rad: float | None,
               q_rad: np.ndarray, speed_m_s: float) -> ModelCase:
    """One first impact, servo joints: a coasting climb of ``q_rad`` (rad) on terrain ``kind`` (``sizes``,
    first slope ``angle_rad``) at ``speed_m_s`` (m/s), each model evaluated at its simulated state at impact."""
    from admissible_energy.dynamics.model import model_functions
    from admissible_energy.dynamics.simulation.climb import simulate_climb, simulated_platform

    sim = simulated_platform(platform, params, "coast")
    climb = simulate_climb(platform, params, q_rad, angle_rad, speed_m_s, joints="servo", terrain=kind,
                           terrain_sizes=sizes or None, keep_recording=False)
    p = climb.prediction
    M, A, v1, *_ = (np.array(x) for x in model_functions(sim.wheels_rolling).impact_numeric(
        np.radians(p.q_deg), sim.vector(), math.radians(climb.angle_deg), p.speed_m_s))
    energies, ratio = model_energies(M, A[:1], A[1:], v1.ravel(), params)
    return ModelCase("first", source, name, speed_m_s, p.T_J, climb.E_after_J, p.Ta_J, energies["locked"],
                     energies["free"], energies["free-rotor"], ratio)


def later_cases(platform: Any, params: Any, table: Any, terrains: Sequence,
                speeds: Sequence[float]) -> tuple[list[ModelCase], int]:
    """The study's later impacts (:func:`studies.impact_tolerance.later_impact_pairs`), each predicted
    from the simulated state its contact check read; and the climbs that failed."""
    from admissible_energy.dynamics.instant_indicators import contact_row, state_functions
    from admissible_energy.dynamics.simulation.climb import simulated_platform

    from .impact_tolerance import later_impact_pairs

    sim = simulated_platform(platform, params, "coast")
    # The later impacts of the policy predicting with the locked T_a: the impacts these models were first
    # compared on (the policy predicting with the servo model meets other ones: the study judges those).
    pairs, failed = later_impact_pairs(platform, params, table, terrains, speeds, model="locked")
    out = []
    for record, check in pairs:
        g, v, contacts = check.state
        M, J_rear, J_front = (np.array(x) for x in state_functions()(g, sim.vector()))
        rows = np.array([contact_row({"rear": J_rear, "front": J_front}, c) for c in contacts])
        new = np.array([c.new for c in contacts])
        energies, ratio = model_energies(M, rows[new], rows[~new], v, params)
        out.append(ModelCase("later", record.wheel, record.terrain, record.speed_m_s, check.T_before_J,
                             check.E_after_J, check.prediction.Ta, energies["locked"], energies["free"],
                             energies["free-rotor"], ratio))
    return out, failed


def write_cases(path: Path, cases: list[ModelCase], failed: int) -> None:
    """The cases as CSV (their fields, ``failed`` climbs in a last comment line)."""
    names = [f.name for f in dataclasses.fields(ModelCase)]
    with path.open("w", encoding="utf-8", newline="") as handle:
        writer = csv.writer(handle, lineterminator="\n")
        writer.writerow(names)
        for c in cases:
            writer.writerow([f"{v:.9g}" if isinstance(v, float) else v for v in (getattr(c, n) for n in names)])
        handle.write(f"# failed climbs: {failed}\n")


def read_cases(path: Path) -> tuple[list[ModelCase], int]:
    """The cases and failed-climb count :func:`write_cases` wrote."""
    fields = {f.name: f.type for f in dataclasses.fields(ModelCase)}
    lines = path.read_text(encoding="utf-8").splitlines()
    failed = int(lines[-1].split(":")[1]) if lines and lines[-1].startswith("#") else 0
    rows = csv.DictReader([line for line in lines if not line.startswith("#")])
    cases = [ModelCase(**{k: (v if fields[k] == "str" else float(v)) for k, v in row.items()}) for row in rows]
    return cases, failed


def compute(folder: Path) -> None:
    """Simulate the study's servo impacts again and cache them in ``folder/impact_models_cases.csv``."""
    from admissible_energy.dynamics.platform import load_platform
    from admissible_energy.dynamics.simulation.parameters import load_parameters
    from admissible_energy.optim.schedulers import optimal_table

    from . import impact_tolerance as tol
    from .schedule_study import DRIVES, OBJECTIVES, TABLE_ANGLES_DEG, TERRAINS

    platform, params = load_platform(), load_parameters()
    table = optimal_table(platform, np.radians(TABLE_ANGLES_DEG), objective=OBJECTIVES["ta"])
    speeds = next(s for d, s in DRIVES if d == "coast")
    first, failed = first_cases(platform, params, table, TERRAINS, TABLE_ANGLES_DEG, speeds)
    later, failed_later = later_cases(platform, params, table, TERRAINS, tol.CHECK_SPEEDS)
    write_cases(folder / "impact_models_cases.csv", first + later, failed + failed_later)


def main(argv: list[str] | None = None) -> int:
    """Compute (unless ``--cached``) and write ``impact_models.md``; 0, or 2 for a missing cache."""
    from admissible_energy.dynamics.simulation.parameters import load_parameters

    from .impact_models_report import report

    parser = argparse.ArgumentParser(prog="impact_models", description=__doc__.splitlines()[0])
    parser.add_argument("--output", default="results/scheduling", help="folder (default results/scheduling)")
    parser.add_argument("--cached", action="store_true", help="report from impact_models_cases.csv, no simulation")
    args = parser.parse_args(argv)
    folder = Path(args.output)
    cache = folder / "impact_models_cases.csv"
    if args.cached and not cache.is_file():
        sys.stderr.write(f"--cached: {cache} does not exist; allowed: a folder holding impact_models_cases.csv\n")
        return 2
    folder.mkdir(parents=True, exist_ok=True)
    if not args.cached:
        compute(folder)
    cases, failed = read_cases(cache)
    text = report(cases, failed, physics_numbers(load_parameters()), folder)
    (folder / "impact_models.md").write_text(text, encoding="utf-8")
    sys.stdout.write(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
