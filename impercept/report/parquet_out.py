"""estimates.parquet: every sample's estimates of a long log, as a binary columnar file.

Why Parquet: the columns of estimates.csv (same names, float64, null where not valid) in a
self-describing, typed, columnar file that pandas, polars, DuckDB, Arrow, MATLAB and
PlotJuggler read directly, one column at a time, without parsing text; an hour at 1 kHz is
3.6 M rows x 71 columns. Each field carries its unit in its metadata (``unit``,
report/units.py). It is written while the estimator runs, one row group per chunk, so memory
stays at one chunk's outputs however long the log is. No compression and no dictionary
encoding: the estimates' mantissas do not compress, and writing is then limited by the disk
alone.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from impercept.estimate.estimator import ChunkOutput, ImpedanceEstimator, check_uniform_time
from impercept.params import Params
from impercept.report.files import ESTIMATE_COLUMNS, chunk_columns, json_safe
from impercept.report.units import unit_of

__all__ = ["CHUNK_SAMPLES", "write_estimates_parquet"]

CHUNK_SAMPLES = 1 << 17
"""Samples per row group (about 75 MB of outputs)."""


def write_estimates_parquet(
    path: Path,
    time_s: NDArray[np.float64],
    p_r_m: NDArray[np.float64],
    f_N: NDArray[np.float64],
    params: Params,
    *,
    progress: Callable[[int, int], None] | None = None,
) -> int:
    """Run the estimator over a log (times (N,) [s], real positions (N, 3) [m], forces (N, 3)
    [N]) and write every sample's row to ``path``; returns N. The numbers are those of
    ``estimate`` (the same kernel, fed chunk by chunk, gives identical results)."""
    import pyarrow as pa  # noqa: PLC0415 - heavy; only for this output
    import pyarrow.parquet as pq  # noqa: PLC0415

    period = check_uniform_time(time_s)
    est = ImpedanceEstimator(params, period)
    buffer = ChunkOutput(min(CHUNK_SAMPLES, time_s.shape[0]))
    # each field's unit in its metadata ("unit": "N/m"), as report.json's units table has it
    schema = pa.schema(
        [
            pa.field(name, pa.float64(), metadata={b"unit": str(unit_of(name)).encode()})
            for name in ESTIMATE_COLUMNS
        ]
    )
    n = time_s.shape[0]
    meta = {
        # the parameters the estimator ran with (a TH raised for a slow log included)
        b"impercept.parameters": json.dumps(json_safe(params.as_dict())).encode(),
        b"impercept.period_s": repr(period).encode(),
    }
    with pq.ParquetWriter(
        path, schema.with_metadata(meta), compression="none", use_dictionary=False, write_statistics=False
    ) as writer:
        for lo in range(0, n, CHUNK_SAMPLES):
            hi = min(lo + CHUNK_SAMPLES, n)
            out = est.update(p_r_m[lo:hi], f_N[lo:hi], buffer=buffer)
            cols = chunk_columns(
                time_s[lo:hi], p_r_m[lo:hi], out.p_m, f_N[lo:hi], out.e, out.theta_I, out.band
            )
            arrays = [pa.array(cols[name], from_pandas=True) for name in ESTIMATE_COLUMNS]
            writer.write_table(pa.Table.from_arrays(arrays, schema=writer.schema))
            if progress is not None:
                progress(hi, n)
    return int(n)
