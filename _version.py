"""The toolkit's version: its release number and a digest of the code it ships.

A result is reproducible only with the code that made it named, and a resumed sweep or
study must run on the same code as the part already written. A static version number
cannot tell two states of the code apart, and a version taken from git (a commit count
and hash) changes with every commit, also with those that touch only reports or the
README, and is lost in a source archive. So the version is ``RELEASE+c<digest>``: the
release the code is of (or after, until the next release number is set), and the SHA-256
of every file the package ships (its modules, platform descriptions, robot cards and
URDFs), in path order, line endings normalised, cut to 12 hex digits. It changes with
any change of the code or of the shipped data, not with anything else, and comes out the
same from a git checkout (any line-ending setting), a source archive and an installed
wheel. The local label ``+c<digest>`` names code, it does not order it.

The package index takes no local label: a wheel for it is built with
``ADMISSIBLE_RELEASE_BUILD=1``, whose metadata version is ``RELEASE`` alone; at run time
the toolkit still records ``RELEASE+c<digest>`` of its installed files.

This module uses the standard library only: setuptools reads :data:`__version__` from it
at build time (``[tool.setuptools.dynamic]`` in ``pyproject.toml``), before any
dependency is installed.
"""

from __future__ import annotations

import fnmatch
import hashlib
import os
from pathlib import Path

#: The release this code is of; see ``CHANGELOG.md``.
RELEASE = "0.2.0"

#: The package's subpackages, as folders beside this file (in the repository and installed).
LAYERS = ("dynamics", "constraints", "optim", "studies")

#: Modules of the package itself, beside this file.
TOP_MODULES = ("__init__.py", "__main__.py", "_version.py")

#: Data files shipped beside the modules: folder (a glob, relative to this file's) -> file
#: patterns. ``[tool.setuptools.package-data]`` in ``pyproject.toml`` states the same
#: (a test holds the two equal).
PACKAGE_DATA: dict[str, tuple[str, ...]] = {
    "dynamics/descriptions": ("*.toml",),
    # A robot taken from a published description ships its licence beside it.
    "dynamics/descriptions/*": ("card.toml", "robot.urdf", "LICENSE"),
    # The thesis platform: its planar description, estimates, simulation parameters, ensemble.
    "dynamics/descriptions/thesis_platform": ("*.toml", "*.csv"),
}

#: Marker of a package with type information (PEP 561), shipped beside this file.
TYPED_MARKER = "py.typed"


def _package_folders(root: Path) -> list[Path]:
    """The layers and every folder below them that is a package (holds ``__init__.py``),
    as setuptools ships them; a folder of data (a robot's) is a package by listing."""
    folders = []
    for layer in LAYERS:
        stack = [root / layer]
        while stack:
            folder = stack.pop()
            if (folder / "__init__.py").is_file():
                folders.append(folder)
                stack += [sub for sub in folder.iterdir()
                          if sub.is_dir() and sub.name != "__pycache__" and not sub.name.startswith(".")]
    return folders


def shipped_files(root: Path) -> list[Path]:
    """Every file of the package under ``root`` (the folder holding this module), sorted:
    the modules of its package folders and the data files of :data:`PACKAGE_DATA`.
    Byte-code caches, hidden files and files of folders that are not packages are left out,
    as the wheel leaves them out."""
    files = [root / name for name in (*TOP_MODULES, TYPED_MARKER) if (root / name).is_file()]
    for folder in _package_folders(root):
        files += [path for path in folder.glob("*.py") if path.is_file()]
    for pattern, names in PACKAGE_DATA.items():
        for folder in (f for f in root.glob(pattern) if f.is_dir()):
            files += [path for path in folder.iterdir()
                      if path.is_file() and any(fnmatch.fnmatch(path.name, n) for n in names)]
    return sorted(set(files), key=lambda p: p.relative_to(root).as_posix())


def code_digest(root: Path) -> str | None:
    """SHA-256 over the relative paths and contents of :func:`shipped_files` (CRLF read
    as LF, so that a Windows checkout gives the same digest), 12 hex digits; ``None``
    where no file is found (the package imported from a zip archive)."""
    files = shipped_files(root)
    if not files:
        return None
    digest = hashlib.sha256()
    for path in files:
        digest.update(path.relative_to(root).as_posix().encode() + b"\0")
        digest.update(path.read_bytes().replace(b"\r\n", b"\n") + b"\0")
    return digest.hexdigest()[:12]


def version(root: Path | None = None) -> str:
    """``RELEASE+c<digest>`` of the code under ``root`` (default: this package's).

    Where the files cannot be read (a zip archive), the installed distribution's
    recorded version, or ``RELEASE+unknown``: never the digest of nothing.
    """
    digest = code_digest(root or Path(__file__).resolve().parent)
    if digest is not None:
        return f"{RELEASE}+c{digest}"
    try:
        from importlib.metadata import PackageNotFoundError, version as installed
        return installed("admissible-energy")
    except PackageNotFoundError:
        return f"{RELEASE}+unknown"


def build_version() -> str:
    """The version a build records in the distribution's metadata: :func:`version`, or
    ``RELEASE`` alone with ``ADMISSIBLE_RELEASE_BUILD=1`` (for the package index)."""
    # Read here, not through dynamics.environment: setuptools runs this module alone.
    return RELEASE if os.environ.get("ADMISSIBLE_RELEASE_BUILD") == "1" else version()


__version__ = version()


def __getattr__(name: str) -> str:
    # setuptools reads BUILD_VERSION (pyproject.toml); computed on demand, not at every import.
    if name == "BUILD_VERSION":
        return build_version()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
