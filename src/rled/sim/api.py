"""The one place where plant, controller and solver meet, and where a path is chosen.

:func:`simulate` runs one closed loop, :func:`simulate_many` many, and
:func:`summarise_many` many reduced to their metrics as they run; all decide the path
the same way:

* a :class:`~rled.control.protocol.DiscreteController` (one with a sample time) runs in
  the zero-order-hold loop (:mod:`rled.sim.zoh`), its plant between samples on the
  requested path; ``stats.solver`` is "sampled";
* a continuous controller that declares its compiled form (``compiled_rows()``) runs on
  the compiled path (:mod:`rled.sim.compiled`) when ``solver`` asks for it;
* everything else runs on SciPy's path (:mod:`rled.sim.reference`).

The returned ``stats.solver`` names the path that actually ran.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any, cast

import numpy as np

from rled.control.protocol import Controller, DiscreteController, compiled_rows, is_discrete
from rled.core.errors import ParameterError, SimulationError
from rled.core.validation import FloatArray
from rled.model.plant import Plant
from rled.model.sensors import Sensors
from rled.sim.options import SolverOptions, output_times, solver_options
from rled.sim.trajectory import Batch, SolverStats, Summaries, Trajectory


def _check_types(plant: Any, controller: Any) -> None:
    """Refuse, by name, a plant that is not a :class:`Plant` (a scenario's name, say) and a
    controller with neither a continuous nor a sampled law's interface."""
    if not isinstance(plant, Plant):
        hint = " (a scenario? use rled.load_scenario(name).simulate())" if isinstance(
            plant, str) else ""  # fmt: skip
        raise ParameterError(f"plant must be an rled.Plant; got {type(plant).__name__}{hint}")
    if not (is_discrete(controller) or hasattr(controller, "voltage")):
        raise ParameterError(
            "controller must be an rled controller (Controller or DiscreteController); "
            f"got {type(controller).__name__}"
        )


def simulate(
    plant: Plant,
    controller: Controller | DiscreteController,
    x0: FloatArray,
    *,
    duration: float,
    output_interval: float = 0.01,
    solver: str | SolverOptions = "compiled",
    sensors: Sensors | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> Trajectory:
    """Simulate the closed loop eq. (1)-(2) with ``controller`` from ``x0``.

    Parameters
    ----------
    plant : Plant
        The RLED plant.
    controller : Controller or DiscreteController
        A continuous law (its state starts at ``controller.initial_state()``) or a
        sampled regulator (reset first, then stepped every ``sample_time``).
    x0 : array_like, shape (3n,)
        Initial plant state (i [A], q [rad], q̇ [rad/s]).
    duration : float
        Simulated time [s], > 0.
    output_interval : float
        Sampling period of the returned trajectory [s], 0 < output_interval ≤ duration
        (a whole multiple of the sample time for a sampled regulator).
    solver : {"compiled", "reference"} or SolverOptions
        The path ("compiled" by default) or the options that name it with their
        tolerances (module docstring: a law without a compiled form runs on the
        reference path).
    sensors : Sensors, optional
        Encoder quantization and noise; sampled regulators only.
    progress : callable, optional
        ``progress(done, total)``: called about 200 times during a sampled run, once at
        the end of a continuous one (which takes a fraction of a second).

    Returns
    -------
    Trajectory
        Samples at 0, Δ, 2Δ, … ≤ duration; ``stats.solver`` is the path that ran.

    Raises
    ------
    ParameterError
        Bad shapes or options (for example sensors with a continuous controller).
    SimulationError
        The solver failed, the state diverged, or the evaluation budget ran out.
    """
    _check_types(plant, controller)
    opts = solver_options(solver)
    if is_discrete(controller):
        from rled.sim.zoh import simulate_sampled

        return simulate_sampled(
            plant, controller, x0, duration=duration, output_interval=output_interval,
            options=opts, sensors=sensors, progress=progress,
        )  # fmt: skip
    if sensors is not None:
        raise ParameterError(
            "sensors are modelled in the sampled loop only; give the controller a sample time"
        )
    if opts.solver == "compiled" and compiled_rows(controller) is not None:
        batch = simulate_many(
            [plant], [controller], _initial(plant, x0), duration=duration,
            output_interval=output_interval, solver=opts,
        )  # fmt: skip
        (run,) = batch.outcomes()
        if isinstance(run, SimulationError):
            raise run
    else:
        from rled.sim.reference import simulate_reference

        run = simulate_reference(
            plant, cast(Controller, controller), x0, duration=duration,
            output_interval=output_interval, options=opts,
        )  # fmt: skip
    if progress is not None:
        progress(1, 1)
    return run


def simulate_many(
    plants: Sequence[Plant],
    controllers: Sequence[Controller | DiscreteController],
    x0: FloatArray,
    *,
    duration: float,
    output_interval: float = 0.01,
    solver: str | SolverOptions = "compiled",
    sensors: Sensors | None = None,
) -> Batch:
    """Simulate S closed loops on one time grid; failures are recorded, not raised.

    On the compiled path (every controller continuous with a compiled form, same n and
    m) the loops run as one stacked system (:func:`rled.sim.compiled.run_batch`);
    otherwise one after another through :func:`simulate`.

    Parameters
    ----------
    plants : sequence of Plant, length S
        The plants.
    controllers : sequence of Controller or DiscreteController, length S
        One law per plant.
    x0 : array_like, shape (3n,) or (S, 3n)
        Initial plant states (i [A], q [rad], q̇ [rad/s]).
    duration, output_interval : float
        As in :func:`simulate`.
    solver : {"compiled", "reference"} or SolverOptions
        As in :func:`simulate`.
    sensors : Sensors, optional
        As in :func:`simulate` (each run restarts its noise from the seed).

    Returns
    -------
    Batch
        Every run's samples (zeros for a run that failed off the compiled path) and the
        error that stopped it, if any.
    """
    opts = solver_options(solver)
    if len(plants) != len(controllers) or not plants:
        raise ParameterError(
            f"simulate_many needs one controller per plant; got {len(plants)} plants and "
            f"{len(controllers)} controllers"
        )
    continuous = [cast(Controller, c) for c in controllers if not is_discrete(c)]
    if sensors is None and stacks(controllers, opts):
        from rled.sim.compiled import run_batch

        return run_batch(
            plants, continuous, x0, duration=duration, output_interval=output_interval,
            options=opts,
        )  # fmt: skip
    starts = np.broadcast_to(np.asarray(x0, dtype=float), (len(plants), 3 * plants[0].n))
    runs: list[Trajectory | SimulationError] = []
    for plant, controller, start in zip(plants, controllers, starts, strict=True):
        try:
            runs.append(
                simulate(
                    plant, controller, start, duration=duration,
                    output_interval=output_interval, solver=opts, sensors=sensors,
                )
            )  # fmt: skip
        except SimulationError as exc:
            runs.append(exc)
    path = "reference" if len(continuous) == len(controllers) else "sampled"
    return _stack(runs, output_times(duration, output_interval), plants[0].n, path)


def summarise_many(
    plants: Sequence[Plant],
    controllers: Sequence[Controller | DiscreteController],
    x0: FloatArray,
    *,
    q_desired: FloatArray,
    band: float,
    duration: float,
    output_interval: float = 0.01,
    solver: str | SolverOptions = "compiled",
    sensors: Sensors | None = None,
) -> Summaries:
    """:func:`simulate_many`, each run reduced to its set-point metrics on its samples
    (:func:`rled.analysis.metrics_kernel.run_metrics`), for studies that need only those
    (the Monte Carlo).  Where the loops stack and run on RODAS, inside the kernel as each
    loop is integrated (:func:`rled.sim.compiled.summarise_batch`), so no trajectory is
    kept; otherwise on the samples of :func:`simulate_many`'s batch.

    Parameters
    ----------
    plants, controllers, x0, duration, output_interval, solver, sensors
        As in :func:`simulate_many`.
    q_desired : ndarray, shape (n,)
        Desired positions [rad].
    band : float
        Relative settling band (0.02 for the 2 % settling time).

    Returns
    -------
    Summaries
        Every run's metrics, true peaks and error; ``stats.method`` names what ran.
    """
    opts = solver_options(solver)
    if sensors is None and stacks(controllers, opts):
        from rled.sim.compiled import summarise_batch

        found = summarise_batch(
            plants, [cast(Controller, c) for c in controllers], x0, q_desired=q_desired,
            band=band, duration=duration, output_interval=output_interval, options=opts,
        )  # fmt: skip
        if found is not None:
            return found
    from rled.analysis.metrics_kernel import metric_rows

    batch = simulate_many(
        plants, controllers, x0, duration=duration, output_interval=output_interval,
        solver=opts, sensors=sensors,
    )  # fmt: skip
    rows = metric_rows(batch.t, batch.q, batch.current, batch.voltage, q_desired, band)
    peak_u, peak_i = batch.peak_arrays()
    return Summaries(
        rows=rows, peak_voltage=peak_u, peak_current=peak_i, errors=batch.errors,
        stats=batch.stats,
    )  # fmt: skip


def stacks(
    controllers: Sequence[Controller | DiscreteController], solver: str | SolverOptions
) -> bool:
    """Whether :func:`simulate_many` runs these controllers as one stacked compiled system
    (every one continuous with a compiled form, on the compiled path).

    Parameters
    ----------
    controllers : sequence of Controller or DiscreteController
        The laws.
    solver : {"compiled", "reference"} or SolverOptions
        The requested path.
    """
    return solver_options(solver).solver == "compiled" and all(
        compiled_rows(c) is not None for c in controllers
    )


def _initial(plant: Plant, x0: FloatArray) -> FloatArray:
    """``x0`` checked as one plant state (i, q, q̇), shape (3n,)."""
    from rled.core.validation import vector

    return vector("initial state", x0, length=3 * plant.n, sign="finite", per="(i, q, dq)")


def _stack(runs: list[Trajectory | SimulationError], t: FloatArray, n: int, path: str) -> Batch:
    """Runs of one grid ``t`` stacked into a :class:`Batch` (a failed run reads as zeros;
    with every run failed there are no controller states and no work counts)."""
    errors = tuple(r if isinstance(r, SimulationError) else None for r in runs)
    done = [r for r in runs if isinstance(r, Trajectory)]
    ref = done[0] if done else None
    if ref is not None:
        t = ref.t

    def stack(get: Callable[[Trajectory], FloatArray]) -> FloatArray:
        shape = get(ref).shape if ref is not None else (t.size, n)
        return np.stack([get(r) if isinstance(r, Trajectory) else np.zeros(shape) for r in runs])

    stats = (
        ref.stats
        if ref is not None
        else SolverStats(
            solver=path, integrator="", kernel="", held="", method="", rtol=0.0, atol=0.0, nfev=0
        )
    )
    return Batch(
        t=t,
        q=stack(lambda r: r.q),
        dq=stack(lambda r: r.dq),
        current=stack(lambda r: r.current),
        voltage=stack(lambda r: r.voltage),
        controller_states={
            k: stack(lambda r, k=k: r.controller_states[k])  # type: ignore[misc]
            for k in (ref.controller_states if ref is not None else {})
        },
        errors=errors,
        stats=stats,
        peaks=tuple(r.peaks if isinstance(r, Trajectory) else None for r in runs),
    )
