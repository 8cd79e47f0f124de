"""Sound extreme eigenvalues of D(q) over the torus: a grid and a branch and bound.

Used by :class:`rled.model.robots.urdf.URDFRobot` for the bounds d_m, d_M of
properties (3): the eigenvalues of D on a uniform grid (from D's exact Fourier
coefficients), widened by a Lipschitz margin and tightened by best-first branch and
bound on the cells that could hold the extreme.
"""

from __future__ import annotations

import itertools
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rled.core.validation import FloatArray


def grid_eigenvalues(coef: Any, freqs: NDArray[np.int_], points: int) -> FloatArray:
    """Eigenvalues of D on a uniform grid, from its coefficients (zero-padded inverse FFT).

    Parameters
    ----------
    coef : ndarray, complex, shape (5,)*n + (n, n)
        Fourier coefficients of D (:func:`rled.model.rigid_body.trig_coefficients`).
    freqs : ndarray, int, shape (5,)*n + (n,)
        Their frequency vectors.
    points : int
        Grid points per joint.

    Returns
    -------
    ndarray, shape (points**n, n)
        Ascending eigenvalues at each grid point.
    """
    n = freqs.shape[-1]
    padded = np.zeros((points,) * n + coef.shape[n:], dtype=complex)
    for idx in itertools.product(range(coef.shape[0]), repeat=n):
        target = tuple(int(f) % points for f in freqs[idx])
        padded[target] = coef[idx]
    grid = np.fft.ifftn(padded, axes=tuple(range(n))).real * points**n
    return np.linalg.eigvalsh(grid.reshape(-1, *coef.shape[n:]))


def refined_minimum(
    values: FloatArray,
    centers: FloatArray,
    half_width: float,
    lip: FloatArray,
    evaluate: Any,
    *,
    budget: int = 400_000,
    rtol: float = 1e-7,
    batch: int = 4096,
) -> float:
    """A sound lower bound of min_q f(q) over the torus, by best-first branch and bound.

    ``values`` = f at the ``centers`` (K, n) of cells of half-width ``half_width`` in every
    axis that tile the torus; |f(q) − f(c)| ≤ Σ_k |q_k − c_k| lip_k, so a cell of
    half-widths r has the lower bound f(c) − Σ_k r_k lip_k.  Cells whose bound is not
    below the best value seen cannot hold the minimum and are set aside (their bounds
    kept).  Each round halves the ``batch`` cells of lowest bound, each along its axis of
    largest r_k lip_k (the one that tightens its bound most; axes with lip_k at rounding
    level, on which f does not depend, are never split), until the lowest bound is within
    ``rtol`` of the best value or ``budget`` evaluations of ``evaluate`` (points → f) are
    spent.  A halved cell's two children cover it, so every point of the torus stays in
    some cell, and the minimum of the cells' bounds, returned, is below f everywhere.
    """
    weight = np.where(lip > 1e-9 * float(lip.max()), lip, 0.0)
    radii = np.full(centers.shape, half_width)
    lower = values - radii @ lip
    best = float(values.min())
    set_aside = np.inf
    while True:
        keep = lower < best
        if not keep.all():
            set_aside = min(set_aside, float(lower[~keep].min()))
            centers, radii, lower = centers[keep], radii[keep], lower[keep]
        if lower.size == 0:
            return set_aside
        low = float(lower.min())
        k = min(batch, lower.size, budget // 2)
        if best - low <= rtol * max(abs(best), 1e-300) or k == 0:
            return min(set_aside, low)
        pick = np.argpartition(lower, k - 1)[:k]
        gain = radii[pick] * weight
        axis = np.argmax(gain, axis=1)
        rows = np.arange(k)
        if not gain[rows, axis].max() > 0.0:
            return min(set_aside, low)  # nothing left to split
        half = radii[pick]
        half[rows, axis] *= 0.5
        lo, hi = centers[pick], centers[pick]
        lo[rows, axis] -= half[rows, axis]
        hi[rows, axis] += half[rows, axis]
        child_centers = np.concatenate((lo, hi))
        child_radii = np.concatenate((half, half))
        child_values = evaluate(child_centers)
        budget -= 2 * k
        best = min(best, float(child_values.min()))
        rest = np.ones(lower.size, dtype=bool)
        rest[pick] = False
        centers = np.concatenate((centers[rest], child_centers))
        radii = np.concatenate((radii[rest], child_radii))
        lower = np.concatenate((lower[rest], child_values - child_radii @ lip))
