"""What produced a result: the toolkit's version and those of the libraries it computes with.

Scientific results are reproducible only with the software that made them named.
:func:`versions` lists the toolkit and the numerical libraries whose results enter the
numbers (CasADi with its bundled IPOPT and DAQP, Pinocchio, Clarabel, cvxpy, NumPy,
SciPy); ``admissible --version`` prints them, every report records them, and a resumed
sweep must run on the same ones.
"""

from __future__ import annotations

import functools
import importlib.metadata
import platform as _platform
from typing import Mapping

#: The toolkit's distribution name, shown beside its version (``RELEASE+c<code digest>``,
#: see :mod:`admissible_energy._version`), which changes with any change of its code.
TOOLKIT = "admissible-energy"

#: Libraries whose versions are recorded, with the name shown for each.
DISTRIBUTIONS: tuple[tuple[str, str], ...] = (
    ("casadi", "casadi (IPOPT, DAQP)"),
    ("pin", "pinocchio"),
    ("clarabel", "clarabel"),
    ("cvxpy", "cvxpy"),
    ("numpy", "numpy"),
    ("scipy", "scipy"),
)


@functools.cache
def versions() -> dict[str, str]:
    """The toolkit's version, that of every :data:`DISTRIBUTIONS` entry by its shown name, and Python's.

    A distribution that is not installed shows as ``"not installed"``.
    """
    from admissible_energy._version import __version__

    out = {TOOLKIT: __version__}
    for dist, shown in DISTRIBUTIONS:
        try:
            out[shown] = importlib.metadata.version(dist)
        except importlib.metadata.PackageNotFoundError:
            out[shown] = "not installed"
    out["python"] = _platform.python_version()
    return out


def version_lines() -> list[str]:
    """One ``name version`` line per entry of :func:`versions`."""
    return [f"{name} {version}" for name, version in versions().items()]


#: The physics engine of the simulated climbs: printed by ``admissible --version`` beside
#: :func:`versions`, not in the reports of the optimisation and calibration, which it
#: does not enter.
ENGINE = ("mujoco", "mujoco (simulation)")


def engine_line() -> str:
    """``name version`` of :data:`ENGINE` (``"not installed"`` if it is not)."""
    name, version = next(iter(_engine().items()))
    return f"{name} {version}"


def simulation_versions() -> dict[str, str]:
    """:func:`versions` and the physics engine's: what a simulated climb depends on."""
    return {**versions(), **_engine()}


def version_changes(recorded: object, now: Mapping[str, str], holder: str) -> str | None:
    """What differs between the library versions ``holder`` (a study, a campaign) recorded and
    those of ``now``: ``None`` if nothing, else ``"name old (now new), ..."`` or that it
    recorded none."""
    if recorded == now:
        return None
    if not isinstance(recorded, dict):
        return f"the {holder} recorded none"
    return ", ".join(f"{k} {recorded.get(k, 'none')} (now {now.get(k, 'none')})"
                     for k in sorted(set(recorded) | set(now)) if recorded.get(k) != now.get(k))


def _engine() -> dict[str, str]:
    dist, shown = ENGINE
    try:
        return {shown: importlib.metadata.version(dist)}
    except importlib.metadata.PackageNotFoundError:
        return {shown: "not installed"}


def markdown_versions() -> str:
    """The versions as one Markdown line, for the foot of a report."""
    return "Computed with " + ", ".join(f"{name} {version}" for name, version in versions().items()) + ".\n"
