"""A constraint family is one entry of :data:`constraints.families.FAMILIES` with its
definitions: registered here at test time, it is judged by ``evaluate``, kept by
``optimise``, ``sweep`` and ``design`` (their optima meet it and report it binding where it
binds), planar and 3-D, and checked again by the independent verification.

The family registered keeps the centre of mass at least a floor above the ground,
``com_floor = z_COM - floor`` (m). The floors are set between the height of the COM at the
unconstrained ``Ta`` maximum at 30 deg (planar 0.137 m, rover 0.240 m) and at the neutral
or default configuration (planar 0.187 m, rover 0.251 m): the neutral configuration meets
the floor, the unconstrained optimum does not, so the constrained optimum binds it. A
second entry whose symbolic definition has the floor's sign planted wrong (the NLP keeps
the COM above ``-floor``, which every configuration meets) must fail the verification,
planar and 3-D: its optimum is the unconstrained one, below the floor.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Mapping

import pandas as pd
import pytest

from admissible_energy.constraints import families
from admissible_energy.constraints.families import ConstraintFamily, family_of
from admissible_energy.dynamics.jit import clear_caches

NAME = "com_floor"
ROVER = ("--robot", "rocker_bogie")
#: The floor of the COM above the ground, m: planar platform and rover (see the docstring).
FLOOR_M = {"planar": 0.16, "3-D": 0.245}
#: Planar: the unconstrained optimum's joints (deg), which leave the COM at 0.137 m.
PLANAR_OPTIMUM = "85,72,-16,7.7"
MODELS = [pytest.param((), id="planar"), pytest.param(ROVER, id="3-D")]


def _floor(floor_m: float, sign: float = 1.0):
    """``{com_floor: z_COM - sign * floor_m}`` (m), the height the last coordinate of a point."""

    def definition(points: Mapping[str, Any], angle: Any) -> dict[str, Any]:
        return {NAME: points["vehicle_com"][-1] - sign * floor_m}

    return definition


def _family(floor_m: float, planted: bool = False) -> ConstraintFamily:
    # The planted error, the floor's sign: the NLP keeps the COM above -floor_m (always met).
    return ConstraintFamily("com floor", ("com_floor",), (), None, "m", "the COM above a floor",
                            symbolic=_floor(floor_m, -1.0 if planted else 1.0), numeric=_floor(floor_m))


@pytest.fixture
def register(monkeypatch: pytest.MonkeyPatch, tmp_path: Path):
    """``register(robot, planted=False)``: the family at that model's floor, in a disk cache
    of built NLPs of this test's own; the in-process caches emptied before and after."""
    monkeypatch.setenv("ADMISSIBLE_JIT_CACHE", str(tmp_path / "cache"))

    def add(robot: tuple[str, ...], planted: bool = False) -> float:
        floor_m = FLOOR_M["3-D" if robot else "planar"]
        monkeypatch.setattr(families, "FAMILIES", (*families.FAMILIES, _family(floor_m, planted)))
        clear_caches()
        return floor_m

    yield add
    monkeypatch.undo()
    clear_caches()


def _json(run_cli, argv: list[str]) -> dict:
    run = run_cli([*argv, "--json"])
    assert run.code == 0, run.err
    return json.loads(run.out)


def _optimum_q(robot: tuple[str, ...]) -> tuple[str, str]:
    return ("--q", "knee=45") if robot else ("--q", PLANAR_OPTIMUM)


def test_the_family_holds_its_constraint(register) -> None:
    register(())
    assert family_of(NAME).name == "com floor" and family_of(NAME).unit == "m"
    assert families.defined() == ("com floor",)


@pytest.mark.parametrize("robot", MODELS)
def test_evaluate_judges_it(run_cli, register, robot: tuple[str, ...]) -> None:
    """The neutral configuration meets the floor; the unconstrained optimum is reported
    violating it, by the COM's height below the floor."""
    register(robot)
    neutral = _json(run_cli, ["evaluate", *robot, "--q", "default" if robot else "45,45,-45,-45", "--angle", "30"])
    assert neutral["feasible"] and NAME not in neutral["violated_constraints"]
    low = _json(run_cli, ["evaluate", *robot, *_optimum_q(robot), "--angle", "30"])
    assert not low["feasible"] and list(low["violated_constraints"]) == [NAME]
    assert 0.003 < low["violated_constraints"][NAME] < 0.03


@pytest.mark.parametrize("robot", MODELS)
def test_optimise_keeps_it_and_reports_it_binding(run_cli, register, robot: tuple[str, ...]) -> None:
    free = _json(run_cli, ["optimise", *robot, "--objective", "max", "--angle", "30", "--starts", "2"])
    assert NAME not in free["binding_constraints"]
    register(robot)
    best = _json(run_cli, ["optimise", *robot, "--objective", "max", "--angle", "30", "--starts", "2"])
    assert NAME in best["binding_constraints"], best["binding_constraints"]
    assert best["value_J"] < free["value_J"] - 1e-6  # the floor costs T_a
    q = (",".join(f"{j}={v!r}" for j, v in best["joints_deg"].items() if "knee" in j) if robot
         else ",".join(repr(best["q_deg"][j]) for j in ("RE", "RS", "FS", "FE")))
    at = _json(run_cli, ["evaluate", *robot, "--q", q, "--angle", "30"])
    assert at["feasible"], at["violated_constraints"]


@pytest.mark.parametrize("robot", MODELS)
def test_a_definition_the_model_disagrees_with_fails_the_verification(run_cli, register,
                                                                      robot: tuple[str, ...]) -> None:
    register(robot, planted=True)
    run = run_cli(["optimise", *robot, "--objective", "max", "--angle", "30", "--starts", "2"])
    assert run.code == 1 and "Traceback" not in run.err, run.err
    assert f"constraint {NAME} violated by " in run.err, run.err


def test_sweep_keeps_it_planar(run_cli, register, tmp_path: Path) -> None:
    register(())
    run = run_cli(["sweep", "--angles", "29:31:2", "--backend", "serial", "--starts", "2", "--no-plots",
                   "--output", str(tmp_path / "planar")])
    assert run.code == 0, run.err
    table = pd.read_csv(tmp_path / "planar" / "sweep.csv")
    assert len(table) == 2 and table["binding_constraints"].str.contains(NAME).all()


def test_sweep_keeps_it_in_3d(run_cli, register, tmp_path: Path) -> None:
    register(ROVER)
    run = run_cli(["sweep", *ROVER, "--angles", "30", "--param", "strut_length_m=0.16:0.17:2", "--backend",
                   "serial", "--starts", "2", "--no-plots", "--output", str(tmp_path / "rover")])
    assert run.code == 0, run.err
    rows = pd.read_csv(tmp_path / "rover" / "robot_sweep.csv")
    assert len(rows) == 2 and rows["binding_constraints"].str.contains(NAME).all()


def test_design_keeps_it_planar(run_cli, register) -> None:
    """The platform's own lengths give the floor-bound optimum of ``optimise``; the design's
    longer links lift the COM above the floor, which the verification finds met."""
    import math

    from admissible_energy.dynamics.platform import load_platform
    from admissible_energy.optim.feasibility import check_feasibility
    from admissible_energy.optim.link_lengths import with_link_lengths

    free = _json(run_cli, ["design", "--angles", "30", "--starts", "2"])
    register(())
    kept = _json(run_cli, ["design", "--angles", "30", "--starts", "2"])
    bound = _json(run_cli, ["optimise", "--objective", "max", "--angle", "30", "--starts", "2"])
    assert kept["baseline_value_J"] == pytest.approx(bound["value_J"], abs=1e-6)
    assert kept["baseline_value_J"] < free["baseline_value_J"] - 1e-6
    lengths, angle = kept["lengths_m"], kept["angles"][0]
    sized = with_link_lengths(load_platform(), lengths["upper"], lengths["lower"])
    q = [angle["q_rad"][j] for j in ("RE", "RS", "FS", "FE")]
    assert check_feasibility(sized, q, math.radians(30)).feasible
    below = with_link_lengths(load_platform(), 0.1, 0.1)  # own lengths, the free design's joints
    free_q = [free["angles"][0]["baseline_q_rad"][j] for j in ("RE", "RS", "FS", "FE")]
    assert NAME in check_feasibility(below, free_q, math.radians(30)).violations


def test_design_keeps_it_in_3d(run_cli, register) -> None:
    argv = ["design", *ROVER, "--angles", "30", "--param", "strut_length_m=0.16:0.18", "--grid", "2", "--starts", "2"]
    free = _json(run_cli, argv)
    register(ROVER)
    kept = _json(run_cli, argv)
    for which in ("design", "baseline"):
        assert NAME in kept["terrains"][0][which]["binding_constraints"], which
        assert NAME not in free["terrains"][0][which]["binding_constraints"], which
    assert kept["robust_value_J"] < free["robust_value_J"] - 1e-6
