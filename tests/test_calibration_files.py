"""Calibration results under faults: one set of files, and ensemble files checked on load.

``admissible calibrate`` writes a platform, its ensemble and two reports as one set: a
run killed at any step leaves the old set, or a new one that the next run completes; a
platform and an ensemble of different runs are refused together; every file of the set
is in the manifest. An ensemble file is refused, in one line naming the file and the
member or column, if it lacks a field, repeats a member or holds a value that is not
finite or makes no valid platform. The calibration itself is replaced by fixed outputs
here (its numbers are checked in ``test_calibration.py``): what is tested is how they are
written.
"""

from __future__ import annotations

import dataclasses
import errno
import hashlib
import json
import math
import os
import signal
import subprocess
import sys
from pathlib import Path
from typing import Any, Callable

import pytest

from admissible_energy.dynamics.ensemble import (MEMBER_FIELDS, default_ensemble_path, ensemble_text, load_ensemble,
                                                 platform_digest, read_ensemble)
from admissible_energy.dynamics.errors import PlatformError
from admissible_energy.dynamics.errors import SolveError
from admissible_energy.dynamics.platform import default_platform_path, load_platform, parse_platform, to_toml
from admissible_energy.studies import calibration_study, cli
from admissible_energy.studies.infra import manifest
from admissible_energy.studies.calibration_study import PLATFORM_HEADER, CalibrationOutputs
from admissible_energy.studies.infra.file_set import PENDING_NAME
from badinput import EVALUATE, OPTIMISE, PREFIX, UNUSED_DIR, Bad, assert_one_line_error, set_
from conftest import ROOT

TESTS = Path(__file__).resolve().parent
MEMBERS = 3


def members() -> list[dict[str, float]]:
    """The first members of the built-in ensemble."""
    return read_ensemble(default_ensemble_path().read_text(encoding="utf-8"))[:MEMBERS]


def fake_outputs(label: str) -> CalibrationOutputs:
    """What a calibration labelled ``label`` writes: set "A" holds the built-in platform,
    set "B" the same with another approach speed; the reports name their set."""
    base = load_platform()
    speed = base.speed_m_s + (0.001 if label == "B" else 0.0)
    return CalibrationOutputs(to_toml(base.replace(speed_m_s=speed), PLATFORM_HEADER), members(),
                              f"# Calibration {label}\n", f"parameter\n{label}\n", f"calibrated set {label}", 0.0)


def failing_outputs(*args: Any, **kwargs: Any) -> CalibrationOutputs:
    raise SolveError("the nominal fit failed", "Infeasible_Problem_Detected")


@dataclasses.dataclass(frozen=True)
class Layout:
    """A results folder and, elsewhere, the folder of the calibrated platform."""

    out: Path
    plat: Path

    @property
    def platform(self) -> Path:
        return self.plat / "thesis_platform.toml"

    @property
    def ensemble(self) -> Path:
        return self.plat / "thesis_ensemble.csv"

    def argv(self) -> list[str]:
        return ["calibrate", "--output", str(self.out), "--write-platform", str(self.platform)]

    def expected(self, label: str) -> dict[Path, str]:
        """Every file of set ``label`` with its text."""
        o = fake_outputs(label)
        digest = platform_digest(parse_platform(o.platform_toml))
        return {self.platform: o.platform_toml, self.ensemble: ensemble_text(o.members, digest),
                self.out / "calibration.md": o.report_md, self.out / "calibration.csv": o.report_csv}

    def label_of(self, path: Path) -> str:
        for label in ("A", "B"):
            if path.read_text(encoding="utf-8") == self.expected(label)[path]:
                return label
        return "neither"

    def state(self) -> str:
        """``"A"`` or ``"B"`` if every file of that set is in place and in the manifest, else ``"mixed"``."""
        labels = {self.label_of(path) for path in self.expected("A")}
        entries = manifest.read(self.out)
        listed = {"calibration.md", "calibration.csv", "../plat/thesis_platform.toml", "../plat/thesis_ensemble.csv"}
        if len(labels) == 1 and listed <= set(entries) and manifest.stale(self.out) == []:
            return labels.pop()
        return "mixed"

    def left_behind(self) -> list[str]:
        """Files beyond the set, the manifest and its lock."""
        keep = {"calibration.md", "calibration.csv", "manifest.json", ".manifest.json.lock", "thesis_platform.toml",
                "thesis_ensemble.csv"}
        return sorted(p.name for folder in (self.out, self.plat) for p in folder.iterdir() if p.name not in keep)


@pytest.fixture
def quiet_calibrate(monkeypatch: pytest.MonkeyPatch) -> Callable[[Callable[..., CalibrationOutputs]], None]:
    """``quiet_calibrate(compute)``: ``calibrate`` computes with ``compute``, and starts no workers."""
    monkeypatch.setattr(cli, "_start_sweep_workers_early", lambda argv: None)

    def use(compute: Callable[..., CalibrationOutputs]) -> None:
        monkeypatch.setattr(calibration_study, "compute", compute)

    return use


@pytest.fixture
def old_set(tmp_path: Path, run_cli: Callable, quiet_calibrate: Callable) -> Layout:
    """A results folder holding set "A", written by ``calibrate``."""
    layout = Layout(tmp_path / "out", tmp_path / "plat")
    quiet_calibrate(lambda *a, **k: fake_outputs("A"))
    run = run_cli(layout.argv())
    assert run.code == 0, run.err
    assert layout.state() == "A" and layout.left_behind() == []
    return layout


def _evaluate(run_cli: Callable, layout: Layout):
    return run_cli([*EVALUATE, "--platform", str(layout.platform), "--ensemble", str(layout.ensemble)])


# --- one set ------------------------------------------------------------------------------------------------


def test_every_file_of_the_set_is_in_the_manifest_with_its_digest(old_set: Layout, run_cli: Callable) -> None:
    entries = manifest.read(old_set.out)
    for path, text in old_set.expected("A").items():
        name = path.name if path.parent == old_set.out else f"../plat/{path.name}"
        assert entries[name]["sha256"] == hashlib.sha256(text.encode("utf-8")).hexdigest()
        assert entries[name]["command"] == "admissible calibrate"
    assert len({str(e["platform"]) for e in entries.values()}) == 1
    first = old_set.ensemble.read_text(encoding="utf-8").splitlines()[0]
    assert first == f"# platform_sha256 = {platform_digest(load_platform(old_set.platform))}"
    assert _evaluate(run_cli, old_set).code == 0


#: Steps of a run writing set "B" (renames and removals in the two folders): 1 commits the
#: record of the set in the results folder, 2 puts its copy beside the platform, 3-6
#: replace the platform, ensemble and reports, 7 the manifest, 8 and 9 remove the copy and
#: the record.
KILL_STEPS = range(1, 10)
#: Steps killed while the set is partly installed: the platform is new, a file is not.
MIXED_STEPS = (4, 5, 6)

DRIVER = """
import os, signal, sys
sys.path.insert(0, sys.argv[1])
from test_calibration_files import fake_outputs
from admissible_energy.studies import calibration_study, cli
root, kill_at, count = sys.argv[2], int(sys.argv[3]), [0]

def step(real):
    def call(*args, **kwargs):
        # The output folder's write probe is no step of the set.
        if str(args[-1]).startswith(root) and ".write-check." not in str(args[-1]):
            count[0] += 1
            if count[0] == kill_at:
                os.kill(os.getpid(), signal.SIGKILL)
        return real(*args, **kwargs)
    return call

os.replace, os.unlink = step(os.replace), step(os.unlink)
calibration_study.compute = lambda *args, **kwargs: fake_outputs("B")
cli._start_sweep_workers_early = lambda argv: None
sys.exit(cli.main(sys.argv[4:]))
"""


@pytest.mark.parametrize("step", KILL_STEPS)
def test_a_kill_at_any_step_leaves_the_old_set_or_the_new_one(old_set: Layout, step: int, tmp_path: Path,
                                                              run_cli: Callable, quiet_calibrate: Callable) -> None:
    done = subprocess.run([sys.executable, "-c", DRIVER, str(TESTS), str(tmp_path), str(step), *old_set.argv()],
                          capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert done.returncode == -signal.SIGKILL, done.stderr
    assert {old_set.label_of(p) for p in old_set.expected("A")} == ({"A", "B"} if step in MIXED_STEPS else
                                                                     {"B"} if step >= 7 else {"A"})
    # The library refuses a file of a partly installed set, and reads a whole one.
    if step in MIXED_STEPS:
        with pytest.raises(PlatformError, match="left half installed"):
            load_platform(old_set.platform)
    else:
        load_ensemble(old_set.ensemble, load_platform(old_set.platform), str(old_set.platform))
    # A command reading the set completes a committed one first: it reads one whole set.
    paired = _evaluate(run_cli, old_set)
    assert paired.code == 0, paired.err
    completes = step >= 3
    assert ("completed the set of calibration files" in paired.err) == (3 <= step <= 6), paired.err
    assert old_set.state() == ("B" if completes else "A")
    # Killed before a rename, a run leaves its temporary file: the next write there removes it.
    left = [name if not name.endswith(".tmp.json") else "temporary" for name in old_set.left_behind()]
    assert sorted(left) == {1: ["temporary"], 2: [PENDING_NAME, "temporary"], 9: [PENDING_NAME]}.get(step, [])
    # The next calibration into the folder completes the set if no reader has.
    quiet_calibrate(failing_outputs)
    again = run_cli(old_set.argv())
    assert again.code == 1 and again.err.count("\n") == 1 and "nominal fit failed" in again.err
    assert "Traceback" not in again.out + again.err
    assert old_set.state() == ("A" if step == 1 else "B")
    assert old_set.left_behind() == []
    assert _evaluate(run_cli, old_set).code == 0


def test_a_record_beside_a_file_writes_only_into_folders_that_hold_it(old_set: Layout, run_cli: Callable) -> None:
    """A record copied next to a platform, naming a file of another folder, writes nothing."""
    elsewhere = old_set.out.parent / "elsewhere" / "notes.txt"
    elsewhere.parent.mkdir()
    elsewhere.write_text("mine\n", encoding="utf-8")
    record = {"home": str(old_set.out), "command": "admissible calibrate", "platform": None, "files": [
        {"path": str(old_set.platform), "option": "", "text": old_set.platform.read_text(encoding="utf-8") + "#\n"},
        {"path": str(elsewhere), "option": "", "text": "overwritten\n"}]}
    planted = old_set.plat / PENDING_NAME
    planted.write_text(json.dumps(record), encoding="utf-8")
    run = _evaluate(run_cli, old_set)
    assert_one_line_error(run.code, run.out, run.err, Bad("", (), (
        f"'{planted}' would write into '{old_set.out}', which does not hold the same record",)))
    assert elsewhere.read_text(encoding="utf-8") == "mine\n" and old_set.state() == "A"
    planted.unlink()


def _failing_write(monkeypatch: pytest.MonkeyPatch, at: int, error: BaseException) -> None:
    """Make the ``at``-th text written to a file raise ``error`` (1: the record of the set)."""
    real, count = Path.write_text, [0]

    def write_text(self: Path, *args: Any, **kwargs: Any) -> int:
        count[0] += 1
        if count[0] == at:
            raise error
        return real(self, *args, **kwargs)

    monkeypatch.setattr(Path, "write_text", write_text)


def test_a_full_disk_before_the_commit_keeps_the_old_set(old_set: Layout, run_cli: Callable,
                                                         quiet_calibrate: Callable, monkeypatch: pytest.MonkeyPatch) -> None:
    quiet_calibrate(lambda *a, **k: fake_outputs("B"))
    _failing_write(monkeypatch, 1, OSError(errno.ENOSPC, "No space left on device"))
    run = run_cli(old_set.argv())
    monkeypatch.undo()
    assert_one_line_error(run.code, run.out, run.err, Bad("", (), (f"{PENDING_NAME}' could not be written: No space",)),
                          expected_code=1)
    assert old_set.state() == "A" and old_set.left_behind() == []


def test_a_full_disk_while_installing_is_completed_by_the_next_run(old_set: Layout, run_cli: Callable,
                                                                   quiet_calibrate: Callable,
                                                                   monkeypatch: pytest.MonkeyPatch) -> None:
    quiet_calibrate(lambda *a, **k: fake_outputs("B"))
    _failing_write(monkeypatch, 4, OSError(errno.ENOSPC, "No space left on device"))
    run = run_cli(old_set.argv())
    monkeypatch.undo()
    assert_one_line_error(run.code, run.out, run.err, Bad("", (), (
        f"--write-ensemble '{old_set.ensemble}' could not be written: No space left on device",
        f"the new set is kept in '{old_set.out / PENDING_NAME}' and the next run into '{old_set.out}' completes it")),
        expected_code=1)
    # The record stays in the results folder, and its copy beside the platform.
    assert old_set.left_behind() == [PENDING_NAME, PENDING_NAME]
    quiet_calibrate(failing_outputs)
    again = run_cli(old_set.argv())
    assert again.code == 1 and again.out.startswith("completed the set of an interrupted run: ")
    assert old_set.state() == "B" and old_set.left_behind() == []


def test_an_interrupt_while_installing_completes_the_set(old_set: Layout, run_cli: Callable, quiet_calibrate: Callable,
                                                         monkeypatch: pytest.MonkeyPatch) -> None:
    quiet_calibrate(lambda *a, **k: fake_outputs("B"))
    _failing_write(monkeypatch, 3, KeyboardInterrupt())
    run = run_cli(old_set.argv())
    monkeypatch.undo()
    assert run.code == 130 and run.err == "admissible: interrupted; finished results are kept\n"
    assert old_set.state() == "B" and old_set.left_behind() == []


def test_a_damaged_record_of_a_pending_set_is_refused(old_set: Layout, run_cli: Callable,
                                                      quiet_calibrate: Callable) -> None:
    record = old_set.out / PENDING_NAME
    record.write_text('{"files": [{"path": "relative.toml"}]}\n')
    quiet_calibrate(lambda *a, **k: fake_outputs("B"))
    run = run_cli(old_set.argv())
    assert_one_line_error(run.code, run.out, run.err, Bad("", (), (
        f"'{record}' is not the record of a set of results files left by an interrupted run; remove it",)))
    record.unlink()
    assert old_set.state() == "A" and old_set.left_behind() == []


@pytest.mark.parametrize("option, target, message", [
    ("--write-ensemble", "{platform}", "--write-ensemble '{platform}' is the same file as --write-platform"),
    ("--write-platform", "{out}/calibration.md", "--output '{out}/calibration.md' is the same file as --write-platform"),
    ("--write-platform", "{out}/manifest.json", "--write-platform '{out}/manifest.json' is the results folder's own "
                                                "manifest.json"),
])
def test_two_files_of_the_set_on_one_destination_are_refused(old_set: Layout, run_cli: Callable, option: str,
                                                             target: str, message: str,
                                                             quiet_calibrate: Callable) -> None:
    def fill(text: str) -> str:
        return text.format(platform=old_set.platform, out=old_set.out)

    quiet_calibrate(lambda *a, **k: pytest.fail("the calibration ran"))
    argv = [*old_set.argv(), option, fill(target)]
    run = run_cli(argv)
    assert_one_line_error(run.code, run.out, run.err, Bad("", (), (fill(message),)))
    assert old_set.state() == "A" and old_set.left_behind() == []


# --- ensemble files checked on load -------------------------------------------------------------------------


def _csv(rows: list[dict[str, float]], fields: tuple[str, ...] = MEMBER_FIELDS, ids: list[str] | None = None,
         digest: str | None = "builtin") -> str:
    """An ensemble file written cell by cell (so it may repeat a column or an id)."""
    if digest == "builtin":
        digest = platform_digest(load_platform())
    ids = ids or [str(k) for k in range(1, len(rows) + 1)]
    lines = [] if digest is None else [f"# platform_sha256 = {digest}"]
    lines.append(",".join(["member", *fields]))
    lines += [",".join([i, *(repr(row[f]) for f in fields)]) for i, row in zip(ids, rows)]
    return "\n".join(lines) + "\n"


def _with(k: int, **changes: float) -> Callable[[], list[dict[str, float]]]:
    def rows() -> list[dict[str, float]]:
        out = members()
        out[k] = {**out[k], **{name.replace("__", "."): v for name, v in changes.items()}}
        return out

    return rows


@dataclasses.dataclass(frozen=True)
class BadEnsemble:
    """An ensemble file (``None``: the built-in one) used with a platform and command."""

    name: str
    text: Callable[[], str] | None
    message: tuple[str, ...]
    command: tuple[str, ...] = EVALUATE
    platform: Any = None


def _nudged(row: dict[str, float], relative: float) -> dict[str, float]:
    """``row`` with every nonzero field moved by ``relative``."""
    return {name: value * (1.0 + relative) for name, value in row.items()}


def _other_digest() -> str:
    return platform_digest(load_platform().replace(speed_m_s=1.1))


_OTHER_PLATFORM = set_("approach.speed_m_s.value", 1.1)
_BODY = members()[0]["body.mass_kg"]

ENSEMBLE_CASES = [
    BadEnsemble("missing column", lambda: _csv(members(), tuple(f for f in MEMBER_FIELDS if f != "body.com_z_m")),
                ("has no column for body.com_z_m; every member sets all 23 fields calibration sets",)),
    BadEnsemble("column twice", lambda: _csv(members(), (*MEMBER_FIELDS, "body.com_z_m")),
                ("column 'body.com_z_m' appears twice; each field has one column",)),
    BadEnsemble("member id twice", lambda: _csv(members(), ids=["1", "2", "2"]),
                ("line 5: member '2' already appears on line 4; each member id must appear once",)),
    BadEnsemble("member row twice", lambda: _csv([*members()[:2], members()[0]]),
                ("line 5: member '3' has the same values as line 3 (every field within 1e-09 relative); each member "
                 "must be a distinct platform",)),
    BadEnsemble("member row twice to 1e-12", lambda: _csv([*members()[:2], _nudged(members()[0], 1e-12)]),
                ("line 5: member '3' has the same values as line 3 (every field within 1e-09 relative)",)),
    BadEnsemble("no digest line", lambda: _csv(members(), digest=None),
                ("records no platform (a '# platform_sha256 = ...' line); without it the members cannot be told to "
                 "vary this platform",)),
    BadEnsemble("two digest lines", lambda: "# platform_sha256 = " + _other_digest() + "\n" + _csv(members()),
                ("line 2: a second platform_sha256 line; the file records the one platform its members vary, once",)),
    BadEnsemble("speed calibration cannot reach", lambda: _csv(_with(2, approach__speed_m_s=50.0)()),
                ("member '3' (line 5): approach.speed_m_s is 50 m/s; calibration reaches [0.5, 2] m/s (what is "
                 "physically possible, the bounds of every fit)",)),
    BadEnsemble("derived value calibration cannot reach", lambda: _csv(_with(0, body__pitch_inertia_kg_m2=0.0015)()),
                ("member '1' (line 3): body.gyration_m (sqrt(body.pitch_inertia_kg_m2 / body.mass_kg)) is 0.0199857 m",
                 "calibration reaches [0.02, 0.19] m")),
    BadEnsemble("front limb not the rear one", lambda: _csv(_with(1, front__upper__com_m=0.06)()),
                ("member '2' (line 4): front.upper.com_m is 0.06 but rear.upper.com_m is",
                 "calibration ties the front limb to the rear one")),
    BadEnsemble("empty member id", lambda: _csv(members(), ids=["1", " ", "3"]),
                ("line 4: the member cell is empty; give each member an id",)),
    BadEnsemble("infinite value", lambda: _csv(_with(1, rear__wheel__mass_kg=math.inf)()),
                ("line 4: rear.wheel.mass_kg is 'inf', not finite",)),
    BadEnsemble("negative mass", lambda: _csv(_with(1, rear__upper__mass_kg=-0.2)()),
                ("member '2' (line 4): platform parameter 'rear.upper.mass_kg' is -0.2; it must be positive",)),
    BadEnsemble("speed beyond its range", lambda: _csv(_with(2, approach__speed_m_s=500.0)()),
                ("member '3' (line 5): platform speed_m_s is 500; it must lie in [0.001, 100] m/s",)),
    BadEnsemble("masses off the total", lambda: _csv(_with(0, body__mass_kg=_BODY + 0.5)()),
                ("member '1' (line 3): platform masses add up to", "they must agree within 0.001 kg")),
    BadEnsemble("digest of another platform", lambda: _csv(members(), digest=_other_digest()),
                ("was calibrated around another platform than", str(default_platform_path()))),
    BadEnsemble("digest not hexadecimal", lambda: _csv(members(), digest="XYZ"),
                ("line 1: platform_sha256 is 'XYZ'; it must be 64 lowercase hexadecimal digits",)),
    BadEnsemble("built-in ensemble with another platform (evaluate)", None,
                (f"ensemble file '{default_ensemble_path()}' was calibrated around another platform than",
                 "use the ensemble written by the same admissible calibrate as the platform"), platform=_OTHER_PLATFORM),
    BadEnsemble("built-in ensemble with another platform (optimise)", None,
                ("was calibrated around another platform than",), OPTIMISE, _OTHER_PLATFORM),
    BadEnsemble("built-in ensemble with another platform (table-5-1)", None,
                ("was calibrated around another platform than",), ("table-5-1", "--output", UNUSED_DIR),
                _OTHER_PLATFORM),
    BadEnsemble("built-in ensemble with another platform (design)", None,
                ("was calibrated around another platform than",),
                ("design", "--angles", "40", "--output", UNUSED_DIR), _OTHER_PLATFORM),
]


@pytest.mark.parametrize("case", ENSEMBLE_CASES, ids=[c.name for c in ENSEMBLE_CASES])
def test_a_bad_ensemble_is_one_line_and_exit_2(case: BadEnsemble, run_cli: Callable, tmp_path: Path,
                                               write_platform: Callable, builtin_doc: dict) -> None:
    argv = list(case.command)
    if case.platform is not None:
        platform = write_platform(case.platform(builtin_doc))
        argv += ["--platform", str(platform)]
    expected = []
    if case.text is None:
        argv.append("--ensemble")
    else:
        path = tmp_path / "ensemble.csv"
        path.write_text(case.text(), encoding="utf-8")
        argv += ["--ensemble", str(path)]
        expected.append(f"ensemble file '{path}'")
    if case.platform is not None:
        expected.append(f"another platform than '{platform}'")
    run = run_cli(argv)
    assert_one_line_error(run.code, run.out, run.err, Bad(case.name, (), (*expected, *case.message)))
    assert not os.path.exists(UNUSED_DIR)
    assert run.err.startswith(PREFIX)


def test_a_record_naming_another_file_is_refused(old_set: Layout, run_cli: Callable, tmp_path: Path) -> None:
    """A record is text in a folder anyone could have put there: completing it writes only the
    run's own files, never another (here a file outside every destination)."""
    import json

    victim = tmp_path / "victim.txt"
    victim.write_text("precious\n", encoding="utf-8")
    record = {"command": "admissible calibrate", "platform": None,
              "files": [{"path": str(victim), "option": "--write-platform", "text": "OVERWRITTEN\n"}]}
    (old_set.out / PENDING_NAME).write_text(json.dumps(record), encoding="utf-8")
    run = run_cli(old_set.argv())
    assert_one_line_error(run.code, run.out, run.err, Bad("", (), (f"would write '{victim}', which this run does not "
                                                                   "write",)))
    assert victim.read_text(encoding="utf-8") == "precious\n" and old_set.state() == "A"


def _plant(folder: Path, files: list[dict], home: Path | str | None = None) -> Path:
    record = {"command": "admissible calibrate", "platform": None, "files": files,
              **({"home": str(home)} if home is not None else {})}
    path = folder / PENDING_NAME
    path.write_text(json.dumps(record), encoding="utf-8")
    return path


def test_a_planted_record_writes_no_file_through_a_link(old_set: Layout, run_cli: Callable, tmp_path: Path) -> None:
    victim = tmp_path / "victim" / "target"
    victim.parent.mkdir()
    victim.write_text("mine\n", encoding="utf-8")
    (old_set.plat / "evil").symlink_to(victim)
    planted = _plant(old_set.plat, [
        {"path": str(old_set.platform), "option": "", "text": old_set.platform.read_text(encoding="utf-8") + "#\n"},
        {"path": str(old_set.plat / "evil"), "option": "", "text": "overwritten\n"}], home=old_set.plat)
    run = _evaluate(run_cli, old_set)
    assert_one_line_error(run.code, run.out, run.err, Bad("", (), (f"would write into '{victim.parent}'",)))
    assert victim.read_text(encoding="utf-8") == "mine\n"
    planted.unlink()


def test_a_record_naming_another_results_folder_is_refused_by_calibrate(old_set: Layout, run_cli: Callable,
                                                                        quiet_calibrate: Callable,
                                                                        tmp_path: Path) -> None:
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    files = [{"path": str(p), "option": "", "text": t} for p, t in old_set.expected("B").items()]
    planted = _plant(old_set.out, files, home=elsewhere)
    quiet_calibrate(lambda *a, **k: fake_outputs("B"))
    run = run_cli(old_set.argv())
    assert_one_line_error(run.code, run.out, run.err, Bad("", (), (
        f"names '{elsewhere}' as its results folder, not the folder it lies in",)))
    assert list(elsewhere.iterdir()) == [] and old_set.state() == "A"
    planted.unlink()


@pytest.mark.parametrize("field", ["path", "home", "text"])
def test_a_record_no_file_system_can_hold_is_one_line(old_set: Layout, run_cli: Callable, field: str) -> None:
    text = old_set.platform.read_text(encoding="utf-8")
    files = [{"path": str(old_set.platform), "option": "", "text": text + "#\n"}]
    home: str = str(old_set.plat)
    if field == "path":
        files.append({"path": str(old_set.plat / "a\0b"), "option": "", "text": "x"})
    elif field == "home":
        home = str(old_set.plat) + "\0"
    else:
        files[0]["text"] = "\ud800"
    planted = _plant(old_set.plat, files, home=home)
    run = _evaluate(run_cli, old_set)
    assert_one_line_error(run.code, run.out, run.err, Bad("", (), (
        f"'{planted}' is not the record of a set of results files left by an interrupted run; remove it",)))
    planted.unlink()
