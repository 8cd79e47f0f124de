"""What the residuals of a fit say about its intervals: whiteness, and a covariance that
holds when they are not white.

* **Whiteness**: the Ljung-Box portmanteau statistic Q = N(N + 2) Σ_{k=1}^{h} ρ̂_k²/(N − k)
  over the first h autocorrelations ρ̂_k, against χ² with h − p degrees of freedom for p
  fitted parameters (Ljung & Box, "On a measure of lack of fit in time series models",
  Biometrika 65, 1978; Ljung, *System Identification*, 2nd ed., §16.6, the residual
  analysis that tests the autocorrelation of ε).  White residuals make the Gauss-Newton
  covariance σ²(JᵀJ)⁻¹ the estimate's.
* **Heteroskedasticity and autocorrelation consistent (HAC) covariance** where they are
  not: (JᵀJ)⁻¹ S (JᵀJ)⁻¹ with S = Γ₀ + Σ_{l=1}^{L} w_l (Γ_l + Γ_lᵀ), Γ_l = Σ_k g_k g_{k−l}ᵀ,
  g_k = J_k r_k and Bartlett weights w_l = 1 − l/(L + 1) (Newey & West, "A simple,
  positive semi-definite, heteroskedasticity and autocorrelation consistent covariance
  matrix", Econometrica 55, 1987), with the bandwidth L of Andrews' AR(1) plug-in rule
  for the Bartlett kernel, L = 1.1447 (α N)^(1/3), α = 4ρ²/((1 − ρ)²(1 + ρ)²) (Andrews,
  "Heteroskedasticity and autocorrelation consistent covariance matrix estimation",
  Econometrica 59, 1991, eq. (6.4)), ρ the residuals' lag-1 autocorrelation.

A HAC covariance accounts for correlated noise; it does not remove a bias.  Residuals
that stay strongly correlated mean the model does not explain the log (unmodelled
dynamics, a wrong inter-sample assumption), and the caller then refuses to state a box.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.stats import chi2

from rled.core.validation import FloatArray

#: Level of the whiteness test.
WHITENESS_LEVEL = 0.01


@dataclass(frozen=True, kw_only=True)
class Whiteness:
    """The Ljung-Box test of one residual sequence.

    Parameters
    ----------
    statistic : float
        Q.
    lags : int
        h, the autocorrelations it sums.
    p_value : float
        P(χ²_{h−p} ≥ Q) under white residuals.
    lag1 : float
        ρ̂₁, the lag-1 autocorrelation.
    """

    statistic: float
    lags: int
    p_value: float
    lag1: float

    @property
    def white(self) -> bool:
        """Not rejected at :data:`WHITENESS_LEVEL`."""
        return self.p_value >= WHITENESS_LEVEL


def autocorrelation(r: FloatArray, lags: int) -> FloatArray:
    """ρ̂_1 … ρ̂_h of ``r`` (mean removed, normalised by the lag-0 sum), shape (h,).

    Parameters
    ----------
    r : ndarray, shape (N,)
        Residuals.
    lags : int
        h.
    """
    e = np.asarray(r, dtype=float) - float(np.mean(r))
    c0 = float(e @ e)
    if c0 == 0.0:
        return np.zeros(lags)
    return np.array([float(e[k:] @ e[:-k]) / c0 for k in range(1, lags + 1)])


def ljung_box(r: FloatArray, *, parameters: int = 0, lags: int | None = None) -> Whiteness:
    """The Ljung-Box test of ``r`` (module docstring).

    Parameters
    ----------
    r : ndarray, shape (N,)
        Residuals.
    parameters : int
        p, fitted parameters (degrees of freedom h − p).
    lags : int, optional
        h; default min(20, N/5) and at least p + 1.
    """
    N = int(np.size(r))
    h = lags if lags is not None else max(parameters + 1, min(20, N // 5))
    rho = autocorrelation(r, h)
    k = np.arange(1, h + 1)
    q = float(N * (N + 2) * np.sum(rho**2 / (N - k)))
    return Whiteness(
        statistic=q, lags=h, p_value=float(chi2.sf(q, h - parameters)), lag1=float(rho[0])
    )


def andrews_bandwidth(r: FloatArray) -> int:
    """L of Andrews' AR(1) rule for the Bartlett kernel (module docstring), at most N − 1.

    Parameters
    ----------
    r : ndarray, shape (N,)
        Residuals.
    """
    N = int(np.size(r))
    rho = float(np.clip(autocorrelation(r, 1)[0], -0.999, 0.999))
    alpha = 4.0 * rho**2 / ((1.0 - rho) ** 2 * (1.0 + rho) ** 2)
    return int(min(N - 1, math.ceil(1.1447 * (alpha * N) ** (1.0 / 3.0))))


def hac_covariance(J: FloatArray, r: FloatArray, bandwidth: int, *, group: int = 1) -> FloatArray:
    """The Newey-West covariance of a least-squares estimate (module docstring).

    Parameters
    ----------
    J : ndarray, shape (N, p)
        Jacobian of the residuals (the regressor of a linear fit).
    r : ndarray, shape (N,)
        Residuals at the estimate.
    bandwidth : int
        L, the last lag weighted, in time steps.
    group : int
        Rows per time step (the arm side's n joint equations of one instant): their
        scores are summed, so that correlation between joints at one time counts and
        the lags are lags in time.
    """
    g = J * np.asarray(r, dtype=float)[:, None]
    g = g.reshape(-1, group, J.shape[1]).sum(axis=1)
    S = g.T @ g
    for lag in range(1, bandwidth + 1):
        gamma = g[lag:].T @ g[:-lag]
        S += (1.0 - lag / (bandwidth + 1.0)) * (gamma + gamma.T)
    bread = np.linalg.inv(J.T @ J)
    return np.asarray(bread @ S @ bread)
