"""What ``impercept analyze`` shows while it runs a batch: one progress bar over the logs on a
terminal (a bar over the samples for a single long log), each error as one line, a last line."""

from __future__ import annotations

import contextlib
import signal
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import click

from impercept.batch.run import BatchInterruptedError, run_batch
from impercept.batch.task import FAILED, SKIPPED, LogResult, internal_error
from impercept.cli.options import Reporter
from impercept.errors import ImperceptError, ParameterError
from impercept.params import Params

__all__ = ["LONG_LOG_SAMPLES", "run_analyze"]

LONG_LOG_SAMPLES = 200_000
"""A single log gets a bar over its samples from this length on (about 0.2 s of estimation)."""


class _View:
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
        if self.rep.enabled and not self.single:
            self.bar = self.stack.enter_context(
                click.progressbar(length=total, label="analyze", file=sys.stderr, show_pos=True)
            )

    def samples(self, done: int, total: int) -> None:
        if not self.rep.enabled or total < LONG_LOG_SAMPLES:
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
        if res.status == FAILED:
            Reporter.error(res.error)
        for warning in res.warnings:
            self.rep.warning(warning.message)
        if self.single and res.status == SKIPPED:
            self.rep.info(f"{res.source}: up to date -> {res.folder} (--force redoes it)")
        elif self.single and res.status != FAILED and res.period_s is not None:
            self.rep.info(
                f"{res.source}: {res.n_samples} samples at {1 / res.period_s:.6g} Hz, "
                f"{res.n_detections} detections, {len(res.segments)} segments -> {res.folder}"
            )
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
        rep.info(
            f"{report.total} logs: {report.ok} analysed, {report.skipped} up to date, "
            f"{report.failed} failed -> {report.summary_path}"
        )
    return 1 if report.failed else 0
