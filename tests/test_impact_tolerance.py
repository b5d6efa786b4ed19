"""The first impacts' tolerance with servo joints and the judgement of the impact-ahead policy's later
impacts against it (studies.impact_tolerance, studies.impact_tolerance_report)."""

from __future__ import annotations

import csv
import io
import math

import numpy as np
import pytest

from admissible_energy.studies import impact_tolerance as tol
from admissible_energy.studies.impact_tolerance_report import csv_text, section


def first(error: float, loss: float, joints: str = "servo", servo_error: float = 0.0) -> tol.FirstImpact:
    """A first impact taking ``loss`` of T = 1 J whose energy after misses T_a by ``error`` and the servo
    model by ``servo_error``."""
    ta = 1.0 - loss
    after = ta * (1.0 + error)
    return tol.FirstImpact("lookup", "slope 20 deg", joints, 1.13, (0.0, 0.0, 0.0, 0.0), 1.0, ta, after,
                           after / (1.0 + servo_error))


def later(error: float, loss: float, model_share: float = 0.0, model: str = "locked") -> tol.LaterImpact:
    """A later impact of the policy predicting with ``model`` whose prediction (T = 1 J; the locked model's
    T_a and, for ``locked``, its energy after) misses the energy after by ``error``."""
    ta = 1.0 - loss
    return tol.LaterImpact("plateau", 2.5, model, "rear", 0.3, 0.004, 1.0, 1.0, ta, ta * (1.0 + model_share),
                           ta * (1.0 + error), ta, ta * (1.0 + model_share))


def test_the_distribution_is_median_percentile_of_abs_and_signed_worst() -> None:
    d = tol.distribution([0.01, -0.03, 0.02, 0.0, 0.005])
    assert d["n"] == 5 and d["median"] == pytest.approx(0.005)
    assert d["p95"] == pytest.approx(np.percentile([0.01, 0.03, 0.02, 0.0, 0.005], 95.0))
    assert d["worst"] == pytest.approx(-0.03)
    assert math.isnan(tol.distribution([])["p95"])


def test_the_tolerance_is_per_joints_and_loss_band_and_needs_enough_cases() -> None:
    cases = [first(0.01 * i, 0.02) for i in range(1, 6)] + [first(0.5, 0.6)] * 5 + [first(0.3, 0.02, "rigid")] * 5
    assert tol.tolerance(cases, band=(0.0, 0.05)) == pytest.approx(np.percentile([0.01, 0.02, 0.03, 0.04, 0.05], 95))
    assert tol.tolerance(cases, band=(0.5, 1.0)) == pytest.approx(0.5)
    assert tol.tolerance(cases, "rigid") == pytest.approx(0.3)
    assert math.isnan(tol.tolerance(cases, band=(0.05, 0.1)))  # none there
    assert tol.band_of(0.07) == (0.05, 0.1) and tol.band_of(1.0) == (0.5, 1.0)
    # A loss on a band's edge belongs to the band it starts, as the tolerance's cases do.
    assert tol.band_of(0.0) == (0.0, 0.05) and tol.band_of(0.05) == (0.05, 0.1) and tol.band_of(0.2) == (0.2, 0.5)
    # Four cases are no tolerance, five are (the documented least, MIN_CASES).
    few = [first(0.01, 0.07)] * 4
    assert math.isnan(tol.tolerance(few, band=(0.05, 0.1)))
    assert tol.tolerance(few + [first(0.01, 0.07)], band=(0.05, 0.1)) == pytest.approx(0.01)


def test_the_verdict_holds_only_when_every_later_impact_is_within_its_bands_tolerance() -> None:
    cases = [first(0.02, 0.03)] * 5 + [first(0.6, 0.7)] * 5
    holds = "\n".join(section(cases, [later(0.015, 0.03), later(0.55, 0.7)], 0))
    assert "the must-show holds" in holds and "within the tolerance of their loss band: 2 of 2" in holds
    # Planted: the low-loss impact misses by more than its band's 2 % (though less than the overall tolerance).
    fails = "\n".join(section(cases, [later(0.05, 0.03), later(0.55, 0.7)], 0))
    assert "1 of 2 later impacts miss" in fails and "does not hold" in fails
    assert "within the servo first impacts' overall tolerance: 2 of 2" in fails
    # A band without first impacts is no tolerance: not held either.
    assert "does not hold" in "\n".join(section(cases, [later(0.001, 0.15)], 0))


def test_the_section_separates_the_models_share_from_the_predictions() -> None:
    text = "\n".join(section([first(0.02, 0.03)] * 5, [later(0.04, 0.03, model_share=-0.02)], 0))
    row = next(line for line in text.splitlines() if line.startswith("| locked | plateau"))
    cells = [c.strip() for c in row.split("|")]
    assert cells[10] == "+4.0 %"  # the must-show's error
    assert cells[11] == f"{100 * (1.04 / 0.98 - 1):+.1f} %" and cells[12] == f"{100 * (1 / 0.98 - 1):+.1f} %"


def test_the_csv_holds_the_fields_and_errors() -> None:
    rows = list(csv.DictReader(io.StringIO(csv_text([later(0.04, 0.03, model_share=0.01)]))))
    assert float(rows[0]["error"]) == pytest.approx(0.04) and float(rows[0]["prediction_error"]) == pytest.approx(
        1.0 / 1.01 - 1.0, rel=1e-5)
    rows = list(csv.DictReader(io.StringIO(csv_text([first(0.02, 0.03)]))))
    assert rows[0]["q_deg"] == "0 0 0 0" and float(rows[0]["loss"]) == pytest.approx(0.03)


def test_the_first_impacts_cover_the_starts_a_grid_within_the_limits_and_the_lookup() -> None:
    from admissible_energy.dynamics.platform import load_platform
    from admissible_energy.optim.schedulers import optimal_table
    from admissible_energy.studies.schedule_study import TABLE_ANGLES_DEG, TERRAINS

    platform = load_platform()
    table = optimal_table(platform, np.radians(TABLE_ANGLES_DEG))
    configurations = tol.first_impact_configurations(platform, table, TERRAINS, TABLE_ANGLES_DEG)
    sources = [c[0] for c in configurations]
    assert "start arc" not in sources  # the arc's first contact is no impact
    assert sources.count("start step") == 1 and "grid step" in sources
    lookup = [c for c in configurations if c[0] == "lookup"]
    assert len(lookup) == 2 * (len(TABLE_ANGLES_DEG) - 1) + 1
    lower, upper = platform.joint_bounds_rad()
    for source, _, _, _, _, q in configurations:
        assert np.all(q >= lower - 1e-12) and np.all(q <= upper + 1e-12), source
    start = next(c[5] for c in configurations if c[0] == "start step")
    for c in (c for c in configurations if c[0] == "grid step"):
        moved = np.abs(c[5] - start) > 1e-12
        assert moved.sum() == 1 and np.abs(c[5] - start)[moved][0] <= math.radians(tol.GRID_DEG) + 1e-12


def test_a_prediction_of_a_dropped_set_point_is_not_the_policys() -> None:
    """A late re-plan's set-point is dropped (the previous holds): its prediction is left out."""
    from types import SimpleNamespace

    from admissible_energy.optim.impact_ahead import Prediction

    q0, q1 = np.zeros(4), np.full(4, 0.1)
    made = [Prediction(t, "rear", 0.3, 0.05 - t, q, 1.0, 2.0, 1.0) for t, q in ((0.0, q0), (0.01, q1), (0.02, q1))]
    log = SimpleNamespace(t_s=np.array([0.0, 0.01, 0.02]), requested_rad=np.array([q0, q1, q0]))  # 0.02 was late
    assert [p.t_s for p in tol.held(made, log)] == [0.0, 0.01]


def test_each_model_is_judged_against_its_own_first_impacts_tolerance() -> None:
    """First impacts missing T_a by 30 % but the servo model by 0.1 %: a servo-model prediction 0.05 % off
    holds, a locked one 5 % off does not (its band's locked tolerance is 30 %: it holds too), and one 1 % off
    under the servo model does not (planted: its tolerance is the servo model's 0.1 %, not T_a's 30 %)."""
    cases = [first(0.3, 0.15, servo_error=0.001)] * 5
    assert tol.tolerance(cases, band=(0.1, 0.2), model="servo") == pytest.approx(0.001)
    assert tol.tolerance(cases, band=(0.1, 0.2), model="locked") == pytest.approx(0.3)
    text = "\n".join(section(cases, [later(0.0005, 0.15, model="servo"), later(0.05, 0.15)], 0))
    assert "With the servo model" in text and "under the servo model: the must-show holds" in text
    assert "under the locked model: the must-show holds" in text
    assert "servo: 1 of 1 within their band's tolerance under the same model" in text
    fails = "\n".join(section(cases, [later(0.01, 0.15, model="servo")], 0))
    assert "1 of 1 later impacts miss the servo first impacts' tolerance of their loss band under the servo " \
           "model" in fails and "1 by the model's share" in fails


def test_the_first_impacts_csv_reads_back() -> None:
    from admissible_energy.studies.impact_tolerance_report import first_impacts_from_csv

    records = [first(0.02, 0.03, servo_error=0.004), first(0.1, 0.6, "rigid", servo_error=-0.2)]
    back = first_impacts_from_csv(csv_text(records))
    assert [(r.joints, r.q_deg) for r in back] == [(r.joints, r.q_deg) for r in records]
    assert [r.servo_error for r in back] == pytest.approx([0.004, -0.2], abs=1e-5)  # six digits written
