"""The like-for-like study's statistics and options, and the pictures' energy waterfall."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from admissible_energy.studies.validation.like_for_like import height_r2, onset_errors, r_squared


def _cases(values: dict) -> dict:
    return {k: SimpleNamespace(indicators=v) for k, v in values.items()}


def test_r_squared_of_a_line_and_of_noise():
    x = np.arange(9.0)
    assert r_squared(x, 3.0 * x - 2.0) == pytest.approx(1.0)
    assert r_squared(x, -x) == pytest.approx(1.0)  # R^2 does not see the sign
    rng = np.random.default_rng(0)
    assert r_squared(rng.normal(size=2000), rng.normal(size=2000)) < 0.01


def test_onset_error_is_the_mean_relative_error_over_the_cases():
    cases = _cases({("a", 25.0): {"T_a": 4.0, "T_a-COM": 2.0, "T_a-ul": 5.0},
                    ("b", 25.0): {"T_a": 2.0, "T_a-COM": 2.0, "T_a-ul": 1.0}})
    errors = onset_errors(cases, {("a", 25.0): 4.4, ("b", 25.0): 1.9})
    assert errors["T_a"] == pytest.approx((0.1 + 0.05) / 2)
    assert errors["T_a-COM"] == pytest.approx((1.2 + 0.05) / 2)
    assert errors["T_a-ul"] == pytest.approx((0.12 + 0.9) / 2)


def test_height_r2_pairs_each_case_with_its_own_indicator():
    keys = [(n, a) for n in ("a", "b", "c") for a in (25.0, 30.0, 40.0)]
    ta = {k: 1.0 + i for i, k in enumerate(keys)}
    cases = _cases({k: {"T_a": ta[k], "T_a-COM": (i * 7) % 9, "T_a-ul": 1.0 + i * i} for i, k in enumerate(keys)})
    heights = {k: (2.0 * ta[k], -ta[k]) for k in keys}
    r2 = height_r2(cases, heights)
    assert r2["U_g", "T_a"] == pytest.approx(1.0) and r2["U_g - W_f", "T_a"] == pytest.approx(1.0)
    assert r2["U_g", "T_a-COM"] < 0.5
    shuffled = dict(zip(keys, [heights[k] for k in reversed(keys)]))
    assert height_r2(cases, shuffled)["U_g", "T_a"] == pytest.approx(1.0)  # reversed is still a line
    swapped = dict(heights)
    swapped[keys[0]], swapped[keys[4]] = heights[keys[4]], heights[keys[0]]
    assert height_r2(cases, swapped)["U_g", "T_a"] < 0.9


@pytest.mark.parametrize("argv, words", [
    (["validate", "--like-for-like", "--robot", "all"], "--robot 'all' belongs to the full study"),
    (["validate", "--pictures", "--repair"], "--repair and --no-report belong to the full study"),
    (["validate", "--like-for-like", "--draws", "1"], "--draws"),
    (["mjcf", "--robot", "rocker_bogie", "--contact", "tyre", "--output", "x.xml"], "--contact tyre is for the planar"),
])
def test_refused_options_are_one_line(run_cli, argv, words):
    run = run_cli(argv)
    assert run.code == 2
    assert words in run.err and "Traceback" not in run.err and run.err.strip().count("\n") == 0


def test_the_waterfall_closes_on_u_g():
    from admissible_energy.dynamics.simulation.climb import simulate_climb
    from admissible_energy.studies.validation.like_for_like import thesis_conditions
    from admissible_energy.studies.validation.pictures import waterfall_steps

    platform, params = thesis_conditions()
    result = simulate_climb(platform, params, [math.radians(v) for v in (45, 45, -45, -45)], math.radians(30.0),
                            None, "coast", "servo", keep_recording=False)
    steps = dict(waterfall_steps(result))
    assert sum(v for k, v in steps.items() if k != "U_g") == pytest.approx(steps["U_g"], abs=1e-12)
    assert steps["T before"] + steps["impact"] == pytest.approx(result.E_after_J)
    # What the named steps leave unexplained is small: the bookkeeping closes.
    assert abs(steps["other"]) < 0.05 * result.T_before_J


def test_the_tables_and_the_report_are_written_as_one_set(tmp_path, monkeypatch):
    """The three text files go through one pending set: entered in the folder's manifest
    together, no record left behind; a set whose install was cut short is completed by
    the next write into the folder, so old and new files are never mixed."""
    import json

    from admissible_energy.studies.infra import file_set
    from admissible_energy.studies.validation import like_for_like_report as report

    monkeypatch.setattr(report, "case_rows", lambda study: [{"case": study, "value": 1.0}])
    monkeypatch.setattr(report, "draw_rows", lambda study: [{"draw": 0, "r2": 0.5}])
    monkeypatch.setattr(report, "report_text", lambda study, command, versions: f"# {study}\n")
    paths = report.write_like_for_like("new", tmp_path, "admissible validate --like-for-like", plots=False)
    entries = json.loads((tmp_path / "manifest.json").read_text(encoding="utf-8"))["files"]
    assert sorted(entries) == sorted(p.name for p in paths) and not (tmp_path / file_set.PENDING_NAME).exists()

    replaced = []
    real = file_set.atomic.write_text

    def dies_at_the_second(path, text, *args, **kwargs):
        if str(path).endswith(".csv") or str(path).endswith(".md"):
            replaced.append(path)
            if len(replaced) == 2:
                raise KeyboardInterrupt
        return real(path, text, *args, **kwargs)

    monkeypatch.setattr(file_set.atomic, "write_text", dies_at_the_second)
    with pytest.raises(KeyboardInterrupt):
        report.write_like_for_like("newer", tmp_path, "admissible validate --like-for-like", plots=False)
    monkeypatch.setattr(file_set.atomic, "write_text", real)
    file_set.finish_pending(tmp_path)
    assert (tmp_path / "like_for_like.md").read_text(encoding="utf-8") == "# newer\n"
    assert "newer" in (tmp_path / "like_for_like.csv").read_text(encoding="utf-8")
