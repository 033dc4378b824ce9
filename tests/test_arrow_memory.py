"""pipeline.release_arrow_memory: what Arrow's pool keeps of freed buffers goes back to the
system (the resident set shrinks), as analyze does after reading a CSV log with Arrow."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pytest

from impercept.pipeline import release_arrow_memory

STATM = Path("/proc/self/statm")


def _resident_mib() -> float:
    return int(STATM.read_text().split()[1]) * 4096 / 2**20


@pytest.mark.skipif(not STATM.exists(), reason="needs /proc/self/statm (Linux)")
def test_freed_arrow_buffers_leave_the_resident_set() -> None:
    assert "pyarrow" in sys.modules
    ones = pa.array(np.ones(500_000))
    kept = [pc.add(ones, float(i)) for i in range(100)]  # 100 x 4 MB from Arrow's own pool
    held = _resident_mib()
    del kept
    freed = _resident_mib()
    release_arrow_memory()
    after = _resident_mib()
    assert held - after > 250, (held, freed, after)  # of the 400 MB freed
