"""Sound robot bounds from exact trigonometric-polynomial coefficients (revolute chains).

Used by :class:`rled.model.robots.urdf.URDFRobot`:

* :func:`derivative_bounds`: max_q |c_ijk(q)| (Christoffel symbols), max_q |∂g_i/∂q_j|
  and the Lipschitz constants of D, each at most the sum of its coefficients'
  magnitudes (triangle inequality), for k_c, k_g of properties (5)-(6);
* :func:`eigenvalue_bounds`: d_m, d_M of property (3), the eigenvalues of D on a uniform
  grid widened by a Lipschitz margin and tightened by best-first branch and bound on
  the cells that could hold the extreme (:func:`refined_minimum`).
"""

from __future__ import annotations

import itertools
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rled.core.validation import FloatArray
from rled.model.rigid_body import frequency_grid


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


def _real_form(freqs: NDArray[np.int_], coef: Any) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Re Σ_f c_f e^{i f·q} as Σ_f (a_f cos f·q − b_f sin f·q) over one of each pair ±f.

    Exact in the algebra: the pair's terms are (Re c_f + Re c_−f) cos f·q −
    (Im c_f − Im c_−f) sin f·q, since cos is even and sin odd; a frequency whose partner
    is absent keeps a = Re c_f, b = Im c_f.  Real products over half the frequencies
    take about a quarter of the complex ones' work.

    Parameters
    ----------
    freqs : ndarray, int, shape (K, n)
        Distinct frequency vectors.
    coef : ndarray, complex, shape (K, m)
        Their coefficients.

    Returns
    -------
    freqs : ndarray, shape (H, n)
        The frequencies kept (as floats).
    a, b : ndarray, shape (H, m)
        The cosine and sine coefficients.
    """
    index = {tuple(f): k for k, f in enumerate(freqs.tolist())}
    kept, a, b = [], [], []
    for k, f in enumerate(freqs.tolist()):
        negative = tuple(-x for x in f)
        partner = index.get(negative)
        if partner is not None and tuple(f) < negative:
            continue  # the pair is summed at its other member
        c = coef[k]
        other = coef[partner] if partner is not None and partner != k else np.zeros_like(c)
        kept.append(f)
        a.append(c.real + other.real)
        b.append(c.imag - other.imag)
    return np.asarray(kept, dtype=float), np.asarray(a), np.asarray(b)


def eigenvalue_bounds(m_coef: Any, lip: FloatArray, rotors: FloatArray) -> tuple[float, float, str]:
    """(d_m, d_M, how) of D = M + diag(rotors): grid, Lipschitz margin, branch and bound.

    Parameters
    ----------
    m_coef : ndarray, complex, shape (5,)*n + (n, n)
        Fourier coefficients of M(q) (:func:`rled.model.rigid_body.fourier_coefficients`).
    lip : ndarray, shape (n,)
        L_k ≥ max_q ‖∂D/∂q_k‖_F.
    rotors : ndarray, shape (n,)
        diag N J N [kg m²].

    Returns
    -------
    d_m, d_M : float
        Sound lower and upper bounds of the extreme eigenvalues of D over all q [kg m²].
    how : str
        How they were found, for the report.
    """
    n = rotors.size
    # D = M + diag(N J N): the rotors add to the constant (zero-frequency) coefficient
    d_coef = m_coef.copy()
    d_coef[(0,) * n] += np.diag(rotors)
    freqs = frequency_grid(n, 2)
    # |λ(D(q)) − λ(D(c))| ≤ Σ_k |q_k − c_k| L_k (Weyl)
    points = max(8, int(2e5 ** (1.0 / n)))
    h = 2 * np.pi / points
    eig = grid_eigenvalues(d_coef, freqs, points)
    margin = 0.5 * h * float(lip.sum())
    # The branch and bound evaluates D from its significant coefficients only (91 of
    # 5⁶ for the UR5; the rest are FFT rounding, ~1e-14).  What is dropped moves any
    # eigenvalue by at most ‖ΔD‖₂ ≤ ‖ΔD‖_F ≤ `dropped` (Weyl), which widens both bounds.
    flat = d_coef.reshape(-1, n * n)
    size = np.abs(flat).max(axis=1)
    significant = size > 1e-12 * float(size.max())
    dropped = float(np.sqrt((np.abs(flat[~significant]).sum(axis=0) ** 2).sum()))
    freqs_nz, cos_coef, sin_coef = _real_form(freqs.reshape(-1, n)[significant], flat[significant])

    def extreme(q: FloatArray, sign: int) -> FloatArray:
        """sign · λ_m (sign 1) or −λ_M (sign −1) of D at the points q, shape (K, n)."""
        out = np.empty(q.shape[0])
        for a in range(0, q.shape[0], 20_000):
            phase = q[a : a + 20_000] @ freqs_nz.T
            d = np.cos(phase) @ cos_coef - np.sin(phase) @ sin_coef
            eig_d = np.linalg.eigvalsh(d.reshape(-1, n, n))
            out[a : a + 20_000] = eig_d[:, 0] if sign > 0 else -eig_d[:, -1]
        return out

    centers: FloatArray = h * np.indices((points,) * n).reshape(n, -1).T.astype(float)
    grid_low = (
        refined_minimum(eig[..., 0], centers, 0.5 * h, lip, lambda q: extreme(q, 1)) - dropped
    )
    grid_high = (
        -refined_minimum(-eig[..., -1], centers, 0.5 * h, lip, lambda q: extreme(q, -1)) + dropped
    )
    # Weyl: M(q) ⪰ 0 (kinetic energy), so λ_m(M + diag(J)) ≥ min J, whatever the grid
    weyl_low = float(np.min(rotors))
    how = (
        f"d_m, d_M on a {points}-point-per-joint grid (Lipschitz margin {margin:.3g} "
        "kg m²) refined by branch and bound"
    )
    if weyl_low > grid_low:
        how += "; d_m from Weyl's inequality, min of N J N (M(q) ⪰ 0), the larger"
    return max(grid_low, weyl_low), grid_high, how


def derivative_bounds(
    m_coef: Any, u_coef: Any, u_freqs: NDArray[np.int_]
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Bounds of max_q |c_ijk(q)| (n, n, n), of max_q |∂g_i/∂q_j| (n, n), and
    L_k ≥ max_q ‖∂D/∂q_k‖_F (n,), as sums of coefficient magnitudes (the rotors only add
    to D's constant term, so none depends on them).

    Parameters
    ----------
    m_coef : ndarray, complex, shape (5,)*n + (n, n)
        Fourier coefficients of M(q).
    u_coef : ndarray, complex, shape (3,)*n + (1, 1)
        Fourier coefficients of U_g(q) (degree 1).
    u_freqs : ndarray, int, shape (3,)*n + (n,)
        Their frequency vectors.
    """
    n = u_freqs.shape[-1]
    freqs = frequency_grid(n, 2)
    grad = 1j * np.stack([freqs[..., k] for k in range(n)], axis=-1)  # (..., n) i·f_k
    dd = m_coef[..., None] * grad[..., None, None, :]  # ∂D_ij/∂q_k
    # Christoffel symbols c_ijk = ½(∂D_ij/∂q_k + ∂D_ik/∂q_j − ∂D_jk/∂q_i)
    chris = 0.5 * (dd + np.swapaxes(dd, -1, -2) - np.moveaxis(dd, -1, -3))
    hess = -(u_freqs[..., :, None] * u_freqs[..., None, :]) * u_coef[..., 0, 0, None, None]
    axes = tuple(range(n))
    lip = np.sqrt((np.abs(dd).sum(axis=axes) ** 2).sum(axis=(0, 1)))
    return np.abs(chris).sum(axis=axes), np.abs(hess).sum(axis=axes), lip
