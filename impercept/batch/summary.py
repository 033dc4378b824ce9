"""OUTDIR/summary.csv: every segment of every log, one row each, the failures with their reason."""

from __future__ import annotations

import csv
import io
from collections.abc import Sequence
from pathlib import Path

from impercept.batch.task import LogResult
from impercept.report.atomic import atomic_write_text
from impercept.report.files import segment_columns
from impercept.report.units import SUMMARY_LEAD as _LEAD

__all__ = ["SUMMARY_LEAD", "WARNING_SEP", "summary_csv", "write_summary"]

SUMMARY_LEAD = list(_LEAD)
"""Then the columns of segments.csv."""
WARNING_SEP = " | "
"""Between the warnings of one log in its ``warnings`` cell."""


def summary_csv(results: Sequence[LogResult]) -> str:
    """``log`` (the result folder's name), ``source`` (the input path), ``status`` (ok, failed,
    skipped: up to date), ``error`` (a failure's one-line reason), ``warnings`` (the messages of
    the log's warnings, joined by WARNING_SEP), then each segment's row of its segments.csv as
    written; one row per segment, and one row for a log without segments."""
    columns = list(segment_columns())
    known = set(columns)
    for res in results:
        for row in res.segments:
            extra = [c for c in row if c not in known]
            columns += extra
            known.update(extra)
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow([*SUMMARY_LEAD, *columns])
    for res in results:
        warnings = WARNING_SEP.join(n.message for n in res.warnings)
        lead = [res.name, res.source, res.status, res.error, warnings]
        for row in res.segments or ({},):
            writer.writerow([*lead, *(row.get(c, "") for c in columns)])
    return buf.getvalue()


def write_summary(path: Path, results: Sequence[LogResult]) -> Path:
    """Write summary.csv whole (through a temporary file beside it)."""
    atomic_write_text(path, summary_csv(results))
    return path
