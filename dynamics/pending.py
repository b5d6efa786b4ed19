"""The record of a set of files being installed, and the reader's check against half a set.

A calibration writes a platform, its ensemble and two reports that belong together,
possibly in different folders. One rename is atomic for one file only, so the writer
(:mod:`studies.infra.file_set`) first commits the whole new set as a record,
``.pending-set.json``, in its results folder and puts an identical copy in every other
folder that receives a file of the set; only then does it replace the files, one by one,
and at the end it removes the copies and the record. A run killed in between leaves
some files new and some old, with the record beside them.

Every reader of a platform or an ensemble file calls :func:`refuse_half_written`: a file
whose folder holds a record naming it, while the set is partly installed, is not read (it
would be paired with files of another run). The command line completes such a set before
it reads it (:func:`studies.infra.file_set.complete_for_reading`), so any command sees the old
set or the new one, never a mixture. A set none of whose files is installed yet is the old
set, and one all of whose files are installed the new one: the library reads either as it
is.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
from pathlib import Path
from typing import Literal

from .errors import InputError

#: Name of the record in every folder that receives a file of the set.
PENDING_NAME = ".pending-set.json"
#: Largest record read, bytes (the set's texts: a platform, an ensemble and two reports).
MAX_RECORD_BYTES = 64 * 1024 * 1024


@dataclasses.dataclass(frozen=True)
class PendingFile:
    """One file of a pending set.

    Attributes
    ----------
    path
        Destination (absolute in a record).
    text
        Its complete new content (UTF-8).
    option
        The command-line option that named the destination, for error messages.
    """

    path: Path
    text: str
    option: str = ""

    def installed(self) -> bool:
        """Whether the destination already holds the new text."""
        try:
            data = self.path.read_bytes()
        except OSError:
            return False
        return hashlib.sha256(data).digest() == hashlib.sha256(self.text.encode("utf-8")).digest()


@dataclasses.dataclass(frozen=True)
class PendingSet:
    """A committed set of files, as its record holds it.

    Attributes
    ----------
    home
        The results folder whose manifest receives the set (its record is the commit point).
    command, platform
        What the manifest records for each file.
    files
        Every file of the set.
    """

    home: Path
    command: str
    platform: dict[str, str] | None
    files: tuple[PendingFile, ...]

    def folders(self) -> list[Path]:
        """Every folder holding a record of the set: the home folder first, then the folder
        each file really lies in (a file reached through a link is written where the link
        points, so its record lies there)."""
        home = real_folder(self.home)
        others = sorted({Path(os.path.realpath(f.path)).parent for f in self.files} - {home})
        return [home, *others]

    def state(self) -> Literal["old", "new", "mixed"]:
        """``"old"`` if no file holds its new text, ``"new"`` if every one does, else
        ``"mixed"``. (A file whose old and new texts agree counts as installed: such a set
        reads as begun, and completing it changes nothing that was read.)"""
        done = {f.installed() for f in self.files}
        if done == {True}:
            return "new"
        return "old" if done == {False} else "mixed"

    def to_json(self) -> str:
        """The text of the record (read back by :func:`read_record`)."""
        doc = {"home": str(self.home), "command": self.command, "platform": self.platform,
               "files": [{"path": str(f.path), "option": f.option, "text": f.text} for f in self.files]}
        return json.dumps(doc, indent=1) + "\n"


def record_in(folder: Path) -> Path:
    """Where the record of a pending set lies in ``folder``."""
    return Path(folder) / PENDING_NAME


def real_folder(folder: str | os.PathLike[str]) -> Path:
    """``folder`` with its links resolved."""
    return Path(os.path.realpath(folder))


def record_beside(path: str | os.PathLike[str]) -> Path:
    """Where the record of a set holding the file ``path`` lies: in the folder the file
    really lies in."""
    return record_in(real_folder(Path(os.path.realpath(path)).parent))


def read_record(path: Path, home: Path | None = None) -> PendingSet:
    """The pending set recorded in ``path``, checked to be a record the writer wrote.

    ``home``: the results folder for a record written before records named their home
    (default: the record's own folder).

    Raises
    ------
    InputError
        One line naming the record, if it is not one.
    """
    try:
        if path.stat().st_size > MAX_RECORD_BYTES:
            raise ValueError("too large")
        doc = json.loads(path.read_text(encoding="utf-8"))
        names = [f["path"] for f in doc["files"]] + [doc.get("home", "")]
        ok = (isinstance(doc["command"], str) and all(isinstance(n, str) and "\0" not in n for n in names)
              and all(isinstance(v, str) for f in doc["files"] for v in (f["path"], f["option"], f["text"]))
              and isinstance(doc.get("platform"), (dict, type(None))))
        # Every text must be writable as UTF-8 (JSON can carry lone surrogates, a file
        # cannot): encoding raises UnicodeError otherwise.
        for f in doc["files"] if ok else ():
            f["text"].encode("utf-8")
        files = tuple(PendingFile(Path(f["path"]), f["text"], f["option"]) for f in doc["files"])
        ok = ok and all(f.path.is_absolute() for f in files)
    except (OSError, ValueError, UnicodeError, KeyError, TypeError, AttributeError):
        ok = False
    if not ok:
        raise InputError(f"{str(path)!r} is not the record of a set of results files left by an interrupted run; "
                         "remove it")
    where = Path(doc["home"]) if doc.get("home") else (home or path.parent)
    return PendingSet(Path(os.path.abspath(where)), doc["command"], doc.get("platform"), files)


def pending_for(path: str | os.PathLike[str]) -> PendingSet | None:
    """The committed set that ``path`` belongs to, installed or not, or ``None`` if the
    file's folder holds no record naming it."""
    if "\0" in os.fspath(path):
        return None  # no file has such a name: reading it names the problem
    record = record_beside(path)
    if not record.is_file():
        return None
    pending = read_record(record)
    here = os.path.realpath(path)
    return pending if any(os.path.realpath(f.path) == here for f in pending.files) else None


def half_written(path: str | os.PathLike[str]) -> PendingSet | None:
    """The partly installed set that ``path`` belongs to, or ``None`` (also when none or
    all of the set's files are installed: the old set, or the new one, is whole)."""
    pending = pending_for(path)
    return pending if pending is not None and pending.state() == "mixed" else None


def refuse_half_written(path: str | os.PathLike[str], noun: str, error: type[InputError] = InputError) -> None:
    """Raise ``error`` if ``path`` belongs to a partly installed set (:func:`half_written`).

    Parameters
    ----------
    path
        The file about to be read.
    noun
        What it is ("platform", "ensemble"), for the message.
    error
        The error to raise: one line naming the file, the record and how to complete the set.
    """
    pending = half_written(path)
    if pending is not None:
        raise error(f"{noun} file {str(path)!r} belongs to a set of calibration files that an interrupted "
                    f"{pending.command!r} left half installed (record {str(record_beside(path))!r}); any "
                    "admissible command that reads it completes the set first")
