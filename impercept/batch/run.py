"""run_batch: many logs -> OUTDIR/<name>/ each, and OUTDIR/summary.csv; usable without click.

Outputs are whole or not at all. Each result folder is written aside (``.NAME.XXXX.partial``)
and renamed into place by write_results. On Ctrl-C (SIGINT) or SIGTERM the workers are stopped,
the folders being written are removed, summary.csv is written for the logs that finished, and
BatchInterruptedError is raised. A worker that dies outright fails its log alone (see
ProcessExecutor) and what it was writing is swept at the end. A run that was killed outright
(SIGKILL) can leave ``.partial`` folders: the next run on the same OUTDIR removes them before it
starts. A lock file, OUTDIR/.impercept-batch.lock (pid and host), keeps two runs from writing one
OUTDIR at once; the lock of a dead process is taken over.
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
import re
import shutil
import signal
import socket
import threading
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from pathlib import Path
from types import FrameType
from typing import Any

from impercept.batch.discover import discover_logs
from impercept.batch.executor import DaskExecutor, Executor, InlineExecutor, ProcessExecutor, pid_alive
from impercept.batch.names import apart_from_existing, assign_names
from impercept.batch.summary import write_summary
from impercept.batch.task import (
    FAILED,
    OK,
    SKIPPED,
    LogJob,
    LogResult,
    analyze_one,
    internal_error,
    is_up_to_date,
    provenance,
    read_segment_rows,
    read_warnings,
)
from impercept.errors import ImperceptError, OutputError
from impercept.params import Params
from impercept.pipeline import FIGURE_BESIDE_FROM, Progress
from impercept.read.entry import safe_resolve
from impercept.report.overview import write_overview

__all__ = ["LOCK_NAME", "SUMMARY_NAME", "BatchInterruptedError", "BatchReport", "run_batch", "sweep_stale"]

SUMMARY_NAME = "summary.csv"
LOCK_NAME = ".impercept-batch.lock"
_PARTIAL = re.compile(r"^\..+\.partial$")
_OLD = re.compile(r"^\.(?P<name>.+)\.(?P<pid>\d+)\.old$")
_TMP = re.compile(rf"^\.{re.escape(SUMMARY_NAME)}\..+\.tmp$")


@dataclasses.dataclass(frozen=True)
class BatchReport:
    """The result of every log, in input order, and where summary.csv went (None: not written)."""

    outdir: Path
    results: tuple[LogResult, ...]
    summary_path: Path | None
    total: int
    """Logs in the batch; more than len(results) if it was interrupted."""

    def count(self, status: str) -> int:
        return sum(r.status == status for r in self.results)

    @property
    def failed(self) -> int:
        return self.count(FAILED)

    @property
    def ok(self) -> int:
        return self.count(OK)

    @property
    def skipped(self) -> int:
        return self.count(SKIPPED)


class BatchInterruptedError(Exception):
    """SIGINT or SIGTERM stopped the batch; ``report`` holds what finished."""

    def __init__(self, signum: int, report: BatchReport) -> None:
        super().__init__(f"interrupted by {signal.Signals(signum).name}")
        self.signum = signum
        self.report = report


class _Terminated(BaseException):
    """SIGTERM, raised in the main thread like KeyboardInterrupt is for SIGINT."""


def _on_sigterm(signum: int, frame: FrameType | None) -> None:  # noqa: ARG001
    raise _Terminated


@contextlib.contextmanager
def _sigterm_raises() -> Iterator[None]:
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGTERM, _on_sigterm)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


@contextlib.contextmanager
def _locked(outdir: Path) -> Iterator[None]:
    lock = outdir / LOCK_NAME
    me = f"{os.getpid()} {socket.gethostname()}\n"
    for _ in range(2):
        try:
            fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        except FileExistsError:
            try:
                pid_text, _, host = lock.read_text(encoding="utf-8").strip().partition(" ")
                pid = int(pid_text)
            except (OSError, ValueError):
                pid, host = -1, socket.gethostname()  # half-written: its writer died at once
            if host == socket.gethostname() and (pid <= 0 or not pid_alive(pid)):
                lock.unlink(missing_ok=True)
                continue
            raise OutputError(
                f"{outdir}: another impercept analyze (pid {pid} on {host}) is writing here; "
                f"wait for it to end, or remove {lock} if it is gone"
            ) from None
        except OSError as exc:
            raise OutputError(f"{outdir}: cannot write results here: {exc.strerror}") from None
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(me)
        break
    try:
        yield
    finally:
        lock.unlink(missing_ok=True)


def sweep_stale(outdir: Path, before_ns: int | None = None) -> list[Path]:
    """Remove what interrupted writers left in OUTDIR: ``.NAME.XXXX.partial`` folders (older than
    ``before_ns`` if given), temporary summary files, and ``.NAME.PID.old`` folders of dead
    processes (moved back to NAME if NAME is missing: the rename in between was cut). Returns
    what was removed. Only call it while holding OUTDIR's lock."""
    removed: list[Path] = []
    try:
        entries = list(outdir.iterdir())
    except OSError:
        return removed
    for entry in entries:
        name = entry.name
        try:
            if _PARTIAL.match(name) and entry.is_dir():
                if before_ns is None or entry.stat().st_mtime_ns < before_ns:
                    shutil.rmtree(entry, ignore_errors=True)
                    removed.append(entry)
            elif _TMP.match(name) and entry.is_file():
                entry.unlink(missing_ok=True)
                removed.append(entry)
            elif (m := _OLD.match(name)) and entry.is_dir() and not pid_alive(int(m["pid"])):
                final = outdir / m["name"]
                if final.exists():
                    shutil.rmtree(entry, ignore_errors=True)
                    removed.append(entry)
                else:
                    entry.replace(final)
        except OSError:
            continue
    return removed


def _outside(outdir: Path, name: str) -> str | None:
    """Why OUTDIR/name is not a folder directly inside OUTDIR (a link elsewhere), or None."""
    target = safe_resolve(outdir / name)
    if target.parent != safe_resolve(outdir) or target.name != name:
        return f"{outdir / name}: not written, it would land outside {outdir} (at {target})"
    return None


def _choose_executor(jobs: int, n_logs: int, scheduler: Any) -> Executor:
    if scheduler is not None:
        return DaskExecutor(scheduler)
    if jobs <= 1 or n_logs <= 1:
        return InlineExecutor()
    return ProcessExecutor(min(jobs, n_logs))


def run_batch(
    inputs: Sequence[str | Path],
    outdir: Path | str,
    *,
    params: Params | None = None,
    config: Mapping[str, Any] | None = None,
    write_options: Mapping[str, Any] | None = None,
    jobs: int = 1,
    force: bool = False,
    scheduler: Any = None,
    executor: Executor | None = None,
    summary: bool | None = None,
    on_start: Callable[[int], None] | None = None,
    on_result: Callable[[LogResult], None] | None = None,
    progress: Progress | None = None,
) -> BatchReport:
    """Analyse every log the inputs name (files, ROS 2 bag folders, folders of logs, globs) into
    OUTDIR/<name>/, skipping those whose results are up to date (unless ``force``).

    ``write_options``: keyword options of write_results (figure, mcap, ...), forwarded as they
    are. ``jobs``: worker processes (1: in this process); ``scheduler``: a Dask scheduler
    address or cluster object instead; ``executor``: any Executor instead of both (it is shut
    down at the end). ``summary``: write OUTDIR/summary.csv (default: unless the inputs name
    exactly one log). ``on_start(total)`` once the logs are known, ``on_result(result)`` as each
    log finishes, ``progress(done, total)`` in samples when a single log runs in this process.
    OutputError if OUTDIR cannot be used; BatchInterruptedError on SIGINT/SIGTERM.
    """
    outdir = Path(outdir)
    found = discover_logs(inputs, exclude=[outdir])
    paths = [log.path for log in found.logs]
    names = apart_from_existing(outdir, paths, assign_names(paths))  # never another input's folder
    logs = [
        dataclasses.replace(log, error=log.error or _outside(outdir, name))
        for log, name in zip(found.logs, names, strict=True)
    ]
    created = not outdir.exists()
    try:
        outdir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"{outdir}: cannot create the results folder: {exc.strerror}") from None
    started_ns = time.time_ns()
    try:
        with _locked(outdir):
            sweep_stale(outdir, before_ns=started_ns)
            ex = executor or _choose_executor(jobs, len(logs), scheduler)
            local = ex.shares_cwd
            cfg = dict(config or {})
            if not local and cfg.get("kinematics"):
                cfg["kinematics"] = str(Path(cfg["kinematics"]).resolve())
            job_list = [
                LogJob(
                    source=str(log.path),
                    path=str(log.path if local else safe_resolve(log.path)),
                    outdir=str(outdir if local else outdir.resolve()),
                    name=name,
                    params=(params or Params()).as_dict(),
                    config=cfg,
                    write=dict(write_options or {"figure": True, "mcap": False}),
                    force=force,
                    error=log.error,
                )
                for log, name in zip(logs, names, strict=True)
            ]
            batch = _Batch(outdir, job_list, (not found.single) if summary is None else summary, started_ns)
            if on_start is not None:
                on_start(len(job_list))
            return batch.run(ex, on_result, progress)
    finally:
        if created:
            with contextlib.suppress(OSError):
                outdir.rmdir()  # only if nothing was written


@dataclasses.dataclass
class _Batch:
    outdir: Path
    jobs: list[LogJob]
    write_summary_csv: bool
    started_ns: int
    results: dict[int, LogResult] = dataclasses.field(default_factory=dict)

    def recover_finished(self, started_ns: int) -> None:
        """After an interruption: the logs whose folder a worker completed (or that were up to
        date already) but whose result did not reach us yet, read back from their folders."""
        for i, job in enumerate(self.jobs):
            if i in self.results or job.error is not None:
                continue
            folder = Path(job.outdir) / job.name
            try:
                if not Path(job.path).exists() or not is_up_to_date(folder, provenance(job), job.write):
                    continue
                fresh = (folder / "report.json").stat().st_mtime_ns >= started_ns
                rows = read_segment_rows(folder)
            except (OSError, ValueError):
                continue
            self.results[i] = LogResult(
                job.name, job.source, OK if fresh else SKIPPED, folder=str(folder), segments=rows,
                warnings=read_warnings(folder),
            )  # fmt: skip

    def _written_now(self, res: LogResult) -> bool:
        """Whether the folder of a result was written by this run (after ``started_ns``)."""
        try:
            return res.folder is not None and (
                (Path(res.folder) / "report.json").stat().st_mtime_ns >= self.started_ns
            )
        except OSError:
            return False

    def report(self) -> BatchReport:
        done = tuple(self.results[i] for i in sorted(self.results))
        path = self.outdir / SUMMARY_NAME if self.write_summary_csv else None
        if path is not None:
            write_summary(path, done)
            write_overview(self.outdir)  # index.html beside summary.csv (report/overview.py)
        return BatchReport(self.outdir, done, path, len(self.jobs))

    def collect(
        self, ex: Executor, on_result: Callable[[LogResult], None] | None, progress: Progress | None
    ) -> None:
        index: dict[Any, int] = {}
        inline = isinstance(ex, InlineExecutor) and len(self.jobs) == 1
        for i, job in enumerate(self.jobs):
            # one log in this process: a long one's figure may use the second core (pipeline.py)
            index[ex.submit(analyze_one, *((job, progress, FIGURE_BESIDE_FROM) if inline else (job,)))] = i
        for fut in ex.completed():
            job = self.jobs[index[fut]]
            try:
                res: LogResult = fut.result()
            except ImperceptError as exc:  # a worker stopped by SIGTERM before the job began
                res = LogResult(job.name, job.source, FAILED, error=f"{job.source}: {exc}")
            except Exception as exc:  # a worker that died, a lost connection to the cluster
                res = LogResult(job.name, job.source, FAILED, error=internal_error(job.source, exc))
            if res.status == SKIPPED and self._written_now(res):
                # run again after a worker crash (executor.py) that had finished its folder
                res = dataclasses.replace(res, status=OK)
            self.results[index[fut]] = res
            if on_result is not None:
                on_result(res)

    def run(
        self, ex: Executor, on_result: Callable[[LogResult], None] | None, progress: Progress | None
    ) -> BatchReport:
        with _sigterm_raises():
            try:
                self.collect(ex, on_result, progress)
            except (KeyboardInterrupt, _Terminated) as exc:
                signum = signal.SIGINT if isinstance(exc, KeyboardInterrupt) else signal.SIGTERM
                ex.shutdown(cancel=True)
                sweep_stale(self.outdir)  # the workers are gone: what they were writing is partial
                self.recover_finished(self.started_ns)
                raise BatchInterruptedError(signum, self.report()) from None
            except BaseException:
                ex.shutdown(cancel=True)
                sweep_stale(self.outdir)
                raise
            ex.shutdown()
            sweep_stale(self.outdir)  # what a worker that died outright was writing
        return self.report()
