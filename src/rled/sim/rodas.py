"""The compiled path's RODAS: every loop in numba.

RODAS (:mod:`rled.sim.rosenbrock`, Hairer & Wanner's stiffly accurate Rosenbrock method
of order 4(3)) integrates each closed loop of a batch on its own steps, entirely in
numba, on the loop's generated kernels and their exact Jacobian
(:mod:`rled.sim.generated`) or on the generic ones with a forward-difference Jacobian
(:func:`rled.sim.kernels.rodas_batch`), as ``options.kernel`` asks.  The peaks of |u|
and |i| are tracked on its accepted steps and their dense output
(:func:`rled.sim.kernels.peaks_of`), with no second integration.
"""

from __future__ import annotations

from types import ModuleType

import numpy as np

from rled.analysis.metrics_kernel import FIELDS
from rled.core.errors import ParameterError, SimulationError
from rled.core.interrupts import check as check_interrupt
from rled.core.validation import FloatArray
from rled.sim import generated, kernels, rosenbrock
from rled.sim.failures import Failure, failure
from rled.sim.options import SolverOptions
from rled.sim.peaks import Peaks
from rled.sim.trajectory import Batch, SolverStats, Summaries, peak_arrays

IntArray = kernels.IntArray

#: Solver name recorded in :class:`rled.sim.trajectory.SolverStats`.
METHOD = "RODAS (Hairer-Wanner order 4(3), numba, compiled)"

#: RODAS's status codes (:mod:`rled.sim.rosenbrock`) as failure kinds and details.
RODAS_FAILURES = {
    rosenbrock.DIVERGED: (Failure.DIVERGED, ""),
    rosenbrock.BUDGET: (Failure.BUDGET, ""),
    rosenbrock.STEP_UNDERFLOW: (Failure.INTEGRATOR, "RODAS: step size underflow"),
    rosenbrock.SINGULAR: (Failure.INTEGRATOR, "RODAS: singular iteration matrix"),
}


def run_rodas(
    params: FloatArray, ints: IntArray, y0: FloatArray, t_eval: FloatArray,
    options: SolverOptions, module: ModuleType | None = None,
) -> Batch:  # fmt: skip
    """S packed closed loops on RODAS (:func:`rled.sim.kernels.rodas_batch`).

    Parameters
    ----------
    params, ints : ndarray
        The loops' rows and structure (:class:`rled.sim.packing.CompiledModel`).
    y0 : ndarray, shape (S, w)
        Initial loop states.
    t_eval : ndarray, shape (T,)
        Output times [s].
    options : SolverOptions
        rtol, atol, max_evaluations, divergence_limit.
    module : module, optional
        The loops' generated kernels (:func:`rled.sim.generated.loop_module`); without
        it, the generic ones.

    Returns
    -------
    Batch
        States, applied voltages, the peaks tracked on the integrator's own steps and
        each loop's failure; ``controller_states`` holds the raw law states under
        ``"states"`` (the caller names them).
    """
    S, n, w = y0.shape[0], int(ints[0]), y0.shape[1]
    Y = np.empty((S, t_eval.size, w))
    records = np.zeros((S, 4 * n))
    status = np.zeros((S, 2))
    counts = np.zeros((S, 5), dtype=np.int64)
    (kernels.rodas_batch if module is None else module.batch)(
        params, ints, np.ascontiguousarray(y0, dtype=float), t_eval, options.rtol, options.atol,
        float(options.max_evaluations), options.divergence_limit, Y, records, status, counts,
    )  # fmt: skip
    check_interrupt()
    errors, peaks, stats = _outcomes(status, records, counts, options, module)
    return Batch(
        t=t_eval,
        q=Y[:, :, n : 2 * n],
        dq=Y[:, :, 2 * n : 3 * n],
        current=Y[:, :, :n],
        voltage=voltages(Y, params, ints, n, module),
        controller_states={"states": Y[:, :, 3 * n :]},
        errors=errors,
        stats=stats,
        peaks=peaks,
    )


def run_summaries(
    params: FloatArray, ints: IntArray, y0: FloatArray, t_eval: FloatArray,
    options: SolverOptions, module: ModuleType | None, q_desired: FloatArray, band: float,
) -> Summaries:  # fmt: skip
    """:func:`run_rodas`, each loop reduced to its set-point metrics on its samples as
    soon as it is integrated (:func:`rled.sim.kernels.summaries_of`), keeping no
    trajectory.

    Parameters
    ----------
    params, ints, y0, t_eval, options, module
        As in :func:`run_rodas`.
    q_desired : ndarray, shape (n,)
        Desired positions [rad].
    band : float
        Relative settling band.
    """
    S, n = y0.shape[0], int(ints[0])
    rows = np.empty((S, len(FIELDS), n))
    records = np.zeros((S, 4 * n))
    status = np.zeros((S, 2))
    counts = np.zeros((S, 5), dtype=np.int64)
    (kernels.rodas_summaries if module is None else module.summaries)(
        params, ints, np.ascontiguousarray(y0, dtype=float), t_eval, options.rtol, options.atol,
        float(options.max_evaluations), options.divergence_limit,
        np.ascontiguousarray(q_desired, dtype=float), float(band), rows, records, status,
        counts,
    )  # fmt: skip
    check_interrupt()
    errors, peaks, stats = _outcomes(status, records, counts, options, module)
    peak_u, peak_i = peak_arrays(peaks, n)
    return Summaries(
        rows=rows, peak_voltage=peak_u, peak_current=peak_i, errors=errors, stats=stats
    )


def _outcomes(
    status: FloatArray, records: FloatArray, counts: IntArray, options: SolverOptions,
    module: ModuleType | None,
) -> tuple[tuple[SimulationError | None, ...], tuple[Peaks | None, ...], SolverStats]:  # fmt: skip
    """Each loop's failure and peaks, and the batch's work, from RODAS's status (S, 2),
    peak records (S, 4n) and counts (S, 5)."""
    errors: list[SimulationError | None] = []
    for code, t_stop in status:
        if code == 0:
            errors.append(None)
            continue
        kind, detail = RODAS_FAILURES[int(code)]
        errors.append(failure(kind, t=float(t_stop), path="compiled", options=options,
                              detail=detail))  # fmt: skip
    S, n = records.shape[0], records.shape[1] // 4
    rec = records.reshape(S, 4, n)
    peaks = tuple(
        None if e is not None
        else Peaks(voltage=rec[s, 0], voltage_time=rec[s, 1], current=rec[s, 2],
                   current_time=rec[s, 3])
        for s, e in enumerate(errors)
    )  # fmt: skip
    total = counts.sum(axis=0)
    kernel = "generic" if module is None else "generated"
    stats = SolverStats(
        solver="compiled", integrator="RODAS", kernel=kernel, held="",
        method=f"{METHOD}, {kernel} kernel",
        rtol=options.rtol, atol=options.atol,
        nfev=int(total[rosenbrock.NFEV]), njev=int(total[rosenbrock.NJEV]),
        nlu=int(total[rosenbrock.NLU]),
    )  # fmt: skip
    return tuple(errors), peaks, stats


def voltages(
    states: FloatArray, params: FloatArray, ints: IntArray, n: int,
    module: ModuleType | None = None,
) -> FloatArray:  # fmt: skip
    """Applied voltages (S, T, n) of the states (S, T, w), by the kernels of (8).

    Parameters
    ----------
    states : ndarray, shape (S, T, w)
        Loop states.
    params, ints : ndarray
        The loops' rows and structure.
    n : int
        Joints.
    module : module, optional
        The loops' generated kernels (:func:`rled.sim.generated.loop_module`), if any.
    """
    u = np.empty((*states.shape[:2], n))
    run = kernels.applied_voltages if module is None else module.voltages
    run(np.ascontiguousarray(states), params, ints, u)
    return u


def resolved_method(
    options: SolverOptions, params: FloatArray, ints: IntArray, width: int
) -> tuple[str, ModuleType | None]:
    """The integrator these loops run and RODAS's generated kernels for them, if any:
    ``options.method`` when named; otherwise RODAS where the generated kernels apply (or
    ``options.kernel`` is "generic"), else LSODA.

    Parameters
    ----------
    options : SolverOptions
        The run's options.
    params, ints : ndarray
        The loops' rows and structure (:class:`rled.sim.packing.CompiledModel`).
    width : int
        State size w.
    """
    module = None
    if options.kernel != "generic" and options.method in (None, "RODAS"):
        any_size = options.kernel == "generated"
        module = generated.loop_module(params, ints, width, any_size=any_size)
        if module is None and any_size and not generated.traceable(params, ints, width):
            raise ParameterError(
                f"{options.prefix}kernel = 'generated': this loop cannot be generated (a "
                "voltage or current limit is a branch on the state); set it to 'auto' or "
                "'generic'"
            )
    if options.method is not None:
        return str(options.method), module
    return ("RODAS" if module is not None or options.kernel == "generic" else "LSODA"), module
