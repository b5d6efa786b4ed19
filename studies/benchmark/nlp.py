"""Section 1: configuration NLP solves, the toolkit against its peers, problem by problem.

Every problem (objective x slope angle, T_a) is solved by the toolkit four ways (the
peers' own starts with screening off, and as a user calls it, with its default starts and
screening; each on CasADi's virtual machine and with the SQP compiled) and by each peer
of :mod:`studies.benchmark.peers` and :mod:`studies.benchmark.polish`. A peer's time is
its solves plus the verification of its solutions by one judge, best first until one
passes (:func:`studies.benchmark.solves.verify_best`), as the toolkit's time includes its
own verification. Uncompiled peers are compared with the toolkit on the virtual machine,
compiled peers with the toolkit's compiled SQP. Each measurement is the fastest of the
repeats (``Sizes.repeats`` uncompiled, ``Sizes.compiled_repeats`` compiled), the toolkit's
calls and the peers' runs of the same kind interleaved, so that load on the machine falls
on all alike. The IPOPT fallbacks of each toolkit call are counted in a separate,
untimed pass (:mod:`studies.benchmark.fallbacks`).
"""

from __future__ import annotations

import dataclasses
import math
import statistics
import time
from typing import Any

import numpy as np

from admissible_energy.dynamics.platform import Platform
from admissible_energy.dynamics.reference import reference_for

from .fallbacks import counting_solves
from .nlp_report import nlp_markdown
from .peers import PEERS, peers_available, warm_up
from .polish import LABEL as POLISH_LABEL
from .polish import polish_solve
from .checks import JUDGE_SECTION
from .records import Row, Section
from .sizes import Sizes
from .solves import Outcome, Problem, Verdict, compare_optima, judged_value, toolkit_solve, verify_best

#: The toolkit's four calls: (label, explicit starts, compiled SQP).
VARIANTS: dict[str, tuple[str, bool, bool]] = {
    "explicit": ("toolkit optimise, the peers' starts, no screening (NLPs + verification)", True, False),
    "user": ("toolkit optimise as a user calls it: the grid search (screening grid, polishes, verification)", False, False),
    "explicit_jit": ("toolkit optimise, the peers' starts, no screening, SQP compiled", True, True),
    "user_jit": ("toolkit optimise as a user calls it, SQP compiled", False, True),
}
POLISH = "polish"


@dataclasses.dataclass(frozen=True)
class PeerRun:
    """One peer's run on one problem: its timed parts and the judge's verdict.

    Attributes
    ----------
    parts
        ``(label, wall s)`` of every solve (and of the screening, for the polish peer).
    verdict
        The judge's verification, timed.
    detail
        The solvers' statuses.
    """

    parts: tuple[tuple[str, float], ...]
    verdict: Verdict
    detail: str

    @property
    def solve_s(self) -> float:
        return sum(t for _, t in self.parts)

    @property
    def total_s(self) -> float:
        return self.solve_s + self.verdict.time_s


def peer_names(jit: bool) -> list[str]:
    """The peers of this run: the compiled ones (and the polish peer) only where ``jit``."""
    return [*peers_available(jit), *([POLISH] if jit else [])]


def compiled_peer(name: str) -> bool:
    return name == POLISH or PEERS[name].compiled


def peer_label(name: str) -> str:
    return POLISH_LABEL if name == POLISH else PEERS[name].label


def peer_run(platform: Platform, problem: Problem, name: str, starts: np.ndarray) -> PeerRun:
    """The peer ``name`` on ``problem``: its solves from ``starts`` (the polish peer screens
    its own), then the judge's verification."""
    if name == POLISH:
        screen_s, outcomes = polish_solve(platform, problem)
        parts = [("grid screening", screen_s), *((f"polish {k}", o.time_s) for k, o in enumerate(outcomes))]
    else:
        outcomes = [PEERS[name].solve(platform, problem, x0) for x0 in starts]
        parts = [(f"start {k}", o.time_s) for k, o in enumerate(outcomes)]
    statuses = sorted({o.detail for o in outcomes})
    return PeerRun(tuple(parts), verify_best(platform, problem, outcomes), "; ".join(statuses))


def _fastest(runs: dict[str, list[Any]], key: str) -> Any:
    return min(runs[key], key=lambda r: r.time_s if isinstance(r, Outcome) else r.total_s)


def _problem_rows(platform: Platform, problem: Problem, starts: np.ndarray, sizes: Sizes,
                  jit: bool) -> list[Row]:
    """Every toolkit call and every peer on one problem: the uncompiled ones interleaved
    ``sizes.repeats`` times, then the compiled ones ``sizes.compiled_repeats`` times."""
    variants = [v for v in VARIANTS if jit or not VARIANTS[v][2]]
    peers = peer_names(jit)
    runs: dict[str, list[Any]] = {k: [] for k in (*variants, *peers)}
    for compiled, repeats in ((False, sizes.repeats), (True, sizes.compiled_repeats)):
        for _ in range(repeats):
            for v in (v for v in variants if VARIANTS[v][2] == compiled):
                runs[v].append(toolkit_solve(platform, problem, starts if VARIANTS[v][1] else None, compiled))
            for name in (n for n in peers if compiled_peer(n) == compiled):
                runs[name].append(peer_run(platform, problem, name, starts))
    rows, ours = [], {}
    for v in variants:
        with counting_solves() as count:
            toolkit_solve(platform, problem, starts if VARIANTS[v][1] else None, VARIANTS[v][2])
        best = _fastest(runs, v)
        ours[v] = Row("nlp_toolkit", problem.name, VARIANTS[v][0], 1, best.time_s, size=len(starts), workers=1,
                      subject_value_J=judged_value(platform, problem, best.q),
                      note=f"{v}; {best.detail}; IPOPT fallbacks {count.text()} NLP solves")
        rows.append(ours[v])
    for name in peers:
        best = _fastest(runs, name)
        rows += [Row(f"nlp_part_{name}", f"{problem.name}, {label}", peer_label(name), 1, t)
                 for label, t in best.parts]
        for kind in ("explicit", "user"):
            subject = ours[kind + ("_jit" if compiled_peer(name) else "")]
            rows.append(Row(
                f"nlp_{'problem' if kind == 'explicit' else 'user'}_{name}", problem.name, subject.subject, 1,
                subject.subject_total_s, f"{name}: its solves + the judge's verification ({best.verdict.judged} "
                "judged)", 1, best.total_s, size=len(starts), workers=1, subject_value_J=subject.subject_value_J,
                reference_value_J=best.verdict.value_J, reference_solve_s=best.solve_s,
                reference_verify_s=best.verdict.time_s, reference_judged=best.verdict.judged,
                note=compare_optima(subject.subject_value_J, best.verdict.value_J, problem.sense)))
    return rows


def judge_row(platform: Platform, problem: Problem, repeats: int = 20) -> Row:
    """The fastest of ``repeats`` judgements of the toolkit's optimum of ``problem`` (a
    feasible configuration, judged in full): the least an accepted verification costs
    (:func:`studies.benchmark.checks.check_peer_times`)."""
    q = toolkit_solve(platform, problem, None).q
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        value = judged_value(platform, problem, q)
        times.append(time.perf_counter() - t0)
    return Row(JUDGE_SECTION, f"one judgement of a feasible configuration ({problem.name})", "judged_value", 1,
               min(times), subject_value_J=value)


def _warm_up(platform: Platform, problem: Problem, jit: bool) -> float:
    """Build the CasADi NLPs and their SQP solvers once (s, wall, timed without the solver
    cache), then warm every path the timings take."""
    from admissible_energy.dynamics.symbolic_indicators import ACTIVE_SETS
    from admissible_energy.optim import nlp as nlp_module
    from admissible_energy.optim.nlp import SOLVERS, build_nlp
    from admissible_energy.optim.solve import default_starts

    n = len(platform.outline_m)
    nlp_module.model_expressions.cache_clear()  # so the shared model expressions are timed too
    t0 = time.perf_counter()
    for active in ACTIVE_SETS:
        build_nlp.__wrapped__("Ta", active, n, False, platform.convention).solver(SOLVERS[0])
    build_s = time.perf_counter() - t0
    starts = default_starts(platform, 8)
    for compiled in (False, True) if jit else (False,):
        for active in ACTIVE_SETS:
            build_nlp("Ta", active, n, False, platform.convention, compiled).solver(SOLVERS[0])
        toolkit_solve(platform, problem, starts, jit=compiled)
        toolkit_solve(platform, problem, None, jit=compiled)
    reference_for(platform)
    warm_up(platform, problem, jit)
    if jit:
        polish_solve(platform, problem)
    return build_s


def nlp_section(platform: Platform, sizes: Sizes) -> Section:
    """The toolkit against every peer on every problem."""
    from admissible_energy.dynamics.compiler import jit_available
    from admissible_energy.optim.solve import default_starts

    jit = not jit_available()
    problems = [Problem(o, a) for o in sizes.objectives for a in sizes.angles_deg]
    build_s = _warm_up(platform, problems[0], jit)
    starts = default_starts(platform, sizes.n_starts)
    rows = [r for p in problems for r in _problem_rows(platform, p, starts, sizes, jit)]
    rows.append(judge_row(platform, problems[0]))
    rows.append(Row("nlp_setup", "CasADi build of the 4 T_a NLPs and their SQP solvers (once per process)",
                    "casadi nlpsol build", 1, build_s))
    summary = _summary(rows, problems, len(starts), build_s, jit)
    return Section(rows, nlp_markdown(rows, summary, sizes), summary)


def _fallbacks(note: str) -> tuple[int, int]:
    """``(fallbacks, NLP solves)`` from a toolkit row's note."""
    k, _, n = note.rsplit("IPOPT fallbacks ", 1)[1].split(" NLP")[0].partition(" of ")
    return int(k), int(n)


def _summary(rows: list[Row], problems: list[Problem], n_starts: int, build_s: float, jit: bool) -> dict[str, Any]:
    out: dict[str, Any] = {"n_starts": n_starts, "build_s": build_s, "jit": jit, "peers": {}, "toolkit": {},
                           "problems": [p.name for p in problems], "fallbacks": {}}
    for r in (r for r in rows if r.section == "nlp_toolkit"):
        variant = r.note.split(";", 1)[0]
        out["toolkit"].setdefault(variant, []).append(r.subject_total_s)
        out["fallbacks"].setdefault(r.case, {})[variant] = _fallbacks(r.note)
    for name in peer_names(jit):
        figures: dict[str, Any] = {"compiled": compiled_peer(name), "label": peer_label(name)}
        for kind in ("problem", "user"):
            own = [r for r in rows if r.section == f"nlp_{kind}_{name}"]
            ratios = [r.ratio for r in own]
            figures[kind] = {
                "median": statistics.median(ratios), "min": min(ratios),
                "faster_on": [r.case for r in own if r.ratio < 1.0],
                "better_on": [r.case for r in own if r.note.startswith("baseline better")],
                "optimum_ok": all(r.note == "same" or r.note.startswith("toolkit better") for r in own),
                "peer_mean_s": statistics.fmean(r.reference_total_s for r in own),
                "verify_mean_s": statistics.fmean(r.reference_verify_s for r in own),
            }
        out["peers"][name] = figures
    return out


def nlp_not_measured(reason: str) -> Section:
    """The section where the NLP comparison cannot run."""
    return Section([Row("nlp_setup", "NLP comparison", "optimise", 1, math.nan, note=f"not available: {reason}")],
                   f"## 1. NLP solves\n\nNot measured: {reason}.\n", {})
