"""One resolved path per run: what integrates a set of closed loops, decided once.

:func:`plan` looks at the loops (plants, laws, sensors) and the options, and returns one
of three path objects, each with ``run`` (the loops' trajectories, a
:class:`~rled.sim.trajectory.Batch`), ``summarise`` (their set-point metrics), ``warm``
(compile, or load from the cache, what ``run`` will call) and ``describe`` (what runs,
in words):

* :class:`ReferencePath`: SciPy's ``solve_ivp`` on the laws' Python methods
  (:mod:`rled.sim.reference`), one loop after another;
* :class:`CompiledPath`: the loops stacked, on RODAS in numba or on LSODA, over one
  kernel set (:class:`~rled.sim.rodas.KernelSet`: the law's generic kernels or those
  generated for the loops' structure);
* :class:`SampledPath`: the zero-order-hold loop (:mod:`rled.sim.zoh`) of a sampled
  regulator, its plant between samples on an inner path (the held plant compiled, or
  compiled whole with Proposition 1's recursion or a played voltage table, or the
  plant's Python right-hand side).

An option the loops cannot honour is refused here, in one line naming it: a compiled
integrator or kernel set named for a law that has no compiled form, sensors on a
continuous law, a sampled reference path on another method than LSODA.  Every caller
(``simulate``, ``simulate_many``, ``summarise_many``, and through them tune, frontier,
compare, the Monte Carlo; ``linearize`` for its Jacobian) goes through :func:`plan`.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, cast

import numpy as np

from rled.control.protocol import Controller, DiscreteController, compiled_law, is_discrete
from rled.core.errors import ParameterError, SimulationError
from rled.core.validation import FloatArray
from rled.model.plant import Plant
from rled.model.sensors import Sensors
from rled.sim.options import SolverOptions, output_times
from rled.sim.packing import CompiledModel
from rled.sim.rodas import KernelSet, resolved_method
from rled.sim.tableaus import TABLEAUS
from rled.sim.trajectory import Batch, Summaries, Trajectory

if TYPE_CHECKING:
    from rled.sim.held import HeldPlan


@dataclass(frozen=True, kw_only=True, eq=False)
class Path:
    """What integrates the loops (built by :func:`plan`; subclasses below).

    Parameters
    ----------
    plants, controllers : tuple of Plant, Controller or DiscreteController
        The loops.
    options : SolverOptions
        Tolerances, budget and divergence limit of the run.
    sensors : Sensors, optional
        The sampled loop's sensors.
    """

    plants: tuple[Plant, ...]
    controllers: tuple[Controller | DiscreteController, ...]
    options: SolverOptions
    sensors: Sensors | None = None

    #: The path's name, :attr:`rled.sim.trajectory.SolverStats.solver` of its runs.
    kind = ""

    @property
    def integrator(self) -> str:
        """The integrator ("RODAS5P", "RODAS", "LSODA", "Radau", "BDF")."""
        raise NotImplementedError

    @property
    def kernel(self) -> str:
        """The Rosenbrock method's kernel set, "generated" or "generic"; "" where none
        runs."""
        return ""

    def describe(self) -> str:
        """What runs, in words."""
        raise NotImplementedError

    def run_one(
        self, s: int, x0: FloatArray, *, duration: float, output_interval: float,
        progress: Callable[[int, int], None] | None = None,
    ) -> Trajectory:  # fmt: skip
        """Loop ``s`` alone from ``x0`` (3n,); a failure raises
        :class:`~rled.core.errors.SimulationError`."""
        raise NotImplementedError

    def run(self, x0: FloatArray, *, duration: float, output_interval: float) -> Batch:
        """Every loop from ``x0`` ((3n,) or (S, 3n)) on one output grid; failures are
        recorded, not raised.

        Parameters
        ----------
        x0 : array_like, shape (3n,) or (S, 3n)
            Initial plant states (i [A], q [rad], q̇ [rad/s]).
        duration, output_interval : float
            Simulated time and output sampling [s].
        """
        n = self.plants[0].n
        starts = np.broadcast_to(np.asarray(x0, dtype=float), (len(self.plants), 3 * n))
        runs: list[Trajectory | SimulationError] = []
        for s, start in enumerate(starts):
            try:
                runs.append(self.run_one(s, start, duration=duration,
                                         output_interval=output_interval))  # fmt: skip
            except SimulationError as exc:
                runs.append(exc)
        return Batch.of(runs, output_times(duration, output_interval), n, self.kind)

    def summarise(
        self, x0: FloatArray, *, q_desired: FloatArray, band: float, duration: float,
        output_interval: float,
    ) -> Summaries:  # fmt: skip
        """:meth:`run`, each loop reduced to its set-point metrics on its samples
        (:func:`rled.sim.metrics_kernel.metric_rows`).

        Parameters
        ----------
        x0, duration, output_interval
            As in :meth:`run`.
        q_desired : ndarray, shape (n,)
            Desired positions [rad].
        band : float
            Relative settling band (0.02 for the 2 % settling time).
        """
        from rled.sim.metrics_kernel import metric_rows

        batch = self.run(x0, duration=duration, output_interval=output_interval)
        rows = metric_rows(batch.t, batch.q, batch.dq, batch.current, batch.voltage, q_desired,
                           band, batch.energy)  # fmt: skip
        peak_u, peak_i = batch.peak_arrays()
        unresolved = [0 if p is None else p.unresolved.size for p in batch.peaks]
        return Summaries(rows=rows, peak_voltage=peak_u, peak_current=peak_i,
                         peaks_unresolved=np.array(unresolved, dtype=np.int64),
                         errors=batch.errors, stats=batch.stats)  # fmt: skip

    def warm(self, *, summaries: bool = False) -> float:
        """Compile (or load from numba's cache) what :meth:`run` will call, on a 10 ms run
        of the first loop; the seconds it took (0 where nothing compiles).

        Parameters
        ----------
        summaries : bool
            Also what :meth:`summarise` calls.
        """
        return 0.0


@dataclass(frozen=True, kw_only=True, eq=False)
class ReferencePath(Path):
    """SciPy's ``solve_ivp`` on the laws' Python methods, loop by loop."""

    kind = "reference"

    @property
    def integrator(self) -> str:
        return self.options.reference_method

    def describe(self) -> str:
        return f"reference path: SciPy solve_ivp, {self.integrator}"

    def run_one(
        self, s: int, x0: FloatArray, *, duration: float, output_interval: float,
        progress: Callable[[int, int], None] | None = None,
    ) -> Trajectory:  # fmt: skip
        from rled.sim.reference import simulate_reference

        run = simulate_reference(
            self.plants[s], cast(Controller, self.controllers[s]), x0, duration=duration,
            output_interval=output_interval, options=self.options,
        )  # fmt: skip
        if progress is not None:
            progress(1, 1)
        return run


@dataclass(frozen=True, kw_only=True, eq=False)
class CompiledPath(Path):
    """The loops stacked on one integrator over one kernel set (:mod:`rled.sim.compiled`).

    Parameters
    ----------
    model : CompiledModel
        The loops, packed.
    method : {"RODAS5P", "RODAS", "LSODA"}
        The integrator resolved for these loops.
    kernels : KernelSet
        The kernels it calls.
    """

    model: CompiledModel
    method: str
    kernels: KernelSet
    kind = "compiled"

    @property
    def integrator(self) -> str:
        return self.method

    @property
    def kernel(self) -> str:
        return self.kernels.kind if self.method in TABLEAUS else ""

    def describe(self) -> str:
        if self.method == "LSODA":
            return "compiled path: LSODA (odeint), the law's compiled kernels"
        return f"compiled path: {self.method} in numba, {self.kernels.kind} kernels"

    def run(self, x0: FloatArray, *, duration: float, output_interval: float) -> Batch:
        from rled.sim.compiled import initial_states, run_batch

        model, y0 = self.model, initial_states(self.model, x0)
        t_eval = output_times(duration, output_interval)
        names = cast(Controller, self.controllers[0]).named_states
        return run_batch(model, y0, t_eval, options=self.options, integrator=self.method,
                         kernels=self.kernels, names=names)  # fmt: skip

    def run_one(
        self, s: int, x0: FloatArray, *, duration: float, output_interval: float,
        progress: Callable[[int, int], None] | None = None,
    ) -> Trajectory:  # fmt: skip
        (run,) = (
            self._subset(s, s + 1)
            .run(x0, duration=duration, output_interval=output_interval)
            .outcomes()
        )
        if isinstance(run, SimulationError):
            raise run
        if progress is not None:
            progress(1, 1)
        return run

    def _subset(self, start: int, stop: int) -> CompiledPath:
        """The loops start ≤ s < stop on this path."""
        return CompiledPath(
            plants=self.plants[start:stop], controllers=self.controllers[start:stop],
            options=self.options, method=self.method, kernels=self.kernels,
            model=replace(self.model, params=self.model.params[start:stop]),
        )  # fmt: skip

    def summarise(
        self, x0: FloatArray, *, q_desired: FloatArray, band: float, duration: float,
        output_interval: float,
    ) -> Summaries:  # fmt: skip
        if self.method not in TABLEAUS:
            return super().summarise(x0, q_desired=q_desired, band=band, duration=duration,
                                     output_interval=output_interval)  # fmt: skip
        from rled.sim.compiled import initial_states
        from rled.sim.rodas import run_summaries

        model, y0 = self.model, initial_states(self.model, x0)
        t_eval = output_times(duration, output_interval)
        return run_summaries(model.params, model.ints, y0, t_eval, self.options, self.kernels,
                             TABLEAUS[self.method], q_desired, band)  # fmt: skip

    def warm(self, *, summaries: bool = False) -> float:
        start = time.perf_counter()
        one = self._subset(0, 1)
        x0 = np.zeros(3 * self.plants[0].n)
        one.run(x0, duration=0.01, output_interval=0.01)
        if summaries:
            one.summarise(x0, q_desired=np.zeros(self.plants[0].n), band=0.02, duration=0.01,
                          output_interval=0.01)  # fmt: skip
        return time.perf_counter() - start


@dataclass(frozen=True, kw_only=True, eq=False)
class SampledPath(Path):
    """The zero-order-hold loop of a sampled regulator (:mod:`rled.sim.zoh`).

    Parameters
    ----------
    holds : tuple of HeldPlan
        Each loop's compiled held plant and what integrates it
        (:func:`rled.sim.held.held_plan`, resolved for that plant: plants of one batch
        may differ in structure); empty on the reference path (the plant's Python
        right-hand side under ``odeint``).
    """

    holds: tuple[HeldPlan, ...] = ()
    kind = "sampled"

    @property
    def held(self) -> str:
        """How the first loop runs: "whole" (Proposition 1's loop or a voltage table's
        compiled whole with the held plant), "compiled" (a Python loop over the
        compiled held plant) or "reference" (over the plant's Python right-hand
        side)."""
        if not self.holds:
            return "reference"
        return "whole" if self.holds[0].whole else "compiled"

    @property
    def integrator(self) -> str:
        return self.holds[0].integrator if self.holds else "LSODA"

    @property
    def kernel(self) -> str:
        first = self.holds[0] if self.holds else None
        return first.kernels.kind if first is not None and first.integrator in TABLEAUS else ""

    def describe(self) -> str:
        where = {
            "whole": "the regulator's loop compiled whole with the held plant",
            "compiled": "a Python loop over the compiled held plant",
            "reference": "a Python loop over the plant's Python right-hand side",
        }
        kernels = f", {self.kernel} kernels" if self.kernel else ""
        return f"sampled path: {where[self.held]}, {self.integrator}{kernels}"

    def run_one(
        self, s: int, x0: FloatArray, *, duration: float, output_interval: float,
        progress: Callable[[int, int], None] | None = None,
    ) -> Trajectory:  # fmt: skip
        from rled.sim.zoh import simulate_sampled

        return simulate_sampled(
            self.plants[s], cast(DiscreteController, self.controllers[s]), x0,
            duration=duration, output_interval=output_interval, options=self.options,
            sensors=self.sensors, held=self.holds[s] if self.holds else None,
            progress=progress,
        )  # fmt: skip

    def warm(self, *, summaries: bool = False) -> float:
        start = time.perf_counter()
        if self.holds:
            from rled.sim.held import held_plant, held_regulator_run, runs_whole

            first, n, regulator = self.holds[0], self.plants[0].n, self.controllers[0]
            if first.whole and runs_whole(regulator):
                held_regulator_run(self.plants[0], regulator, np.zeros(3 * n), 1, 1,
                                   self.options, None, first)  # fmt: skip
            else:
                advance, _ = held_plant(first, self.options)
                advance(np.zeros(3 * n), np.zeros(n), np.array([0.0, 1e-3]))
        return time.perf_counter() - start


def plan(
    plants: Sequence[Plant],
    controllers: Sequence[Controller | DiscreteController],
    options: SolverOptions,
    *,
    sensors: Sensors | None = None,
) -> Path:
    """The path that runs these loops under ``options``, resolved once (module docstring).

    Parameters
    ----------
    plants, controllers : sequence of Plant, Controller or DiscreteController, length S
        The loops (one n; sampled regulators or continuous laws, not both).
    options : SolverOptions
        The requested path, integrator, kernels and tolerances.
    sensors : Sensors, optional
        The sensors of a sampled loop.

    Raises
    ------
    ParameterError
        An option the loops cannot honour (module docstring), or loops that mix
        sampled and continuous laws or differ in n.
    """
    if len(plants) != len(controllers) or not plants:
        raise ParameterError(
            f"one controller per plant is needed; got {len(plants)} plants and "
            f"{len(controllers)} controllers"
        )
    loops = {"plants": tuple(plants), "controllers": tuple(controllers), "options": options,
             "sensors": sensors}  # fmt: skip
    discrete = [is_discrete(c) for c in controllers]
    if any(discrete) and not all(discrete):
        raise ParameterError("a batch cannot mix sampled regulators and continuous laws")
    if all(discrete):
        return _sampled(loops, options)
    if sensors is not None:
        raise ParameterError(
            "sensors are modelled in the sampled loop only; give the controller a sample time"
        )
    if options.path == "reference":
        return ReferencePath(**loops)  # type: ignore[arg-type]
    forms = [compiled_law(c) for c in controllers]
    if any(f is None for f in forms):
        missing = type(controllers[[f is None for f in forms].index(True)]).__name__
        named = [k for k, v in (("method", options.method),
                                ("kernel", None if options.kernel == "auto" else options.kernel))
                 if v is not None]  # fmt: skip
        if named:
            settings = " and ".join(f"{options.prefix}{k} = {getattr(options, k)!r}" for k in named)
            raise ParameterError(
                f"{settings} names the compiled path, and {missing} has no compiled form; "
                f"drop {'them' if len(named) > 1 else 'it'} or set {options.prefix}solver = "
                "'reference'"
            )
        return ReferencePath(**loops)  # type: ignore[arg-type]
    from rled.sim.compiled import pack

    model = pack(plants, cast(Sequence[Controller], controllers))
    method, kernels = resolved_method(options, model)
    return CompiledPath(**loops, model=model, method=method, kernels=kernels)  # type: ignore[arg-type]


def _sampled(loops: dict[str, object], options: SolverOptions) -> SampledPath:
    """The sampled path of these regulators: each loop's held plant resolved once."""
    if options.path == "reference":
        if options.reference_method != "LSODA":
            raise ParameterError(
                f"{options.prefix}method = {options.method!r}: the sampled loop's reference "
                f"path integrates each interval with LSODA only; set {options.prefix}method "
                "= 'LSODA'"
            )
        return SampledPath(**loops)  # type: ignore[arg-type]
    from rled.sim.held import held_plan, runs_whole

    pairs = zip(cast(tuple[Plant, ...], loops["plants"]),
                cast(tuple[object, ...], loops["controllers"]), strict=True)  # fmt: skip
    holds = tuple(held_plan(p, options, whole=runs_whole(c)) for p, c in pairs)
    return SampledPath(**loops, holds=holds)  # type: ignore[arg-type]
