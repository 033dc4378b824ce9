"""impedance.png drawn by a second process while the analysis goes on (a long log, one at a time).

The figure's cost is matplotlib's artists and the Agg draw, not the numbers: about a second and
a half on an hour-long log, all of it holding the GIL. Drawn by a process of its own it runs on
the second core while this one refines the segments, groups the phases and writes the reports:

- ``FigureBeside(path)`` starts the process (a fresh interpreter, ``python -c``: nothing of
  this process's threads or locks is inherited, and the script that runs the analysis is not
  imported again, as multiprocessing's spawn would); it imports matplotlib while the
  estimation runs;
- ``curves(data)`` hands it the samples once they are estimated: it draws the panels and their
  curves (figure.draw_curves) while the segments are refined;
- ``finish(data)`` hands it the detections and segments: it adds them (Curves.finish) and
  writes the PNG (figure.save_figure), whole or not at all;
- ``wait()`` returns once the PNG is written, or raises its error (an OutputError as
  save_figure raises it) in this process, so that the results folder is not renamed into place.

The figure is the one draw_figure draws in this process, artist for artist in the same order:
the same bytes. Leaving the ``with`` block early (an error, Ctrl-C) stops the process. It runs
in a session of its own (the terminal's Ctrl-C reaches this process only, which stops it), and
it ends by itself when this process dies (its pipe closes).
"""

from __future__ import annotations

import dataclasses
import os
import queue
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from multiprocessing.connection import Connection
from pathlib import Path
from typing import Any

import numpy as np

from impercept.errors import OutputError
from impercept.report.figure import DEFAULT_ELEMENTS, FigureData, draw_curves, save_figure

__all__ = ["FigureBeside"]

_DONE = object()
"""The sender thread's last item."""
STOP_WAIT_S = 5.0
"""How long ``__exit__`` waits for a stopped process before killing it."""
_PACKAGE_ROOT = str(Path(__file__).resolve().parents[2])
"""The folder holding this impercept package: put on the process's path if it is not there (a
caller that found impercept by changing sys.path), so that it runs this code."""
_START = (
    "import sys; root = sys.argv[1]; "
    "sys.path.insert(0, root) if root not in sys.path else None; "
    "from impercept.report.figure_beside import _serve; _serve(sys.argv[2:])"
)
"""What the process runs (``python -c``): no script of the caller's is run again."""

Times = dict[str, tuple[float, float, float]]
"""Stage -> (CPU s, time.monotonic() at its start, at its end)."""


def _draw(recv: Callable[[], Any], send: Callable[[Any], None], path: Path) -> None:
    """The process's body: curves, then marks and the PNG; sends back (error or None, times)."""
    times: Times = {}

    def stage(name: str, c0: float, w0: float) -> None:
        times[name] = (time.process_time() - c0, w0, time.monotonic())

    try:
        c0, w0 = time.process_time(), time.monotonic()
        import matplotlib.backends.backend_agg  # noqa: PLC0415 - loaded before the data comes
        import matplotlib.figure  # noqa: F401, PLC0415

        stage("figure imports", c0, w0)
        first = recv()
        c0, w0 = time.process_time(), time.monotonic()
        curves = draw_curves(first)
        stage("figure curves", c0, w0)
        marks = recv()
        c0, w0 = time.process_time(), time.monotonic()
        fig = curves.finish(marks)
        stage("figure marks", c0, w0)
        c0, w0 = time.process_time(), time.monotonic()
        save_figure(fig, path)
        stage("png", c0, w0)
        send((None, times))
    except EOFError:  # the analysing process left early or died: nothing is wanted
        return
    except BaseException as exc:  # handed to the analysing process by wait()
        try:
            send((exc, times))
        except Exception:  # an exception that does not pickle: its text
            send((RuntimeError(f"{type(exc).__name__}: {exc}"), times))


class FigureBeside:
    """The figure of one log drawn and written to ``path`` by a second process (module doc)."""

    def __init__(self, path: Path) -> None:
        self._path = Path(path)
        child_reads, parent_writes = os.pipe()  # (read end, write end)
        parent_reads, child_writes = os.pipe()
        try:
            fds = [str(child_reads), str(child_writes)]
            self._proc = subprocess.Popen(
                [sys.executable, "-c", _START, _PACKAGE_ROOT, *fds, str(self._path)],
                pass_fds=(child_reads, child_writes), stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                stderr=subprocess.PIPE, start_new_session=True,
            )  # fmt: skip
        except (OSError, ValueError):  # no process to be had (limits; no pass_fds off POSIX)
            for fd in (child_reads, parent_writes, parent_reads, child_writes):
                os.close(fd)
            raise
        os.close(child_reads)
        os.close(child_writes)
        self._send_conn = Connection(parent_writes, readable=False)
        self._recv_conn = Connection(parent_reads, writable=False)
        # sent by a thread: a pipe holds 64 KiB, the samples several MB, and the process may
        # still be starting when they are ready; the analysis goes on meanwhile
        self._outbox: queue.SimpleQueue[Any] = queue.SimpleQueue()
        self._sender = threading.Thread(target=self._send_all, name="impercept-figure-send", daemon=True)
        self._sender.start()
        self.times: Times = {}
        """The process's stages once ``wait`` returned (Times)."""

    @classmethod
    def start(cls, path: Path) -> FigureBeside | None:
        """A FigureBeside, or None where no process can be started (the figure is then drawn
        in the analysing process, as for a short log)."""
        try:
            return cls(path)
        except (OSError, ValueError):
            return None

    def __enter__(self) -> FigureBeside:
        return self

    def curves(self, data: FigureData) -> None:
        """Hand over the samples (``data``'s detections and segments are not looked at); only
        the elements drawn (DEFAULT_ELEMENTS) are sent."""
        self._outbox.put(dataclasses.replace(data, elements={k: data.elements[k] for k in DEFAULT_ELEMENTS}))

    def finish(self, data: FigureData) -> None:
        """Hand over the detections and segments (``data``'s samples are not looked at, nor sent)."""
        none = np.empty(0)
        self._outbox.put(dataclasses.replace(data, time_s=none, p_r_m=none, f_N=none, e=none, elements={}))

    def _send_all(self) -> None:
        while (obj := self._outbox.get()) is not _DONE:
            try:
                self._send_conn.send(obj)
            except OSError:  # the process is gone: wait() says why
                return

    def wait(self) -> None:
        """Return once the PNG is written; raise the process's error if it had one."""
        try:
            error, self.times = self._recv_conn.recv()
        except (EOFError, OSError):
            err = self._proc.stderr.read() if self._proc.stderr is not None else b""
            self._proc.wait()
            last = err.decode(errors="replace").strip().splitlines()[-1:] or ["no message"]
            raise OutputError(
                f"{self._path}: the process drawing the figure ended before writing it "
                f"(exit code {self._proc.returncode}: {last[0]})"
            ) from None
        if error is not None:
            raise error

    def __exit__(self, *exc: object) -> None:
        if self._proc.poll() is None and not self.times:  # left early: the PNG is not wanted
            self._proc.terminate()
        try:
            self._proc.wait(timeout=STOP_WAIT_S)
        except subprocess.TimeoutExpired:
            self._proc.kill()
            self._proc.wait()
        self._outbox.put(_DONE)
        self._sender.join()  # returns: the process is gone, so a send in progress fails
        for closing in (self._send_conn, self._recv_conn, self._proc.stderr):
            if closing is not None:
                closing.close()


def _serve(argv: list[str]) -> None:
    """The process's start (_START) with ``IN_FD OUT_FD PATH``: what FigureBeside starts."""
    inbox, outbox = Connection(int(argv[0]), writable=False), Connection(int(argv[1]), readable=False)
    _draw(inbox.recv, outbox.send, Path(argv[2]))
    outbox.close()
    os._exit(0)  # the answer is sent: no teardown of matplotlib for the waiting process to wait for
