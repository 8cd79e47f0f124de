"""The motor side of identification: L, R and K_b of eq. (1) per joint, with intervals.

Eq. (1), L di/dt + R i + K_b q̇ = u, with u held over each sample interval (the driver's
zero-order hold), integrates exactly to

    i_k+1 = a i_k + β u_k − (K_b/L) ∫₀ᵀ e^(−(T−s)R/L) q̇(t_k + s) ds,
    a = exp(−R T/L),   β = (1 − a)/R,

and the integral is taken with q̇ linear over the interval, from the interval's mean
rate v_k = (q_k+1 − q_k)/T (exact from positions) and the central difference of those
(:func:`predict`; no differentiation filter).

The estimate is **output error**: the current this recursion predicts from u and q
alone, started at a fitted i₀, is fitted to the measured current by nonlinear least
squares (``scipy.optimize.least_squares``), in (log L, log R, K_b, i₀).  Measurement
noise on i then enters only the output, so the estimate is consistent (an
equation-error fit with the noisy i_k as regressor would be biased towards a = 0).  A
linear equation-error fit of the same recursion gives the starting point.

Intervals: the Gauss-Newton covariance σ² (JᵀJ)⁻¹, σ² from the residuals, and Student's
t quantiles.  The confidence is simultaneous: each of the 3n parameters gets level
1 − (1 − c)/(3n) (Bonferroni), so the whole box holds every true value with
probability at least c.

Assumptions (what biases it): white current-sensor noise; u as applied (the driver's
output equals the command, PWM averaged); eq. (1) itself (no brush drop, no
temperature drift of R within the log); q̇ linear within an interval (error of order
K_b q⃛ T³/τ).  The error in the logged positions enters v_k as an input error, which
biases an output-error fit; where it explains over :data:`SIMEX_SHARE` of the residual,
SIMEX corrects the estimate for it (:mod:`rled.analysis.identify.position_error`:
white from sample to sample, of the size found from the positions), the correction
also widens the interval, and the variance the error adds to the estimate joins the
fit's own.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import partial
from typing import Any

import numpy as np
from scipy.optimize import least_squares
from scipy.signal import lfilter
from scipy.stats import t as student

from rled.analysis.identify.log import Log
from rled.analysis.identify.position_error import position_noise, simex
from rled.analysis.identify.residuals import andrews_bandwidth, hac_covariance, ljung_box
from rled.core.errors import ParameterError
from rled.core.validation import FloatArray

#: What u does between logged samples: held (a zero-order hold, as ``rled experiment``'s
#: tables are played and a digital loop at the logging rate applies them), or linear or
#: quadratic (a voltage that changes within the interval: a continuous or faster inner
#: loop logged at a lower rate).  A wrong choice biases the fit (a closed loop logged at
#: 1 kHz: R of joint 2 41 % high, held; 0.03 % off, linear) and leaves correlated
#: residuals.
INTER_SAMPLE = ("held", "linear", "quadratic")
#: Fewest samples per fitted parameter.
SAMPLES_PER_PARAMETER = 25
#: Largest condition number of the scaled Jacobian for which all parameters count as
#: identified.
CONDITION = 1e8
#: The position-noise share of the residual above which SIMEX corrects the fit
#: (:func:`rled.analysis.identify.position_error.simex`).
SIMEX_SHARE = 0.1


@dataclass(frozen=True, kw_only=True)
class MotorFit:
    """One joint's estimates.

    Parameters
    ----------
    inductance, resistance, back_emf : float
        L [H], R [Ω], K_b = N K_e [V s/rad].
    std : ndarray, shape (3,)
        Their standard errors, same order.
    lo, hi : ndarray, shape (3,)
        Their simultaneous confidence intervals.
    initial_current : float
        Fitted i₀ [A].
    residual_rms : float
        RMS of measured − predicted current [A].
    residual_lag1 : float
        Lag-1 autocorrelation of the residuals (near 0 for white noise; large values
        mean the model or the noise assumption does not fit).
    condition : float
        Condition number of the column-scaled Jacobian.
    position_noise_share : float
        Share of the residual variance that the error in the logged positions (σ_q of
        :func:`position_noise`: noise or quantization) explains through the back-EMF
        term: K_b² σ_q² 2β²/((1 + a) T²) over σ².  Where it is large, it is an input
        error that biases the fit and the intervals may not cover.
    predicted : ndarray, shape (N,)
        The output-error prediction of i [A].
    whiteness_p : float
        p-value of the residuals' Ljung-Box test (:mod:`.residuals`).
    inter_sample : {"held", "linear", "quadratic"}
        The inter-sample behaviour of u the fit assumed (:data:`INTER_SAMPLE`).
    systematic : ndarray, shape (3,)
        The part of each interval's half-width that is not statistical: where u changes
        between the samples (the held model fits worse than the smooth ones), the
        estimate is the quadratic model's and this is |linear − quadratic| of L, R, K_b
        (zero where u is held).
    covariance : {"white", "hac"}
        The intervals' covariance: Gauss-Newton's for white residuals, else Newey-West's.
    simex : ndarray, shape (3,)
        The errors-in-variables correction of L, R, K_b that :func:`simex` applied (zero
        where the position error explains under :data:`SIMEX_SHARE` of the residual);
        its size is also in ``systematic``.
    """

    inductance: float
    resistance: float
    back_emf: float
    std: FloatArray
    lo: FloatArray
    hi: FloatArray
    initial_current: float
    residual_rms: float
    residual_lag1: float
    condition: float
    position_noise_share: float
    predicted: FloatArray
    whiteness_p: float
    inter_sample: str
    covariance: str
    systematic: FloatArray
    simex: FloatArray


@dataclass(frozen=True, kw_only=True)
class MotorIdentification:
    """Every joint's fit.

    Parameters
    ----------
    joints : tuple of MotorFit
        Per joint.
    confidence : float
        Simultaneous confidence of the intervals.
    samples : int
        N.
    """

    joints: tuple[MotorFit, ...]
    confidence: float
    samples: int


def predict(
    theta: FloatArray, u: FloatArray, v: FloatArray, T: float, inter_sample: str = "held"
) -> FloatArray:
    """The recursion's current from (L, R, K_b, i₀), shape (N,), for u of shape (N,) and v
    of shape (N − 1,).

    The back-EMF term integrates q̇ taken linear over each interval, with slope the
    central difference of the mean rates, α_k = (v_k+1 − v_k−1)/(2T):
    ∫₀ᵀ e^(−(T−s)/τ) q̇ ds = τ(1 − a)(v_k + c α_k), c = T/(1 − a) − τ − T/2 ≈ T²/(12τ),
    τ = L/R.  The voltage term integrates u over the interval as
    :data:`INTER_SAMPLE` says: u(t_k + s) = u_k (held), u_k + (u_k+1 − u_k) s/T (linear),
    or the parabola through u_k−1, u_k, u_k+1 (quadratic); each exactly, through the
    moments m_p = ∫₀ᵀ sᵖ e^(−(T−s)/τ) ds (m₀ = τ(1 − a), m₁ = τT − τ m₀,
    m₂ = τT² − 2τ m₁), as the held value ū_k = Σ_p c_p m_p / m₀ it amounts to.

    Parameters
    ----------
    theta : ndarray, shape (4,)
        L [H], R [Ω], K_b [V s/rad], i₀ [A].
    u : ndarray, shape (N,)
        Logged voltages [V].
    v : ndarray, shape (N − 1,)
        Mean rates of the intervals [rad/s].
    T : float
        Sample time [s].
    inter_sample : {"held", "linear", "quadratic"}
        What u does between the samples.
    """
    inductance, resistance, kb, i0 = theta
    tau = inductance / resistance
    a, beta = _held(inductance, resistance, T)
    slope = np.gradient(v, T)
    c = T / -math.expm1(-T / tau) - tau - 0.5 * T
    held = u[:-1]
    if inter_sample != "held":
        m0 = tau * (1.0 - a)
        m1 = tau * T - tau * m0
        if inter_sample == "linear":
            held = held + np.diff(u) * (m1 / (m0 * T))
        else:
            before = np.concatenate([u[:1], u[:-2]])  # u_k−1 (u_0 repeated at the start)
            after = u[1:]
            m2 = tau * T * T - 2.0 * tau * m1
            b, q = (after - before) / (2.0 * T), (after - 2.0 * held + before) / (2.0 * T * T)
            held = held + (b * m1 + q * m2) / m0
    w = np.append(held - kb * (v + c * slope), 0.0)
    # i_k+1 = a i_k + β w_k from i_0: the filter's initial state is i₀ (direct form II
    # transposed, b₀ = 0), so its output is the forced response plus i₀ aᵏ
    current, _ = lfilter([0.0, beta], [1.0, -a], w, zi=[i0])
    return np.asarray(current)


def identify_motors(
    log: Log, confidence: float = 0.99, *, inter_sample: str = "auto"
) -> MotorIdentification:
    """Output-error estimates of L, R, K_b per joint (module docstring).

    Parameters
    ----------
    log : Log
        Needs currents.
    confidence : float
        Simultaneous confidence of the intervals, in (0, 1).
    inter_sample : {"auto", "held", "linear", "quadratic"}
        What u does between the logged samples (:data:`INTER_SAMPLE`); "auto" fits
        all three per joint: held where it fits best, else the quadratic estimate with
        the linear one's difference as a systematic part of each interval.

    Raises
    ------
    ParameterError
        No currents, too few samples, a bad confidence, or data that do not excite a
        joint (no voltage change, no motion, or an ill-conditioned fit).
    """
    if not 0.0 < confidence < 1.0:
        raise ParameterError(f"--confidence must lie in (0, 1); got {confidence!r}")
    if inter_sample not in ("auto", *INTER_SAMPLE):
        raise ParameterError(
            f"--inter-sample must be one of auto, {', '.join(INTER_SAMPLE)}; got {inter_sample!r}"
        )
    if log.i is None:
        raise ParameterError(
            f"{log.source}: the motor side needs the currents i1..i{log.n}; the log has none"
        )
    N, n = log.q.shape
    if N < SAMPLES_PER_PARAMETER * 4:
        raise ParameterError(
            f"{log.source}: {N} samples are too few for 4 parameters per joint; expected at "
            f"least {SAMPLES_PER_PARAMETER * 4}"
        )
    T = log.sample_time
    level = 1.0 - (1.0 - confidence) / (3 * n)
    quantile = float(student.ppf(0.5 + 0.5 * level, N - 4))
    fits = []
    for j in range(n):
        i, u = log.i[:, j], log.u[:-1, j]
        v = np.diff(log.q[:, j]) / T
        for what, signal in (("voltage", u), ("motion", v), ("current", i)):
            if np.ptp(signal) <= 1e-12 * max(1.0, float(np.abs(signal).max())):
                raise ParameterError(
                    f"{log.source}: joint {j + 1} has no {what} change: the data do not excite "
                    "it (a robot at rest?); run an excitation experiment (rled experiment)"
                )
        start = _equation_error_start(i, u, v, T, log.source, j)
        modes = INTER_SAMPLE if inter_sample == "auto" else (inter_sample,)
        found = {m: _output_error(i, log.u[:, j], v, T, start, m) for m in modes}
        # the same four parameters in each: the smallest residual is the likeliest model
        mode = min(found, key=lambda m: float(found[m].fun @ found[m].fun))
        systematic = np.zeros(3)
        if inter_sample == "auto" and mode != "held":
            # u changes between samples: the quadratic model's estimate, with the linear
            # one's difference from it as the error of the interpolation (the lower
            # order's difference bounds the higher order's error, as an embedded
            # Runge-Kutta pair's does), carried by the interval as a systematic part
            mode = "quadratic"
            systematic = np.abs(_theta(found["linear"].x) - _theta(found[mode].x))[:3]
        sol = found[mode]
        L, R = math.exp(sol.x[0]), math.exp(sol.x[1])
        jac = sol.jac * np.array([1.0 / L, 1.0 / R, 1.0, 1.0])  # d/d(L, R, K_b, i0)
        scale = np.linalg.norm(jac, axis=0)
        sv = np.linalg.svd(jac / np.where(scale > 0, scale, 1.0), compute_uv=False)
        cond = float(sv[0] / sv[-1]) if sv[-1] > 0 else math.inf
        if cond > CONDITION:
            raise ParameterError(
                f"{log.source}: joint {j + 1}: the data do not identify L, R and K_b "
                f"separately (condition number {cond:.3g}); excite it more richly "
                "(rled experiment)"
            )
        r = sol.fun
        sigma2 = float(r @ r) / (N - 4)
        whiteness = ljung_box(r, parameters=4)
        if whiteness.white:
            cov = sigma2 * np.linalg.inv(jac.T @ jac)
        else:  # correlated residuals: the white-noise formula would claim too much
            cov = hac_covariance(jac, r, andrews_bandwidth(r))
        est = np.array([L, R, sol.x[2]])
        std = np.sqrt(np.diag(cov)[:3])
        lag1 = whiteness.lag1
        sigma_q = position_noise(log.q[:, j])
        a, beta = _held(L, R, T)
        share = sol.x[2] ** 2 * sigma_q**2 * 2.0 * beta**2 / ((1.0 + a) * T**2) / sigma2
        correction = np.zeros(3)
        if share > SIMEX_SHARE:
            refit = partial(_refit, i, log.u[:, j], T, (L, R, float(sol.x[2])), mode,
                            float(sol.x[3]))  # fmt: skip
            corrected, spread = simex(log.q[:, j], T, est, refit, sigma_q, seed=j)
            correction = corrected - est
            est = corrected
            std = np.sqrt(std**2 + spread)  # the corrected estimate's variance
            systematic = systematic + np.abs(correction)
        fits.append(
            MotorFit(
                inductance=float(est[0]), resistance=float(est[1]), back_emf=float(est[2]),
                std=std, simex=correction,
                lo=est - quantile * std - systematic, hi=est + quantile * std + systematic,
                systematic=systematic,
                initial_current=float(sol.x[3]), residual_rms=float(np.sqrt(np.mean(r**2))),
                residual_lag1=lag1, condition=cond, position_noise_share=float(share),
                predicted=r + i, whiteness_p=whiteness.p_value, inter_sample=mode,
                covariance="white" if whiteness.white else "hac",
            )
        )  # fmt: skip
    return MotorIdentification(joints=tuple(fits), confidence=confidence, samples=N)


def _refit(
    i: FloatArray, u: FloatArray, T: float, start: tuple[float, float, float],
    inter_sample: str, i0: float, v: FloatArray,
) -> FloatArray:  # fmt: skip
    """(L, R, K_b) of the output-error fit with the interval rates ``v`` in place of the
    logged ones, from the fit ``start`` and its i₀ (SIMEX's refits)."""
    return _theta(_output_error(i, u, v, T, start, inter_sample, i0).x)[:3]


def _output_error(
    i: FloatArray,
    u: FloatArray,
    v: FloatArray,
    T: float,
    start: tuple[float, float, float],
    inter_sample: str,
    i0: float | None = None,
) -> Any:
    """The least-squares fit of :func:`predict` to i in (log L, log R, K_b, i₀), from
    ``start`` (L, R, K_b) and i₀ (default: the first current sample)."""

    def residual(p: FloatArray) -> FloatArray:
        return predict(_theta(p), u, v, T, inter_sample) - i

    p0 = np.array([math.log(start[0]), math.log(start[1]), start[2], i[0] if i0 is None else i0])
    return least_squares(residual, p0, method="lm", x_scale="jac")


def _theta(p: FloatArray) -> FloatArray:
    """(L, R, K_b, i₀) from the fitted (log L, log R, K_b, i₀)."""
    return np.array([math.exp(p[0]), math.exp(p[1]), p[2], p[3]])


def _held(inductance: float, resistance: float, T: float) -> tuple[float, float]:
    """a = exp(−R T/L) and β = (1 − a)/R of the interval's exact recursion."""
    a = math.exp(-resistance * T / inductance)
    return a, (1.0 - a) / resistance


def _equation_error_start(
    i: FloatArray, u: FloatArray, v: FloatArray, T: float, source: str, j: int
) -> tuple[float, float, float]:
    """(L, R, K_b) from the linear fit of i_k+1 = a i_k + β u_k − β K_b v_k (the
    starting point: the noisy i_k as a regressor biases it)."""
    A = np.column_stack([i[:-1], u, v])
    (a, beta, c), *_ = np.linalg.lstsq(A, i[1:], rcond=None)
    if not (0.0 < a < 1.0 and beta > 0.0):
        raise ParameterError(
            f"{source}: joint {j + 1}: the log does not fit eq. (1) (equation-error fit gives "
            f"a = {a:.3g}, β = {beta:.3g}; expected 0 < a < 1, β > 0): check the units and "
            "the sign of u and i"
        )
    R = (1.0 - a) / beta
    return -R * T / math.log(a), R, -c / beta
