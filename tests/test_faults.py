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
        if not _wait(lambda: _rows_written(out) >= 2):
            proc.kill()
            tail = proc.communicate()[1].decode("utf-8", "replace")[-2000:]
            pytest.fail(f"the sweep wrote {_rows_written(out)} rows in 90 s; its stderr ends: {tail!r}")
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
