"""Shared fixtures and comparison helpers."""

from __future__ import annotations

import os

# One BLAS thread per process (before numpy loads OpenBLAS): the tests' linear algebra is small
# (the literal reference's QR of a few hundred rows by 10, per sample), where OpenBLAS's threads
# cost ten times the work on a busy two-core machine (1.4 s of CPU against 13 s per case).
# The CLI subprocesses the tests start inherit it.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from pathlib import Path

import numpy as np
import pytest
from numpy.typing import NDArray

ROOT = Path(__file__).resolve().parents[1]
SAMPLE_LOG = ROOT / "sample_logs" / "weighing-machine.csv"
SHARED_DATA = ROOT / "tests" / "data" / "shared"
"""Real files written by others (tests/data/README.md: sources and licences), in the repository."""

GROUPS = (slice(0, 1), slice(1, 4), slice(4, 7), slice(7, 10))  # rows of c, K, B, M in Theta_I
UNIT_FLOORS = (1.0, 1.0, 1e-2, 1e-4)
"""Smallest magnitudes of physical interest: 1 N, 1 N/m, 0.01 N s/m, 0.1 g (the ball is 2.7 g)."""


def group_relative_error(
    got: NDArray[np.float64], want: NDArray[np.float64], band: NDArray[np.float64] | None = None
) -> NDArray[np.float64]:
    """|got - want| / max(|want|, band, unit) for Theta_I arrays (..., 10, 3).

    Relative error of each element, judged against the larger of its value and its own band
    (the trusted side's): an element the data cannot tell from zero, a cross-coupling term
    crossing zero, is held to 1e-9 of its resolution instead of 1e-9 of nothing. ``unit`` is
    UNIT_FLOORS per group, for elements that are exactly zero with no band (rigid contact, S0=0).
    """
    denom = np.abs(want)
    if band is not None:
        denom = np.maximum(denom, np.nan_to_num(band, nan=0.0))
    out = np.empty(np.broadcast_shapes(got.shape, want.shape))
    for rows, unit in zip(GROUPS, UNIT_FLOORS, strict=True):
        out[..., rows, :] = np.abs(got[..., rows, :] - want[..., rows, :]) / np.maximum(
            denom[..., rows, :], unit
        )
    return out


@pytest.fixture(scope="session")
def shared_data() -> Path:
    assert SHARED_DATA.is_dir(), f"{SHARED_DATA} is missing: it is part of the repository"
    return SHARED_DATA
