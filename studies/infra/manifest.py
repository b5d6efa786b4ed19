"""The manifest of a results folder: which command, platform and software produced each file.

A results folder collects the outputs of several commands (``table-5-1``, ``calibrate``,
``benchmark``...), each run at its own time, perhaps on another platform description.
``manifest.json`` beside them says, for every file written through :func:`record`, the
command, the platform (name and SHA-256 of its TOML text), the versions of the toolkit
and its solvers, and the SHA-256 of the file as written, so a reader can tell at once
whether a table and a figure come from the same platform, and whether a file was changed
after the run that wrote it. A file a command writes outside the folder (a calibrated
platform beside the built-in one) is entered by its path relative to the folder. The
manifest holds no times, so regenerating identical results leaves it unchanged.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
from pathlib import Path
from typing import Any, Iterator

from .atomic import write_text
from .provenance import versions

MANIFEST_NAME = "manifest.json"


def platform_identity(name: str, toml_text: str) -> dict[str, str]:
    """Name and SHA-256 of a platform description's TOML text."""
    return {"name": name, "sha256": hashlib.sha256(toml_text.encode("utf-8")).hexdigest()}


def platform_text(path: str | None) -> str:
    """The TOML text of the platform file ``path`` (``None``: the built-in platform)."""
    from admissible_energy.dynamics.platform import default_platform_path, read_platform_text

    return read_platform_text(Path(path) if path is not None else default_platform_path())


def record(folder: str | Path, files: list[str | Path], command: str, platform: dict[str, str] | None) -> None:
    """Enter ``files`` (already written) into the manifest of ``folder``.

    Parameters
    ----------
    folder
        The results folder holding the manifest.
    files
        Files to record, by path: a file in ``folder`` is entered by its name, one
        elsewhere (a calibrated platform written beside the built-in one) by its path
        relative to ``folder``.
    command
        The command that wrote them, e.g. ``"admissible table-5-1"``.
    platform
        :func:`platform_identity` of the platform they were computed for, or ``None``.
    """
    with locked(Path(folder)):
        record_locked(folder, files, command, platform)


def record_locked(folder: str | Path, files: list[str | Path], command: str, platform: dict[str, str] | None) -> None:
    """:func:`record`, for a caller that holds :func:`locked` on ``folder``."""
    folder = Path(folder)
    entries = read(folder)
    for file in files:
        path = Path(file)
        entries[entry_name(folder, path)] = {
            "command": command,
            "platform": platform,
            "versions": versions(),
            "sha256": hashlib.sha256(path.read_bytes()).hexdigest(),
        }
    text = json.dumps({"files": dict(sorted(entries.items()))}, indent=2) + "\n"
    write_text(folder / MANIFEST_NAME, text)


def entry_name(folder: Path, path: Path) -> str:
    """The manifest's name of ``path``: its name in ``folder``, else its relative path
    (which keeps the manifest the same on every machine), else its absolute path."""
    inside = os.path.realpath(folder)
    if os.path.realpath(path.parent) == inside:
        return path.name
    where = os.path.join(os.path.realpath(path.parent), path.name)
    try:
        return Path(os.path.relpath(where, inside)).as_posix()
    except ValueError:  # another drive
        return where


def read(folder: str | Path) -> dict[str, Any]:
    """The manifest's entries by file name (empty if there is none or it is unreadable)."""
    try:
        doc = json.loads((Path(folder) / MANIFEST_NAME).read_text(encoding="utf-8"))
    except (OSError, ValueError, UnicodeDecodeError):
        return {}
    files = doc.get("files") if isinstance(doc, dict) else None
    return dict(files) if isinstance(files, dict) else {}


def stale(folder: str | Path) -> list[str]:
    """Files of the manifest whose content no longer matches it (or that are gone)."""
    out = []
    for name, entry in read(folder).items():
        path = Path(folder) / name
        try:
            digest = hashlib.sha256(path.read_bytes()).hexdigest()
        except OSError:
            digest = ""
        if not isinstance(entry, dict) or entry.get("sha256") != digest:
            out.append(name)
    return out


@contextlib.contextmanager
def locked(folder: Path) -> Iterator[None]:
    """Hold an exclusive lock on the folder's manifest while it is rewritten (or, for a
    set of files, while they are installed: :mod:`studies.infra.file_set`)."""
    fd = os.open(folder / f".{MANIFEST_NAME}.lock", os.O_RDWR | os.O_CREAT, 0o644)
    try:
        with contextlib.suppress(ImportError):
            import fcntl

            fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)
