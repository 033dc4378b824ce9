"""The offline peer: ruptures' Pelt with a multi-output linear cost on impercept's regressors.

The cost of a segment is the residual sum of squares of the least-squares fit of all three
force components phi (n, 3) on the same regressors psi_s (n, 10) the estimator uses
(estimate/regressors.py, virtual positions from the on-line run), over the moving samples.
To give the peer its best chance at speed, a segment's cost comes from cumulative sums of the
standardised rows' outer products in O(1), not from a least-squares solve per call (ruptures'
own CostLinear); the penalty is beta * sigma^2 * log(n) with sigma^2 the log's force-noise
level (the median absolute deviation of the first difference of phi), beta chosen on the suite.
"""

from __future__ import annotations

import numpy as np
import ruptures as rpt
from numpy.typing import NDArray
from ruptures.base import BaseCost

from impercept.estimate.regressors import regressors
from impercept.estimate.result import EstimationResult

__all__ = ["CostMultiLinear", "pelt_boundaries"]


class CostMultiLinear(BaseCost):  # type: ignore[misc]
    """RSS of phi on psi over [start, end): signal columns are psi (10) then phi (3)."""

    model = "multilinear"
    min_size = 20

    def fit(self, signal: NDArray[np.float64]) -> CostMultiLinear:
        self.signal = signal
        x = signal - signal.mean(axis=0)
        x[:, 0] = 1.0  # the constant regressor
        scale = x.std(axis=0)
        scale[scale == 0] = 1.0
        scale[0] = 1.0
        x = x / scale
        self.scale2 = scale[10:] ** 2
        outer = np.einsum("ni,nj->nij", x, x)
        self.cum = np.concatenate([np.zeros((1, 13, 13)), np.cumsum(outer, axis=0)])
        return self

    def error(self, start: int, end: int) -> float:
        m = self.cum[end] - self.cum[start]
        r, q, f = m[:10, :10], m[:10, 10:], m[10:, 10:]
        try:
            theta = np.linalg.solve(r + 1e-12 * np.trace(r) * np.eye(10), q)
        except np.linalg.LinAlgError:
            return 0.0
        rss = np.diag(f - q.T @ theta)
        return float(np.sum(np.maximum(rss, 0.0) * self.scale2))


def pelt_boundaries(result: EstimationResult, beta: float, *, jump_s: float = 0.01) -> NDArray[np.int64]:
    """Change instants (sample indices) Pelt finds on the log's moving samples, penalty beta."""
    psi, phi = regressors(result.p_r_m, result.p_m - result.p_r_m, result.f_N, result.p_r_m[0])
    rows = np.flatnonzero(result.du > 0)
    rows = rows[rows >= 2]
    signal = np.column_stack([psi[rows], phi[rows]])
    mad = np.median(
        np.abs(np.diff(phi[rows], axis=0) - np.median(np.diff(phi[rows], axis=0), axis=0)), axis=0
    )
    sigma2 = float(np.sum((1.4826 * mad) ** 2 / 2.0))
    jump = max(1, round(jump_s / result.period_s))
    cost = CostMultiLinear()
    algo = rpt.Pelt(custom_cost=cost, min_size=max(20, 2 * jump), jump=jump).fit(signal)
    bkps = algo.predict(pen=beta * sigma2 * np.log(len(rows)))
    return rows[np.asarray(bkps[:-1], dtype=np.int64)]
