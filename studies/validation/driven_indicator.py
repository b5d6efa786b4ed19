"""Which indicator predicts a driven climb? The study and its report.

Over the campaign of :mod:`studies.validation.driven_climbs` (Halton configurations and Table
5.1's x slope angles x slope friction x the thesis's fixed-time protocol and driven until
stall), each candidate indicator is computed from the model alone (no simulation) and set
against the simulated COM height gain:

- ``Ta``, ``Ta_com``: the thesis's indicators at the speed command (free spins).
- ``H_kin``: the kinematic height of :mod:`dynamics.climb_indicator` with unlimited traction
  (geometry and the protocol's roll only).
- ``U_climb``: the predicted climb energy of :mod:`dynamics.climb_indicator` (geometry, roll,
  friction-limited and drive-limited force), J.
- ``U_coast``: as ``U_climb``, the robot rolling on against the traction deficit once
  traction gives out (the variant ``coast``).
- ``U_climb+Ta``: ``U_climb`` plus T_a, whether the impact energy adds to it.

For each (protocol, angle, friction) case: the Spearman rank correlation of the indicator
with the simulated height over the configurations that climbed without failure, and whether
the configuration the indicator ranks first climbs highest (or within :data:`NEAR_BEST` of
the highest).
"""

from __future__ import annotations

import collections
import math
from pathlib import Path

import numpy as np
import pandas as pd

from admissible_energy.dynamics.climb_indicator import climb_energy, protocol_from_parameters
from admissible_energy.dynamics.errors import AdmissibleError
from admissible_energy.dynamics.indicators import evaluate
from admissible_energy.dynamics.model import model_functions
from admissible_energy.dynamics.platform import Platform, load_platform
from admissible_energy.dynamics.simulation.parameters import SimulationParameters, load_parameters

from admissible_energy.studies.infra.atomic import write_text

#: The configuration ranked first "climbs highest" when within this fraction of the highest climb.
NEAR_BEST = 0.03
CANDIDATES = ("Ta", "Ta_com", "H_kin", "U_climb", "U_coast", "U_climb+Ta")
#: Subfolder of the held-out configurations' climbs (not seen while the candidates were built).
HELD_OUT = "heldout"
#: Unlimited friction, for the kinematic height.
NO_SLIP = 1e6


def candidate_values(platform: Platform, params: SimulationParameters, q_deg: tuple[float, ...], angle_deg: float,
                     friction: float, protocol: str) -> dict[str, float]:
    """Every candidate of one configuration on one slope (J; ``H_kin`` in m)."""
    q, theta = np.radians(q_deg), math.radians(angle_deg)
    radius = platform.parameters["front.wheel.radius_m"]
    proto = protocol_from_parameters(params, radius, friction, protocol)
    ind = evaluate(platform, q, theta, proto.speed_m_s)
    _, _, _, _, com, wheels = model_functions(platform.wheels_rolling).impact_numeric(q, platform.vector(), theta,
                                                                                      proto.speed_m_s)
    wheels, com, mass = np.asarray(wheels), np.asarray(com).ravel(), platform.lumped_mass_kg()
    free = protocol_from_parameters(params, radius, NO_SLIP, protocol)
    u_climb = climb_energy(wheels[:, 0], wheels[:, 1], com, theta, mass, proto)
    coast = protocol_from_parameters(params, radius, friction, protocol, coast=True)
    return {"Ta": ind.Ta, "Ta_com": ind.Ta_com,
            "U_coast": climb_energy(wheels[:, 0], wheels[:, 1], com, theta, mass, coast),
            "H_kin": climb_energy(wheels[:, 0], wheels[:, 1], com, theta, mass, free) / (mass * 9.81),
            "U_climb": u_climb, "U_climb+Ta": u_climb + ind.Ta}


def with_candidates(climbs: pd.DataFrame, platform: Platform | None = None,
                    params: SimulationParameters | None = None) -> pd.DataFrame:
    """The climbs that ended without failure (status ``ok``), each with its candidates' values."""
    platform = load_platform() if platform is None else platform
    params = load_parameters() if params is None else params
    ok = climbs[climbs["status"] == "ok"].copy()
    rows = []
    for r in ok.itertuples(index=False):
        q = (r.RE_deg, r.RS_deg, r.FS_deg, r.FE_deg)
        try:
            rows.append(candidate_values(platform, params, q, r.angle_deg, r.friction, r.protocol))
        except AdmissibleError:
            rows.append({c: np.nan for c in CANDIDATES})
    return pd.concat([ok.reset_index(drop=True), pd.DataFrame(rows)], axis=1)


def case_scores(df: pd.DataFrame) -> pd.DataFrame:
    """Per (protocol, angle, friction, candidate): rank correlation with the height, and
    whether the candidate's first-ranked configuration climbs highest (within :data:`NEAR_BEST`)."""
    out = []
    for (proto, angle, mu), case in df.groupby(["protocol", "angle_deg", "friction"]):
        best = case["height_gain_m"].max()
        for cand in CANDIDATES:
            sub = case.dropna(subset=[cand])
            chosen = sub.loc[sub[cand].idxmax()]
            out.append({"protocol": proto, "angle_deg": angle, "friction": mu, "candidate": cand, "n": len(sub),
                        "rank": sub[cand].rank().corr(sub["height_gain_m"].rank()),
                        "chosen": chosen["case"], "chosen_height_m": chosen["height_gain_m"], "best_height_m": best,
                        "shortfall": 1.0 - chosen["height_gain_m"] / best,
                        "highest": bool(chosen["height_gain_m"] >= (1.0 - NEAR_BEST) * best)})
    return pd.DataFrame(out)


def angle_scores(df: pd.DataFrame) -> pd.DataFrame:
    """Per (protocol, angle, candidate): the rank correlation over every friction of the angle together."""
    out = []
    for (proto, angle), case in df.groupby(["protocol", "angle_deg"]):
        for cand in CANDIDATES:
            sub = case.dropna(subset=[cand])
            out.append({"protocol": proto, "angle_deg": angle, "candidate": cand, "n": len(sub),
                        "rank": sub[cand].rank().corr(sub["height_gain_m"].rank())})
    return pd.DataFrame(out)


def summary(scores: pd.DataFrame) -> pd.DataFrame:
    """Per (protocol, candidate): least and median rank correlation over the cases, and the
    cases whose first-ranked configuration climbs highest."""
    g = scores.groupby(["protocol", "candidate"])
    return pd.DataFrame({"min_rank": g["rank"].min(), "median_rank": g["rank"].median(),
                         "cases_highest": g["highest"].sum(), "cases": g["highest"].size()}).reset_index()


def optimised_climbs(out_dir: str | Path, indicators: tuple[str, ...] = ("Ta", "climb")) -> pd.DataFrame:
    """The verified maximum of each indicator at each angle (:func:`optim.solve.optimise`),
    simulated in both protocols at every friction; kept in ``out_dir/optimised.csv``.

    Twice: with the platform's collision margin (``margin`` = ``platform``: the links'
    capsules, of the platform's ``link_radius_m``, and the body corners kept that far off
    the terrain), and with the margin raised to the capsules' radius (``link radius``).
    ``optimised.csv`` is a results table (:class:`studies.infra.results_table.ResultsTable`): the
    climbs of one optimum are appended together as they finish, so a stopped run resumes
    with the optima not yet climbed.
    """
    from admissible_energy.studies.infra.backends import run_unordered
    from admissible_energy.studies.infra.results_table import ResultsTable
    from .driven_climbs import ANGLES_DEG, FRICTIONS, PROTOCOLS, read_climbs
    from .driven_climbs_table import optimised_schema

    path = Path(out_dir) / "optimised.csv"
    tasks = [(margin, angle, ind) for margin in MARGINS for angle in ANGLES_DEG for ind in indicators]
    with ResultsTable(path, optimised_schema(PROTOCOLS)) as table:
        # Climbs per optimum in the table, by (margin, indicator, angle): an optimum with
        # fewer than all its climbs (a torn last line dropped) is climbed again.
        climbed = collections.Counter((k[0], k[1], k[3]) for k in table.rows)
        todo = [t for t in tasks if climbed[t[0], t[2], round(t[1], 6)] < len(FRICTIONS) * len(PROTOCOLS)]
        for _, rows in run_unordered(optimised_rows, todo, "serial"):
            table.append_all(rows)
    return read_climbs(path)


#: The collision margins of the optimised climbs: the platform's, and the links' capsule radius.
MARGINS = ("platform", "link radius")


def optimised_rows(task: tuple[str, float, str]) -> list[dict[str, object]]:
    """The climbs of one optimum: ``task`` is (margin, angle in degrees, indicator); one row
    per friction and protocol."""
    from admissible_energy.optim.solve import optimise

    from .driven_climbs import FRICTIONS, PROTOCOLS, Climb, simulate

    margin, angle, ind = task
    platform = load_platform()
    if margin == "link radius":
        platform = platform.replace(collision_margin_m=platform.link_radius_m)
    opt = optimise(platform, "max", math.radians(angle), ind)
    q = tuple(round(v, 6) for v in np.degrees(opt.q_rad))
    return [{**simulate(Climb(f"max_{ind}_{angle:g}", q, angle, mu, proto)), "indicator": ind, "margin": margin,
             "value_J": opt.value_J} for mu in FRICTIONS for proto in PROTOCOLS]


def run_study(out_dir: str | Path, climbs: pd.DataFrame | None = None,
              held_out: pd.DataFrame | None = None) -> tuple[pd.DataFrame, pd.DataFrame, pd.DataFrame]:
    """Candidates, scores, the optimised comparison and the report from ``climbs`` (default:
    all of ``out_dir/climbs.csv``) and ``held_out`` (default: all of ``out_dir/heldout/climbs.csv``
    if there is one); writes ``candidates.csv``, ``scores.csv``, ``optimised.csv`` and
    ``driven_indicator.md`` (one folder up)."""
    from .driven_climbs import read_climbs
    from .driven_indicator_report import write_report

    out = Path(out_dir)
    held = out / HELD_OUT
    if held_out is None and climbs is None and (held / "climbs.csv").is_file():
        held_out = read_climbs(held / "climbs.csv")
    df = with_candidates(read_climbs(out / "climbs.csv") if climbs is None else climbs)
    write_text(out / "candidates.csv", df.to_csv(index=False))
    scores = case_scores(df)
    write_text(out / "scores.csv", scores.to_csv(index=False))
    optimised = optimised_climbs(out)
    held_scores = None
    if held_out is not None:
        held_df = with_candidates(held_out)
        write_text(held / "candidates.csv", held_df.to_csv(index=False))
        held_scores = case_scores(held_df)
        write_text(held / "scores.csv", held_scores.to_csv(index=False))
    write_report(out, df, scores, optimised, held_scores)
    return df, scores, optimised


def _cmd_validate_climb(args) -> int:
    """``admissible validate-climb``: the campaign (resumed from its cache), then the study and its report."""
    from admissible_energy.studies.infra.atomic import output_folder
    from .driven_climbs import read_campaign, run_campaign

    # Absolute, so that "one folder up" is the parent of the folder named (of "." too).
    out = output_folder(args.output).absolute()
    repair = getattr(args, "repair", False)
    climbs = read_campaign(out / "climbs.csv", run_campaign(out, args.configurations, args.workers, repair=repair))
    held_out = None
    if args.held_out:
        held = out / HELD_OUT
        held_out = read_campaign(held / "climbs.csv", run_campaign(held, args.held_out, args.workers,
                                                                   first=args.configurations, repair=repair))
    run_study(out, climbs, held_out)
    print(f"climbs {out / 'climbs.csv'}")
    print(f"report {out.parent / 'driven_indicator.md'}")
    return 0
