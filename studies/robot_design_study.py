"""``admissible design --robot CARD --param NAME=MIN:MAX ...``: design any robot card.

Searches the card's design parameters with the joint angles, robust over the terrains
``--angles`` x ``--yaws`` (and ``--side``), through
:func:`optim.robot_design.optimise_robot_design`; prints the design, the verified optimum
on every terrain with its binding constraints, and the comparison with the card's own
values. With ``--output DIR`` it also writes ``DIR/robot_design.md`` and
``DIR/robot_design.csv`` (one row per terrain: the terrain, the design's parameter values,
value, joint angles in degrees, contacts and binding constraints, then the card's own
design's value and joint angles with the prefix ``baseline_``), atomically, entered into
the folder's manifest.
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import math
from pathlib import Path

from admissible_energy.dynamics.errors import InputError

from admissible_energy.studies.infra.atomic import output_folder
from admissible_energy.studies.infra.file_set import SetFile, write_set
from admissible_energy.studies.infra.provenance import markdown_versions
from admissible_energy.studies.cli.ranges import check_angles_deg, named_values, parse_range

DESIGN_CSV = "robot_design.csv"
DESIGN_MD = "robot_design.md"
#: Default points per parameter of the design grid (each point: one optimisation per terrain).
DEFAULT_GRID = 3
#: Final compass step, as a fraction of each parameter's range.
DESIGN_TOLERANCE = 0.01


def uses_robot(args: argparse.Namespace) -> bool:
    """Whether ``design`` designs a robot card (``--robot``, ``--param`` or ``--yaws``)."""
    if args.robot or args.param or args.yaws:
        from admissible_energy.studies.cli.robot_commands import refuse_ensemble

        refuse_ensemble(args, "--robot, --param, --yaws")
        if args.platform or args.ensemble is not None or args.upper_bounds or args.lower_bounds:
            raise InputError("--platform, --ensemble, --upper-bounds and --lower-bounds belong to the planar link-length "
                             "design; a card's design (--robot, --param, --yaws) searches its [parameters]")
        return True
    return False


def parse_params(texts: list[str] | None, card) -> dict[str, tuple[float, float]]:
    """``--param NAME=MIN:MAX`` (repeatable) as ``{name: (min, max)}``."""
    out = {name: _bounds(bounds, f"--param {name}")
           for name, bounds in named_values(texts, "--param", "NAME=MIN:MAX").items()}
    if not out:
        names = ", ".join(p.name for p in card.parameters) or "none"
        raise InputError(f"design --robot needs at least one --param NAME=MIN:MAX (card {card.name!r} has: {names})")
    return out


def _bounds(text: str, option: str) -> tuple[float, float]:
    """``MIN:MAX`` as two finite numbers, ``MIN < MAX`` (their range is the card's to judge)."""
    parts = text.split(":")
    try:
        lo, hi = (float(part) for part in parts) if len(parts) == 2 else (math.nan, math.nan)
    except ValueError:
        lo = hi = math.nan
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise InputError(f"{option} is {text[:60]!r}; expected MIN:MAX, two numbers in the parameter's unit")
    if not lo < hi:
        raise InputError(f"{option} is {text[:60]!r}; MIN must be below MAX")
    return lo, hi


def run_robot_design(args: argparse.Namespace) -> int:
    """Check the request, search, print and write (see the module docstring)."""
    from admissible_energy.dynamics.robot.terrain import Terrain
    from admissible_energy.optim.problems import DEFAULT_STARTS_3D, MAX_STARTS
    from admissible_energy.optim.robot_design import check_design_request, optimise_robot_design

    from admissible_energy.studies.cli.robot_commands import card_warnings, load_robot

    card = load_robot(args)
    card_warnings(card)
    bounds = parse_params(args.param, card)
    angles = check_angles_deg(parse_range(args.angles, "--angles"), "--angles")
    yaws = parse_range(args.yaws, "--yaws") if args.yaws else (0.0,)
    for yaw in yaws:
        if not abs(yaw) < 90.0:
            raise InputError(f"--yaws holds {yaw:g}; a yaw must lie in (-90, 90) degrees")
    starts = DEFAULT_STARTS_3D if args.starts is None else args.starts
    if not 1 <= starts <= MAX_STARTS:
        raise InputError(f"--starts is {starts}; it must be a whole number from 1 to {MAX_STARTS}")
    terrains = [Terrain(math.radians(a), math.radians(y), args.side) for a in angles for y in yaws]
    grid = DEFAULT_GRID if args.grid is None else args.grid
    check_design_request(card, terrains, bounds, args.objective, args.robust, grid, DESIGN_TOLERANCE)
    if args.output is not None:
        output_folder(args.output)
    result = optimise_robot_design(card, terrains, bounds, args.objective, args.indicator, args.robust, starts, grid,
                                   DESIGN_TOLERANCE)
    payload = robot_design_payload(result, card.name, args.robot or "thesis_platform")
    payload["command"] = command_line(args)
    if args.output is not None:
        out = Path(args.output)
        # One set: a run killed while writing leaves the old pair or the new one.
        write_set(out, [SetFile(out / DESIGN_CSV, design_csv(payload), "--output"),
                        SetFile(out / DESIGN_MD, design_markdown(payload), "--output")], "admissible design --robot",
                  None)
    print(json.dumps(payload, allow_nan=False) if args.json else design_text(payload))
    if args.output is not None and not args.json:
        print(f"wrote {Path(args.output) / DESIGN_MD} and {Path(args.output) / DESIGN_CSV}")
    return 0


def command_line(args: argparse.Namespace) -> str:
    """The ``design`` command that reproduces this design (output folder shown as ``DIR``)."""
    parts = ["admissible design", f"--robot {args.robot or 'thesis_platform'}", f"--angles {args.angles}"]
    parts += [f"--yaws {args.yaws}"] if args.yaws else []
    parts += [f"--side {args.side}"] if args.side != "both" else []
    parts += [f"--{o} {getattr(args, o)}" for o in ("passive", "locked") if getattr(args, o)]
    parts += [f"--param {text}" for text in args.param]
    parts += [f"--objective {args.objective}", f"--indicator {args.indicator}", f"--robust {args.robust}"]
    parts += [f"--starts {args.starts}"] if args.starts is not None else []
    parts += [f"--grid {args.grid}"] if args.grid is not None else []
    return " ".join(parts + (["--output DIR"] if args.output is not None else []))


def _number(value: float) -> float | None:
    return value if math.isfinite(value) else None


def _optimum(result) -> dict | None:
    if result is None:
        return None
    return {"value_J": result.value_J, "q_deg": {j: math.degrees(v) for j, v in result.joints.items()},
            "active_contacts": list(result.indicators.active_contacts),
            "binding_constraints": list(result.binding_constraints)}


def robot_design_payload(result, card_name: str, source: str) -> dict:
    """The design as JSON-ready data (also what ``--json`` prints)."""
    return {
        "robot": card_name, "source": source, "objective": result.objective, "indicator": result.indicator,
        "robust": result.robust, "bounds": {n: list(b) for n, b in zip(result.names, result.bounds)},
        "design": dict(zip(result.names, result.values)), "robust_value_J": result.robust_value_J,
        "at_bound": {n: ("lower" if v <= lo else "upper") for n, v, (lo, hi) in zip(result.names, result.values,
                                                                                   result.bounds) if v <= lo or v >= hi},
        "baseline": dict(zip(result.names, result.baseline_values)),
        "baseline_value_J": _number(result.baseline_value_J), "improvement_J": _number(result.improvement_J),
        "evaluations": result.evaluations, "solve_time_s": result.solve_time_s,
        "terrains": [{"angle_deg": round(math.degrees(t.angle_rad), 9), "yaw_deg": round(math.degrees(t.yaw_rad), 9),
                      "side": t.side,
                      "design": _optimum(r), "baseline": _optimum(b)}
                     for t, r, b in zip(result.terrains, result.results, result.baseline_results)],
    }


def _fmt(value: float | None, spec: str) -> str:
    return "none" if value is None else format(value, spec)


def design_text(payload: dict) -> str:
    """What ``design --robot`` prints."""
    design = ", ".join(f"{n} = {v:.6g}" for n, v in payload["design"].items())
    own = ", ".join(f"{n} = {v:.6g}" for n, v in payload["baseline"].items())
    lines = [f"design         {design}  ({payload['robust']} {payload['indicator']} {payload['robust_value_J']:.6f} J)",
             f"card's own     {own}  ({_fmt(payload['baseline_value_J'], '.6f')} J)",
             f"improvement    {_fmt(payload['improvement_J'], '+.6f')} J; {payload['evaluations']} designs evaluated "
             f"in {payload['solve_time_s']:.1f} s{_bound_note(payload)}"]
    for t in payload["terrains"]:
        d = t["design"]
        lines.append(f"slope {t['angle_deg']:g} deg yaw {t['yaw_deg']:g} ({t['side']}): {d['value_J']:.6f} J, binding "
                     f"{', '.join(d['binding_constraints']) or 'none'}")
    return "\n".join(lines)


def design_csv(payload: dict) -> str:
    """``robot_design.csv`` text: one row per terrain (see the module docstring)."""
    names = list(payload["design"])
    joints = list(payload["terrains"][0]["design"]["q_deg"])
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(["angle_deg", "yaw_deg", "side", *names, "value_J", *(f"{j}_deg" for j in joints),
                     "active_contacts", "binding_constraints", *(f"baseline_{n}" for n in names), "baseline_value_J",
                     *(f"baseline_{j}_deg" for j in joints)])
    for t in payload["terrains"]:
        d, b = t["design"], t["baseline"]
        writer.writerow([repr(t["angle_deg"]), repr(t["yaw_deg"]), t["side"], *(repr(payload["design"][n]) for n in names),
                         repr(d["value_J"]), *(repr(d["q_deg"][j]) for j in joints), ";".join(d["active_contacts"]),
                         ";".join(d["binding_constraints"]), *(repr(payload["baseline"][n]) for n in names),
                         "" if b is None else repr(b["value_J"]),
                         *("" if b is None else repr(b["q_deg"][j]) for j in joints)])
    return buf.getvalue()


def _bound_note(payload: dict) -> str:
    """A sentence naming the parameters the design leaves on a bound (wider bounds may do better)."""
    at = payload["at_bound"]
    if not at:
        return ""
    listed = ", ".join(f"{n} on its {side} bound" for n, side in at.items())
    return f" The design has {listed}: wider bounds may give more."


def design_markdown(payload: dict) -> str:
    """``robot_design.md`` text: the design, its optimum on every terrain, the card's own."""
    names = list(payload["design"])
    lines = [f"# Design of {payload['robot']}: {payload['objective']}imise {payload['indicator']}", "",
             f"Generated by `{payload['command']}`.", "",
             f"Card `{payload['source']}`. Robust value over the terrains: {payload['robust']}. Bounds: "
             + ", ".join(f"{n} {lo:g} to {hi:g}" for n, (lo, hi) in payload["bounds"].items())
             + f". Search: grid and compass over the parameters, a verified 3-D optimum over the joint angles on every "
             f"terrain for each of the {payload['evaluations']} designs evaluated.", "",
             "| | " + " | ".join(names) + " | robust value (J) |", "|---|" + "---|" * (len(names) + 1),
             "| design | " + " | ".join(f"{payload['design'][n]:.6g}" for n in names)
             + f" | {payload['robust_value_J']:.6f} |",
             "| card's own | " + " | ".join(f"{payload['baseline'][n]:.6g}" for n in names)
             + f" | {_fmt(payload['baseline_value_J'], '.6f')} |", "",
             f"Improvement: {_fmt(payload['improvement_J'], '+.6f')} J.{_bound_note(payload)}", "",
             "| slope (deg) | yaw (deg) | side | design (J) | card's own (J) | binding constraints |",
             "|---|---|---|---|---|---|"]
    for t in payload["terrains"]:
        own = t["baseline"]["value_J"] if t["baseline"] else None
        lines.append(f"| {t['angle_deg']:g} | {t['yaw_deg']:g} | {t['side']} | {t['design']['value_J']:.6f} | "
                     f"{_fmt(own, '.6f')} | {', '.join(t['design']['binding_constraints']) or 'none'} |")
    return "\n".join(lines) + "\n\n" + markdown_versions()
