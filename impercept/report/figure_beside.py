"""impedance.png drawn by a second process while the analysis goes on (a long log, one at a time).

The figure's cost is matplotlib's artists and the Agg draw, not the numbers: about a second and
a half on an hour-long log, all of it holding the GIL. Drawn by a process of its own it runs on
the second core while this one refines the segments, groups the phases and writes the reports:

- ``FigureBeside(path)`` starts the process (``spawn``: nothing of this process's threads or
  locks is inherited); it imports matplotlib while the estimation runs;
- ``curves(data)`` hands it the samples once they are estimated: it draws the panels and their
  curves (figure.draw_curves) while the segments are refined;
- ``finish(data)`` hands it the detections and segments: it adds them (Curves.finish) and
  writes the PNG (figure.save_figure), whole or not at all;
- ``wait()`` returns once the PNG is written, or raises its error (an OutputError as
  save_figure raises it) in this process, so that the results folder is not renamed into place.

The figure is the one draw_figure draws in this process, artist for artist in the same order:
the same bytes. Leaving the ``with`` block early (an error, Ctrl-C) stops the process. The
process ignores SIGINT (the terminal sends it to both): this process stops it.
"""

from __future__ import annotations

import dataclasses
import multiprocessing
import os
import queue
import signal
import threading
import time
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


def _draw(conn: Connection, path: str) -> None:
    """The process's body: curves, then marks and the PNG; sends back (error or None, times)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C: the analysing process stops this one
    times: dict[str, tuple[float, float, float]] = {}  # stage -> (cpu s, wall start, wall end)

    def stage(name: str, c0: float, w0: float) -> None:
        times[name] = (time.process_time() - c0, w0, time.monotonic())

    try:
        c0, w0 = time.process_time(), time.monotonic()
        import matplotlib.backends.backend_agg  # noqa: PLC0415 - loaded before the data comes
        import matplotlib.figure  # noqa: F401, PLC0415

        stage("figure imports", c0, w0)
        first = conn.recv()
        if first is None:
            return
        c0, w0 = time.process_time(), time.monotonic()
        curves = draw_curves(first)
        stage("figure curves", c0, w0)
        marks = conn.recv()
        if marks is None:
            return
        c0, w0 = time.process_time(), time.monotonic()
        fig = curves.finish(marks)
        stage("figure marks", c0, w0)
        c0, w0 = time.process_time(), time.monotonic()
        save_figure(fig, Path(path))
        stage("png", c0, w0)
        conn.send((None, times))
    except BaseException as exc:  # handed to the analysing process by wait()
        try:
            conn.send((exc, times))
        except Exception:  # an exception that does not pickle: its text
            conn.send((RuntimeError(f"{type(exc).__name__}: {exc}"), times))
    conn.close()
    os._exit(0)  # the answer is sent: no teardown of matplotlib for the waiting process to wait for


class FigureBeside:
    """The figure of one log drawn and written to ``path`` by a second process (module doc)."""

    def __init__(self, path: Path) -> None:
        self._path = Path(path)
        ctx = multiprocessing.get_context("spawn")
        self._conn, child = ctx.Pipe(duplex=True)
        self._proc = ctx.Process(
            target=_draw, args=(child, str(self._path)), name="impercept-figure", daemon=True
        )
        self._proc.start()
        child.close()
        # sent by a thread: a pipe holds 64 KiB, the samples several MB, and the process may
        # still be starting when they are ready; the analysis goes on meanwhile
        self._outbox: queue.SimpleQueue[Any] = queue.SimpleQueue()
        self._sender = threading.Thread(target=self._send_all, name="impercept-figure-send", daemon=True)
        self._sender.start()
        self.times: dict[str, tuple[float, float, float]] = {}
        """The process's stages once ``wait`` returned: name -> (cpu s, monotonic start, end)."""

    def __enter__(self) -> FigureBeside:
        return self

    def curves(self, data: FigureData) -> None:
        """Hand over the samples (``data``'s detections and segments are not looked at); only
        the elements drawn (DEFAULT_ELEMENTS) are sent."""
        self._send(dataclasses.replace(data, elements={k: data.elements[k] for k in DEFAULT_ELEMENTS}))

    def finish(self, data: FigureData) -> None:
        """Hand over the detections and segments (``data``'s samples are not looked at, nor sent)."""
        none = np.empty(0)
        self._send(dataclasses.replace(data, time_s=none, p_r_m=none, f_N=none, e=none, elements={}))

    def _send(self, obj: Any) -> None:
        self._outbox.put(obj)

    def _send_all(self) -> None:
        while (obj := self._outbox.get()) is not _DONE:
            try:
                self._conn.send(obj)
            except OSError:  # the process is gone: wait() says why
                return

    def wait(self) -> None:
        """Return once the PNG is written; raise the process's error if it had one."""
        try:
            error, self.times = self._conn.recv()
        except (EOFError, OSError):
            self._proc.join()
            raise OutputError(
                f"{self._path}: the process drawing the figure ended before writing it "
                f"(exit code {self._proc.exitcode})"
            ) from None
        self._proc.join()
        if error is not None:
            raise error

    def __exit__(self, *exc: object) -> None:
        if self._proc.is_alive():  # left early: the PNG is not wanted
            self._proc.terminate()
            self._proc.join(STOP_WAIT_S)
            if self._proc.is_alive():
                self._proc.kill()
                self._proc.join()
        self._outbox.put(_DONE)
        self._sender.join()  # returns: the process is gone, so a send in progress fails
        self._conn.close()
