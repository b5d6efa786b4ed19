"""Link-length design: the platform copy with new lengths, and the design optimum.

No value of the built-in platform is hard-coded: the design is compared with the
platform's own lengths, with a grid of lengths and with an independent re-evaluation.
The platform is copied to a temporary file first, so a recalibration of the built-in
description during the run cannot mix two platforms.
"""

from __future__ import annotations

import json
import math
import shutil

import numpy as np
import pytest

from admissible_energy.dynamics.errors import InputError
from admissible_energy.dynamics.indicators import evaluate
from admissible_energy.dynamics.platform import LIMBS, default_platform_path, load_platform
from admissible_energy.optim.link_design import (
    LOWER_BOUNDS_M,
    UPPER_BOUNDS_M,
    optimise_design,
    own_link_lengths,
    with_link_lengths,
)
from admissible_energy.optim.solve import optimise, reference_constraints
from admissible_energy.studies.cli import main

ANGLE = math.radians(40.0)
STARTS = 4


@pytest.fixture(scope="module")
def platform_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("platform") / "platform.toml"
    shutil.copy(default_platform_path(), path)
    return path


@pytest.fixture(scope="module")
def platform(platform_file):
    return load_platform(platform_file)


@pytest.fixture(scope="module")
def design(platform):
    return optimise_design(platform, [ANGLE], n_starts=STARTS)


def test_with_link_lengths_sets_both_limbs_and_scales_the_coms(platform):
    new = with_link_lengths(platform, 0.08, 0.13)
    for limb in LIMBS:
        for seg, length in (("upper", 0.08), ("lower", 0.13)):
            old_len = platform.parameters[f"{limb}.{seg}.length_m"]
            assert new.parameters[f"{limb}.{seg}.length_m"] == length
            assert new.parameters[f"{limb}.{seg}.com_m"] == pytest.approx(
                platform.parameters[f"{limb}.{seg}.com_m"] * length / old_len, rel=1e-15)
    changed = {k for k in platform.parameters if platform.parameters[k] != new.parameters[k]}
    assert changed <= {f"{limb}.{seg}.{f}" for limb in LIMBS for seg in ("upper", "lower") for f in ("length_m", "com_m")}
    assert own_link_lengths(new) == (0.08, 0.13)


@pytest.mark.parametrize("upper, lower", [(0.0, 0.1), (0.1, -0.05), (math.nan, 0.1), (0.1, math.inf)])
def test_with_link_lengths_rejects_bad_lengths(platform, upper, lower):
    with pytest.raises(InputError, match="link length"):
        with_link_lengths(platform, upper, lower)


def test_design_is_no_worse_than_the_platforms_own_lengths(design, platform):
    assert design.method == "design-nlp"
    assert design.robust_value_J >= design.baseline_value_J - 1e-6
    assert design.baseline_lengths_m == own_link_lengths(platform)
    baseline = optimise(platform, "max", ANGLE, n_starts=STARTS)
    assert design.baseline_values_J[0] == pytest.approx(baseline.value_J, abs=1e-9)
    assert design.improvement_J == pytest.approx(design.robust_value_J - design.baseline_value_J, abs=1e-12)
    assert design.improvement_pct == pytest.approx(100 * design.improvement_J / design.baseline_value_J, rel=1e-12)


def test_design_lengths_lie_within_the_bounds(design):
    upper, lower = design.lengths_m
    assert UPPER_BOUNDS_M[0] <= upper <= UPPER_BOUNDS_M[1]
    assert LOWER_BOUNDS_M[0] <= lower <= LOWER_BOUNDS_M[1]


def test_design_optimum_re_evaluates_independently(design, platform):
    designed = with_link_lengths(platform, *design.lengths_m)
    q = design.q_rad[0]
    assert evaluate(designed, q, ANGLE).Ta == pytest.approx(design.values_J[0], abs=1e-6)
    assert evaluate(designed, q, ANGLE, method="enumeration").Ta == pytest.approx(design.values_J[0], abs=1e-6)
    assert min(reference_constraints(designed, q, ANGLE).values()) >= -1e-6
    assert design.results[0].lengths_m == design.lengths_m


def test_design_beats_every_point_of_a_length_grid(design, platform):
    for upper in np.linspace(*UPPER_BOUNDS_M, 3):
        for lower in np.linspace(*LOWER_BOUNDS_M, 3):
            value = optimise(with_link_lengths(platform, upper, lower), "max", ANGLE, n_starts=STARTS).value_J
            assert value <= design.robust_value_J + 1e-6, (upper, lower)


@pytest.mark.parametrize("robust", ["worst", "mean"])
def test_robust_design_over_two_angles(platform, robust):
    angles = [math.radians(30.0), ANGLE]
    result = optimise_design(platform, angles, robust=robust, n_starts=2, grid=2, length_tol_m=3e-2)
    assert result.method == "grid+compass"
    aggregate = np.min if robust == "worst" else np.mean
    assert result.robust_value_J == pytest.approx(aggregate(result.values_J), abs=1e-12)
    assert result.baseline_value_J == pytest.approx(aggregate(result.baseline_values_J), abs=1e-12)
    assert result.robust_value_J >= result.baseline_value_J - 1e-6
    designed = with_link_lengths(platform, *result.lengths_m)
    for angle, q, value in zip(angles, result.q_rad, result.values_J):
        assert evaluate(designed, q, angle).Ta == pytest.approx(value, abs=1e-6)


@pytest.mark.parametrize("objective", ["max", "min"])
def test_the_default_design_searches_and_matches_the_multistart(platform, objective):
    """Without a number of starts every configuration optimisation is the grid search's; the
    design it finds has the multistart's robust value (8 starts with warm starts), at every
    angle, and no configuration optimum of it is a multistart's."""
    angles = [math.radians(30.0), ANGLE]
    searched = optimise_design(platform, angles, objective, grid=3, length_tol_m=1e-2)
    multistart = optimise_design(platform, angles, objective, n_starts=8, grid=3, length_tol_m=1e-2)
    assert all(r.searched for r in searched.results) and not any(r.searched for r in multistart.results)
    assert searched.robust_value_J == pytest.approx(multistart.robust_value_J, abs=1e-6)
    assert searched.baseline_value_J == pytest.approx(multistart.baseline_value_J, abs=1e-6)


@pytest.mark.parametrize("kwargs, message", [
    ({"angles_rad": []}, "at least one obstacle angle"),
    ({"angles_rad": [math.radians(95.0)]}, "obstacle angle"),
    ({"robust": "best"}, "robust"),
    ({"objective": "maximum"}, "objective"),
    ({"upper_bounds_m": (0.1, 0.05)}, "upper link bounds"),
    ({"lower_bounds_m": (0.0, 0.1)}, "lower link bounds"),
    ({"n_starts": 0}, "starts"),
])
def test_design_rejects_bad_requests(platform, kwargs, message):
    args = {"angles_rad": [ANGLE], **kwargs}
    with pytest.raises(InputError, match=message):
        optimise_design(platform, **args)


def test_design_command_prints_json_and_writes_reports(platform_file, tmp_path, capsys):
    out = tmp_path / "design"
    code = main(["design", "--angles", "40", "--starts", str(STARTS), "--platform", str(platform_file),
                 "--output", str(out), "--json"])
    assert code == 0
    payload = json.loads(capsys.readouterr().out)
    assert payload["robust_value_J"] >= payload["baseline_value_J"] - 1e-6
    assert payload["angles"][0]["angle_deg"] == pytest.approx(40.0)
    assert (out / "design.md").read_text().startswith("# Link-length design")
    lines = (out / "design.csv").read_text().splitlines()
    assert len(lines) == 2 and lines[0].startswith("angle_deg,upper_link_m,lower_link_m,RE,RS,FS,FE")


@pytest.mark.parametrize("argv, option", [
    (["design", "--angles", "95"], "--angles"),
    (["design", "--angles", "40", "--upper-bounds", "0.1:0.05"], "--upper-bounds"),
    (["design", "--angles", "40", "--lower-bounds", "0.1"], "--lower-bounds"),
    (["design", "--angles", "40", "--starts", "0"], "--starts"),
])
def test_design_command_rejects_bad_input_in_one_line(argv, option, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and option in err


def test_the_planar_design_is_the_one_design_result(design):
    # One result type for the planar and the card design: the planar one names its lengths
    # and has no 3-D terrains; each optimum is the one OptimisationResult, planar fields set.
    from admissible_energy.dynamics.platform import JOINTS
    from admissible_energy.optim.design import DesignResult
    from admissible_energy.optim.loop import OptimisationResult

    assert type(design) is DesignResult
    assert design.names == ("upper", "lower") and design.terrains is None
    assert design.values == design.lengths_m and design.baseline_values == design.baseline_lengths_m
    np.testing.assert_array_equal(design.angles_rad, [ANGLE])
    for r in design.results:
        assert type(r) is OptimisationResult and r.terrain is None and r.variables is None
        assert r.lengths_m == design.lengths_m and r.angle_rad == ANGLE
        assert r.joints == dict(zip(JOINTS, r.q_rad))


def test_an_interrupted_design_write_leaves_the_old_pair_or_the_new_one(tmp_path, monkeypatch) -> None:
    """Ctrl-C while design.csv and design.md are written: both hold the new text, and the
    folder's manifest records them (not a new table beside an old reading)."""
    from admissible_energy.studies import design_study
    from admissible_energy.studies.infra import file_set, manifest

    monkeypatch.setattr(design_study, "design_csv", lambda payload: f"csv {payload['n']}\n")
    monkeypatch.setattr(design_study, "design_markdown", lambda payload: f"md {payload['n']}\n")
    design_study.write_design(tmp_path, {"n": 1})
    write, calls = file_set._write, []

    def interrupted(path, *args, **kwargs):
        calls.append(path.name)
        if path.name == design_study.DESIGN_MD and calls.count(path.name) == 1:
            raise KeyboardInterrupt
        return write(path, *args, **kwargs)

    monkeypatch.setattr(file_set, "_write", interrupted)
    with pytest.raises(KeyboardInterrupt):
        design_study.write_design(tmp_path, {"n": 2})
    assert (tmp_path / design_study.DESIGN_CSV).read_text() == "csv 2\n"
    assert (tmp_path / design_study.DESIGN_MD).read_text() == "md 2\n"
    recorded = json.loads((tmp_path / manifest.MANIFEST_NAME).read_text())
    assert {design_study.DESIGN_CSV, design_study.DESIGN_MD} <= set(json.dumps(recorded).split('"'))
