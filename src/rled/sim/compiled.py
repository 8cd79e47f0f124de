"""Compiled closed-loop simulation: the kernels of :mod:`rled.sim.kernels` under a
Rosenbrock method or LSODA.

**RODAS5P** (``method = "RODAS5P"``, the default) or **RODAS** (``method = "RODAS"``):
:mod:`rled.sim.rodas`, every plant of a batch on its own steps, entirely in numba, on
kernels generated for the loop (:mod:`rled.sim.generated`), peaks tracked on those
steps.

**LSODA** (``method = "LSODA"``): ODEPACK's
LSODA, the same method as the reference path's default, through
``scipy.integrate.odeint`` (which steps to every output time inside ODEPACK, measured
1.3-1.9x faster for a batch of 100 than ``scipy.integrate.ode`` called once per output
time), calling the compiled right-hand side and a compiled Jacobian (forward
differences of the same kernels, one plant's block at a time).  A batch of S plants is
one stacked system whose Jacobian is block diagonal, given to LSODA as banded
(half-bandwidth w − 1, w one plant's state size), so one Python call evaluates every
plant.  LSODA's local error test uses the weighted *max* norm (ODEPACK's STODA calls
VMNORM), so one plant's error cannot hide among many; the shared step size is the
smallest any plant needs.  Wheels only: numbalsoda (LSODA callable from numba) needs a
Fortran compiler on this Python, and explicit Runge-Kutta methods are held to tiny
steps by the loop's fast modes (−101 ± 555j 1/s in Section 4).

A plant whose state leaves ``divergence_limit`` (or turns non-finite) is frozen where it
is and reported as diverged, so the others of its batch run on; an exhausted
``max_evaluations`` budget freezes all.  The first run of a law on a fresh install
compiles (seconds; :meth:`rled.sim.plan.Path.warm` measures it), later runs load
numba's cache.  Which integrator and kernels run is decided once, by
:func:`rled.sim.plan.plan`.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import replace
from typing import Any

import numpy as np
from scipy.integrate import ODEintWarning, odeint

from rled.control.protocol import Controller
from rled.core.errors import ParameterError, SimulationError
from rled.core.interrupts import check as check_interrupt
from rled.core.validation import FloatArray
from rled.model.plant import Plant
from rled.sim.failures import Failure, failure
from rled.sim.options import SolverOptions
from rled.sim.packing import CompiledModel, laws_of
from rled.sim.peaks import POINTS, Peaks, intervals_to_refine, true_peaks, unresolved
from rled.sim.rodas import KernelSet, run_rodas, voltages
from rled.sim.tableaus import TABLEAUS
from rled.sim.trajectory import Batch, SolverStats

#: Solver name recorded in :class:`rled.sim.trajectory.SolverStats` (LSODA).
METHOD = "LSODA (odeint, compiled)"

#: Failure kinds of the kernels' status codes (0 is "running").
_STATUS_FAILURES = {1.0: Failure.DIVERGED, 2.0: Failure.BUDGET, 3.0: Failure.INTEGRATOR}


def run_batch(
    model: CompiledModel,
    y0: FloatArray,
    t_eval: FloatArray,
    *,
    options: SolverOptions,
    integrator: str,
    kernels: KernelSet,
    names: Callable[[FloatArray], Mapping[str, FloatArray]],
) -> Batch:
    """Simulate S packed closed loops as one stacked system (module docstring).

    Parameters
    ----------
    model : CompiledModel
        The loops.
    y0 : ndarray, shape (S, w)
        Initial loop states.
    t_eval : ndarray, shape (T,)
        Output times [s].
    options : SolverOptions
        rtol, atol, max_evaluations, divergence_limit.
    integrator : {"RODAS5P", "RODAS", "LSODA"}
        The integrator resolved for these loops (:func:`rled.sim.rodas.resolved_method`).
    kernels : KernelSet
        The kernels it calls (LSODA: the law's generic set).
    names : callable
        The law's ``named_states``, to name its states in the result.
    """
    S, n, w = y0.shape[0], model.n, model.width
    if integrator in TABLEAUS:
        batch = run_rodas(model.params, model.ints, y0, t_eval, options, kernels,
                          TABLEAUS[integrator])  # fmt: skip
        raw = batch.controller_states["states"]
        return replace(batch, controller_states=dict(names(raw)))
    status = np.zeros((S, 2))
    limits = np.array([options.divergence_limit, float(options.max_evaluations), 0.0])
    out = np.empty(S * w)
    args = (model.params, model.ints, status, limits, out)
    Y, energy, message, t_fail = _integrate(kernels, y0.ravel(), t_eval, args, w, options)
    check_interrupt()
    if message:
        status[status[:, 0] == 0.0] = (3.0, t_fail)
    U = voltages(Y, model.params, model.ints, n, kernels)
    errors = tuple(
        None if kind == 0.0
        else failure(_STATUS_FAILURES[kind], t=t_stop, path="compiled", options=options,
                     detail=message)
        for kind, t_stop in status
    )  # fmt: skip
    stats = SolverStats(
        solver="compiled", integrator="LSODA", kernel="", held="", method=METHOD,
        rtol=options.rtol, atol=options.atol,
        nfev=int(limits[2]),
    )  # fmt: skip
    level1 = _first_levels(kernels, model, t_eval, Y, U, errors, options)
    peaks = tuple(
        None if e is not None else _peaks(kernels, model, s, t_eval, Y, U, options, level1)
        for s, e in enumerate(errors)
    )
    check_interrupt()
    return Batch(
        t=t_eval,
        q=Y[:, :, n : 2 * n],
        dq=Y[:, :, 2 * n : 3 * n],
        current=Y[:, :, :n],
        voltage=U,
        controller_states=dict(names(Y[:, :, 3 * n :])),
        errors=errors,
        stats=stats,
        peaks=peaks,
        energy=np.where((status[:, 0] != 0.0)[:, None], np.nan, energy),
    )


def pack(plants: Sequence[Plant], controllers: Sequence[Controller]) -> CompiledModel:
    """The loops packed for the compiled kernels.

    Parameters
    ----------
    plants, controllers : sequence of Plant, Controller, length S
        The loops (every controller with a compiled form of one kernel, one n).
    """
    laws = laws_of(controllers)
    if laws is None:
        raise ParameterError("the compiled path needs controllers with compiled_law()")
    return CompiledModel.pack(plants, laws)


def initial_states(model: CompiledModel, x0: FloatArray) -> FloatArray:
    """The loops' initial states (S, w): x0 then the laws at rest.

    Parameters
    ----------
    model : CompiledModel
        The S packed loops.
    x0 : array_like, shape (3n,) or (S, 3n)
        Initial plant states (i [A], q [rad], q̇ [rad/s]).
    """
    S, n = model.params.shape[0], model.n
    x0 = np.broadcast_to(np.asarray(x0, dtype=float), (S, 3 * n))
    if not np.all(np.isfinite(x0)):
        raise ParameterError(f"initial state must be finite (i, q, dq); got {x0.tolist()}")
    y0 = np.zeros((S, model.width))
    y0[:, : 3 * n] = x0
    return y0


#: LSODA's step budget per output point when it re-integrates an interval for the true
#: peaks.  The run itself takes at most a few hundred steps an output interval; started
#: elsewhere in the chatter of a switching current limit, a re-integration can be
#: trapped at ever smaller steps, and with the run's budget (2e6 steps an output point)
#: it took 40 s for Section 4 with limits before failing.  It now fails within about
#: 0.1 s, and that interval's samples stand (:func:`rled.sim.peaks.unresolved`).
REFINE_STEPS = 20_000


def lsoda(
    found: KernelSet, y0: FloatArray, times: FloatArray, args: tuple[Any, ...], w: int,
    options: SolverOptions, mxstep: int | None = None,
) -> tuple[FloatArray, FloatArray, dict[str, Any]]:  # fmt: skip
    """``odeint`` of the stacked compiled kernels of ``found`` (a law's generic set:
    banded Jacobian of half-bandwidth w − 1), its warning silenced (every caller reads
    the message itself), with the electrical energy ∫ u_j i_j dt of each of the S loops
    integrated beside them (:func:`rled.sim.entries.batch_of`: S·n states after the
    loops', of rates u_j i_j, by LSODA's own multistep formulas on the loops' steps).

    The energy is left out of LSODA's error test (absolute tolerance 1e300), so the
    loops take the very steps they take without it (error-controlled, it made a
    switching current limit exhaust the step budget of a 1 ms hold), and the energy, a
    quadrature of the loops' states, is as accurate as they are: it agrees with the
    RODAS observer's and the reference path's to 1e-8 on Section 4.  ``args`` = (P,
    ints, status, limits, any) and y0 (S·w,): the loops'.  Returns the loops' states
    (T, S·w), the energies (T, S, n) from 0 at ``times[0]``, and ``odeint``'s info."""
    S, n = args[0].shape[0], int(args[1][0])
    N = S * w
    atol = np.concatenate((np.full(N, options.atol), np.full(S * n, 1e300)))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ODEintWarning)
        Y, info = odeint(
            found.module.lsoda_rhs, np.concatenate((y0, np.zeros(S * n))), times,
            args=(*args[:4], np.empty(N + S * n)), Dfun=found.module.lsoda_jacobian,
            rtol=options.rtol, atol=atol, ml=w - 1, mu=w - 1,
            mxstep=options.max_evaluations if mxstep is None else mxstep, full_output=True,
        )  # fmt: skip
    return Y[:, :N], Y[:, N:].reshape(times.size, S, n), info


def _first_levels(
    found: KernelSet, model: CompiledModel, t: FloatArray, Y: FloatArray, U: FloatArray,
    errors: tuple[SimulationError | None, ...], options: SolverOptions,
) -> dict[int, tuple[FloatArray, FloatArray, FloatArray]]:  # fmt: skip
    """The first refinement level of every candidate interval of any loop of the batch,
    all loops stacked in one ``odeint`` call per interval (:mod:`rled.sim.peaks`): the
    times, and |u|, |i| of shape (S, POINTS, n)."""
    S, n, w = Y.shape[0], model.n, model.width
    wanted = sorted(
        {k for s in range(S) if errors[s] is None
         for k in intervals_to_refine(U[s], Y[s, :, :n])}
    )  # fmt: skip
    out = {}
    for k in wanted:
        times = np.linspace(t[k], t[k + 1], POINTS)
        limits = np.array([math.inf, math.inf, 0.0])
        args = (model.params, model.ints, np.zeros((S, 2)), limits, np.empty(S * w))
        states, _, info = lsoda(found, Y[:, k].ravel(), times, args, w, options, REFINE_STEPS)
        if info["message"] != "Integration successful.":
            lost = np.full((S, POINTS, n), -np.inf)
            out[k] = (times, lost, lost)
            continue
        stacked = np.ascontiguousarray(states.reshape(POINTS, S, w).transpose(1, 0, 2))
        u = voltages(stacked, model.params, model.ints, n, found)
        out[k] = (times, np.abs(u), np.abs(stacked[:, :, :n]))
    return out


def _peaks(
    found: KernelSet, model: CompiledModel, s: int, t: FloatArray, Y: FloatArray, U: FloatArray,
    options: SolverOptions, level1: dict[int, tuple[FloatArray, FloatArray, FloatArray]],
) -> Peaks:  # fmt: skip
    """True peaks of loop s (:mod:`rled.sim.peaks`): the batch's first levels, then each
    zoom re-integrated alone from the interval's sampled state, by the same kernels."""
    n, w = model.n, model.width
    row = model.params[s : s + 1]
    args = (row, model.ints, np.zeros((1, 2)), np.array([math.inf, math.inf, 0.0]), np.empty(w))

    def segment(k: int, ta: float, tb: float, count: int) -> tuple[FloatArray, ...]:
        times = np.linspace(ta, tb, count)
        grid = times if ta == t[k] else np.concatenate(([t[k]], times))
        states, _, info = lsoda(found, Y[s, k], grid, args, w, options, REFINE_STEPS)
        if info["message"] != "Integration successful.":
            return times, *unresolved(count, n)  # odeint's rows past a failure are unset
        states = states[grid.size - count :]
        u = voltages(states[None], row, model.ints, n, found)
        return times, np.abs(u[0]), np.abs(states[:, :n])

    def first(k: int) -> tuple[FloatArray, FloatArray, FloatArray]:
        times, u, i = level1[k]
        return times, u[s], i[s]

    return true_peaks(t, U[s], Y[s, :, :n], segment, first)  # type: ignore[arg-type]


def _integrate(
    found: KernelSet,
    y0: FloatArray,
    t_eval: FloatArray,
    args: tuple[Any, ...],
    w: int,
    opts: SolverOptions,
) -> tuple[FloatArray, FloatArray, str, float]:
    """S stacked loops over all of t_eval by ``odeint`` (LSODA, compiled banded Jacobian
    of half-bandwidth w − 1; for S = 1 that is the full matrix).  Returns the states,
    shape (S, T, w), each loop's energy at the end (S, n; :func:`lsoda`), LSODA's
    message ("" on success) and the time it stopped at; after a failure every later
    output holds the last state LSODA reached."""
    Y, E, info = lsoda(found, y0, t_eval, args, w, opts)  # its message: the run's error
    message, t_fail = str(info["message"]), math.nan
    if message == "Integration successful.":
        message = ""
    else:
        # output k + 1 was not reached: its row holds the state at t = tcur[k]
        reached = np.asarray(info["tcur"]) >= t_eval[1:]
        k = int(np.argmin(reached)) + 1 if not reached.all() else t_eval.size - 1
        Y[k + 1 :] = Y[k]
        t_fail = float(info["tcur"][k - 1])
        message = f"LSODA: {message}"
    S = y0.size // w
    states = np.ascontiguousarray(Y.reshape(t_eval.size, S, w).transpose(1, 0, 2))
    return states, E[-1], message, t_fail
