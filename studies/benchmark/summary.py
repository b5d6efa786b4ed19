"""The report's summary: the pairings' ratios, every place a peer beats the toolkit, the
IPOPT fallbacks, and the 2-worker speedup of every sweep size beside the machine's capacity."""

from __future__ import annotations

import math

from .nlp_report import beaten_sentences
from .records import Section


def _ratio_lines(n: dict) -> list[str]:
    out = []
    for name, f in n["peers"].items():
        pairing = "compiled vs compiled" if f["compiled"] else "uncompiled vs uncompiled"
        out.append(f"* {name} ({pairing}): peer time / toolkit time smallest {f['problem']['min']:.2f}, median "
                   f"{f['problem']['median']:.2f} on the peers' starts; smallest {f['user']['min']:.2f}, median "
                   f"{f['user']['median']:.2f} against the toolkit as a user calls it (its grid search); "
                   f"the peer's verification {f['problem']['verify_mean_s'] * 1e3:.2f} ms on average, in its time.")
    return out


def _fallback_lines(nlp: Section, design: Section, robot3d: Section) -> list[str]:
    n = nlp.summary
    planar = [f"{case} ({', '.join(f'{v} {k} of {t}' for v, (k, t) in counts.items())})"
              for case, counts in n["fallbacks"].items() if any(k for k, _ in counts.values())]
    lines = ["* IPOPT fallbacks (NLP solves in which IPOPT ran: the SQP did not converge), planar: "
             + ("; ".join(planar) if planar else "none") + f", of {len(n['fallbacks'])} problems."]
    for label, section in (("design problem", design), ("3-D model", robot3d)):
        rows = [r for r in section.rows if "IPOPT fallbacks" in r.note]
        lines.append(f"* IPOPT fallbacks, {label}: " + "; ".join(
            f"{r.case}: {r.note.rsplit('IPOPT fallbacks ', 1)[1].removesuffix(' NLP solves')}" for r in rows) + ".")
    return lines


def _speedup_lines(sweep: Section, grid: Section) -> list[str]:
    """The 2-worker speedup of every sweep size, beside the capacity measured with it."""
    cells = []
    for r in (r for r in sweep.rows if r.section == "growth_sweep" and r.workers == 2):
        cells.append(f"{r.size:g} points in this process {r.ratio:.2f}x")
    for r in (r for r in grid.rows if r.section in ("sweep_grid", "sweep_speedup") and r.workers == 2):
        if math.isfinite(r.ratio):
            cells.append(f"{r.case.split(' sweep')[0]} as a fresh command {r.ratio:.2f}x")
    capacity = [c for c in (sweep.summary.get("capacity"), grid.summary.get("capacity")) if c is not None]
    return [f"* 2-worker speedup: {'; '.join(cells) or 'not measured'}; the machine's two-process capacity in "
            f"the same run (CPU-bound loop): {', '.join(f'{c:.2f}x' for c in capacity) or 'not measured'}."]


def summary_markdown(nlp: Section, sweep: Section, grid: Section, robot3d: Section, design: Section) -> str:
    """The summary section, first in the report after the machine."""
    if "peers" not in nlp.summary:
        return "## Summary\n\nThe NLP comparison was not measured.\n"
    beaten = beaten_sentences(nlp.summary)
    lines = ["## Summary", "",
             "**Where a peer beats the toolkit**: " + (" ".join(beaten) if beaten else
                                                       "nowhere in this run: the toolkit is faster than every "
                                                       "peer on every problem, at an equal or better optimum."),
             "", "Ratios (above 1: the toolkit is faster; every peer's time includes the judge's verification):",
             "", *_ratio_lines(nlp.summary), *_fallback_lines(nlp, design, robot3d), *_speedup_lines(sweep, grid)]
    solve = [r for r in robot3d.rows if r.section == "robot3d_optimum"]
    if solve:
        worst = max(solve, key=lambda r: r.subject_total_s)
        lines.append(f"* 3-D model as a user calls it: slowest verified optimum {worst.subject_total_s:.3f} s "
                     f"({worst.case}).")
    lines.append("")
    return "\n".join(lines)

