"""np.linalg.eigh of the small symmetric matrices the segmentation diagonalises (sym(K), G_KK),
without its per-call overhead.

np.linalg.eigh checks its argument, picks a signature and enters an error-state context
around numpy's LAPACK gufunc (dsyevd) on every call: about 3 of its 5 microseconds on a 3 x 3,
called hundreds of times per log by the merging. ``sym_eigh`` calls the same gufunc with the
same signature, so the eigenvalues and vectors are the same bits (tests/test_contrast_compiled.py).
"""

from __future__ import annotations

import numpy as np
from numpy.linalg import _umath_linalg
from numpy.typing import NDArray

__all__ = ["sym_eigh"]


def sym_eigh(m: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """np.linalg.eigh(m) (ascending eigenvalues, unit eigenvectors in columns) of a symmetric
    float64 (n, n) m: its gufunc called directly where every |m_ij| is finite and their sum
    below 1e150, np.linalg.eigh itself otherwise (its LinAlgError where it does not converge,
    its handling of overflow), so that the direct call never meets a floating-point error."""
    if not sum(map(abs, m.ravel().tolist())) < 1e150:  # a NaN or inf fails this too
        lam, vec = np.linalg.eigh(m)
        return lam, vec
    lam, vec = _umath_linalg.eigh_lo(m, signature="d->dd")
    return lam, vec
