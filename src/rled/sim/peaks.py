"""True peaks of |u| and |i|: found between the output samples, not read off them.

A peak current sizes a driver and a fuse, so it must be a property of the simulated
signal whatever ``output_interval`` is.  The start of a run is where it hides: in
Section 4 the armature current peaks 6 ms after t = 0, between the first two 10 ms
samples.  Every path refines the same way (:func:`true_peaks`):

1. candidates: for each joint and quantity, the three largest local maxima of the
   sampled |signal| (end points included), each with the output intervals on both
   sides, and the first interval, where the step inputs of a set-point run act;
2. each candidate interval is resolved on 33 points by the path's own solution (dense
   output of the reference solver; a re-integration of the same compiled kernels from
   the interval's state; the held voltage of the sampled loop), then 33 more points
   around the best of them, a resolution of 1/512 of the interval;
3. the peak is the largest of the samples and the refined values.

Smooth local maxima inside an interval are caught to second order in that resolution
(0.03 % for the Section 4 current spike at a 50 ms output interval).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from rled.core.validation import FloatArray

#: Points per refinement level.
POINTS = 33
#: Sampled local maxima refined per joint and quantity.
CANDIDATES = 3

#: ``segment(k, ta, tb, count)`` -> (times (count,), |u| (count, n), |i| (count, n)) on
#: [ta, tb] inside output interval k (between samples k and k + 1).
Segment = Callable[[int, float, float, int], tuple[FloatArray, FloatArray, FloatArray]]


@dataclass(frozen=True, kw_only=True)
class Peaks:
    """max_t |u_j| and max_t |i_j| of the simulated signal, and when.

    Parameters
    ----------
    voltage, current : ndarray, shape (n,)
        Peak |u| [V] and peak |i| [A].
    voltage_time, current_time : ndarray, shape (n,)
        The times they occur [s].
    """

    voltage: FloatArray
    current: FloatArray
    voltage_time: FloatArray
    current_time: FloatArray


def unresolved(count: int, n: int) -> tuple[FloatArray, FloatArray]:
    """What a segment returns where its integration failed: −inf, so the samples stand."""
    return np.full((count, n), -np.inf), np.full((count, n), -np.inf)


def candidate_intervals(values: FloatArray, count: int = CANDIDATES) -> list[int]:
    """Output intervals to refine for one sampled |signal| (module docstring, step 1).

    Parameters
    ----------
    values : ndarray, shape (T, n)
        |signal| at the samples.
    count : int
        Local maxima kept per joint.
    """
    T = values.shape[0]
    out = {0} if T > 1 else set()
    padded = np.vstack((np.full((1, values.shape[1]), -np.inf), values,
                        np.full((1, values.shape[1]), -np.inf)))  # fmt: skip
    local = (padded[1:-1] >= padded[:-2]) & (padded[1:-1] >= padded[2:])
    for j in range(values.shape[1]):
        idx = np.flatnonzero(local[:, j])
        top = idx[np.argsort(-values[idx, j], kind="stable")[:count]]
        for k in top:
            out |= {int(k) - 1, int(k)}
    return sorted(k for k in out if 0 <= k < T - 1)


def true_peaks(t: FloatArray, voltage: FloatArray, current: FloatArray, segment: Segment) -> Peaks:
    """Peaks of |u| and |i| refined between samples (module docstring).

    Parameters
    ----------
    t : ndarray, shape (T,)
        Sample times [s].
    voltage, current : ndarray, shape (T, n)
        The sampled signals.
    segment : callable
        The path's solution between samples (:data:`Segment`).
    """
    signals = [np.abs(voltage), np.abs(current)]
    best = [s.max(axis=0) for s in signals]
    when = [t[s.argmax(axis=0)] for s in signals]
    intervals = sorted(set(candidate_intervals(signals[0])) | set(candidate_intervals(signals[1])))
    done: dict[tuple[int, float, float], tuple[FloatArray, FloatArray, FloatArray]] = {}

    def cached(k: int, ta: float, tb: float) -> tuple[FloatArray, FloatArray, FloatArray]:
        if (k, ta, tb) not in done:
            done[k, ta, tb] = segment(k, ta, tb, POINTS)
        return done[k, ta, tb]

    for k in intervals:
        times, *fine = cached(k, float(t[k]), float(t[k + 1]))
        for q in range(2):
            for j in range(fine[q].shape[1]):
                b = int(np.argmax(fine[q][:, j]))
                ta, tb = times[max(b - 1, 0)], times[min(b + 1, POINTS - 1)]
                zoom_t, *zoom = cached(k, float(ta), float(tb))
                values = np.concatenate((fine[q][:, j], zoom[q][:, j]))
                at = np.concatenate((times, zoom_t))
                m = int(np.argmax(values))
                if values[m] > best[q][j]:
                    best[q][j], when[q][j] = values[m], at[m]
    return Peaks(voltage=best[0], current=best[1], voltage_time=when[0], current_time=when[1])
