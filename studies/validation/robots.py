"""``validate --robot``: simulated impacts of robot cards against the 3-D model's T_a.

``admissible validate --robot thesis_platform,rocker_bogie[,...|all] [--grid full|small|tiny]
[--output results/robot3d]`` writes, for every robot named (``all``: every shipped one):

- the **impact check**: configurations (the card's defaults and random ones within the
  joint limits, by group) x slope angles x yaws of the slope, each a coasting climb
  with rigid joints (:func:`dynamics.simulation.card_climb.simulate_card_climb`,
  ``until="impact"``), its energy just after impact against the 3-D model's T_a with
  free spins, with frictionless contacts (the impact model's normal impulses, thesis
  4.2) and again with the simulation parameters' friction. A balanced card (a robot on
  two wheels, met at its balanced pitch; its run stops after the impact window, the
  simulation having no balance controller) has its own, shallower slopes
  (:data:`BALANCED_GRIDS`): Upkie's published ankle boxes reach beyond its tyres, so on
  steeper or more yawed slopes its ankle meets the slope before its wheel, where the
  model's wheel contact does not apply;
- for the thesis platform, the **unlocked differential** (the experiment thesis Chapter 6
  proposes): its default configuration on yawed and one-sided slopes, the differential
  locked and unlocked, the energy after impact against T_a (frictionless) and the
  whole climb with friction (height gained, ``U_g``);

into ``simulation.csv``, ``simulation_differential.csv``, ``simulation.md`` and
``simulation.png``, all written once every climb has run, each atomically. A case whose
set-up the robot cannot take (no contact pose, a part in the terrain) is drawn again with
another random configuration, up to :data:`MAX_DRAWS` times, and counted as skipped if none
fits (every draw it rejected is counted); one that diverges or is not resolved is failed,
and the study goes on. The climbs
run one after another in this process (about half a minute for the full grid of two
robots); the planar study's ``--workers``, ``--scheduler``, ``--platform``, ``--parts`` and
``--repair`` are refused, its ``--backend`` is not used.
"""

from __future__ import annotations

import csv
import datetime
import io
import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from admissible_energy.dynamics.errors import AdmissibleError, InputError, RunError

from admissible_energy.studies.infra import manifest
from admissible_energy.studies.infra.atomic import write_text, write_with

#: Study sizes: configurations per robot (the defaults first), slope angles and yaws (degrees).
GRIDS: dict[str, tuple[int, tuple[float, ...], tuple[float, ...]]] = {
    "full": (5, (15.0, 25.0, 35.0, 45.0, 55.0), (0.0, 10.0, 20.0, 30.0, 45.0)),
    "small": (2, (20.0, 40.0), (0.0, 20.0)),
    "tiny": (1, (30.0,), (0.0, 20.0)),
}
#: The same sizes for a balanced card (see the module docstring): slopes and yaws it meets wheel first.
BALANCED_GRIDS: dict[str, tuple[int, tuple[float, ...], tuple[float, ...]]] = {
    "full": (5, (10.0, 12.5, 15.0, 17.5, 20.0), (0.0, 5.0, 10.0, 15.0, 20.0)),
    "small": (2, (10.0, 15.0), (0.0, 10.0)),
    "tiny": (1, (10.0,), (0.0, 10.0)),
}
#: Agreement asked of the impact check: this share of the cases within this relative error.
SHARE, TOLERANCE = 0.95, 0.02
#: Terrains of the unlocked-differential experiment: (angle, yaw, side), degrees.
DIFFERENTIAL_TERRAINS = ((25.0, 15.0, "both"), (35.0, 15.0, "both"), (35.0, 30.0, "both"), (35.0, 45.0, "both"),
                         (25.0, 0.0, "left"), (35.0, 0.0, "left"))
#: Random configurations drawn at most per configuration kept, and per case whose set-up fails.
MAX_DRAWS = 50


def shipped_robots() -> tuple[str, ...]:
    """Names of the built-in robot cards (every one the simulation takes)."""
    from importlib import resources

    folder = Path(str(resources.files("admissible_energy.dynamics.descriptions")))
    return tuple(sorted(p.name for p in folder.iterdir() if (p / "card.toml").is_file()))


def grid_of(card: Any, grid: str) -> tuple[int, tuple[float, ...], tuple[float, ...]]:
    """Configurations, slope angles and yaws (degrees) of a card's impact check."""
    return (BALANCED_GRIDS if card.balanced else GRIDS)[grid]


def robot_names(text: str) -> tuple[str, ...]:
    """``--robot`` of ``validate``: comma-separated card files or built-in names, or ``all``."""
    names = tuple(n.strip() for n in text.split(","))
    if not any(names):
        raise InputError("--robot is empty; give card files or built-in names, comma-separated, or all")
    # An empty or repeated entry is a typing slip: it would drop a robot or simulate one twice.
    if "" in names:
        raise InputError(f"--robot is {text[:120]!r}: entry {names.index('') + 1} is empty; give card files or "
                         "built-in names, comma-separated, or all")
    repeated = sorted({n for n in names if names.count(n) > 1})
    if repeated:
        raise InputError(f"--robot is {text[:120]!r}: {repeated[0][:60]!r} is given twice; give each robot once")
    if "all" in names and len(names) > 1:
        raise InputError(f"--robot is {text[:120]!r}: all names every built-in robot and takes no other")
    return shipped_robots() if names == ("all",) else names


def configurations(card: Any, n: int, seed: int) -> list[dict[str, float]]:
    """The card's default configuration and ``n - 1`` random ones within the joint limits
    (one value per group, or per given joint where the card has no groups), each with a
    contact pose on a 30-degree slope."""
    from admissible_energy.dynamics.robot.indicators3d import evaluate3d
    from admissible_energy.dynamics.robot.terrain import Terrain

    rng = np.random.default_rng(seed)
    units = dict(card.groups) if card.groups else {name: (name,) for name in card.given}
    out: list[dict[str, float]] = [{}]
    for _ in range(MAX_DRAWS * n):
        if len(out) >= n:
            break
        values = {name: float(rng.uniform(*card.joints[members[0]].limits_rad)) for name, members in units.items()}
        try:
            evaluate3d(card, Terrain(math.radians(30.0)), values)
        except AdmissibleError:
            continue
        out.append(values)
    return out


def _case(card: Any, params: Any, joints: dict[str, float], angle: float, yaw: float, side: str = "both",
          until: str = "impact") -> dict[str, Any]:
    """One climb as a row: its result, or why it has none."""
    from admissible_energy.dynamics.errors import PoseError
    from admissible_energy.dynamics.robot.terrain import Terrain
    from admissible_energy.dynamics.simulation.card_climb import simulate_card_climb

    try:
        r = simulate_card_climb(card, params, Terrain(math.radians(angle), math.radians(yaw), side), joints,
                                until=until, keep_recording=False)
    except (InputError, PoseError) as exc:
        return {"outcome": "skipped", "reason": str(exc)}
    except RunError as exc:
        return {"outcome": "failed", "reason": str(exc)}
    return {"outcome": "ok", "reason": "", "T": r.prediction.T_J, "Ta": r.Ta_J, "E_after": r.E_after_J,
            "error": r.error, "first_contact": ";".join(r.prediction.touching),
            "slope_wheels": ";".join(r.slope_wheels), "other_contacts": ";".join(r.other_contacts),
            "height_gain_m": r.height_gain_m, "U_g": r.U_g_J, "status": r.status}


def impact_rows(name: str, grid: str, seed: int, params_path: str | None) -> list[dict[str, Any]]:
    """The impact check of one robot: every case frictionless and with the parameters' friction."""
    from admissible_energy.dynamics.robot.card import load_card
    from admissible_energy.dynamics.simulation.parameters import load_card_parameters

    card = load_card(name)
    params = load_card_parameters(name, params_path)
    n, angles, yaws = grid_of(card, grid)
    rows = []
    for c, joints in enumerate(configurations(card, n, seed)):
        for a, angle in enumerate(angles):
            for y, yaw in enumerate(yaws):
                for friction in (0.0, params["contact.friction"]):
                    draw = np.random.default_rng([seed, c, a, y])  # the same redraws with and without friction
                    case = _drawn_case(card, params.replace(contact__friction=friction), joints, angle, yaw, draw)
                    rows.append({"robot": name, "balanced": card.balanced, "configuration": f"c{c}",
                                 "angle_deg": angle, "yaw_deg": yaw, "friction": friction, **case})
    return rows


def _drawn_case(card: Any, params: Any, joints: dict[str, float], angle: float, yaw: float,
                rng: np.random.Generator) -> dict[str, Any]:
    """A case of the impact check: ``joints``, or while its set-up fails (skipped) another
    random configuration within the limits, at most :data:`MAX_DRAWS` in all."""
    units = dict(card.groups) if card.groups else {name: (name,) for name in card.given}
    rejected = 0
    while True:
        row = _case(card, params, joints, angle, yaw)
        label = "default" if not joints else " ".join(f"{k}={math.degrees(v):.1f}" for k, v in joints.items())
        rejected += row["outcome"] == "skipped"
        if row["outcome"] != "skipped" or rejected >= MAX_DRAWS:
            return {"joints_deg": label, "rejected_draws": rejected, **row}
        joints = {name: float(rng.uniform(*card.joints[members[0]].limits_rad)) for name, members in units.items()}


def differential_rows(params_path: str | None) -> list[dict[str, Any]]:
    """The thesis platform's default configuration, differential locked and unlocked, on asymmetric terrain."""
    from admissible_energy.dynamics.robot.card import load_card
    from admissible_energy.dynamics.simulation.parameters import load_card_parameters

    locked = load_card("thesis_platform")
    cards = {"locked": locked, "unlocked": locked.with_roles({"differential_left": "passive"})}
    params = load_card_parameters("thesis_platform", params_path)
    rows = []
    for angle, yaw, side in DIFFERENTIAL_TERRAINS:
        for role, card in cards.items():
            impact = _case(card, params.replace(contact__friction=0.0), {}, angle, yaw, side)
            climb = _case(card, params, {}, angle, yaw, side, until="top")
            rows.append({"angle_deg": angle, "yaw_deg": yaw, "side": side, "differential": role,
                         **{f"impact_{k}": v for k, v in impact.items()}, **{f"climb_{k}": v for k, v in climb.items()}})
    return rows


def _csv(rows: list[dict[str, Any]]) -> str:
    columns: list[str] = []
    for row in rows:
        columns += [k for k in row if k not in columns]
    buf = io.StringIO()
    writer = csv.DictWriter(buf, columns, lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    return buf.getvalue()


def summary(rows: list[dict[str, Any]], robot: str, friction: bool) -> dict[str, Any]:
    """Counts and errors of one robot's impact check, frictionless or with friction."""
    mine = [r for r in rows if r["robot"] == robot and (r["friction"] > 0.0) == friction]
    done = [r for r in mine if r["outcome"] == "ok"]
    errors = np.array([r["error"] for r in done])
    within = int(np.sum(np.abs(errors) <= TOLERANCE)) if len(errors) else 0
    ran = len(done) + sum(r["outcome"] == "failed" for r in mine)
    return {"cases": len(mine), "ran": ran, "skipped": len(mine) - ran, "within": within,
            "rejected": int(sum(r.get("rejected_draws", 0) for r in mine)),
            "share": within / ran if ran else 0.0, "median": float(np.median(errors)) if len(errors) else math.nan,
            "worst": float(errors[np.argmax(np.abs(errors))]) if len(errors) else math.nan}


def run_robot_validation(robots: tuple[str, ...], output: str | Path, grid: str = "full", seed: int = 20240601,
                         params_path: str | None = None, plots: bool = True) -> list[Path]:
    """Run the study (see the module docstring) and write its files; returns their paths."""
    from .robots_report import figure, report_markdown

    if grid not in GRIDS:
        raise InputError(f"--grid is {grid!r}; allowed: {', '.join(GRIDS)}")
    t0 = time.perf_counter()
    rows = [row for name in robots for row in impact_rows(name, grid, seed, params_path)]
    differential = differential_rows(params_path) if "thesis_platform" in robots else []
    out = Path(output)
    stamp = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d")
    text = report_markdown(rows, differential, robots, grid, seed, params_path, stamp, time.perf_counter() - t0)
    paths = [out / "simulation.csv"]
    write_text(paths[0], _csv(rows))
    if differential:
        paths.append(out / "simulation_differential.csv")
        write_text(paths[-1], _csv(differential))
    if plots:
        paths.append(out / "simulation.png")
        write_with(paths[-1], lambda tmp: figure(rows, robots, tmp))
    paths.append(out / "simulation.md")
    write_text(paths[-1], text)
    # Several robots, none of them a platform description: the manifest names none.
    manifest.record(out, paths, "admissible validate --robot", None)
    return paths
