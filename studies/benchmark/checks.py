"""Checks a run's rows must pass before a report is written: a peer's time is its solves
plus the judge's verification of its solutions, as the toolkit's time includes its own."""

from __future__ import annotations

import math
from typing import Iterable, Sequence

from admissible_energy.dynamics.errors import RunError

from .records import Row

#: Sections whose rows time the toolkit against a peer (the peer is the reference).
PEER_SECTIONS = ("nlp_problem_", "nlp_user_", "growth_starts_")
#: Rows holding one timed part of a peer's solves (start, screening, polish) of one problem.
PART_SECTION = "nlp_part_"


def _peer(section: str) -> str:
    return next(section.removeprefix(p) for p in (*PEER_SECTIONS, PART_SECTION) if section.startswith(p))


def check_peer_times(rows: Sequence[Row], peers: Iterable[str]) -> None:
    """Raise :class:`RunError` unless every peer row's time includes its verification.

    Each row of :data:`PEER_SECTIONS` must carry a positive, finite verification time and
    a total equal to its solves plus that verification; where the solves were timed in
    parts (:data:`PART_SECTION` rows of the same peer and problem) the parts must add up
    to them. Every peer in ``peers`` must have at least one such row.
    """
    problems = [r for r in rows if r.section.startswith(PEER_SECTIONS)]
    for r in problems:
        where = f"{r.section} ({r.case})"
        if not (math.isfinite(r.reference_verify_s) and r.reference_verify_s > 0.0):
            raise RunError(f"benchmark row {where}: the peer's verification is not timed "
                           f"(reference_verify_s = {r.reference_verify_s})")
        if not math.isclose(r.reference_total_s, r.reference_solve_s + r.reference_verify_s, rel_tol=1e-12):
            raise RunError(f"benchmark row {where}: the peer's time {r.reference_total_s} s is not its solves "
                           f"{r.reference_solve_s} s plus its verification {r.reference_verify_s} s")
        parts = [p.subject_total_s for p in rows if p.section == PART_SECTION + _peer(r.section)
                 and p.case.startswith(r.case + ",")]
        if parts and not math.isclose(sum(parts), r.reference_solve_s, rel_tol=1e-12):
            raise RunError(f"benchmark row {where}: the peer's solves {r.reference_solve_s} s are not the sum of "
                           f"its {len(parts)} timed parts ({sum(parts)} s)")
    compared = {_peer(r.section) for r in problems}
    missing = sorted(set(peers) - compared)
    if missing:
        raise RunError(f"benchmark: no timed comparison with the peer(s) {', '.join(missing)}")
