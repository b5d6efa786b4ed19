"""The table of the driven-climb campaign: its rows, their checks, and the record a resume must match.

``climbs.csv`` is a :class:`studies.infra.results_table.ResultsTable` (one fsync-ed line per
finished climb, a torn last line dropped, row digests, ``--repair``). A row is keyed on
(case, angle, friction, protocol). ``climbs.json`` beside it records what the climbs were
simulated with: the SHA-256 of the built-in platform and simulation parameters, the
campaign's angles, frictions and protocols, and the library versions. A run into a folder
whose record differs, or whose table has no record, is refused: its climbs and the new
ones would mix. Climbs are added only under the versions recorded (a finished campaign
can still be studied again under others).
"""

from __future__ import annotations

import hashlib
import json
import math
from pathlib import Path
from typing import Hashable, Iterable, Mapping

from admissible_energy.dynamics.errors import InputError

from admissible_energy.studies.infra.atomic import write_text
from admissible_energy.studies.infra.results_table import RowError, TableSchema, finite_cell

TABLE_NAME = "climbs.csv"
RECORD_NAME = "climbs.json"
#: Version of the record's layout.
RECORD_FORMAT = 1
#: Columns of the table, in order (the table adds its digest column).
COLUMNS = ("case", "RE_deg", "RS_deg", "FS_deg", "FE_deg", "angle_deg", "friction", "protocol", "status", "outcome",
           "height_gain_m", "U_g_J", "W_f_J", "speed_m_s", "Ta_J", "error")
JOINT_COLUMNS = ("RE_deg", "RS_deg", "FS_deg", "FE_deg")
#: Numbers a climb without failure (status ``ok``) must carry, finite.
OK_NUMBERS = ("height_gain_m", "U_g_J", "W_f_J", "speed_m_s", "Ta_J")
#: Rounding of the key's angle (deg) and friction: the campaign's values are exact to it.
KEY_DIGITS = 6
HINT = "it is not a validate-climb table of this version; use a new --output"

ClimbKey = tuple[str, float, float, str]


def climb_key(case: str, angle_deg: float, friction: float, protocol: str) -> ClimbKey:
    """The identity of a climb in the table."""
    return (case, round(angle_deg, KEY_DIGITS), round(friction, KEY_DIGITS), protocol)


def row_key(row: Mapping[str, str], protocols: Iterable[str]) -> ClimbKey:
    """The key of a row read back; ``ValueError`` naming the cells if it has none."""
    try:
        values = (float(row["angle_deg"]), float(row["friction"]))
    except ValueError:
        values = (math.nan, math.nan)
    if not all(math.isfinite(v) for v in values) or not row["case"] or row["protocol"] not in tuple(protocols):
        raise ValueError(f"case {row['case'][:40]!r}, angle_deg {row['angle_deg'][:40]!r}, friction "
                         f"{row['friction'][:40]!r}, protocol {row['protocol'][:40]!r}")
    return climb_key(row["case"], values[0], values[1], row["protocol"])


def check_row(row: Mapping[str, str], configurations: Mapping[str, tuple[float, ...]]) -> None:
    """A row's joint angles are finite (and its case's, for a case of ``configurations``,
    deg); a climb without failure has its numbers; a failed one its message."""
    q = tuple(finite_cell(row, c) for c in JOINT_COLUMNS)
    expected = configurations.get(row["case"])
    if expected is not None and any(abs(a - b) > 10.0 ** -KEY_DIGITS for a, b in zip(q, expected)):
        shown = ", ".join(f"{v:g}" for v in q)
        raise RowError(f"holds case {row['case']!r} at joint angles {shown} deg, not this campaign's "
                       f"{', '.join(f'{v:g}' for v in expected)} (a table of another campaign)")
    if not row["status"]:
        raise RowError("has no status")
    if row["status"] == "ok":
        for column in OK_NUMBERS:
            finite_cell(row, column)
    elif not row["error"].strip():
        raise RowError(f"has status {row['status'][:40]!r} but no error message")


def schema(configurations: Mapping[str, tuple[float, ...]], protocols: Iterable[str]) -> TableSchema:
    """The table's schema for a campaign of ``configurations`` (case -> joint angles, deg)."""
    protocols = tuple(protocols)
    configurations = dict(configurations)

    def key(row: Mapping[str, str]) -> Hashable:
        return row_key(row, protocols)

    return TableSchema(COLUMNS, key, lambda row: check_row(row, configurations), HINT)


def campaign_record(angles_deg: Iterable[float], frictions: Iterable[float], protocols: Iterable[str],
                    versions: dict[str, str] | None) -> dict:
    """What the campaign's climbs are simulated with (JSON-ready); ``versions`` ``None``: unknown."""
    from admissible_energy.dynamics.platform import default_platform_path
    from admissible_energy.dynamics.simulation.parameters import default_parameters_path

    def digest(path: Path) -> str:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()

    return {"format": RECORD_FORMAT, "platform_sha256": digest(default_platform_path()),
            "simulation_parameters_sha256": digest(default_parameters_path()),
            "angles_deg": list(angles_deg), "frictions": list(frictions), "protocols": list(protocols),
            "versions": versions}


#: Fields a resumed campaign must match, with what each is called in a refusal.
_MATCHED = (("platform_sha256", "built-in platform description"),
            ("simulation_parameters_sha256", "built-in simulation parameters"),
            ("angles_deg", "slope angles"), ("frictions", "slope frictions"), ("protocols", "protocols"))


def check_or_record(out: Path, record: dict) -> None:
    """Write ``record`` to ``out/climbs.json`` for a new campaign, or check a resumed one against it.

    Raises
    ------
    InputError
        If the folder's table has no readable record, or the record differs.
    """
    path, table = out / RECORD_NAME, out / TABLE_NAME
    if not path.exists():
        if table.exists() and table.stat().st_size:
            raise InputError(f"{str(table)!r} has no {RECORD_NAME} beside it, so what its climbs were simulated with "
                             "is unknown; use a new --output (or restore the record)")
        write_text(path, json.dumps(record, indent=2) + "\n")
        return
    old = read_record(path)
    for field, what in _MATCHED:
        if old.get(field) != record[field]:
            shown = str(old.get(field))[:40]
            raise InputError(f"--output {str(out)!r} holds driven climbs of other {what} ({field} {shown}); "
                             "their climbs and new ones would mix: use a new --output")


def read_record(path: Path) -> dict:
    """The record at ``path``; an :class:`InputError` if it is not one."""
    try:
        old = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError, UnicodeDecodeError):
        old = None
    if not (isinstance(old, dict) and old.get("format") == RECORD_FORMAT):
        raise InputError(f"{str(path)!r} is not a validate-climb record of this version; use a new --output")
    return old


def check_versions(out: Path, now: dict[str, str]) -> None:
    """Refuse to add climbs to a campaign simulated with other library versions."""
    from admissible_energy.studies.infra.provenance import version_changes

    differ = version_changes(read_record(out / RECORD_NAME).get("versions"), now, "campaign")
    if differ is None:
        return
    raise InputError(f"--output {str(out)!r} holds driven climbs simulated with other library versions ({differ}); "
                     "their climbs and new ones would mix: use a new --output")


#: Columns of the optimised climbs' table (``optimised.csv``): a climb row, then the optimum it climbs from.
OPTIMISED_COLUMNS = ("case", "angle_deg", "friction", "protocol", *JOINT_COLUMNS, "status", "outcome",
                     "height_gain_m", "U_g_J", "W_f_J", "speed_m_s", "Ta_J", "error", "indicator", "margin",
                     "value_J")


def optimised_key(row: Mapping[str, str], protocols: Iterable[str]) -> tuple:
    """The key of an optimised climb: collision margin, indicator, then its climb's key."""
    if not row["margin"] or not row["indicator"]:
        raise ValueError(f"margin {row['margin'][:40]!r}, indicator {row['indicator'][:40]!r}")
    return (row["margin"], row["indicator"], *row_key(row, protocols))


def optimised_schema(protocols: Iterable[str]) -> TableSchema:
    """The schema of ``optimised.csv``: a climb row (checked as the campaign's) and the optimum's value, J."""
    protocols = tuple(protocols)

    def check(row: Mapping[str, str]) -> None:
        check_row(row, {})
        finite_cell(row, "value_J")

    return TableSchema(OPTIMISED_COLUMNS, lambda row: optimised_key(row, protocols), check, HINT)
