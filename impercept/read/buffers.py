"""Arrays that grow by blocks without a Python object per sample, shared by the readers."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["StampedValues"]


class StampedValues:
    """Stamps (N,) int64 [ns] and values (N, 3) float64 appended block by block.

    Storage is allocated for ``capacity`` samples (a hint: the count a file's summary or metadata
    announces) and doubled when exceeded, so that the blocks are copied once, into the final
    arrays, instead of being kept and concatenated.
    """

    def __init__(self, capacity: int = 0) -> None:
        self.n = 0
        self._stamps = np.empty(max(int(capacity), 0), dtype=np.int64)
        self._values = np.empty((max(int(capacity), 0), 3), dtype=np.float64)

    def append(self, stamps: NDArray[np.int64], values: NDArray[np.float64]) -> None:
        """Add a block: stamps (n,) [ns], values (n, 3)."""
        n = int(stamps.shape[0])
        need = self.n + n
        if need > self._stamps.shape[0]:
            size = max(need, 2 * self._stamps.shape[0], 1024)
            grown_s = np.empty(size, dtype=np.int64)
            grown_v = np.empty((size, 3), dtype=np.float64)
            grown_s[: self.n] = self._stamps[: self.n]
            grown_v[: self.n] = self._values[: self.n]
            self._stamps, self._values = grown_s, grown_v
        self._stamps[self.n : need] = stamps
        self._values[self.n : need] = values
        self.n = need

    def arrays(self) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
        """Stamps (N,) [ns] and values (N, 3) so far (views of the storage)."""
        return self._stamps[: self.n], self._values[: self.n]
