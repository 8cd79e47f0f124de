"""An identification experiment: a multisine voltage table, simulated before it is run.

Eq. (1), L di/dt + R i + K_b q̇ = u, separates L, R and K_b only if the data hold
current changes on the electrical time scale L/R (for L), slow currents (for R) and
motion (for K_b).  The table is a multisine per joint (Pintelon & Schoukens, *System
Identification: A Frequency Domain Approach*, 2nd ed., 2012, Ch. 5): sines at
log-spaced frequencies from ``band[0]`` to ``band[1]``, each a whole number of periods
of the record, interleaved so that no two joints share a frequency, with random
phases from ``seed``, scaled to peak at ``amplitude``.  The default band runs from
0.2 Hz (motion) to twice the fastest electrical corner 1/(2π L/R), below a quarter of
the sample rate.

The table is open loop (the driver plays it as a zero-order hold, whatever the robot
does): :func:`experiment` simulates it on the scenario's plant first and reports the
peaks against the actuator limits and the largest joint excursion.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rled.control.playback import Playback
from rled.core.errors import ParameterError
from rled.core.validation import FloatArray, positive_integer, scalar
from rled.sim.api import simulate
from rled.sim.options import check_output_size
from rled.sim.scenario import Scenario
from rled.sim.trajectory import Trajectory


def multisine(
    n: int,
    sample_time: float,
    duration: float,
    amplitude: FloatArray,
    band: tuple[float, float],
    components: int = 24,
    seed: int = 0,
) -> FloatArray:
    """The voltage table, shape (K, n), K = duration / T rows [V].

    Parameters
    ----------
    n : int
        Joints.
    sample_time : float
        T [s].
    duration : float
        Record length [s].
    amplitude : ndarray, shape (n,)
        Peak |u| per joint [V].
    band : tuple of float
        Lowest and highest frequency [Hz].
    components : int
        Sines per joint.
    seed : int
        Seed of the phases.
    """
    rows = round(duration / sample_time)
    f0 = 1.0 / (rows * sample_time)  # the record's frequency resolution
    bins = np.unique(
        np.round(np.geomspace(band[0], band[1], components * n) / f0).astype(int).clip(1)
    )
    if bins.size < n * 2:
        raise ParameterError(
            f"--duration {duration:g} s is too short for the band {band[0]:g}-{band[1]:g} Hz: "
            f"{bins.size} distinct frequencies for {n} joints"
        )
    rng = np.random.default_rng(seed)
    t = sample_time * np.arange(rows)
    table = np.empty((rows, n))
    for j in range(n):
        mine = bins[j::n]
        phase = rng.uniform(0.0, 2.0 * np.pi, mine.size)
        u = np.sin(2.0 * np.pi * f0 * np.outer(t, mine) + phase).sum(axis=1)
        table[:, j] = amplitude[j] * u / np.abs(u).max()
    return table


@dataclass(frozen=True, kw_only=True)
class Experiment:
    """A voltage table and its simulated response.

    Parameters
    ----------
    sample_time : float
        T [s].
    voltages : ndarray, shape (K, n)
        The table [V].
    band : tuple of float
        Its frequency band [Hz].
    predicted : Trajectory
        The scenario's plant under the table, sampled every T.
    peak_voltage, peak_current, excursion : ndarray, shape (n,)
        max |u| [V], max |i| [A] and max |q − q(0)| [rad] of the prediction.
    problems : tuple of str
        Limits the prediction breaks (empty: it stays within them).
    """

    sample_time: float
    voltages: FloatArray
    band: tuple[float, float]
    predicted: Trajectory
    peak_voltage: FloatArray
    peak_current: FloatArray
    excursion: FloatArray
    problems: tuple[str, ...]


def experiment(
    sc: Scenario,
    *,
    sample_time: float = 1e-3,
    duration: float = 20.0,
    amplitude: float | None = None,
    band: tuple[float, float] | None = None,
    max_excursion: float = 1.0,
    seed: int = 0,
) -> Experiment:
    """Design the table for ``sc``'s robot and simulate it on its plant.

    Parameters
    ----------
    sc : Scenario
        The robot, its motors and limits, its initial state (the experiment starts there).
    sample_time : float
        T of the table [s].
    duration : float
        Length [s].
    amplitude : float, optional
        Peak |u| per joint [V] (default: 30 % of ``motors.voltage_limit``, else 12 V).
    band : tuple of float, optional
        Frequency band [Hz] (default: module docstring).
    max_excursion : float
        Largest |q − q(0)| allowed [rad].
    seed : int
        Seed of the phases.
    """
    T = scalar("--sample-time", sample_time)
    duration = scalar("--duration", duration)
    positive_integer("rows", round(duration / T))
    check_output_size(duration, T, names=("--duration", "--sample-time"))
    plant = sc.plant
    n = plant.n
    limit = plant.voltage_limit
    if amplitude is None:
        peak = 0.3 * np.asarray(limit, dtype=float) if limit is not None else np.full(n, 12.0)
    else:
        peak = np.full(n, scalar("--amplitude", amplitude))
    if band is None:
        corner = float((plant.drives.resistance / plant.drives.inductance).max()) / (2 * np.pi)
        band = (0.2, min(2.0 * corner, 0.25 / T))
    lo, hi = (scalar("--band", f) for f in band)
    if not lo < hi <= 0.5 / T:
        raise ParameterError(
            f"--band must satisfy 0 < low < high ≤ the Nyquist frequency {0.5 / T:g} Hz; "
            f"got {lo:g}, {hi:g}"
        )
    table = multisine(n, T, duration, peak, (lo, hi), seed=seed)
    law = Playback(voltages=table, sample_time=T)
    predicted = simulate(
        plant, law, sc.initial_state, duration=duration - T, output_interval=T,
        solver=sc.solver,
    )  # fmt: skip
    q0 = sc.initial_state[n : 2 * n]
    peaks = predicted.peaks  # the signal's own peaks where the path tracks them
    peak_u = np.abs(predicted.voltage).max(axis=0) if peaks is None else peaks.voltage
    peak_i = np.abs(predicted.current).max(axis=0) if peaks is None else peaks.current
    excursion = np.abs(predicted.q - q0).max(axis=0)
    problems = []
    # the driver holds |i| at its limit, so the prediction reaches it rather than passing
    # it; a log clipped there does not follow eq. (1)
    if plant.current_limit is not None and np.any(peak_i >= (1 - 1e-6) * plant.current_limit):
        problems.append(
            f"peak current {np.round(peak_i, 3).tolist()} A reaches motors.current_limit "
            f"{np.asarray(plant.current_limit).tolist()} A (the driver would clip it)"
        )
    if np.any(excursion > max_excursion):
        problems.append(
            f"joint excursion {np.round(excursion, 3).tolist()} rad exceeds --max-excursion "
            f"{max_excursion:g} rad"
        )
    return Experiment(
        sample_time=T, voltages=table, band=(lo, hi), predicted=predicted,
        peak_voltage=peak_u, peak_current=peak_i, excursion=excursion,
        problems=tuple(problems),
    )  # fmt: skip
