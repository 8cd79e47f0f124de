"""The compiled path's Rosenbrock methods: every loop in numba.

A stiffly accurate Rosenbrock method of the RODAS family (:mod:`rled.sim.rosenbrock`;
RODAS5P, Steinebach's order 5(4), or RODAS, Hairer & Wanner's order 4(3):
:mod:`rled.sim.tableaus`) integrates each closed loop of a batch on its own steps,
entirely in numba, on the loop's generated kernels and their exact Jacobian
(:mod:`rled.sim.generated`) or on the law's generic ones with a forward-difference
Jacobian (:func:`rled.sim.generated.generic_module`), as ``options.kernel`` asks: a
:class:`KernelSet`.  The peaks of |u|
and |i| are tracked on its accepted steps and their dense output
(:func:`rled.sim.entries.peaks_of`), with no second integration.
"""

from __future__ import annotations

from dataclasses import dataclass
from types import ModuleType
from typing import Any

import numpy as np

from rled.core.errors import ParameterError, SimulationError
from rled.core.interrupts import check as check_interrupt
from rled.core.validation import FloatArray, IntArray
from rled.sim import generated, rosenbrock
from rled.sim.entries import ENERGY, RECORD_ROWS
from rled.sim.failures import Failure, failure
from rled.sim.metrics_kernel import FIELDS
from rled.sim.options import ROSENBROCK, SolverOptions
from rled.sim.packing import CompiledModel
from rled.sim.peaks import Peaks
from rled.sim.tableaus import Tableau
from rled.sim.trajectory import Batch, SolverStats, Summaries, peak_arrays

#: The integrator's status codes (:mod:`rled.sim.rosenbrock`) as failure kinds and details.
RODAS_FAILURES = {
    rosenbrock.DIVERGED: (Failure.DIVERGED, ""),
    rosenbrock.BUDGET: (Failure.BUDGET, ""),
    rosenbrock.STEP_UNDERFLOW: (Failure.INTEGRATOR, "Rosenbrock method: step size underflow"),
    rosenbrock.SINGULAR: (Failure.INTEGRATOR, "Rosenbrock method: singular iteration matrix"),
}


@dataclass(frozen=True, eq=False)
class KernelSet:
    """The compiled kernels one run calls: a law's generic kernels or those generated
    for its loop structure (:mod:`rled.sim.generated`), and the LU of the Rosenbrock
    methods' iteration matrix for its Jacobian's structure (:mod:`rled.sim.elimination`).

    Parameters
    ----------
    kind : {"generic", "generated"}
        Which.
    module : module
        Its kernels: ``callbacks()``, the ``kern`` the shared entry points
        (:func:`rled.sim.generated.shared_module`) take but the LU's; the generic module
        also ``lsoda_rhs`` and ``lsoda_jacobian``, a generated one ``jacobian``.
    linear : module
        The LU's ``callbacks()`` (:func:`rled.sim.generated.linear_module`): the
        structured one of a generated module's Jacobian, or, for the generic kernels,
        one that declines (the dense LU serves).
    """

    kind: str
    module: ModuleType
    linear: ModuleType

    @property
    def callbacks(self) -> tuple[Any, ...]:
        """The ``kern`` tuple (rhs, jac, voltage, exact, factor, solve) of
        :mod:`rled.sim.entries`, compiled on first use, the kernels as
        :class:`rled.sim.entries.Callback`."""
        return (*self.module.callbacks(), *self.linear.callbacks())

    @property
    def entries(self) -> Any:
        """The entry points every loop shares (``loop``, ``loops``, ``summaries``,
        ``voltages``, ``sampled``), each taking :attr:`callbacks` last, one by one."""
        return generated.shared_module()


def run_rodas(
    params: FloatArray, ints: IntArray, y0: FloatArray, t_eval: FloatArray,
    options: SolverOptions, kernels: KernelSet, tableau: Tableau,
) -> Batch:  # fmt: skip
    """S packed closed loops on a Rosenbrock method (:func:`rled.sim.entries.loops` on
    ``kernels``).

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
    kernels : KernelSet
        The entry points.
    tableau : Tableau
        The method (:data:`rled.sim.tableaus.TABLEAUS`).

    Returns
    -------
    Batch
        States, applied voltages, the peaks tracked on the integrator's own steps and
        each loop's failure; ``controller_states`` holds the raw law states under
        ``"states"`` (the caller names them).
    """
    S, n, w = y0.shape[0], int(ints[0]), y0.shape[1]
    Y = np.empty((S, t_eval.size, w))
    records = np.zeros((S, RECORD_ROWS * n))
    status = np.zeros((S, 2))
    counts = np.zeros((S, rosenbrock.COUNTS), dtype=np.int64)
    kernels.entries.loops(
        params, ints, np.ascontiguousarray(y0, dtype=float), t_eval, tableau.constants,
        options.rtol, options.atol,
        float(options.max_evaluations), options.divergence_limit, Y, records, status, counts,
        *kernels.callbacks,
    )  # fmt: skip
    check_interrupt()
    errors, peaks, energy, stats = _outcomes(status, records, counts, options, kernels, tableau)
    return Batch(
        t=t_eval,
        q=Y[:, :, n : 2 * n],
        dq=Y[:, :, 2 * n : 3 * n],
        current=Y[:, :, :n],
        voltage=voltages(Y, params, ints, n, kernels),
        controller_states={"states": Y[:, :, 3 * n :]},
        errors=errors,
        stats=stats,
        peaks=peaks,
        energy=energy,
    )


def run_summaries(
    params: FloatArray, ints: IntArray, y0: FloatArray, t_eval: FloatArray,
    options: SolverOptions, kernels: KernelSet, tableau: Tableau, q_desired: FloatArray,
    band: float,
) -> Summaries:  # fmt: skip
    """:func:`run_rodas`, each loop reduced to its set-point metrics on its samples as
    soon as it is integrated (:func:`rled.sim.entries.summaries`), keeping no
    trajectory.

    Parameters
    ----------
    params, ints, y0, t_eval, options, kernels, tableau
        As in :func:`run_rodas`.
    q_desired : ndarray, shape (n,)
        Desired positions [rad].
    band : float
        Relative settling band.
    """
    S, n = y0.shape[0], int(ints[0])
    rows = np.empty((S, len(FIELDS), n))
    records = np.zeros((S, RECORD_ROWS * n))
    status = np.zeros((S, 2))
    counts = np.zeros((S, rosenbrock.COUNTS), dtype=np.int64)
    kernels.entries.summaries(
        params, ints, np.ascontiguousarray(y0, dtype=float), t_eval, tableau.constants,
        options.rtol, options.atol,
        float(options.max_evaluations), options.divergence_limit,
        np.array(q_desired, dtype=float), float(band), rows, records, status,
        counts, *kernels.callbacks,
    )  # fmt: skip
    check_interrupt()
    errors, peaks, _, stats = _outcomes(status, records, counts, options, kernels, tableau)
    peak_u, peak_i = peak_arrays(peaks, n)
    return Summaries(rows=rows, peak_voltage=peak_u, peak_current=peak_i,
                     peaks_unresolved=np.zeros(S, dtype=np.int64), errors=errors,
                     stats=stats)  # fmt: skip


def _outcomes(
    status: FloatArray, records: FloatArray, counts: IntArray, options: SolverOptions,
    kernels: KernelSet, tableau: Tableau,
) -> tuple[tuple[SimulationError | None, ...], tuple[Peaks | None, ...], FloatArray,
           SolverStats]:  # fmt: skip
    """Each loop's failure, peaks and energy (S, n; NaN where it failed), and the batch's
    work, from the integrator's status (S, 2), records (S, 6n, :data:`rled.sim.entries.
    RECORD_FIELDS`) and counts (S, :data:`rled.sim.rosenbrock.COUNTS`)."""
    errors: list[SimulationError | None] = []
    for code, t_stop in status:
        if code == 0:
            errors.append(None)
            continue
        kind, detail = RODAS_FAILURES[int(code)]
        errors.append(failure(kind, t=float(t_stop), path="compiled", options=options,
                              detail=detail))  # fmt: skip
    S, n = records.shape[0], records.shape[1] // RECORD_ROWS
    rec = records.reshape(S, RECORD_ROWS, n)
    peaks = tuple(
        None if e is not None
        else Peaks(voltage=rec[s, 0], voltage_time=rec[s, 1], current=rec[s, 2],
                   current_time=rec[s, 3])
        for s, e in enumerate(errors)
    )  # fmt: skip
    total = counts.sum(axis=0)
    kernel = kernels.kind
    stats = SolverStats(
        solver="compiled", integrator=tableau.name, kernel=kernel, held="",
        method=f"{tableau.describe()}, {kernel} kernel",
        rtol=options.rtol, atol=options.atol,
        nfev=int(total[rosenbrock.NFEV]), njev=int(total[rosenbrock.NJEV]),
        nlu=int(total[rosenbrock.NLU]), nlu_structured=int(total[rosenbrock.NSTRUCTURED]),
    )  # fmt: skip
    failed = np.array([e is not None for e in errors], dtype=bool)
    energy = np.where(failed[:, None], np.nan, rec[:, ENERGY])
    return tuple(errors), peaks, energy, stats


def voltages(
    states: FloatArray, params: FloatArray, ints: IntArray, n: int, kernels: KernelSet,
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
    kernels : KernelSet
        The entry points.
    """
    u = np.empty((*states.shape[:2], n))
    kernels.entries.voltages(np.ascontiguousarray(states), params, ints, u, *kernels.callbacks)
    return u


def resolved_method(options: SolverOptions, model: CompiledModel) -> tuple[str, KernelSet]:
    """The integrator these loops run and the kernel set it calls: ``options.method``
    when named; otherwise RODAS5P where the generated kernels apply (or ``options.kernel``
    is "generic"), else LSODA; the generated kernels where ``options.kernel`` allows and
    the loop traces, else the law's generic ones.

    Parameters
    ----------
    options : SolverOptions
        The run's options.
    model : CompiledModel
        The packed loops.
    """
    module = None
    params, ints, width, law = model.params, model.ints, model.width, model.kernel
    if options.kernel != "generic" and options.method in (None, *ROSENBROCK):
        any_size = options.kernel == "generated"
        module = generated.loop_module(law, params, ints, width, any_size=any_size)
        if module is None and any_size and not generated.traceable(law, params, ints, width):
            raise ParameterError(
                f"{options.prefix}kernel = 'generated': this loop cannot be generated (a "
                "voltage or current limit is a branch on the state); set it to 'auto' or "
                "'generic'"
            )
    found = (
        KernelSet("generated", module, generated.linear_module(law, params, ints, width))
        if module is not None
        else KernelSet("generic", generated.generic_module(law), generated.linear_module())
    )  # fmt: skip
    if options.method is not None:
        return str(options.method), found
    return (ROSENBROCK[0] if module is not None or options.kernel == "generic" else "LSODA"), found
