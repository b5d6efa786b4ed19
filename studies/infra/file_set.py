"""Several results files written as one set: after a kill at any moment, the old set or the new one.

``admissible calibrate`` writes a calibrated platform, its ensemble and two reports that
belong together, possibly in different folders (the platform and ensemble beside the
built-in ones, the reports in ``--output``). A rename is atomic for one file only, so
the set is committed through a record of the whole new set (:mod:`dynamics.pending`),
written atomically (:mod:`studies.infra.atomic`) before any file of the set is replaced:

1. the record, holding every file's destination and complete new text, is written into
   the results folder: the commit point. A run killed before it leaves every old file as
   it was (and the temporary file of the record, which the next write removes);
2. an identical copy of the record is written into every other folder that receives a
   file of the set, so that a reader of any file of the set finds it;
3. each file is written atomically, then the files are entered into the results folder's
   manifest (:mod:`studies.infra.manifest`);
4. the copies are removed, then the record.

A run killed between 1 and 4 leaves the record. Readers of a platform or an ensemble
refuse a file of a partly installed set (:func:`dynamics.pending.refuse_half_written`);
the command line completes the set before any command reads it
(:func:`complete_for_reading`), and so does the next :func:`write_set` or
:func:`finish_pending` on the results folder (``admissible calibrate`` calls it first).
Every command therefore reads the complete old set or the complete new one. The results
folder's manifest lock is held from the commit to the removal of the record, so two runs
never install into one folder at the same time.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Iterable, Sequence

from admissible_energy.dynamics.errors import InputError, RunError
from admissible_energy.dynamics.pending import (PENDING_NAME, PendingFile, PendingSet, pending_for, read_record,
                                                real_folder, record_beside, record_in)

from admissible_energy.studies.infra import atomic, manifest

__all__ = ["PENDING_NAME", "SetFile", "check_destinations", "complete_for_reading", "finish_pending", "write_set"]


#: One file of a set: destination, complete new text, the option that named it.
SetFile = PendingFile


def write_set(folder: str | Path, files: Sequence[SetFile], command: str, platform: dict[str, str] | None) -> None:
    """Write ``files`` as one set and enter them into the manifest of ``folder``.

    Parameters
    ----------
    folder
        The results folder: it holds the manifest and, while the set is installed, the
        record of the pending set.
    files
        The files of the set, each destination once.
    command, platform
        What :func:`studies.infra.manifest.record` enters for each file.

    Raises
    ------
    InputError
        If two files share a destination, or one is the manifest or the record.
    RunError
        If a file cannot be written once the set is committed (the record is kept, and
        the next run on ``folder`` completes the set).
    """
    folder = atomic.output_folder(folder)
    check_destinations(folder, [(f.path, f.option) for f in files])
    pending = PendingSet(Path(os.path.abspath(folder)), command, platform,
                         tuple(PendingFile(Path(os.path.abspath(f.path)), f.text, f.option) for f in files))
    with manifest.locked(folder):
        _finish(folder, [f.path for f in files])
        atomic.write_text(record_in(folder), pending.to_json())
        try:
            _install(pending)
        except KeyboardInterrupt:
            # The set is committed: an interrupt completes it before stopping.
            _install(pending)
            raise


def finish_pending(folder: str | Path, destinations: Sequence[Path] | None = None) -> list[Path]:
    """Complete the set a killed :func:`write_set` committed in ``folder``; the files written.

    ``destinations``: the files the completing run writes itself. A record naming any other
    file is refused: a record is text in a folder, which anyone could have put there (a
    copied results folder), and completing it must not write outside the run's own files.

    Raises
    ------
    InputError
        If the record of the pending set is not one that :func:`write_set` wrote, or names
        a file outside ``destinations``.
    RunError
        If a file of the set cannot be written (the record is kept).
    """
    folder = Path(folder)
    # A run killed while it wrote the record (before the commit) left only its temporary.
    atomic.remove_stale_temporaries(record_in(folder))
    if not record_in(folder).is_file():
        return []
    with manifest.locked(folder):
        return _finish(folder, destinations)


def complete_for_reading(paths: Iterable[str | os.PathLike[str]]) -> list[Path]:
    """Complete every committed set that one of ``paths`` belongs to (its record lies beside
    it), before a command reads them; the files written. (The library refuses to read a
    file of a partly installed set: :func:`dynamics.pending.refuse_half_written`.)

    A record found beside a file may complete its set only if every folder the set writes
    into holds the same record: a record copied or planted into one folder cannot write
    into another.

    Raises
    ------
    InputError
        If such a record is damaged, or names a folder that does not hold it.
    RunError
        If a file of the set cannot be written (the record is kept).
    """
    written: list[Path] = []
    for path in paths:
        pending = pending_for(path)
        if pending is None:
            continue
        beside = record_beside(path)
        text = beside.read_bytes()
        for where in pending.folders():
            if not _holds(where, text):
                raise InputError(f"{str(beside)!r} would write into {str(where)!r}, which does not hold the same "
                                 "record; remove the record to read the files as they are")
        with manifest.locked(pending.home):
            # The run that wrote the set may have finished it while this one waited for the lock.
            if _holds(pending.folders()[0], text):
                written += _install(pending)
    return written


def files_read_by(args: object) -> list[Path]:
    """The platform, ensemble and base files a parsed command line reads, defaults included
    (the files :func:`complete_for_reading` must see complete)."""
    from admissible_energy.dynamics.ensemble import default_ensemble_path
    from admissible_energy.dynamics.platform import default_platform_path

    paths = []
    if hasattr(args, "platform"):
        paths.append(Path(args.platform) if args.platform else default_platform_path())
    ensemble = getattr(args, "ensemble", None)
    if isinstance(ensemble, str):
        paths.append(Path(ensemble) if ensemble else default_ensemble_path())
    if getattr(args, "base", None):
        paths.append(Path(args.base))
    return paths


def _holds(folder: Path, text: bytes) -> bool:
    try:
        return record_in(folder).read_bytes() == text
    except OSError:
        return False


def _finish(folder: Path, destinations: Sequence[Path] | None = None) -> list[Path]:
    """:func:`finish_pending`, with the manifest lock held."""
    if not record_in(folder).is_file():
        return []
    pending = read_record(record_in(folder))
    if real_folder(pending.home) != real_folder(folder):
        raise InputError(f"{str(record_in(folder))!r} names {str(pending.home)!r} as its results folder, not the folder "
                         "it lies in; it is not a record this folder's runs wrote: remove it")
    if destinations is not None:
        allowed = {os.path.realpath(d) for d in destinations}
        stray = [str(f.path) for f in pending.files if os.path.realpath(f.path) not in allowed]
        if stray:
            raise InputError(f"{str(record_in(folder))!r} would write {stray[0]!r}, which this run does not write; "
                             "run with the interrupted run's --write-platform and --write-ensemble, or remove the record")
    return _install(pending)


def _install(pending: PendingSet) -> list[Path]:
    """Put a copy of the record into every folder of the set, write every file that does
    not yet hold its new text, record the set in the manifest and remove the records."""
    folders = pending.folders()
    home, text, others = record_in(folders[0]), pending.to_json(), folders[1:]
    for folder in others:
        if not _holds(folder, text.encode("utf-8")):
            _write(record_in(folder), text, "", pending)
    written = []
    for f in pending.files:
        if not f.installed():
            _write(f.path, f.text, f.option, pending)
            written.append(f.path)
    manifest.record_locked(pending.home, [f.path for f in pending.files], pending.command, pending.platform)
    for folder in others:
        record_in(folder).unlink(missing_ok=True)
        atomic.sync_folder(folder)
    home.unlink(missing_ok=True)
    atomic.sync_folder(folders[0])
    return written


def _write(path: Path, text: str, option: str, pending: PendingSet) -> None:
    try:
        atomic.write_text(path, text, option)
    except (InputError, RunError) as exc:
        raise RunError(f"{exc}; the new set is kept in {str(record_in(pending.home))!r} and the next run "
                       f"into {str(pending.home)!r} completes it") from None


def check_destinations(folder: Path, destinations: Sequence[tuple[Path, str]]) -> None:
    """Refuse two files of a set on one destination, or one on the folder's manifest or
    record; ``destinations`` are ``(path, option that named it)``.

    Raises
    ------
    InputError
        Naming both options (or the option and the reserved file).
    """
    reserved = {os.path.realpath(Path(folder) / name) for name in (manifest.MANIFEST_NAME, PENDING_NAME)}
    # No file of the set may take the name of the record in its own folder either.
    reserved |= {os.path.realpath(record_in(Path(path).parent)) for path, _ in destinations}
    seen: dict[str, str] = {}
    for path, option in destinations:
        where = os.path.realpath(path)
        named = f"{option} {str(path)!r}" if option else repr(str(path))
        if where in reserved:
            raise InputError(f"{named} is the results folder's own {Path(where).name}; give another file name")
        if where in seen:
            raise InputError(f"{named} is the same file as {seen[where]}; give each output its own file")
        seen[where] = named
