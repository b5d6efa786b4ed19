"""The ``design`` command: best link lengths for one or several obstacle angles.

Prints the best shared upper and lower link lengths found by
:func:`optim.link_design.optimise_design`, the optimal configuration at each angle and the
improvement over the platform's own lengths; with ``--output DIR`` also writes
``DIR/design.md`` (a summary) and ``DIR/design.csv`` (one row per angle), atomically.

``design.csv`` columns: ``angle_deg``; ``upper_link_m, lower_link_m`` (design, m);
``RE, RS, FS, FE`` (rad) and ``RE_deg ... FE_deg``; ``value_J``; the same for the
platform's own lengths with the prefix ``baseline_``; ``binding_constraints`` and
``active_contacts`` of the design optimum (``;``-separated).
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import math
from pathlib import Path
from typing import TYPE_CHECKING

from admissible_energy.dynamics.errors import InputError
from admissible_energy.dynamics.platform import JOINTS, Platform

from admissible_energy.studies.infra.atomic import output_folder
from admissible_energy.studies.infra.file_set import SetFile, write_set
from admissible_energy.studies.infra.manifest import platform_identity, platform_text
from admissible_energy.studies.infra.provenance import markdown_versions
from admissible_energy.studies.cli.ranges import check_angles_deg, parse_bounds, parse_range

if TYPE_CHECKING:
    from admissible_energy.optim.design import DesignResult

DESIGN_CSV = "design.csv"
DESIGN_MD = "design.md"


def _cmd_design(args: argparse.Namespace) -> int:
    from admissible_energy.dynamics.platform import load_platform
    from admissible_energy.optim.link_design import optimise_design

    from .robot_design_study import run_robot_design, uses_robot

    if uses_robot(args):
        return run_robot_design(args)
    args.upper_bounds = args.upper_bounds or "0.057:0.109"
    args.lower_bounds = args.lower_bounds or "0.057:0.150"
    args.grid = 5 if args.grid is None else args.grid
    angles = check_angles_deg(parse_range(args.angles, "--angles"), "--angles")
    upper = parse_bounds(args.upper_bounds, "--upper-bounds")
    lower = parse_bounds(args.lower_bounds, "--lower-bounds")
    from admissible_energy.optim.link_design import MAX_DESIGN_GRID
    from admissible_energy.optim.problems import MAX_STARTS

    if args.starts is not None and not 1 <= args.starts <= MAX_STARTS:
        raise InputError(f"--starts is {args.starts}; it must be a whole number from 1 to {MAX_STARTS}")
    if not 2 <= args.grid <= MAX_DESIGN_GRID:
        raise InputError(f"--grid is {args.grid}; it must be a whole number from 2 to {MAX_DESIGN_GRID}")
    platform = load_platform(args.platform)
    # A bad ensemble is bad input: refused before the design search, not after it.
    members = None if args.ensemble is None else ensemble_members(args.ensemble, platform, args.platform)
    if args.output is not None:
        output_folder(args.output)
    result = optimise_design(platform, [math.radians(a) for a in angles], args.objective, args.indicator,
                             args.robust, upper, lower, n_starts=args.starts, grid=args.grid)
    payload = design_payload(result, platform.name, (upper, lower))
    if members is not None:
        payload["ensemble"] = ensemble_payload(args.ensemble, members, result)
    if args.output is not None:
        write_design(Path(args.output), payload, platform_identity(platform.name, platform_text(args.platform)))
    if args.json:
        print(json.dumps(payload, allow_nan=False))
    else:
        print(design_text(payload))
        if args.output is not None:
            print(f"wrote {Path(args.output) / DESIGN_MD} and {Path(args.output) / DESIGN_CSV}")
    return 0


def design_payload(result: "DesignResult", platform_name: str,
                   bounds: tuple[tuple[float, float], tuple[float, float]]) -> dict:
    """JSON-ready summary of a :class:`optim.design.DesignResult` (angles in degrees, energies in J)."""
    per_angle = []
    for k, angle in enumerate(result.angles_rad):
        r = result.results[k]
        per_angle.append({
            "angle_deg": math.degrees(angle),
            "q_rad": dict(zip(JOINTS, map(float, result.q_rad[k]))),
            "q_deg": {j: math.degrees(v) for j, v in zip(JOINTS, result.q_rad[k])},
            "value_J": float(result.values_J[k]),
            "baseline_q_rad": dict(zip(JOINTS, map(_json_float, result.baseline_q_rad[k]))),
            "baseline_q_deg": {j: _json_float(math.degrees(v)) for j, v in zip(JOINTS, result.baseline_q_rad[k])},
            "baseline_value_J": _json_float(result.baseline_values_J[k]),
            "binding_constraints": list(r.binding_constraints),
            "active_contacts": list(r.indicators.active_contacts),
            "max_violation": r.max_violation,
        })
    return {
        "platform": platform_name,
        "objective": result.objective,
        "indicator": result.indicator,
        "robust": result.robust,
        "bounds_m": {"upper": list(bounds[0]), "lower": list(bounds[1])},
        "lengths_m": {"upper": result.lengths_m[0], "lower": result.lengths_m[1]},
        "baseline_lengths_m": {"upper": result.baseline_lengths_m[0], "lower": result.baseline_lengths_m[1]},
        "robust_value_J": result.robust_value_J,
        "baseline_value_J": _json_float(result.baseline_value_J),
        "improvement_J": _json_float(result.improvement_J),
        "improvement_pct": _json_float(result.improvement_pct),
        "angles": per_angle,
        "method": result.method,
        "evaluations": result.evaluations,
        "solve_time_s": result.solve_time_s,
    }


def ensemble_members(ensemble: str, platform: Platform, platform_file: str | None) -> list[Platform]:
    """The members of the ensemble ``ensemble`` ("" = built-in) on ``platform``, read from
    ``platform_file`` (``None``: the built-in one)."""
    from admissible_energy.dynamics.ensemble import load_ensemble
    from admissible_energy.dynamics.platform import default_platform_path

    return load_ensemble(ensemble or None, platform, platform_file or str(default_platform_path()))


def ensemble_payload(ensemble: str, members: list[Platform], result: "DesignResult") -> dict:
    """The design's improvement on every member of the ensemble ``ensemble`` ("" = built-in)."""
    from admissible_energy.dynamics.ensemble import default_ensemble_path

    from .ensemble_spread import design_spread

    sp = design_spread(members, result.angles_rad, result.objective, result.indicator, result.robust,
                       result.lengths_m, result.baseline_lengths_m)
    return {"file": ensemble or f"built-in {default_ensemble_path().name}", "members": sp.members,
            "failed": sp.failed, "design_J": sp.design_J, "baseline_J": sp.baseline_J,
            "improvement_J": sp.improvement_J, "improved": sp.improved}


def _ensemble_lines(payload: dict) -> list[str]:
    e = payload.get("ensemble")
    if e is None:
        return []
    imp, base = e["improvement_J"], e["baseline_J"]
    spread_own = base["max"] - base["min"]
    fmt = lambda s: f"{s['min']:.6f} / {s['median']:.6f} / {s['max']:.6f}"  # noqa: E731
    return [
        "",
        f"## Over the calibration ensemble ({e['members']} members of `{e['file']}`, {e['failed']} failed)",
        "",
        "| | min / median / max (J) |",
        "|---|---|",
        f"| robust value, design lengths | {fmt(e['design_J'])} |",
        f"| robust value, own lengths | {fmt(base)} |",
        f"| improvement on the same member | {fmt(imp)} |",
        "",
        _ensemble_verdict(payload, e, spread_own),
    ]


def _ensemble_verdict(payload: dict, e: dict, spread_own: float) -> str:
    """Does the design's improvement exceed the spread over the ensemble?"""
    imp = e["improvement_J"]
    gain = payload["improvement_J"] or 0.0
    text = (f"The design improves the robust value on {e['improved']} of {e['members']} members, by "
            f"{imp['min']:+.6f} J at least. Over the members the robust value with the platform's own lengths "
            f"spreads over {spread_own:.6f} J against an improvement of {gain:+.6f} J on the calibrated platform: ")
    if imp["min"] > 0.0 and spread_own < gain:
        return text + "the gain exceeds the calibration's uncertainty."
    if imp["min"] > 0.0:
        return text + "the gain holds on every member, though the value itself is less certain than the gain."
    return text + "the calibration's uncertainty can undo the gain."


def _json_float(value: float) -> float | None:
    value = float(value)
    return value if math.isfinite(value) else None


def _fmt(value: float | None, spec: str) -> str:
    return "n/a" if value is None else format(value, spec)


def design_text(payload: dict) -> str:
    """Human-readable summary of a design payload."""
    lengths, own = payload["lengths_m"], payload["baseline_lengths_m"]
    angles = ", ".join(f"{a['angle_deg']:g}" for a in payload["angles"])
    several = len(payload["angles"]) > 1
    label = payload["robust"] if several else "value"
    lines = [
        f"{payload['objective']}imise {payload['indicator']} at {angles} deg"
        f"{' (' + payload['robust'] + ' over the angles)' if several else ''} on {payload['platform']}",
        f"best lengths   upper {lengths['upper']:.4f} m, lower {lengths['lower']:.4f} m "
        f"(bounds upper {payload['bounds_m']['upper']}, lower {payload['bounds_m']['lower']} m)",
        f"own lengths    upper {own['upper']:.4f} m, lower {own['lower']:.4f} m",
        f"{'angle (deg)':>11}  {'RE':>8} {'RS':>8} {'FS':>8} {'FE':>8} (deg)  {'design (J)':>10}  {'own (J)':>10}",
    ]
    for a in payload["angles"]:
        q = a["q_deg"]
        lines.append(f"{a['angle_deg']:>11g}  {q['RE']:>8.3f} {q['RS']:>8.3f} {q['FS']:>8.3f} {q['FE']:>8.3f}"
                     f"        {a['value_J']:>10.6f}  {_fmt(a['baseline_value_J'], '10.6f'):>10}")
    lines.append(f"{label:<14} design {payload['robust_value_J']:.6f} J, own lengths "
                 f"{_fmt(payload['baseline_value_J'], '.6f')} J, improvement {_fmt(payload['improvement_J'], '+.6f')} J "
                 f"({_fmt(payload['improvement_pct'], '+.3f')} %)")
    lines.append(f"method         {payload['method']}, {payload['evaluations']} length pairs evaluated "
                 f"in {payload['solve_time_s']:.1f} s")
    e = payload.get("ensemble")
    if e is not None:
        imp = e["improvement_J"]
        lines.append(f"ensemble       improvement {imp['min']:+.6f} / {imp['median']:+.6f} / {imp['max']:+.6f} J "
                     f"(min / median / max over {e['members']} members), better on {e['improved']}")
    return "\n".join(lines)


def write_design(out: Path, payload: dict, platform: dict[str, str] | None = None) -> None:
    """Write ``design.md`` and ``design.csv`` into ``out`` as one set, recorded in the
    folder's manifest (``platform``: :func:`studies.infra.manifest.platform_identity`): a run
    killed while writing leaves the old pair or the new one (:func:`studies.infra.file_set.write_set`)."""
    write_set(out, [SetFile(out / DESIGN_CSV, design_csv(payload), "--output"),
                    SetFile(out / DESIGN_MD, design_markdown(payload), "--output")], "admissible design", platform)


def design_csv(payload: dict) -> str:
    """``design.csv`` text: one row per angle (see the module docstring)."""
    header = ["angle_deg", "upper_link_m", "lower_link_m", *JOINTS, *(f"{j}_deg" for j in JOINTS), "value_J",
              "baseline_upper_link_m", "baseline_lower_link_m", *(f"baseline_{j}" for j in JOINTS),
              *(f"baseline_{j}_deg" for j in JOINTS), "baseline_value_J", "binding_constraints", "active_contacts"]
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(header)
    lengths, own = payload["lengths_m"], payload["baseline_lengths_m"]
    for a in payload["angles"]:
        writer.writerow([
            repr(a["angle_deg"]), repr(lengths["upper"]), repr(lengths["lower"]),
            *(repr(a["q_rad"][j]) for j in JOINTS), *(repr(a["q_deg"][j]) for j in JOINTS), repr(a["value_J"]),
            repr(own["upper"]), repr(own["lower"]),
            *(_cell(a["baseline_q_rad"][j]) for j in JOINTS), *(_cell(a["baseline_q_deg"][j]) for j in JOINTS),
            _cell(a["baseline_value_J"]), ";".join(a["binding_constraints"]), ";".join(a["active_contacts"]),
        ])
    return buf.getvalue()


def _cell(value: float | None) -> str:
    return "" if value is None else repr(value)


def design_markdown(payload: dict) -> str:
    """``design.md`` text: the design, its configurations and the comparison with the platform's own lengths."""
    lengths, own = payload["lengths_m"], payload["baseline_lengths_m"]
    lines = [
        f"# Link-length design: {payload['objective']}imise {payload['indicator']}",
        "",
        f"Platform: {payload['platform']}. Robust value over the angles: {payload['robust']}. "
        f"Bounds: upper {payload['bounds_m']['upper']} m, lower {payload['bounds_m']['lower']} m. "
        f"Search: {payload['method']}, {payload['evaluations']} length pairs evaluated.",
        "",
        "| | upper link (m) | lower link (m) | robust value (J) |",
        "|---|---|---|---|",
        f"| design | {lengths['upper']:.4f} | {lengths['lower']:.4f} | {payload['robust_value_J']:.6f} |",
        f"| platform's own | {own['upper']:.4f} | {own['lower']:.4f} | {_fmt(payload['baseline_value_J'], '.6f')} |",
        "",
        f"Improvement: {_fmt(payload['improvement_J'], '+.6f')} J ({_fmt(payload['improvement_pct'], '+.3f')} %).",
        "",
        "| angle (deg) | RE (deg) | RS (deg) | FS (deg) | FE (deg) | design (J) | own lengths (J) | binding |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for a in payload["angles"]:
        q = a["q_deg"]
        lines.append(f"| {a['angle_deg']:g} | {q['RE']:.3f} | {q['RS']:.3f} | {q['FS']:.3f} | {q['FE']:.3f} | "
                     f"{a['value_J']:.6f} | {_fmt(a['baseline_value_J'], '.6f')} | "
                     f"{', '.join(a['binding_constraints']) or 'none'} |")
    lines += _ensemble_lines(payload)
    return "\n".join(lines) + "\n\n" + markdown_versions()
