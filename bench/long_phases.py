"""Where ``impercept analyze`` spends its time, phase by phase, in one run of the CLI.

    python -m bench.long_phases LOG [--beside-from N] [analyze options, e.g. --every 10]

Runs ``impercept analyze LOG -o <temporary folder> --force [options]`` in this process with
each phase of ``pipeline.analyze_to_folder`` timed: ``time.thread_time`` (the CPU time of the
thread that runs it: the main thread's phases, and the estimates.csv writer's own thread) and
the wall clock from this process's start. A long log's figure is drawn by a second process
(report/figure_beside.py); its stages' CPU and wall times come back from it. Prints two lines:

    cpu s by phase: imports .., read .., ...; main thread .., others .. (process .. cpu, .. wall)
    wall s from start: imports 0.0-0.5, read 0.5-1.0, ... | estimates.csv (thread) ..-.. | ...

The first: CPU seconds per phase, then the main thread's, the rest of this process's (the
writer thread, Arrow's parse threads, BLAS) and the figure process's. The second: when each
phase ran, so what overlaps what: the main thread's phases in order (``wait ...``: the main
thread idle until the writer thread or the figure process is done), then the writer thread's
and the figure process's spans. ``--beside-from N``: the figure in its own process from N
samples on (default: what ``impercept analyze`` uses). bench_long runs it for the CSV.
"""

from __future__ import annotations

import functools
import resource
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from typing import Any

_T0_WALL, _T0_CPU = time.monotonic(), time.process_time()

from impercept import pipeline  # noqa: E402 - imports are the first phase timed
from impercept.batch import run as batch_run  # noqa: E402
from impercept.cli.main import cli  # noqa: E402
from impercept.report.figure_beside import FigureBeside  # noqa: E402

PHASES = (
    ("read_log", "read"),
    ("estimate", "estimate"),
    ("segment_log", "segment"),
    ("find_phases", "phases"),
    ("phases_doc", "phases report"),
    ("segments_csv", "segments.csv"),
    ("report_json", "report.json"),
    ("draw_figure", "figure"),
    ("save_figure", "png"),
)
"""(name in impercept.pipeline, label) of each phase timed in the main thread (figure and png
only where the figure is drawn in this process)."""
CSV_THREAD = "estimates.csv (thread)"
WARM, WARM_THREAD = "warm estimator (thread)", "impercept-warm-estimator"
"""pipeline.warm_estimator's label, and the name of the thread analyze_to_folder runs it in."""
WAITS = (
    (pipeline._CsvInBackground, "finish", "wait estimates.csv"),
    (FigureBeside, "wait", "wait figure"),
)
"""(class, method, label): where the main thread waits for the writer thread or the figure."""


class PhaseTimes:
    """CPU seconds per label, added up over calls, and each call's wall span from the start."""

    def __init__(self) -> None:
        self.cpu: dict[str, float] = {}
        self.spans: list[tuple[str, float, float]] = []
        self.beside: dict[str, tuple[float, float, float]] = {}
        """The figure process's stages: name -> (cpu s, monotonic start, end)."""

    def add(self, label: str, seconds: float) -> None:
        self.cpu[label] = self.cpu.get(label, 0.0) + seconds

    def span(self, label: str, w0: float, w1: float) -> None:
        """From the first call's start to the last one's end (the writer's chunks: one span)."""
        for i, (name, s0, _) in enumerate(self.spans):
            if name == label:
                self.spans[i] = (label, s0, w1)
                return
        self.spans.append((label, w0, w1))

    def timed(self, label: str, func: Callable[..., Any]) -> Callable[..., Any]:
        @functools.wraps(func)
        def run(*args: Any, **kwargs: Any) -> Any:
            if threading.current_thread().name == WARM_THREAD and label != WARM:
                return func(*args, **kwargs)  # the warm-up's own estimation: inside its span
            c0, w0 = time.thread_time(), time.monotonic()
            try:
                return func(*args, **kwargs)
            finally:
                self.add(label, time.thread_time() - c0)
                self.span(label, w0 - _T0_WALL, time.monotonic() - _T0_WALL)

        return run


def instrument(times: PhaseTimes) -> None:
    """Wrap the pipeline's phases, the writer thread's body and the waits to add to ``times``."""
    for name, label in PHASES:
        setattr(pipeline, name, times.timed(label, getattr(pipeline, name)))
    # the writer thread's work, chunk by chunk (not its waits for the next chunk)
    pipeline.warm_estimator = times.timed(WARM, pipeline.warm_estimator)
    pipeline.chunk_rows = times.timed(CSV_THREAD, pipeline.chunk_rows)
    writer = pipeline.EstimatesCsvWriter
    writer.write_rows = times.timed(CSV_THREAD, writer.write_rows)  # type: ignore[method-assign]
    for cls, method, label in WAITS:
        setattr(cls, method, times.timed(label, getattr(cls, method)))
    wait = FigureBeside.wait

    @functools.wraps(wait)
    def keep(self: FigureBeside) -> None:
        try:
            wait(self)
        finally:
            times.beside = dict(self.times)

    FigureBeside.wait = keep  # type: ignore[method-assign]


def _span(label: str, w0: float, w1: float) -> str:
    return f"{label} {w0:.1f}-{w1:.1f}"


def report(times: PhaseTimes, cpu: float, wall: float, child_cpu: float) -> tuple[str, str]:
    """The two lines (module docstring)."""
    waits = {label for *_, label in WAITS}
    cpu_of = {k: v for k, v in times.cpu.items() if k not in waits}
    beside = {f"{name} (process)": v[0] for name, v in times.beside.items()}
    main_thread = sum(v for k, v in cpu_of.items() if k not in (CSV_THREAD, WARM))
    parts = ", ".join(f"{label} {seconds:.1f}" for label, seconds in {**cpu_of, **beside}.items())
    figure_process = f" + figure process {child_cpu:.1f} cpu" if times.beside else ""
    line1 = (
        f"cpu s by phase: {parts}; main thread {main_thread:.1f}, others {cpu - main_thread:.1f}"
        f" (process {cpu:.1f} cpu{figure_process}, {wall:.1f} wall)"
    )
    main_spans = [_span(*s) for s in times.spans if s[0] not in (CSV_THREAD, WARM)]
    csv_spans = [_span(*s) for s in times.spans if s[0] in (CSV_THREAD, WARM)]
    fig_spans = [_span(n, w0 - _T0_WALL, w1 - _T0_WALL) for n, (_, w0, w1) in times.beside.items()]
    imports = _span("imports", 0.0, min((s[1] for s in times.spans), default=0.0))
    line2 = "wall s from start: " + " | ".join(
        part
        for part in (", ".join([imports, *main_spans]), ", ".join(csv_spans), ", ".join(fig_spans))
        if part
    )
    return line1, line2


def main(argv: list[str]) -> tuple[str, str]:
    times = PhaseTimes()
    times.add("imports", time.process_time() - _T0_CPU)
    if argv[1:2] == ["--beside-from"]:
        batch_run.FIGURE_BESIDE_FROM = int(argv[2])  # type: ignore[misc]
        argv = [argv[0], *argv[3:]]
    instrument(times)
    with tempfile.TemporaryDirectory() as out:
        try:
            cli(args=["analyze", argv[0], "-o", out, "--force", *argv[1:]], prog_name="impercept")
        except SystemExit as exc:
            if exc.code not in (0, None):
                raise
    cpu, wall = time.process_time() - _T0_CPU, time.monotonic() - _T0_WALL
    child = resource.getrusage(resource.RUSAGE_CHILDREN)
    return report(times, cpu, wall, child.ru_utime + child.ru_stime)


if __name__ == "__main__":
    print("\n".join(main(sys.argv[1:])))
