"""The validated study a scenario file describes, and how it runs.

A :class:`Scenario` holds the model objects (plant, Proposition 1's gains, the initial
state) and the settings of a study; :meth:`Scenario.simulate` hands them to
:func:`rled.simulate`, the one place a simulation path is chosen.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from rled.control.proposition1 import Proposition1
from rled.control.protocol import Controller, DiscreteController, compiled_law, is_discrete
from rled.control.registry import controller as registered_controller
from rled.control.sampled import SampledProposition1
from rled.core.validation import FloatArray
from rled.model.plant import Plant
from rled.model.sensors import Sensors
from rled.model.uncertainty import Uncertainty
from rled.sim.api import simulate, simulate_many, summarise_many
from rled.sim.options import SolverOptions
from rled.sim.trajectory import Batch, Summaries, Trajectory


@dataclass(frozen=True, kw_only=True)
class Scenario:
    """A validated study: plant, controller, initial state and settings.

    Parameters
    ----------
    name : str
        Short name (embedded name or file stem), used for the output folder.
    title : str
        Human-readable description.
    plant : Plant
        Robot and drives.
    controller : Proposition1
        The regulator with its gains and Φ(q_d).
    initial_state : ndarray, shape (3n,)
        (i(0) [A], q(0) [rad], q̇(0) [rad/s]).
    duration : float
        Simulated time [s].
    output_interval : float
        Sampling period of the saved trajectory [s].
    solver : SolverOptions
        Integrator settings.
    uncertainty : Uncertainty
        Relative half-widths of the parameter box.
    radius : float
        Design radius r of condition (30), the paper's ‖x‖ < 1.
    bound_norm : str
        ``design.bounds``: the form of k_g and k_c
        (:data:`rled.model.robots.protocol.BOUND_NORMS`).
    kind : str
        ``controller.kind``: a kind of :data:`rled.control.registry.KINDS`
        (a baseline's gains follow from the scenario's Proposition 1 gains).
    sample_time : float or None
        Sample time T of a sampled-data regulator [s]; ``None``: continuous time.
    velocity : str
        Velocity source of the sampled regulator ("measured", "difference", "filter").
    sensors : Sensors or None
        Encoder and noise model of the sampled loop.
    document : Mapping
        The parsed TOML document it was built from (for writing a modified copy).
    tuned : Controller or None
        A continuous law that runs in place of the registry's design of ``kind`` (a
        baseline with tuned gains, for ``rled compare --tune --samples``); ``None``: the
        design.  Its parameter block enters :meth:`digest`.
    """

    name: str
    title: str
    plant: Plant
    controller: Proposition1
    initial_state: FloatArray
    duration: float
    output_interval: float
    solver: SolverOptions
    uncertainty: Uncertainty
    radius: float
    bound_norm: str = "paper"
    kind: str = "proposition1"
    sample_time: float | None = None
    velocity: str = "measured"
    sensors: Sensors | None = None
    document: Mapping[str, Any] = field(default_factory=dict, repr=False, compare=False)
    tuned: Controller | None = field(default=None, repr=False, compare=False)

    def digest(self) -> str:
        """SHA-256 of the parsed document (keys sorted): names this exact study in files
        that must not mix studies (Monte Carlo ``run.json``, exported controller code)."""
        doc: Mapping[str, Any] = self.document
        if self.tuned is not None:
            form = compiled_law(self.tuned)
            gains = repr(self.tuned) if form is None else form.block.tolist()
            doc = {**doc, "tuned": {"kind": self.kind, "gains": gains}}
        text = json.dumps(doc, sort_keys=True, default=str)
        return hashlib.sha256(text.encode()).hexdigest()

    def regulator(self, kind: str) -> Controller:
        """The continuous controller of ``kind`` designed for this scenario's nominal plant.

        Parameters
        ----------
        kind : str
            A kind of :data:`rled.control.registry.KINDS`.
        """
        return registered_controller(kind, self.plant, self.controller)

    def law(self) -> Controller | DiscreteController:
        """The scenario's own regulator: ``controller.kind`` (its :attr:`tuned` law where
        set), sampled when ``controller.sample_time`` is set (a new one each call: a
        sampled one has state)."""
        if self.sample_time is not None:
            return SampledProposition1(self.controller, self.sample_time, velocity=self.velocity)
        return self.tuned if self.tuned is not None else self.regulator(self.kind)

    def simulate(
        self,
        controller: Controller | DiscreteController | None = None,
        *,
        progress: Callable[[int, int], None] | None = None,
    ) -> Trajectory:
        """Run the scenario (its duration, sampling, solver and sensors) with its own
        regulator, or with ``controller`` in its place: a continuous law runs with ideal
        sensors, a sampled one (a compiled library, say) through the scenario's sensors.

        Parameters
        ----------
        controller : Controller or DiscreteController, optional
            A law to run instead of :meth:`law`.
        progress : callable, optional
            ``progress(done, total)``, as in :func:`rled.simulate`.
        """
        law = controller if controller is not None else self.law()
        return simulate(
            self.plant, law, self.initial_state, duration=self.duration,
            output_interval=self.output_interval, solver=self.solver,
            sensors=self.sensors if controller is None or is_discrete(controller) else None,
            progress=progress,
        )  # fmt: skip

    def simulate_plants(self, plants: Sequence[Plant]) -> Batch:
        """The scenario's own regulator, designed for the nominal plant, on each of
        ``plants`` (a Monte Carlo block), through :func:`rled.sim.api.simulate_many`.

        Parameters
        ----------
        plants : sequence of Plant
            Plants of the same structure as the scenario's (sampled in its box).
        """
        return simulate_many(
            plants, [self.law() for _ in plants], self.initial_state, duration=self.duration,
            output_interval=self.output_interval, solver=self.solver, sensors=self.sensors,
        )  # fmt: skip

    def summarise_plants(self, plants: Sequence[Plant], *, band: float) -> Summaries:
        """:meth:`simulate_plants`, each run reduced to its set-point metrics as it ran,
        through :func:`rled.sim.api.summarise_many` (what a Monte Carlo block keeps).

        Parameters
        ----------
        plants : sequence of Plant
            Plants of the same structure as the scenario's (sampled in its box).
        band : float
            Relative settling band.
        """
        return summarise_many(
            plants, [self.law() for _ in plants], self.initial_state,
            q_desired=self.controller.q_desired, band=band, duration=self.duration,
            output_interval=self.output_interval, solver=self.solver, sensors=self.sensors,
        )  # fmt: skip
