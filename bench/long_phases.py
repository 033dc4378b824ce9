"""Where ``impercept analyze`` spends its CPU time, phase by phase, in one run of the CLI.

    python -m bench.long_phases LOG [analyze options, e.g. --every 10]

Runs ``impercept analyze LOG -o <temporary folder> --force [options]`` in this process with
each phase of ``pipeline.analyze_to_folder`` timed by ``time.thread_time`` (the CPU time of the
thread that runs it: the main thread's phases, and the estimates.csv writer's own thread),
and prints one line of CPU seconds per phase, then the process's CPU and wall time. Threads
that a library starts (Arrow's CSV parse, BLAS) are in the process total only. bench_long runs
it for the CSV.
"""

from __future__ import annotations

import functools
import sys
import tempfile
import time
from collections.abc import Callable
from typing import Any

_T0_WALL, _T0_CPU = time.perf_counter(), time.process_time()

from impercept import pipeline  # noqa: E402 - imports are the first phase timed
from impercept.cli.main import cli  # noqa: E402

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
"""(name in impercept.pipeline, label) of each phase timed in the main thread."""


class PhaseTimes:
    """CPU seconds per label, added up over calls."""

    def __init__(self) -> None:
        self.cpu: dict[str, float] = {}

    def add(self, label: str, seconds: float) -> None:
        self.cpu[label] = self.cpu.get(label, 0.0) + seconds

    def timed(self, label: str, func: Callable[..., Any]) -> Callable[..., Any]:
        @functools.wraps(func)
        def run(*args: Any, **kwargs: Any) -> Any:
            c0 = time.thread_time()
            try:
                return func(*args, **kwargs)
            finally:
                self.add(label, time.thread_time() - c0)

        return run


def instrument(times: PhaseTimes) -> None:
    """Wrap the pipeline's phases (and the estimates.csv thread's body) to add to ``times``."""
    for name, label in PHASES:
        setattr(pipeline, name, times.timed(label, getattr(pipeline, name)))
    writer = pipeline._CsvInBackground
    writer._run = times.timed("estimates.csv (thread)", writer._run)  # type: ignore[method-assign]


def main(argv: list[str]) -> str:
    times = PhaseTimes()
    times.add("imports", time.process_time() - _T0_CPU)
    instrument(times)
    with tempfile.TemporaryDirectory() as out:
        try:
            cli(args=["analyze", argv[0], "-o", out, "--force", *argv[1:]], prog_name="impercept")
        except SystemExit as exc:
            if exc.code not in (0, None):
                raise
    cpu, wall = time.process_time() - _T0_CPU, time.perf_counter() - _T0_WALL
    main_thread = sum(v for k, v in times.cpu.items() if "thread" not in k)
    parts = ", ".join(f"{label} {seconds:.1f}" for label, seconds in times.cpu.items())
    return (
        f"cpu s by phase: {parts}; main thread {main_thread:.1f}, others {cpu - main_thread:.1f}"
        f" (process {cpu:.1f} cpu, {wall:.1f} wall)"
    )


if __name__ == "__main__":
    print(main(sys.argv[1:]))
