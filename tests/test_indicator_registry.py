"""An indicator is one entry of :data:`dynamics.indicator_names.DERIVED`: registered here at
test time, it is an output of ``evaluate`` (with the ensemble's spread) and a choice of ``optimise``, ``sweep`` and
``design``, planar and 3-D, and its optima pass the independent verification.

The indicator registered, ``Ta_mid = (T_a + T_a-COM) / 2`` (J), is checked against the
values of its parts that every command reports beside it. A second entry whose symbolic
definition disagrees with its numeric one (a planted sign error) must fail the
verification, planar and 3-D: the check that the NLP's value is the impact model's.
"""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest

from admissible_energy.dynamics import indicator_names
from admissible_energy.dynamics.indicator_names import DerivedIndicator

NAME, WRONG = "Ta_mid", "Ta_mid_wrong"
MID = DerivedIndicator(("Ta", "Ta_com"), lambda v: 0.5 * (v["Ta"] + v["Ta_com"]),
                       lambda v: 0.5 * (v["Ta"] + v["Ta_com"]), "mean of T_a and T_a-COM, J")
# The symbolic definition's sign of T_a-COM planted wrong: the NLP optimises another value.
MID_WRONG = DerivedIndicator(("Ta", "Ta_com"), lambda v: 0.5 * (v["Ta"] + v["Ta_com"]),
                             lambda v: 0.5 * (v["Ta"] - v["Ta_com"]))
ROVER = ("--robot", "rocker_bogie")


@pytest.fixture(autouse=True)
def registered(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    """Both entries registered; a disk cache of built NLPs of this test's own."""
    monkeypatch.setitem(indicator_names.DERIVED, NAME, MID)
    monkeypatch.setitem(indicator_names.DERIVED, WRONG, MID_WRONG)
    monkeypatch.setenv("ADMISSIBLE_JIT_CACHE", str(tmp_path / "cache"))


def _mid(payload: dict) -> float:
    return 0.5 * (payload["Ta"] + payload["Ta_com"])


def _json(run_cli, argv: list[str]) -> dict:
    run = run_cli([*argv, "--json"])
    assert run.code == 0, run.err
    return json.loads(run.out)


@pytest.mark.parametrize("robot", [(), ROVER], ids=["planar", "3-D"])
def test_evaluate_reports_it(run_cli, robot: tuple[str, ...]) -> None:
    q = ("--q", "default") if robot else ("--q", "45,45,-45,-45")
    payload = _json(run_cli, ["evaluate", *robot, *q, "--angle", "30"])
    assert payload[NAME] == pytest.approx(_mid(payload), abs=1e-12) and payload[NAME] > 0.0


def test_the_ensemble_spread_reports_it(run_cli) -> None:
    payload = _json(run_cli, ["evaluate", "--q", "45,45,-45,-45", "--angle", "30", "--ensemble"])
    assert payload["calibrated"][NAME] == pytest.approx(_mid(payload["calibrated"]), abs=1e-12)
    spread = payload["spread"][NAME]
    assert spread["min"] <= payload["calibrated"][NAME] <= spread["max"] and spread["min"] > 0.0


def test_optimise_maximises_it_in_the_plane(run_cli) -> None:
    best = _json(run_cli, ["optimise", "--objective", "max", "--angle", "30", "--indicator", NAME, "--starts", "2"])
    assert best["indicator"] == NAME and best["status"] == "Solve_Succeeded"
    q = ",".join(repr(best["q_deg"][j]) for j in ("RE", "RS", "FS", "FE"))
    at = _json(run_cli, ["evaluate", "--q", q, "--angle", "30"])
    assert best["value_J"] == pytest.approx(_mid(at), abs=1e-6)
    neutral = _json(run_cli, ["evaluate", "--q", "45,45,-45,-45", "--angle", "30"])
    assert best["value_J"] >= neutral[NAME] - 1e-9


def test_optimise_maximises_it_in_3d(run_cli) -> None:
    best = _json(run_cli, ["optimise", *ROVER, "--objective", "max", "--angle", "30", "--indicator", NAME,
                           "--starts", "2"])
    assert best[NAME] == pytest.approx(_mid(best), abs=1e-9)
    own = _json(run_cli, ["evaluate", *ROVER, "--q", "default", "--angle", "30"])
    assert best[NAME] >= own[NAME] - 1e-9


@pytest.mark.parametrize("robot", [(), ROVER], ids=["planar", "3-D"])
def test_a_definition_the_model_disagrees_with_fails_the_verification(run_cli, robot: tuple[str, ...]) -> None:
    run = run_cli(["optimise", *robot, "--objective", "max", "--angle", "30", "--indicator", WRONG, "--starts", "2"])
    assert run.code == 1 and "Traceback" not in run.err, run.err
    assert f"gives {WRONG} = " in run.err, run.err


def test_sweep_optimises_it_planar_and_3d(run_cli, tmp_path: Path) -> None:
    planar = run_cli(["sweep", "--angles", "25:35:2", "--indicator", NAME, "--backend", "serial", "--starts", "2",
                      "--no-plots", "--output", str(tmp_path / "planar")])
    assert planar.code == 0, planar.err
    table = pd.read_csv(tmp_path / "planar" / "sweep.csv")
    assert (table["indicator"] == NAME).all() and len(table) == 2 and table["value_J"].notna().all()
    for row in table.itertuples():  # each optimum's value is the indicator's at its joint angles, not T_a's
        q = ",".join(repr(getattr(row, f"{j}_deg")) for j in ("RE", "RS", "FS", "FE"))
        at = _json(run_cli, ["evaluate", "--q", q, "--angle", repr(row.angle_deg)])
        assert row.value_J == pytest.approx(_mid(at), abs=1e-6) and abs(row.value_J - at["Ta"]) > 1e-3
    rover = run_cli(["sweep", *ROVER, "--angles", "30", "--param", "strut_length_m=0.16:0.17:2", "--indicator", NAME,
                     "--backend", "serial", "--starts", "2", "--no-plots", "--output", str(tmp_path / "rover")])
    assert rover.code == 0, rover.err
    rows = pd.read_csv(tmp_path / "rover" / "robot_sweep.csv")
    assert (rows["value_J"] - 0.5 * (rows["Ta"] + rows["Ta_com"])).abs().max() < 1e-9


def test_design_optimises_it_planar_and_3d(run_cli) -> None:
    planar = _json(run_cli, ["design", "--angles", "30", "--indicator", NAME, "--starts", "2"])
    assert planar["indicator"] == NAME and planar["improvement_J"] >= 0.0
    assert planar["robust_value_J"] >= planar["baseline_value_J"] - 1e-12
    rover = _json(run_cli, ["design", *ROVER, "--angles", "30", "--param", "strut_length_m=0.16:0.18", "--indicator",
                            NAME, "--grid", "2", "--starts", "2"])
    assert rover["indicator"] == NAME and rover["improvement_J"] >= 0.0
    assert rover["robust_value_J"] >= rover["baseline_value_J"] - 1e-12
