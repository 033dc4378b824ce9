"""Where the per-log jobs run: one small interface, three implementations.

- InlineExecutor: in this process, one at a time, when asked for results (``--jobs 1``);
- ProcessExecutor: a ``concurrent.futures.ProcessPoolExecutor`` of N workers (``--jobs N``),
  started by forkserver where there is one (else spawn): never fork, since the parent may hold
  threads (a Dask client, a progress bar) and numba's runtime is not fork-safe. Each worker pays
  its start once (importing impercept and loading numba's cached kernel, about 1-2 s), not per log;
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
import multiprocessing
import os
import signal
import threading
import time
from collections.abc import Callable, Iterator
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


def _worker_init(batch_pid: int) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, _on_sigterm)
    threading.Thread(target=_watch_parent, args=(batch_pid,), daemon=True, name="impercept-watch").start()


def default_mp_context() -> multiprocessing.context.BaseContext:
    """forkserver where the platform has it, else spawn (see the module docstring)."""
    method = "forkserver" if "forkserver" in multiprocessing.get_all_start_methods() else "spawn"
    return multiprocessing.get_context(method)


class ProcessExecutor:
    """``jobs`` worker processes of a ProcessPoolExecutor with an explicit start method."""

    shares_cwd = True

    def __init__(self, jobs: int, mp_context: multiprocessing.context.BaseContext | None = None) -> None:
        self._pool = concurrent.futures.ProcessPoolExecutor(
            max_workers=jobs,
            mp_context=mp_context or default_mp_context(),
            initializer=_worker_init,
            initargs=(os.getpid(),),
        )
        self._futures: list[concurrent.futures.Future[Any]] = []

    def submit(self, fn: Callable[..., Any], *args: Any) -> concurrent.futures.Future[Any]:
        fut = self._pool.submit(_run_job, fn, *args)
        self._futures.append(fut)
        return fut

    def completed(self) -> Iterator[concurrent.futures.Future[Any]]:
        yield from concurrent.futures.as_completed(self._futures)

    def shutdown(self, *, cancel: bool = False) -> None:
        if not cancel:
            self._pool.shutdown(wait=True)
            return
        # The pool's own handles (Python 3.14 has terminate_workers()). Cancel what waits, stop
        # the jobs under way (SIGTERM: see _on_sigterm), let the pool end as usual; killing a
        # worker instead would break the pool and race its queue threads.
        procs = list((getattr(self._pool, "_processes", None) or {}).values())
        self._pool.shutdown(wait=False, cancel_futures=True)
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
        self._pool.shutdown(wait=True)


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
