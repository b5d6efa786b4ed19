"""What a measurement records: one CSV row (a subject timed against a reference, with
the columns of ``benchmark.csv``) and one section of the report."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

COLUMNS: tuple[str, ...] = (
    "section", "case", "size", "workers",
    "subject", "subject_n", "subject_total_s", "subject_s",
    "reference", "reference_n", "reference_total_s", "reference_s",
    "ratio", "subject_value_J", "reference_value_J", "reference_solve_s", "reference_verify_s",
    "reference_judged", "note",
)


@dataclasses.dataclass(frozen=True)
class Row:
    """One measurement: a subject timed against a reference (see :mod:`studies.benchmark`).

    Attributes
    ----------
    section, case
        What is measured.
    subject, subject_n, subject_total_s
        Label of the timed toolkit path, items it processed, its total wall time (s).
    reference, reference_n, reference_total_s
        The same for the reference (empty label and NaN when there is none).
    size, workers
        Problem size (starts, configurations, sweep points) and workers, where they apply.
    subject_value_J, reference_value_J
        Values reached (e.g. the T_a optima), J.
    reference_solve_s, reference_verify_s
        For a peer: its solves and the judge's verification of its solutions, s; the two
        make up ``reference_total_s`` (:func:`studies.benchmark.checks.check_peer_times`).
    reference_judged
        For a peer: how many of its solutions the judge verified in ``reference_verify_s``.
    note
        Free text: outcome, status, reason a measurement is not available.
    """

    section: str
    case: str
    subject: str
    subject_n: float
    subject_total_s: float
    reference: str = ""
    reference_n: float = math.nan
    reference_total_s: float = math.nan
    size: float = math.nan
    workers: float = math.nan
    subject_value_J: float = math.nan
    reference_value_J: float = math.nan
    reference_solve_s: float = math.nan
    reference_verify_s: float = math.nan
    reference_judged: float = math.nan
    note: str = ""

    @property
    def subject_s(self) -> float:
        """Subject time per item, s."""
        return self.subject_total_s / self.subject_n

    @property
    def reference_s(self) -> float:
        """Reference time per item, s."""
        return self.reference_total_s / self.reference_n

    @property
    def ratio(self) -> float:
        """``reference_s / subject_s``; NaN without a reference."""
        return self.reference_s / self.subject_s

    def record(self) -> dict[str, Any]:
        """The row as a dict in :data:`COLUMNS` order."""
        values = dataclasses.asdict(self)
        values.update(subject_s=self.subject_s, reference_s=self.reference_s, ratio=self.ratio)
        return {c: values[c] for c in COLUMNS}


@dataclasses.dataclass
class Section:
    """Result of one part of the benchmark.

    Attributes
    ----------
    rows
        Measurements for the CSV.
    markdown
        The section of the report.
    summary
        Headline figures by name, for the targets.
    """

    rows: list[Row]
    markdown: str
    summary: dict[str, Any]
