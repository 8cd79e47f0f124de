"""The set-point metrics of sampled runs in loop form, compiled by numba.

The one definition of the metrics :mod:`rled.analysis.metrics` states in its module
docstring: :func:`rled.analysis.metrics.batch_metrics` runs it on a batch's samples,
and the compiled path's summarising kernels (:func:`rled.sim.entries.summaries`) run
it on each loop's samples as soon as that loop is integrated, so a Monte Carlo block
never holds its trajectories.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numba.extending import register_jitable

from rled.core.validation import FloatArray

#: Rows of a run's metrics (:func:`run_metrics`'s ``out``), each of shape (n,).
FIELDS = (
    "final_error", "settling_time", "peak_voltage", "peak_current", "overshoot",
    "electrical_energy",
)  # fmt: skip
#: The row of the electrical energy.
ENERGY_FIELD = FIELDS.index("electrical_energy")


#: Bisection steps of a band crossing inside one output interval (2⁻⁶⁰ of it).
BISECTIONS = 60
#: Largest |h₁₀| and |h₁₁| of the cubic Hermite basis on [0, 1] (at s = 1/3 and 2/3).
HERMITE_SLOPE = 4.0 / 27.0


@register_jitable(error_model="numpy")
def hermite(e0: float, e1: float, d0: float, d1: float, h: float) -> tuple[float, ...]:
    """Coefficients (a, b, c, d) of the cubic Hermite interpolant a s³ + b s² + c s + d,
    s ∈ [0, 1], of values e0, e1 and rates d0, d1 at the ends of an interval of length h
    (de Boor, *A Practical Guide to Splines*, 1978, Ch. IV)."""
    c = h * d0
    b = -3.0 * e0 - 2.0 * c + 3.0 * e1 - h * d1
    a = 2.0 * e0 + c - 2.0 * e1 + h * d1
    return a, b, c, e0


@register_jitable(error_model="numpy")
def _cubic(a: float, b: float, c: float, d: float, s: float) -> float:
    return ((a * s + b) * s + c) * s + d


@register_jitable(error_model="numpy")
def _stationary(a: float, b: float, c: float) -> tuple[float, float]:
    """The stationary points of the cubic in (0, 1), in order (NaN where none)."""
    r1, r2 = math.nan, math.nan
    qa, qb, qc = 3.0 * a, 2.0 * b, c
    if qa == 0.0:
        if qb != 0.0:
            r1 = -qc / qb
    else:
        disc = qb * qb - 4.0 * qa * qc
        if disc >= 0.0:
            root = math.sqrt(disc)
            x1, x2 = (-qb - root) / (2.0 * qa), (-qb + root) / (2.0 * qa)
            r1, r2 = min(x1, x2), max(x1, x2)
    if not 0.0 < r1 < 1.0:
        r1 = math.nan
    if not 0.0 < r2 < 1.0:
        r2 = math.nan
    if math.isnan(r1):
        r1, r2 = r2, math.nan
    return r1, r2


@register_jitable(error_model="numpy")
def _interval_peak(a: float, b: float, c: float, d: float, sign: float) -> float:
    """max over s ∈ [0, 1] of sign·H(s) (sign ±1), or of |H(s)| (sign 0)."""
    r1, r2 = _stationary(a, b, c)
    best = -math.inf
    for s in (0.0, 1.0, r1, r2):
        if not math.isnan(s):
            v = _cubic(a, b, c, d, s)
            best = max(best, abs(v) if sign == 0.0 else sign * v)
    return best


@register_jitable(error_model="numpy")
def _last_exit(a: float, b: float, c: float, d: float, width: float) -> float:
    """The last s ∈ [0, 1] with |H(s)| = width, where |H(1)| ≤ width < max |H|: between
    the last stationary point (or end) outside the band and the next one, H is monotone,
    so it crosses the band's edge once there; found by bisection."""
    r1, r2 = _stationary(a, b, c)
    points = (0.0, r1, r2, 1.0)
    lo, hi = 0.0, 1.0
    for k in range(3):
        s = points[k]
        if not math.isnan(s) and abs(_cubic(a, b, c, d, s)) > width:
            lo = s
            hi = 1.0
            for m in range(k + 1, 4):
                if not math.isnan(points[m]):
                    hi = points[m]
                    break
    for _ in range(BISECTIONS):
        mid = 0.5 * (lo + hi)
        if abs(_cubic(a, b, c, d, mid)) > width:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


@register_jitable(error_model="numpy")
def run_metrics(
    t: FloatArray, q: FloatArray, dq: FloatArray, current: FloatArray, voltage: FloatArray,
    q_desired: FloatArray, band: float, out: FloatArray,
) -> None:  # fmt: skip
    """The metrics of one run's samples into ``out`` (:data:`FIELDS`, shape (6, n)).

    Per joint j, with e = q_j − q_dj and the step s_j = |q_dj − q_j(t₀)|: the final error
    |e(T)|; the settling time, the last time |e| = band·s_j (a joint with no step uses the
    largest step of the run, or 1 rad; t₀ when inside throughout; ``inf`` when outside at
    the last sample); the largest sampled |u_j| and |i_j|; the overshoot,
    100·max(e·sign(q_dj − q_j(t₀)))/s_j when positive, else 0 [%]; and the electrical
    energy ∫ u_j i_j dt by the trapezoidal rule on the samples [J], which stands only
    where the path kept no energy of its own (a hand-made record): every simulation
    path integrates it on its own solution (:attr:`rled.sim.trajectory.Trajectory.
    energy`), and its callers put that in its place.

    The settling time and the overshoot are read off the signal, not the samples: between
    two samples e is the cubic Hermite interpolant of e and q̇ at both (the state holds
    q̇), whose error is at most h⁴ max|q⁗|/384 on an interval of length h (de Boor 1978,
    Ch. IV), against h for the samples alone.  An interval is examined only where the
    interpolant can leave the band, |e| bounded by max(|e₀|, |e₁|) + (4/27) h (|q̇₀| + |q̇₁|).

    Parameters
    ----------
    t : ndarray, shape (T,)
        Sample times [s].
    q, dq, current, voltage : ndarray, shape (T, n)
        Positions [rad], rates [rad/s], armature currents [A] and applied voltages [V].
    q_desired : ndarray, shape (n,)
        Desired positions [rad].
    band : float
        Relative settling band.
    out : ndarray, shape (6, n)
        Receives the metrics.
    """
    T, n = q.shape
    largest = 0.0
    for j in range(n):
        largest = max(largest, abs(q_desired[j] - q[0, j]))
    fallback = largest if largest > 0.0 else 1.0
    for j in range(n):
        step = abs(q_desired[j] - q[0, j])
        width = band * (step if step > 0.0 else fallback)
        direction = float(np.sign(q_desired[j] - q[0, j]))
        last_out, past, peak_u, peak_i, energy = -1, -math.inf, 0.0, 0.0, 0.0
        for k in range(T):
            e = q[k, j] - q_desired[j]
            if abs(e) > width:
                last_out = k
            past = max(past, e * direction)
            peak_u, peak_i = max(peak_u, abs(voltage[k, j])), max(peak_i, abs(current[k, j]))
            if k > 0:
                power = voltage[k, j] * current[k, j] + voltage[k - 1, j] * current[k - 1, j]
                energy += 0.5 * power * (t[k] - t[k - 1])
        settle = t[0]
        if last_out == T - 1:
            settle = math.inf
        else:
            for k in range(T - 2, max(last_out, 0) - 1, -1):  # the last interval it leaves
                e0, e1 = q[k, j] - q_desired[j], q[k + 1, j] - q_desired[j]
                h = t[k + 1] - t[k]
                slope = HERMITE_SLOPE * h * (abs(dq[k, j]) + abs(dq[k + 1, j]))
                reach = max(abs(e0), abs(e1)) + slope
                if k != last_out and reach <= width:
                    continue
                a, b, c, d = hermite(e0, e1, dq[k, j], dq[k + 1, j], h)
                if k == last_out or _interval_peak(a, b, c, d, 0.0) > width:
                    settle = t[k] + h * _last_exit(a, b, c, d, width)
                    break
        if direction != 0.0:
            for k in range(T - 1):
                e0, e1 = q[k, j] - q_desired[j], q[k + 1, j] - q_desired[j]
                h = t[k + 1] - t[k]
                slope = HERMITE_SLOPE * h * (abs(dq[k, j]) + abs(dq[k + 1, j]))
                reach = max(e0 * direction, e1 * direction) + slope
                if reach > past:
                    a, b, c, d = hermite(e0, e1, dq[k, j], dq[k + 1, j], h)
                    past = max(past, _interval_peak(a, b, c, d, direction))
        out[0, j] = abs(q[T - 1, j] - q_desired[j])
        out[1, j] = settle
        out[2, j], out[3, j] = peak_u, peak_i
        out[4, j] = 100.0 * past / step if direction != 0.0 and past > 0.0 else 0.0
        out[5, j] = energy


@numba.njit(cache=True, error_model="numpy")
def sampled_metrics(
    t: FloatArray, q: FloatArray, dq: FloatArray, current: FloatArray, voltage: FloatArray,
    q_desired: FloatArray, band: float, out: FloatArray,
) -> None:  # fmt: skip
    """:func:`run_metrics` of S runs on one grid: q, dq, current, voltage (S, T, n) into
    ``out`` (S, 6, n)."""
    for s in range(q.shape[0]):
        run_metrics(t, q[s], dq[s], current[s], voltage[s], q_desired, band, out[s])


def metric_rows(
    t: FloatArray, q: FloatArray, dq: FloatArray, current: FloatArray, voltage: FloatArray,
    q_desired: FloatArray, band: float, energy: FloatArray | None = None,
) -> FloatArray:  # fmt: skip
    """:func:`sampled_metrics` of S runs' samples, returned as an array (S, 6, n) of
    :data:`FIELDS`; the arguments as :func:`rled.analysis.metrics.batch_metrics`'s.
    ``energy`` (S, n), where given, is each run's energy of the simulated signal
    (:attr:`rled.sim.trajectory.Trajectory.energy`): it replaces the samples' trapezoid
    wherever it is known (not NaN)."""
    q = np.ascontiguousarray(q, dtype=float)
    rows = np.empty((q.shape[0], len(FIELDS), q.shape[2]))
    sampled_metrics(
        np.ascontiguousarray(t, dtype=float), q, np.ascontiguousarray(dq, dtype=float),
        np.ascontiguousarray(current, dtype=float),
        np.ascontiguousarray(voltage, dtype=float), np.ascontiguousarray(q_desired, dtype=float),
        float(band), rows,
    )  # fmt: skip
    if energy is not None:
        known = np.isfinite(energy)
        rows[:, ENERGY_FIELD][known] = np.asarray(energy)[known]
    return rows
