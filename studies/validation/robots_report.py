"""The report and figure of ``validate --robot`` (:mod:`studies.validation.robots`)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from admissible_energy.dynamics.simulation.start import RIGID_SETTLE_TIME_CONSTANTS

from .robots import BALANCED_GRIDS, GRIDS, MAX_DRAWS, SHARE, TOLERANCE, summary


def _pct(value: float) -> str:
    return "-" if not math.isfinite(value) else f"{100 * value:+.2f} %"


def _impact_table(rows: list[dict[str, Any]], robots: tuple[str, ...]) -> list[str]:
    lines = ["| robot | contact | cases | skipped | draws rejected | within 2 % | median error | largest error "
             "| holds |",
             "|---|---|---|---|---|---|---|---|---|"]
    for robot in robots:
        for friction in (False, True):
            s = summary(rows, robot, friction)
            mu = next((r["friction"] for r in rows if r["robot"] == robot and (r["friction"] > 0) == friction), 0.0)
            holds = "**yes**" if s["ran"] >= 100 and s["share"] >= SHARE else ("no" if s["ran"] >= 100 else "-")
            lines.append(f"| {robot} | {'friction ' + format(mu, 'g') if friction else 'frictionless'} | {s['ran']} | "
                         f"{s['skipped']} | {s['rejected']} | {s['within']} ({100 * s['share']:.1f} %) | "
                         f"{_pct(s['median'])} | "
                         f"{_pct(s['worst'])} | {holds if not friction else '(sensitivity)'} |")
    return lines


def _by_yaw(rows: list[dict[str, Any]], robots: tuple[str, ...]) -> list[str]:
    yaws = sorted({r["yaw_deg"] for r in rows})
    lines = ["| robot | contact | " + " | ".join(f"yaw {y:g}" for y in yaws) + " |",
             "|---|---|" + "---|" * len(yaws)]
    for robot in robots:
        for friction in (False, True):
            cells = []
            for yaw in yaws:
                errors = [abs(r["error"]) for r in rows if r["robot"] == robot and r["yaw_deg"] == yaw
                          and (r["friction"] > 0) == friction and r["outcome"] == "ok"]
                cells.append(f"{100 * max(errors):.2f} %" if errors else "-")
            lines.append(f"| {robot} | {'friction' if friction else 'frictionless'} | " + " | ".join(cells) + " |")
    return lines


def _differential_table(rows: list[dict[str, Any]]) -> list[str]:
    lines = ["| slope | terrain | differential | first contact | T_a | energy after impact (frictionless) | error | "
             "energy after impact (friction) | height gain (mm) | U_g |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        terrain = f"yaw {r['yaw_deg']:g}" if r["side"] == "both" else f"one-sided ({r['side']})"
        if r["impact_outcome"] != "ok":
            lines.append(f"| {r['angle_deg']:g} | {terrain} | {r['differential']} | {r['impact_outcome']}: "
                         f"{r['impact_reason']} | | | | | | |")
            continue
        climb = (f"{r['climb_E_after']:.4f} | {1e3 * r['climb_height_gain_m']:.1f} | {r['climb_U_g']:.4f}"
                 if r["climb_outcome"] == "ok" else f"{r['climb_outcome']} | | ")
        lines.append(f"| {r['angle_deg']:g} | {terrain} | {r['differential']} | {r['impact_first_contact']} | "
                     f"{r['impact_Ta']:.4f} | {r['impact_E_after']:.4f} | {_pct(r['impact_error'])} | {climb} |")
    return lines


def _differential_findings(rows: list[dict[str, Any]]) -> list[str]:
    pairs = []
    for r in rows:
        if r["differential"] != "locked":
            continue
        u = next(x for x in rows if x["differential"] == "unlocked" and
                 (x["angle_deg"], x["yaw_deg"], x["side"]) == (r["angle_deg"], r["yaw_deg"], r["side"]))
        if r["impact_outcome"] == u["impact_outcome"] == "ok":
            pairs.append((r, u))
    if not pairs:
        return ["No pair of climbs ran."]
    model = [u["impact_Ta"] - r["impact_Ta"] for r, u in pairs]
    simulated = [u["impact_E_after"] - r["impact_E_after"] for r, u in pairs]
    climbed = [(u["climb_U_g"] - r["climb_U_g"]) for r, u in pairs
               if r["climb_outcome"] == u["climb_outcome"] == "ok"]
    higher = sum(g > 0 for g in climbed)
    return [
        f"- Unlocking raises T_a by {min(model):.4f} to {max(model):.4f} J on these terrains (3-D model); in the "
        f"frictionless simulation the energy after impact rises by {min(simulated):.4f} to {max(simulated):.4f} J "
        f"(simulated gain / predicted gain {min(s / m for s, m in zip(simulated, model)):.2f} to "
        f"{max(s / m for s, m in zip(simulated, model)):.2f}).",
        f"- With friction, over the whole climb the unlocked robot gains more height energy U_g on {higher} of "
        f"{len(climbed)} terrains (U_g difference {min(climbed):+.4f} to {max(climbed):+.4f} J)."
        if climbed else "- No pair of whole climbs ran.",
    ]


def _one_sided_note(rows: list[dict[str, Any]]) -> list[str]:
    def worst(one_sided: bool) -> float:
        errors = [abs(r["impact_error"]) for r in rows if (r["side"] != "both") == one_sided
                  and r["impact_outcome"] == "ok"]
        return max(errors) if errors else math.nan

    return [f"- On a one-sided slope met square (yaw 0) one wheel strikes the slope with its flat tread: MuJoCo's "
            "contact spans the tread (a point at each rim), which also resists the wheel's tilt, where the model's "
            "contact is the tread's mid-point; the frictionless energy after impact is off T_a by up to "
            f"{100 * worst(True):.2f} % there, against {100 * worst(False):.2f} % on the yawed slopes, where the "
            "tread's edge touches in both."]


def _outliers(rows: list[dict[str, Any]], robots: tuple[str, ...]) -> list[str]:
    """Where the frictionless cases outside the tolerance had another part on the slope."""
    lines = []
    for robot in robots:
        outside = [r for r in rows if r["robot"] == robot and r["friction"] == 0.0 and r["outcome"] == "ok"
                   and abs(r["error"]) > TOLERANCE]
        if not outside:
            continue
        parts = sorted({c.removesuffix("_slope") for r in outside for c in r["other_contacts"].split(";")
                        if c.endswith("_slope")})
        touched = sum(any(c.endswith("_slope") for c in r["other_contacts"].split(";")) for r in outside)
        lines += ["", f"{robot}: {len(outside)} frictionless case{'s' if len(outside) > 1 else ''} outside "
                  f"{100 * TOLERANCE:.0f} % (errors {', '.join(_pct(r['error']) for r in outside)}); in {touched} of "
                  "them a part other than a wheel touched the slope during the run"
                  + (f" ({', '.join(parts)}): a contact the model's wheel impact does not have" if parts else "")
                  + "."]
    return lines


def _grid_text(rows: list[dict[str, Any]], robots: tuple[str, ...], grid: str) -> list[str]:
    """What the grid was, and for a balanced robot what its run does after the impact."""
    balanced = [robot for robot in robots if any(r["robot"] == robot and r["balanced"] for r in rows)]
    resting = [r for r in robots if r not in balanced]

    def sizes(table: dict, names: list[str]) -> str:
        n, angles, yaws = table[grid]
        return (f"{', '.join(names)}: {n} configurations (the card's defaults and {n - 1} random ones within the "
                f"joint limits, one value per joint group) x slopes {', '.join(f'{a:g}' for a in angles)} deg x yaws "
                f"{', '.join(f'{y:g}' for y in yaws)} deg (both sides)")

    lines = [f"Grid `{grid}`, each case frictionless and with the simulation parameters' friction. "
             + "; ".join(sizes(t, names) for t, names in ((GRIDS, resting), (BALANCED_GRIDS, balanced)) if names)
             + f". A case whose set-up the robot cannot take (no contact pose, a part other than a wheel in the "
             f"terrain at the start) is drawn again with another random configuration, up to {MAX_DRAWS} draws; "
             "*draws rejected* counts them, *skipped* the cases where none fitted."]
    if balanced:
        lines += ["", f"{', '.join(balanced)} stands on two wheels, balanced by its controller (`[approach] "
                  "balanced`): it starts at the balanced pitch of the 3-D model's contact pose (its centre of mass "
                  "over the wheels' contact line), settles only as long as its contacts need "
                  f"({RIGID_SETTLE_TIME_CONSTANTS} contact time constants), and coasts "
                  "into the slope. The impact needs no controller (a finite wheel torque imparts no impulse), but the "
                  "simulation has none for after it: its runs stop after the impact window (status `impact-only`), "
                  "and nothing here says how it climbs. Its slopes are shallower than the other robots': its "
                  "published ankle collision boxes (92 x 68 mm in the wheel plane) reach 57 mm from the axle, beyond "
                  "its 50 mm tyres, so on steeper or more yawed slopes the ankle meets the slope before the wheel "
                  "(a set-up the model's wheel contact does not describe)."]
    return lines


def report_markdown(rows: list[dict[str, Any]], differential: list[dict[str, Any]], robots: tuple[str, ...],
                    grid: str, seed: int, params_path: str | None, stamp: str, wall_s: float) -> str:
    """``simulation.md``: what was simulated, the impact check, the unlocked differential."""
    from admissible_energy.studies.infra.provenance import simulation_versions

    versions = ", ".join(f"{k} {v}" for k, v in simulation_versions().items())
    params = f"`{params_path}`" if params_path else "each robot's own (`simulation.toml` beside its card, the " \
             "thesis platform's `dynamics/descriptions/thesis_platform/thesis_simulation.toml`, or `dynamics/descriptions/simulation_estimates.toml`)"
    checks = {robot: summary(rows, robot, False) for robot in robots}
    held = [robot for robot, s in checks.items() if s["ran"] >= 100 and s["share"] >= SHARE]
    lines = [
        "# Simulated impacts of the robot cards against the 3-D model",
        "",
        f"Generated by `admissible validate --robot {','.join(robots)} --grid {grid}` on {stamp} (UTC), "
        f"{len(rows) + 2 * len(differential)} climbs in {wall_s:.0f} s; seed {seed}; simulation parameters {params}.",
        f"Libraries: {versions}.",
        "",
        "## What the simulation computed",
        "",
        "Each robot is its card and URDF as MuJoCo simulates it (`dynamics/simulation/card_mjcf.py`): a floating "
        "base; every link with the URDF's inertial (checked against the 3-D model's mass matrix and centre of mass "
        "to 1e-12 in the tests); the card's locked joints welded at the configuration (rigid joints), passive joints "
        "free, coupled joints held to their leader by a MuJoCo joint equality with the card's ratio, wheel axles "
        "free (the drive disengaged); wheels as cylinders of the card's radius and width, the URDF's collision "
        "shapes and the card's collision points for the other links. The terrain is the ground and a slope plane "
        "at the angle and yaw given (`dynamics/robot/terrain.py`). Contact: time constant 2 ms, critically damped, "
        "impedance 0.99, timestep 0.5 ms, as for the planar platform.",
        "",
        "A climb starts at the contact pose of the 3-D model (resting on flat ground, settled joints solved), the "
        "slope 2 mm ahead of the wheel the model says meets it first; after the contacts settle, every body gets "
        "the model's pre-impact velocity (the card's approach speed, wheels rolling) and the robot coasts into the "
        "slope. *Energy after impact* is the kinetic energy when the compression of the first wheels' slope contact "
        "ends (their deepest penetration), plus the potential energy gained during it; it is compared with the 3-D "
        "model's T_a with free spins (`evaluate3d`) at the speed the simulated robot has at impact.",
        "",
        *_grid_text(rows, robots, grid),
        "",
        "## Impact check: energy just after impact against T_a",
        "",
        *_impact_table(rows, robots),
        "",
        f"Frictionless contacts are the impact model's own (thesis 4.2: normal impulses only): that is the check, "
        f"at least {100 * SHARE:.0f} % of at least 100 cases per robot within {100 * TOLERANCE:.0f} %. It holds "
        f"for {', '.join(held) or 'no robot'}. The energy after impact is a little below T_a in nearly every case "
        "(the soft contact still holds part of the energy at the end of compression, and gravity and the ground "
        "contacts act over its few milliseconds).",
        *_outliers(rows, robots),
        "",
        "With friction the simulated physics is no longer the model's. On an unyawed slope the first wheels' "
        "contact slips along their rims, which their free spins relieve at little cost, as in the planar "
        "validation; on a yawed slope the wheel meets the slope with the edge of its tread and its contact slips "
        "partly across the rim, which the spin cannot relieve: friction there takes energy the model's "
        "frictionless impulses keep, the more the steeper the slope. Largest error by yaw:",
        "",
        *_by_yaw(rows, robots),
        "",
    ]
    if differential:
        lines += [
            "## The thesis platform's differential unlocked (thesis Chapter 6)",
            "",
            "The thesis kept its suspension differential locked and proposed, as future work, experiments with it "
            "unlocked on terrain that is not symmetric. Simulated here: the default configuration [45 45 -45 -45], "
            "the differential locked (welded) and unlocked (a free joint, the other side coupled with ratio -1), "
            "on yawed and one-sided slopes; T_a is the 3-D model's with the differential locked or passive at "
            "impact; the energy after impact frictionless; the whole climb with friction, to its highest point.",
            "",
            *_differential_table(differential),
            "",
            *_differential_findings(differential),
            *_one_sided_note(differential),
            "",
        ]
    lines += [
        "## What this does not show",
        "",
        "Agreement says that the 3-D impact model is right about a rigid-jointed robot of the card's geometry and "
        "inertia on a stiff contact without friction, as the model assumes; the contact parameters are estimates "
        "(their provenance is in the parameters files), and each robot's numbers are its card's, with the "
        "provenance it gives (the example rover's are all estimated). Servo-held joints (`simulate --robot --joints servo`) yield at "
        "impact and keep more energy than T_a; they are not part of this check.",
        "",
    ]
    return "\n".join(lines)


def figure(rows: list[dict[str, Any]], robots: tuple[str, ...], path: Path) -> None:
    """Energy after impact against T_a, one panel per robot, frictionless and with friction."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(robots), figsize=(4.2 * len(robots), 4.0), constrained_layout=True, squeeze=False)
    for ax, robot in zip(axes[0], robots):
        for friction, colour in ((False, "tab:blue"), (True, "tab:orange")):
            done = [r for r in rows if r["robot"] == robot and (r["friction"] > 0) == friction and r["outcome"] == "ok"]
            if done:
                ax.scatter([r["Ta"] for r in done], [r["E_after"] for r in done], s=8, color=colour,
                           label="friction" if friction else "frictionless")
        values = [v for r in rows if r["robot"] == robot and r["outcome"] == "ok" for v in (r["Ta"], r["E_after"])]
        if values:
            lo, hi = min(values), max(values)
            span = np.array([lo, hi])
            ax.plot(span, span, color="k", lw=0.8, label="T_a")
            ax.fill_between(span, (1 - TOLERANCE) * span, (1 + TOLERANCE) * span, color="k", alpha=0.1,
                            label="within 2 %")
        ax.set_title(Path(robot).stem if robot.endswith(".toml") else robot, fontsize=9)
        ax.set_xlabel("T_a, 3-D model (J)")
        ax.set_ylabel("energy after impact, simulated (J)")
        ax.legend(fontsize=7, loc="best")
    fig.savefig(path, dpi=110, format="png")
    plt.close(fig)
