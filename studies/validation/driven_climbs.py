"""The driven-climb campaign behind the climb indicator's study: configurations, climbs, cache.

Configurations are Halton points over the platform's joint limits (:func:`optim.starts.halton`)
that have a contact pose and meet every feasibility constraint (stability, collision, joint
limits: :func:`optim.feasibility.check_feasibility`) at each of the study's slope angles,
plus the three configurations of Table 5.1. Each is simulated driven (rigid joints, the
built-in simulation parameters) in the thesis's fixed-time protocol (5.4) and driven until
stall, at each angle and each slope friction coefficient.

Every finished climb is one row of a CSV file (``climbs.csv``), written as it ends, so a
stopped campaign resumes where it stopped: a row is keyed on (case, angle, friction,
protocol); rows of the cache are never simulated again.
"""

from __future__ import annotations

import csv
import dataclasses
import math
import os
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Iterable

import numpy as np

from admissible_energy.dynamics.errors import AdmissibleError, InputError
from admissible_energy.dynamics.platform import Platform, load_platform
from admissible_energy.dynamics.simulation.parameters import load_parameters
from admissible_energy.optim.feasibility import check_feasibility
from admissible_energy.optim.starts import halton

from .grid import THESIS_CASES

#: The study's slope angles (deg), slope friction coefficients and protocols.
ANGLES_DEG = (25.0, 35.0, 40.0)
FRICTIONS = (0.6, 0.8, 1.0)
PROTOCOLS = ("thesis", "until-stall")
#: Climbs handed to a simulating process at a time.
CHUNK = 4
#: Columns of the cache, in order.
COLUMNS = ("case", "RE_deg", "RS_deg", "FS_deg", "FE_deg", "angle_deg", "friction", "protocol", "status", "outcome",
           "height_gain_m", "U_g_J", "W_f_J", "speed_m_s", "Ta_J", "error")


@dataclasses.dataclass(frozen=True)
class Climb:
    """One climb of the campaign: configuration (deg), slope angle (deg), friction, protocol."""

    case: str
    q_deg: tuple[float, ...]
    angle_deg: float
    friction: float
    protocol: str

    def key(self) -> tuple[str, float, float, str]:
        """Identity in the cache."""
        return (self.case, round(self.angle_deg, 6), round(self.friction, 6), self.protocol)


def feasible_configurations(platform: Platform, n: int, angles_deg: Iterable[float] = ANGLES_DEG,
                            max_tries: int = 20_000) -> dict[str, tuple[float, ...]]:
    """The first ``n`` Halton points over the joint limits feasible at every angle, deg, by name.

    Feasible: a contact pose and every constraint of :func:`check_feasibility` met at each
    angle. Rounded to 1e-6 deg, so that the names and values read back from the cache.
    """
    lo, hi = platform.joint_bounds_rad()
    angles = [math.radians(a) for a in angles_deg]
    found: dict[str, tuple[float, ...]] = {}
    for u in halton(max_tries, 4):
        if len(found) == n:
            break
        q = np.round(np.degrees(lo + u * (hi - lo)), 6)
        try:
            ok = all(check_feasibility(platform, np.radians(q), a).feasible for a in angles)
        except AdmissibleError:
            continue
        if ok:
            found[f"h{len(found):03d}"] = tuple(float(v) for v in q)
    return found


def campaign(platform: Platform, n: int, first: int = 0) -> list[Climb]:
    """Every climb of the study: Table 5.1's and ``n`` Halton configurations x angles x frictions x protocols.

    ``first`` > 0: the ``n`` feasible Halton configurations after the first ``first`` instead,
    without Table 5.1's (configurations the study has not seen: a held-out set).
    """
    halton_cases = dict(list(feasible_configurations(platform, first + n).items())[first:])
    cases = {**({k: tuple(v) for k, v in THESIS_CASES.items()} if first == 0 else {}), **halton_cases}
    return [Climb(name, q, a, mu, proto) for name, q in cases.items() for a in ANGLES_DEG for mu in FRICTIONS
            for proto in PROTOCOLS]


def simulate(climb: Climb) -> dict[str, object]:
    """One climb with the built-in platform and simulation parameters, as a cache row.

    A failed climb (no contact pose, diverged, unresolved) is a row with its status and message.
    """
    from admissible_energy.dynamics.simulation.climb import simulate_climb

    row: dict[str, object] = {"case": climb.case, "angle_deg": climb.angle_deg, "friction": climb.friction,
                              "protocol": climb.protocol}
    row.update({f"{j}_deg": v for j, v in zip(("RE", "RS", "FS", "FE"), climb.q_deg)})
    try:
        r = simulate_climb(load_platform(), load_parameters(), [math.radians(v) for v in climb.q_deg],
                           math.radians(climb.angle_deg), None, climb.protocol, "rigid", climb.friction,
                           keep_recording=False)
    except AdmissibleError as exc:
        row.update(status=type(exc).__name__, error=str(exc)[:200])
        return row
    row.update(status=r.status, outcome=r.outcome, height_gain_m=r.height_gain_m, U_g_J=r.U_g_J, W_f_J=r.W_f_J,
               speed_m_s=r.speed_m_s, Ta_J=r.Ta_J, error="")
    return row


def cached_keys(path: Path) -> set[tuple[str, float, float, str]]:
    """Keys of the rows already in the cache at ``path`` (none if it does not exist).

    Raises
    ------
    InputError
        For a file that is not a cache of the campaign (other columns, not text) or a row
        whose key does not read back, naming the file and the line.
    """
    if not path.is_file():
        return set()
    keys = set()
    try:
        with path.open(newline="", encoding="utf-8") as fh:
            reader = csv.DictReader(fh)
            if reader.fieldnames is not None and tuple(reader.fieldnames) != COLUMNS:
                raise InputError(f"{str(path)!r} is not a cache of validate-climb: its columns are "
                                 f"{', '.join(reader.fieldnames)[:80]}, not {', '.join(COLUMNS[:4])}, ...; "
                                 "use a new --output")
            for row in reader:
                keys.add(_row_key(path, reader.line_num, row))
    except UnicodeDecodeError:
        raise InputError(f"{str(path)!r} is not a cache of validate-climb: it is not UTF-8 text; "
                         "use a new --output") from None
    return keys


def _row_key(path: Path, line: int, row: dict[str, str | None]) -> tuple[str, float, float, str]:
    """The key of one row read back from the cache; an :class:`InputError` naming the line if it has none."""
    angle, friction = row.get("angle_deg"), row.get("friction")
    try:
        values = (float(angle), float(friction))  # type: ignore[arg-type]
    except (TypeError, ValueError):
        values = (math.nan, math.nan)
    if not all(math.isfinite(v) for v in values) or not row.get("case") or row.get("protocol") not in PROTOCOLS:
        raise InputError(f"{str(path)!r} line {line} is not a climb of the campaign (case {row.get('case')!r}, "
                         f"angle_deg {angle!r}, friction {friction!r}, protocol {row.get('protocol')!r}); "
                         "delete the line to simulate it again")
    return (str(row["case"]), round(values[0], 6), round(values[1], 6), str(row["protocol"]))


def drop_partial_row(path: Path) -> None:
    """Cut a row left half-written by a killed campaign off the end of the cache.

    Rows are appended whole and flushed, so only a process killed outright (or a full disk)
    leaves one; the next row appended would otherwise run on from it. Its climb runs again.
    """
    if not path.is_file():
        return
    data = path.read_bytes()
    if data and not data.endswith(b"\n"):
        with path.open("r+b") as fh:
            fh.truncate(data.rfind(b"\n") + 1)


def run_campaign(out_dir: str | os.PathLike[str], n: int, workers: int = 1, first: int = 0) -> list[Climb]:
    """Simulate every climb of :func:`campaign` not yet in ``out_dir/climbs.csv``; returns the campaign's climbs.

    The cache may hold climbs of a larger campaign run before into the same folder: they
    stay there, and :func:`read_campaign` leaves them out of this one's study.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    path = out / "climbs.csv"
    drop_partial_row(path)
    done = cached_keys(path)
    climbs = campaign(load_platform(), n, first)
    todo = [c for c in climbs if c.key() not in done]
    new = not path.is_file() or path.stat().st_size == 0
    with path.open("a", newline="") as fh:
        writer = csv.DictWriter(fh, COLUMNS, extrasaction="ignore")
        if new:
            writer.writeheader()
        if not todo:  # a finished campaign starts no processes
            return climbs
        # No more processes than chunks of climbs to hand out (a fork start spawns them all at once).
        with ProcessPoolExecutor(max_workers=min(workers, -(-len(todo) // CHUNK))) as pool:
            for row in pool.map(simulate, todo, chunksize=CHUNK):
                writer.writerow(row)
                fh.flush()
    return climbs


def read_campaign(path: Path, climbs: Iterable[Climb]) -> "pd.DataFrame":
    """The rows of the cache at ``path`` that are climbs of ``climbs`` (one row each), in the cache's order.

    A study is of the campaign asked for: the climbs a previous, larger campaign left in the
    cache (or a held-out configuration of a smaller one) are not its climbs.
    """
    import pandas as pd

    wanted = {c.key() for c in climbs}
    df = pd.read_csv(path)
    keys = [(str(c), round(float(a), 6), round(float(f), 6), str(p))
            for c, a, f, p in zip(df["case"], df["angle_deg"], df["friction"], df["protocol"])]
    keep = [k in wanted for k in keys]
    return df[keep].drop_duplicates(subset=["case", "angle_deg", "friction", "protocol"]).reset_index(drop=True)
