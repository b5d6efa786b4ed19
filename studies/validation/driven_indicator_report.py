"""The report of the driven-climb indicator study (``results/validation/driven_indicator.md``).

Every number in it is computed here from the study's files (:mod:`studies.validation.driven_indicator`).
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from admissible_energy.dynamics.platform import load_platform

from admissible_energy.studies.infra.atomic import write_text
from .driven_climbs import read_climbs
from .driven_indicator import CANDIDATES, HELD_OUT, NEAR_BEST, angle_scores, summary

#: The target: least within-case rank correlation, and cases (of 9) whose first-ranked configuration climbs highest.
TARGET_RANK = 0.8
TARGET_CASES = 8
LABELS = {"Ta": "T_a", "Ta_com": "T_a-COM", "H_kin": "H_kin", "U_climb": "U_climb", "U_coast": "U_coast",
          "U_climb+Ta": "U_climb+T_a"}


def _table(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    return "\n".join(lines + ["| " + " | ".join(r) + " |" for r in rows])


def _case_table(scores: pd.DataFrame, protocol: str) -> str:
    sub = scores[scores["protocol"] == protocol]
    rows = []
    for (angle, mu), case in sub.groupby(["angle_deg", "friction"]):
        by = case.set_index("candidate")
        cells = [f"{angle:g}", f"{mu:g}", str(int(by["n"].max()))]
        for cand in CANDIDATES:
            mark = " *" if by.loc[cand, "highest"] else ""
            cells.append(f"{by.loc[cand, 'rank']:+.2f}{mark}")
        rows.append(cells)
    return _table(["angle (deg)", "mu", "n"] + [LABELS[c] for c in CANDIDATES], rows)


def _angle_table(df: pd.DataFrame) -> str:
    scores = angle_scores(df)
    rows = []
    for (proto, angle), case in scores.groupby(["protocol", "angle_deg"]):
        by = case.set_index("candidate")
        rows.append([proto, f"{angle:g}", str(int(by["n"].max()))] + [f"{by.loc[c, 'rank']:+.2f}" for c in CANDIDATES])
    return _table(["protocol", "angle (deg)", "n"] + [LABELS[c] for c in CANDIDATES], rows)


def verdicts(scores: pd.DataFrame) -> dict[str, dict[str, object]]:
    """Per protocol: the target met by ``U_climb``? With its figures and T_a's."""
    s = summary(scores).set_index(["protocol", "candidate"])
    out = {}
    for proto in sorted(scores["protocol"].unique()):
        climb, ta = s.loc[(proto, "U_climb")], s.loc[(proto, "Ta")]
        met = bool(climb["min_rank"] >= TARGET_RANK and climb["cases_highest"] >= TARGET_CASES
                   and ta["cases_highest"] < climb["cases_highest"])
        out[proto] = {"met": met, "min_rank": float(climb["min_rank"]), "cases": int(climb["cases_highest"]),
                      "of": int(climb["cases"]), "ta_min": float(ta["min_rank"]), "ta_max": float(
                          scores[(scores.protocol == proto) & (scores.candidate == "Ta")]["rank"].max()),
                      "ta_cases": int(ta["cases_highest"])}
    return out


def _optimised_table(opt: pd.DataFrame) -> str:
    rows, failures = [], {}
    for (angle, mu, proto), case in opt.groupby(["angle_deg", "friction", "protocol"]):
        cells = {}
        for r in case.itertuples(index=False):
            if r.status == "ok":
                cells[r.indicator] = float(r.height_gain_m)
            else:
                failures[f"max {r.indicator} at {angle:g} deg"] = f"{r.status}: {r.error}"
        ta, cl = cells.get("Ta"), cells.get("climb")
        if ta is None or cl is None:
            better = "not simulated"
        else:
            better = "climb" if cl > ta * (1 + 1e-3) else ("T_a" if ta > cl * (1 + 1e-3) else "tie")
        rows.append([f"{angle:g}", f"{mu:g}", proto, "failed" if ta is None else f"{ta:.3f}",
                     "failed" if cl is None else f"{cl:.3f}", better])
    table = _table(["angle (deg)", "mu", "protocol", "max T_a: dh (m)", "max climb: dh (m)", "higher"], rows)
    notes = "".join(f"\n- {k}: {v}" for k, v in failures.items())
    return table + (f"\n\nOptima the simulation could not climb with:{notes}" if notes else "")


def _shortfalls(scores: pd.DataFrame) -> str:
    """The cases whose U_climb-first configuration does not climb highest, and those of rank below the target."""
    sub = scores[scores["candidate"] == "U_climb"]
    lines = [f"- `{r.protocol}` at {r.angle_deg:g} deg, mu {r.friction:g}: rank {r.rank:+.2f}; its first-ranked "
             f"configuration ({r.chosen}) climbs {r.chosen_height_m:.3f} m, {r.shortfall:.1%} below the highest "
             f"({r.best_height_m:.3f} m)"
             for r in sub.itertuples() if not r.highest or r.rank < TARGET_RANK]
    return "\n".join(lines) if lines else "Nowhere: every case meets the target."


def _shown(folder: Path) -> str:
    """``folder`` as the report names it: relative to the working folder when inside it (the
    committed report's ``results/validation/driven_indicator``), else as given."""
    try:
        return Path(folder).absolute().relative_to(Path.cwd().absolute()).as_posix()
    except ValueError:
        return Path(folder).as_posix()


def _held_out_md(held: pd.DataFrame | None, climbs: Path) -> str:
    if held is None or not climbs.is_file():
        return "No held-out set was simulated (`validate-climb --held-out 0`)."
    raw = read_climbs(climbs)
    lines = [f"- {line[2:]}" for line in _verdict_lines(held)]
    return "\n".join([
        f"The same study on {raw['case'].nunique()} further Halton configurations (those after the study's, "
        f"feasible at every angle; {len(raw)} climbs, {int((raw['status'] != 'ok').sum())} failed), simulated after "
        f"U_climb was fixed (`{_shown(climbs.parent)}/`):", "", *lines, "", "Thesis protocol:", "",
        _case_table(held, "thesis"), "", "Driven until stall:", "", _case_table(held, "until-stall")])


def _verdict_lines(scores: pd.DataFrame) -> list[str]:
    out = []
    for proto, x in verdicts(scores).items():
        out.append(
            f"- `{proto}`: U_climb's least within-case rank correlation {x['min_rank']:+.2f} (target "
            f">= {TARGET_RANK}), its first-ranked configuration climbs highest (within {NEAR_BEST:.0%}) in "
            f"{x['cases']} of {x['of']} cases (target >= {TARGET_CASES}); T_a: rank {x['ta_min']:+.2f} to "
            f"{x['ta_max']:+.2f}, {x['ta_cases']} of {x['of']}. Target **{'met' if x['met'] else 'not met'}**.")
    return out


def write_report(out_dir: Path, df: pd.DataFrame, scores: pd.DataFrame, optimised: pd.DataFrame,
                 held: pd.DataFrame | None = None) -> Path:
    """Write ``driven_indicator.md`` beside ``out_dir`` (in ``results/validation/``); returns its path.

    ``held``: the scores of the held-out configurations, if any."""
    climbs = read_climbs(out_dir / "climbs.csv")
    n_cfg = climbs["case"].nunique()
    failed = int((climbs["status"] != "ok").sum())
    margin_mm = 1e3 * load_platform().collision_margin_m
    radius_mm = 1e3 * load_platform().link_radius_m
    s = summary(scores)
    sum_rows = [[r.protocol, LABELS[r.candidate], f"{r.min_rank:+.2f}", f"{r.median_rank:+.2f}",
                 f"{int(r.cases_highest)} of {int(r.cases)}"] for r in s.itertuples()]
    verdict_lines = _verdict_lines(scores)
    text = f"""# A predicted driven climb against simulated driven climbs

Generated by `admissible validate-climb` (:mod:`studies.validation.driven_indicator`) from
`{_shown(out_dir)}/`: {n_cfg} configurations (the 3 of Table 5.1 and Halton points over
the joint limits feasible at 25, 35 and 40 deg) x slopes 25, 35, 40 deg x slope friction 0.6, 0.8, 1.0 x
the thesis's fixed-time protocol (`thesis`, 5.4) and driven until stall (`until-stall`), rigid joints,
built-in simulation parameters: {len(climbs)} climbs, {failed} failed (no contact pose, diverged or
unresolved; left out). Heights are the simulated COM height gain from the start to the highest point.

## The candidates (computed from the model, no simulation)

- **T_a**, **T_a-COM**: the thesis's impact indicators at the speed command (free spins).
- **H_kin**: the kinematic height: the locked robot as one rigid body rolled up the slope until its
  front wheel centre has rolled the protocol's distance `L` (thesis protocol: `v t_run - D` = speed
  command x 2.2 s - 1 m; until stall: the 1.5 m slope); traction unlimited.
- **U_climb** = m g dh(s_end) (J), the `climb` indicator: as H_kin, but the roll ends early where
  traction gives out or the motors stall once both wheels ride the slope, from the quasi-static
  normal loads of the two wheel pairs (moment balance: `N_f = m g (a cos(theta) - (b + r) sin(theta)) / d`),
  the slope's friction and each pair's gearmotor torque line (stall 1.57 N m at 85 % supply, 612 rpm
  free speed: published, 5.4); driven for a fixed time the roll also shortens where the motors can
  only climb below the speed command. Derivation: `dynamics/climb_indicator.py`.
- **U_coast**: U_climb's variant in which a robot whose traction gives out rolls on against the
  deficit (kinetic friction still pushing) instead of stopping where its rear wheels reach the slope.
- **U_climb+T_a**: U_climb plus the impact's T_a.

No parameter was fitted: every number comes from the platform and the simulation parameters. The
model's structure was not fixed in advance, though: a first version (all four wheels at one friction
limit, rolling on against the deficit) misranked the 40-degree
cases on part of these climbs, and the per-pair loads, the motors' torque line and the stop where
traction gives out were added after that. U_climb is therefore a model chosen on this data set;
U_coast (the per-pair loads, rolling on) is kept to show what the stop changed, and the held-out
configurations below, simulated after U_climb was fixed, test it on fresh data.

## Verdict

{chr(10).join(verdict_lines)}

### On held-out configurations

{_held_out_md(held, out_dir / HELD_OUT / 'climbs.csv')}

## Rank correlation with the simulated height, per case

Spearman rank correlation over the configurations of one (angle, friction) case; `*`: the
configuration the candidate ranks first climbs highest (within {NEAR_BEST:.0%} of the highest climb of
the case).

### Thesis protocol (fixed time)

{_case_table(scores, "thesis")}

### Driven until stall

{_case_table(scores, "until-stall")}

### Within one angle, the three frictions together

{_angle_table(df)}

### Summary

{_table(["protocol", "candidate", "least rank", "median rank", "first-ranked climbs highest"], sum_rows)}

## Optimised configurations, simulated

The verified maximum of T_a and of `climb` (the `climb` indicator as `optimise --indicator climb`
defines it: friction 0.8 and the fixed-time protocol) at each angle, simulated at every friction in
both protocols (COM height gain, m). With the platform's collision margin ({margin_mm:g} mm):

{_optimised_table(optimised[optimised["margin"] == "platform"])}

The NLP keeps the links' capsules (the platform's `link_radius_m` = {radius_mm:g} mm, the capsules the
simulation collides) and the body corners that margin clear of the terrain. With the margin raised to
that radius (the same optimisations otherwise):

{_optimised_table(optimised[optimised["margin"] == "link radius"])}

## Where U_climb falls short

{_shortfalls(scores)}

## What it means, and its limits

Driven at a speed command the climb is set by geometry and traction, not by the impact: the speed
controller restores within a fraction of a second the speed the impact removes, and wherever
traction holds T_a ranks the configurations in reverse order of their climb (the configurations that
keep much energy through the impact reach their front wheel far ahead of a centre of mass that then
rises least for the same roll). Where traction gives out (tan(theta) above the friction
coefficient) the height is set by how far up the slope the centre of mass is when the rear wheels
reach it: there T_a's sign flips.
U_climb switches between the two regimes from the model's normal loads. Its limits: a rigid body on
two wheel pairs of one radius, quasi-static normal loads, the rear-on-flat phase taken as driven at
speed, the speed-up from rest and the braking after the drive stops left out, and MuJoCo's soft
friction (which lets a slipping robot slow faster than Coulomb friction) not modelled. In the
fixed-time protocol the height also depends on how fast the robot actually climbs, which the model
takes as the speed command wherever traction and the motors suffice: the two cases above where its
first choice falls short are of that kind (traction holds, the robot climbs slower than commanded).
An optimum of `climb` presses the front links towards the slope (the tucked front wheel brings the
centre of mass over it): where it lies on the NLP's clearance constraint, the simulated links, thicker
than the margin, may touch the slope first, and such an optimum cannot be simulated (the table above).
"""
    path = out_dir.parent / "driven_indicator.md"
    write_text(path, text)
    return path
