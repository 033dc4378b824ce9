"""A simulated recording with its ground truth, and how it is written to CSV."""

from __future__ import annotations

import csv
import dataclasses
import io
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from impercept.report.atomic import atomic_write_text

__all__ = ["Change", "SimulatedLog"]


@dataclasses.dataclass(frozen=True)
class Change:
    """A true change of constraint at ``t_s``: from one phase to the next."""

    t_s: float
    event: str
    from_phase: str
    to_phase: str


@dataclasses.dataclass(frozen=True)
class SimulatedLog:
    """Samples as a sensor and encoders would give them, and what really happened."""

    scenario: str
    time_s: NDArray[np.float64]
    """(N,) [s]"""
    p_r_m: NDArray[np.float64]
    """(N, 3) [m], quantised like the encoders."""
    f_N: NDArray[np.float64]
    """(N, 3) [N], force applied by the tip to the environment, with noise and bias."""
    phase: NDArray[np.str_]
    """(N,) phase letter of each sample."""
    changes: tuple[Change, ...]
    phase_stiffness_N_per_m: dict[str, float]
    """True stiffness along z of each phase (inf: rigid)."""
    seed: int

    def write_csv(self, path: Path) -> Path:
        """The log as INTERFACE.md's Cartesian CSV plus a ``phase`` column; truth beside it.

        Returns the path of the truth file, ``<stem>.truth.csv`` (t_s,event,from,to).
        """
        buf = io.StringIO()
        buf.write("time_s,x_m,y_m,z_m,fx_N,fy_N,fz_N,phase\n")
        rows = np.column_stack([self.p_r_m, self.f_N]).tolist()
        for t, row, ph in zip(self.time_s.tolist(), rows, self.phase.tolist(), strict=True):
            buf.write(f"{t:.6f}," + ",".join(map(repr, row)) + f",{ph}\n")
        atomic_write_text(path, buf.getvalue())
        truth = path.with_name(path.name.removesuffix(".csv") + ".truth.csv")
        tb = io.StringIO()
        w = csv.writer(tb, lineterminator="\n")
        w.writerow(["t_s", "event", "from", "to"])
        for c in self.changes:
            w.writerow([f"{c.t_s:.6f}", c.event, c.from_phase, c.to_phase])
        atomic_write_text(truth, tb.getvalue())
        return truth
