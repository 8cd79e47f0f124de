"""Compiled closed-loop simulation: the kernels of :mod:`rled.sim.kernels` under RODAS or
LSODA.

**RODAS** (``method = "RODAS"``, the default): :mod:`rled.sim.rodas`, every plant of a
batch on its own steps, entirely in numba, on kernels generated for the loop
(:mod:`rled.sim.generated`), peaks tracked on those steps.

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
``max_evaluations`` budget freezes all.  The first run of a fresh install compiles (a
few seconds, :func:`compile_kernels` measures it), later runs load numba's cache.
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import replace
from typing import Any, cast

import numpy as np
from scipy.integrate import ODEintWarning, odeint

from rled.control.protocol import Controller, DiscreteController, is_discrete
from rled.control.sampled import SampledProposition1
from rled.core.errors import ParameterError, SimulationError
from rled.core.interrupts import check as check_interrupt
from rled.core.validation import FloatArray
from rled.model.plant import Plant
from rled.model.sensors import Sensors
from rled.sim import kernels, rosenbrock, sampled_kernel
from rled.sim.failures import Failure, failure
from rled.sim.options import SolverOptions, output_times
from rled.sim.packing import CompiledModel, laws_of
from rled.sim.peaks import POINTS, Peaks, intervals_to_refine, true_peaks, unresolved
from rled.sim.rodas import RODAS_FAILURES, resolved_method, run_rodas, run_summaries, voltages
from rled.sim.trajectory import Batch, HeldMethod, SolverStats, Summaries

IntArray = kernels.IntArray

#: Solver name recorded in :class:`rled.sim.trajectory.SolverStats` (LSODA).
METHOD = "LSODA (odeint, compiled)"

#: Failure kinds of the kernels' status codes (0 is "running").
_STATUS_FAILURES = {1.0: Failure.DIVERGED, 2.0: Failure.BUDGET, 3.0: Failure.INTEGRATOR}


def run_batch(
    plants: Sequence[Plant],
    controllers: Sequence[Controller],
    x0: FloatArray,
    *,
    duration: float,
    output_interval: float = 0.01,
    options: SolverOptions,
) -> Batch:
    """Simulate S closed loops as one stacked system (module docstring).

    Parameters
    ----------
    plants, controllers : sequence of Plant, Controller, length S
        The loops (every controller with a compiled form, all with the same n and m).
    x0 : array_like, shape (3n,) or (S, 3n)
        Initial plant states (i [A], q [rad], q̇ [rad/s]); controllers start at rest.
    duration, output_interval : float
        Simulated time and output sampling [s].
    options : SolverOptions
        method ("RODAS" or "LSODA"), rtol, atol, max_evaluations, divergence_limit.
    """
    model, y0 = _packed(plants, controllers, x0)
    S, n, w = len(plants), model.n, model.width
    t_eval = output_times(duration, output_interval)
    method, module = resolved_method(options, model.params, model.ints, model.width)
    if method == "RODAS":
        batch = run_rodas(model.params, model.ints, y0, t_eval, options, module)
        raw = batch.controller_states["states"]
        return replace(batch, controller_states=dict(controllers[0].named_states(raw)))
    status = np.zeros((S, 2))
    limits = np.array([options.divergence_limit, float(options.max_evaluations), 0.0])
    out = np.empty(S * w)
    args = (model.params, model.ints, status, limits, out)
    Y, message, t_fail = _integrate(y0.ravel(), t_eval, args, w, options)
    check_interrupt()
    if message:
        status[status[:, 0] == 0.0] = (3.0, t_fail)
    U = voltages(Y, model.params, model.ints, n)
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
    level1 = _first_levels(model, t_eval, Y, U, errors, options)
    peaks = tuple(
        None if e is not None else _peaks(model, s, t_eval, Y, U, options, level1)
        for s, e in enumerate(errors)
    )
    check_interrupt()
    return Batch(
        t=t_eval,
        q=Y[:, :, n : 2 * n],
        dq=Y[:, :, 2 * n : 3 * n],
        current=Y[:, :, :n],
        voltage=U,
        controller_states=dict(controllers[0].named_states(Y[:, :, 3 * n :])),
        errors=errors,
        stats=stats,
        peaks=peaks,
    )


def summarise_batch(
    plants: Sequence[Plant],
    controllers: Sequence[Controller],
    x0: FloatArray,
    *,
    q_desired: FloatArray,
    band: float,
    duration: float,
    output_interval: float = 0.01,
    options: SolverOptions,
) -> Summaries | None:
    """The loops of :func:`run_batch` reduced to their set-point metrics inside the
    kernel (:func:`rled.sim.rodas.run_summaries`), where they run on RODAS; ``None``
    where ``options`` resolve to LSODA (the caller then summarises :func:`run_batch`).

    Parameters
    ----------
    plants, controllers, x0, duration, output_interval, options
        As in :func:`run_batch`.
    q_desired : ndarray, shape (n,)
        Desired positions [rad].
    band : float
        Relative settling band.
    """
    model, y0 = _packed(plants, controllers, x0)
    method, module = resolved_method(options, model.params, model.ints, model.width)
    if method != "RODAS":
        return None
    t_eval = output_times(duration, output_interval)
    return run_summaries(model.params, model.ints, y0, t_eval, options, module, q_desired, band)


def _packed(
    plants: Sequence[Plant], controllers: Sequence[Controller], x0: FloatArray
) -> tuple[CompiledModel, FloatArray]:
    """The loops packed, and their initial states (S, w): x0 then the laws at rest."""
    laws = laws_of(controllers)
    if laws is None:
        raise ParameterError("the compiled path needs controllers with compiled_rows()")
    model = CompiledModel.pack(plants, laws)
    S, n = len(plants), model.n
    x0 = np.broadcast_to(np.asarray(x0, dtype=float), (S, 3 * n))
    if not np.all(np.isfinite(x0)):
        raise ParameterError(f"initial state must be finite (i, q, dq); got {x0.tolist()}")
    y0 = np.zeros((S, model.width))
    y0[:, : 3 * n] = x0
    return model, y0


def _odeint(
    y0: FloatArray, times: FloatArray, args: tuple[Any, ...], w: int, options: SolverOptions,
    mxstep: int | None = None,
) -> tuple[FloatArray, dict[str, Any]]:  # fmt: skip
    """``odeint`` of the stacked compiled kernels (banded Jacobian of half-bandwidth
    w − 1), its warning silenced (every caller reads the message itself)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ODEintWarning)
        Y, info = odeint(
            kernels.batch_rhs, y0, times, args=args, Dfun=kernels.batch_jacobian,
            rtol=options.rtol, atol=options.atol, ml=w - 1, mu=w - 1,
            mxstep=options.max_evaluations if mxstep is None else mxstep, full_output=True,
        )  # fmt: skip
    return Y, info


def _first_levels(
    model: CompiledModel, t: FloatArray, Y: FloatArray, U: FloatArray,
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
        states, info = _odeint(Y[:, k].ravel(), times, args, w, options)
        if info["message"] != "Integration successful.":
            lost = np.full((S, POINTS, n), -np.inf)
            out[k] = (times, lost, lost)
            continue
        stacked = np.ascontiguousarray(states.reshape(POINTS, S, w).transpose(1, 0, 2))
        u = voltages(stacked, model.params, model.ints, n)
        out[k] = (times, np.abs(u), np.abs(stacked[:, :, :n]))
    return out


def _peaks(
    model: CompiledModel, s: int, t: FloatArray, Y: FloatArray, U: FloatArray,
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
        states, info = _odeint(Y[s, k], grid, args, w, options)
        if info["message"] != "Integration successful.":
            return times, *unresolved(count, n)  # odeint's rows past a failure are unset
        states = states[grid.size - count :]
        u = voltages(states[None], row, model.ints, n)
        return times, np.abs(u[0]), np.abs(states[:, :n])

    def first(k: int) -> tuple[FloatArray, FloatArray, FloatArray]:
        times, u, i = level1[k]
        return times, u[s], i[s]

    return true_peaks(t, U[s], Y[s, :, :n], segment, first)  # type: ignore[arg-type]


def _integrate(
    y0: FloatArray, t_eval: FloatArray, args: tuple[Any, ...], w: int, opts: SolverOptions
) -> tuple[FloatArray, str, float]:
    """S stacked loops over all of t_eval by ``odeint`` (LSODA, compiled banded Jacobian
    of half-bandwidth w − 1; for S = 1 that is the full matrix).  Returns the states,
    shape (S, T, w), LSODA's message ("" on success) and the time it stopped at; after
    a failure every later output holds the last state LSODA reached."""
    Y, info = _odeint(y0, t_eval, args, w, opts)  # its message goes into the run's error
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
    return np.ascontiguousarray(Y.reshape(t_eval.size, S, w).transpose(1, 0, 2)), message, t_fail


def held_plant(
    plant: Plant, options: SolverOptions
) -> tuple[Callable[[FloatArray, FloatArray, FloatArray], tuple[FloatArray, int, str]], HeldMethod]:
    """The compiled plant under a zero-order hold, for the sampled-data loop.

    Parameters
    ----------
    plant : Plant
        The continuous plant.
    options : SolverOptions
        rtol and atol of each interval.

    Returns
    -------
    advance : callable
        ``advance(x, u, times) -> (states, evaluations, message)``: eq. (1)-(2) from
        x (i, q, q̇), shape (3n,), at ``times[0]``, with the voltage u, shape (n,), held,
        states (i, q, q̇) at each of ``times`` (shape (len(times), 3n); ``[0, T]`` for one
        sample interval), by ``options.method`` (RODAS in numba, on the generated
        kernels where ``options.kernel`` asks for them and the plant traces, or LSODA
        through ``odeint``) with the compiled right-hand side; ``message`` is empty on
        success.
    method : HeldMethod
        What integrates the plant.
    """
    model = CompiledModel.held(plant)
    n, w = model.n, model.width
    y = np.zeros(w)
    status = np.zeros((1, 2))
    limits = np.array([math.inf, math.inf, 0.0])
    args = (model.params, model.ints, status, limits, np.empty(w))
    record, counts = np.zeros(4 * n), np.zeros(5, dtype=np.int64)
    method, module = resolved_method(options, model.params, model.ints, model.width)
    rodas_loop = kernels.rodas_loop if module is None else module.loop

    def advance(x: FloatArray, u: FloatArray, times: FloatArray) -> tuple[FloatArray, int, str]:
        y[: 3 * n], y[3 * n : 4 * n], y[4 * n :] = x, 0.0, u
        if method == "RODAS":
            Y = np.empty((times.size, w))
            code, _ = rodas_loop(
                model.params[0], model.ints, y, times, options.rtol, options.atol,
                times[-1] - times[0], 1e9, math.inf, Y, record, counts,
            )  # fmt: skip
            check_interrupt()
            message = "" if code == 0 else RODAS_FAILURES[code][1] or "the state became non-finite"
            return Y[:, : 3 * n], int(counts[rosenbrock.NFEV]), message
        limits[2] = 0.0
        Y, info = _odeint(y, times, args, w, options, mxstep=100_000)  # message returned
        message = str(info["message"])
        if status[0, 0] != 0.0:
            status[:] = 0.0
            message = "the state became non-finite"
        elif message == "Integration successful.":
            message = ""
        check_interrupt()
        return Y[:, : 3 * n], int(limits[2]), message

    if method != "RODAS":
        return advance, HeldMethod(integrator=method, kernel="", held="compiled", text=METHOD)
    kernel = "generic" if module is None else "generated"
    return advance, HeldMethod(
        integrator="RODAS",
        kernel=kernel,
        held="compiled",
        text=f"RODAS (numba, compiled), {kernel} kernel",
    )


def held_regulator_run(
    plant: Plant, regulator: SampledProposition1, x0: FloatArray, steps: int, stride: int,
    options: SolverOptions, sensors: Sensors | None,
    progress: Callable[[int, int], None] | None = None,
) -> tuple[dict[str, FloatArray], tuple[int, int, float], HeldMethod] | None:  # fmt: skip
    """Proposition 1's sampled loop compiled whole (:mod:`rled.sim.sampled_kernel`) where
    the held plant runs on RODAS; ``None`` otherwise (the Python loop then runs).

    Parameters
    ----------
    plant : Plant
        The continuous plant.
    regulator : SampledProposition1
        The regulator (its constants; its own state is not used).
    x0 : ndarray, shape (3n,)
        Initial plant state.
    steps, stride : int
        Sample intervals, and the samples per output row.
    options : SolverOptions
        The run's options.
    sensors : Sensors, optional
        The sensor model (no current sensor is read).
    progress : callable, optional
        ``progress(done, total)`` in sample intervals, about 200 times a run.

    Returns
    -------
    (outputs, (status, k, nfev), method) or None
        ``x`` (K, 3n), ``u`` (K, n) applied voltages, ``theta_hat`` (K, m) and
        ``peaks`` (4n,); the kernel's status (:mod:`rled.sim.sampled_kernel`), the sample
        it stopped at and its evaluations; what integrated the plant.
    """
    model = CompiledModel.held(plant)
    method, module = resolved_method(options, model.params, model.ints, model.width)
    if method != "RODAS":
        return None
    n, m, rows = plant.n, regulator.regulator.m, steps // stride + 1
    out = {"x": np.zeros((rows, 3 * n)), "u": np.zeros((rows, n)),
           "theta_hat": np.zeros((rows, m)), "peaks": np.full(4 * n, -1.0)}  # fmt: skip
    zeros = np.zeros((steps + 1, n))
    q_noise, dq_noise = (zeros, zeros) if sensors is None else sensors.noise_table(steps + 1, n)
    res = None if sensors is None else sensors.resolution
    rows_k, gphi_t, phi, T, half_eps_t, velocity = regulator.recursion()
    y, state, nfev = np.zeros(5 * n), regulator.rest_state(), np.zeros(1)
    y[: 3 * n] = x0
    run = sampled_kernel.rodas_sampled if module is None else module.sampled
    resolution = np.zeros(n) if res is None else np.asarray(res, dtype=float)
    chunk = max(1, -(-steps // 200))  # ceiling: about 200 calls, a progress report each
    status, k = 0, 0
    while status == 0 and k <= steps:
        if progress is not None and k < steps:
            progress(k, steps)
        status, k = run(
            model.params[0], model.ints, y, state, T, k, min(k + chunk, steps + 1), steps,
            stride, options.rtol, options.atol, float(options.max_evaluations),
            options.divergence_limit, rows_k, gphi_t, phi, half_eps_t, velocity, resolution,
            q_noise, dq_noise, out["x"], out["u"], out["theta_hat"], out["peaks"], nfev,
        )  # fmt: skip
        check_interrupt()
    if status == 0 and progress is not None:
        progress(steps, steps)
    kernel = "generic" if module is None else "generated"
    return (
        out,
        (status, k, nfev[0]),
        HeldMethod(integrator="RODAS", kernel=kernel, held="whole",
                   text=f"RODAS (numba, compiled), {kernel} kernel, loop compiled whole"),
    )  # fmt: skip


def compile_kernels(
    plant: Plant, controller: Controller | DiscreteController, options: SolverOptions,
    *, summaries: bool = False,
) -> float:  # fmt: skip
    """Compile (or load from numba's cache) what a run of this loop on the compiled path
    will call: Proposition 1's sampled loop compiled whole, the held plant's kernels for
    another sampled regulator (or under LSODA), else the closed loop's
    under ``options`` (for RODAS, the kernels generated for this loop's structure);
    returns the seconds it took.  A law without a compiled form needs nothing.

    Parameters
    ----------
    plant : Plant
        The plant.
    controller : Controller or DiscreteController
        The regulator that will run.
    options : SolverOptions
        The solver options of the run.
    summaries : bool
        Also the kernels that reduce a batch of these loops to their metrics
        (:func:`summarise_batch`, a Monte Carlo's).
    """
    start = time.perf_counter()
    n = plant.n
    if isinstance(controller, SampledProposition1):
        found = held_regulator_run(plant, controller, np.zeros(3 * n), 1, 1, options, None)
        if found is None:  # the Python loop, on the held plant's kernels
            held_plant(plant, options)[0](np.zeros(3 * n), np.zeros(n), np.array([0.0, 1e-3]))
    elif is_discrete(controller):
        held_plant(plant, options)[0](np.zeros(3 * n), np.zeros(n), np.array([0.0, 1e-3]))
    elif laws_of([law := cast(Controller, controller)]) is not None:
        run_batch([plant], [law], np.zeros(3 * n), duration=0.01, options=options)
        if summaries:
            summarise_batch([plant], [law], np.zeros(3 * n), q_desired=np.zeros(n), band=0.02,
                            duration=0.01, options=options)  # fmt: skip
    return time.perf_counter() - start
