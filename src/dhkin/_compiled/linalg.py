"""Small dense linear algebra, compiled (numba): what LAPACK would do for a 6×6, without a call.

The Cholesky factorisation that tells a positive definite matrix from one that is not:
the calibrated arms' certificate (:mod:`dhkin.ik.calibrated.compiled`, JᵀJ − b²I) and
the numerical solver's bound on the smallest singular value
(:mod:`dhkin.ik.numeric.compiled`) share it.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["cholesky"]


def cholesky(A: Any, n: int) -> bool:
    """Cholesky factorisation L Lᵀ of the symmetric ``A[:n, :n]`` in place (L in its lower
    triangle, read from the lower triangle only), as :func:`numpy.linalg.cholesky`; False,
    the factorisation left partway, at the first pivot that is not positive (``A`` not
    positive definite)."""
    for j in range(n):
        diagonal = A[j, j]
        for p in range(j):
            diagonal -= A[j, p] * A[j, p]
        if not diagonal > 0.0:
            return False
        A[j, j] = np.sqrt(diagonal)
        for i in range(j + 1, n):
            total = A[i, j]
            for p in range(j):
                total -= A[i, p] * A[j, p]
            A[i, j] = total / A[j, j]
    return True
