"""The set-point metrics of sampled runs in loop form, compiled by numba.

The one definition of the metrics :mod:`rled.analysis.metrics` states in its module
docstring: :func:`rled.analysis.metrics.batch_metrics` runs it on a batch's samples,
and the compiled path's summarising kernels (:func:`rled.sim.entries.summaries_of`) run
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


@register_jitable(error_model="numpy")
def run_metrics(
    t: FloatArray, q: FloatArray, current: FloatArray, voltage: FloatArray,
    q_desired: FloatArray, band: float, out: FloatArray,
) -> None:  # fmt: skip
    """The metrics of one run's samples into ``out`` (:data:`FIELDS`, shape (6, n)).

    Per joint j, with e = q_j − q_dj and the step s_j = |q_dj − q_j(t₀)|: the final error
    |e(T)|; the settling time, the first sample time after which |e| ≤ band·s_j to the
    end (a joint with no step uses the largest step of the run, or 1 rad; ``inf`` when
    outside the band at the last sample); the largest sampled |u_j| and |i_j|; the
    overshoot, 100·max(e·sign(q_dj − q_j(t₀)))/s_j when positive, else 0 [%]; and the
    electrical energy ∫ u_j i_j dt by the trapezoidal rule [J].

    Parameters
    ----------
    t : ndarray, shape (T,)
        Sample times [s].
    q, current, voltage : ndarray, shape (T, n)
        Positions [rad], armature currents [A] and applied voltages [V].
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
        out[0, j] = abs(q[T - 1, j] - q_desired[j])
        out[1, j] = t[0] if last_out < 0 else (math.inf if last_out == T - 1 else t[last_out + 1])
        out[2, j], out[3, j] = peak_u, peak_i
        out[4, j] = 100.0 * past / step if direction != 0.0 and past > 0.0 else 0.0
        out[5, j] = energy


@numba.njit(cache=True, error_model="numpy")
def sampled_metrics(
    t: FloatArray, q: FloatArray, current: FloatArray, voltage: FloatArray,
    q_desired: FloatArray, band: float, out: FloatArray,
) -> None:  # fmt: skip
    """:func:`run_metrics` of S runs on one grid: q, current, voltage (S, T, n) into
    ``out`` (S, 6, n)."""
    for s in range(q.shape[0]):
        run_metrics(t, q[s], current[s], voltage[s], q_desired, band, out[s])


def metric_rows(
    t: FloatArray, q: FloatArray, current: FloatArray, voltage: FloatArray,
    q_desired: FloatArray, band: float,
) -> FloatArray:  # fmt: skip
    """:func:`sampled_metrics` of S runs' samples, returned as an array (S, 6, n) of
    :data:`FIELDS`; the arguments as :func:`rled.analysis.metrics.batch_metrics`'s."""
    q = np.ascontiguousarray(q, dtype=float)
    rows = np.empty((q.shape[0], len(FIELDS), q.shape[2]))
    sampled_metrics(
        np.ascontiguousarray(t, dtype=float), q, np.ascontiguousarray(current, dtype=float),
        np.ascontiguousarray(voltage, dtype=float), np.ascontiguousarray(q_desired, dtype=float),
        float(band), rows,
    )  # fmt: skip
    return rows
