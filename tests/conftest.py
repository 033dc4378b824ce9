"""Shared fixtures and comparison helpers."""

from __future__ import annotations

import os

# One BLAS thread per process (before numpy loads OpenBLAS): the tests' linear algebra is small
# (the literal reference's QR of a few hundred rows by 10, per sample), where OpenBLAS's threads
# cost ten times the work on a busy two-core machine (1.4 s of CPU against 13 s per case).
# The CLI subprocesses the tests start inherit it.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import hashlib
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from numpy.typing import NDArray

ROOT = Path(__file__).resolve().parents[1]


def _numba_cache_of_this_worker(worker: str | None) -> None:
    """Under pytest-xdist (pyproject's ``-n logical``), give each worker its own numba cache.

    numba's cache=True index is not safe against two processes compiling one function for two
    signatures at once (numba/core/caching.py: both read an empty index, both name their code
    ``<fn>.1.nbc``, and the index kept may point at the other signature's machine code, loaded
    unchecked). Three of the package's functions have two signatures (tf_cdr._align,
    medians._select_columns, evidence._shared_row). Each worker therefore compiles into
    .pytest_cache/numba/<worker>, first seeded with the package's own __pycache__ caches (those
    the README's ``impercept analyze`` step just wrote on a fresh clone), one function's index
    and code files together, so that a worker never mixes another process's index with its own
    code. The CLI subprocesses a test starts inherit NUMBA_CACHE_DIR. Set before numba loads:
    the test modules import impercept (and numba) after conftest.
    """
    if worker is None or "NUMBA_CACHE_DIR" in os.environ:
        return
    base = ROOT / ".pytest_cache" / "numba" / worker
    for index in (ROOT / "impercept").rglob("__pycache__/*.nbi"):
        package = str(index.parent.parent)  # numba: dirname(abspath(py_file)); ROOT is absolute
        hashed = hashlib.sha1(package.encode()).hexdigest()  # caching.get_suitable_cache_subpath
        into = base / f"{Path(package).name}_{hashed}"
        mine = into / index.name
        if mine.exists() and mine.stat().st_mtime >= index.stat().st_mtime:
            continue  # this worker's own, newer than the package's
        try:
            into.mkdir(parents=True, exist_ok=True)
            for code in index.parent.glob(index.name.removesuffix(".nbi") + ".*.nbc"):
                shutil.copy2(code, into / code.name)
            shutil.copy2(index, mine)  # last: an index only ever names code copied with it
        except OSError:
            continue  # numba then compiles, as on a cold cache
    os.environ["NUMBA_CACHE_DIR"] = str(base)


_numba_cache_of_this_worker(os.environ.get("PYTEST_XDIST_WORKER"))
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


@pytest.fixture(scope="session")
def sample_results(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """``impercept analyze sample_logs/weighing-machine.csv -o OUT``, the README's own command with
    its defaults, run once (per xdist worker) as a real subprocess; returns OUT, which holds only
    ``weighing-machine/``. Tests that read its files share it and write nothing inside it (their
    plots go to their own tmp_path): it stood for five identical runs of 2.5 s of CPU each."""
    out = tmp_path_factory.mktemp("sample-results")
    done = subprocess.run(
        [sys.executable, "-m", "impercept.cli", "analyze", str(SAMPLE_LOG), "-o", str(out)],
        cwd=ROOT, capture_output=True, text=True, check=False, env={**os.environ, "PYTHONPATH": str(ROOT)},
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    assert [p.name for p in out.iterdir()] == ["weighing-machine"]
    return out
