"""Results files under faults: interrupted writes, a full disk, closed pipes, odd destinations.

A results file is either its old version or its complete new one; temporary files of
killed runs are cleaned up by the next run; every file a study writes is recorded in the
folder's manifest with its platform and software; a failed figure never loses a table;
errors name the option, never a temporary file.
"""

from __future__ import annotations

import errno
import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Callable

import pytest

import admissible_energy.studies.infra.atomic as atomic
from admissible_energy.studies.infra import manifest
from admissible_energy.studies.infra.atomic import atomic_path, remove_stale_temporaries, write_text
from admissible_energy.studies.table_5_1 import FIGURE_FILES, TABLE_FILES

EVALUATE = ["evaluate", "--q", "45,45,-45,-45", "--angle", "25"]


def _dead_pid() -> int:
    """The pid of a process that has finished."""
    done = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    return int(done.stdout)


@pytest.fixture(scope="module")
def table_run(tmp_path_factory) -> Path:
    """``admissible table-5-1`` into a folder holding the temporary files of a killed run."""
    out = tmp_path_factory.mktemp("table")
    dead = _dead_pid()
    for name in FIGURE_FILES + TABLE_FILES:
        (out / f".{name}.{dead}.x1y2z3.tmp{Path(name).suffix}").write_bytes(b"")
    (out / f".ta_vs_angle.png.{os.getppid()}.keep.tmp.png").write_bytes(b"")  # a live process's: kept
    from admissible_energy.studies.cli import main

    assert main(["table-5-1", "--output", str(out)]) == 0
    return out


def test_killed_runs_leave_no_temporary_file_behind(table_run: Path) -> None:
    left = sorted(p.name for p in table_run.iterdir() if ".tmp" in p.name)
    assert left == [f".ta_vs_angle.png.{os.getppid()}.keep.tmp.png"]


def test_every_file_is_in_the_manifest_with_its_platform(table_run: Path) -> None:
    entries = manifest.read(table_run)
    assert set(entries) == set(TABLE_FILES + FIGURE_FILES)
    platforms = {json.dumps(e["platform"], sort_keys=True) for e in entries.values()}
    assert len(platforms) == 1
    assert all(e["command"] == "admissible table-5-1" and e["versions"]["admissible-energy"] for e in entries.values())
    assert manifest.stale(table_run) == []
    (table_run / "table_5_1.csv").write_text("edited\n")
    assert manifest.stale(table_run) == ["table_5_1.csv"]


def test_a_second_run_writes_the_same_files(table_run: Path, tmp_path: Path) -> None:
    """No timings or dates in the reports: the main job leaves a checkout clean."""
    from admissible_energy.studies.cli import main

    assert main(["table-5-1", "--output", str(tmp_path)]) == 0
    for name in ("table_5_1.md", "manifest.json"):
        if name == "manifest.json":
            ours = {k: v for k, v in manifest.read(tmp_path).items() if k != "table_5_1.csv"}
            theirs = {k: v for k, v in manifest.read(table_run).items() if k != "table_5_1.csv"}
            assert ours == theirs
        else:
            assert (tmp_path / name).read_bytes() == (table_run / name).read_bytes()
    assert "time" not in (tmp_path / "table_5_1.md").read_text().lower().split("## optimiser")[1].split("\n")[2]


def test_a_figure_that_fails_keeps_the_tables(monkeypatch: pytest.MonkeyPatch, run_cli: Callable,
                                              tmp_path: Path) -> None:
    from matplotlib.figure import Figure

    def fail(*args, **kwargs):
        raise RuntimeError("no font")

    monkeypatch.setattr(Figure, "savefig", fail)
    run = run_cli(["table-5-1", "--output", str(tmp_path)])
    assert run.code == 1 and run.err.count("\n") == 1
    assert "configurations.png' could not be drawn: RuntimeError: no font" in run.err
    assert {p.name for p in tmp_path.iterdir() if not p.name.startswith(".")} == {*TABLE_FILES, "manifest.json"}
    assert set(manifest.read(tmp_path)) == set(TABLE_FILES)


def test_an_unknown_matplotlib_backend_in_the_environment_does_not_stop_the_figures(tmp_path: Path) -> None:
    env = {**os.environ, "MPLBACKEND": "no-such-backend"}
    done = subprocess.run([sys.executable, "-m", "admissible_energy.studies.cli", "table-5-1", "--output", str(tmp_path)],
                          capture_output=True, text=True, env=env, timeout=120)
    assert done.returncode == 0, done.stderr
    assert "Traceback" not in done.stderr
    for name in TABLE_FILES + FIGURE_FILES:
        assert (tmp_path / name).stat().st_size > 0


# --- atomic writes --------------------------------------------------------------------------------------


def test_writes_sync_the_file_and_the_folder_around_the_rename(monkeypatch: pytest.MonkeyPatch,
                                                               tmp_path: Path) -> None:
    events: list[str] = []
    real_fsync, real_replace = os.fsync, os.replace

    def fsync(fd: int) -> None:
        path = os.readlink(f"/proc/self/fd/{fd}")
        events.append("folder" if os.path.isdir(path) else "file")
        real_fsync(fd)

    def replace(src, dst) -> None:
        events.append("rename")
        real_replace(src, dst)

    monkeypatch.setattr(os, "fsync", fsync)
    monkeypatch.setattr(os, "replace", replace)
    write_text(tmp_path / "report.md", "x")
    assert events == ["file", "folder", "rename", "folder"]


def test_a_full_disk_is_a_runtime_error_naming_the_option(monkeypatch: pytest.MonkeyPatch, run_cli: Callable,
                                                          tmp_path: Path) -> None:
    target = tmp_path / "published.md"
    target.write_text("previous\n")

    def full(self, *args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(Path, "write_text", full)
    run = run_cli(["check-published", "--output", str(target)])
    assert run.code == 1 and run.err.count("\n") == 1
    assert f"--output '{target}' could not be written: No space left on device" in run.err
    assert ".tmp" not in run.err
    monkeypatch.undo()
    assert target.read_text() == "previous\n"
    assert [p.name for p in tmp_path.iterdir()] == ["published.md"]


def test_an_unwritable_output_names_the_option(run_cli: Callable) -> None:
    run = run_cli(["check-published", "--output", "/proc/no-such-folder/x.md"])
    assert run.code == 2 and run.err.count("\n") == 1
    assert run.err.startswith("admissible: error: --output '/proc/no-such-folder") and ".tmp" not in run.err


def test_a_folder_as_the_calibrated_platform_names_the_option(run_cli: Callable, tmp_path: Path) -> None:
    run = run_cli(["calibrate", "--output", str(tmp_path), "--write-platform", str(tmp_path)])
    assert run.code == 2 and f"--write-platform '{tmp_path}' exists and is not a regular file" in run.err


def test_new_files_get_the_usual_mode_and_existing_ones_keep_theirs(run_cli: Callable, tmp_path: Path) -> None:
    umask = os.umask(0)
    os.umask(umask)
    urdf = tmp_path / "robot.urdf"
    assert run_cli(["urdf", "--output", str(urdf)]).code == 0
    assert urdf.stat().st_mode & 0o777 == 0o666 & ~umask
    private = tmp_path / "published.md"
    private.write_text("")
    private.chmod(0o600)
    assert run_cli(["check-published", "--output", str(private)]).code == 0
    assert private.stat().st_mode & 0o777 == 0o600 and private.read_text().startswith("# Published")


def test_a_link_is_written_through_and_kept(run_cli: Callable, tmp_path: Path) -> None:
    target = tmp_path / "real.urdf"
    target.write_text("old")
    link = tmp_path / "robot.urdf"
    link.symlink_to(target)
    assert run_cli(["urdf", "--output", str(link)]).code == 0
    assert link.is_symlink() and target.read_text().startswith("<?xml")


def test_a_fifo_or_folder_is_not_written_over(run_cli: Callable, tmp_path: Path) -> None:
    fifo = tmp_path / "pipe.urdf"
    os.mkfifo(fifo)
    run = run_cli(["urdf", "--output", str(fifo)])
    assert run.code == 2 and "exists and is not a regular file" in run.err and run.err.count("\n") == 1
    folder = tmp_path / "folder.urdf"
    folder.mkdir()
    assert "exists and is not a regular file" in run_cli(["urdf", "--output", str(folder)]).err


def test_missing_parent_folders_are_created(run_cli: Callable, tmp_path: Path) -> None:
    path = tmp_path / "new" / "deeper" / "robot.urdf"
    assert run_cli(["urdf", "--output", str(path)]).code == 0 and path.read_text().startswith("<?xml")


def test_an_interrupted_write_keeps_the_old_file(tmp_path: Path) -> None:
    path = tmp_path / "table.csv"
    path.write_text("old\n")
    with pytest.raises(KeyboardInterrupt):
        with atomic_path(path) as tmp:
            tmp.write_text("half")
            raise KeyboardInterrupt
    assert path.read_text() == "old\n" and [p.name for p in tmp_path.iterdir()] == ["table.csv"]


def test_only_the_temporaries_of_dead_processes_are_removed(tmp_path: Path) -> None:
    path = tmp_path / "fig.png"
    dead = tmp_path / f".fig.png.{_dead_pid()}.abc.tmp.png"
    alive = tmp_path / f".fig.png.{os.getppid()}.abc.tmp.png"
    other = tmp_path / f".other.png.{_dead_pid()}.abc.tmp.png"
    for p in (dead, alive, other):
        p.write_bytes(b"")
    assert remove_stale_temporaries(path) == [dead]
    assert alive.exists() and other.exists()


# --- the terminal ---------------------------------------------------------------------------------------


def test_a_closed_pipe_ends_quietly() -> None:
    proc = subprocess.Popen([sys.executable, "-m", "admissible_energy.studies.cli", *EVALUATE], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE)
    proc.stdout.close()
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 141 and err == b""


def test_a_failing_sweep_prints_one_line(monkeypatch: pytest.MonkeyPatch, run_cli: Callable, tmp_path: Path) -> None:
    """A sweep that fails after it started prints only the error line (no progress bar)."""
    import admissible_energy.studies.sweep_point as sweep_point
    from admissible_energy.dynamics.errors import RunError

    def broken(task, warm):
        raise RunError("the machine went away")

    monkeypatch.setattr(sweep_point, "_run_point", broken)
    run = run_cli(["sweep", "--angles", "30", "--starts", "1", "--backend", "serial", "--no-plots",
                   "--output", str(tmp_path / "out")])
    assert run.code == 1 and run.out == "" and run.err == "admissible: error: the machine went away\n"


def test_stale_temporary_names_carry_the_pid(tmp_path: Path) -> None:
    with atomic_path(tmp_path / "x.csv") as tmp:
        assert tmp.name.startswith(f".x.csv.{os.getpid()}.") and tmp.name.endswith(".tmp.csv")
        assert atomic.remove_stale_temporaries(tmp_path / "x.csv") == []


# --- sweeps' folders ------------------------------------------------------------------------------------

SWEEP = ["sweep", "--angles", "40", "--upper-link", "0.1", "--lower-link", "0.1", "--starts", "1", "--backend",
         "serial"]


def test_a_sweep_records_its_files_in_the_manifest(run_cli: Callable, tmp_path: Path) -> None:
    assert run_cli([*SWEEP, "--output", str(tmp_path)]).code == 0
    entries = manifest.read(tmp_path)
    assert {"sweep.csv", "sweep.json", "value_vs_angle_Ta.png"} <= set(entries)
    assert all(e["command"] == "admissible sweep" for e in entries.values())
    assert manifest.stale(tmp_path) == []


def test_a_validation_records_its_files_in_the_manifest(run_cli: Callable, tmp_path: Path) -> None:
    run = run_cli(["validate", "--grid", "tiny", "--parts", "contact", "--backend", "serial", "--no-plots",
                   "--output", str(tmp_path)])
    assert run.code == 0, run.err
    entries = manifest.read(tmp_path)
    assert {"validation.csv", "validation.json", "validation.md"} <= set(entries)
    assert all(e["command"] == "admissible validate" for e in entries.values())
    assert {e["platform"]["name"] for e in entries.values()} == {"thesis four-wheeled wheel-legged platform"}
    assert manifest.stale(tmp_path) == []


def test_a_robot_sweep_records_its_files_in_the_manifest(run_cli: Callable, tmp_path: Path) -> None:
    """As the planar sweep: the table and the record, under the card's name and digest, and
    a resumed run that adds rows brings the table's digest up to date."""
    argv = ["sweep", "--robot", "rocker_bogie", "--angles", "30", "--starts", "1", "--backend", "serial",
            "--output", str(tmp_path)]
    run = run_cli(argv)
    assert run.code == 0 and run.err == "", run.err
    entries = manifest.read(tmp_path)
    assert set(entries) == {"robot_sweep.csv", "robot_sweep.json"}
    record = json.loads((tmp_path / "robot_sweep.json").read_text(encoding="utf-8"))
    for entry in entries.values():
        assert entry["command"] == "admissible sweep"
        assert entry["platform"] == {"name": record["platform"]["name"], "sha256": record["platform"]["sha256"]}
    assert manifest.stale(tmp_path) == []
    table = (tmp_path / "robot_sweep.csv").read_bytes()
    (tmp_path / "robot_sweep.csv").write_bytes(table.splitlines(keepends=True)[0])  # the row gone: run it again
    assert manifest.stale(tmp_path) == ["robot_sweep.csv"]
    again = run_cli(argv)
    assert again.code == 0 and "0 resumed, 1 run" in again.out
    assert manifest.stale(tmp_path) == []


def test_a_second_run_waits_for_the_lock_before_claiming_the_folder(tmp_path: Path) -> None:
    """Two runs started at once into one new folder: the one without the table's lock is
    refused before it writes a record, so the folder holds one sweep."""
    from admissible_energy.dynamics.errors import InputError
    from admissible_energy.studies.sweep import SweepSpec, run_sweep
    from admissible_energy.studies.sweep_table import SweepTable

    with SweepTable(tmp_path / "sweep.csv"):
        with pytest.raises(InputError, match="another run is writing"):
            run_sweep(SweepSpec((35.0,), (0.1,), (0.1,), n_starts=1), tmp_path, backend="serial", progress=False,
                      plots=False)
    assert not (tmp_path / "sweep.json").exists()


def test_a_resumed_sweep_removes_the_temporaries_of_a_killed_run(run_cli: Callable, tmp_path: Path) -> None:
    assert run_cli([*SWEEP, "--no-plots", "--output", str(tmp_path)]).code == 0
    dead = _dead_pid()
    stale = [tmp_path / f".sweep.csv.{dead}.ab12.tmp.csv", tmp_path / f".sweep.json.{dead}.cd34.tmp.json"]
    for path in stale:
        path.write_bytes(b"")
    assert run_cli([*SWEEP, "--no-plots", "--output", str(tmp_path)]).code == 0
    assert not any(p.exists() for p in stale)


def test_a_sweep_figure_that_fails_is_one_line(monkeypatch: pytest.MonkeyPatch, run_cli: Callable,
                                               tmp_path: Path) -> None:
    from matplotlib.figure import Figure

    def fail(*args, **kwargs):
        raise RuntimeError("latex was not found")

    monkeypatch.setattr(Figure, "savefig", fail)
    run = run_cli([*SWEEP, "--output", str(tmp_path)])
    assert run.code == 1 and run.err.count("\n") == 1 and "could not be drawn: RuntimeError" in run.err
    assert (tmp_path / "sweep.csv").read_text().count("\n") == 2


def test_a_full_disk_while_appending_rows_names_the_table(monkeypatch: pytest.MonkeyPatch, run_cli: Callable,
                                                          tmp_path: Path) -> None:
    import admissible_energy.studies.infra.results_table as results_table

    real = results_table.os.fsync
    calls = {"n": 0}

    def fsync(fd: int) -> None:
        calls["n"] += 1
        if calls["n"] > 1:  # the header goes through, the first row does not
            raise OSError(errno.ENOSPC, "No space left on device")
        real(fd)

    monkeypatch.setattr(results_table.os, "fsync", fsync)
    run = run_cli([*SWEEP, "--no-plots", "--output", str(tmp_path)])
    assert run.code == 1 and run.err.count("\n") == 1
    assert f"'{tmp_path / 'sweep.csv'}' could not be written: No space left on device" in run.err


def test_workers_dying_too_often_is_a_failed_run(monkeypatch: pytest.MonkeyPatch, run_cli: Callable,
                                                 tmp_path: Path) -> None:
    import admissible_energy.studies.sweep as sweep
    from admissible_energy.studies.infra.backends import WorkerLostError

    def lost(*args, **kwargs):
        raise WorkerLostError("worker processes died 4 times in this run")

    monkeypatch.setattr(sweep, "run_unordered", lost)
    run = run_cli([*SWEEP, "--no-plots", "--output", str(tmp_path)])
    assert run.code == 1 and run.err == "admissible: error: worker processes died 4 times in this run\n"


def test_too_many_open_files_is_a_failed_run(monkeypatch: pytest.MonkeyPatch, run_cli: Callable) -> None:
    import admissible_energy.studies.cli as cli

    def emfile(args):
        raise OSError(errno.EMFILE, "Too many open files")

    parser = cli.build_parser

    def patched():
        built = parser()
        for action in built._subparsers._group_actions:
            for sub in action.choices.values():
                sub.set_defaults(func=emfile)
        return built

    monkeypatch.setattr(cli, "build_parser", patched)
    run = run_cli(EVALUATE)
    assert run.code == 1 and "Too many open files" in run.err


def test_version_into_a_closed_pipe_ends_quietly() -> None:
    proc = subprocess.Popen([sys.executable, "-m", "admissible_energy.studies.cli", "--version"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE)
    proc.stdout.close()
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 141 and err == b""


REFUSED_RUNS = [
    ("calibrate --base missing", ["calibrate", "--base", "{tmp}/missing.toml", "--output", "{out}"],
     "platform file '{tmp}/missing.toml' cannot be read"),
    ("validate --sim-params missing", ["validate", "--grid", "tiny", "--sim-params", "{tmp}/missing.toml", "--output",
                                       "{out}"], "simulation parameters file '{tmp}/missing.toml' cannot be read"),
    ("urdf --platform missing", ["urdf", "--platform", "{tmp}/missing.toml", "--output", "{out}/robot.urdf"],
     "platform file '{tmp}/missing.toml' cannot be read"),
    ("thesis-card --platform missing", ["thesis-card", "--platform", "{tmp}/missing.toml", "--output", "{out}"],
     "platform file '{tmp}/missing.toml' cannot be read"),
    ("sweep on an unreachable scheduler", ["sweep", "--angles", "30", "--backend", "dask", "--scheduler",
                                           "tcp://127.0.0.1:1", "--no-plots", "--output", "{out}"],
     "--scheduler 'tcp://127.0.0.1:1': cannot connect to the Dask scheduler"),
]


@pytest.mark.parametrize(("argv", "message"), [c[1:] for c in REFUSED_RUNS], ids=[c[0] for c in REFUSED_RUNS])
def test_a_refused_run_leaves_no_new_folder(argv: list[str], message: str, run_cli: Callable, tmp_path: Path) -> None:
    """Input found bad after the output folder would be made (a file read by the study, a
    scheduler that does not answer): one line, exit 2, and the new folders taken back."""
    out = tmp_path / "new" / "out"
    run = run_cli([a.format(tmp=tmp_path, out=out) for a in argv])
    assert run.code == 2 and run.out == "", run.err
    assert run.err.count("\n") == 1 and message.format(tmp=tmp_path) in run.err, run.err
    assert list(tmp_path.iterdir()) == [], "the refused run left a folder"


def test_a_failed_run_keeps_a_folder_that_holds_its_files(run_cli: Callable, tmp_path: Path,
                                                          monkeypatch: pytest.MonkeyPatch) -> None:
    """Only empty folders are taken back: a run that wrote files before failing keeps them."""
    from admissible_energy.studies import sweep

    def fail(*args: object, **kwargs: object) -> None:
        from admissible_energy.dynamics.errors import RunError

        raise RunError("the figures could not be drawn")

    monkeypatch.setattr(sweep, "_run", fail)
    out = tmp_path / "new" / "sweep"
    run = run_cli(["sweep", "--angles", "30", "--starts", "1", "--backend", "serial", "--no-plots", "--output",
                   str(out)])
    assert run.code == 1 and "the figures could not be drawn" in run.err
    assert (out / "sweep.csv").is_file()


@pytest.fixture
def immutable(tmp_path: Path):
    """``immutable(path)``: mark an existing file immutable (``chattr +i``; skipped where
    the file system or the user's capabilities do not allow it), unmarked afterwards."""
    import shutil

    marked: list[Path] = []

    def mark(path: Path) -> Path:
        chattr = shutil.which("chattr")
        if chattr is None or subprocess.run([chattr, "+i", str(path)], capture_output=True).returncode != 0:
            pytest.skip("chattr +i is not available here")
        marked.append(path)
        return path

    yield mark
    for path in marked:
        subprocess.run(["chattr", "-i", str(path)], capture_output=True)


@pytest.mark.parametrize("argv", [
    ["simulate", "--q", "45,45,-45,-45", "--angle", "25", "--renderer", "matplotlib", "--animate", "{file}"],
    ["urdf", "--output", "{file}"],
], ids=["simulate --animate", "urdf --output"])
def test_an_immutable_destination_is_refused_before_the_work(argv: list[str], run_cli: Callable, tmp_path: Path,
                                                             immutable: Callable,
                                                             monkeypatch: pytest.MonkeyPatch) -> None:
    """The folder is writable, the file in it cannot be replaced: refused at once (before
    the simulation and the rendering), one line naming the option, the file unchanged."""
    suffix = ".gif" if "--animate" in argv else ".urdf"
    target = tmp_path / f"old{suffix}"
    target.write_bytes(b"old")
    immutable(target)
    import admissible_energy.dynamics.simulation.climb as climb

    def never(*args: object, **kwargs: object) -> None:
        raise AssertionError("the simulation ran before the destination was checked")

    monkeypatch.setattr(climb, "simulate_climb", never)
    run = run_cli([a.format(file=target) for a in argv])
    assert run.code == 2 and run.out == "" and run.err.count("\n") == 1, run.err
    assert f"'{target}' cannot be replaced: Operation not permitted" in run.err
    assert target.read_bytes() == b"old" and sorted(p.name for p in tmp_path.iterdir()) == [target.name]
