"""The residual analysis of identification, against what it claims: a test whose level is
its false-alarm rate on white noise, and a covariance whose standard errors are the
sampling spread of the estimate, measured over replications."""

from __future__ import annotations

import numpy as np
from scipy.stats import chi2

from rled.analysis.identify.residuals import (
    andrews_bandwidth,
    autocorrelation,
    hac_covariance,
    ljung_box,
)


def ar1(rng: np.random.Generator, rho: float, size: int) -> np.ndarray:
    """e_k = ρ e_k−1 + w_k, w white, started in its stationary law."""
    w = rng.normal(size=size)
    e = np.empty(size)
    e[0] = w[0] / np.sqrt(1.0 - rho**2)
    for k in range(1, size):
        e[k] = rho * e[k - 1] + w[k]
    return e


def test_the_statistic_is_its_definition(rng: np.random.Generator) -> None:
    """Q = N(N + 2) Σ ρ̂_k²/(N − k), with ρ̂_k written out here."""
    r = rng.normal(size=300)
    e = r - r.mean()
    rho = [np.sum(e[k:] * e[:-k]) / np.sum(e * e) for k in range(1, 11)]
    q = 300 * 302 * sum(p**2 / (300 - k) for k, p in enumerate(rho, start=1))
    found = ljung_box(r, parameters=2, lags=10)
    assert abs(found.statistic - q) < 1e-9 * q
    assert abs(found.p_value - chi2.sf(q, 8)) < 1e-12
    np.testing.assert_allclose(autocorrelation(r, 10), rho, rtol=1e-12)


def test_white_noise_is_rejected_at_about_the_test_s_level() -> None:
    """400 white sequences: about 1 % rejected at the 1 % level (at most 3 %)."""
    rejected = sum(
        not ljung_box(np.random.default_rng(seed).normal(size=1000)).white for seed in range(400)
    )
    assert rejected <= 12


def test_correlated_noise_is_rejected(rng: np.random.Generator) -> None:
    assert not ljung_box(ar1(rng, 0.3, 2000)).white
    assert ljung_box(ar1(rng, 0.9, 2000)).lag1 > 0.85


def test_the_hac_errors_are_the_estimate_s_spread_where_the_white_ones_are_not() -> None:
    """y = x β + e with AR(1) noise (ρ = 0.8) and a persistent regressor: the spread of
    β̂ over 300 replications against the median standard error each formula reports."""
    rho, size = 0.8, 2000
    x = np.sin(np.linspace(0.0, 40.0, size))[:, None]
    estimates, hac, white = [], [], []
    for seed in range(300):
        rng = np.random.default_rng(seed)
        y = 2.0 * x[:, 0] + ar1(rng, rho, size)
        beta = np.linalg.lstsq(x, y, rcond=None)[0]
        r = y - x @ beta
        estimates.append(beta[0])
        hac.append(np.sqrt(hac_covariance(x, r, andrews_bandwidth(r))[0, 0]))
        white.append(np.sqrt(r @ r / (size - 1) / float(x[:, 0] @ x[:, 0])))
    spread = float(np.std(estimates))
    assert 0.75 < np.median(hac) / spread < 1.25
    assert np.median(white) / spread < 0.5  # claims twice the precision there is


def test_the_bandwidth_follows_the_correlation(rng: np.random.Generator) -> None:
    assert andrews_bandwidth(rng.normal(size=4000)) <= 3
    assert andrews_bandwidth(ar1(rng, 0.9, 4000)) > 50
