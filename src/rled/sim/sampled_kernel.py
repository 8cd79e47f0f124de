"""The sampled-data loop compiled whole: sensors, the regulator and the held plant on
RODAS, with no Python per sample, for Proposition 1's Tustin regulator and for a played
voltage table (:class:`rled.control.playback.Playback`, an identification experiment).

Each sample t_k = kT: for Proposition 1, the encoder and the tachometer read the state
(noise drawn beforehand from the sensors' own seeded generator,
:meth:`rled.model.sensors.Sensors.noise_table`, then quantized) and
:func:`rled.control.sampled.tustin_step` gives u_k (the same function
:class:`~rled.control.sampled.SampledProposition1` runs in Python); for a table, u_k is
its row k, zero after its last row (what ``Playback.step`` returns); then the plant is
integrated over [t_k, t_{k+1}] with u_k held, by RODAS on the held loop's callbacks
(:func:`rled.sim.entries.loop`); the peaks of |u| and |i| come from its observer on
every interval (:func:`rled.sim.entries.peaks_of`). :mod:`rled.sim.zoh` is the loop in
Python, the cross-check.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba.extending import register_jitable

from rled.control import sampled
from rled.core.validation import FloatArray, IntArray
from rled.sim.entries import ENERGY, RECORD_ROWS, applied_voltage, loop, loop_args
from rled.sim.rosenbrock import COUNTS

sampled.compiled_step()  # registers the Tustin recursion for the compiled loop below

#: Status codes of the compiled loop: 0 finished; the integrator's code + 10 when an
#: interval's integration failed; diverged; the evaluation budget used up.
INTEGRATOR_OFFSET, DIVERGED, BUDGET = 10, 1, 2


@register_jitable(error_model="numpy")
def sampled_loop(
    p: FloatArray, ints: IntArray, y: FloatArray, state: FloatArray, T: float,
    k_start: int, k_stop: int, steps: int, stride: int, method: FloatArray, rtol: float,
    atol: float, max_evaluations: float, divergence_limit: float, played: int, table: FloatArray,
    rows: FloatArray, gphi_t: FloatArray, phi: FloatArray, half_eps_t: float, velocity: int,
    resolution: FloatArray, q_noise: FloatArray, dq_noise: FloatArray,
    out_x: FloatArray, out_u: FloatArray, out_theta: FloatArray, peaks: FloatArray,
    nfev: FloatArray, kern: Any,
) -> tuple[int, int]:  # fmt: skip
    """The sampled loop on the held plant's callbacks ``kern`` (module docstring).

    Runs the samples k_start ≤ k < k_stop of a run of ``steps`` intervals of T [s]
    (the last sample, k = steps, ends the run), so a caller can report progress between
    calls: ``p`` the held plant's row (:meth:`rled.sim.packing.CompiledModel.held`);
    ``method`` the constants of each interval's Rosenbrock method
    (:attr:`rled.sim.tableaus.Tableau.constants`);
    ``y`` (4n,) the held loop's state, its first 3n the plant's (i, q, q̇), and
    ``state`` (5, n) the regulator's (:func:`rled.control.sampled.tustin_step`), both
    carried from call to call; every ``stride``-th sample goes into out_x (K, 3n),
    out_u (K, n, the applied voltage) and out_theta (K, m); ``played`` 1: u_k is row k
    of ``table`` (R, n) [V], zero for k ≥ R, and the regulator's constants, the state
    and the sensors are not read (m = 0); 0: the regulator's constants as
    ``tustin_step``'s; ``resolution`` (n,) the encoder's (0: none); the noises
    (steps + 1, n) [rad], [rad/s]; ``peaks`` (6n,) as
    :data:`rled.sim.entries.RECORD_FIELDS` (peaks start at −1, the energy at 0, summed
    over the intervals) and ``nfev`` (1,) the evaluations so far, both carried.
    Returns the status and the sample it stopped at.
    """
    n, m = state.shape[1], gphi_t.shape[0]
    Y = np.empty((2, 4 * n))  # the held loop: (i, q, q̇), then the held u
    qm, dqm, u, theta = np.empty(n), np.empty(n), np.empty(n), np.empty(m)
    work = np.zeros((3, n))
    record, counts = np.zeros(RECORD_ROWS * n), np.zeros(COUNTS, dtype=np.int64)
    times = np.array([0.0, T])
    args = loop_args(p, ints, kern)
    for k in range(k_start, k_stop):
        if played:
            for j in range(n):
                u[j] = table[k, j] if k < table.shape[0] else 0.0
        else:
            for j in range(n):
                qm[j] = y[n + j] + q_noise[k, j]
                dqm[j] = y[2 * n + j] + dq_noise[k, j]
                if resolution[j] > 0.0:
                    qm[j] = resolution[j] * np.rint(qm[j] / resolution[j])
            sampled.tustin_step(qm, dqm, rows, gphi_t, phi, T, half_eps_t, velocity, state,
                                theta, u, work)  # fmt: skip
        y[3 * n :] = u
        if k % stride == 0:
            row = k // stride
            out_x[row] = y[: 3 * n]
            applied_voltage(y, args, out_u[row])
            out_theta[row] = theta
        if k == steps:
            break
        code, _ = loop(p, ints, y, times, method, rtol, atol, T, math.inf, math.inf, Y, record,
                       counts, kern)  # fmt: skip
        if code != 0:
            return INTEGRATOR_OFFSET + code, k
        nfev[0] += counts[0]
        for f in range(2):  # |u|, |i| of this interval, at times from its start
            for j in range(n):
                if record[2 * f * n + j] > peaks[2 * f * n + j]:
                    peaks[2 * f * n + j] = record[2 * f * n + j]
                    peaks[(2 * f + 1) * n + j] = k * T + record[(2 * f + 1) * n + j]
        for j in range(n):
            peaks[ENERGY * n + j] += record[ENERGY * n + j]
        big = 0.0
        for i in range(3 * n):
            big = max(big, abs(Y[1, i]))
        y[: 3 * n] = Y[1, : 3 * n]
        if not big <= divergence_limit:
            return DIVERGED, k + 1
        if nfev[0] > max_evaluations:
            return BUDGET, k
    return 0, k_stop


#: The arguments of :func:`sampled_loop`, in order.
ARGUMENTS = (
    "p", "ints", "y", "state", "T", "k_start", "k_stop", "steps", "stride", "method", "rtol",
    "atol", "max_evaluations", "divergence_limit", "played", "table", "rows", "gphi_t", "phi",
    "half_eps_t", "velocity", "resolution", "q_noise", "dq_noise", "out_x", "out_u", "out_theta",
    "peaks", "nfev", "kern",
)  # fmt: skip
