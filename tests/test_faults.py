"""Sweeps under faults: resumed with other arguments, edited tables, dead workers, a killed command.

A sweep directory holds the rows of one sweep only: a resume with another grid, problem,
platform or software is refused, and so is a table whose record is gone. Rows read back
are validated line by line. A worker killed mid-sweep costs a retry, not the sweep; a
command killed with SIGKILL leaves no process behind, and resuming it gives the rows of
an uninterrupted sweep.
"""

from __future__ import annotations

import csv
import glob
import io
import json
import re
import os
import shutil
import signal
import subprocess
import sys
import time
import uuid
from pathlib import Path

import pytest

from admissible_energy.dynamics.errors import InputError
from admissible_energy.dynamics.platform import JOINTS, default_platform_path
from admissible_energy.studies.cli.ranges import parse_range
from admissible_energy.studies.sweep import SweepSpec, run_sweep
from admissible_energy.studies.sweep_table import row_key

STARTS = 1
SPEC_ARGS = dict(angles_deg=(30.0, 40.0), upper_links_m=(0.1,), lower_links_m=(0.1,), objectives=("max", "min"),
                 indicator="Ta", n_starts=STARTS)


@pytest.fixture(scope="module")
def platform_file(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("platform") / "platform.toml"
    shutil.copy(default_platform_path(), path)
    return path


@pytest.fixture(scope="module")
def spec(platform_file: Path) -> SweepSpec:
    return SweepSpec(**SPEC_ARGS, platform_path=str(platform_file))


@pytest.fixture(scope="module")
def finished(spec: SweepSpec, tmp_path_factory) -> Path:
    """A finished serial sweep of ``spec``; copy it before changing it."""
    out = tmp_path_factory.mktemp("finished")
    run_sweep(spec, out, backend="serial", progress=False, plots=False)
    return out


@pytest.fixture
def copy_of(finished: Path, tmp_path: Path) -> Path:
    out = tmp_path / "sweep"
    shutil.copytree(finished, out)
    return out


def rows_of(out: Path) -> dict:
    text = (out / "sweep.csv").read_text(encoding="utf-8")
    return {row_key(r): r for r in csv.DictReader(io.StringIO(text))}


def results(rows: dict) -> dict:
    """The computed part of each row (no timings, worker or time of day)."""
    keep = ("status", *JOINTS, "value_J", "Ta", "active_contacts", "binding_constraints")
    return {key: tuple(row[c] for c in keep) for key, row in rows.items()}


def resume(spec: SweepSpec, out: Path, **changes):
    import dataclasses

    return run_sweep(dataclasses.replace(spec, **changes), out, backend="serial", progress=False, plots=False)


# --- resumed with other arguments ------------------------------------------------------------------------


@pytest.mark.parametrize(("changes", "message"), [
    ({"angles_deg": (30.0, 35.0)}, "--angles 30,40, not 30,35"),
    ({"objectives": ("max",)}, "--objective max,min, not max"),
    ({"indicator": "Ta_com"}, "--indicator Ta, not Ta_com"),
    ({"n_starts": 2}, "--starts 1, not 2"),
    ({"upper_links_m": (0.09,)}, "--upper-link 0.1, not 0.09"),
])
def test_resume_with_other_arguments_is_refused(spec: SweepSpec, copy_of: Path, changes: dict, message: str) -> None:
    before = (copy_of / "sweep.csv").read_bytes()
    with pytest.raises(InputError, match="holds a sweep with") as info:
        resume(spec, copy_of, **changes)
    assert message in str(info.value)
    assert (copy_of / "sweep.csv").read_bytes() == before


def test_resume_with_another_platform_is_refused(spec: SweepSpec, copy_of: Path, tmp_path: Path) -> None:
    other = tmp_path / "other.toml"
    other.write_text(Path(spec.platform_path).read_text() + "\n# edited\n")
    with pytest.raises(InputError, match="of another platform description"):
        resume(spec, copy_of, platform_path=str(other))


def test_resume_on_other_software_is_refused(spec: SweepSpec, copy_of: Path) -> None:
    record = json.loads((copy_of / "sweep.json").read_text())
    record["versions"]["casadi (IPOPT, DAQP)"] = "0.0.1"
    (copy_of / "sweep.json").write_text(json.dumps(record))
    with pytest.raises(InputError, match=r"computed with casadi \(IPOPT, DAQP\) 0.0.1"):
        resume(spec, copy_of)


def test_resume_on_another_version_of_the_toolkit_is_refused(spec: SweepSpec, copy_of: Path) -> None:
    """A sweep begun before a commit changed the code (its record holds the earlier version)
    is not resumed by the changed code; the message names both versions."""
    from admissible_energy import __version__

    record = json.loads((copy_of / "sweep.json").read_text())
    earlier = "0.2.0+c0123456789ab"
    record["versions"]["admissible-energy"] = earlier
    (copy_of / "sweep.json").write_text(json.dumps(record))
    before = (copy_of / "sweep.csv").read_bytes()
    with pytest.raises(InputError, match=re.escape(f"computed with admissible-energy {earlier}, not admissible-energy "
                                                   f"{__version__}")):
        resume(spec, copy_of)
    assert (copy_of / "sweep.csv").read_bytes() == before
    del record["versions"]["admissible-energy"]
    record["versions"] = {"admissible": "0.1.0", **record["versions"]}
    (copy_of / "sweep.json").write_text(json.dumps(record))
    with pytest.raises(InputError, match=re.escape(f"computed with admissible 0.1.0, not admissible-energy {__version__}")):
        resume(spec, copy_of)


@pytest.mark.parametrize("record", [None, "[]", "{}", "not json", '{"format": 1, "starts": 1}'])
def test_a_table_without_its_record_is_refused(spec: SweepSpec, copy_of: Path, record: str | None) -> None:
    path = copy_of / "sweep.json"
    if record is None:
        path.unlink()
    else:
        path.write_text(record)
    with pytest.raises(InputError, match="sweep.json beside it|not a sweep record"):
        resume(spec, copy_of)
    assert not path.exists() or path.read_text() == record, "the record must not be re-created"


def test_an_unchanged_resume_runs_nothing(spec: SweepSpec, copy_of: Path) -> None:
    summary = resume(spec, copy_of)
    assert (summary.resumed, summary.ran, summary.retried, summary.repaired) == (4, 0, 0, 0)


# --- edited and corrupted rows ---------------------------------------------------------------------------


def _edit_line(out: Path, number: int, edit) -> None:
    path = out / "sweep.csv"
    lines = path.read_bytes().split(b"\n")
    lines[number - 1] = edit(lines[number - 1])
    path.write_bytes(b"\n".join(lines))


def _cell_edit(column: str, value: str):
    def edit(line: bytes) -> bytes:
        header = SWEEP_COLUMNS
        cells = next(csv.reader([line.decode()]))
        cells[header.index(column)] = value
        buf = io.StringIO()
        csv.writer(buf, lineterminator="").writerow(cells)
        return buf.getvalue().encode()
    return edit


from admissible_energy.studies.sweep_table import COLUMNS as SWEEP_COLUMNS  # noqa: E402

BAD_ROWS = [
    ("value not a number", _cell_edit("value_J", "abc"), "line 3 has value_J 'abc', not a number"),
    ("optimal without values", _cell_edit("RE", ""), "line 3 has RE '', not a number"),
    ("unknown status", _cell_edit("status", "great"), "line 3 has status 'great'"),
    ("failed without a reason", lambda line: _cell_edit("error", "")(_cell_edit("status", "failed")(line)),
     "line 3 has status 'failed' but no error message"),
    ("task outside the grid", _cell_edit("angle_deg", "35.0"), "line 3 holds a task that is not part of this run's grid"),
    ("not UTF-8", lambda line: line[:10] + b"\xff\xfe" + line[12:], "line 3 is not UTF-8 text"),
    ("a 200 kB cell", _cell_edit("error", "x" * 200_000), "more than the 20000 a row can hold"),
    ("too few fields", lambda line: line.rsplit(b",", 3)[0], "line 3 has 25 fields, expected 28"),
    ("infinite joint angle", _cell_edit("RS", "inf"), "line 3 has RS 'inf', not a finite number"),
    ("a value changed", _cell_edit("value_J", "9.5"), "line 3 does not match its row_sha256 (a value was changed"),
    ("a status changed", _cell_edit("solver_status", "Maximum_Iterations_Exceeded"), "line 3 does not match its"),
]


@pytest.mark.parametrize(("edit", "message"), [b[1:] for b in BAD_ROWS], ids=[b[0] for b in BAD_ROWS])
def test_a_bad_row_is_named_and_repair_reruns_it(spec: SweepSpec, copy_of: Path, finished: Path, edit,
                                                 message: str) -> None:
    _edit_line(copy_of, 3, edit)
    with pytest.raises(InputError) as info:
        resume(spec, copy_of)
    text = str(info.value)
    assert message in text and "--repair" in text and "\n" not in text and len(text) < 400
    summary = run_sweep(spec, copy_of, backend="serial", progress=False, plots=False, repair=True)
    assert (summary.repaired, summary.ran, summary.resumed) == (1, 1, 3)
    assert results(rows_of(copy_of)) == results(rows_of(finished))


def test_a_repeated_task_is_named(spec: SweepSpec, copy_of: Path, finished: Path) -> None:
    path = copy_of / "sweep.csv"
    lines = path.read_bytes().splitlines(keepends=True)
    path.write_bytes(b"".join(lines + [lines[2]]))
    with pytest.raises(InputError, match="line 6 repeats the task of line 3"):
        resume(spec, copy_of)
    summary = run_sweep(spec, copy_of, backend="serial", progress=False, plots=False, repair=True)
    assert (summary.repaired, summary.ran) == (1, 0)
    assert results(rows_of(copy_of)) == results(rows_of(finished))


def test_sweep_command_reports_a_bad_row_in_one_line(spec: SweepSpec, copy_of: Path, run_cli) -> None:
    _edit_line(copy_of, 2, _cell_edit("value_J", "abc"))
    argv = ["sweep", "--angles", "30:40:2", "--upper-link", "0.1", "--lower-link", "0.1", "--objective", "both",
            "--starts", str(STARTS), "--backend", "serial", "--platform", spec.platform_path, "--no-plots",
            "--output", str(copy_of)]
    run = run_cli(argv)
    assert run.code == 2 and run.err.count("\n") == 1 and "line 2 has value_J 'abc'" in run.err
    repaired = run_cli([*argv, "--repair"])
    assert repaired.code == 0 and "1 bad rows dropped and run again" in repaired.out


# --- dead workers and a killed command -------------------------------------------------------------------

#: 14 lines of 9 points: enough that the sweep is still running when it is killed, as it
#: writes a line's rows at once.
GRID = ["--angles", "20:60:9", "--upper-link", "0.07:0.1:7", "--lower-link", "0.1", "--objective", "both"]


def _marked(mark: str) -> list[int]:
    """Pids of the processes whose environment carries ``mark``."""
    found = []
    for folder in glob.glob("/proc/[0-9]*"):
        try:
            with open(f"{folder}/environ", "rb") as handle:
                if mark.encode() in handle.read():
                    found.append(int(folder[6:]))
        except OSError:
            continue
    return found


def _parent(pid: int) -> int:
    with open(f"/proc/{pid}/stat", "rb") as handle:
        return int(handle.read().rsplit(b")", 1)[1].split()[1])


def _rows_written(out: Path) -> int:
    table = out / "sweep.csv"
    return table.read_bytes().count(b"\n") - 1 if table.exists() else 0


def _wait(condition, timeout: float = 90.0) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if condition():
            return True
        time.sleep(0.05)
    return False


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_killed_worker_and_killed_command(platform_file: Path, tmp_path: Path) -> None:
    """Kill a pool worker (the sweep goes on), then the command itself with SIGKILL: no
    process of it remains, and the resumed sweep equals an uninterrupted one row for row."""
    mark = f"admissible-fault-{uuid.uuid4().hex}"
    out = tmp_path / "killed"
    argv = [sys.executable, "-m", "admissible_energy.studies.cli", "sweep", *GRID, "--starts", "2", "--backend", "processes",
            "--workers", "2", "--platform", str(platform_file), "--no-plots", "--output", str(out)]
    proc = subprocess.Popen(argv, env={**os.environ, "ADMISSIBLE_FAULT_MARK": mark},
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        assert _wait(lambda: _rows_written(out) >= 2), "the sweep wrote no rows"
        workers = [pid for pid in _marked(mark) if pid != proc.pid and _parent(pid) != proc.pid]
        assert workers, "no pool worker found"
        os.kill(workers[0], signal.SIGKILL)
        written = _rows_written(out)
        assert _wait(lambda: _rows_written(out) >= written + 3 or proc.poll() is not None)
        assert proc.poll() is None, "the sweep ended instead of going on after losing a worker"
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert _wait(lambda: not _marked(mark), timeout=15.0), f"processes left behind: {_marked(mark)}"
    done = _rows_written(out)
    assert 0 < done < 126
    uninterrupted = tmp_path / "uninterrupted"
    spec = SweepSpec(tuple(parse_range("20:60:9", "angles")), tuple(parse_range("0.07:0.1:7", "upper")), (0.1,),
                     ("max", "min"), "Ta", 2, str(platform_file))
    summary = run_sweep(spec, out, backend="serial", progress=False, plots=False)
    assert summary.resumed == done
    run_sweep(spec, uninterrupted, backend="serial", progress=False, plots=False)
    assert results(rows_of(out)) == results(rows_of(uninterrupted))


def test_a_worker_killed_twice_is_retried_and_counted(spec: SweepSpec, tmp_path: Path) -> None:
    """The pool replaces a dead worker and resubmits its tasks; the summary counts them."""
    from admissible_energy.studies.infra import backends

    stats = backends.RunStats()
    killed = tmp_path / "killed"
    tasks = [(str(killed), i) for i in range(6)]
    results_ = dict(backends.run_unordered(_die_once, tasks, "processes", 2, stats=stats))
    assert sorted(results_.values()) == list(range(6))
    assert stats.pool_restarts == 1 and stats.retried >= 1


class _PoolThatBreaksOnSubmit:
    """Runs tasks at once; refuses every submission after the first ``limit`` (as a pool
    whose worker died, before the death shows in a future)."""

    def __init__(self, limit: int) -> None:
        self.limit, self.submitted = limit, 0

    def submit(self, fn, task):
        import concurrent.futures
        from concurrent.futures.process import BrokenProcessPool

        if self.submitted >= self.limit:
            raise BrokenProcessPool("a child process terminated abruptly")
        self.submitted += 1
        future = concurrent.futures.Future()
        future.set_result(fn(task))
        return future


def test_a_task_refused_by_a_broken_pool_is_submitted_again() -> None:
    """Every task is either finished or handed back for the next pool, never dropped."""
    from admissible_energy.studies.infra import backends

    later = iter(range(2, 6))  # the tasks not yet taken, left for the next pool
    drain = backends._drain(_PoolThatBreaksOnSubmit(2), lambda t: t, [0, 1], later, 2)
    finished = []
    with pytest.raises(backends._PoolBroke) as broke:
        for task, result in drain:
            finished.append(result)
    assert sorted(finished + broke.value.unfinished + list(later)) == list(range(6))
    assert sorted(finished) == [0, 1], "the two accepted tasks must finish"


def _die_once(task: tuple[str, int]) -> int:
    """Task of the test above: the first call of task 3 kills its own worker."""
    marker, index = task
    if index == 3 and not os.path.exists(marker):
        Path(marker).write_text("killed")
        os.kill(os.getpid(), signal.SIGKILL)
    return index


def test_a_task_that_always_kills_its_worker_ends_the_run(tmp_path: Path) -> None:
    from admissible_energy.studies.infra import backends

    with pytest.raises(backends.WorkerLostError, match="died 4 times"):
        list(backends.run_unordered(_always_die, [1, 2], "processes", 1))


def _always_die(task: int) -> int:
    os.kill(os.getpid(), signal.SIGKILL)
    return task


def test_a_table_written_before_rows_had_digests_is_resumed_in_its_format(tmp_path: Path) -> None:
    """A table whose header has no digest column (written before the rows carried one)
    is read without that check, and the rows added to it keep its format."""
    from admissible_energy.studies.infra.results_table import DIGEST_COLUMN, ResultsTable, TableSchema, format_line

    schema = TableSchema(("task", "value_J"), lambda row: row["task"])
    path = tmp_path / "table.csv"
    path.write_bytes(b"task,value_J\n" + format_line(schema, {"task": "a", "value_J": 1.5}, digest=False))
    with ResultsTable(path, schema) as table:
        assert table.rows == {"a": {"task": "a", "value_J": "1.5"}}
        table.append({"task": "b", "value_J": 2.5})
    assert path.read_text() == "task,value_J\na,1.5\nb,2.5\n"
    fresh = tmp_path / "fresh.csv"
    with ResultsTable(fresh, schema) as table:
        table.append({"task": "a", "value_J": 1.5})
    assert fresh.read_text().splitlines()[0] == f"task,value_J,{DIGEST_COLUMN}"
    with ResultsTable(fresh, schema) as table:
        assert table.rows == {"a": {"task": "a", "value_J": "1.5"}}


# --- the driven-climb campaign's cache --------------------------------------------------------------------


def _cache_row(case: str, angle: float, friction: float, protocol: str, height: float) -> dict[str, object]:
    from admissible_energy.studies.validation.driven_climbs import COLUMNS

    return {**dict.fromkeys(COLUMNS, ""), "case": case, "RE_deg": 45.0, "RS_deg": 45.0, "FS_deg": -45.0,
            "FE_deg": -45.0, "angle_deg": angle, "friction": friction, "protocol": protocol, "status": "ok",
            "height_gain_m": height}


def test_a_climb_study_reads_only_the_campaign_asked_for(tmp_path: Path) -> None:
    """A cache holding the climbs of a larger campaign (or of another held-out set) run
    before into the folder gives the study of the smaller one only its own climbs."""
    from admissible_energy.studies.validation.driven_climbs import COLUMNS, Climb, read_campaign

    path = tmp_path / "climbs.csv"
    with path.open("w", newline="") as fh:
        writer = csv.DictWriter(fh, COLUMNS)
        writer.writeheader()
        for case, height in (("h000", 0.1), ("h001", 0.2), ("h000", 0.3)):
            writer.writerow(_cache_row(case, 25.0, 0.6, "thesis", height))
    asked = [Climb("h000", (45.0, 45.0, -45.0, -45.0), 25.0, 0.6, "thesis")]
    df = read_campaign(path, asked)
    assert list(df["case"]) == ["h000"]
    assert list(df["height_gain_m"]) == [0.1]  # the first row of a climb, once


def test_a_half_written_climb_is_simulated_again(tmp_path: Path) -> None:
    """A campaign killed outright mid-row leaves a partial last row: it is cut off (not read
    as a finished climb with truncated numbers), and the rows before it are kept."""
    from admissible_energy.studies.validation.driven_climbs import COLUMNS, cached_keys, drop_partial_row

    path = tmp_path / "climbs.csv"
    with path.open("w", newline="") as fh:
        writer = csv.DictWriter(fh, COLUMNS)
        writer.writeheader()
        writer.writerow(_cache_row("h000", 25.0, 0.6, "thesis", 0.1))
        writer.writerow(_cache_row("h001", 25.0, 0.6, "thesis", 0.123456789))
    whole = path.read_bytes()
    path.write_bytes(whole[:-12])
    assert ("h001", 25.0, 0.6, "thesis") in cached_keys(path)  # read as finished before the cut
    drop_partial_row(path)
    assert cached_keys(path) == {("h000", 25.0, 0.6, "thesis")}
    assert path.read_bytes().endswith(b"\n") and whole.startswith(path.read_bytes())
    drop_partial_row(path)  # a whole file is left as it is
    assert cached_keys(path) == {("h000", 25.0, 0.6, "thesis")}


class _Simulated(Exception):
    """Raised by a stand-in simulation: the cached climb was not used."""


@pytest.mark.parametrize("summary", ["{not json", "[1, 2]", "{version}", b"\xff\xfe"])
def test_an_unreadable_cached_like_for_like_climb_is_simulated_again(tmp_path: Path, monkeypatch, summary) -> None:
    """A cached climb of ``validate --like-for-like`` whose summary or signals cannot be
    read is simulated again (it raised a traceback)."""
    import admissible_energy.dynamics.simulation.climb as climb
    from admissible_energy import __version__
    from admissible_energy.studies.validation.like_for_like import simulate_case

    def stand_in(*args, **kwargs):
        raise _Simulated

    monkeypatch.setattr(climb, "simulate_climb", stand_in)
    if summary == "{version}":  # a readable summary of this version, its signals garbage
        summary = json.dumps({"version": __version__})
    stem = tmp_path / "thesis_max_25"
    if isinstance(summary, bytes):
        stem.with_suffix(".json").write_bytes(summary)
    else:
        stem.with_suffix(".json").write_text(summary, encoding="utf-8")
    stem.with_suffix(".npz").write_bytes(b"PK\x03\x04 not a zip archive")
    with pytest.raises(_Simulated):
        simulate_case("thesis_max", 25.0, tmp_path)


@pytest.mark.parametrize(("content", "message"), [
    (None, "line 3 is not a climb of the campaign (case 'h001', angle_deg 'abc'"),
    (b"a,b\n1,2\n", "is not a cache of validate-climb: its columns are a, b"),
    (b"\xff\xfe\n", "is not a cache of validate-climb: it is not UTF-8 text"),
], ids=["bad key", "other columns", "not text"])
def test_a_climb_cache_that_does_not_read_back_is_named(tmp_path: Path, content: bytes | None, message: str) -> None:
    """A ``validate-climb`` cache whose rows or columns do not read back is refused in one
    line naming the file (and the line), not a traceback."""
    from admissible_energy.studies.validation.driven_climbs import COLUMNS, cached_keys

    path = tmp_path / "climbs.csv"
    if content is None:
        with path.open("w", newline="") as fh:
            writer = csv.DictWriter(fh, COLUMNS)
            writer.writeheader()
            writer.writerow(_cache_row("h000", 25.0, 0.6, "thesis", 0.1))
            writer.writerow(_cache_row("h001", "abc", 0.6, "thesis", 0.1))
    else:
        path.write_bytes(content)
    with pytest.raises(InputError) as info:
        cached_keys(path)
    assert message in str(info.value) and "\n" not in str(info.value)


def test_the_climb_report_goes_one_folder_up_from_dot(tmp_path: Path, monkeypatch, run_cli) -> None:
    """``validate-climb --output .`` writes its report in the parent folder, as for any
    folder named (the parent of ``.`` was ``.`` itself: the report landed beside the climbs)."""
    import admissible_energy.studies.validation.driven_climbs as climbs
    import admissible_energy.studies.validation.driven_indicator as indicator

    studied = []
    monkeypatch.setattr(climbs, "run_campaign", lambda out, n, workers, first=0: [])
    monkeypatch.setattr(climbs, "read_campaign", lambda path, campaign: None)
    monkeypatch.setattr(indicator, "run_study", lambda out, df, held: studied.append(out))
    (tmp_path / "d").mkdir()
    monkeypatch.chdir(tmp_path / "d")
    run = run_cli(["validate-climb", "--configurations", "1", "--held-out", "0", "--output", "."])
    assert run.code == 0, run.err
    assert studied == [tmp_path / "d"]
    assert f"report {tmp_path / 'driven_indicator.md'}" in run.out


def test_a_climb_campaign_starts_no_more_processes_than_it_needs(tmp_path: Path, monkeypatch) -> None:
    """``validate-climb --workers 256`` forks no more processes than there are chunks of
    climbs left (a fork start spawns them all at once), and a finished campaign none."""
    import admissible_energy.studies.validation.driven_climbs as climbs
    from admissible_energy.dynamics.platform import load_platform

    pools = []

    class Pool:
        def __init__(self, max_workers: int) -> None:
            pools.append(max_workers)

        def __enter__(self):
            return self

        def __exit__(self, *exc) -> None:
            return None

        def map(self, fn, todo, chunksize):
            return [_cache_row(c.case, c.angle_deg, c.friction, c.protocol, 0.1) for c in todo]

    monkeypatch.setattr(climbs, "ProcessPoolExecutor", Pool)
    campaign = climbs.campaign(load_platform(), 1)
    path = tmp_path / "climbs.csv"
    with path.open("w", newline="") as fh:  # all but 5 climbs done
        writer = csv.DictWriter(fh, climbs.COLUMNS)
        writer.writeheader()
        for c in campaign[:-5]:
            writer.writerow(_cache_row(c.case, c.angle_deg, c.friction, c.protocol, 0.1))
    climbs.run_campaign(tmp_path, 1, workers=256)
    assert pools == [2]  # 5 climbs in chunks of 4
    assert len(climbs.cached_keys(path)) == len(campaign)
    climbs.run_campaign(tmp_path, 1, workers=256)
    assert pools == [2]


def test_the_optimised_climbs_cache_is_written_whole(tmp_path: Path, monkeypatch) -> None:
    """``optimised.csv`` is read back as it is by the next ``validate-climb``: interrupted
    while written, it must be the old file or the whole new one, never half of it."""
    import math as _math
    from types import SimpleNamespace

    import pandas as pd

    import admissible_energy.optim.solve as solve
    import admissible_energy.studies.validation.driven_climbs as climbs
    from admissible_energy.studies.validation.driven_indicator import optimised_climbs

    monkeypatch.setattr(solve, "optimise", lambda *a, **k: SimpleNamespace(q_rad=[_math.radians(45)] * 4, value_J=1.0))
    monkeypatch.setattr(climbs, "simulate", lambda c: _cache_row(c.case, c.angle_deg, c.friction, c.protocol, 0.1))
    original = pd.DataFrame.to_csv

    def interrupted(self, path_or_buf=None, *args, **kwargs):
        if path_or_buf is None:
            return original(self, None, *args, **kwargs)
        with open(path_or_buf, "w") as fh:  # half the table, then the interrupt
            fh.write(original(self, None, *args, **kwargs)[:100])
        raise RuntimeError("interrupted while writing")

    monkeypatch.setattr(pd.DataFrame, "to_csv", interrupted)
    df = optimised_climbs(tmp_path)
    again = pd.read_csv(tmp_path / "optimised.csv")
    assert len(again) == len(df) == 2 * 3 * 2 * 3 * 2  # margins x angles x indicators x frictions x protocols
