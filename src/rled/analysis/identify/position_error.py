"""The error in logged positions: its size, and the correction of the motor fit for it.

Sensor noise or an encoder's quantization in q enters the motor fit (eq. (1),
:mod:`rled.analysis.identify.motor`) through the interval rates v_k, as an input error
(errors in the variables) that an output-error fit does not model: it biases the
estimate and adds variance the fit's own covariance does not see.
:func:`position_noise` estimates its size from the positions alone; :func:`simex`
corrects the estimate for it and gives the variance it adds.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from rled.core.validation import FloatArray

#: SIMEX (:func:`simex`): the position-error variances added, in units of σ_q², and the
#: replicates per level.
SIMEX_LEVELS, SIMEX_REPLICATES = (0.5, 1.0, 1.5, 2.0), 3


def position_noise(q: FloatArray) -> float:
    """σ_q, the standard deviation of the error in logged positions [rad]: sensor noise or
    an encoder's quantization (Δ/√12), estimated from the third differences of q.

    For white errors of variance σ², Δ³q has variance 20σ², while the motion contributes
    about q⃛T³, negligible at the rates drives log; the median absolute deviation (× 1.4826)
    makes the estimate robust to the few samples where the motion does show.  The error
    enters the fit through the interval rates v_k, as an input error (errors in the
    variables) that the output-error fit does not model: where it explains much of the
    residual, the estimate is biased and the intervals may not hold.  (Taking the
    smallest change in q for an encoder step, as before, reported 168 % and 803 % on logs
    with no quantization at all.)

    Where the motion is slow against an encoder's step, most third differences are zero
    and their median says nothing; a log whose positions all lie on the lattice of its
    smallest step Δ (within 1e-6 of a step) is an encoder's, and then σ_q is at least
    Δ/√12, the error of a uniform quantizer (Widrow & Kollár, *Quantization Noise*, 2008).

    Parameters
    ----------
    q : ndarray, shape (N,)
        Logged positions [rad].
    """
    q = np.asarray(q, dtype=float)
    d3 = np.diff(q, 3)
    if d3.size == 0:
        return 0.0
    mad = 1.4826 * float(np.median(np.abs(d3 - np.median(d3)))) / math.sqrt(20.0)
    moves = np.abs(np.diff(q))
    moves = moves[moves > 0]
    if moves.size:
        quantum = float(moves.min())
        counts = q / quantum
        if np.all(np.abs(counts - np.round(counts)) < 1e-6):
            return max(mad, quantum / math.sqrt(12.0))
    return mad


def simex(
    q: FloatArray,
    T: float,
    fit: FloatArray,
    refit: Callable[[FloatArray], FloatArray],
    sigma_q: float,
    *,
    seed: int,
) -> tuple[FloatArray, FloatArray]:
    """(L, R, K_b) corrected for the error in the logged positions by simulation-
    extrapolation (SIMEX: Cook & Stefanski, "Simulation-extrapolation estimation in
    parametric measurement error models", JASA 89, 1994; Carroll, Ruppert, Stefanski &
    Crainiceanu, *Measurement Error in Nonlinear Models*, 2nd ed., 2006, Ch. 5), and the
    variance the position error adds to the estimate.

    The position error of variance σ_q² enters the interval rates as an input error that
    biases the output-error fit.  SIMEX adds more of it, white of variance λσ_q² for λ in
    :data:`SIMEX_LEVELS` (:data:`SIMEX_REPLICATES` seeded draws each), refits, and
    extrapolates the mean estimates, a quadratic in λ through λ = 0 (the fit itself), to
    λ = −1: no position error.  The quadratic extrapolant is known to under-correct a
    strongly curved bias; the caller counts the correction itself as systematic.

    The fit's own covariance treats the rates as exact, so it misses the variance the
    realised position error causes.  Stefanski & Cook's SIMEX variance ("Simulation-
    extrapolation: the measurement error jackknife", JASA 90, 1995) is the extrapolant at
    λ = −1 of τ²(λ) − s²(λ), the mean naive variance less the replicates' sample
    variance; here τ²(λ) is taken as the fit's own (the refits' barely differ), and
    s²(λ), zero at λ = 0, as linear in λ (least squares through the origin over the
    levels), so the variance to add is its slope (the spread one unit of σ_q² causes).

    Parameters
    ----------
    q : ndarray, shape (N,)
        Logged positions of one joint [rad].
    T : float
        Sample time [s].
    fit : ndarray, shape (3,)
        The fit's L [H], R [Ω], K_b [V s/rad] (λ = 0).
    refit : callable
        ``refit(v)``: (L, R, K_b) fitted with the interval rates v (N − 1,) [rad/s] in
        place of the logged ones (the motor fit, :mod:`rled.analysis.identify.motor`).
    sigma_q : float
        σ_q [rad] (:func:`position_noise`).
    seed : int
        Seed of the added errors.

    Returns
    -------
    corrected : ndarray, shape (3,)
        L [H], R [Ω], K_b [V s/rad].
    spread : ndarray, shape (3,)
        The variance to add to the fit's, per parameter (units squared).
    """
    rng = np.random.default_rng(seed)
    levels = [0.0, *SIMEX_LEVELS]
    means, spreads = [np.asarray(fit, dtype=float)], []
    for lam in SIMEX_LEVELS:
        fits = []
        for _ in range(SIMEX_REPLICATES):
            noisy = q + rng.normal(0.0, math.sqrt(lam) * sigma_q, q.shape)
            fits.append(refit(np.diff(noisy) / T))
        means.append(np.mean(fits, axis=0))
        spreads.append(np.var(fits, axis=0, ddof=1))
    coef = np.polynomial.polynomial.polyfit(levels, np.array(means), 2)  # (3, 3)
    added = np.array(SIMEX_LEVELS)
    slope = added @ np.array(spreads) / (added @ added)  # s²(λ) ≈ slope·λ
    return np.asarray(coef[0] - coef[1] + coef[2]), np.asarray(slope)
