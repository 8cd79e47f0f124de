"""Automatic search for certified gains of Proposition 1 (``rled tune``).

Goal: among gain sets that satisfy every condition in the worst case over the
uncertainty box (:mod:`rled.analysis.certify.conditions`), with the requested radius, find the one
with the smallest nominal 2 % settling time from the scenario's initial state, subject
to peak |u| ≤ umax over the run.

Settling time needs a simulation (0.1-0.5 s each on the reference path), too slow to
drive a global search, so the search has three stages:

1. **Global, on a proxy.**  ``scipy.optimize.differential_evolution`` (seeded, so
   deterministic) over the logarithms of all diagonal gains (per joint), started from
   a population that contains the scenario's own gains.  Its objective is evaluated on
   the whole population at once: a penalty Σ max(0, 1 − lhs/rhs) for uncertified
   candidates (the vectorised worst-case check), and for certified ones minus the
   slowest non-zero decay rate of the closed loop linearised at its equilibrium
   (q_d, θ̂ = θ̄).  K̄_P,j is capped by umax/|q̃_j(0)|, the voltage at t = 0.
2. **Simulation of the best certified candidates** of the final population.
3. **Local refinement by simulation**: seeded random steps in log-gain space around
   the incumbent, accepted when certified, within umax and faster.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np
from scipy.optimize import differential_evolution

from rled.analysis.gain_space import GainSpace, gaps
from rled.analysis.linearize import decay_rate
from rled.analysis.metrics import Metrics, metrics
from rled.control.proposition1 import Proposition1
from rled.core.errors import ParameterError, RLEDError, SimulationError
from rled.core.validation import FloatArray, choice, integer, positive_integer, scalar
from rled.model.plant import Plant
from rled.model.robots.protocol import check_norm
from rled.model.uncertainty import MotorBox, Uncertainty
from rled.sim.api import simulate, summarise_many
from rled.sim.options import SolverOptions

if TYPE_CHECKING:
    from rled.analysis.certify.check import CheckReport
    from rled.sim.scenario import Scenario

#: Where a population's certificate can be evaluated (:class:`TuneSettings`).
CERTIFICATES = ("compiled", "numpy")

#: Looser tolerance used while searching (the winner is re-simulated by the caller).
SEARCH_SOLVER = SolverOptions(rtol=1e-6, atol=1e-8)


@dataclass(frozen=True, kw_only=True)
class TuneSettings:
    """Search budget and limits.

    Parameters
    ----------
    umax : float
        Largest allowed peak |u| [V] over the nominal run.
    radius : float
        r of condition (30).
    seed : int
        Seed of every random choice (same seed, same result).
    generations : int
        Differential-evolution generations.
    population : int
        Differential-evolution population multiplier (scipy's ``popsize``).
    simulate_best : int
        Certified candidates of the final population that are simulated.
    refine_steps : int
        Local refinement steps (one simulation each at most).
    spread : float
        Each gain is searched within [g / spread, g · spread] of the scenario's value.
    solver : SolverOptions
        How the candidates' runs are simulated (path, integrator, kernels, tolerances:
        :data:`SEARCH_SOLVER` by default, the compiled path at rtol 1e-6); its
        ``kernel`` also picks the linearisation's Jacobian: the generated kernels'
        exact one, or central differences of the loop's right-hand side
        (:func:`rled.analysis.linearize.decay_rate`).
    bound_norm : {"paper", "frobenius"}
        Form of k_g and k_c in the conditions (:data:`rled.model.robots.protocol.BOUND_NORMS`).
    certificate : {"compiled", "numpy"}
        Where each population's certificate is evaluated: the compiled kernel
        (:mod:`rled.analysis.certify.compiled`) or numpy's vectorised interval arithmetic;
        the same gaps to the bit, so the same search (:func:`rled.analysis.gain_space.gaps`).
    imax : float, optional
        Largest allowed peak |i| [A] (true peak), where the drive has a rating.
    hold_on : tuple of Plant
        Plants besides the nominal one on which every simulated candidate must keep
        peak |u| ≤ umax (and |i| ≤ imax): the box's, so that the limits hold on every
        plant and not on the nominal one only (none by default).
    """

    umax: float
    radius: float = 1.0
    seed: int = 0
    generations: int = 300
    population: int = 15
    simulate_best: int = 16
    refine_steps: int = 40
    spread: float = 30.0
    solver: SolverOptions = SEARCH_SOLVER
    bound_norm: str = "paper"
    certificate: str = "compiled"
    imax: float | None = None
    hold_on: tuple[Plant, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "umax", scalar("--umax", self.umax))
        if self.imax is not None:
            object.__setattr__(self, "imax", scalar("--current-rating", self.imax))
        object.__setattr__(self, "radius", scalar("--radius", self.radius))
        for key in ("generations", "population", "simulate_best", "refine_steps"):
            positive_integer("--generations" if key == "generations" else key, getattr(self, key))
        integer("--seed", self.seed, low=0)
        if not isinstance(self.solver, SolverOptions):
            raise ParameterError(
                f"solver must be a SolverOptions; got {type(self.solver).__name__}"
            )
        choice("certificate", self.certificate, CERTIFICATES)
        check_norm(self.bound_norm, "design.bounds")
        if scalar("spread", self.spread) <= 1.0:
            raise ParameterError(f"spread must be a number above 1; got {self.spread!r}")


@dataclass(frozen=True, kw_only=True)
class TuneResult:
    """The winner, its run, and the search's work.

    Attributes
    ----------
    controller : Proposition1
        The winning gains (with the scenario's q_d, Φ(q_d) and voltage limit).
    metrics : Metrics
        Its run on the nominal plant (true peaks, settling off the signal).
    decay_rate : float
        The slowest closed-loop eigenvalue's real part at the equilibrium, negated [1/s]
        (:func:`rled.analysis.linearize.decay_rate`).
    candidates_checked : int
        Gain sets whose conditions the search evaluated over the box.
    simulations : int
        Closed-loop runs the search made (every plant of ``hold_on`` counted).
    """

    controller: Proposition1
    metrics: Metrics
    decay_rate: float
    candidates_checked: int
    simulations: int


def tune(
    plant: Plant,
    controller: Proposition1,
    x0: FloatArray,
    *,
    duration: float,
    uncertainty: Uncertainty,
    settings: TuneSettings,
    progress: Callable[[str, int, int], None] | None = None,
) -> TuneResult:
    """Search gains that meet every condition of Proposition 1 over the box and settle
    fastest within umax (the method is in this module's docstring).

    Parameters
    ----------
    plant : Plant
        Nominal plant (centre of the uncertainty box).
    controller : Proposition1
        Starting gains; q_d and Φ(q_d) are kept.
    x0 : ndarray, shape (3n,)
        Initial plant state of the nominal run.
    duration : float
        Length of each nominal run [s].
    uncertainty : Uncertainty
        The box every condition must hold on.
    settings : TuneSettings
        Limits and budget.
    progress : callable, optional
        Called as ``progress(stage, done, total)``.

    Raises
    ------
    RLEDError
        No certified candidate within umax was found.
    """
    n = plant.n
    box = MotorBox.around(plant.drives, uncertainty)
    bounds = uncertainty.robot_bounds(plant, settings.bound_norm)
    space = GainSpace(
        controller, x0[n : 2 * n] - controller.q_desired, settings.spread, settings.umax
    )
    checked = [0]
    report = progress or (lambda stage, done, total: None)
    exact, any_size = settings.solver.kernel != "generic", settings.solver.kernel == "generated"
    compiled = settings.certificate == "compiled"

    def violation(x: FloatArray) -> FloatArray:
        checked[0] += x.shape[0]
        return np.asarray(
            gaps(space, controller, box, bounds, settings.radius, x, compiled=compiled).sum(axis=0)
        )

    def objective(xt: FloatArray) -> FloatArray:
        x = xt.T
        viol = violation(x)
        out = 10.0 + viol
        for j in np.flatnonzero(viol == 0):
            out[j] = -decay_rate(
                plant, space.controller(controller, x[j]), exact=exact, any_size=any_size
            )
        return out

    generation = [0]

    def step(*_: object) -> None:
        generation[0] += 1
        report("search", generation[0], settings.generations)

    rng = np.random.default_rng(settings.seed)
    size = settings.population * space.lo.size
    init = rng.uniform(space.lo, space.hi, size=(size, space.lo.size))
    init[0] = space.start
    de = differential_evolution(
        objective,
        list(zip(space.lo, space.hi, strict=True)),
        init=init,
        vectorized=True,
        updating="deferred",
        seed=settings.seed,
        maxiter=settings.generations,
        tol=0.0,
        polish=False,
        mutation=(0.5, 1.0),
        recombination=0.9,
        callback=step,
    )
    population = de.population
    energies = de.population_energies
    order = [k for k in np.argsort(energies, kind="stable") if energies[k] < 0]
    shortlist = order[: settings.simulate_best]
    if not shortlist:
        raise RLEDError(
            f"no gain set satisfies every condition over the uncertainty box with radius "
            f"{settings.radius:g} and K̄_P within umax = {settings.umax:g} V; try a smaller "
            "radius, less uncertainty, a larger --umax or more generations"
        )
    simulations = [0]
    search_solver = settings.solver

    def score(x: FloatArray) -> tuple[float, Metrics] | None:
        c = space.controller(controller, x)
        simulations[0] += 1
        try:
            traj = simulate(plant, c, x0, duration=duration, solver=search_solver)
        except SimulationError:
            return None
        m = metrics(traj, c.q_desired)
        imax = math.inf if settings.imax is None else settings.imax
        if m.peak_voltage.max() > settings.umax or m.peak_current.max() > imax:
            return None
        if settings.hold_on:
            plants = list(settings.hold_on)
            held = summarise_many(plants, [c] * len(plants), x0, q_desired=c.q_desired,
                                  band=0.02, duration=duration, output_interval=duration / 1000,
                                  solver=search_solver)  # fmt: skip
            simulations[0] += len(settings.hold_on)
            if any(e is not None for e in held.errors) or not (
                held.peak_voltage.max() <= settings.umax and held.peak_current.max() <= imax
            ):
                return None
        return float(m.settling_time.max()), m

    found: list[tuple[float, FloatArray, Metrics]] = []
    for done, k in enumerate(shortlist, 1):
        res = score(population[k])
        if res is not None:
            found.append((res[0], population[k], res[1]))
        report("simulate", done, len(shortlist))
    if not found:
        limits = f"umax = {settings.umax:g} V" + (
            "" if settings.imax is None else f" and imax = {settings.imax:g} A"
        )
        where = " on every plant held" if settings.hold_on else ""
        raise RLEDError(
            f"no certified candidate kept its peaks within {limits}{where} in simulation; "
            "raise the limits"
        )
    best_t, best_x, best_m = min(found, key=lambda r: r[0])
    step_size = 0.1
    for done in range(1, settings.refine_steps + 1):
        trial = np.clip(best_x + step_size * rng.normal(size=best_x.size), space.lo, space.hi)
        res = score(trial) if violation(trial[None, :])[0] == 0 else None
        if res is not None and res[0] < best_t:
            best_t, best_x, best_m = res[0], trial, res[1]
            step_size = min(0.3, step_size * 1.5)
        else:
            step_size = max(0.005, step_size * 0.8)
        report("refine", done, settings.refine_steps)
    winner = space.controller(controller, best_x)
    return TuneResult(
        controller=winner,
        metrics=best_m,
        decay_rate=decay_rate(plant, winner, exact=exact, any_size=any_size),
        candidates_checked=checked[0],
        simulations=simulations[0],
    )


@dataclass(frozen=True, kw_only=True)
class ScenarioTune:
    """What ``rled tune`` reports: the search, the original and tuned runs, the check.

    Parameters
    ----------
    result : TuneResult
        The search's winner and work.
    settings : TuneSettings
        The settings used (``umax`` resolved).
    original : Metrics
        The scenario's own gains, simulated with its settings.
    tuned : Metrics
        The winner, re-simulated with the scenario's own solver settings.
    report : CheckReport
        The winner's check over the box.
    """

    result: TuneResult
    settings: TuneSettings
    original: Metrics
    tuned: Metrics
    report: CheckReport


def tune_settings(
    sc: Scenario,
    *,
    umax: float | None = None,
    radius: float | None = None,
    seed: int = 0,
    generations: int = 300,
) -> TuneSettings:
    """The search settings for a scenario (``umax`` still unresolved when ``None``: the
    search then uses the peak |u| of the scenario's own gains, see :func:`tune_scenario`).

    Parameters
    ----------
    sc : Scenario
        The scenario (its radius, solver path and bound form are the defaults).
    umax : float, optional
        Largest peak |u| [V].
    radius : float, optional
        r of condition (30) (default: ``design.radius``).
    seed : int
        Seed of the search.
    generations : int
        Differential-evolution generations.
    """
    return TuneSettings(
        umax=umax if umax is not None else 1.0,
        radius=radius if radius is not None else sc.radius,
        seed=seed,
        generations=generations,
        solver=search_options(sc.solver),
        bound_norm=sc.bound_norm,
    )


def search_options(options: SolverOptions) -> SolverOptions:
    """A scenario's solver options for a gain search's candidate runs: its path,
    integrator, kernels, budget and divergence limit, at :data:`SEARCH_SOLVER`'s
    tolerances (a search ranks candidates; the winner is re-simulated with the
    scenario's own).

    Parameters
    ----------
    options : SolverOptions
        The scenario's (``simulation.*``).
    """
    return replace(options, rtol=SEARCH_SOLVER.rtol, atol=SEARCH_SOLVER.atol)


def tune_scenario(
    sc: Scenario,
    *,
    umax: float | None = None,
    radius: float | None = None,
    seed: int = 0,
    generations: int = 300,
    hold_box: bool = False,
    progress: Callable[[str, int, int], None] | None = None,
) -> ScenarioTune:
    """:func:`tune` on a scenario: default umax, the winner re-simulated and re-checked.

    Parameters
    ----------
    sc : Scenario
        The scenario (``controller.kind`` must be "proposition1"); a sampled regulator
        is tuned in continuous time.
    umax : float, optional
        Largest peak |u| [V]; default: the peak of the scenario's own gains.
    radius : float, optional
        r of condition (30) (default: ``design.radius``).
    seed : int
        Seed of the search.
    generations : int
        Differential-evolution generations.
    hold_box : bool
        Hold umax on every corner of the box too (up to
        :data:`rled.analysis.law_tuning.budget.MAX_CORNERS` seeded ones), not on the
        nominal plant only (:attr:`TuneSettings.hold_on`).
    progress : callable, optional
        ``progress(stage, done, total)``.
    """
    from rled.analysis.certify.check import check
    from rled.analysis.law_tuning.budget import box_plants

    if sc.kind != "proposition1":
        raise ParameterError(
            f"the search is for Proposition 1; the scenario has controller.kind = {sc.kind!r}"
        )
    settings = tune_settings(sc, umax=umax, radius=radius, seed=seed, generations=generations)
    original = metrics(sc.simulate(), sc.controller.q_desired)
    resolved = umax if umax is not None else float(original.peak_voltage.max())
    held = box_plants(sc, corners=None, random_plants=0, seed=seed)[1:] if hold_box else []
    settings = replace(settings, umax=resolved, hold_on=tuple(held))
    res = tune(
        sc.plant, sc.controller, sc.initial_state, duration=sc.duration,
        uncertainty=sc.uncertainty, settings=settings, progress=progress,
    )  # fmt: skip
    c = res.controller
    tuned = metrics(sc.simulate(c), c.q_desired)
    rep = check(
        sc.plant, c, sc.initial_state, uncertainty=sc.uncertainty, radius=settings.radius,
        bound_norm=sc.bound_norm,
    )  # fmt: skip
    return ScenarioTune(result=res, settings=settings, original=original, tuned=tuned, report=rep)
