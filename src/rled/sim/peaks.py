"""True peaks of |u| and |i|: found between the output samples, not read off them.

A peak current sizes a driver and a fuse, so it must be a property of the simulated
signal whatever ``output_interval`` is.  The start of a run is where it hides: in
Section 4 the armature current peaks 6 ms after t = 0, between the first two 10 ms
samples.  Every path refines the same way (:func:`true_peaks`):

1. candidates: for each joint and quantity, the three largest local maxima of the
   sampled |signal| (end points included), each with the output intervals on both
   sides, and the first interval, where the step inputs of a set-point run act;
2. each candidate interval is resolved on 129 points by the path's own solution (dense
   output of the reference solver; a re-integration of the same compiled kernels from
   the interval's state; the held voltage of the sampled loop), then 33 more points
   between each of the three largest local maxima of those and its neighbour (the
   step found by :func:`candidate_intervals` again) that is within 1 % of the best
   value so far, a resolution of 1/4096 of the interval;
3. the peak is the largest of the samples and the refined values.

Where a re-integration fails (LSODA out of steps in a current limit's chatter), that
interval's samples stand, and the interval is named in :attr:`Peaks.unresolved`: there
the peak is only a lower bound of the signal's.

Smooth local maxima inside an interval are caught to second order in that resolution.
A spike narrower than 1/128 of an output interval that leaves no trace on the 129
points can still be missed; shorten ``output_interval`` for such a plant.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from rled.core.validation import FloatArray, immutable

#: Points of the first refinement level (an interval) and of the zoom (two of its steps).
POINTS, ZOOM = 129, 33
#: A fine-grid local maximum this far (relative) below the best value found is not
#: zoomed on: between two of 129 points a smooth signal cannot rise by that much.
MARGIN = 0.01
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
    unresolved : ndarray, shape (k,)
        Start times [s] of the output intervals whose refinement failed (module
        docstring): there the samples stand, so a peak in one of them may be higher
        than reported.  Empty where every candidate interval was resolved.
    """

    voltage: FloatArray
    current: FloatArray
    voltage_time: FloatArray
    current_time: FloatArray
    unresolved: FloatArray = field(default_factory=lambda: np.zeros(0))

    def __post_init__(self) -> None:
        for key in ("voltage", "current", "voltage_time", "current_time", "unresolved"):
            object.__setattr__(self, key, immutable(getattr(self, key)))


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


def intervals_to_refine(voltage: FloatArray, current: FloatArray) -> list[int]:
    """The candidate intervals of both quantities (step 1), sorted.

    Parameters
    ----------
    voltage, current : ndarray, shape (T, n)
        The sampled signals.
    """
    return sorted(
        set(candidate_intervals(np.abs(voltage))) | set(candidate_intervals(np.abs(current)))
    )


def true_peaks(
    t: FloatArray,
    voltage: FloatArray,
    current: FloatArray,
    segment: Segment,
    level1: Callable[[int], tuple[FloatArray, FloatArray, FloatArray]] | None = None,
) -> Peaks:
    """Peaks of |u| and |i| refined between samples (module docstring).

    Parameters
    ----------
    t : ndarray, shape (T,)
        Sample times [s].
    voltage, current : ndarray, shape (T, n)
        The sampled signals.
    segment : callable
        The path's solution between samples (:data:`Segment`).
    level1 : callable, optional
        ``level1(k)``: the first level of interval k, when the path has computed it
        already (a compiled batch does it for all its loops at once); else ``segment``.
    """
    signals = [np.abs(voltage), np.abs(current)]
    best = [s.max(axis=0) for s in signals]
    when = [t[s.argmax(axis=0)] for s in signals]
    intervals = intervals_to_refine(voltage, current)
    done: dict[tuple[int, float, float], tuple[FloatArray, FloatArray, FloatArray]] = {}
    failed: set[int] = set()

    def cached(
        k: int, ta: float, tb: float, count: int
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        if (k, ta, tb) not in done:
            done[k, ta, tb] = segment(k, ta, tb, count)
        return done[k, ta, tb]

    def lost(values: list[FloatArray], k: int) -> None:
        if np.isneginf(values[0]).all():  # :func:`unresolved`'s mark
            failed.add(k)

    for k in intervals:
        if level1 is None:
            times, *fine = cached(k, float(t[k]), float(t[k + 1]), POINTS)
        else:
            times, *fine = level1(k)
        lost(fine, k)
        for q in range(2):
            for j in range(fine[q].shape[1]):
                # zoom on each of the largest local maxima of the fine grid: an interval
                # can hold a narrow spike and a broad hump (the PUMA 560's start)
                for b in candidate_intervals(fine[q][:, j : j + 1], count=CANDIDATES):
                    if max(fine[q][b, j], fine[q][b + 1, j]) < (1.0 - MARGIN) * best[q][j]:
                        continue  # 1/128 of an interval from the peak: a zoom cannot win
                    zoom_t, *zoom = cached(k, float(times[b]), float(times[b + 1]), ZOOM)
                    lost(zoom, k)
                    values = np.concatenate((fine[q][:, j], zoom[q][:, j]))
                    at = np.concatenate((times, zoom_t))
                    m = int(np.argmax(values))
                    if values[m] > best[q][j]:
                        best[q][j], when[q][j] = values[m], at[m]
    return Peaks(voltage=best[0], current=best[1], voltage_time=when[0], current_time=when[1],
                 unresolved=t[sorted(failed)])  # fmt: skip
