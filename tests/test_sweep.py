"""Design sweeps: range parsing, backends agreeing, resuming after an interruption, failures recorded.

Every sweep runs on a copy of the built-in platform in a temporary file (a recalibration
of the built-in description during the run cannot mix two platforms), on a tiny grid
with few starts. Rows are compared between runs, never with hard-coded values.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from admissible_energy.dynamics.errors import InputError
from admissible_energy.dynamics.platform import JOINTS, default_platform_path
from admissible_energy.studies.infra.backends import THREAD_VARIABLES, run_unordered
from admissible_energy.studies.cli import main
from admissible_energy.studies.cli.ranges import parse_range
from admissible_energy.studies.sweep import SweepSpec, run_sweep
from admissible_energy.studies.sweep_table import SweepTable, row_key

STARTS = 2
ANGLES = (30.0, 40.0)
UPPER = (0.08, 0.1)
LOWER = (0.1,)


@pytest.fixture(scope="module")
def platform_file(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("platform") / "platform.toml"
    shutil.copy(default_platform_path(), path)
    return path


@pytest.fixture(scope="module")
def spec(platform_file) -> SweepSpec:
    return SweepSpec(ANGLES, UPPER, LOWER, ("max", "min"), "Ta", STARTS, str(platform_file))


@pytest.fixture(scope="module")
def reference(spec, tmp_path_factory) -> dict:
    """Rows of an uninterrupted serial sweep."""
    out = tmp_path_factory.mktemp("serial")
    run_sweep(spec, out, backend="serial", progress=False, plots=False)
    return table_rows(out)


def table_rows(out: Path) -> dict:
    """Rows of ``out/sweep.csv`` by task key; fails on a partial line or a repeated task."""
    text = (out / "sweep.csv").read_text(encoding="utf-8")
    assert text.endswith("\n")
    rows = list(csv.DictReader(io.StringIO(text)))
    keyed = {row_key(r): r for r in rows}
    assert len(keyed) == len(rows), "a task is in the table twice"
    return keyed


def assert_same_rows(got: dict, expected: dict) -> None:
    assert got.keys() == expected.keys()
    for key, row in expected.items():
        other = got[key]
        assert other["status"] == row["status"], key
        if row["status"] == "optimal":
            for joint in JOINTS:
                assert abs(float(other[joint]) - float(row[joint])) <= 1e-6, (key, joint)
            assert abs(float(other["value_J"]) - float(row["value_J"])) <= 1e-8, key


# --- ranges -------------------------------------------------------------------------------------------


def test_parse_range_is_an_inclusive_linspace():
    assert parse_range("20:40:5", "--angles") == (20.0, 25.0, 30.0, 35.0, 40.0)
    assert parse_range(" 0.06 : 0.14 : 5 ", "--upper-link") == pytest.approx((0.06, 0.08, 0.10, 0.12, 0.14))
    assert parse_range("0.1", "--lower-link") == (0.1,)
    assert parse_range("30:30:1", "--angles") == (30.0,)


@pytest.mark.parametrize("text", ["", "20:40", "20:40:0", "20:40:-2", "40:20:3", "a:40:3", "20:40:x", "20:40:2.5",
                                  "nan", "inf:90:2", "20:20:3", "20:40:1", "1:2:3:4"])
def test_parse_range_rejects_malformed_ranges(text):
    with pytest.raises(InputError, match="--angles"):
        parse_range(text, "--angles")


@pytest.mark.parametrize("argv, option", [
    (["--angles", "0:40:3"], "--angles"),
    (["--angles", "20:90:3"], "--angles"),
    (["--angles", "20:40"], "--angles"),
    (["--angles", "30", "--upper-link", "0:0.1:2"], "--upper-link"),
    (["--angles", "30", "--lower-link=-0.1"], "--lower-link"),
    (["--angles", "30", "--upper-link", "0.14:0.06:5"], "--upper-link"),
    (["--angles", "30", "--starts", "0"], "--starts"),
    (["--angles", "30", "--workers", "0"], "--workers"),
    (["--angles", "30", "--scheduler", "tcp://127.0.0.1:1"], "--scheduler"),
])
def test_sweep_command_rejects_bad_input_in_one_line(argv, option, tmp_path, capsys):
    assert main(["sweep", *argv, "--output", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and option in err
    assert not (tmp_path / "out").exists()


# --- backends -----------------------------------------------------------------------------------------


def test_reference_sweep_has_one_verified_row_per_task(reference):
    assert len(reference) == len(ANGLES) * len(UPPER) * len(LOWER) * 2
    assert all(r["status"] == "optimal" and float(r["max_violation"]) <= 1e-6 for r in reference.values())


def test_warm_started_lines_find_the_optima_of_independent_multistarts(spec, reference):
    """Each point after the first of a line starts from its neighbour's optimum: the values
    must be those of an independent 8-start solve of the point."""
    from admissible_energy.studies.sweep import run_task

    for task in spec.tasks(spec.platform_toml()):
        cold = run_task(dataclasses.replace(task, n_starts=8))
        warm = reference[task.key()]
        assert warm["status"] == cold["status"] == "optimal"
        assert abs(float(warm["value_J"]) - cold["value_J"]) <= 1e-6, (task.angle_deg, task.objective)


def test_process_pool_gives_the_serial_rows(spec, reference, tmp_path):
    run_sweep(spec, tmp_path, backend="processes", workers=2, progress=False, plots=False)
    rows = table_rows(tmp_path)
    assert_same_rows(rows, reference)
    assert len({r["worker"] for r in rows.values()}) == 2


def test_process_workers_have_single_threaded_numerics_and_the_parent_keeps_its_environment():
    before = dict(os.environ)
    seen = dict(run_unordered(os.getenv, THREAD_VARIABLES, backend="processes", workers=2))
    assert seen == {name: before.get(name, "1") for name in THREAD_VARIABLES}
    assert dict(os.environ) == before


def test_dask_local_cluster_gives_the_serial_rows(spec, reference, tmp_path):
    run_sweep(spec, tmp_path, backend="dask", workers=2, dask_processes=False, progress=False, plots=False)
    assert_same_rows(table_rows(tmp_path), reference)


# --- resuming -----------------------------------------------------------------------------------------


def test_resume_after_a_partial_last_line(spec, reference, tmp_path):
    """A table cut after some rows and in the middle of the next resumes to the full sweep."""
    run_sweep(spec, tmp_path, backend="serial", progress=False, plots=False)
    table = tmp_path / "sweep.csv"
    lines = table.read_bytes().splitlines(keepends=True)
    done = 3
    table.write_bytes(b"".join(lines[: 1 + done]) + lines[1 + done][:40])
    summary = run_sweep(spec, tmp_path, backend="serial", progress=False, plots=False)
    assert (summary.resumed, summary.ran) == (done, len(reference) - done)
    assert_same_rows(table_rows(tmp_path), reference)
    again = run_sweep(spec, tmp_path, backend="serial", progress=False, plots=False)
    assert (again.resumed, again.ran) == (len(reference), 0)
    assert_same_rows(table_rows(tmp_path), reference)


def test_resume_after_killing_the_command(spec, tmp_path):
    """Killed after its first line (the table gets a line's rows at once; 12 lines leave
    time to kill it), the resumed sweep equals an uninterrupted one row for row."""
    from admissible_energy.studies.cli.ranges import parse_range

    grid = ("30:40:3", "0.08:0.1:6")
    big = dataclasses.replace(spec, angles_deg=parse_range(grid[0], "angles"),
                              upper_links_m=parse_range(grid[1], "upper"))
    reference = table_rows(run_sweep(big, tmp_path / "reference", backend="serial", progress=False,
                                     plots=False).table.parent)
    tmp_path = tmp_path / "killed"
    argv = [sys.executable, "-m", "admissible_energy.studies.cli", "sweep", "--angles", grid[0], "--upper-link", grid[1],
            "--lower-link", "0.1", "--objective", "both", "--starts", str(STARTS), "--backend", "serial",
            "--platform", spec.platform_path, "--no-plots", "--output", str(tmp_path)]
    proc = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    table = tmp_path / "sweep.csv"
    deadline = time.monotonic() + 60.0
    while time.monotonic() < deadline and proc.poll() is None:
        if table.exists() and table.read_bytes().count(b"\n") >= 2:
            break
        time.sleep(0.01)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert proc.returncode == -signal.SIGKILL, "the sweep finished before it could be interrupted"
    before = table.read_bytes().count(b"\n") - 1
    assert 1 <= before < len(reference)
    summary = run_sweep(big, tmp_path, backend="serial", progress=False, plots=False)
    assert summary.resumed == before
    assert_same_rows(table_rows(tmp_path), reference)


def test_table_never_writes_a_task_twice(reference, tmp_path):
    row = next(iter(reference.values()))
    with SweepTable(tmp_path / "sweep.csv") as table:
        table.append(row)
        table.append(row)
    with SweepTable(tmp_path / "sweep.csv") as table:
        table.append(row)
    assert len(table_rows(tmp_path)) == 1


def test_rows_appended_together_are_written_once_each(reference, tmp_path, monkeypatch):
    """A line's rows go in one write and one fsync; a row given twice, or already in the
    table, is written once."""
    import os

    rows = list(reference.values())[:3]
    syncs = []
    real_fsync = os.fsync
    monkeypatch.setattr(os, "fsync", lambda fd: (syncs.append(fd), real_fsync(fd)))
    with SweepTable(tmp_path / "sweep.csv") as table:
        table.append(rows[0])
        syncs.clear()
        table.append_all([rows[0], rows[1], rows[2], rows[1]])
        assert len(syncs) == 1
        table.append_all([rows[2]])
        assert len(syncs) == 1
    assert_same_rows(table_rows(tmp_path), {row_key(r): r for r in rows})


def test_a_row_given_twice_in_one_batch_keeps_the_first(reference, tmp_path):
    row = next(iter(reference.values()))
    changed = {**row, "value_J": "123.0"}
    with SweepTable(tmp_path / "sweep.csv") as table:
        table.append_all([row, changed])
    assert table_rows(tmp_path)[row_key(row)]["value_J"] == row["value_J"]


def test_no_write_follows_a_failed_one(reference, tmp_path, monkeypatch):
    """A write that fails halfway may leave part of a line: the table refuses to write
    after it (a rerun resumes after the complete rows), instead of gluing a line to it."""
    import errno
    import os

    from admissible_energy.dynamics.errors import RunError

    rows = list(reference.values())[:3]
    with SweepTable(tmp_path / "sweep.csv") as table:
        table.append_all(rows[:1])
        real_fsync = os.fsync

        def full_disk(fd):
            raise OSError(errno.ENOSPC, "No space left on device")

        monkeypatch.setattr(os, "fsync", full_disk)
        with pytest.raises(RunError, match="No space left"):
            table.append_all(rows[1:2])
        monkeypatch.setattr(os, "fsync", real_fsync)
        with pytest.raises(RunError, match="not written to again after a failed write"):
            table.append_all(rows[2:])
    assert row_key(rows[2]) not in table_rows(tmp_path)


def test_a_second_run_on_the_same_table_is_refused(tmp_path):
    with SweepTable(tmp_path / "sweep.csv"):
        with pytest.raises(InputError, match="another run"):
            SweepTable(tmp_path / "sweep.csv").__enter__()


def test_resume_refuses_another_platform(spec, tmp_path):
    one = SweepSpec((ANGLES[0],), (UPPER[0],), LOWER, ("max",), "Ta", STARTS, spec.platform_path)
    run_sweep(one, tmp_path, backend="serial", progress=False, plots=False)
    other = tmp_path / "other.toml"
    other.write_text(Path(spec.platform_path).read_text() + "\n# edited\n")
    moved = SweepSpec(one.angles_deg, one.upper_links_m, one.lower_links_m, one.objectives, "Ta", STARTS, str(other))
    with pytest.raises(InputError, match="another platform"):
        run_sweep(moved, tmp_path, backend="serial", progress=False, plots=False)


def test_the_default_grid_search_sweep_finds_the_multistart_optima(spec, reference, tmp_path):
    import json

    from admissible_energy.optim.search import DEFAULT_SEARCH

    searched = dataclasses.replace(spec, n_starts=None)
    run_sweep(searched, tmp_path, backend="serial", progress=False, plots=False)
    rows = table_rows(tmp_path)
    assert rows.keys() == reference.keys()
    for key, row in reference.items():
        assert row["status"] == rows[key]["status"] == "optimal", key
        assert abs(float(rows[key]["value_J"]) - float(row["value_J"])) <= 1e-6, key
        # The grid search ran, not the multistart: its starts are the grid points polished.
        assert int(rows[key]["starts"]) <= DEFAULT_SEARCH.polishes < int(row["starts"]), key
    grid = json.loads((tmp_path / "sweep.json").read_text(encoding="utf-8"))["grid"]
    assert grid["starts"] is None and grid["search"].startswith("every point the grid search")


@pytest.mark.parametrize("first, then", [(None, STARTS), (STARTS, None)])
def test_resume_refuses_to_mix_the_grid_search_and_the_multistart(spec, tmp_path, first, then):
    one = SweepSpec((ANGLES[0],), (UPPER[0],), LOWER, ("max",), "Ta", first, spec.platform_path)
    run_sweep(one, tmp_path, backend="serial", progress=False, plots=False)
    before = (tmp_path / "sweep.csv").read_text(encoding="utf-8")
    other = dataclasses.replace(one, n_starts=then)
    with pytest.raises(InputError, match=r"--starts (not given \(the grid search\)|2), not "):
        run_sweep(other, tmp_path, backend="serial", progress=False, plots=False)
    assert (tmp_path / "sweep.csv").read_text(encoding="utf-8") == before


# --- failures and outputs -----------------------------------------------------------------------------


def test_failed_tasks_are_recorded_and_the_sweep_goes_on(platform_file, tmp_path, capsys):
    text = platform_file.read_text()
    impossible, n = re.subn(r"(collision_m\s*=\s*\{\s*value\s*=\s*)[-+0-9.eE]+", r"\g<1>0.5", text)
    assert n == 1
    path = tmp_path / "impossible.toml"
    path.write_text(impossible)
    out = tmp_path / "out"
    code = main(["sweep", "--angles", "30:40:2", "--upper-link", "0.1", "--lower-link", "0.1", "--starts", "1",
                 "--backend", "serial", "--platform", str(path), "--no-plots", "--output", str(out)])
    captured = capsys.readouterr()
    assert code == 1, "a sweep without a single verified optimum is a failed run"
    assert "2 without a verified optimum" in captured.out
    assert captured.err.count("\n") == 1 and "no grid point of the sweep has a verified optimum" in captured.err
    rows = table_rows(out)
    assert len(rows) == 2
    for row in rows.values():
        assert row["status"] in ("infeasible", "failed")
        assert row["value_J"] == "" and row["RE"] == "" and row["error"]


def test_figures_are_written_from_the_table(spec, reference, tmp_path):
    run_sweep(spec, tmp_path, backend="serial", progress=False, plots=False)
    summary = run_sweep(spec, tmp_path, backend="serial", progress=False)
    assert summary.ran == 0
    names = {p.name for p in summary.figures}
    assert names == {"heatmap_max_Ta.png", "heatmap_min_Ta.png", "joints_vs_angle_max_Ta.png",
                     "joints_vs_angle_min_Ta.png", "value_vs_angle_Ta.png"}
    for path in summary.figures:
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_workers_of_qp_tasks_preload_the_qp_and_planar_ones_do_not() -> None:
    """A task module that evaluates through the impact QP names its libraries for the
    forkserver; the planar sweep's does not need them."""
    import importlib

    from admissible_energy.studies.infra.backends import QP_PRELOAD

    for name in ("admissible_energy.studies.validation.tasks", "admissible_energy.studies.robot_sweep", "admissible_energy.optim.calibration.tasks"):
        assert tuple(importlib.import_module(name).WORKER_PRELOAD_EXTRA) == QP_PRELOAD, name
    # The planar sweep's workers run studies.sweep_point.run_line: the forkserver reads that module's.
    for name in ("admissible_energy.studies.sweep", "admissible_energy.studies.sweep_point"):
        assert not hasattr(importlib.import_module(name), "WORKER_PRELOAD_EXTRA"), name
