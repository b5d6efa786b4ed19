"""An append-only CSV table of results, one line per finished task, safe to resume.

Every line is written with one ``write`` call on a file opened for appending and then
``fsync``-ed, so a killed run leaves at worst one partial last line. Opening the table
again drops such a line (rewriting the file atomically) and returns the finished rows,
so a rerun skips them and never writes a task twice. A lock file keeps two runs from
appending to the same table at once.

Every line ends in :data:`DIGEST_COLUMN`, the SHA-256 of the line's other cells as
written. Every line read back is checked before it counts as finished: UTF-8, at most
:data:`MAX_LINE_BYTES`, the right number of fields, cells that match its digest (a value
edited after the run, such as a ``value_J``, is found), a task of this run, not
repeated, and whatever the table's row check demands (for example finite numbers in an
optimal row). A table whose header has no digest column (written before rows carried
one) is read without that check and appended to in its own format. A bad line is a one-line :class:`dynamics.errors.InputError` naming the file and
line number; with ``repair=True`` bad lines are dropped instead (the file rewritten
atomically without them), so their tasks run again.
"""

from __future__ import annotations

import contextlib
import csv
import dataclasses
import hashlib
import io
import math
import os
from pathlib import Path
from typing import Callable, Hashable, Mapping, Sequence

from admissible_energy.dynamics.errors import InputError, RunError

from .atomic import atomic_path

#: Longest line accepted when a table is read back, bytes (a row is well under 1 kB).
MAX_LINE_BYTES = 20_000
#: The last column of every line: :func:`row_digest` of its other cells.
DIGEST_COLUMN = "row_sha256"

Row = dict[str, str]


class RowError(ValueError):
    """A row read back is not a valid row of its table; the message says why."""


def finite_cell(row: Mapping[str, str], column: str) -> float:
    """The cell ``column`` of a row read back as a finite number; a :class:`RowError` if it is not."""
    try:
        value = float(row[column])
    except ValueError:
        raise RowError(f"has {column} {row[column][:40]!r}, not a number") from None
    if not math.isfinite(value):
        raise RowError(f"has {column} {row[column][:40]!r}, not a finite number")
    return value


@dataclasses.dataclass(frozen=True)
class TableSchema:
    """What a table holds and how its rows are checked.

    Attributes
    ----------
    columns
        Column names, in file order.
    key
        The task key of a row (raises :class:`RowError` or ``ValueError`` if it has none).
    check
        Further checks of a row read back; raises :class:`RowError` with the reason.
    hint
        What to tell the user when a table of another version is found.
    """

    columns: tuple[str, ...]
    key: Callable[[Mapping[str, str]], Hashable]
    check: Callable[[Mapping[str, str]], None] = lambda row: None
    hint: str = "use a new --output directory"


def format_line(schema: TableSchema, row: Mapping[str, object], digest: bool = True) -> bytes:
    """One CSV line (UTF-8, ending in a newline) of a row, floats at full precision, with
    its :data:`DIGEST_COLUMN` (unless ``digest`` is false: a table without that column)."""
    cells = [cell(row.get(c, "")) for c in schema.columns]
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerow([*cells, row_digest(cells)] if digest else cells)
    return buf.getvalue().encode("utf-8")


def row_digest(cells: Sequence[str]) -> str:
    """SHA-256 (hexadecimal) of a row's cells as written, separated by the unit separator
    (a character no cell holds after :func:`cell`, which keeps the text of one line)."""
    return hashlib.sha256("\x1f".join(cells).encode("utf-8")).hexdigest()


def cell(value: object) -> str:
    """A value as the text of one CSV cell (one line; NaN and None empty)."""
    if value is None:
        return ""
    if isinstance(value, float):
        return "" if value != value else repr(float(value))
    return " ".join(str(value).splitlines())


class ResultsTable:
    """The results table of one run directory.

    Parameters
    ----------
    path
        The CSV file (created with its header if missing).
    schema
        Columns and row checks.
    tasks
        The keys of the tasks of this run; a row of any other task is a bad row. ``None``
        accepts any key.
    repair
        Drop bad rows instead of raising.
    locked
        Called once the lock is held, before the table is read (a run checks there that
        the folder holds its own work, with no other run able to change it meanwhile).

    Use as a context manager: entering takes the lock, repairs a partial last line and
    loads the finished rows (:attr:`rows`; the line numbers of dropped rows in
    :attr:`dropped`); :meth:`append` then writes rows; leaving releases the lock.
    """

    def __init__(self, path: str | Path, schema: TableSchema, tasks: set | None = None, repair: bool = False,
                 locked: Callable[[], None] | None = None) -> None:
        self.path = Path(path)
        self.schema = schema
        self.tasks = tasks
        self.repair = repair
        self._locked = locked
        self.rows: dict[Hashable, Row] = {}
        self.dropped: list[int] = []
        self._file: io.BufferedWriter | None = None
        self._lock: int | None = None
        self._failed = False
        self._digested = True  # whether the lines carry DIGEST_COLUMN (the file's header says)

    def __enter__(self) -> "ResultsTable":
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._lock = acquire_lock(self.path.with_name(f".{self.path.name}.lock"))
        try:
            if self._locked is not None:
                self._locked()
            self.rows = self._load()
            self._file = open(self.path, "ab", buffering=0)
            if self.path.stat().st_size == 0:
                self._write(header(self.schema))
        except BaseException:
            self.__exit__(None, None, None)
            raise
        return self

    def __exit__(self, *exc: object) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None
        if self._lock is not None:
            os.close(self._lock)
            self._lock = None

    def append(self, row: Mapping[str, object]) -> None:
        """Append one row (one write, then fsync) unless its task is already in the table."""
        self.append_all([row])

    def append_all(self, rows: Sequence[Mapping[str, object]]) -> None:
        """Append the rows whose tasks are not yet in the table, in one write and one fsync
        (a crash leaves whole lines: a torn last line is dropped when the table is read)."""
        new: dict[Hashable, tuple[Row, bytes]] = {}
        for row in rows:
            text = {c: cell(row.get(c, "")) for c in self.schema.columns}
            key = self.schema.key(text)
            if key not in self.rows and key not in new:
                new[key] = (text, format_line(self.schema, row, self._digested))
        if not new:
            return
        self._write(b"".join(line for _, line in new.values()))
        self.rows.update({key: text for key, (text, _) in new.items()})

    def _write(self, data: bytes) -> None:
        if self._file is None:
            raise RuntimeError("ResultsTable must be entered before writing")
        if self._failed:
            # The file may end in part of a line that self.rows does not hold: writing on
            # would glue a new line to it. A rerun reads the file afresh and resumes.
            raise RunError(f"{str(self.path)!r} is not written to again after a failed write; a rerun resumes "
                           "after the rows written so far")
        view = memoryview(data)
        try:
            while view:
                written = self._file.write(view)
                view = view[written:]
            os.fsync(self._file.fileno())
        except OSError as exc:
            self._failed = True
            raise RunError(f"{str(self.path)!r} could not be written: {exc.strerror or exc}; the rows written "
                           "so far are kept, and a rerun resumes after them") from None

    def _load(self) -> dict[Hashable, Row]:
        if not self.path.exists():
            return {}
        data = self.path.read_bytes()
        complete = data[: data.rfind(b"\n") + 1]
        self._digested = not complete or has_digests(complete, self.schema)
        rows, bad = parse(self.path, complete, self.schema, self.tasks, self.repair)
        if bad or complete != data:
            self.dropped = bad
            _rewrite_without(self.path, complete, bad)
        return rows


def header(schema: TableSchema) -> bytes:
    """The header line of a table (its columns, then :data:`DIGEST_COLUMN`)."""
    return (",".join((*schema.columns, DIGEST_COLUMN)) + "\n").encode("utf-8")


def has_digests(data: bytes, schema: TableSchema) -> bool:
    """Whether the table ``data`` (complete lines) has the digest column in its header."""
    first = data.split(b"\n", 1)[0].decode("utf-8", errors="replace").split(",")
    return first == [*schema.columns, DIGEST_COLUMN]


def parse(path: Path, data: bytes, schema: TableSchema, tasks: set | None = None,
          repair: bool = False) -> tuple[dict[Hashable, Row], list[int]]:
    """Rows of complete table lines ``data`` by task key, and the numbers of the bad lines.

    Raises
    ------
    InputError
        For a table of other columns, or (unless ``repair``) the first bad line.
    """
    if not data:
        return {}, []
    lines = data.split(b"\n")[:-1]
    digested = has_digests(data, schema)
    if not digested and lines[0].decode("utf-8", errors="replace").split(",") != list(schema.columns):
        shown = lines[0][:120].decode("utf-8", errors="replace")
        raise InputError(f"{str(path)!r} is not a table of this version (its columns are {shown}...); {schema.hint}")
    rows: dict[Hashable, Row] = {}
    first_line: dict[Hashable, int] = {}
    bad: list[int] = []
    for number, line in enumerate(lines[1:], start=2):
        try:
            key, row = _row(line, schema, tasks, digested)
            if key in rows:
                raise RowError(f"repeats the task of line {first_line[key]}")
        except RowError as exc:
            if not repair:
                raise InputError(f"{str(path)!r} line {number} {exc}; delete the line, or run again with --repair "
                                 "to drop bad lines and run their tasks again") from None
            bad.append(number)
            continue
        rows[key] = row
        first_line[key] = number
    return rows, bad


def _row(line: bytes, schema: TableSchema, tasks: set | None, digested: bool = True) -> tuple[Hashable, Row]:
    if len(line) > MAX_LINE_BYTES:
        raise RowError(f"has {len(line)} bytes, more than the {MAX_LINE_BYTES} a row can hold")
    try:
        text = line.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise RowError(f"is not UTF-8 text (byte {exc.start})") from None
    cells = next(csv.reader([text]), [])
    fields = len(schema.columns) + digested
    if len(cells) != fields:
        raise RowError(f"has {len(cells)} fields, expected {fields}")
    row = dict(zip(schema.columns, cells))
    try:
        key = schema.key(row)
    except (ValueError, KeyError) as exc:
        raise RowError(f"has no valid task ({exc})") from None
    if tasks is not None and key not in tasks:
        raise RowError("holds a task that is not part of this run's grid")
    schema.check(row)
    # Last: a row that is no valid row at all is named for what is wrong with it.
    if digested and cells[-1] != row_digest(cells[:-1]):
        raise RowError(f"does not match its {DIGEST_COLUMN} (a value was changed after the run wrote the row)")
    return key, row


def _rewrite_without(path: Path, data: bytes, bad: list[int]) -> None:
    """Rewrite the table atomically with the complete lines of ``data`` except ``bad``."""
    drop = set(bad)
    lines = data.split(b"\n")[:-1]
    kept = [line + b"\n" for number, line in enumerate(lines, start=1) if number not in drop]
    with atomic_path(path) as tmp:
        tmp.write_bytes(b"".join(kept))


def acquire_lock(path: Path) -> int:
    """An exclusive lock on ``path`` (created if needed), or an :class:`InputError` if held."""
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    with contextlib.suppress(ImportError):
        import fcntl

        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            raise InputError(f"another run is writing {str(path.parent)!r}; wait for it or use another --output") \
                from None
    return fd
