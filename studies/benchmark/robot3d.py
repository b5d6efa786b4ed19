"""Section 5: the 3-D model of a robot card (default the thesis platform), beside the planar figures.

``admissible benchmark --robot CARD`` times this section on another card; only the thesis
platform has a planar model, so only its rows carry the planar reference.

- Build: the CasADi expressions of the 3-D configuration NLP (one NLP covers every
  contact set, :mod:`optim.robot_nlp`) and its SQP and IPOPT solvers, for the asymmetric
  problem (eight joints, left and right apart) and the symmetric one (four joint groups),
  each in a fresh cache, wall time.
- Solve: a verified 3-D optimum as a user calls it (:func:`optim.robot_problem.optimise3d`
  with its defaults, max T_a: its search, :data:`optim.robot_problem.POLISHES_3D` screened
  points polished and, with left and right apart, :data:`optim.robot_screening.TIED_POLISHES`
  tied ones, :mod:`optim.robot_screening`; the NLPs already built), on yawed and one-sided slopes, against the planar model's
  verified optimum at the same slope angle as a user calls it (:func:`optim.solve.optimise`,
  default starts and screening): ``ratio = planar / 3-D`` (below 1: the 3-D problem is
  slower). Where a C compiler exists, also with the SQP compiled; the target is judged on
  that, as the planar targets are. The IPOPT fallbacks of each call are counted in a
  separate, untimed call (:mod:`studies.benchmark.fallbacks`).
"""

from __future__ import annotations

import math
import statistics
import time
from typing import TYPE_CHECKING

from admissible_energy.dynamics.compiler import jit_available
from admissible_energy.dynamics.platform import Platform
from admissible_energy.optim.problems import DEFAULT_STARTS_3D

from .fallbacks import counting_solves
from .records import Row, Section
from .report import Target
from .sizes import Sizes

if TYPE_CHECKING:
    from admissible_energy.dynamics.robot.card import RobotCard

BUILD_TARGET_S = 2.0
SOLVE_TARGET_S = 0.05
#: (angle deg, yaw deg, side) of the timed 3-D problems.
PROBLEMS = ((35.0, 30.0, "both"), (35.0, 15.0, "both"), (25.0, 45.0, "both"), (35.0, 0.0, "left"))


def _build_s(card: RobotCard, symmetric: bool) -> float:
    from admissible_energy.optim import robot_nlp as nlp3d

    nlp3d.clear_nlp3d_cache()
    t0 = time.perf_counter()
    nlp = nlp3d.build_nlp3d(card, "Ta", symmetric)
    for plugin in ("sqpmethod", "ipopt"):
        nlp.solver(plugin)
    return time.perf_counter() - t0


def _count(card: RobotCard, symmetric: bool) -> str:
    """The joint variables of the NLP: the card's given joints, or its groups and the joints in none."""
    grouped = {j for members in card.groups.values() for j in members} if symmetric else set()
    groups = len(card.groups) if symmetric else 0
    joints = len([j for j in card.given if j not in grouped])

    def counted(n: int, what: str) -> str:
        return f"{n} {what}" + ("" if n == 1 else "s")

    return ", ".join(([counted(groups, "group")] if groups else [])
                     + ([counted(joints, "joint")] if joints or not groups else []))


def _optimum(card, angle: float, yaw: float, side: str, repeats: int, jit: bool = False):
    """Fastest of ``repeats`` 3-D optima as a user calls them (``optimise3d``'s defaults: the
    search; s), the last result, and the IPOPT fallbacks of one more, untimed call."""
    from admissible_energy.dynamics.robot.terrain import Terrain
    from admissible_energy.optim.robot_problem import optimise3d

    terrain = Terrain(math.radians(angle), math.radians(yaw), side)
    runs = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        result = optimise3d(card, terrain, "max", jit=jit)
        runs.append((time.perf_counter() - t0, result))
    with counting_solves() as count:
        optimise3d(card, terrain, "max", jit=jit)
    return min(r[0] for r in runs), runs[-1][1], count


def searched(result) -> str:
    """How a 3-D optimum was found, for the rows."""
    return (f"search, {result.starts} screened points polished" if result.searched else
            f"multistart, {result.starts} starts")


def _planar(platform: Platform, angle: float, repeats: int) -> tuple[float, float]:
    from admissible_energy.optim.solve import optimise

    times, value = [], math.nan
    for _ in range(repeats):
        t0 = time.perf_counter()
        value = optimise(platform, "max", math.radians(angle)).value_J
        times.append(time.perf_counter() - t0)
    return min(times), value


def robot3d_section(platform: Platform, sizes: Sizes, robot: str | None = None) -> Section:
    """Build and solve times of the 3-D NLPs of the card ``robot`` (a path or a built-in
    name; default the thesis platform), and the two targets."""
    from admissible_energy.dynamics.robot.card import load_card

    card = load_card(robot)
    # Only the thesis platform has a planar model to set beside its 3-D one.
    thesis = card.name == load_card().name
    builds = {f"asymmetric ({_count(card, False)})": _build_s(card, False),
              f"symmetric ({_count(card, True)})": _build_s(card, True)}
    rows = [Row("robot3d_build", f"3-D NLP, {k}: expressions, SQP and IPOPT solvers", "casadi nlpsol build", 1, v)
            for k, v in builds.items()]
    problems = PROBLEMS if sizes.repeats > 1 else PROBLEMS[:1]
    _optimum(card, *problems[0], 1)  # warm: the NLP is built once per process
    # The quick run skips the compiled SQP: its first use on a machine compiles for seconds.
    compiled = not jit_available() and sizes.repeats > 1
    compile_s = math.nan
    if compiled:
        t0 = time.perf_counter()
        _optimum(card, *problems[0], 1, jit=True)  # compiles, or loads from the disk cache
        compile_s = time.perf_counter() - t0
    for angle, yaw, side in problems:
        planar_s, planar_value = _planar(platform, angle, sizes.repeats) if thesis else (math.nan, math.nan)
        planar = f"planar optimise at {angle:g} deg as a user calls it, verified" if thesis else ""
        case = f"max T_a, {angle:g} deg, " + ("one-sided (left)" if side == "left" else f"yaw {yaw:g}")
        for jit in (False, True) if compiled else (False,):
            ours, result, count = _optimum(card, angle, yaw, side, sizes.repeats, jit)
            rows.append(Row("robot3d_optimum", case + (" (SQP compiled)" if jit else ""),
                            f"optimise3d as a user calls it ({searched(result)}), verified", 1, ours,
                            planar, 1 if thesis else math.nan, planar_s,
                            size=result.starts, workers=1, subject_value_J=result.value_J,
                            reference_value_J=planar_value,
                            note=f"{result.candidates} candidates; winning solver {result.solver}; IPOPT fallbacks "
                                 f"{count.text()} NLP solves"))
    build = max(builds.values())
    vm = [r.subject_total_s for r in rows if r.section == "robot3d_optimum" and "compiled" not in r.case]
    judged = [r.subject_total_s for r in rows if r.section == "robot3d_optimum" and ("compiled" in r.case) == compiled]
    how = (f"SQP compiled; virtual machine: median {statistics.median(vm):.3f} s, worst {max(vm):.3f} s"
           if compiled else "virtual machine")
    summary = {"robot": card.name, "thesis": thesis, "build_s": build, "solve_median_s": statistics.median(judged), "solve_max_s": max(judged),
               "vm_median_s": statistics.median(vm), "vm_max_s": max(vm), "compile_s": compile_s,
               "targets": [
                   Target(f"3-D NLPs of {'the thesis platform' if thesis else card.name} built within "
                          f"{BUILD_TARGET_S:g} s",
                          ", ".join(f"{k}: {v:.2f} s" for k, v in builds.items()),
                          "PASS" if build <= BUILD_TARGET_S else "FAIL"),
                   Target(f"verified 3-D optimum as a user calls it within "
                          f"{SOLVE_TARGET_S:g} s",
                          f"median {statistics.median(judged):.3f} s, worst {max(judged):.3f} s over {len(judged)} "
                          f"asymmetric problems of {card.name} ({how})", "PASS" if max(judged) <= SOLVE_TARGET_S else "FAIL")]}
    return Section(rows, _markdown(rows, summary), summary)


def _markdown(rows: list[Row], summary: dict) -> str:
    from admissible_energy.optim.robot_problem import POLISHES_3D
    from admissible_energy.optim.robot_screening import TIED_POLISHES

    title = ("thesis platform with its differential" if summary["thesis"] else
             f"{summary['robot']} (no planar model: the planar columns are empty)")
    lines = [f"## 5. The 3-D model: {title}", "",
             "One 3-D NLP covers every contact set (masks as parameters); its build is timed in a fresh cache. "
             "Each 3-D optimum: as a user calls it (`optimise3d`'s defaults: the screen of the joint space and the "
             f"polish of its {POLISHES_3D} best points and, left and right apart, of the {TIED_POLISHES} best with "
             f"them tied; the {DEFAULT_STARTS_3D}-start multistart where none verifies), every NLP "
             "solve it needs (SQP, IPOPT where "
             "the SQP does not converge), the independent verification; the minimum over the repeats. Beside it "
             "the planar model's verified optimum at the same slope angle as a user calls it (default starts and "
             "screening). The note counts the IPOPT fallbacks of the NLP solves (a separate, untimed call).", "",
             "| what | 3-D time (s) | planar time (s) | 3-D T_a (J) | planar T_a (J) | note |", "|---|---|---|---|---|---|"]
    for r in rows:
        if r.section == "robot3d_build":
            lines.append(f"| build: {r.case} | {r.subject_total_s:.2f} | | | | |")
        else:
            planar_s, planar_J = (("", "") if math.isnan(r.reference_total_s) else
                                  (f"{r.reference_total_s:.4f}", f"{r.reference_value_J:.4f}"))
            lines.append(f"| {r.case} | {r.subject_total_s:.3f} | {planar_s} | {r.subject_value_J:.4f} | {planar_J} "
                         f"| {r.note} |")
    compile_note = ("" if math.isnan(summary["compile_s"]) else
                    f" The compiled SQP (`optimise3d(..., jit=True)`, gcc -O0) is built once per machine and kept on "
                    f"disk: its first use in this run took {summary['compile_s']:.2f} s (a compile, or a load from "
                    "the cache).")
    lines += ["", f"Build at most {summary['build_s']:.2f} s; verified 3-D optimum as a user calls it, median "
              f"{summary['solve_median_s']:.3f} s (worst {summary['solve_max_s']:.3f} s); in CasADi's virtual "
              f"machine median {summary['vm_median_s']:.3f} s (worst {summary['vm_max_s']:.3f} s).{compile_note}", ""]
    return "\n".join(lines)
