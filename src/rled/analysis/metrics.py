"""Set-point metrics of a run, for one trajectory or a batch at once.

Metrics follow the usual definitions for a set-point response:

* final error: |q_j(T) − q_dj| at the last sample [rad];
* 2 % settling time: the last time |q_j − q_dj| leaves the band of 2 % of the joint's
  step |q_dj − q_j(0)|, after which it stays inside until the end of the run (a joint
  with no step uses 2 % of the largest step of the run); ``inf`` when it is outside at
  the end.  It is found on the signal, between the samples (the cubic Hermite
  interpolant of q and q̇, :func:`rled.sim.metrics_kernel.run_metrics`), not at the
  next sample;
* peaks: max_t |u_j| [V] and max_t |i_j| [A] of the simulated signal, between the
  samples too (:mod:`rled.sim.peaks`; a hand-made trajectory without them uses its
  samples; where the path could not refine an interval, :attr:`Metrics.
  peaks_unresolved_at` names it, and the peak is a lower bound);
* overshoot: how far q_j goes past q_dj, in % of the joint's step (0 if never), on the
  same interpolant;
* electrical energy: ∫ u_j i_j dt [J] delivered to armature j, of the simulated
  signal (each path integrates it on its own solution between the samples,
  :attr:`rled.sim.trajectory.Trajectory.energy`; a hand-made trajectory without it uses
  the trapezoidal rule on its samples); negative when the motor regenerates;
* converged: every joint settled within the run.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from rled.core.errors import ParameterError
from rled.core.validation import FloatArray, scalar, vector
from rled.sim.trajectory import Trajectory

#: Relative band of the settling time (the paper's "approximately 30 seconds" is
#: read as the 2 % settling time).
SETTLING_BAND = 0.02


@dataclass(frozen=True, kw_only=True)
class Metrics:
    """Per-joint set-point metrics of a run: final error, settling time, overshoot, true
    peaks and energy (their definitions are in this module's docstring).

    Parameters
    ----------
    final_error : ndarray, shape (n,)
        |q(T) − q_d| [rad].
    settling_time : ndarray, shape (n,)
        2 % settling time [s] (``inf``: not settled).
    peak_voltage, peak_current : ndarray, shape (n,)
        max |u| [V] and max |i| [A].
    converged : bool
        Every joint settled within the run.
    overshoot : ndarray, shape (n,)
        How far q went past q_d [% of the step].
    electrical_energy : ndarray, shape (n,)
        ∫ u i dt per armature [J].
    peaks_unresolved_at : ndarray, shape (k,)
        Start times [s] of the output intervals where the peaks rest on the samples
        because their refinement failed (:attr:`rled.sim.peaks.Peaks.unresolved`);
        empty where every peak is the signal's.
    """

    final_error: FloatArray
    settling_time: FloatArray
    peak_voltage: FloatArray
    peak_current: FloatArray
    converged: bool
    overshoot: FloatArray
    electrical_energy: FloatArray
    peaks_unresolved_at: FloatArray = field(default_factory=lambda: np.zeros(0))


def metrics(traj: Trajectory, q_desired: FloatArray, *, band: float = SETTLING_BAND) -> Metrics:
    """Set-point metrics of a run towards q_d: final error, settling time, overshoot,
    true peaks and energy (:class:`Metrics`).

    Parameters
    ----------
    traj : Trajectory
        The run.
    q_desired : ndarray, shape (n,)
        Desired positions [rad].
    band : float
        Relative settling band (0.02 for the 2 % settling time).

    Raises
    ------
    ParameterError
        ``q_desired`` is not n finite angles, or ``band`` not in (0, 1).
    """
    if not isinstance(traj, Trajectory):
        raise ParameterError(
            f"metrics takes a Trajectory (what rled.simulate returns); got {type(traj).__name__}"
        )
    q_desired = vector("q_desired", q_desired, length=traj.n, sign="finite")
    band = scalar("band", band)
    if band >= 1.0:
        raise ParameterError(f"band must be below 1 (a share of the step); got {band!r}")
    p, e = traj.peaks, traj.energy
    (m,) = batch_metrics(
        traj.t, traj.q[None], traj.dq[None], traj.current[None], traj.voltage[None],
        q_desired, band=band, peaks=None if p is None else (p.voltage[None], p.current[None]),
        energy=None if e is None else e[None],
    )  # fmt: skip
    return m if p is None else replace(m, peaks_unresolved_at=p.unresolved)


def batch_metrics(
    t: FloatArray,
    q: FloatArray,
    dq: FloatArray,
    current: FloatArray,
    voltage: FloatArray,
    q_desired: FloatArray,
    *,
    band: float = SETTLING_BAND,
    peaks: tuple[FloatArray, FloatArray] | None = None,
    energy: FloatArray | None = None,
) -> list[Metrics]:
    """:func:`metrics` of S runs on one time grid at once (the Monte Carlo's batches).

    Parameters
    ----------
    t : ndarray, shape (T,)
        Sample times [s].
    q, dq, current, voltage : ndarray, shape (S, T, n)
        Positions [rad], rates [rad/s], currents [A] and applied voltages [V] of each
        run.
    q_desired : ndarray, shape (n,)
        Desired positions [rad].
    band : float
        Relative settling band.
    peaks : (ndarray, ndarray), each shape (S, n), optional
        True peak |u| and |i| between the samples (:mod:`rled.sim.peaks`; NaN where
        unknown); without them the peaks are the largest samples.
    energy : ndarray, shape (S, n), optional
        Each run's energy of the simulated signal (:attr:`rled.sim.trajectory.
        Batch.energy`; NaN where unknown); without it, the samples' trapezoid.
    """
    from rled.sim.metrics_kernel import metric_rows

    rows = metric_rows(t, q, dq, current, voltage, q_desired, band, energy)
    return from_rows(rows, peaks)


def from_rows(
    rows: FloatArray, peaks: tuple[FloatArray, FloatArray] | None = None
) -> list[Metrics]:
    """:class:`Metrics` records of S runs' metric rows.

    Parameters
    ----------
    rows : ndarray, shape (S, 6, n)
        :data:`rled.sim.metrics_kernel.FIELDS` of each run (its samples).
    peaks : (ndarray, ndarray), each shape (S, n), optional
        True peak |u| and |i| between the samples (NaN where unknown): the refined peaks
        are never below the samples, so the larger of the two is kept.
    """
    peak_u, peak_i = rows[:, 2], rows[:, 3]
    if peaks is not None:
        peak_u, peak_i = np.fmax(peak_u, peaks[0]), np.fmax(peak_i, peaks[1])
    return [
        Metrics(
            final_error=rows[s, 0],
            settling_time=rows[s, 1],
            peak_voltage=peak_u[s],
            peak_current=peak_i[s],
            converged=bool(np.all(np.isfinite(rows[s, 1]))),
            overshoot=rows[s, 4],
            electrical_energy=rows[s, 5],
        )
        for s in range(rows.shape[0])
    ]


def saturation_fraction(traj: Trajectory, limit: FloatArray) -> FloatArray:
    """Fraction of samples, per joint, at which the applied voltage sits at ±limit."""
    return np.asarray(np.mean(np.abs(traj.voltage) >= limit * (1.0 - 1e-9), axis=0))


def summary_dict(m: Metrics) -> dict[str, Any]:
    """``summary.json`` content; a settling time of ``inf`` (never settled) becomes null.

    Parameters
    ----------
    m : Metrics
        The metrics of a run.
    """
    return {
        "final_error": m.final_error.tolist(),
        "settling_time": [None if not math.isfinite(v) else float(v) for v in m.settling_time],
        "peak_voltage": m.peak_voltage.tolist(),
        "peak_current": m.peak_current.tolist(),
        "peaks_unresolved_at": m.peaks_unresolved_at.tolist(),
        "converged": m.converged,
    }
