"""The cache of the like-for-like study's climbs: a results table, and a signals file per row.

``like_for_like_raw/climbs.csv`` is a :class:`studies.infra.results_table.ResultsTable` (one
fsync-ed line per finished climb, a torn last line dropped, row digests). A row holds the
climb's summary (:meth:`dynamics.simulation.result.ClimbResult.summary`, as JSON), the
toolkit version that simulated it, and the SHA-256 of its signals file
(``<case>_<angle>.npz``, :class:`dynamics.simulation.signals.ClimbSignals`, too large for a
row). The file is written atomically before its row is appended: a run stopped between the
two leaves a file without a row, simulated again; a row is never without its file.

A row counts only if its summary reads back, it was simulated by this toolkit version, and
its signals file has the recorded digest and loads; otherwise it is a bad row, which the
study drops and simulates again (the climbs are deterministic, so a cache is never refused).
"""

from __future__ import annotations

import hashlib
import json
import zipfile
from pathlib import Path
from typing import Hashable, Mapping

from admissible_energy.dynamics.simulation.signals import ClimbSignals

from admissible_energy.studies.infra.results_table import RowError, TableSchema

TABLE_NAME = "climbs.csv"
#: Columns of the table, in order (the table adds its digest column).
COLUMNS = ("name", "angle_deg", "version", "signals_sha256", "summary_json")
#: The summary's indicators the study reads (``prediction``), J.
PREDICTION_KEYS = ("Ta_J", "Ta_com_J", "Ta_ul_J", "T_post_locked_J")
#: The summary's energies the study reads, J.
SUMMARY_KEYS = ("E_after_J", "U_g_J", "W_f_run_J")


def climb_key(name: str, angle_deg: float | str) -> tuple[str, float]:
    """The identity of a climb in the table: configuration and slope angle, degrees."""
    return (name, round(float(angle_deg), 6))


def signals_path(raw: Path, name: str, angle_deg: float) -> Path:
    """The signals file of a climb in the folder ``raw``."""
    return raw / f"{name}_{float(angle_deg):g}.npz"


def file_sha256(path: Path) -> str:
    """SHA-256 (hexadecimal) of a file's bytes."""
    return hashlib.sha256(path.read_bytes()).hexdigest()


def schema(raw: Path, loaded: dict[Hashable, ClimbSignals]) -> TableSchema:
    """The table's schema in ``raw``; every row that passes its check leaves its loaded
    signals in ``loaded`` by :func:`climb_key`."""

    def key(row: Mapping[str, str]) -> Hashable:
        if not row["name"]:
            raise ValueError("no configuration name")
        return climb_key(row["name"], row["angle_deg"])

    def check(row: Mapping[str, str]) -> None:
        loaded[key(row)] = check_row(raw, row)

    return TableSchema(COLUMNS, key, check, "delete the folder like_for_like_raw to simulate its climbs again")


def check_row(raw: Path, row: Mapping[str, str]) -> ClimbSignals:
    """The signals of a row read back; :class:`RowError` if the row does not count."""
    from admissible_energy import __version__

    if row["version"] != __version__:
        raise RowError(f"was simulated by version {row['version'][:40]!r} of the toolkit, not {__version__!r}")
    try:
        summary = json.loads(row["summary_json"])
        prediction = summary["prediction"]
        for name in SUMMARY_KEYS:
            float(summary[name])
        for name in PREDICTION_KEYS:
            float(prediction[name])
    except (ValueError, TypeError, KeyError):
        raise RowError("has a summary that does not read back") from None
    path = signals_path(raw, row["name"], float(row["angle_deg"]))
    try:
        if file_sha256(path) != row["signals_sha256"]:
            raise RowError(f"names signals {path.name!r} whose SHA-256 is not the one recorded")
        return ClimbSignals.load(path)
    except (OSError, ValueError, KeyError, TypeError, AttributeError, EOFError, zipfile.BadZipFile):
        raise RowError(f"names signals {path.name!r} that cannot be read") from None
