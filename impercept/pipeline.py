"""The library API behind ``impercept analyze``: read -> estimate -> segment -> report.

Usable from a notebook::

    from impercept.pipeline import analyze_log, write_results
    analysis = analyze_log("log.csv", Params(A=0.5))
    analysis.segments[0].theta_I
    write_results(analysis, Path("results"))
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from impercept.estimate import EstimationResult, estimate
from impercept.params import Params
from impercept.read import Recording, read_log
from impercept.report.atomic import atomic_directory
from impercept.report.files import estimates_csv, report_json, segments_csv
from impercept.segment import Segment, segments_from_detections

__all__ = ["Analysis", "analyze_log", "analyze_recording", "write_results"]


@dataclasses.dataclass(frozen=True)
class Analysis:
    """Everything known about one log after analysis."""

    recording: Recording
    result: EstimationResult
    segments: tuple[Segment, ...]


def analyze_recording(recording: Recording, params: Params | None = None) -> Analysis:
    """Estimate and segment a recording already read."""
    result = estimate(recording.time_s, recording.p_r_m, recording.f_N, params or Params())
    return Analysis(recording, result, segments_from_detections(result))


def analyze_log(
    path: Path | str, params: Params | None = None, config: Mapping[str, Any] | None = None
) -> Analysis:
    """Read, estimate and segment one log."""
    return analyze_recording(read_log(path, config), params)


def write_results(analysis: Analysis, outdir: Path) -> Path:
    """Write OUTDIR/<log name>/ whole (estimates.csv, segments.csv, report.json); returns it."""
    rec = analysis.recording
    final = Path(outdir) / rec.name
    with atomic_directory(final) as tmp:
        (tmp / "estimates.csv").write_text(estimates_csv(analysis.result), encoding="utf-8")
        (tmp / "segments.csv").write_text(segments_csv(analysis.segments), encoding="utf-8")
        (tmp / "report.json").write_text(
            report_json(analysis.result, analysis.segments, source=rec.source, details=rec.details),
            encoding="utf-8",
        )
    return final
