"""The job of one log, run in a worker: up to date? else read -> estimate -> segment -> write.

``analyze_one`` is a top-level function of picklable arguments returning a small record, so
that it runs the same in-process, in a process pool and on a Dask worker (which writes the
result folder itself: the output root must be on a filesystem the workers share).
"""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import math
import os
import signal
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from impercept.batch.executor import JobStoppedError
from impercept.errors import ImperceptError
from impercept.notes import Note, warnings_of
from impercept.params import Params
from impercept.pipeline import Progress, analyze_to_folder
from impercept.read.entry import check_entry, safe_resolve
from impercept.version import __version__

__all__ = [
    "LogJob",
    "LogResult",
    "analyze_one",
    "is_up_to_date",
    "provenance",
    "read_segment_rows",
    "read_warnings",
]

OK, FAILED, SKIPPED = "ok", "failed", "skipped"


@dataclasses.dataclass(frozen=True)
class LogJob:
    """Everything a worker needs for one log; plain data only (it crosses process boundaries)."""

    source: str
    """The log's path as given: its name in messages and in summary.csv."""
    path: str
    """The path the worker opens (absolute when workers may not share our working folder)."""
    outdir: str
    name: str
    """Result folder name inside ``outdir`` (impercept.batch.names)."""
    params: dict[str, Any]
    config: dict[str, Any]
    write: dict[str, Any]
    """Keyword options of write_results (figure, mcap, ...), forwarded as they are."""
    force: bool = False
    error: str | None = None
    """Set when the argument named nothing to analyse: the job only reports it."""


@dataclasses.dataclass(frozen=True)
class LogResult:
    """What came of one log: its status, the one-line reason of a failure, its segments."""

    name: str
    source: str
    status: str
    """ok, failed or skipped (up to date)."""
    error: str = ""
    folder: str | None = None
    segments: tuple[dict[str, str], ...] = ()
    """The rows of its segments.csv, by column."""
    warnings: tuple[Note, ...] = ()
    """The log's warnings (impercept.notes), read back from report.json when skipped."""
    n_samples: int | None = None
    period_s: float | None = None
    n_detections: int | None = None
    replaced: bool = False
    """An older result folder of this log was there and was replaced (not up to date)."""


def _jsonable(value: Any) -> Any:
    """Plain JSON data of a config value (TOML dates as text, inf as "inf")."""
    if isinstance(value, Mapping):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return repr(value)
    if value is None or isinstance(value, bool | int | float | str):
        return value
    return str(value)


def _stat(path: Path) -> dict[str, Any]:
    """Size and modification time of a file, or of every file of a folder (a ROS 2 bag)."""
    if path.is_dir():
        files = sorted(p for p in path.rglob("*") if p.is_file())
        stats = [(p.relative_to(path).as_posix(), p.stat()) for p in files]
        return {
            "size": sum(s.st_size for _, s in stats),
            "mtime_ns": max((s.st_mtime_ns for _, s in stats), default=path.stat().st_mtime_ns),
            "files": [[rel, s.st_size, s.st_mtime_ns] for rel, s in stats],
        }
    st = path.stat()
    return {"size": st.st_size, "mtime_ns": st.st_mtime_ns}


def provenance(job: LogJob) -> dict[str, Any]:
    """What produced a result folder, as report.json keeps it under "provenance": the input
    (absolute path, size, mtime_ns), the parameters, config and write options, the version."""
    source = safe_resolve(Path(job.path))
    doc: dict[str, Any] = {"input": str(source), **_stat(source)}
    kinematics = job.config.get("kinematics")
    if kinematics and Path(kinematics).is_file():
        doc["kinematics"] = {"path": str(Path(kinematics).resolve()), **_stat(Path(kinematics))}
    doc |= {
        "params": _jsonable(job.params),
        "config": _jsonable(job.config),
        "write": _jsonable(job.write),
        "impercept_version": __version__,
    }
    # as it reads back from report.json
    parsed: dict[str, Any] = json.loads(json.dumps(doc))
    return parsed


def _expected_files(write: Mapping[str, Any]) -> list[str]:
    files = ["estimates.csv", "segments.csv", "report.json"]
    if write.get("figure", True):
        files.append("impedance.png")
    if write.get("mcap", False):
        files.append("results.mcap")
    if write.get("parquet", False):
        files.append("estimates.parquet")
    return files


def is_up_to_date(folder: Path, prov: Mapping[str, Any], write: Mapping[str, Any]) -> bool:
    """The folder holds every file this run would write, and its report.json parses and has
    exactly the provenance this run would write."""
    if not all((folder / f).is_file() for f in _expected_files(write)):
        return False
    try:
        report = json.loads((folder / "report.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return False
    return isinstance(report, dict) and report.get("provenance") == prov


def read_segment_rows(folder: Path) -> tuple[dict[str, str], ...]:
    """The rows of folder/segments.csv, by column."""
    text = (folder / "segments.csv").read_text(encoding="utf-8")
    return tuple(dict(row) for row in csv.DictReader(io.StringIO(text)))


def read_warnings(folder: Path) -> tuple[Note, ...]:
    """The warnings folder/report.json keeps (none if it cannot be read)."""
    try:
        doc = json.loads((folder / "report.json").read_text(encoding="utf-8"))
        return tuple(Note.of(w) for w in doc.get("warnings", []))
    except (OSError, ValueError, AttributeError, KeyError, TypeError):
        return ()


def _one_line(text: str) -> str:
    return " ".join(text.split())


CRASH_ENV = "IMPERCEPT_TEST_CRASH"
"""Test-only (tests/test_batch_crash.py): ``IMPERCEPT_TEST_CRASH="NAME:HOW"`` makes the process that
starts analysing the log named NAME die at once, HOW = ``exit`` (os._exit(3)), ``segv`` (SIGSEGV)
or ``kill`` (SIGKILL, as the out-of-memory killer does). Never set it otherwise."""


def _test_crash(name: str) -> None:
    """The hook of CRASH_ENV (test-only): a real crash of the worker process, no exception."""
    want, _, how = os.environ.get(CRASH_ENV, "").partition(":")
    if want != name:
        return
    if how == "exit":
        os._exit(3)
    os.kill(os.getpid(), signal.SIGSEGV if how == "segv" else signal.SIGKILL)


def analyze_one(
    job: LogJob, progress: Progress | None = None, figure_beside_from: int | None = None
) -> LogResult:
    """Analyse one log into OUTDIR/NAME/ (or find it up to date); never raises for a bad log:
    an ImperceptError becomes its message, anything else "internal error (...)".
    ``figure_beside_from``: analyze_to_folder's (a second process for a long log's figure; only
    when this log is the only one running)."""
    name, source = job.name, job.source
    if job.error is not None:
        return LogResult(name, source, status=FAILED, error=job.error)
    folder = Path(job.outdir) / job.name
    try:
        check_entry(Path(job.path))  # a link loop, a pipe, an empty file...: its reason, at once
        prov = provenance(job) if Path(job.path).exists() else None
        if prov is not None and not job.force and is_up_to_date(folder, prov, job.write):
            rows = read_segment_rows(folder)
            notes = read_warnings(folder)
            return LogResult(name, source, status=SKIPPED, folder=str(folder), segments=rows, warnings=notes)
        params = Params.from_mapping(job.params)
        existed = folder.exists()
        _test_crash(job.name)
        analysis, folder = analyze_to_folder(
            job.path, Path(job.outdir), params, job.config, name=job.name, provenance=prov, progress=progress,
            figure_beside_from=figure_beside_from, **job.write,
        )  # fmt: skip
        res = analysis.result
        return LogResult(
            name,
            source,
            status=OK,
            folder=str(folder),
            segments=read_segment_rows(folder),
            warnings=warnings_of(analysis.recording.details),
            n_samples=res.n_samples,
            period_s=res.period_s,
            n_detections=len(res.detections),
            replaced=existed,
        )
    except JobStoppedError as exc:
        return LogResult(name, source, status=FAILED, error=f"{source}: {exc}")
    except ImperceptError as exc:
        return LogResult(name, source, status=FAILED, error=_one_line(str(exc)))
    except Exception as exc:  # one bad log must not stop the others
        return LogResult(name, source, status=FAILED, error=internal_error(job.source, exc))


def internal_error(source: str, exc: BaseException) -> str:
    """The one line for an error impercept did not raise on purpose."""
    return _one_line(f"{source}: internal error ({type(exc).__name__}: {exc}); please report it")
