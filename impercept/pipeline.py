"""The library API behind ``impercept analyze``: read -> estimate -> segment -> report.

Usable from a notebook::

    from impercept.pipeline import analyze_log, write_results
    analysis = analyze_log("log.csv", Params(A=0.5))
    analysis.segments[0].batch.theta_I   # the first segment's batch Theta_I (10, 3)
    write_results(analysis, Path("results"))
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import queue
import sys
import threading
from collections.abc import Callable, Iterator, Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

from impercept.errors import ParameterError
from impercept.estimate import EstimationResult, estimate
from impercept.estimate.estimator import KeptRows
from impercept.estimate.model import ELEMENT_NAMES
from impercept.notes import Note, with_warnings
from impercept.params import Params
from impercept.read import Recording, read_log
from impercept.read.levels import force_noise
from impercept.report.atomic import atomic_directory
from impercept.report.figure import MAX_POINTS, FigureData, draw_figure, save_figure
from impercept.report.figure_beside import FigureBeside
from impercept.report.files import (
    EstimatesCsvWriter,
    chunk_rows,
    report_json,
    segments_csv,
    write_estimates_csv,
)
from impercept.report.mcap_out import write_results_mcap
from impercept.report.parquet_out import write_estimates_parquet
from impercept.report.phases_out import phases_csv, phases_doc
from impercept.segment import Refinement, Segment, segment_log
from impercept.segment.checks import check_segments
from impercept.segment.phases import Phase, find_phases

__all__ = [
    "FIGURE_BESIDE_FROM",
    "Analysis",
    "Progress",
    "analyze_log",
    "analyze_recording",
    "analyze_to_folder",
    "figure_data",
    "release_arrow_memory",
    "warm_estimator",
    "write_results",
]

Progress = Callable[[int, int], None]
"""progress(done, total): called as the estimation advances, in samples."""

FIGURE_BESIDE_FROM = 500_000
"""``impercept analyze`` of one log draws the figure in a second process from this many samples
on (analyze_to_folder's figure_beside_from): the figure then costs a second or more, and
starting the process (matplotlib imported there) well under that, on the other core."""


@dataclasses.dataclass(frozen=True)
class Analysis:
    """Everything known about one log after analysis; it can draw and export itself."""

    recording: Recording
    result: EstimationResult
    segments: tuple[Segment, ...]
    """The final segments (refined from the on-line detections unless params.refine is false)."""
    refinement: Refinement | None = None
    """Candidates, boundaries and contrasts of the offline refinement."""

    @functools.cached_property
    def phases(self) -> tuple[Phase, ...]:
        """The segments grouped into free motion and contact phases (segment/phases.py)."""
        res = self.result
        return find_phases(res.time_s, res.f_N, self.segments, force_noise(res.f_N),
                           kv=res.params.Kv, a_param=res.params.A, params=res.params.phases)  # fmt: skip

    def figure_data(self, max_points: int = MAX_POINTS) -> FigureData:
        """What the figure draws: the kept rows, thinned to at most ``max_points`` per line."""
        return figure_data(self.result, self.segments, self.recording.source.name, max_points)

    def plot(self, path: Path | None = None, **options: Any) -> Any:
        """The Fig. 4/5-style matplotlib Figure; also written to ``path`` (.png/.pdf/.svg) if given."""
        fig = draw_figure(self.figure_data(), **options)
        if path is not None:
            save_figure(fig, Path(path))
        return fig


def figure_data(
    result: EstimationResult, segments: Sequence[Segment], title: str, max_points: int = MAX_POINTS
) -> FigureData:
    """What the figure of ``result`` and ``segments`` draws: the kept rows, thinned to at most
    ``max_points`` per line (Analysis.figure_data)."""
    res = result
    step = max(1, -(-res.sample_rows.shape[0] // max_points))
    rows = res.sample_rows[::step]
    elements = {}
    for name in ELEMENT_NAMES:
        value, band = res.element(name)
        elements[name] = (value[::step], band[::step])
    return FigureData(
        time_s=res.time_s[rows], p_r_m=res.p_r_m[rows], f_N=res.f_N[rows], e=res.e[rows],
        elements=elements,
        t_detected_s=res.detections.t_detected_s,
        segments=[(s.label, s.t_start_s, s.t_end_s) for s in segments],
        kv=res.params.Kv, title=title,
    )  # fmt: skip


def analyze_recording(
    recording: Recording,
    params: Params | None = None,
    *,
    every: int = 1,
    progress: Progress | None = None,
) -> Analysis:
    """Estimate and segment a recording already read; progress(done, total) in samples.

    every: keep the on-line Theta_I and bands at every N-th sample only (long logs); detection
    and segmentation still use every sample.
    """
    recording, result = _estimate(recording, params, every, progress)
    segments, refinement = segment_log(result)
    return Analysis(_checked(recording, result, segments), result, segments, refinement)


def _checked(recording: Recording, result: EstimationResult, segments: tuple[Segment, ...]) -> Recording:
    """The recording with the segment checks' warnings (segment/checks.py) added to its
    details["warnings"]; the numbers are not touched."""
    found = check_segments(segments, result.p_r_m, result.f_N, result.params.A)
    if not found:
        return recording
    details = with_warnings(recording.details, [Note("segment-check", message) for message in found])
    return dataclasses.replace(recording, details=details)


def _for_period(recording: Recording, params: Params | None) -> tuple[Recording, Params]:
    """The parameters for this log's sample period, those derived recorded in its details."""
    given = params or Params()
    used, derived = given.for_period(recording.period_s)
    if derived:  # report.json keeps the given values under "parameters", these under "derived"
        derived = {**derived, "given": {k: getattr(given, k) for k in derived if k != "reason"}}
        recording = dataclasses.replace(recording, details={**recording.details, "derived": derived})
    return recording, used


def _estimate(
    recording: Recording, params: Params | None, every: int, progress: Progress | None
) -> tuple[Recording, EstimationResult]:
    """The on-line pass, with the parameters derived for this log's sample period recorded."""
    recording, used = _for_period(recording, params)
    return recording, estimate(
        recording.time_s, recording.p_r_m, recording.f_N, used, every=every, progress=progress
    )


def analyze_log(
    path: Path | str,
    params: Params | None = None,
    config: Mapping[str, Any] | None = None,
    *,
    every: int | None = None,
    progress: Progress | None = None,
) -> Analysis:
    """Read, estimate and segment one log; progress(done, total) in samples of the estimation.

    every: keep on-line estimates at every N-th sample (default: the config's [output] every,
    else 1).
    """
    config = config or {}
    if every is None:
        every = output_every(config)
    recording = read_log(path, config)
    release_arrow_memory()
    return analyze_recording(recording, params, every=every, progress=progress)


def release_arrow_memory() -> None:
    """Hand what Arrow's memory pool holds unused back to the system, where Arrow was used (the
    CSV and JSON readers parse with it). Its allocator (mimalloc or jemalloc) keeps freed pages
    until it allocates again, and nothing after the read does (estimates.csv is no longer
    Arrow's): on the hour-long CSV the read's freed buffers, ~700 MB, would stay resident
    through the estimation (peak 1.6 GB instead of the read's own 1.1 GB). Takes ~2 ms."""
    arrow = sys.modules.get("pyarrow")  # not imported for logs no reader parsed with Arrow
    if arrow is not None:
        arrow.default_memory_pool().release_unused()


def output_every(config: Mapping[str, Any]) -> int:
    """The config's ``[output] every = N`` (1 if absent), checked."""
    raw = config.get("output", {}).get("every", 1) if isinstance(config.get("output", {}), Mapping) else 1
    if isinstance(raw, bool) or not isinstance(raw, int) or raw < 1:
        raise ParameterError(
            f"[output] every = {raw!r}: expected a whole number >= 1 (estimates kept every N samples)"
        )
    return raw


def write_results(
    analysis: Analysis,
    outdir: Path,
    *,
    name: str | None = None,
    figure: bool = True,
    mcap: bool = False,
    parquet: bool = False,
    provenance: Mapping[str, Any] | None = None,
    progress: Progress | None = None,
) -> Path:
    """Write OUTDIR/<name>/ whole (estimates.csv, segments.csv, report.json, impedance.png,
    results.mcap and estimates.parquet (every sample, report/parquet_out.py) if asked);
    ``name`` (a relative path) defaults to the log's name; ``provenance`` goes into
    report.json as given; progress(done, total) follows the Parquet pass. Returns the folder."""
    final = Path(outdir) / (name or analysis.recording.name)
    _write_folder(final, analysis.result, lambda: analysis, figure=figure, mcap=mcap, parquet=parquet,
                  provenance=provenance, progress=progress)  # fmt: skip
    return final


def analyze_to_folder(
    path: Path | str,
    outdir: Path,
    params: Params | None = None,
    config: Mapping[str, Any] | None = None,
    *,
    name: str | None = None,
    figure: bool = True,
    mcap: bool = False,
    parquet: bool = False,
    provenance: Mapping[str, Any] | None = None,
    progress: Progress | None = None,
    figure_beside_from: int | None = None,
) -> tuple[Analysis, Path]:
    """``analyze_log`` then ``write_results`` in one pass (what ``impercept analyze`` runs):
    estimates.csv is written in the background as the estimation hands over its rows, and then
    while the segments are refined, which on a two-core machine hides most of its cost on long
    logs. Same files, same numbers.

    figure_beside_from: a log of at least this many samples has its figure drawn by a second
    process (report/figure_beside.py) while this one segments and writes the reports; None
    (the default): never, as when several logs are analysed at once (FIGURE_BESIDE_FROM is
    what ``impercept analyze`` of one log uses); given, segment_log runs with threads=2 too."""
    with small_pages():
        return _analyze_to_folder(path, outdir, params, config, name=name, figure=figure, mcap=mcap,
                                  parquet=parquet, provenance=provenance, progress=progress,
                                  figure_beside_from=figure_beside_from)  # fmt: skip


@contextlib.contextmanager
def small_pages() -> Iterator[None]:
    """numpy's advice to the kernel to back its arrays with huge pages (MADV_HUGEPAGE, on by
    default on Linux) off inside the block, then as it was. Where transparent huge pages are
    given on advice with defrag on advice too (a common setting), each fresh huge page can make
    the kernel compact memory first: measured here, 0.04 to 1.8 s of system time per 320 MB
    first touched, against a steady 0.1 s in small pages; an hour-long log's analysis first
    touches a few GB (the full-rate outputs, the kept rows, the chunks). Numbers unchanged."""
    multiarray = getattr(getattr(np, "_core", None), "multiarray", None)
    advise = getattr(multiarray, "_set_madvise_hugepage", None)
    if advise is None:  # another numpy: its own default
        yield
        return
    before = advise(False)
    try:
        yield
    finally:
        advise(before)


def _analyze_to_folder(
    path: Path | str,
    outdir: Path,
    params: Params | None,
    config: Mapping[str, Any] | None,
    *,
    name: str | None,
    figure: bool,
    mcap: bool,
    parquet: bool,
    provenance: Mapping[str, Any] | None,
    progress: Progress | None,
    figure_beside_from: int | None,
) -> tuple[Analysis, Path]:
    config = config or {}
    if figure_beside_from is not None:  # one log in this process: its kernel loaded while it is read
        threading.Thread(target=warm_estimator, name="impercept-warm-estimator", daemon=True).start()
    recording, used = _for_period(read_log(path, config), params)
    release_arrow_memory()
    final = Path(outdir) / (name or recording.name)
    beside = figure and figure_beside_from is not None and recording.time_s.shape[0] >= figure_beside_from
    with contextlib.ExitStack() as stack:
        tmp = stack.enter_context(atomic_directory(final))
        fig_out = FigureBeside.start(tmp / "impedance.png") if beside else None
        if fig_out is not None:
            stack.enter_context(fig_out)
        csv_out = stack.enter_context(_CsvInBackground(tmp / "estimates.csv", recording))
        result = estimate(recording.time_s, recording.p_r_m, recording.f_N, used,
                          every=output_every(config), progress=progress, sink=csv_out.put)  # fmt: skip
        if fig_out is not None:
            fig_out.curves(figure_data(result, (), recording.source.name))
        # one log in this process (figure_beside_from given, as batch/run.py does for a lone log):
        # segment_log may use the second core too; several logs at once: one thread each
        segments, refinement = segment_log(result, threads=1 if figure_beside_from is None else 2)
        if fig_out is not None:  # first: the figure is drawn while the segments are checked too
            fig_out.finish(figure_data(result, segments, recording.source.name))
        analysis = Analysis(_checked(recording, result, segments), result, segments, refinement)
        _write_rest(analysis, tmp, figure=figure and fig_out is None, mcap=mcap, parquet=parquet,
                    provenance=provenance, progress=progress)  # fmt: skip
        csv_out.finish()  # raises here, inside the atomic folder, if the writer failed
        if fig_out is not None:
            fig_out.wait()  # as does the figure's process
    return analysis, final


def warm_estimator() -> None:
    """Run the estimation on 64 made-up samples: numba loads the estimator's compiled kernel
    from its cache (~0.3 s of CPU, most of it Python) at its first call. analyze_to_folder runs
    this in a thread while Arrow's reader (which releases the GIL) parses a long log, so the
    estimation starts at once; numba's compiler lock keeps the two threads' first calls apart.
    The numbers are thrown away; an error here would be raised again by the real estimation,
    so none is kept."""
    t = np.arange(64) * 1e-3
    wave = np.column_stack([np.sin(40 * t), np.cos(30 * t), t]) * 1e-2
    with contextlib.suppress(Exception):
        estimate(t, wave, -500.0 * wave, Params(), every=10, sink=lambda _kept: None)


class _CsvInBackground:
    """estimates.csv written by a thread from the kept rows the estimation hands over (``put``);
    the writer holds the GIL only while orjson formats a batch (~3 ms), so it overlaps the
    estimation and the refinement.
    ``finish`` waits for it and raises its error if it had one; leaving the block without
    ``finish`` (an error elsewhere) stops the thread."""

    def __init__(self, path: Path, recording: Recording) -> None:
        self._path = path
        self._rec = recording
        self._queue: queue.SimpleQueue[KeptRows | None] = queue.SimpleQueue()
        self._error: BaseException | None = None
        self._thread = threading.Thread(target=self._run, name="impercept-estimates-csv", daemon=True)

    def __enter__(self) -> _CsvInBackground:
        self._thread.start()
        return self

    def put(self, kept: KeptRows) -> None:
        self._queue.put(kept)  # final rows: the thread reads them while the estimation goes on

    def _run(self) -> None:
        rec = self._rec
        try:
            out = EstimatesCsvWriter(self._path)
            try:
                while (kept := self._queue.get()) is not None:
                    r = kept.rows
                    out.write_rows(chunk_rows(rec.time_s[r], rec.p_r_m[r], kept.p_m, rec.f_N[r], kept.e,
                                              kept.theta_I, kept.band))  # fmt: skip
            finally:
                out.close()
        except BaseException as exc:  # handed to the main thread by finish()
            self._error = exc
            while self._queue.get() is not None:  # drain, so that put never piles up
                pass

    def finish(self) -> None:
        self._queue.put(None)
        self._thread.join()
        if self._error is not None:
            raise self._error

    def __exit__(self, *exc: object) -> None:
        if self._thread.is_alive():
            self._queue.put(None)
            self._thread.join()


def _write_folder(
    final: Path, result: EstimationResult, analysis_of: Callable[[], Analysis], **options: Any
) -> Analysis:
    """Write the folder whole: estimates.csv in the background (its writer holds the GIL only
    while orjson formats a batch) while ``analysis_of()`` (segmenting, when called from
    analyze_to_folder) and then every other file run in this thread. Returns the analysis."""
    with atomic_directory(final) as tmp, ThreadPoolExecutor(max_workers=1) as background:
        csv_done = background.submit(write_estimates_csv, result, tmp / "estimates.csv")
        analysis = analysis_of()
        _write_rest(analysis, tmp, **options)
        csv_done.result()  # raises here, inside the atomic folder, if the writer failed
    return analysis


def _write_rest(
    analysis: Analysis,
    tmp: Path,
    *,
    figure: bool,
    mcap: bool,
    parquet: bool,
    provenance: Mapping[str, Any] | None,
    progress: Progress | None,
) -> None:
    """Every file but estimates.csv into the folder being written."""
    rec = analysis.recording
    (tmp / "segments.csv").write_text(segments_csv(analysis.segments), encoding="utf-8")
    (tmp / "phases.csv").write_text(phases_csv(analysis.phases), encoding="utf-8")
    doc = report_json(analysis.result, analysis.segments, source=rec.source, details=rec.details,
                      provenance=provenance, refinement=analysis.refinement,
                      extra=phases_doc(analysis.phases, rec.time_s, rec.f_N))  # fmt: skip
    (tmp / "report.json").write_text(doc, encoding="utf-8")
    if figure:
        save_figure(draw_figure(analysis.figure_data()), tmp / "impedance.png")
    if mcap:
        write_results_mcap(analysis, tmp / "results.mcap")
    if parquet:
        params = analysis.result.params
        write_estimates_parquet(
            tmp / "estimates.parquet", rec.time_s, rec.p_r_m, rec.f_N, params, progress=progress
        )
