"""The campaigns' tables under faults: ``validate-climb``'s ``climbs.csv`` and the like-for-like climbs.

Both are :class:`studies.infra.results_table.ResultsTable` tables. A campaign killed mid-way
resumes without losing or repeating a climb; a torn last line is simulated again; a table
or record of another campaign, or of other software, is refused in one line; a bad row is
refused, or dropped and simulated again with ``--repair``. The like-for-like cache drops
a row that does not read back (its signals file included) and simulates it again.
"""

from __future__ import annotations

import json
import math
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Iterator

import pytest

import admissible_energy.studies.validation.driven_climbs as climbs
from admissible_energy.dynamics.errors import InputError
from admissible_energy.studies.infra.results_table import DIGEST_COLUMN, ResultsTable, format_line, header, parse
from admissible_energy.studies.validation import driven_climbs_table as table_
from admissible_energy.studies.validation.grid import THESIS_CASES

#: A small campaign: two of Table 5.1's configurations at one angle and friction, both protocols.
SMALL = [climbs.Climb(name, tuple(THESIS_CASES[name]), angle, 0.6, protocol)
         for name in ("thesis_default", "thesis_max") for angle in (25.0, 40.0) for protocol in climbs.PROTOCOLS]


def _row(c: climbs.Climb, height: float = 0.1) -> dict[str, object]:
    """A stand-in simulated row of climb ``c``."""
    return {**dict.fromkeys(table_.COLUMNS, ""), "case": c.case, **dict(zip(table_.JOINT_COLUMNS, c.q_deg)),
            "angle_deg": c.angle_deg, "friction": c.friction, "protocol": c.protocol, "status": "ok",
            "outcome": "top", "height_gain_m": height, "U_g_J": 1.0, "W_f_J": 2.0, "speed_m_s": 1.1, "Ta_J": 4.0}


def _schema():
    return table_.schema({c.case: c.q_deg for c in SMALL}, climbs.PROTOCOLS)


def _write_table(folder: Path, rows: list[dict[str, object]], record: dict | None = None) -> Path:
    """A climbs table of ``rows`` with its record (default: this run's)."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / table_.RECORD_NAME).write_text(json.dumps(record or climbs.campaign_record()))
    with ResultsTable(folder / table_.TABLE_NAME, _schema()) as table:
        table.append_all(rows)
    return folder / table_.TABLE_NAME


@pytest.fixture
def small(monkeypatch) -> list:
    """The campaign is :data:`SMALL`, simulated by a stand-in in this process; the value
    lists the keys of the climbs simulated."""
    simulated: list = []

    def run(fn, todo, backend, workers) -> Iterator:
        assert backend == "processes" and 1 <= workers <= len(todo)
        for c in todo:
            simulated.append(c.key())
            yield c, _row(c)

    monkeypatch.setattr(climbs, "campaign", lambda platform, n, first=0: list(SMALL))
    monkeypatch.setattr(climbs, "run_unordered", run)
    return simulated


def _keys(path: Path) -> list:
    """Keys of the table's rows, in file order (duplicates kept)."""
    df = climbs.read_climbs(path)
    return [table_.climb_key(c, a, f, p) for c, a, f, p in zip(df["case"], df["angle_deg"], df["friction"],
                                                                 df["protocol"])]


# --- resuming ----------------------------------------------------------------------------------------------


_KILLED_CAMPAIGN = """
import sys
import admissible_energy.studies.validation.driven_climbs as climbs
from admissible_energy.studies.validation.grid import THESIS_CASES
small = [climbs.Climb(n, tuple(THESIS_CASES[n]), a, 0.6, p) for n in ("thesis_default", "thesis_max")
         for a in (25.0, 40.0) for p in climbs.PROTOCOLS]
climbs.campaign = lambda platform, n, first=0: small
climbs.run_campaign(sys.argv[1], 1, workers=1)
"""


@pytest.mark.slow
def test_a_climb_campaign_killed_mid_way_resumes_without_losing_or_repeating_a_climb(tmp_path: Path,
                                                                                       monkeypatch) -> None:
    """``validate-climb``'s campaign killed with SIGKILL after its second climb resumes to
    the rows of an uninterrupted run: every climb once, each as simulated."""
    monkeypatch.setattr(climbs, "campaign", lambda platform, n, first=0: list(SMALL))
    out = tmp_path / "killed"
    proc = subprocess.Popen([sys.executable, "-c", _KILLED_CAMPAIGN, str(out)], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    table = out / table_.TABLE_NAME
    deadline = time.monotonic() + 120.0
    while time.monotonic() < deadline and proc.poll() is None:
        if table.exists() and table.read_bytes().count(b"\n") >= 3:
            break
        time.sleep(0.01)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert proc.returncode == -signal.SIGKILL, "the campaign finished before it could be killed"
    before = _keys(table)
    assert 2 <= len(before) < len(SMALL)
    climbs.run_campaign(out, 1, workers=1)
    after = _keys(table)
    assert after[: len(before)] == before and sorted(after) == sorted(c.key() for c in SMALL)
    reference = {c.key(): climbs.simulate(c) for c in SMALL}
    rows = climbs.read_campaign(table, SMALL)
    for row in rows.to_dict("records"):
        expected = reference[table_.climb_key(row["case"], row["angle_deg"], row["friction"], row["protocol"])]
        assert row["height_gain_m"] == expected["height_gain_m"] and row["W_f_J"] == expected["W_f_J"]


def test_a_torn_last_climb_is_simulated_again(tmp_path: Path, small) -> None:
    """A campaign killed mid-line leaves a torn last line: it is cut off (not read as a
    finished climb with truncated numbers) and its climb simulated again; the rows before
    it are kept and not simulated again."""
    path = _write_table(tmp_path, [_row(c, 0.123456789) for c in SMALL[:3]])
    whole = path.read_bytes()
    path.write_bytes(whole[:-12])
    climbs.run_campaign(tmp_path, 1)
    assert small == [c.key() for c in SMALL[2:]]
    assert _keys(path) == [c.key() for c in SMALL]
    assert path.read_bytes().startswith(whole[: whole.rfind(b"\n", 0, len(whole) - 1) + 1])
    climbs.run_campaign(tmp_path, 1)  # a finished campaign simulates nothing
    assert small == [c.key() for c in SMALL[2:]]


def test_a_climb_campaign_starts_no_more_processes_than_climbs_left(tmp_path: Path, monkeypatch) -> None:
    """``validate-climb --workers 256`` asks for no more processes than there are climbs
    left (a fork start spawns them all at once), and a finished campaign for none."""
    calls = []

    def run(fn, todo, backend, workers):
        calls.append((backend, workers, len(todo)))
        return ((c, _row(c)) for c in todo)

    monkeypatch.setattr(climbs, "campaign", lambda platform, n, first=0: list(SMALL))
    monkeypatch.setattr(climbs, "run_unordered", run)
    _write_table(tmp_path, [_row(c) for c in SMALL[:-3]])
    climbs.run_campaign(tmp_path, 1, workers=256)
    assert calls == [("processes", 3, 3)]
    climbs.run_campaign(tmp_path, 1, workers=256)
    assert calls == [("processes", 3, 3)]


def test_a_climb_study_reads_only_the_campaign_asked_for(tmp_path: Path) -> None:
    """A table holding the climbs of a larger campaign (or of another held-out set) run
    before into the folder gives the study of the smaller one only its own climbs, in the
    campaign's order, without the digest column."""
    path = _write_table(tmp_path, [_row(SMALL[1], 0.2), _row(SMALL[0], 0.1), _row(SMALL[2], 0.3)])
    df = climbs.read_campaign(path, SMALL[:2])
    assert list(df["protocol"]) == ["thesis", "until-stall"]
    assert list(df["height_gain_m"]) == [0.1, 0.2]
    assert DIGEST_COLUMN not in df.columns and list(df.columns) == list(table_.COLUMNS)


# --- refused tables and records ----------------------------------------------------------------------------


def _bad_key_table(folder: Path) -> None:
    path = _write_table(folder, [_row(SMALL[0])])
    line = format_line(_schema(), {**_row(SMALL[1]), "angle_deg": "abc"})
    path.write_bytes(path.read_bytes() + line)


def _other_columns(folder: Path) -> None:
    _write_table(folder, [])
    (folder / table_.TABLE_NAME).write_bytes(b"a,b\n1,2\n")


def _not_text(folder: Path) -> None:
    _write_table(folder, [])
    (folder / table_.TABLE_NAME).write_bytes(b"\xff\xfe\n")


def _other_joint_angles(folder: Path) -> None:
    _write_table(folder, [{**_row(SMALL[0]), "RE_deg": 50.0}])


def _no_record(folder: Path) -> None:
    _write_table(folder, [_row(SMALL[0])])
    (folder / table_.RECORD_NAME).unlink()


def _other_platform(folder: Path) -> None:
    _write_table(folder, [_row(SMALL[0])], {**climbs.campaign_record(), "platform_sha256": "0" * 64})


def _other_angles(folder: Path) -> None:
    _write_table(folder, [_row(SMALL[0])], {**climbs.campaign_record(), "angles_deg": [25.0, 30.0]})


def _other_software(folder: Path) -> None:
    record = climbs.campaign_record()
    _write_table(folder, [_row(SMALL[0])], {**record, "versions": {**record["versions"], "numpy": "0.0"}})


def _unknown_software(folder: Path) -> None:
    _write_table(folder, [_row(SMALL[0])], climbs.campaign_record(known_versions=False))


@pytest.mark.parametrize(("make", "message"), [
    (_bad_key_table, "line 3 has no valid task (case 'thesis_default', angle_deg 'abc'"),
    (_other_columns, "is not a table of this version (its columns are a,b...); it is not a validate-climb table"),
    (_not_text, "is not a table of this version"),
    (_other_joint_angles, "line 2 holds case 'thesis_default' at joint angles 50, 45, -45, -45 deg, not this "
                          "campaign's 45, 45, -45, -45"),
    (_no_record, "has no climbs.json beside it"),
    (_other_platform, "holds driven climbs of other built-in platform description (platform_sha256 0000"),
    (_other_angles, "holds driven climbs of other slope angles (angles_deg [25.0, 30.0])"),
    (_other_software, "holds driven climbs simulated with other library versions (numpy 0.0 (now"),
    (_unknown_software, "simulated with other library versions (the campaign recorded none)"),
], ids=["bad key", "other columns", "not text", "other joint angles", "no record", "other platform",
        "other angles", "other software", "unknown software"])
def test_a_climb_table_of_another_campaign_is_refused(tmp_path: Path, small, make, message: str) -> None:
    """A ``validate-climb`` table whose rows or columns do not read back, or that belongs to
    another campaign (record missing or different, other joint angles for a case, other
    library versions when climbs are to be added) is refused in one line naming the file
    or folder, and nothing is simulated."""
    make(tmp_path)
    with pytest.raises(InputError) as info:
        climbs.run_campaign(tmp_path, 1)
    assert message in str(info.value) and "\n" not in str(info.value)
    assert small == []


def test_a_finished_campaign_of_unrecorded_versions_is_studied_again(tmp_path: Path, small) -> None:
    """A finished campaign whose record names no versions (as the committed one) is read
    back for its study: only adding climbs to it is refused."""
    path = _write_table(tmp_path, [_row(c) for c in SMALL], climbs.campaign_record(known_versions=False))
    assert climbs.run_campaign(tmp_path, 1) == SMALL
    assert small == [] and _keys(path) == [c.key() for c in SMALL]


def test_repair_drops_an_edited_climb_and_simulates_it_again(tmp_path: Path, small) -> None:
    """A row edited after the run (its digest no longer matches) is refused naming the
    line and ``--repair``; with ``repair`` it is dropped and its climb simulated again."""
    path = _write_table(tmp_path, [_row(c) for c in SMALL])
    lines = path.read_bytes().split(b"\n")
    lines[2] = lines[2].replace(b",0.1,", b",0.2,")
    path.write_bytes(b"\n".join(lines))
    with pytest.raises(InputError, match="line 3 does not match its row_sha256.*--repair"):
        climbs.run_campaign(tmp_path, 1)
    climbs.run_campaign(tmp_path, 1, repair=True)
    assert small == [SMALL[1].key()]
    assert sorted(_keys(path)) == sorted(c.key() for c in SMALL)
    assert list(climbs.read_campaign(path, SMALL)["height_gain_m"]) == [0.1] * len(SMALL)


def test_the_committed_climb_tables_read_back_as_finished_campaigns() -> None:
    """The committed tables (results/validation/driven_indicator/) are whole tables of their
    campaigns, with their records: every row valid, none to repair."""
    folder = Path(__file__).resolve().parents[1] / "results" / "validation" / "driven_indicator"
    for path, cases in ((folder / "climbs.csv", 103), (folder / "heldout" / "climbs.csv", 50)):
        record = table_.read_record(path.with_name(table_.RECORD_NAME))
        assert {k: v for k, v in record.items() if k != "versions"} == {
            k: v for k, v in climbs.campaign_record().items() if k != "versions"}
        data = path.read_bytes()
        rows, bad = parse(path, data, table_.schema({}, climbs.PROTOCOLS))
        assert bad == [] and len(rows) == cases * 18 and data.endswith(b"\n")


def test_the_climb_report_goes_one_folder_up_from_dot(tmp_path: Path, monkeypatch, run_cli) -> None:
    """``validate-climb --output .`` writes its report in the parent folder, as for any
    folder named (the parent of ``.`` was ``.`` itself: the report landed beside the climbs)."""
    import admissible_energy.studies.validation.driven_indicator as indicator

    studied = []
    monkeypatch.setattr(climbs, "run_campaign", lambda out, n, workers, first=0, repair=False: [])
    monkeypatch.setattr(climbs, "read_campaign", lambda path, campaign: None)
    monkeypatch.setattr(indicator, "run_study", lambda out, df, held: studied.append(out))
    (tmp_path / "d").mkdir()
    monkeypatch.chdir(tmp_path / "d")
    run = run_cli(["validate-climb", "--configurations", "1", "--held-out", "0", "--output", "."])
    assert run.code == 0, run.err
    assert studied == [tmp_path / "d"]
    assert f"report {tmp_path / 'driven_indicator.md'}" in run.out


def test_the_optimised_climbs_resume_after_a_torn_line(tmp_path: Path, monkeypatch) -> None:
    """``optimised.csv`` is a results table: a run killed mid-line leaves a torn last line,
    and the next run optimises and climbs again only the optimum that lost a climb; a
    finished table is read back as it is, nothing optimised."""
    from types import SimpleNamespace

    import admissible_energy.optim.solve as solve
    from admissible_energy.studies.validation.driven_indicator import optimised_climbs

    optimised = []

    def optimise(platform, objective, angle, indicator):
        optimised.append((round(math.degrees(angle), 6), indicator))
        return SimpleNamespace(q_rad=[math.radians(45)] * 4, value_J=1.0)

    monkeypatch.setattr(solve, "optimise", optimise)
    monkeypatch.setattr(climbs, "simulate", _row)
    df = optimised_climbs(tmp_path)
    assert len(df) == 2 * 3 * 2 * 3 * 2 and len(optimised) == 12  # margins x angles x indicators x frictions x protocols
    path = tmp_path / "optimised.csv"
    whole = path.read_bytes()
    path.write_bytes(whole[:-30])
    again = optimised_climbs(tmp_path)
    assert optimised[12:] == [(40.0, "climb")] and path.read_bytes() == whole
    assert again.equals(df) and DIGEST_COLUMN not in again.columns
    optimised_climbs(tmp_path)
    assert len(optimised) == 13


# --- the like-for-like climbs ------------------------------------------------------------------------------


class _Simulated(Exception):
    """Raised by a stand-in simulation: the cached climb was not used."""


def _plant_like_for_like(raw: Path, summary: str, signals: bytes, version: str | None = None) -> None:
    """A row of the like-for-like table for thesis_max at 25 deg, its signals file ``signals``
    (with the matching digest)."""
    import hashlib

    from admissible_energy import __version__
    from admissible_energy.studies.validation import like_for_like_table as lt

    raw.mkdir(parents=True, exist_ok=True)
    (raw / "thesis_max_25.npz").write_bytes(signals)
    row = {"name": "thesis_max", "angle_deg": 25.0, "version": version or __version__,
           "signals_sha256": hashlib.sha256(signals).hexdigest(), "summary_json": summary}
    schema = lt.schema(raw, {})
    (raw / lt.TABLE_NAME).write_bytes(header(schema) + format_line(schema, row))


_SUMMARY = json.dumps({"E_after_J": 1.0, "U_g_J": 1.0, "W_f_run_J": 1.0,
                       "prediction": {"Ta_J": 1.0, "Ta_com_J": 1.0, "Ta_ul_J": 1.0, "T_post_locked_J": 1.0}})


@pytest.mark.parametrize(("summary", "signals", "version"), [
    ("{not json", None, None),
    ("[1, 2]", None, None),
    (_SUMMARY, b"PK\x03\x04 not a zip archive", None),
    (_SUMMARY, None, "0.0.1"),
    (_SUMMARY, None, None),
], ids=["not json", "not a table", "signals not an archive", "other version", "signals changed"])
def test_an_unreadable_cached_like_for_like_climb_is_simulated_again(tmp_path: Path, monkeypatch, summary: str,
                                                                     signals: bytes | None,
                                                                     version: str | None) -> None:
    """A cached climb of ``validate --like-for-like`` whose row or signals do not read back
    (summary not JSON or not a table, signals not an archive or not the ones recorded, a
    row of another toolkit version) is simulated again, not a traceback."""
    import admissible_energy.dynamics.simulation.climb as climb
    from admissible_energy.studies.validation.like_for_like import simulate_case

    def stand_in(*args, **kwargs):
        raise _Simulated

    monkeypatch.setattr(climb, "simulate_climb", stand_in)
    _plant_like_for_like(tmp_path, summary, signals or _valid_signals(tmp_path), version)
    if summary == _SUMMARY and signals is None and version is None:  # signals changed after the row
        (tmp_path / "thesis_max_25.npz").write_bytes(_valid_signals(tmp_path / "other", 2.0))
    with pytest.raises(_Simulated):
        simulate_case("thesis_max", 25.0, tmp_path)


def _valid_signals(folder: Path, scale: float = 1.0) -> bytes:
    """The bytes of a loadable signals file (a tiny made-up climb)."""
    import dataclasses

    import numpy as np

    from admissible_energy.dynamics.simulation.signals import ClimbSignals

    folder.mkdir(parents=True, exist_ok=True)
    scalars = ("mass_kg", "pitch_inertia_kg_m2", "t_impact_s")
    signals = ClimbSignals(**{f.name: scale if f.name in scalars else np.zeros(3) + scale
                              for f in dataclasses.fields(ClimbSignals)})
    signals.save(folder / "s.npz")
    return (folder / "s.npz").read_bytes()


def test_a_cached_like_for_like_climb_is_read_back_not_simulated(tmp_path: Path, monkeypatch) -> None:
    """A row that reads back, of this version, its signals as recorded, is the climb: no
    simulation, its summary and signals as written."""
    import admissible_energy.dynamics.simulation.climb as climb
    from admissible_energy.studies.validation.like_for_like import simulate_case

    monkeypatch.setattr(climb, "simulate_climb", lambda *a, **k: (_ for _ in ()).throw(_Simulated()))
    _plant_like_for_like(tmp_path, _SUMMARY, _valid_signals(tmp_path / "s"))
    case = simulate_case("thesis_max", 25.0, tmp_path)
    assert case.summary == json.loads(_SUMMARY) and case.indicators["T_a"] == 1.0


def test_a_like_for_like_signals_file_without_its_row_is_simulated_again(tmp_path: Path, monkeypatch) -> None:
    """A run stopped after a climb's signals file was written but before its row leaves a
    file no row names: the climb is simulated again (the file alone is not a climb)."""
    import admissible_energy.dynamics.simulation.climb as climb
    from admissible_energy.studies.validation.like_for_like import simulate_case

    monkeypatch.setattr(climb, "simulate_climb", lambda *a, **k: (_ for _ in ()).throw(_Simulated()))
    _plant_like_for_like(tmp_path, _SUMMARY, _valid_signals(tmp_path / "s"))
    (tmp_path / "thesis_min_25.npz").write_bytes((tmp_path / "thesis_max_25.npz").read_bytes())
    assert simulate_case("thesis_max", 25.0, tmp_path).summary == json.loads(_SUMMARY)
    with pytest.raises(_Simulated):
        simulate_case("thesis_min", 25.0, tmp_path)
