"""The driven-climb campaign behind the climb indicator's study: configurations, climbs, their table.

Configurations are Halton points over the platform's joint limits (:func:`optim.starts.halton`)
that have a contact pose and meet every feasibility constraint (stability, collision, joint
limits: :func:`optim.feasibility.check_feasibility`) at each of the study's slope angles,
plus the three configurations of Table 5.1. Each is simulated driven (rigid joints, the
built-in simulation parameters) in the thesis's fixed-time protocol (5.4) and driven until
stall, at each angle and each slope friction coefficient.

Climbs run through :func:`studies.infra.backends.run_unordered` (a process pool) and every finished
climb is one row of the campaign's results table (``climbs.csv``,
:mod:`.driven_climbs_table`), written as it ends, so a stopped campaign resumes where it
stopped; rows of the table are never simulated again.
"""

from __future__ import annotations

import dataclasses
import math
import os
from pathlib import Path
from typing import Iterable

import numpy as np

from admissible_energy.dynamics.errors import AdmissibleError, InputError
from admissible_energy.dynamics.platform import Platform, load_platform
from admissible_energy.dynamics.simulation.parameters import load_parameters
from admissible_energy.optim.feasibility import check_feasibility
from admissible_energy.optim.starts import halton

from admissible_energy.studies.infra.backends import run_unordered
from admissible_energy.studies.infra.results_table import DIGEST_COLUMN, ResultsTable
from . import driven_climbs_table as table_
from .driven_climbs_table import COLUMNS, TABLE_NAME  # noqa: F401 - the campaign's table, named here too
from .grid import THESIS_CASES

#: The study's slope angles (deg), slope friction coefficients and protocols.
ANGLES_DEG = (25.0, 35.0, 40.0)
FRICTIONS = (0.6, 0.8, 1.0)
PROTOCOLS = ("thesis", "until-stall")


@dataclasses.dataclass(frozen=True)
class Climb:
    """One climb of the campaign: configuration (deg), slope angle (deg), friction, protocol."""

    case: str
    q_deg: tuple[float, ...]
    angle_deg: float
    friction: float
    protocol: str

    def key(self) -> tuple[str, float, float, str]:
        """Identity in the table."""
        return table_.climb_key(self.case, self.angle_deg, self.friction, self.protocol)


def feasible_configurations(platform: Platform, n: int, angles_deg: Iterable[float] = ANGLES_DEG,
                            max_tries: int = 20_000) -> dict[str, tuple[float, ...]]:
    """The first ``n`` Halton points over the joint limits feasible at every angle, deg, by name.

    Feasible: a contact pose and every constraint of :func:`check_feasibility` met at each
    angle. Rounded to 1e-6 deg, so that the names and values read back from the table.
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
    """One climb with the built-in platform and simulation parameters, as a row of the table.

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


def campaign_record(known_versions: bool = True) -> dict:
    """The record of the campaign's climbs (:func:`.driven_climbs_table.campaign_record`)
    under this run's library versions (:func:`studies.infra.provenance.simulation_versions`),
    or under none (``known_versions`` false: climbs of unrecorded versions, to which no
    climb is added)."""
    from admissible_energy.studies.infra.provenance import simulation_versions

    return table_.campaign_record(ANGLES_DEG, FRICTIONS, PROTOCOLS, simulation_versions() if known_versions else None)


def run_campaign(out_dir: str | os.PathLike[str], n: int, workers: int = 1, first: int = 0,
                 repair: bool = False) -> list[Climb]:
    """Simulate every climb of :func:`campaign` not yet in ``out_dir/climbs.csv``; returns the campaign's climbs.

    The table may hold climbs of a larger campaign run before into the same folder: they
    stay there, and :func:`read_campaign` leaves them out of this one's study. ``repair``
    drops bad rows of the table (their climbs run again) instead of refusing it.

    Raises
    ------
    InputError
        For a table or record of another campaign (:mod:`.driven_climbs_table`), or a bad row.
    """
    out = Path(out_dir)
    climbs = campaign(load_platform(), n, first)
    configurations = {c.case: c.q_deg for c in climbs}
    record = campaign_record()
    schema = table_.schema(configurations, PROTOCOLS)
    claim = lambda: table_.check_or_record(out, record)  # noqa: E731 - under the table's lock
    with ResultsTable(out / TABLE_NAME, schema, None, repair, claim) as table:
        todo = [c for c in climbs if c.key() not in table.rows]
        if not todo:  # a finished campaign starts no processes
            return climbs
        table_.check_versions(out, record["versions"])
        # One process per climb left at most: a fork start spawns them all at once.
        for _, row in run_unordered(simulate, todo, "processes", min(workers, len(todo))):
            table.append(row)
    return climbs


def read_campaign(path: Path, climbs: Iterable[Climb]) -> "pd.DataFrame":
    """The rows of the table at ``path`` that are climbs of ``climbs`` (one row each), in the campaign's order.

    A study is of the campaign asked for: the climbs a previous, larger campaign left in the
    table (or a held-out configuration of a smaller one) are not its climbs.
    """
    import pandas as pd

    order = {c.key(): i for i, c in enumerate(climbs)}
    df = read_climbs(path)
    keys = [table_.climb_key(str(c), float(a), float(f), str(p))
            for c, a, f, p in zip(df["case"], df["angle_deg"], df["friction"], df["protocol"])]
    position = pd.Series([order.get(k, -1) for k in keys], index=df.index)
    keep = position[position >= 0].sort_values(kind="stable")
    return df.loc[keep.index].drop_duplicates(subset=["case", "angle_deg", "friction", "protocol"]).reset_index(
        drop=True)


def read_climbs(path: Path) -> "pd.DataFrame":
    """Every row of the table at ``path``, its :data:`studies.infra.results_table.DIGEST_COLUMN` left out."""
    import pandas as pd

    df = pd.read_csv(path)
    return df.drop(columns=[DIGEST_COLUMN], errors="ignore")
