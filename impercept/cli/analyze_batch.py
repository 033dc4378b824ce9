"""What ``impercept analyze`` tells on stderr: one line per log as it finishes (written, replaced
or skipped as up to date, its segments, its folder; or its error) and, for several logs, a tally,
whether or not stderr is a terminal; on a terminal also a progress bar over the logs (over the
samples for a single long log). ``-q``: errors only."""

from __future__ import annotations

import contextlib
import signal
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import click

from impercept.batch.run import BatchInterruptedError, BatchReport, run_batch
from impercept.batch.task import FAILED, SKIPPED, LogResult, internal_error
from impercept.cli.options import Reporter
from impercept.errors import ImperceptError, ParameterError
from impercept.params import Params

__all__ = ["LONG_LOG_SAMPLES", "log_line", "run_analyze", "tally_line"]

LONG_LOG_SAMPLES = 200_000
"""A single log gets a bar over its samples from this length on (about 0.2 s of estimation)."""


def log_line(res: LogResult) -> str:
    """The line for one log that did not fail: what became of its folder, its segments, where.

    ``weighing-machine.csv: written, 5 segments (7201 samples at 1000 Hz, 4 on-line detections)
    -> results/weighing-machine``; "replaced" where an older result of the same log was there,
    "skipped, up to date" where it still holds."""
    n = len(res.segments)
    segments = f"{n} segment{'s' if n != 1 else ''}"
    if res.status == SKIPPED:
        return f"{res.source}: skipped, up to date, {segments} -> {res.folder} (--force redoes it)"
    what = "replaced" if res.replaced else "written"
    extra = ""
    if res.period_s is not None and res.n_samples is not None:
        extra = (
            f" ({res.n_samples} samples at {1 / res.period_s:.6g} Hz, "
            f"{res.n_detections} on-line detection{'s' if res.n_detections != 1 else ''})"
        )
    return f"{res.source}: {what}, {segments}{extra} -> {res.folder}"


def tally_line(report: BatchReport) -> str:
    """The last line of a batch: ``16 logs: 12 ok, 1 failed, 3 skipped -> results/summary.csv``."""
    where = f" -> {report.summary_path}" if report.summary_path is not None else ""
    return f"{report.total} logs: {report.ok} ok, {report.failed} failed, {report.skipped} skipped{where}"


class _View:
    """One line per log on stderr as it finishes (any stderr); bars on a terminal only."""

    def __init__(self, rep: Reporter) -> None:
        self.rep = rep
        self.single = False
        self.stack = contextlib.ExitStack()
        self.bar: Any = None

    def _clear_line(self) -> None:
        if self.bar is not None:
            click.echo("\r\033[K", err=True, nl=False)

    def start(self, total: int) -> None:
        self.single = total == 1
        if self.rep.progress and not self.single:
            self.bar = self.stack.enter_context(
                click.progressbar(length=total, label="analyze", file=sys.stderr, show_pos=True)
            )

    def samples(self, done: int, total: int) -> None:
        if not self.rep.progress or total < LONG_LOG_SAMPLES:
            return
        if self.bar is None:
            self.bar = self.stack.enter_context(
                click.progressbar(length=total, label="samples", file=sys.stderr)
            )
        self.bar.update(done - self.bar.pos)

    def result(self, res: LogResult) -> None:
        if self.single and self.bar is not None:  # the samples' bar is done
            self.stack.close()
            self.bar = None
        self._clear_line()
        for warning in res.warnings:
            self.rep.warning(warning.message)
        if res.status == FAILED:
            Reporter.error(res.error)
        else:
            self.rep.info(log_line(res))
        if self.bar is not None and not self.single:
            self.bar.update(1)

    def close(self) -> None:
        self.stack.close()
        self.bar = None


def run_analyze(
    rep: Reporter,
    logs: Sequence[Path],
    outdir: Path,
    params: Params,
    config: Mapping[str, Any],
    write_options: Mapping[str, Any],
    *,
    jobs: int,
    force: bool,
    scheduler: str | None,
) -> int:
    """Run the batch with its terminal view; the exit status (0, 1, 2, or 128 + signal)."""
    view = _View(rep)
    try:
        report = run_batch(
            logs, outdir, params=params, config=config, write_options=write_options, jobs=jobs,
            force=force, scheduler=scheduler, on_start=view.start, on_result=view.result,
            progress=view.samples,
        )  # fmt: skip
    except BatchInterruptedError as exc:
        view.close()
        done = exc.report
        where = f"; {done.summary_path} has them" if done.summary_path else ""
        Reporter.error(
            f"interrupted by {signal.Signals(exc.signum).name}: {len(done.results)} of {done.total} "
            f"logs finished{where}"
        )
        return 128 + exc.signum
    except ParameterError as exc:
        view.close()
        Reporter.error(str(exc))
        return 2
    except ImperceptError as exc:
        view.close()
        Reporter.error(str(exc))
        return 1
    except Exception as exc:  # never a traceback: one line, as a log's own internal error
        view.close()
        Reporter.error(internal_error("analyze", exc))
        return 1
    view.close()
    if report.summary_path is not None:
        rep.info(tally_line(report))
    return 1 if report.failed else 0
