"""The plant under a zero-order hold, compiled: what the sampled-data loop integrates
between samples (:mod:`rled.sim.zoh`).

The held plant is the closed loop of :data:`rled.sim.kernels.HELD`, a kernel with no
law in it: the voltage held for the interval is part of its state.  Proposition 1's
sampled loop, sensors and Tustin recursion included, and a played voltage table can
also run compiled whole (:mod:`rled.sim.sampled_kernel`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TypeGuard

import numpy as np

from rled.control.playback import Playback
from rled.control.sampled import SampledProposition1
from rled.core.interrupts import check as check_interrupt
from rled.core.validation import FloatArray
from rled.model.plant import Plant
from rled.model.sensors import Sensors
from rled.sim import rosenbrock
from rled.sim.compiled import METHOD, lsoda
from rled.sim.entries import ENERGY, RECORD_ROWS
from rled.sim.options import SolverOptions
from rled.sim.packing import CompiledModel
from rled.sim.rodas import RODAS_FAILURES, KernelSet, resolved_method
from rled.sim.tableaus import TABLEAUS
from rled.sim.trajectory import HeldMethod

#: LSODA's step budget per output point of one hold (``odeint``'s ``mxstep``), on the
#: compiled and the reference held plant alike; the run's own budget,
#: ``simulation.max_evaluations``, is checked over the holds by the loop
#: (:mod:`rled.sim.zoh`), as RODAS's is (its hold gets no budget of its own).
HOLD_STEPS = 100_000

#: ``advance(x, u, times) -> (states, evaluations, message, energy)``: the held plant
#: over ``times`` (:func:`held_plant`).
Advance = Callable[[FloatArray, FloatArray, FloatArray], tuple[FloatArray, int, str, FloatArray]]


@dataclass(frozen=True, eq=False)
class HeldPlan:
    """One loop's held plant, packed, and what integrates it (resolved once by
    :func:`rled.sim.plan.plan`).

    Parameters
    ----------
    model : CompiledModel
        The plant under the held voltage (:meth:`CompiledModel.held`).
    integrator : {"RODAS5P", "RODAS", "LSODA"}
        Its integrator.
    kernels : KernelSet
        Its kernels.
    whole : bool
        The regulator's loop runs compiled whole with it (:func:`held_regulator_run`;
        a Rosenbrock method only, for a regulator :func:`runs_whole`).
    """

    model: CompiledModel
    integrator: str
    kernels: KernelSet
    whole: bool


def runs_whole(regulator: object) -> TypeGuard[SampledProposition1 | Playback]:
    """The compiled sampled loop (:mod:`rled.sim.sampled_kernel`) has this regulator's
    form: Proposition 1's Tustin recursion, or a played voltage table."""
    return isinstance(regulator, SampledProposition1 | Playback)


def held_plan(plant: Plant, options: SolverOptions, *, whole: bool) -> HeldPlan:
    """The held plant of ``plant`` packed, with the integrator and kernels ``options``
    resolve to for it.

    Parameters
    ----------
    plant : Plant
        The continuous plant.
    options : SolverOptions
        The run's options.
    whole : bool
        The regulator can run compiled whole (:func:`runs_whole`); it does where the
        integrator is a Rosenbrock method.
    """
    model = CompiledModel.held(plant)
    integrator, kernels = resolved_method(options, model)
    return HeldPlan(model=model, integrator=integrator, kernels=kernels,
                    whole=whole and integrator in TABLEAUS)  # fmt: skip


def held_plant(plan: HeldPlan, options: SolverOptions) -> tuple[Advance, HeldMethod]:
    """The compiled plant under a zero-order hold, for the sampled-data loop.

    Parameters
    ----------
    plan : HeldPlan
        The held plant and what integrates it (:func:`held_plan`).
    options : SolverOptions
        rtol and atol of each interval.

    Returns
    -------
    advance : callable
        ``advance(x, u, times) -> (states, evaluations, message, energy)``: eq. (1)-(2) from
        x (i, q, q̇), shape (3n,), at ``times[0]``, with the voltage u, shape (n,), held,
        states (i, q, q̇) at each of ``times`` (shape (len(times), 3n); ``[0, T]`` for one
        sample interval), by ``options.method`` (RODAS in numba, on the generated
        kernels where ``options.kernel`` asks for them and the plant traces, or LSODA
        through ``odeint``) with the compiled right-hand side; ``message`` is empty on
        success; ``energy`` (n,) is ∫ u_j i_j dt over the interval [J], of the applied
        voltage and the simulated current (the RODAS observer's Simpson sums, or LSODA's
        energy states: :func:`rled.sim.compiled.lsoda`).
    method : HeldMethod
        What integrates the plant.
    """
    model = plan.model
    n, w = model.n, model.width
    y = np.zeros(w)
    status = np.zeros((1, 2))
    limits = np.array([math.inf, math.inf, 0.0])
    args = (model.params, model.ints, status, limits, np.empty(w))
    record, counts = np.zeros(RECORD_ROWS * n), np.zeros(rosenbrock.COUNTS, dtype=np.int64)
    method, found = plan.integrator, plan.kernels
    rodas_loop, callbacks = found.entries.loop, found.callbacks
    tableau = TABLEAUS[method].constants if method in TABLEAUS else None

    def advance(
        x: FloatArray, u: FloatArray, times: FloatArray
    ) -> tuple[FloatArray, int, str, FloatArray]:
        y[: 3 * n], y[3 * n :] = x, u
        if tableau is not None:
            Y = np.empty((times.size, w))
            code, _ = rodas_loop(
                model.params[0], model.ints, y, times, tableau, options.rtol, options.atol,
                times[-1] - times[0], 1e9, math.inf, Y, record, counts, *callbacks,
            )  # fmt: skip
            check_interrupt()
            message = "" if code == 0 else RODAS_FAILURES[code][1] or "the state became non-finite"
            energy = record[ENERGY * n : (ENERGY + 1) * n].copy()
            return Y[:, : 3 * n], int(counts[rosenbrock.NFEV]), message, energy
        limits[2] = 0.0
        Y, E, info = lsoda(found, y, times, args, w, options, mxstep=HOLD_STEPS)
        message = str(info["message"])
        if status[0, 0] != 0.0:
            status[:] = 0.0
            message = "the state became non-finite"
        elif message == "Integration successful.":
            message = ""
        check_interrupt()
        return Y[:, : 3 * n], int(limits[2]), message, E[-1, 0]

    if tableau is None:
        return advance, HeldMethod(integrator=method, kernel="", held="compiled", text=METHOD)
    kernel = found.kind
    return advance, HeldMethod(
        integrator=method,
        kernel=kernel,
        held="compiled",
        text=f"{TABLEAUS[method].describe()}, {kernel} kernel",
    )


def held_regulator_run(
    plant: Plant, regulator: SampledProposition1 | Playback, x0: FloatArray, steps: int,
    stride: int, options: SolverOptions, sensors: Sensors | None, plan: HeldPlan,
    progress: Callable[[int, int], None] | None = None,
) -> tuple[dict[str, FloatArray], tuple[int, int, float], HeldMethod]:  # fmt: skip
    """The sampled loop of Proposition 1 or of a voltage table compiled whole
    (:mod:`rled.sim.sampled_kernel`), the held plant on its Rosenbrock method.

    Parameters
    ----------
    plant : Plant
        The continuous plant.
    regulator : SampledProposition1 or Playback
        The regulator (its constants or its table; its own state is not used).
    x0 : ndarray, shape (3n,)
        Initial plant state.
    steps, stride : int
        Sample intervals, and the samples per output row.
    options : SolverOptions
        The run's options.
    sensors : Sensors, optional
        The sensor model (no current sensor is read).
    plan : HeldPlan
        The held plant, its Rosenbrock method and kernels (:func:`held_plan`).
    progress : callable, optional
        ``progress(done, total)`` in sample intervals, about 200 times a run.

    Returns
    -------
    (outputs, (status, k, nfev), method)
        ``x`` (K, 3n), ``u`` (K, n) applied voltages, ``theta_hat`` (K, m; Proposition
        1's only) and ``peaks`` (6n, :data:`rled.sim.entries.RECORD_FIELDS`: peaks and
        energy); the kernel's status (:mod:`rled.sim.sampled_kernel`), the sample it
        stopped at and its evaluations; what integrated the plant.
    """
    model, found, tableau = plan.model, plan.kernels, TABLEAUS[plan.integrator]
    played = isinstance(regulator, Playback)
    n, rows = plant.n, steps // stride + 1
    if isinstance(regulator, Playback):
        table, T = np.ascontiguousarray(regulator.voltages), regulator.sample_time
        rows_k, gphi_t, phi = np.zeros((8, n)), np.zeros((0, n)), np.zeros((n, 0))
        half_eps_t, velocity, state = 0.0, 0, np.zeros((5, n))
    else:
        table = np.zeros((0, n))
        rows_k, gphi_t, phi, T, half_eps_t, velocity = regulator.recursion()
        state = regulator.rest_state()
    m = gphi_t.shape[0]
    out = {"x": np.zeros((rows, 3 * n)), "u": np.zeros((rows, n)),
           "theta_hat": np.zeros((rows, m)), "peaks": np.full(RECORD_ROWS * n, -1.0)}  # fmt: skip
    out["peaks"][ENERGY * n :] = 0.0  # the energy is summed over the intervals
    theta_hat = out.pop("theta_hat") if played else out["theta_hat"]
    q_noise = dq_noise = np.zeros((steps + 1, n))
    resolution = np.zeros(n)
    if sensors is not None and not played:  # a table reads no sensor
        q_noise, dq_noise = sensors.noise_table(steps + 1, n)
        if sensors.resolution is not None:
            resolution = np.asarray(sensors.resolution, dtype=float)
    y, nfev = np.zeros(4 * n), np.zeros(1)
    y[: 3 * n] = x0
    run = found.entries.sampled
    chunk = max(1, -(-steps // 200))  # ceiling: about 200 calls, a progress report each
    status, k = 0, 0
    while status == 0 and k <= steps:
        if progress is not None and k < steps:
            progress(k, steps)
        status, k = run(
            model.params[0], model.ints, y, state, T, k, min(k + chunk, steps + 1), steps,
            stride, tableau.constants, options.rtol, options.atol,
            float(options.max_evaluations),
            options.divergence_limit, int(played), table, rows_k, gphi_t, phi, half_eps_t,
            velocity, resolution, q_noise, dq_noise, out["x"], out["u"], theta_hat,
            out["peaks"], nfev, *found.callbacks,
        )  # fmt: skip
        check_interrupt()
    if status == 0 and progress is not None:
        progress(steps, steps)
    kernel = found.kind
    return (
        out,
        (status, k, nfev[0]),
        HeldMethod(integrator=tableau.name, kernel=kernel, held="whole",
                   text=f"{tableau.describe()}, {kernel} kernel, loop compiled whole"),
    )  # fmt: skip
