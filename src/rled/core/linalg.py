"""Small dense linear algebra in loop form, so that the compiled path can compile it.

Kept in loops (no numpy calls) because the same function runs in Python on the
reference path and, compiled by numba, on the compiled path (:mod:`rled.sim.kernels`).
"""

from __future__ import annotations

import math

from rled.core.validation import FloatArray


def cholesky_solve(a: FloatArray, b: FloatArray, out: FloatArray) -> None:
    """Solve a x = b for symmetric positive definite ``a`` into ``out``.

    Cholesky factorisation a = G Gᵀ, then forward and back substitution (Golub & Van
    Loan, *Matrix Computations*, 4th ed., Alg. 4.2.1).  Only the lower triangle of
    ``a`` is read, and ``a`` is overwritten by G.

    Parameters
    ----------
    a : ndarray, shape (n, n)
        The matrix (overwritten).
    b : ndarray, shape (n,)
        Right-hand side.
    out : ndarray, shape (n,)
        Receives x.
    """
    n = b.shape[0]
    for j in range(n):
        s = a[j, j]
        for k in range(j):
            s -= a[j, k] * a[j, k]
        a[j, j] = math.sqrt(s)
        for i in range(j + 1, n):
            s = a[i, j]
            for k in range(j):
                s -= a[i, k] * a[j, k]
            a[i, j] = s / a[j, j]
    for i in range(n):
        s = b[i]
        for k in range(i):
            s -= a[i, k] * out[k]
        out[i] = s / a[i, i]
    for i in range(n - 1, -1, -1):
        s = out[i]
        for k in range(i + 1, n):
            s -= a[k, i] * out[k]
        out[i] = s / a[i, i]
