"""Interval matrices: products, an enclosure of the inverse, and a sound test of
negative definiteness, batched over leading axes.

Each function takes :class:`~rled.core.interval.Interval` arrays of shape (..., n, n)
and encloses the exact result for every matrix in the input's box, so a test that
passes holds for every plant and configuration the box stands for.
"""

from __future__ import annotations

import math

import numpy as np

from rled.core.interval import Interval, down, up
from rled.core.validation import FloatArray


def matmul(a: Interval, b: Interval) -> Interval:
    """[a] [b] over the last two axes (leading axes broadcast), rounded outwards.

    Where one factor is a point matrix and both are finite, in midpoint-radius form
    (:func:`_point_product`, two floating-point matrix products, the same enclosure but
    for rounding); otherwise entry by entry, each product and partial sum rounded
    outwards.

    Parameters
    ----------
    a, b : Interval, shapes (..., n, k) and (..., k, m)
    """
    if _finite(a) and _finite(b):
        if a.degenerate:
            return _point_product(a.lo, b)
        if b.degenerate:
            return transpose(_point_product(np.swapaxes(b.lo, -1, -2), transpose(a)))
    return (a[..., :, :, None] * b[..., None, :, :]).sum(axis=-2)


def _finite(x: Interval) -> bool:
    return bool(np.all(np.isfinite(x.lo)) and np.all(np.isfinite(x.hi)))


def _point_product(p: FloatArray, b: Interval) -> Interval:
    """P [b] for a point matrix P (..., n, k) and a finite [b] (..., k, m), in
    midpoint-radius form (Rump, "Fast and parallel interval arithmetic", BIT 39(3),
    1999): with B̃ = mid [b] and r ≥ |B − B̃| for every B of the box, P B lies in
    P B̃ ± |P| r, exactly.  Computed: fl(P B̃) is within γ_k |P||B̃| of P B̃ (Higham,
    *Accuracy and Stability of Numerical Algorithms*, 2002, Sec. 3.5; γ_k = ku/(1 − ku),
    u = 2⁻⁵³), and the float products and sums of non-negative terms that bound the
    radius (r itself, the differences hi − B̃ and B̃ − lo in round-to-nearest, each
    short by at most the unit roundoff) fall short of the exact value by less than the
    factor 1 + g, g = 2(k + 8) eps ≥ 4γ_{k+6}; k·tiny covers underflow (at most 2⁻¹⁰⁷⁵
    per operation).  Only the two ends are rounded outwards one by one."""
    mid = 0.5 * b.lo + 0.5 * b.hi
    rad = np.maximum(b.hi - mid, mid - b.lo)
    k = p.shape[-1]
    g = 2 * (k + 8) * np.finfo(float).eps
    centre = p @ mid
    radius = (np.abs(p) @ (rad + g * np.abs(mid))) * (1 + g) + k * np.finfo(float).tiny
    return Interval(down(centre - radius), up(centre + radius))


def transpose(a: Interval) -> Interval:
    """[a]ᵀ over the last two axes."""
    return Interval(np.swapaxes(a.lo, -1, -2), np.swapaxes(a.hi, -1, -2))


def inverse(a: Interval) -> Interval:
    """An enclosure of [a]⁻¹ (every matrix of the box is invertible where it is finite).

    With R̃ ≈ mid(a)⁻¹ (any matrix) and [E] = I − R̃ [a] enclosed, ‖E‖∞ < 1 gives
    A⁻¹ = (I − E)⁻¹ R̃ = R̃ + E (I − E)⁻¹ R̃, whose second term has every entry within
    β = ‖E‖∞ ‖R̃‖∞ / (1 − ‖E‖∞) (the Neumann series; Neumaier, *Interval Methods for
    Systems of Equations*, 1990, Sec. 4.1).  Where ‖E‖∞ ≥ 1 the entries are (−∞, ∞).

    Parameters
    ----------
    a : Interval, shape (..., n, n)
    """
    mid = 0.5 * (a.lo + a.hi)
    try:
        r = np.linalg.inv(mid)
    except np.linalg.LinAlgError:  # a singular middle: any R̃ serves, the bound decides
        r = np.linalg.pinv(mid)
    n = mid.shape[-1]
    e = Interval(np.eye(n)) - matmul(Interval(r), a)
    norm_e = up(e.magnitude().sum(axis=-1).max(axis=-1))
    norm_r = up(np.abs(r).sum(axis=-1).max(axis=-1))
    with np.errstate(divide="ignore", invalid="ignore"):
        beta = np.where(norm_e < 1.0, up(up(norm_e * norm_r) / np.nextafter(1.0 - norm_e, 0)),
                        np.inf)  # fmt: skip
    spread = Interval(-beta, beta)[..., None, None]
    return Interval(r) + spread


def negative_definite(q: Interval) -> tuple[FloatArray, FloatArray]:
    """Whether every symmetric matrix in the box [q] is negative definite, soundly.

    A congruence S = Tᵀ Q T by the eigenvectors T of mid(q) (computed in floating
    point: any nonsingular T preserves the inertia) makes S nearly diagonal; [S] is
    enclosed by interval products.  Every S ∈ [S] then has its eigenvalues left of 0 if
    some d > 0 has S_ii d_i + Σ_{j≠i} |S_ij| d_j < 0 for every i over the box: Gershgorin's
    discs of the similar matrix D⁻¹SD (D = diag d), i.e. the comparison matrix of −[S]
    is a nonsingular M-matrix (an H-matrix test: Varga, *Matrix Iterative Analysis*,
    2000, Sec. 1.5 and 3.5; Golub & Van Loan, *Matrix Computations*, 4th ed., Thm. 7.2.1).
    d solves the comparison system in floating point; the inequalities are then checked
    with outward rounding.  Weighting rows this way lets a weak coupling to a fast,
    strongly negative direction cost what its square over that direction costs, where
    unweighted discs charge it in full.  T is checked nonsingular by the discs of TᵀT,
    right of 0.

    Parameters
    ----------
    q : Interval, shape (..., m, m)
        The matrices (their symmetric members are the ones tested).

    Returns
    -------
    holds : ndarray of bool, shape (...)
    bound : ndarray, shape (...)
        The least of the unweighted discs' right end and, where the weights are
        positive, the weighted discs' right ends over d_i: negative where it holds, how
        far from holding where not, in the units of q.
    """
    mid = 0.5 * (q.lo + q.hi)
    mid = 0.5 * (mid + np.swapaxes(mid, -1, -2))
    bad = ~np.all(np.isfinite(mid), axis=(-1, -2))
    mid = np.where(bad[..., None, None], 0.0, mid)
    _, t = np.linalg.eigh(mid)
    tt = Interval(np.swapaxes(t, -1, -2))
    s = matmul(matmul(tt, q), Interval(t))
    m = mid.shape[-1]
    off = ~np.eye(m, dtype=bool)
    slack = 1.0 + 4 * m * np.finfo(float).eps  # a float sum of m products, rounded up
    diag_hi = s.hi.diagonal(axis1=-2, axis2=-1)
    mag = np.where(off, s.magnitude(), 0.0)
    with np.errstate(invalid="ignore", over="ignore"):
        plain = up(np.max(up(diag_hi + mag.sum(axis=-1) * slack), axis=-1))
        comparison = np.where(off, -mag, 0.0) - diag_hi[..., None] * np.eye(m)
        finite = np.all(np.isfinite(comparison), axis=(-1, -2)) & ~bad
        safe = np.where(finite[..., None, None], comparison, np.eye(m))
        try:
            d = np.linalg.solve(safe, np.ones(safe.shape[:-1])[..., None])[..., 0]
        except np.linalg.LinAlgError:
            d = np.full(safe.shape[:-1], -1.0)
        d = np.where(np.all(d > 0, axis=-1, keepdims=True) & np.all(np.isfinite(d), axis=-1,
                     keepdims=True), d, -1.0)  # fmt: skip
        # the weighted discs, rounded up: S_ii d_i + Σ |S_ij| d_j (d > 0 exact floats)
        weighted = up(up(diag_hi * d) + up((mag * d[..., None, :]).sum(axis=-1) * slack))
        scaled = np.max(weighted / np.abs(d), axis=-1)
    ok_weights = np.all(d > 0, axis=-1) & np.all(weighted < 0, axis=-1)
    bound = np.where(ok_weights, np.minimum(scaled, plain), plain)
    g = matmul(tt, Interval(t))
    g_off = np.where(off, g.magnitude(), 0.0).sum(axis=-1) * slack
    gap = np.min(down(g.lo.diagonal(axis1=-2, axis2=-1) - g_off), axis=-1)
    holds = (ok_weights | (plain < 0)) & (gap > 0) & ~bad
    return holds, np.where(bad | np.isnan(bound), np.inf, bound)


def quadratic_bound(p: FloatArray, g: FloatArray) -> float:
    """The least μ found (to 1e-6 relative) with zᵀGz ≤ μ zᵀPz for all z, G ≽ 0 and
    P ≻ 0, proved: the largest eigenvalue of P⁻¹G, enlarged until the definiteness test
    of G − μP (:func:`negative_definite`) passes (inf where it never does); with P = I,
    a proved bound on G's largest eigenvalue."""
    mu = float(np.max(np.linalg.eigvals(np.linalg.solve(p, g)).real))
    for grow in (1e-6, 1e-4, 1e-2, 1.0):
        m = mu * (1 + grow)
        ok, _ = negative_definite(Interval(g) - Interval(m) * Interval(p))
        if ok:
            return m
    return math.inf
