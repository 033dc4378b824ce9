"""estimate() in chunks (every, progress, sink) gives exactly the one-pass result, and the sink
sees every kept row once, in order, as it is in the final result."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from impercept import Params, estimate
from impercept.estimate import estimator
from impercept.estimate.estimator import KeptRows
from impercept.pipeline import analyze_to_folder
from impercept.report.files import write_estimates_csv
from impercept.simulate.weighing_machine import simulate_weighing_machine

CHUNK = 8191
"""The estimator's chunk (PROGRESS_CHUNK, 131072 samples) made smaller for these tests, read at
each call of estimate(): the chunk boundaries are the property under test, not the chunk's size,
and three simulated runs (21603 samples: two whole chunks and a part, two boundaries) cross them
as the 37 runs of 2 * 131072 + 1000 samples did. 8191 is prime: no ``every`` (7, 10) divides it,
so every boundary falls inside a stride, as 131072's does for 7 and 10."""


@pytest.fixture(autouse=True)
def small_chunks(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(estimator, "PROGRESS_CHUNK", CHUNK)


def _long_log() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Consecutive weighing-machine runs, more samples than two chunks of the estimator."""
    p, f = [], []
    n = 0
    seed = 0
    while n < 2 * CHUNK + 1000:
        log = simulate_weighing_machine(seed)
        p.append(log.p_r_m)
        f.append(log.f_N)
        n += log.p_r_m.shape[0]
        seed += 1
    period = float(log.time_s[1] - log.time_s[0])
    return np.arange(n) * period, np.concatenate(p), np.concatenate(f)


def test_chunked_every_and_sink_agree_bit_for_bit_with_one_pass() -> None:
    t, p, f = _long_log()
    params = Params()
    whole = estimate(t, p, f, params)
    for every in (1, 7):
        got: list[KeptRows] = []
        done: list[int] = []

        def progress(d: int, _n: int, done: list[int] = done) -> None:
            done.append(d)

        res = estimate(t, p, f, params, every=every, sink=got.append, progress=progress)
        assert done[-1] == t.shape[0] and len(done) == len(got) >= 3
        assert done[:2] == [CHUNK, 2 * CHUNK]  # the chunks are the small ones
        for name in ("p_m", "du", "e", "kappa", "valid", "cond"):
            assert np.array_equal(getattr(res, name), getattr(whole, name), equal_nan=True), name
        rows = np.arange(0, t.shape[0], every)
        assert np.array_equal(res.sample_rows, rows)
        assert np.array_equal(res.theta_I, whole.theta_I[rows], equal_nan=True)
        assert np.array_equal(res.band, whole.band[rows], equal_nan=True)
        assert np.array_equal(res.detections.k_c, whole.detections.k_c)
        assert np.array_equal(np.concatenate([k.rows for k in got]), rows)
        for name in ("p_m", "e", "theta_I", "band"):
            streamed = np.concatenate([getattr(k, name) for k in got])
            assert np.array_equal(streamed, getattr(whole, name)[rows], equal_nan=True), name


def test_estimates_csv_streamed_by_analyze_is_the_one_written_at_once(tmp_path: Path) -> None:
    """analyze writes estimates.csv chunk by chunk while it estimates: byte for byte the file
    write_estimates_csv makes of the finished result (a log of several chunks, every 10)."""
    t, p, f = _long_log()
    log = tmp_path / "long.csv"
    with log.open("w", encoding="utf-8") as fh:
        fh.write("time_s,x_m,y_m,z_m,fx_N,fy_N,fz_N\n")
        np.savetxt(fh, np.column_stack([t, p, f]), fmt="%.17g", delimiter=",")
    every = {"output": {"every": 10}}
    done: list[int] = []
    analysis, folder = analyze_to_folder(
        log, tmp_path / "out", config=every, figure=False, progress=lambda d, _n: done.append(d)
    )
    assert done == [CHUNK, 2 * CHUNK, t.shape[0]]  # streamed in three chunks
    write_estimates_csv(analysis.result, tmp_path / "at-once.csv")
    streamed = (folder / "estimates.csv").read_bytes()
    assert streamed == (tmp_path / "at-once.csv").read_bytes()
    assert streamed.count(b"\n") == 1 + -(-t.shape[0] // 10)
