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
#: The row timing one full judgement of a feasible configuration (the fastest of repeats).
JUDGE_SECTION = "nlp_judge"
#: A verification that accepted a solution took at least this share of one full judgement
#: (the fastest measured; the share leaves room for the spread of timings).
JUDGE_SHARE = 0.5


def _peer(section: str) -> str:
    return next(section.removeprefix(p) for p in (*PEER_SECTIONS, PART_SECTION) if section.startswith(p))


def check_peer_times(rows: Sequence[Row], peers: Iterable[str]) -> None:
    """Raise :class:`RunError` unless every peer row's time includes its verification.

    Each row of :data:`PEER_SECTIONS` must carry a positive, finite verification time and
    a total equal to its solves plus that verification; where the solves were timed in
    parts (:data:`PART_SECTION` rows of the same peer and problem) the parts must add up
    to them. A peer whose optimum the judge accepted must have had a solution judged, and
    its verification must have taken at least :data:`JUDGE_SHARE` of one full judgement
    (the :data:`JUDGE_SECTION` row): a verification run outside the peer's timer, or
    skipped, shows there. Every peer in ``peers`` must have at least one such row.
    """
    problems = [r for r in rows if r.section.startswith(PEER_SECTIONS)]
    floor = _judgement_s(rows) if problems else math.nan
    for r in problems:
        where = f"{r.section} ({r.case})"
        if not (math.isfinite(r.reference_verify_s) and r.reference_verify_s > 0.0):
            raise RunError(f"benchmark row {where}: the peer's verification is not timed "
                           f"(reference_verify_s = {r.reference_verify_s})")
        if math.isfinite(r.reference_value_J):
            if not r.reference_judged >= 1:
                raise RunError(f"benchmark row {where}: the peer's optimum {r.reference_value_J} J was accepted "
                               f"with {r.reference_judged} solutions judged")
            if r.reference_verify_s < JUDGE_SHARE * floor:
                raise RunError(f"benchmark row {where}: the peer's verification took {r.reference_verify_s:.3g} s, "
                               f"less than {JUDGE_SHARE:g} of one judgement ({floor:.3g} s): it is not in its time")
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


def _judgement_s(rows: Sequence[Row]) -> float:
    """The time of one full judgement (the :data:`JUDGE_SECTION` row), s."""
    judge = [r.subject_total_s for r in rows if r.section == JUDGE_SECTION]
    if not judge or not (math.isfinite(judge[0]) and judge[0] > 0.0):
        raise RunError(f"benchmark: no timed judgement ({JUDGE_SECTION} row) to check the peers' verifications by")
    return judge[0]
