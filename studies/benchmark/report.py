"""The performance targets judged on a run's figures, and the report's header and
targets table in Markdown."""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Sequence

from .grid import grid_label
from .records import Section
from .sizes import TARGET_GRID

#: The targets of ``optimise`` as a user calls it (compiled, default search, verified): the
#: slowest problem, s; how much faster than the grid-screen-then-polish peer and the
#: compiled exact-gradient peer on every problem, at an equal or better optimum.
PROBLEM_TIME_TARGET_S = 0.0015
PEER_TARGETS = (("polish", 3.0), ("exact_jit", 5.0))
BATCH_RATE_TARGET = 1e5
TABLE_TIME_TARGET_S = 1.5
GRID_POINT_TARGET_S = 0.002
#: The 2-worker speedup must reach this fraction of the machine's measured two-process capacity.
CAPACITY_FRACTION_TARGET = 0.9


@dataclasses.dataclass(frozen=True)
class Target:
    """A performance target and how the run did against it.

    Attributes
    ----------
    name
        What is required.
    measured
        The figure measured in this run.
    verdict
        ``"PASS"``, ``"FAIL"`` or ``"NOT MEASURED"``.
    """

    name: str
    measured: str
    verdict: str


def _verdict(ok: bool) -> str:
    return "PASS" if ok else "FAIL"


def targets(nlp: Section, batch: Section, table: Section, grid: Section, usable_cores: int,
            calibration: Section | None = None, coldstart: Section | None = None) -> list[Target]:
    """The targets, judged on this run's figures (the calibration's and the start-up's when
    they are given)."""
    return [*_nlp_targets(nlp.summary), _batch_target(batch.summary), _table_target(table.summary),
            *_grid_targets(grid.summary, usable_cores),
            *([] if calibration is None else [_calibration_target(calibration.summary)]),
            *([] if coldstart is None else _coldstart_targets(coldstart.summary))]


def _nlp_targets(n: dict[str, Any]) -> list[Target]:
    """The slowest problem as a user calls ``optimise`` (compiled where a compiler exists,
    the default search) and its speed against the polish and the compiled exact peers, the
    peers' verification in their time."""
    if "peers" not in n:
        return [Target("NLP solves", "not measured", "NOT MEASURED")]
    suffix = "_jit" if n["jit"] else ""
    how = "compiled" if n["jit"] else "virtual machine (no compiler)"
    called, timed = n["toolkit"]["user" + suffix], n["toolkit"]["explicit" + suffix]
    out = [Target(f"every problem as a user calls `optimise` ({how}, verified) within "
                  f"{PROBLEM_TIME_TARGET_S * 1e3:g} ms",
                  f"slowest {max(called) * 1e3:.2f} ms, mean {sum(called) / len(called) * 1e3:.2f} ms; on the peers' "
                  f"{n['n_starts']} starts slowest {max(timed) * 1e3:.2f} ms", _verdict(max(called) <= PROBLEM_TIME_TARGET_S))]
    for peer, factor in PEER_TARGETS:
        name = (f">= {factor:g}x faster than the {peer} peer on every problem as a user calls `optimise`, at equal "
                "or better optimum (the peer's verification in its time)")
        if peer not in n["peers"]:
            out.append(Target(name, "peer not run (no compiler)", "NOT MEASURED"))
            continue
        f = n["peers"][peer]["user"]
        measured = (f"smallest ratio {f['min']:.2f}x, median {f['median']:.2f}x, "
                    f"{'equal or better optimum on every problem' if f['optimum_ok'] else 'a worse optimum on some problem'}")
        out.append(Target(name, measured, _verdict(f["min"] >= factor and f["optimum_ok"])))
    return out


def _batch_target(b: dict[str, Any]) -> Target:
    fastest = b["fastest_one_core"]
    rate = b["one_core_rates"][fastest]
    vm_rate = b["one_core_rates"]["CasADi VM, serial map, 1 thread"]
    return Target(f"batch evaluation >= {BATCH_RATE_TARGET:,.0f} configurations/s on one core",
                  f"{rate:,.0f}/s ({fastest}); CasADi VM without compiler {vm_rate:,.0f}/s",
                  _verdict(rate >= BATCH_RATE_TARGET))


def _table_target(summary: dict[str, Any]) -> Target:
    wall = summary["wall_s"]
    name = f"Table 5.1 end to end within {TABLE_TIME_TARGET_S:g} s as a fresh process"
    if not math.isfinite(wall):
        return Target(name, summary["note"], "NOT MEASURED")
    return Target(name, f"{wall:.2f} s", _verdict(wall <= TABLE_TIME_TARGET_S))


def _calibration_target(c: dict[str, Any]) -> Target:
    from .calibration import CALIBRATION_TIME_TARGET_S

    name = f"calibration end to end (ensemble included) within {CALIBRATION_TIME_TARGET_S:g} s on 2 cores"
    wall = c["wall_s"]
    if not math.isfinite(wall):
        return Target(name, c["note"], "NOT MEASURED")
    return Target(name, f"{wall:.1f} s", "PASS" if wall <= CALIBRATION_TIME_TARGET_S else "FAIL")


def _coldstart_targets(c: dict[str, Any]) -> list[Target]:
    """Each command of :data:`studies.benchmark.coldstart.COMMANDS` within its wall time."""
    out = []
    for m in c["commands"].values():
        name = f"`{m['command']}` as a fresh process within {m['target_s']:g} s (after a first run)"
        if not math.isfinite(m["wall_s"]):
            out.append(Target(name, m["failed"], "NOT MEASURED"))
            continue
        stack = c["stack"]["wall_s"]
        out.append(Target(name, f"median {m['wall_s']:.3f} s, CPU {m['cpu_s']:.3f} s (the numerical stack's import "
                          f"alone {stack:.3f} s)", _verdict(m["wall_s"] <= m["target_s"])))
    return out


def _grid_targets(g: dict[str, Any], usable_cores: int) -> list[Target]:
    """The sweep's targets: time per grid point after start-up, and the 2-worker speedup
    against the machine's measured two-process capacity."""
    label = grid_label(TARGET_GRID).replace(" ", "")
    point_name = f"{label} sweep within {GRID_POINT_TARGET_S * 1e3:g} ms per grid point after start-up (1 worker)"
    speed_label = g.get("speedup_label", label).replace(" ", "") if "unavailable" not in g else label
    speed_name = (f"2-worker speedup on the {speed_label} sweep within {100 * (1 - CAPACITY_FRACTION_TARGET):g} % "
                  "of the machine's two-process capacity")
    if "unavailable" in g:
        return [Target(name, g["unavailable"], "NOT MEASURED") for name in (point_name, speed_name)]
    if g["grid"] != TARGET_GRID:
        return [Target(name, f"quick mode: {g['label']} grid only", "NOT MEASURED") for name in (point_name, speed_name)]
    per_point = g["per_point_s"]
    timed = (Target(point_name, f"{per_point * 1e3:.2f} ms per point ({g['wall_s'][1]:.2f} s for {g['tasks'][1]} "
                    f"points, start-up {g['startup_s']:.2f} s)", _verdict(per_point <= GRID_POINT_TARGET_S))
             if math.isfinite(per_point) else Target(point_name, "; ".join(g["failures"]) or "no time", "NOT MEASURED"))
    if not (math.isfinite(g["speedup"]) and usable_cores >= 2):
        return [timed, Target(speed_name, "; ".join(g["failures"]) or f"only {usable_cores} usable core",
                              "NOT MEASURED")]
    needed = CAPACITY_FRACTION_TARGET * g["capacity"]
    walls = g["speedup_wall_s"]
    speed = Target(speed_name, f"{g['speedup']:.2f}x ({walls[1]:.2f} s with 1 worker, {walls[2]:.2f} s with 2; "
                   f"{g['grid_speedup']:.2f}x on the {label} sweep); capacity {g['capacity']:.2f}x, so {needed:.2f}x "
                   "needed", _verdict(g["speedup"] >= needed))
    return [timed, speed]


def header_markdown(info: dict[str, Any], quick: bool, total_s: float, load_end: Sequence[float],
                    whole: dict[str, Any], loads: dict[str, dict[str, Any]]) -> str:
    """Title of the report, and the machine, mode, wall time, versions of the run, and the
    load it ran under (the whole run and each section)."""
    from .load import load_text

    packages = ", ".join(f"{k} {v}" for k, v in info["packages"].items())
    load = ", ".join(f"{x:.2f}" for x in info["load_average"])
    steal = f"{whole['steal']:.1%}" if math.isfinite(whole["steal"]) else "unreadable"
    return "\n".join([
        "# Benchmark: against what a user would do instead, and against the limit",
        "",
        f"* Date (UTC): {info['date']}; mode: {'quick (smoke test sizes)' if quick else 'full'}; "
        f"benchmark wall time {total_s:.1f} s",
        f"* CPU: {info['cpu']}, {info['clock_mhz']:.0f} MHz, {info['vector']}{' + FMA' if info['fma'] else ''}; "
        f"{info['cores']} cores ({info['usable_cores']} usable)",
        f"* Load average (1, 5, 15 min) at start: {load}; at end: {', '.join(f'{x:.2f}' for x in load_end)}; "
        f"CPU time stolen by the hypervisor over the run: {steal} (from /proc/stat). The machine is shared with "
        "other work: every ratio compares runs made within this run, interleaved where they are side by side, "
        "and each section's load is below.",
        f"* Python {info['python']}; {packages}",
        "",
        "| section | load during it |",
        "|---|---|",
        *(f"| {name} | {load_text(value)} |" for name, value in loads.items()),
        "",
    ])


def targets_markdown(results: list[Target]) -> str:
    """The targets table: each target, the figure measured and the verdict."""
    lines = ["## Targets", "", "| target | measured | result |", "|---|---|---|"]
    lines += [f"| {t.name} | {t.measured} | **{t.verdict}** |" for t in results]
    lines.append("")
    return "\n".join(lines)
