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
K_b q⃛ T³/τ), and encoder quantization small against the motion (it enters v_k as an
input error).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares
from scipy.signal import lfilter
from scipy.stats import t as student

from rled.core.errors import ParameterError
from rled.core.validation import FloatArray
from rled.io.logs import Log

#: Fewest samples per fitted parameter.
SAMPLES_PER_PARAMETER = 25
#: Largest condition number of the scaled Jacobian for which all parameters count as
#: identified.
CONDITION = 1e8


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
    quantization_share : float
        Share of the residual variance that the log's position quantization (step Δ,
        the smallest non-zero position change) explains through the back-EMF term:
        K_b² (Δ²/12) 2β²/((1 + a) T²) over σ².  Where it is large, quantization is an
        input error that biases the fit and the intervals may not cover.
    predicted : ndarray, shape (N,)
        The output-error prediction of i [A].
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
    quantization_share: float
    predicted: FloatArray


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


def predict(theta: FloatArray, u: FloatArray, v: FloatArray, T: float) -> FloatArray:
    """The recursion's current from (L, R, K_b, i₀), shape (N,) for u, v of shape (N − 1,).

    The back-EMF term integrates q̇ taken linear over each interval, with slope the
    central difference of the mean rates, α_k = (v_k+1 − v_k−1)/(2T):
    ∫₀ᵀ e^(−(T−s)/τ) q̇ ds = τ(1 − a)(v_k + c α_k), c = T/(1 − a) − τ − T/2 ≈ T²/(12τ),
    τ = L/R.

    Parameters
    ----------
    theta : ndarray, shape (4,)
        L [H], R [Ω], K_b [V s/rad], i₀ [A].
    u, v : ndarray, shape (N − 1,)
        Held voltages [V] and mean rates [rad/s] of the intervals.
    T : float
        Sample time [s].
    """
    inductance, resistance, kb, i0 = theta
    tau = inductance / resistance
    a, beta = _held(inductance, resistance, T)
    slope = np.gradient(v, T)
    c = T / -math.expm1(-T / tau) - tau - 0.5 * T
    w = np.append(u - kb * (v + c * slope), 0.0)
    forced = lfilter([0.0, beta], [1.0, -a], w)
    return np.asarray(forced + i0 * a ** np.arange(w.size))


def quantization_step(q: FloatArray) -> float:
    """The step Δ of a quantized position signal, or 0 where it is not quantized.

    The smallest change between samples is a candidate; the signal is quantized with
    that step when every change is a whole multiple of it (to 1e-3 of a step, the
    rounding of the logged decimals).  A smooth signal's changes are not: taking its
    smallest change for Δ (as before) reported quantization explaining 168 % and 803 %
    of the residual of logs that had none.

    Parameters
    ----------
    q : ndarray, shape (N,)
        Logged positions [rad].
    """
    steps = np.abs(np.diff(q))
    steps = steps[steps > 0]
    if steps.size == 0:
        return 0.0
    delta = float(steps.min())
    ratio = steps / delta
    return delta if bool(np.all(np.abs(ratio - np.rint(ratio)) < 1e-3)) else 0.0


def identify_motors(log: Log, confidence: float = 0.99) -> MotorIdentification:
    """Output-error estimates of L, R, K_b per joint (module docstring).

    Parameters
    ----------
    log : Log
        Needs currents.
    confidence : float
        Simultaneous confidence of the intervals, in (0, 1).

    Raises
    ------
    ParameterError
        No currents, too few samples, a bad confidence, or data that do not excite a
        joint (no voltage change, no motion, or an ill-conditioned fit).
    """
    if not 0.0 < confidence < 1.0:
        raise ParameterError(f"--confidence must lie in (0, 1); got {confidence!r}")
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

        def residual(
            p: FloatArray, i: FloatArray = i, u: FloatArray = u, v: FloatArray = v
        ) -> FloatArray:
            theta = np.array([math.exp(p[0]), math.exp(p[1]), p[2], p[3]])
            return predict(theta, u, v, T) - i

        p0 = np.array([math.log(start[0]), math.log(start[1]), start[2], i[0]])
        sol = least_squares(residual, p0, method="lm", x_scale="jac")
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
        cov = sigma2 * np.linalg.inv(jac.T @ jac)
        est = np.array([L, R, sol.x[2]])
        std = np.sqrt(np.diag(cov)[:3])
        lag1 = float(np.corrcoef(r[:-1], r[1:])[0, 1])
        delta = quantization_step(log.q[:, j])
        a, beta = _held(L, R, T)
        share = sol.x[2] ** 2 * delta**2 / 12.0 * 2.0 * beta**2 / ((1.0 + a) * T**2) / sigma2
        fits.append(
            MotorFit(
                inductance=L, resistance=R, back_emf=float(sol.x[2]), std=std,
                lo=est - quantile * std, hi=est + quantile * std,
                initial_current=float(sol.x[3]), residual_rms=float(np.sqrt(np.mean(r**2))),
                residual_lag1=lag1, condition=cond, quantization_share=float(share),
                predicted=r + i,
            )
        )  # fmt: skip
    return MotorIdentification(joints=tuple(fits), confidence=confidence, samples=N)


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
