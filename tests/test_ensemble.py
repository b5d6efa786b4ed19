"""The calibration ensemble: the shipped members reproduce the published data, the file
format refuses bad input, and ``--ensemble`` reports the spread on the command line."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from admissible_energy.dynamics.ensemble import (MEMBER_FIELDS, default_ensemble_path, ensemble_text, load_ensemble, member_fields,
                                                parse_ensemble, platform_digest, read_ensemble)
from admissible_energy.dynamics.errors import PlatformError
from admissible_energy.dynamics.platform import load_platform
from admissible_energy.optim.calibration import parameters as prm
from admissible_energy.optim.calibration.checks import table_values, transition_angle_deg
from admissible_energy.optim.calibration.crossval import loo_rows
from admissible_energy.optim.calibration.data import DATA, TA_DATA, published_targets
from admissible_energy.optim.calibration.ensemble import ENSEMBLE_SIZE, acceptance, select
from admissible_energy.optim.targets import TA_HALF_WIDTH_J, TRANSITION_ANGLE_DEG, TRANSITION_HALF_WIDTH_DEG


@pytest.fixture(scope="module")
def members():
    return load_ensemble()


def test_shipped_ensemble_reproduces_the_published_data(members) -> None:
    assert len(members) >= ENSEMBLE_SIZE
    for member in members:
        assert np.all(np.abs(table_values(member) - published_targets()) <= TA_HALF_WIDTH_J + 1e-6)
        assert abs(transition_angle_deg(member) - TRANSITION_ANGLE_DEG) <= TRANSITION_HALF_WIDTH_DEG + 0.01
        assert member.lumped_mass_kg() == pytest.approx(6.797, abs=1e-9)


def test_members_span_what_the_data_leave_open(members) -> None:
    """Members differ where the data do not decide (the upper link's mass spreads over a
    good part of its prior) and stay within what is physically possible."""
    masses = [m.parameters["rear.upper.mass_kg"] for m in members]
    assert max(masses) - min(masses) > prm.PARAMETERS[prm.INDEX["limb.upper.mass_kg"]].prior_sd
    for m in members:
        assert m.parameters["rear.wheel.inertia_kg_m2"] <= m.parameters["rear.wheel.mass_kg"] * 0.045**2 * (1 + 1e-9)
    rows = {tuple(sorted(member_fields(m, ["rear.upper.mass_kg", "body.com_z_m"]).items())) for m in members}
    assert len(rows) == len(members)


def test_ensemble_file_round_trips_and_refuses_bad_input(tmp_path) -> None:
    platform = load_platform()
    first = member_fields(platform, MEMBER_FIELDS)
    values = [first, {**first, "rear.upper.mass_kg": 0.3, "approach.speed_m_s": 1.09}]
    assert read_ensemble(ensemble_text(values)) == values
    table = parse_ensemble(ensemble_text(values, platform_digest(platform)))
    assert list(table.members) == values and table.platform_sha256 == platform_digest(platform)
    assert table.lines == (3, 4) and table.ids == ("1", "2")
    header = "member," + ",".join(MEMBER_FIELDS)
    row = ",".join(repr(first[name]) for name in MEMBER_FIELDS)
    with pytest.raises(PlatformError, match="not a platform field"):
        read_ensemble("member,rear.upper.mass\n1,0.2\n")
    with pytest.raises(PlatformError, match="line 2: rear.upper.mass_kg is 'x'"):
        read_ensemble(header + "\n1," + row.replace(repr(first["rear.upper.mass_kg"]), "x", 1) + "\n")
    with pytest.raises(PlatformError, match="header"):
        read_ensemble("rear.upper.mass_kg\n0.2\n")
    with pytest.raises(PlatformError, match="not finite"):
        read_ensemble(header + "\n1,nan" + row[row.index(","):] + "\n")
    with pytest.raises(PlatformError, match="has no column for body.com_z_m; every member sets all 23 fields"):
        read_ensemble(ensemble_text([first]).replace(",body.com_z_m", "").replace(f",{first['body.com_z_m']!r}", ""))
    with pytest.raises(PlatformError, match="platform_sha256 is 'abc'"):
        read_ensemble("# platform_sha256 = abc\n" + ensemble_text([first]))
    with pytest.raises(PlatformError, match="lack margins.stability_m"):
        ensemble_text([{"approach.speed_m_s": 1.1}])
    with pytest.raises(PlatformError, match="cannot be read"):
        load_ensemble(tmp_path / "missing.csv")
    path = tmp_path / "bad.csv"
    path.write_text(ensemble_text([{**first, "rear.upper.mass_kg": -0.2}], platform_digest(platform)))
    with pytest.raises(PlatformError, match=r"bad.csv' member '1' \(line 3\): platform parameter 'rear.upper.mass_kg' "
                                            "is -0.2; it must be positive"):
        load_ensemble(path)


def test_the_calibration_uses_the_ranges_ensemble_members_are_checked_against() -> None:
    """One table: dynamics checks ensemble members against the ranges the calibration's fits
    are bounded by (the table lives below optim, which imports it)."""
    from admissible_energy.dynamics import calibration_ranges

    assert prm.PARAMETERS is calibration_ranges.PARAMETERS
    assert prm.BODY_MASS_RANGE_KG is calibration_ranges.BODY_MASS_RANGE_KG
    assert list(prm.HARD_LOWER) == [p.hard[0] for p in calibration_ranges.PARAMETERS]


def test_member_fields_are_the_fields_calibration_sets(platform) -> None:
    names = tuple(prm.platform_fields(prm.values_dict(prm.estimate_vector(platform)), platform))
    assert names == MEMBER_FIELDS
    assert default_ensemble_path().read_text().splitlines()[1] == "member," + ",".join(MEMBER_FIELDS)


def test_the_digest_is_the_platform_not_its_file(platform, builtin_text) -> None:
    """Comments and layout leave the digest alone; any value, provenance or source changes it."""
    from admissible_energy.dynamics.platform import parse_platform

    digest = platform_digest(platform)
    assert platform_digest(parse_platform("# another comment\n" + builtin_text.replace(" = {", "  =  {"))) == digest
    assert parse_ensemble(default_ensemble_path().read_text()).platform_sha256 == digest
    assert platform_digest(platform.replace(speed_m_s=platform.speed_m_s + 1e-6)) != digest
    assert platform_digest(parse_platform(builtin_text.replace("thesis A.1, measured", "thesis A.1 measured"))) != digest


def test_evaluate_ensemble_reports_the_spread(run_cli, members) -> None:
    run = run_cli(["evaluate", "--q", "45,45,-45,-45", "--angle", "30", "--ensemble", "--json"])
    assert run.code == 0, run.err
    payload = json.loads(run.out)
    assert payload["members"] == len(members)
    from admissible_energy.dynamics.indicators import evaluate

    ta = [evaluate(m, np.radians([45, 45, -45, -45]), math.radians(30)).Ta for m in members]
    assert payload["spread"]["Ta"]["min"] == pytest.approx(min(ta), rel=1e-12)
    assert payload["spread"]["Ta"]["max"] == pytest.approx(max(ta), rel=1e-12)
    assert payload["spread"]["Ta"]["median"] == pytest.approx(float(np.median(ta)), rel=1e-12)
    text = run_cli(["evaluate", "--q", "45,45,-45,-45", "--angle", "30", "--ensemble"])
    assert text.code == 0 and "median" in text.out and "T_post" in text.out


def test_optimise_ensemble_reports_the_spread_of_the_optima(run_cli, members, tmp_path) -> None:
    names = list(prm.platform_fields(prm.values_dict(prm.estimate_vector(load_platform())), load_platform()))
    path = tmp_path / "three.csv"
    path.write_text(ensemble_text([member_fields(m, names) for m in members[:3]], platform_digest(load_platform())))
    run = run_cli(["optimise", "--objective", "max", "--angle", "40", "--ensemble", str(path), "--json"])
    assert run.code == 0, run.err
    payload = json.loads(run.out)
    assert payload["members"] == 3 and payload["failed"] == 0
    for joint, s in payload["q_deg"].items():
        assert s["min"] <= s["median"] <= s["max"]
    assert payload["value_J"]["min"] <= payload["value_J"]["max"]
    bad = run_cli(["optimise", "--objective", "max", "--angle", "40", "--ensemble", str(tmp_path / "none.csv")])
    assert bad.code == 2 and "cannot be read" in bad.err


def test_acceptance_and_selection_follow_the_printed_precision() -> None:
    good = {"ok": True, "seed": 1, "table_J": list(published_targets()), "transition_deg": TRANSITION_ANGLE_DEG,
            "optima": {"max": {"q_rad": list(np.radians([85, 70, -16, 7.7]))}}}
    assert acceptance(good) == ""
    off = dict(good, seed=2, table_J=list(published_targets() + 0.006))
    assert "misses its printed value" in acceptance(off)
    late = dict(good, seed=3, transition_deg=27.4)
    assert "transition" in acceptance(late)
    elsewhere = dict(good, seed=4, optima={"max": {"q_rad": list(np.radians([-7.7, 16, -16, 7.7]))}})
    assert "maximum" in acceptance(elsewhere)
    chosen = select([late, good, off, elsewhere, dict(good, seed=5)], size=1)
    assert [m["seed"] for m in chosen.members] == [1]
    assert [s for s, _ in chosen.rejected] == [2, 3, 4]


def test_leave_one_out_table_takes_each_prediction_from_its_own_fit() -> None:
    def outcome(shift: float) -> dict:
        return {"ok": True, "table_J": list(published_targets() + shift), "transition_deg": 27.2 + shift,
                "optima": {k: {"distance_deg": shift, "gap_J": shift, "q_rad": [0, 0, 0, 0]} for k in ("max", "min")}}

    nominal = outcome(0.0)
    left = {d.name: outcome(0.001 * (k + 1)) for k, d in enumerate(DATA)}
    rows = loo_rows(nominal, left)
    assert [r.datum for r in rows] == [d.name for d in DATA]
    for k, r in enumerate(rows):
        assert r.fitted == pytest.approx(0.0 if r.unit != "J" and r.datum != "transition" else r.published)
        assert r.error == pytest.approx(0.001 * (k + 1))
    failed = loo_rows(nominal, {**left, TA_DATA[0][0]: {"ok": False, "error": "infeasible"}})
    assert math.isnan(failed[0].predicted) and "infeasible" in failed[0].note


def test_builtin_ensemble_path_is_package_data() -> None:
    assert default_ensemble_path().name == "thesis_ensemble.csv" and default_ensemble_path().is_file()


def test_study_spreads_are_the_members_own_results(members) -> None:
    """The spreads Table 5.1 and the design report are min / median / max of the members'
    own optimisations, and a design's gain is computed member by member."""
    from admissible_energy.optim.link_design import with_link_lengths
    from admissible_energy.optim.solve import optimise
    from admissible_energy.studies.ensemble_spread import design_spread, table_spread

    two = members[:2]
    table = table_spread(two)
    assert table.members == 2 and table.failed == 0
    values = [optimise(m, "max", math.radians(40.0)).value_J for m in two]
    q_rs = [math.degrees(optimise(m, "max", math.radians(40.0)).q_rad[1]) for m in two]
    assert table.q_deg[("max", "RS")]["min"] == pytest.approx(min(q_rs), abs=1e-9)
    assert table.q_deg[("max", "RS")]["max"] == pytest.approx(max(q_rs), abs=1e-9)
    assert all(table.nearest_deg[k]["min"] <= table.nearest_deg[k]["max"] for k in ("max", "min"))
    angles = [math.radians(30.0)]
    design = design_spread(two, angles, "max", "Ta", "worst", (0.09, 0.12), (0.1, 0.1))
    gains = [optimise(with_link_lengths(m, 0.09, 0.12), "max", angles[0]).value_J
             - optimise(with_link_lengths(m, 0.1, 0.1), "max", angles[0]).value_J for m in two]
    assert design.improvement_J["min"] == pytest.approx(min(gains), abs=1e-9)
    assert design.improvement_J["max"] == pytest.approx(max(gains), abs=1e-9)
    assert design.improved == sum(g > 0 for g in gains)
    assert max(values) >= min(values)
