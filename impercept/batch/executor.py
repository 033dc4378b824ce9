"""Where the per-log jobs run: one small interface, three implementations.

- InlineExecutor: in this process, one at a time, when asked for results (``--jobs 1``);
- ProcessExecutor: a ``concurrent.futures.ProcessPoolExecutor`` of N workers (``--jobs N``),
  started by forkserver where there is one (else spawn): never fork, since the parent may hold
  threads (a Dask client, a progress bar) and numba's runtime is not fork-safe. Each worker pays
  its start once (importing impercept and loading numba's cached kernel, about 1-2 s), not per log.
  A worker that dies outright fails its own job alone (WorkerCrashedError) and the pool carries on;
- DaskExecutor: a ``dask.distributed.Client`` on a scheduler address (``--scheduler``) or on a
  cluster object such as ``LocalCluster``; its workers must see the same filesystem. Dask is the
  optional extra ``pip install 'impercept[cluster]'``.

Workers ignore SIGINT (Ctrl-C reaches the whole process group; the parent decides). On SIGTERM
a worker stops its job with JobStoppedError (so the result folder being written is removed on the way
out), refuses the jobs already queued to it, and exits when the pool ends; a worker whose batch
process was killed outright exits within 0.5 s.
"""

from __future__ import annotations

import concurrent.futures
import concurrent.futures.process
import dataclasses
import multiprocessing
import os
import queue
import shutil
import signal
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from types import FrameType
from typing import Any, Protocol, TypeVar

from impercept.errors import ImperceptError, ParameterError

__all__ = [
    "DaskExecutor",
    "Executor",
    "FutureLike",
    "InlineExecutor",
    "JobStoppedError",
    "ProcessExecutor",
    "WorkerCrashedError",
    "pid_alive",
]

R_co = TypeVar("R_co", covariant=True)


class FutureLike(Protocol[R_co]):
    def result(self) -> R_co: ...

    def cancel(self) -> bool: ...


class Executor(Protocol):
    """submit jobs, iterate them as they complete, shut down (``cancel``: stop what still runs)."""

    shares_cwd: bool
    """Workers run in our working folder (relative paths mean the same to them)."""

    def submit(self, fn: Callable[..., Any], *args: Any) -> FutureLike[Any]: ...

    def completed(self) -> Iterator[FutureLike[Any]]:
        """Every submitted future, each once, as it completes."""
        ...

    def shutdown(self, *, cancel: bool = False) -> None: ...


class InlineExecutor:
    """Runs each job in this process when ``completed`` reaches it; nothing runs ahead."""

    shares_cwd = True

    def __init__(self) -> None:
        self._queue: list[tuple[concurrent.futures.Future[Any], Callable[..., Any], tuple[Any, ...]]] = []

    def submit(self, fn: Callable[..., Any], *args: Any) -> concurrent.futures.Future[Any]:
        fut: concurrent.futures.Future[Any] = concurrent.futures.Future()
        self._queue.append((fut, fn, args))
        return fut

    def completed(self) -> Iterator[concurrent.futures.Future[Any]]:
        while self._queue:
            fut, fn, args = self._queue.pop(0)
            if not fut.set_running_or_notify_cancel():
                continue
            try:
                fut.set_result(fn(*args))
            except Exception as exc:  # KeyboardInterrupt and SystemExit go on up
                fut.set_exception(exc)
            yield fut

    def shutdown(self, *, cancel: bool = False) -> None:  # noqa: ARG002 - nothing runs ahead
        for fut, _, _ in self._queue:
            fut.cancel()
        self._queue.clear()


class JobStoppedError(ImperceptError):
    """SIGTERM reached a worker: its job stops (the result folder being written is removed)."""


_worker_state = {"busy": False, "stopping": False}


def _on_sigterm(signum: int, frame: FrameType | None) -> None:  # noqa: ARG001
    """In a worker: stop the job under way and refuse those already queued; an idle worker
    goes on to the pool's end-of-work sentinel and exits cleanly, so the pool never breaks."""
    _worker_state["stopping"] = True
    if _worker_state["busy"]:
        raise JobStoppedError("stopped by SIGTERM before its results were written")


def _run_job(fn: Callable[..., Any], *args: Any) -> Any:
    if _worker_state["stopping"]:
        raise JobStoppedError("not started: the batch is stopping")
    _worker_state["busy"] = True
    try:
        return fn(*args)
    finally:
        _worker_state["busy"] = False


def pid_alive(pid: int) -> bool:
    """Whether a process of this id exists (on this host)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _watch_parent(pid: int) -> None:
    while pid_alive(pid):
        time.sleep(0.5)
    os._exit(70)  # the batch was killed outright: stop too (its next run sweeps what we leave)


def _stop_where_unraisable(args: Any) -> None:
    """sys.unraisablehook in a worker: a JobStoppedError raised where Python cannot pass it on
    (SIGTERM arriving inside a C callback, such as numba compiling) ends the worker at once, as
    the signal would have, instead of printing "Exception ignored" and a traceback and going on;
    anything else goes to Python's own hook."""
    if isinstance(args.exc_value, JobStoppedError):
        os._exit(128 + signal.SIGTERM)
    sys.__unraisablehook__(args)


def _worker_init(batch_pid: int) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, _on_sigterm)
    sys.unraisablehook = _stop_where_unraisable
    threading.Thread(target=_watch_parent, args=(batch_pid,), daemon=True, name="impercept-watch").start()


def default_mp_context() -> multiprocessing.context.BaseContext:
    """forkserver where the platform has it, else spawn (see the module docstring)."""
    method = "forkserver" if "forkserver" in multiprocessing.get_all_start_methods() else "spawn"
    return multiprocessing.get_context(method)


class WorkerCrashedError(ImperceptError):
    """The worker process running a job died outright (a signal, os._exit, the OOM killer)."""


def _run_tracked(marker: str, fn: Callable[..., Any], *args: Any) -> Any:
    """_run_job, leaving ``marker`` (a file holding this worker's pid) once the job has begun:
    when a pool breaks, it tells the jobs that were under way from those still queued."""
    with open(marker, "w", encoding="ascii") as fh:  # noqa: PTH123 - a plain open on a str path
        fh.write(str(os.getpid()))
    return _run_job(fn, *args)


def _exit_reason(exitcode: int | None) -> str:
    """How a worker process ended, in words."""
    if exitcode is None:
        return "ended abruptly"
    if exitcode < 0:
        try:
            name = signal.Signals(-exitcode).name
        except ValueError:
            name = f"signal {-exitcode}"
        if -exitcode == signal.SIGKILL:
            return f"was killed by {name} (the out-of-memory killer does this)"
        return f"was killed by {name}"
    if exitcode == _STATUS_LOST:
        return "ended abruptly (its exit status could not be read)"
    return f"exited with status {exitcode}"


_STATUS_LOST = 255
"""What multiprocessing's forkserver reports where it could not read a child's exit status
(popen_forkserver: the status pipe closed first), seen under load for a worker that called
os._exit(3); a worker's own exit(255) reads the same."""


@dataclasses.dataclass
class _Entry:
    """One submitted job: the future handed out, what to run, its marker file, whether it runs
    alone (in the one-worker pool) since a pool broke while it was under way."""

    outer: concurrent.futures.Future[Any]
    fn: Callable[..., Any]
    args: tuple[Any, ...]
    marker: Path
    alone: bool = False
    requeued: int = 0
    """Times it went back to a pool that broke before it began."""


MAX_REQUEUE = 3
"""A job whose pools break this many times before it even begins (workers that cannot start)
fails instead of waiting for a pool that never comes up."""


class ProcessExecutor:
    """``jobs`` worker processes of a ProcessPoolExecutor with an explicit start method.

    A worker that dies outright (segfault, os._exit, SIGKILL by the out-of-memory killer) breaks
    a ProcessPoolExecutor: every job it holds fails with BrokenProcessPool. Here the jobs that had
    not begun go to a fresh pool, and those that were under way (the culprit and its innocent
    neighbours) are run again one at a time in a pool of one worker: the one that kills that
    worker too fails alone with WorkerCrashedError saying how the worker ended; the rest succeed.
    """

    shares_cwd = True

    def __init__(self, jobs: int, mp_context: multiprocessing.context.BaseContext | None = None) -> None:
        self._jobs = jobs
        self._ctx = mp_context or default_mp_context()
        self._markers = Path(tempfile.mkdtemp(prefix="impercept-jobs-"))
        self._pools: list[concurrent.futures.ProcessPoolExecutor] = []
        self._pool = self._new_pool(jobs)
        self._alone: concurrent.futures.ProcessPoolExecutor | None = None
        self._running: dict[concurrent.futures.Future[Any], tuple[_Entry, Any]] = {}
        self._done: queue.SimpleQueue[concurrent.futures.Future[Any]] = queue.SimpleQueue()
        self._submitted = 0

    def _new_pool(self, workers: int) -> concurrent.futures.ProcessPoolExecutor:
        pool = concurrent.futures.ProcessPoolExecutor(
            max_workers=workers, mp_context=self._ctx, initializer=_worker_init, initargs=(os.getpid(),)
        )
        self._pools.append(pool)
        return pool

    def submit(self, fn: Callable[..., Any], *args: Any) -> concurrent.futures.Future[Any]:
        outer: concurrent.futures.Future[Any] = concurrent.futures.Future()
        self._start(_Entry(outer, fn, args, self._markers / str(self._submitted)))
        self._submitted += 1
        return outer

    def _start(self, entry: _Entry) -> None:
        if entry.alone:
            if self._alone is None:
                self._alone = self._new_pool(1)
            pool = self._alone
        else:
            pool = self._pool
        inner = pool.submit(_run_tracked, str(entry.marker), entry.fn, *entry.args)
        self._running[inner] = (entry, pool)
        inner.add_done_callback(self._done.put)

    def _broken(self, pool: Any) -> dict[int, int | None]:
        """A pool broke: replace it, stop what is left of its workers; their pid -> exit code."""
        if pool is self._pool:
            self._pool = self._new_pool(self._jobs)
        elif pool is self._alone:
            self._alone = None
        procs = list((getattr(pool, "_processes", None) or {}).values())
        for proc in procs:  # the pool sent them SIGTERM; one may still wait on its dead queue
            proc.join(1.0)
            if proc.is_alive():
                proc.kill()
                proc.join(1.0)
        pool.shutdown(wait=False)
        return {proc.pid: proc.exitcode for proc in procs}

    def completed(self) -> Iterator[concurrent.futures.Future[Any]]:
        exits: dict[int, int | None] = {}
        broken: set[int] = set()
        while self._running:
            try:
                inner = self._done.get(timeout=0.2)  # a timeout, so that signals get through
            except queue.Empty:
                continue
            entry, pool = self._running.pop(inner)
            if entry.outer.cancelled():
                continue
            if inner.cancelled():
                entry.outer.cancel()
                continue
            exc = inner.exception()
            if isinstance(exc, concurrent.futures.process.BrokenProcessPool):
                if id(pool) not in broken:
                    broken.add(id(pool))
                    exits |= self._broken(pool)
                began = entry.marker.exists()
                entry.requeued += 0 if began else 1
                if not (began and entry.alone) and entry.requeued <= MAX_REQUEUE:
                    entry.alone = entry.alone or began
                    entry.marker.unlink(missing_ok=True)
                    self._start(entry)
                    continue
                if began:
                    pid = int(entry.marker.read_text(encoding="ascii") or -1)
                    exc = WorkerCrashedError(
                        f"the worker process analysing it {_exit_reason(exits.get(pid))}, "
                        "also when run again alone; the other logs were analysed"
                    )
                else:
                    how = sorted({_exit_reason(code) for code in exits.values()}) or ["ended abruptly"]
                    exc = WorkerCrashedError(
                        f"not analysed: worker processes died {MAX_REQUEUE + 1} times before it "
                        f"could begin (they {', '.join(how)})"
                    )
            if exc is None:
                entry.outer.set_result(inner.result())
            else:
                entry.outer.set_exception(exc)
            yield entry.outer

    def shutdown(self, *, cancel: bool = False) -> None:
        live = [p for p in (self._pool, self._alone) if p is not None]
        if not cancel:
            for pool in self._pools:
                pool.shutdown(wait=True)
            shutil.rmtree(self._markers, ignore_errors=True)
            return
        for pool in live:
            _stop_pool(pool)
        for pool in self._pools:
            pool.shutdown(wait=True)
        shutil.rmtree(self._markers, ignore_errors=True)


def _stop_pool(pool: concurrent.futures.ProcessPoolExecutor) -> None:
    """Cancel what waits in ``pool``, stop the jobs under way (SIGTERM: see _on_sigterm)."""
    # The pool's own handles (Python 3.14 has terminate_workers()). Let the pool end as usual
    # after SIGTERM; killing a worker at once instead would break the pool and race its queue threads.
    procs = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for proc in procs:
        if proc.is_alive():
            proc.terminate()
    deadline = time.monotonic() + 10.0
    for proc in procs:
        proc.join(max(0.0, deadline - time.monotonic()))
    for proc in procs:
        if proc.is_alive():  # stuck in compiled code that long: no choice left
            proc.kill()
            proc.join(5.0)


class DaskExecutor:
    """Jobs on a Dask cluster: ``DaskExecutor("tcp://host:8786")`` or ``DaskExecutor(cluster)``."""

    def __init__(self, scheduler: Any, *, timeout_s: float = 10.0) -> None:
        try:
            import dask.distributed  # noqa: PLC0415 - the optional extra impercept[cluster]
        except ImportError as exc:
            raise ParameterError(
                f"--scheduler {scheduler}: Dask is not installed ({exc}); "
                "pip install 'impercept[cluster]' to run logs on a Dask cluster"
            ) from None

        self._dd: Any = dask.distributed  # untyped in places
        self.shares_cwd = False  # workers may run anywhere: give them absolute paths
        try:
            self._client: Any = self._dd.Client(scheduler, timeout=f"{timeout_s}s", set_as_default=False)
        except (OSError, TimeoutError) as exc:
            what = f"--scheduler {scheduler}: cannot connect to a Dask scheduler"
            raise ParameterError(f"{what} ({exc})") from None
        self._futures: list[Any] = []

    def submit(self, fn: Callable[..., Any], *args: Any) -> Any:
        fut = self._client.submit(fn, *args, pure=False)
        self._futures.append(fut)
        return fut

    def completed(self) -> Iterator[Any]:
        yield from self._dd.as_completed(self._futures, loop=self._client.loop)

    def shutdown(self, *, cancel: bool = False) -> None:
        if cancel and self._futures:
            self._client.cancel(self._futures)
        self._client.close()
