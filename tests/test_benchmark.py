"""Smoke test of ``admissible benchmark --quick``: both files, the CSV layout, and ratios
that are computed from the measured times of their own row."""

from __future__ import annotations

import math
from pathlib import Path
from unittest import mock

import numpy as np
import pandas as pd
import pytest

from admissible_energy.studies.benchmark.records import COLUMNS
from admissible_energy.studies.cli import main

SECTIONS = ("nlp_toolkit", "nlp_judge", "nlp_part_naive", "nlp_part_fd", "nlp_part_exact", "nlp_problem_naive", "nlp_problem_fd",
            "nlp_problem_exact", "nlp_user_naive", "nlp_user_fd", "nlp_user_exact", "nlp_setup", "design", "profile",
            "batch", "batch_baseline", "limit", "table_5_1", "growth_starts_naive",
            "growth_starts_fd", "growth_starts_exact", "machine_capacity", "growth_sweep", "sweep_grid", "sweep_startup",
            "robot3d_build", "robot3d_optimum", "simulation", "calibration", "cold_start_stack", "cold_start_evaluate",
            "cold_start_optimise", "cold_start_evaluate_3d", "cold_start_optimise_3d")


#: Every check of the peers' times the quick run makes: (peers checked, rows checked).
CHECKED: list[tuple[list[str], int]] = []


@pytest.fixture(scope="module")
def output(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from admissible_energy.studies.benchmark import runner

    out = tmp_path_factory.mktemp("benchmark")
    real = runner.check_peer_times

    def spy(rows, peers):
        peers = list(peers)
        CHECKED.append((peers, len(rows)))
        real(rows, peers)

    with mock.patch.object(runner, "check_peer_times", spy):
        assert main(["benchmark", "--quick", "--output", str(out)]) == 0
    return out


@pytest.fixture(scope="module")
def table(output: Path) -> pd.DataFrame:
    return pd.read_csv(output / "benchmark.csv")


def test_writes_both_files(output: Path) -> None:
    assert (output / "benchmark.md").is_file()
    assert (output / "benchmark.csv").is_file()
    assert not list(output.glob(".*.tmp*")), "temporary files left behind"


def test_csv_has_the_expected_columns(table: pd.DataFrame) -> None:
    assert tuple(table.columns) == COLUMNS
    assert set(SECTIONS) <= set(table["section"])


def test_every_ratio_is_the_ratio_of_its_measured_times(table: pd.DataFrame) -> None:
    timed = table[np.isfinite(table["subject_total_s"])]
    np.testing.assert_allclose(timed["subject_s"], timed["subject_total_s"] / timed["subject_n"], rtol=1e-12)
    compared = table[np.isfinite(table["ratio"])]
    assert len(compared) >= 5
    np.testing.assert_allclose(compared["reference_s"], compared["reference_total_s"] / compared["reference_n"],
                               rtol=1e-12)
    np.testing.assert_allclose(compared["ratio"], compared["reference_s"] / compared["subject_s"], rtol=1e-12)
    assert compared["ratio"].nunique() == len(compared), "ratios repeat: not computed from the measured times"
    assert (compared["subject_total_s"] > 0).all() and (compared["reference_total_s"] > 0).all()


def test_report_states_every_target(output: Path) -> None:
    text = (output / "benchmark.md").read_text(encoding="utf-8")
    targets = text.split("## Targets", 1)[1].split("\n## ", 1)[0]
    rows = [line for line in targets.splitlines() if line.startswith("| ") and "**" in line]
    verdicts = [line.rsplit("|", 2)[1].strip() for line in rows]
    assert len(verdicts) == 14  # seven planar targets, the calibration's, four of start-up, two of the 3-D model
    assert all(v in ("**PASS**", "**FAIL**", "**NOT MEASURED**") for v in verdicts)
    for field in ("CPU:", "cores", "casadi", "pinocchio", "numpy", "scipy", "cvxpy", "clarabel", "Date (UTC)"):
        assert field in text


def test_sweep_grid_speedup_is_the_ratio_of_the_1_and_2_worker_times(table: pd.DataFrame) -> None:
    grid = table[table["section"] == "sweep_grid"].set_index("workers")
    assert set(grid.index) == {1, 2}
    assert all(np.isfinite(grid["subject_total_s"])), grid["note"].tolist()
    assert grid.loc[2, "ratio"] == pytest.approx(grid.loc[1, "subject_total_s"] / grid.loc[2, "subject_total_s"],
                                                 rel=1e-12)


def test_nlp_optima_are_judged(table: pd.DataFrame) -> None:
    """Every problem row carries both judged optima, and its note is the judge's verdict on them."""
    from admissible_energy.studies.benchmark.solves import compare_optima

    problems = table[table["section"].str.startswith("nlp_problem_")]
    assert len(problems) >= 3
    for _, row in problems.iterrows():
        assert math.isfinite(row["subject_value_J"]), row["note"]
        sense = 1.0 if row["case"].startswith("max") else -1.0
        assert row["note"] == compare_optima(row["subject_value_J"], row["reference_value_J"], sense)


def test_every_peer_time_is_its_solves_plus_its_timed_verification(table: pd.DataFrame) -> None:
    """A peer row's time is the sum of its timed parts plus the judge's verification of its
    solutions, which was timed (positive); the toolkit side is one call (verification in it)."""
    from admissible_energy.studies.benchmark.checks import PEER_SECTIONS

    peer_rows = table[table["section"].str.startswith(PEER_SECTIONS)]
    assert len(peer_rows) >= 6
    assert (peer_rows["reference_verify_s"] > 0).all()
    np.testing.assert_allclose(peer_rows["reference_total_s"],
                               peer_rows["reference_solve_s"] + peer_rows["reference_verify_s"], rtol=1e-12)
    for _, row in peer_rows[peer_rows["section"].str.startswith("nlp_")].iterrows():
        peer = row["section"].split("_", 2)[2]
        parts = table[(table["section"] == f"nlp_part_{peer}") & table["case"].str.startswith(row["case"] + ",")]
        assert len(parts) >= 1
        assert row["reference_solve_s"] == pytest.approx(parts["subject_total_s"].sum(), rel=1e-12)


def test_the_quick_run_checks_every_peer_before_writing(table: pd.DataFrame) -> None:
    """The check of the peers' times ran in the quick run, on every row and every peer."""
    from admissible_energy.dynamics.compiler import jit_available

    assert len(CHECKED) == 1
    peers, n_rows = CHECKED[0]
    expected = {"naive", "fd", "exact"} | (set() if jit_available() else {"exact_jit", "polish"})
    assert set(peers) == expected
    assert n_rows == len(table)


def _rows(table: pd.DataFrame) -> list:
    from admissible_energy.studies.benchmark.records import Row

    fields = [f for f in Row.__dataclass_fields__]
    return [Row(**{k: (v if not (isinstance(v, float) and math.isnan(v) and k in ("case", "subject", "reference",
                                                                                     "note")) else "")
                   for k, v in record.items() if k in fields}) for record in table.to_dict("records")]


def test_the_check_fails_when_a_peer_verification_is_left_out(table: pd.DataFrame) -> None:
    """The run's own rows pass; the same rows with one peer's verification left out of its
    time, or untimed, or with one peer missing, are refused."""
    import dataclasses

    from admissible_energy.dynamics.errors import RunError
    from admissible_energy.studies.benchmark.checks import check_peer_times

    rows = _rows(table)
    peers = ["naive", "fd", "exact"]
    check_peer_times(rows, peers)
    k = next(i for i, r in enumerate(rows) if r.section == "nlp_problem_exact")
    left_out = dataclasses.replace(rows[k], reference_total_s=rows[k].reference_solve_s)
    with pytest.raises(RunError, match="not its solves"):
        check_peer_times([*rows[:k], left_out, *rows[k + 1:]], peers)
    untimed = dataclasses.replace(rows[k], reference_verify_s=math.nan)
    with pytest.raises(RunError, match="verification is not timed"):
        check_peer_times([*rows[:k], untimed, *rows[k + 1:]], peers)
    short = dataclasses.replace(rows[k], reference_solve_s=rows[k].reference_solve_s / 2,
                                reference_total_s=rows[k].reference_solve_s / 2 + rows[k].reference_verify_s)
    with pytest.raises(RunError, match="timed parts"):
        check_peer_times([*rows[:k], short, *rows[k + 1:]], peers)
    with pytest.raises(RunError, match="no timed comparison with the peer"):
        check_peer_times([r for r in rows if not r.section.endswith("_fd")], peers)
    # A verification skipped (or run outside the peer's timer): its time far below one judgement.
    skipped = dataclasses.replace(rows[k], reference_verify_s=1e-9, reference_total_s=rows[k].reference_solve_s + 1e-9)
    with pytest.raises(RunError, match="it is not in its time"):
        check_peer_times([*rows[:k], skipped, *rows[k + 1:]], peers)
    unjudged = dataclasses.replace(rows[k], reference_judged=0.0)
    with pytest.raises(RunError, match="0.0 solutions judged"):
        check_peer_times([*rows[:k], unjudged, *rows[k + 1:]], peers)
    assert all(r.reference_judged >= 1 for r in rows if r.section.startswith("nlp_problem_"))


def test_compiled_peers_meet_the_compiled_toolkit(table: pd.DataFrame) -> None:
    """Uncompiled peers are compared with the toolkit on the virtual machine, compiled ones
    with its compiled SQP; each problem has the explicit-starts and the as-called pairing."""
    from admissible_energy.dynamics.compiler import jit_available

    toolkit = table[table["section"] == "nlp_toolkit"]
    assert len(toolkit) == (2 if jit_available() else 4)
    for peer in ("naive", "fd", "exact", *(() if jit_available() else ("exact_jit", "polish"))):
        for kind, called in (("problem", "the peers' starts"), ("user", "as a user calls it")):
            rows = table[table["section"] == f"nlp_{kind}_{peer}"]
            assert len(rows) == 1, (peer, kind)
            subject = rows.iloc[0]["subject"]
            assert called in subject
            assert ("compiled" in subject) == (peer in ("exact_jit", "polish"))


def test_toolkit_rows_count_ipopt_fallbacks(table: pd.DataFrame) -> None:
    """Every toolkit row, design row and 3-D row states its IPOPT fallbacks out of its NLP solves."""
    import re

    for section in ("nlp_toolkit", "design", "robot3d_optimum"):
        rows = table[table["section"] == section]
        assert len(rows) >= 1, section
        for note in rows["note"]:
            found = re.search(r"IPOPT fallbacks (\d+) of (\d+) NLP solves", note)
            assert found and int(found.group(1)) <= int(found.group(2)), note
            # A call whose polishes were all served by the active-set Newton step solved no NLP.
            assert int(found.group(2)) > 0 or "active-set Newton" in note, note


def test_sweeps_record_cpu_time_and_the_capacity_of_the_run(output: Path, table: pd.DataFrame) -> None:
    """Every sweep run notes its CPU time; the report gives the 2-worker speedup of every
    sweep size and the capacity measured in the run, and the load of every section."""
    for section in ("growth_sweep", "sweep_grid"):
        for note in table[table["section"] == section]["note"]:
            cpu = float(note.rsplit("CPU time ", 1)[1].split(" s")[0])
            assert cpu > 0, note
    text = (output / "benchmark.md").read_text(encoding="utf-8")
    summary = text.split("## Summary", 1)[1].split("\n## ", 1)[0]
    assert "Where a peer beats the toolkit" in summary
    assert "2 points in this process" in summary and "as a fresh command" in summary and "capacity" in summary
    assert "| NLP solves | load " in text and "| sweeps as fresh processes | load " in text


def test_table_5_1_ran(table: pd.DataFrame) -> None:
    """The Table 5.1 command ran to its end (a crashed run has no time)."""
    row = table[table["section"] == "table_5_1"].iloc[0]
    assert math.isfinite(row["subject_total_s"]) and row["note"].startswith("exit code 0"), row["note"]


def test_start_up_commands_ran_and_import_only_what_they_use(table: pd.DataFrame) -> None:
    """Every start-up command, planar and 3-D, ran (a failed run has no time) and loads none
    of the libraries it does not use; their reference is the numerical stack's import."""
    for command in ("evaluate", "optimise", "evaluate_3d", "optimise_3d"):
        row = table[table["section"] == f"cold_start_{command}"].iloc[0]
        assert math.isfinite(row["subject_total_s"]) and row["note"].startswith("median of"), row["note"]
        assert "imports" not in row["note"], row["note"]
        assert row["reference"] == "import casadi, pinocchio, numpy" and math.isfinite(row["reference_total_s"])


def test_report_speedup_is_the_sweep_grid_ratio(output: Path, table: pd.DataFrame) -> None:
    """The speedup stated in the report is the 2-worker row's own ratio (not another row's)."""
    grid = table[table["section"] == "sweep_grid"].set_index("workers")
    text = (output / "benchmark.md").read_text(encoding="utf-8")
    section = text.split("### The sweep of the targets", 1)[1].split("\n## ", 1)[0]
    assert f"{grid.loc[2, 'ratio']:.2f}x" in section


def test_compiled_problem_profile_splits_the_call(table: pd.DataFrame) -> None:
    """The compiled per-problem profile names its three parts, each a positive time (a part
    counted twice would leave the rest negative)."""
    from admissible_energy.dynamics.compiler import jit_available

    if jit_available():
        pytest.skip(f"no compiled profile without a C compiler: {jit_available()}")
    parts = table[table["section"] == "profile_problem"].set_index("subject")
    assert set(parts.index) == {"solvers", "verification", "other"}
    assert (parts["subject_total_s"] > 0).all(), parts["subject_total_s"].to_dict()
