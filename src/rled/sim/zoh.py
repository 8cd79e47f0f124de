"""Sampled-data closed loop: a discrete regulator, zero-order-hold voltage, continuous plant.

Any :class:`~rled.control.protocol.DiscreteController` runs here (:func:`rled.simulate`
sends every controller with a sample time to this loop).

At each sample t_k = kT the regulator reads (q, q̇)(t_k) through the sensor model
(and i(t_k), through the current sensor, when it measures the currents),
returns u_k, and the plant (1)-(2) is integrated over [t_k, t_{k+1}] with u held
constant (zero-order hold).  With ``simulation.solver = "compiled"`` (the default) each
interval runs the compiled plant kernels (:func:`rled.sim.held.held_plant`) under
``simulation.method`` (RODAS5P by default, RODAS, or LSODA); with "reference" the plant's Python
right-hand side under ODEPACK's LSODA (``scipy.integrate.odeint``, with a lower
per-call cost for the many short intervals than ``solve_ivp``; another reference
method is refused here).

Where the held plant runs on a Rosenbrock method, Proposition 1's sampled regulator runs with it in
one compiled loop, sensors included (:mod:`rled.sim.sampled_kernel`, on the same
regulator function and the same noise), with no Python per sample, and so does a
played voltage table (:class:`~rled.control.playback.Playback`); other discrete laws,
and every law under LSODA or on the reference path, run this module's loop, the
regulator and the sensors in Python once per sample (the cross-check).
"""

from __future__ import annotations

import warnings
from collections.abc import Callable

import numpy as np
from scipy.integrate import ODEintWarning, odeint

from rled.control.protocol import DiscreteController, measures_current
from rled.core.errors import ParameterError
from rled.core.interrupts import check as check_interrupt
from rled.core.validation import FloatArray, scalar, vector, whole_multiple
from rled.model.plant import Plant
from rled.model.sensors import Sensors
from rled.sim.failures import Failure, failure
from rled.sim.held import (
    HOLD_STEPS,
    Advance,
    HeldPlan,
    held_plant,
    held_regulator_run,
    runs_whole,
)
from rled.sim.options import SolverOptions
from rled.sim.peaks import Peaks, true_peaks, unresolved
from rled.sim.trajectory import HeldMethod, SolverStats, Trajectory


def simulate_sampled(
    plant: Plant,
    regulator: DiscreteController,
    x0: FloatArray,
    *,
    duration: float,
    output_interval: float,
    options: SolverOptions,
    sensors: Sensors | None,
    held: HeldPlan | None,
    progress: Callable[[int, int], None] | None = None,
) -> Trajectory:
    """Simulate the sampled loop from ``x0`` (regulator reset first), as
    :func:`rled.sim.plan.plan` resolved it (:class:`rled.sim.plan.SampledPath`)

    Parameters
    ----------
    plant : Plant
        The continuous plant.
    regulator : DiscreteController
        The discrete regulator; its sample time T sets the loop rate.
    x0 : array_like, shape (3n,)
        Initial plant state (i, q, q̇).
    duration : float
        Simulated time [s].
    output_interval : float
        Sampling of the returned trajectory [s]; a whole multiple of T.
    options : SolverOptions
        rtol and atol of each interval's integration, budget, divergence limit.
    sensors : Sensors or None
        Encoder quantization and noise (ideal when ``None``).
    held : HeldPlan or None
        The compiled held plant, its integrator and kernels, and whether the loop of
        Proposition 1 or of a voltage table runs compiled whole with it; ``None``: the
        plant's Python right-hand side.
    progress : callable, optional
        Called as ``progress(done, total)`` in sample intervals, about 200 times a run.

    Returns
    -------
    Trajectory
        Samples every ``output_interval``; ``voltage`` is the held u_k after the
        drivers' limits, ``controller_states`` the regulator's recorded states
        (``theta_hat``: θ̂_k for Proposition 1); ``stats.solver`` is "sampled".
    """
    opts = options
    n = plant.n
    x = vector("initial state", x0, length=3 * n, sign="finite", per="(i, q, dq)").copy()
    duration = scalar("simulation.duration", duration)
    T = regulator.sample_time
    stride = whole_multiple(scalar("simulation.output_interval", output_interval), T)
    if not stride:
        raise ParameterError(
            f"simulation.output_interval must be a whole multiple of controller.sample_time "
            f"({T:g} s); got {output_interval!r}"
        )
    steps = int(np.floor(duration / T * (1 + 1e-12)))
    regulator.reset()
    current = measures_current(regulator)
    if sensors is not None:
        sensors.reset()
    u = np.zeros(n)
    if held is not None and held.whole and runs_whole(regulator) and steps:
        found = held_regulator_run(plant, regulator, x, steps, stride, opts, sensors, held,
                                   progress)  # fmt: skip
        return _compiled_run(found, regulator.sample_time, stride, n, opts)
    if held is not None:
        advance, ran = held_plant(held, opts)
    else:
        ran = HeldMethod(integrator="LSODA", kernel="", held="reference", text="LSODA (odeint)")
        advance = _held_reference(plant, opts)

    keep = list(range(0, steps + 1, stride))
    out_x = np.empty((len(keep), 3 * n))
    out_u = np.empty((len(keep), n))
    recorded: list[dict[str, FloatArray]] = []
    step_x = np.empty((steps + 1, 3 * n))  # every sample, for the true peaks
    step_u = np.empty((steps + 1, n))
    nfev = 0
    energy = np.zeros(n)  # ∫ u i dt, summed over the holds
    row = 0
    report_every = max(1, -(-steps // 200))  # ceiling: at most about 200 reports
    for k in range(steps + 1):
        if progress is not None and (k % report_every == 0 or k == steps):
            progress(k, steps)
        q, dq = x[n : 2 * n], x[2 * n :]
        if sensors is not None:
            q, dq = sensors.measure(q, dq)
        if current:
            i = x[:n] if sensors is None else sensors.measure_current(x[:n])
            u[:] = regulator.step(q, dq, i=i)  # type: ignore[call-arg]
        else:
            u[:] = regulator.step(q, dq)
        step_x[k], step_u[k] = x, u
        if row < len(keep) and keep[row] == k:
            out_x[row] = x
            out_u[row] = plant.applied_voltage(x, u)
            recorded.append({k: np.array(v) for k, v in regulator.recorded_states().items()})
            row += 1
        if k == steps:
            break
        states, evaluations, message, held_energy = advance(x, u, np.array([0.0, T]))
        x = states[-1]
        energy += held_energy
        if message:
            raise failure(
                Failure.INTEGRATOR,
                t=k * T,
                path="sampled",
                options=opts,
                detail=f"{ran.text}: {message}",
            )
        nfev += evaluations
        if not np.all(np.isfinite(x)) or np.max(np.abs(x)) > opts.divergence_limit:
            raise failure(Failure.DIVERGED, t=(k + 1) * T, path="sampled", options=opts)
        if nfev > opts.max_evaluations:
            raise failure(Failure.BUDGET, t=k * T, path="sampled", options=opts)
    peaks = _held_peaks(plant, advance, T, step_x, step_u)
    t = T * np.array(keep, dtype=float)
    return Trajectory(
        t=t,
        q=out_x[:, n : 2 * n],
        dq=out_x[:, 2 * n :],
        current=out_x[:, :n],
        voltage=out_u,
        controller_states={k: np.array([r[k] for r in recorded]) for k in recorded[0]},
        stats=SolverStats(
            solver="sampled",
            integrator=ran.integrator,
            kernel=ran.kernel,
            held=ran.held,
            method=f"{ran.text}, ZOH at T = {T:g} s",
            rtol=opts.rtol,
            atol=opts.atol,
            nfev=nfev,
        ),
        peaks=peaks,
        energy=energy,
    )


def _compiled_run(
    found: tuple[dict[str, FloatArray], tuple[int, int, float], HeldMethod], T: float, stride: int,
    n: int, opts: SolverOptions,
) -> Trajectory:  # fmt: skip
    """The trajectory of :func:`rled.sim.held.held_regulator_run`, or the failure it
    met, raised as the Python loop raises it."""
    from rled.sim import sampled_kernel
    from rled.sim.entries import ENERGY, RECORD_ROWS
    from rled.sim.rodas import RODAS_FAILURES

    out, (status, k, nfev), held = found
    if status >= sampled_kernel.INTEGRATOR_OFFSET:
        detail = RODAS_FAILURES[status - sampled_kernel.INTEGRATOR_OFFSET][1]
        raise failure(Failure.INTEGRATOR, t=k * T, path="sampled", options=opts,
                      detail=f"{held.text}: {detail or 'the state became non-finite'}")  # fmt: skip
    if status == sampled_kernel.DIVERGED:
        raise failure(Failure.DIVERGED, t=k * T, path="sampled", options=opts)
    if status == sampled_kernel.BUDGET:
        raise failure(Failure.BUDGET, t=k * T, path="sampled", options=opts)
    x, p = out["x"], out["peaks"].reshape(RECORD_ROWS, n)
    return Trajectory(
        t=T * stride * np.arange(x.shape[0], dtype=float),
        q=x[:, n : 2 * n],
        dq=x[:, 2 * n :],
        current=x[:, :n],
        voltage=out["u"],
        controller_states={"theta_hat": out["theta_hat"]} if "theta_hat" in out else {},
        stats=SolverStats(
            solver="sampled",
            integrator=held.integrator,
            kernel=held.kernel,
            held=held.held,
            method=f"{held.text}, ZOH at T = {T:g} s",
            rtol=opts.rtol,
            atol=opts.atol,
            nfev=int(nfev),
        ),
        peaks=Peaks(voltage=p[0], voltage_time=p[1], current=p[2], current_time=p[3]),
        energy=p[ENERGY],
    )


def _held_peaks(
    plant: Plant,
    advance: Advance,
    T: float,
    step_x: FloatArray,
    step_u: FloatArray,
) -> Peaks:
    """True peaks over every sample interval (not only the output ones): the held
    voltage and the current between samples, re-integrated where they could peak."""
    n = plant.n
    limited = plant.voltage_limit is not None or plant.current_limit is not None

    def applied(states: FloatArray, u: FloatArray) -> FloatArray:
        if not limited:
            return np.broadcast_to(u, (states.shape[0], n))
        return np.array([plant.applied_voltage(x, u) for x in states])

    def segment(k: int, ta: float, tb: float, count: int) -> tuple[FloatArray, ...]:
        times = np.linspace(ta, tb, count)
        grid = times - k * T if ta == k * T else np.concatenate(([0.0], times - k * T))
        states, _, message, _ = advance(step_x[k], step_u[k], grid)
        if message:  # odeint's rows past a failure are unset
            return times, *unresolved(count, n)
        states = states[grid.size - count :]
        return times, np.abs(applied(states, step_u[k])), np.abs(states[:, :n])

    volts = np.array([applied(x[None], u)[0] for x, u in zip(step_x, step_u, strict=True)])
    t = T * np.arange(step_x.shape[0], dtype=float)
    return true_peaks(t, volts, step_x[:, :n], segment)  # type: ignore[arg-type]


def _held_reference(plant: Plant, opts: SolverOptions) -> Advance:
    """:func:`rled.sim.held.held_plant` on the reference path: ``odeint`` calling the
    plant's Python right-hand side (the cross-check of the compiled one), the energy
    ∫ u_j i_j dt of the applied voltage integrated beside it as n more states, left out
    of the error test as in :func:`rled.sim.compiled.lsoda` (so the plant takes
    the steps it takes without them)."""
    n = plant.n
    limited = plant.voltage_limit is not None or plant.current_limit is not None
    atol = np.concatenate((np.full(3 * n, opts.atol), np.full(n, 1e300)))

    def advance(
        x: FloatArray, u: FloatArray, times: FloatArray
    ) -> tuple[FloatArray, int, str, FloatArray]:
        def rhs(y: FloatArray, t: float) -> FloatArray:
            plant_x = y[: 3 * n]
            applied = plant.applied_voltage(plant_x, u) if limited else u
            return np.concatenate((plant._dynamics(plant_x, u), applied * plant_x[:n]))

        with warnings.catch_warnings():  # its message is returned
            warnings.simplefilter("ignore", ODEintWarning)
            y, info = odeint(
                rhs, np.concatenate((x, np.zeros(n))), times, rtol=opts.rtol, atol=atol,
                full_output=True, mxstep=HOLD_STEPS,
            )  # fmt: skip
        check_interrupt()
        message = str(info["message"])
        message = "" if message == "Integration successful." else message
        return y[:, : 3 * n], int(info["nfe"][-1]), message, y[-1, 3 * n :]

    return advance
