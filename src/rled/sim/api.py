"""The entry points where plant, controller and solver meet.

:func:`simulate` runs one closed loop, :func:`simulate_many` many, and
:func:`summarise_many` many reduced to their metrics as they run; each asks
:func:`rled.sim.plan.plan` for the path once and runs on it:

* a :class:`~rled.control.protocol.DiscreteController` (one with a sample time) runs in
  the zero-order-hold loop (:mod:`rled.sim.zoh`), its plant between samples on the
  requested path; ``stats.solver`` is "sampled";
* a continuous controller that gives its compiled form (``compiled_law()``) runs on
  the compiled path (:mod:`rled.sim.compiled`) when ``solver`` asks for it;
* everything else runs on SciPy's path (:mod:`rled.sim.reference`).

The returned ``stats`` name the path that ran (``solver``, ``integrator``, ``kernel``).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from rled.control.protocol import Controller, DiscreteController, is_discrete
from rled.core.errors import ParameterError
from rled.core.validation import FloatArray, vector
from rled.model.plant import Plant
from rled.model.sensors import Sensors
from rled.sim.options import SolverOptions, solver_options
from rled.sim.plan import plan
from rled.sim.trajectory import Batch, Summaries, Trajectory


def _check_types(plant: Any, controller: Any) -> None:
    """Refuse, by name, a plant that is not a :class:`Plant` (a scenario's name, say), a
    controller with neither a continuous nor a sampled law's interface, and one for
    another number of joints."""
    if not isinstance(plant, Plant):
        hint = " (a scenario? use rled.load_scenario(name).simulate())" if isinstance(
            plant, str) else ""  # fmt: skip
        raise ParameterError(f"plant must be an rled.Plant; got {type(plant).__name__}{hint}")
    if not (is_discrete(controller) or hasattr(controller, "voltage")):
        raise ParameterError(
            "controller must be an rled controller (Controller or DiscreteController); "
            f"got {type(controller).__name__}"
        )
    if controller.n != plant.n:
        raise ParameterError(
            f"controller drives {controller.n} joints but the plant has {plant.n} (design "
            "the controller for this plant, e.g. its scenario's controller)"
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
    """Simulate the closed loop of equations (1)-(2) with ``controller``, from ``x0``.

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
    path = plan([plant], [controller], solver_options(solver), sensors=sensors)
    return path.run_one(0, _initial(plant, x0), duration=duration,
                        output_interval=output_interval, progress=progress)  # fmt: skip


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

    On the compiled path (every controller continuous with a compiled form of one law
    kernel and state size, one n) the loops run as one stacked system
    (:func:`rled.sim.compiled.run_batch`); otherwise one after another.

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
    for plant, controller in zip(plants, controllers, strict=False):
        _check_types(plant, controller)
    path = plan(plants, controllers, solver_options(solver), sensors=sensors)
    return path.run(_initials(plants, x0), duration=duration, output_interval=output_interval)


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
    (:func:`rled.sim.metrics_kernel.run_metrics`), for studies that need only those
    (the Monte Carlo).  Where the loops stack and run on RODAS, inside the kernel as each
    loop is integrated (:func:`rled.sim.rodas.run_summaries`), so no trajectory is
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
    for plant, controller in zip(plants, controllers, strict=False):
        _check_types(plant, controller)
    path = plan(plants, controllers, solver_options(solver), sensors=sensors)
    q_desired = vector("q_desired", q_desired, length=plants[0].n, sign="finite")
    return path.summarise(
        _initials(plants, x0),
        q_desired=q_desired,
        band=band,
        duration=duration,
        output_interval=output_interval,
    )


def _initial(plant: Plant, x0: FloatArray) -> FloatArray:
    """``x0`` checked as one plant state (i, q, q̇), shape (3n,)."""
    return vector("initial state", x0, length=3 * plant.n, sign="finite", per="(i, q, dq)")


def _initials(plants: Sequence[Plant], x0: FloatArray) -> FloatArray:
    """``x0`` checked as one state for every loop, shape (3n,), or one per loop, shape
    (S, 3n): finite, of the plants' size."""
    try:
        rows = np.asarray(x0, dtype=float)
    except (TypeError, ValueError):  # text, or rows of unequal length
        rows = np.array([])
    w = 3 * plants[0].n
    if rows.shape not in ((w,), (len(plants), w)) or not np.all(np.isfinite(rows)):
        raise ParameterError(
            f"x0 must be one finite state (i, q, dq) of {w} entries, or one per loop, "
            f"shape ({len(plants)}, {w}); got shape {rows.shape}"
        )
    return rows
