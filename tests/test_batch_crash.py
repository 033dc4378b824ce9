"""A worker process that dies outright (segfault, os._exit, SIGKILL) fails its own log alone;
the pool carries on and every other log is analysed. The crash is real: the test-only hook
IMPERCEPT_TEST_CRASH (impercept/batch/task.py) makes the worker that starts the named log die."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from test_batch import CLI, ENV, FILES, assert_summary_matches_folders, hidden, result_folders, short

from impercept.batch.executor import ProcessExecutor, WorkerCrashedError
from impercept.batch.task import CRASH_ENV
from impercept.simulate.weighing_machine import simulate_weighing_machine


@pytest.fixture(scope="module")
def logs(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("crash-in")
    sim = simulate_weighing_machine(1)
    for k in range(5):
        short(sim, 2500 + 50 * k).write(folder / f"log{k}.csv")
    return folder


@pytest.mark.parametrize(
    ("how", "words"),
    [("segv", "killed by SIGSEGV"), ("kill", "killed by SIGKILL"), ("exit", "exited with status 3")],
)
def test_a_crashing_worker_fails_its_log_alone(logs: Path, tmp_path: Path, how: str, words: str) -> None:
    out = tmp_path / "out"
    run = subprocess.run(
        [*CLI, "analyze", str(logs), "-o", str(out), "--jobs", "2", "--no-figure"],
        env={**ENV, CRASH_ENV: f"log2:{how}"}, capture_output=True, text=True, check=False, timeout=300,
    )  # fmt: skip
    assert run.returncode == 1, run.stderr
    assert "Traceback" not in run.stderr and "internal error" not in run.stderr, run.stderr
    assert [p.name for p in result_folders(out)] == ["log0", "log1", "log3", "log4"]
    for folder in result_folders(out):
        assert {p.name for p in folder.iterdir()} == FILES
    rows = assert_summary_matches_folders(out)
    bad = [r for r in rows if r["log"] == "log2"]
    assert len(bad) == 1 and bad[0]["status"] == "failed", rows
    assert words in bad[0]["error"] and "worker process" in bad[0]["error"], bad[0]["error"]
    assert str(logs / "log2.csv") in bad[0]["error"]
    assert {r["status"] for r in rows if r["log"] != "log2"} == {"ok"}
    assert hidden(out) == []


def test_process_executor_fails_only_the_job_that_kills_its_worker() -> None:
    """The executor alone, on plain functions: os._exit(3) in a job ends its worker each time it
    runs; the jobs queued behind it and beside it still give their results."""
    ex = ProcessExecutor(2)
    try:
        futures = {ex.submit(abs, -k): k for k in range(4)}
        crash = ex.submit(os._exit, 3)
        futures.update({ex.submit(abs, -k): k for k in range(4, 8)})
        done = list(ex.completed())
    finally:
        ex.shutdown()
    assert len(done) == 9 and set(done) == {*futures, crash}
    for fut, k in futures.items():
        assert fut.result() == k
    # the status itself, or the forkserver's word that it could not read it (executor._STATUS_LOST)
    lost = r"ended abruptly \(its exit status could not be read\)"
    said = rf"(exited with status 3|{lost}), also when run again alone"
    with pytest.raises(WorkerCrashedError, match=said):
        crash.result()


_UNRAISABLE = """
import sys
from impercept.batch import executor
sys.unraisablehook = executor._stop_where_unraisable  # as _worker_init sets it
class Job:
    def __del__(self):  # an exception Python cannot pass on, like one raised in a C callback
        raise {exc}
Job()
print("went on")
"""


@pytest.mark.parametrize(
    ("exc", "status", "went_on"),
    [('executor.JobStoppedError("stopped by SIGTERM")', 128 + 15, False), ('ValueError("other")', 0, True)],
)
def test_a_stop_python_cannot_raise_ends_the_worker_quietly(exc: str, status: int, went_on: bool) -> None:
    """SIGTERM reaching a worker inside numba's compiler (a ctypes callback) printed "Exception
    ignored ... Traceback" into the batch's stderr and the job went on; now the worker ends as
    the signal meant, without a word. Other unraisable exceptions keep Python's own report."""
    run = subprocess.run(
        [sys.executable, "-c", _UNRAISABLE.format(exc=exc)], env=ENV, capture_output=True, text=True,
        check=False, timeout=60,
    )  # fmt: skip
    assert run.returncode == status, run.stderr
    assert ("went on" in run.stdout) == went_on
    assert ("Exception ignored" in run.stderr) == went_on, run.stderr
