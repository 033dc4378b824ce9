"""Batch analysis of many logs: discover them, name their result folders, run one job per log
in worker processes (or on a Dask cluster), skip what is up to date, gather summary.csv.

From a notebook::

    from impercept.batch import run_batch
    report = run_batch(["logs/"], "results", jobs=2)
    report.failed, report.summary_path
"""

from __future__ import annotations

from impercept.batch.discover import LogInput, discover_logs
from impercept.batch.executor import DaskExecutor, Executor, InlineExecutor, ProcessExecutor
from impercept.batch.names import assign_names, safe_name
from impercept.batch.run import BatchInterruptedError, BatchReport, run_batch
from impercept.batch.task import LogJob, LogResult, analyze_one

__all__ = [
    "BatchInterruptedError",
    "BatchReport",
    "DaskExecutor",
    "Executor",
    "InlineExecutor",
    "LogInput",
    "LogJob",
    "LogResult",
    "ProcessExecutor",
    "analyze_one",
    "assign_names",
    "discover_logs",
    "run_batch",
    "safe_name",
]
