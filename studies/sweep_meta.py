"""What a sweep is: the record in ``DIR/sweep.json`` that a resumed sweep must match.

A sweep's rows mean something only together with the arguments that define its grid and
its problem: the platform description (SHA-256 of its TOML text), the obstacle angles,
the link lengths, the objectives, the indicator, the number of starts (``null`` without
``--starts``: the grid search) and the search that ran (so that rows of the grid search
and of a multistart are never mixed in one table), and the versions
of the toolkit and the solvers (:func:`studies.infra.provenance.versions`). The record is
written before the first row; a later run into the same directory must give the same
record, or it is refused with the first field that differs. A results table without its
record (deleted, unreadable, not a record) is refused too: nothing could tell which
sweep its rows belong to. Once a run has written its rows, the table and the record enter
the folder's ``manifest.json`` (:func:`record_in_manifest`), for the planar and the 3-D
robot sweep alike.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

from admissible_energy.dynamics.errors import InputError

from admissible_energy.studies.infra import manifest
from admissible_energy.studies.infra.atomic import write_text
from admissible_energy.studies.infra.provenance import versions

if TYPE_CHECKING:
    from .sweep import SweepSpec

META_NAME = "sweep.json"
#: Version of the record's layout.
FORMAT = 3
#: How a multistart sweep (``--starts``) searches, recorded: rows of another search are not mixed in.
SEARCH = "lines of rising angle per lengths and objective; after the first point, the previous optimum and the screened starts"


def grid_search_text() -> str:
    """How a sweep without ``--starts`` searches: every point the default grid search of
    :func:`optim.solve.optimise`, its size included (another size is another search)."""
    from admissible_energy.optim.search import DEFAULT_SEARCH as S

    return (f"every point the grid search: {S.per_axis}^4 joint grid, at most {S.polishes} polishes, "
            f"stop when {S.agreeing} agree")
#: Fields of the grid, in the order they are compared, with the option that sets each.
GRID_OPTIONS = (
    ("angles_deg", "--angles"),
    ("upper_links_m", "--upper-link"),
    ("lower_links_m", "--lower-link"),
    ("objectives", "--objective"),
    ("indicator", "--indicator"),
    ("starts", "--starts"),
    ("search", "a search of another version of the toolkit:"),
)


def sweep_record(spec: "SweepSpec", toml: str, platform_name: str) -> dict[str, Any]:
    """The record of a sweep: format, platform, grid and software versions (JSON-ready)."""
    return {
        "format": FORMAT,
        "platform": {
            "name": platform_name,
            "source": spec.platform_path or "built-in",
            "sha256": hashlib.sha256(toml.encode("utf-8")).hexdigest(),
        },
        "grid": {
            "angles_deg": list(spec.angles_deg),
            "upper_links_m": list(spec.upper_links_m),
            "lower_links_m": list(spec.lower_links_m),
            "objectives": list(spec.objectives),
            "indicator": spec.indicator,
            "starts": None if spec.n_starts is None else int(spec.n_starts),
            "search": grid_search_text() if spec.n_starts is None else SEARCH,
        },
        "versions": versions(),
    }


def check_or_record(out: Path, table: Path, record: dict[str, Any], meta_name: str = META_NAME,
                    options: tuple[tuple[str, str], ...] = GRID_OPTIONS) -> None:
    """Write ``record`` to ``out/<meta_name>`` for a new sweep, or check a resumed one against it.

    Parameters
    ----------
    out, table
        The sweep's folder and its results table.
    record
        What defines the sweep: ``format``, ``platform`` (with its ``sha256``), ``grid``
        and ``versions`` (:func:`sweep_record` for the planar sweep).
    meta_name
        File name of the record in ``out``.
    options
        ``(grid field, command-line option)`` of every grid field, in the order compared.

    Raises
    ------
    InputError
        If the directory's table has no readable record, or its record differs.
    """
    path = out / meta_name
    if not table.exists():
        write_text(path, json.dumps(record, indent=2) + "\n")
        return
    old = _read(path, table)
    _compare(out, old, record, options)


def sweep_identity(record: dict[str, Any]) -> dict[str, str]:
    """The platform a sweep's files were computed for, as the manifest names it: the name
    and SHA-256 of its record's platform (:func:`studies.infra.manifest.platform_identity`)."""
    return {"name": record["platform"]["name"], "sha256": record["platform"]["sha256"]}


def record_in_manifest(out: Path, table: Path, record: dict[str, Any], meta_name: str = META_NAME,
                       command: str = "admissible sweep") -> dict[str, str]:
    """Enter a sweep's results table and its record (``out/<meta_name>``) into the folder's
    manifest, under the platform of ``record``; returns that platform's identity (for the
    figures drawn from the table).

    Run under the table's lock, after the run's rows are written, so that the digests are
    those of the finished files.
    """
    identity = sweep_identity(record)
    manifest.record(out, [table, out / meta_name], command, identity)
    return identity


def _read(path: Path, table: Path) -> dict[str, Any]:
    if not path.exists():
        raise InputError(f"{str(table)!r} has no {path.name} beside it, so the sweep its rows belong to is unknown; "
                         "use a new --output directory (or restore the record)")
    try:
        old = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError, UnicodeDecodeError):
        old = None
    if not (isinstance(old, dict) and old.get("format") == FORMAT and isinstance(old.get("grid"), dict)
            and isinstance(old.get("platform"), dict)):
        raise InputError(f"{str(path)!r} is not a sweep record of this version; use a new --output directory")
    return old


def _compare(out: Path, old: dict[str, Any], new: dict[str, Any], options: tuple[tuple[str, str], ...]) -> None:
    where = f"--output {str(out)!r} holds a sweep"
    if old["platform"].get("sha256") != new["platform"]["sha256"]:
        raise InputError(
            f"{where} of another platform description ({old['platform'].get('source')}, sha256 "
            f"{str(old['platform'].get('sha256'))[:12]}); use the same --platform or a new --output")
    for field, option in options:
        # A field a grid does not use (a 3-D sweep without --param) is absent from its record.
        if old["grid"].get(field) != new["grid"].get(field):
            raise InputError(f"{where} with {option} {_shown(old['grid'].get(field))}, not "
                             f"{_shown(new['grid'].get(field))}; resume with the same arguments or use a new --output")
    if old.get("versions") != new["versions"]:
        before = old.get("versions") or {}
        changed = sorted(k for k in new["versions"] if before.get(k) != new["versions"][k])
        name = changed[0] if changed else "versions"
        # A record from before the toolkit's distribution name was admissible-energy holds
        # its version under the old name.
        shown = (f"{name} {before[name]}" if name in before else
                 f"admissible {before['admissible']}" if name == "admissible-energy" and "admissible" in before else
                 f"no recorded {name}")
        raise InputError(f"{where} computed with {shown}, not {name} {new['versions'].get(name)}; resume with the "
                         "same software or use a new --output")


def _shown(value: Any) -> str:
    if value is None:  # --starts not given: the grid search
        return "not given (the grid search)"
    if isinstance(value, list):
        text = ",".join(f"{v:g}" if isinstance(v, float) else str(v) for v in value)
        return text if len(text) <= 60 else text[:57] + "..."
    return str(value)
