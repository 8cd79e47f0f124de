"""The search of every law's gains to one budget (:mod:`rled.analysis.law_tuning`)."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from functools import partial
from typing import TYPE_CHECKING, Any

import numpy as np
from scipy.optimize import differential_evolution

from rled.analysis.law_tuning.budget import (
    Budget,
    Verdict,
    box_plants,
    runs,
    unlimited,
    verdict,
    worst_plant,
)
from rled.control.protocol import Controller
from rled.control.registry import controller, law_class
from rled.core.errors import ParameterError, RLEDError
from rled.core.validation import FloatArray, integer, positive_integer, scalar
from rled.model.plant import Plant
from rled.sim.options import SolverOptions
from rled.sim.trajectory import Summaries

if TYPE_CHECKING:
    from rled.sim.scenario import Scenario


#: Per law, the gains its search varies and how: "joint" (a multiplier per joint, log
#: scale), "shared" (one multiplier for the whole field, log scale) or "signed" (per
#: joint, linear, either sign).
def searched(kind: str) -> tuple[tuple[str, str], ...]:
    """The gains the search of ``kind`` varies and how: the law's own ``searched``
    (:mod:`rled.control.registry`), each (field, "joint" | "signed" | "shared")."""
    return law_class(kind).searched


#: Range of a "signed" gain, in multiples of its procedure value.
SIGNED = 3.0

#: The search's runs: RODAS at rtol 1e-6 (the winner is verified at :data:`VERIFY`); a
#: candidate whose state passes 1e4 or that needs more than 10⁵ evaluations fails fast.
SEARCH = SolverOptions(rtol=1e-6, atol=1e-8, divergence_limit=1e4, max_evaluations=100_000)

#: Output samples of a search run over the horizon (the verification reads
#: :data:`rled.analysis.law_tuning.budget.VERIFY_SAMPLES`).
SEARCH_SAMPLES = 5000


@dataclass(frozen=True, kw_only=True)
class SearchSettings:
    """The search's budget, the same for every law.

    Parameters
    ----------
    seed : int
        Seed of every random choice (plants and search).
    generations : int
        Differential-evolution generations per round.
    population : int
        Its population multiplier (scipy's ``popsize``).
    spread : float
        Each log-scaled gain within [g / spread, g · spread] of its procedure value.
    rounds : int
        Search rounds at most (each adds the worst verification plant).
    corners : int
        Seeded corners of the box among the first search plants (besides the nominal).
    random_plants : int
        Seeded random plants among the verification plants (besides the nominal and
        every corner, or :data:`MAX_CORNERS` seeded ones where the box has more).
    """

    seed: int = 0
    generations: int = 25
    population: int = 6
    spread: float = 30.0
    rounds: int = 3
    corners: int = 4
    random_plants: int = 36

    def __post_init__(self) -> None:
        integer("--seed", self.seed, low=0)
        for key in ("generations", "population", "rounds", "corners", "random_plants"):
            positive_integer("--generations" if key == "generations" else key, getattr(self, key))
        if scalar("spread", self.spread) <= 1.0:
            raise ParameterError(f"spread must be a number above 1; got {self.spread!r}")


@dataclass(frozen=True, kw_only=True)
class LawSpace:
    """A law's searched gains as a vector x: multipliers of its procedure gains.

    Parameters
    ----------
    base : Controller
        The law with its procedure gains (x = 0).
    fields : tuple of (str, str)
        The searched fields and how (:func:`searched`).
    spread : float
        As in :class:`SearchSettings`.
    """

    base: Controller
    fields: tuple[tuple[str, str], ...]
    spread: float
    _sizes: tuple[int, ...] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        sizes = tuple(np.size(getattr(self.base, name)) if how != "shared" else 1
                      for name, how in self.fields)  # fmt: skip
        object.__setattr__(self, "_sizes", sizes)

    @property
    def bounds(self) -> list[tuple[float, float]]:
        """Bounds of each entry of x."""
        span = float(np.log10(self.spread))
        out: list[tuple[float, float]] = []
        for (_, how), size in zip(self.fields, self._sizes, strict=True):
            out += [(-SIGNED, SIGNED) if how == "signed" else (-span, span)] * size
        return out

    @property
    def origin(self) -> FloatArray:
        """x of the procedure gains: 0 for a log-scaled gain, the sign of its value for a
        "signed" one (a negative K̄_D is −1 × its magnitude)."""
        out: list[float] = []
        for (name, how), size in zip(self.fields, self._sizes, strict=True):
            if how == "signed":
                out += list(np.where(np.asarray(getattr(self.base, name)) < 0, -1.0, 1.0))
            else:
                out += [0.0] * size
        return np.array(out)

    def controller(self, x: FloatArray) -> Controller:
        """The law at x."""
        changes: dict[str, Any] = {}
        at = 0
        for (name, how), size in zip(self.fields, self._sizes, strict=True):
            value, part = getattr(self.base, name), x[at : at + size]
            at += size
            if how == "signed":
                changes[name] = np.abs(value) * part
            elif how == "joint":
                changes[name] = value * 10.0**part
            else:
                scaled = value * 10.0 ** part[0]
                changes[name] = float(scaled) if np.ndim(value) == 0 else scaled
        return replace(self.base, **changes)  # type: ignore[type-var]


def searched_gains(c: Controller, kind: str) -> dict[str, Any]:
    """The gains of ``c`` that the search of ``kind`` varies (:func:`searched`), for a
    report."""
    return {name: np.asarray(getattr(c, name)).tolist() for name, _ in searched(kind)}


def costs(found: Summaries, count: int, budget: Budget) -> FloatArray:
    """The search cost of ``count`` candidates from their runs (module docstring)."""
    excess = budget.excess(found).reshape(count, -1).max(axis=1)
    settle = np.nan_to_num(found.rows[:, 1, :], posinf=budget.horizon).max(axis=1)
    worst = settle.reshape(count, -1).max(axis=1)
    h = budget.horizon
    return np.where(excess == 0.0, worst, np.where(np.isfinite(excess), h * (1 + excess), 10 * h))


def tune_law(
    sc: Scenario,
    *,
    kind: str,
    budget: Budget,
    settings: SearchSettings,
    verification: Sequence[Plant],
    progress: Callable[[int, int], None] | None = None,
) -> Verdict:
    """The search of the module docstring for one law, then its verdict.

    Parameters
    ----------
    sc : Scenario
        The scenario: its nominal plant (what each designer knows), box, initial state,
        q_d and Proposition 1's gains (the procedure's start).
    kind : str
        A law kind (:func:`searched`).
    budget : Budget
        The limits.
    settings : SearchSettings
        The search's budget.
    verification : sequence of Plant
        The plants the winner is judged on (:func:`box_plants`).
    progress : callable, optional
        Called as ``progress(generation, total)`` over every round.
    """
    base = controller(kind, unlimited(sc.plant), sc.controller)
    space = LawSpace(base=base, fields=searched(kind), spread=settings.spread)
    plants = box_plants(sc, corners=settings.corners, random_plants=0, seed=settings.seed)
    report = progress or (lambda done, total: None)
    total, done = settings.rounds * settings.generations, [0]
    rng = np.random.default_rng(settings.seed)
    bounds = np.array(space.bounds)
    size = settings.population * len(bounds)
    init = rng.uniform(bounds[:, 0], bounds[:, 1], size=(size, len(bounds)))
    init[0] = space.origin
    best = space.origin
    for _ in range(settings.rounds):

        def cost(xs: FloatArray, plants: list[Plant] = plants) -> FloatArray:
            laws = [space.controller(xs[:, s]) for s in range(xs.shape[1])]
            found = runs(sc, plants, laws, budget, SEARCH, samples=SEARCH_SAMPLES)
            return costs(found, len(laws), budget)

        def step(*_: object) -> None:
            done[0] += 1
            report(done[0], total)

        res = differential_evolution(
            cost, space.bounds, vectorized=True, updating="deferred", init=init,
            maxiter=settings.generations, seed=settings.seed, polish=False, callback=step,
        )  # fmt: skip
        best, init = res.x, res.population
        check = runs(sc, verification, [space.controller(best)], budget, SEARCH,
                     samples=SEARCH_SAMPLES)  # fmt: skip
        excess = budget.excess(check)
        if not np.any(excess > 0):
            break
        plants = [*plants, verification[worst_plant(excess)]]
    report(total, total)
    c = space.controller(best)
    return verdict(sc, kind, kind, c, searched_gains(c, kind), budget, verification,
                   certified=False)  # fmt: skip


def certified_proposition1(
    sc: Scenario,
    *,
    budget: Budget,
    settings: SearchSettings,
    verification: Sequence[Plant],
    progress: Callable[[int, int], None] | None = None,
) -> Verdict:
    """Proposition 1 tuned with the paper's certificate (``rled tune`` at umax = the
    supply, over the horizon), then judged like every law.

    Parameters
    ----------
    sc, budget, settings, verification, progress
        As in :func:`tune_law` (``settings.seed`` and ``settings.generations`` × 4 go to
        the certified search, whose proxy objective is cheap).
    """
    from rled.analysis.tune import tune, tune_settings

    tuning = replace(
        tune_settings(sc, umax=budget.supply, seed=settings.seed,
                      generations=4 * settings.generations),
        imax=budget.current, hold_on=tuple(verification[1:]),
    )  # fmt: skip
    label = "proposition1 (certified)"
    try:
        found = tune(
            unlimited(sc.plant), sc.controller, sc.initial_state, duration=budget.horizon,
            uncertainty=sc.uncertainty, settings=tuning,
            progress=None if progress is None else lambda _, done, total: progress(done, total),
        )  # fmt: skip
    except RLEDError as exc:
        nan = np.full(sc.plant.n, np.nan)
        return Verdict(kind="proposition1", label=label, controller=None, gains={}, certified=True,
                       meets=False, settling=nan, peak_voltage=nan, peak_current=nan,
                       final_error=nan, plants=0, breaking=0, note=str(exc))  # fmt: skip
    gains = searched_gains(found.controller, "proposition1")
    return verdict(sc, "proposition1", label, found.controller, gains, budget, verification,
                   certified=True)  # fmt: skip


def tune_all(
    sc: Scenario,
    kinds: Sequence[str],
    budget: Budget,
    settings: SearchSettings,
    *,
    progress: Callable[[int, int], None] | None = None,
) -> list[Verdict]:
    """Every law of ``kinds`` tuned to ``budget`` (:func:`tune_law`), and Proposition 1
    with its certificate too (:func:`certified_proposition1`) where it is among them,
    judged on the same verification plants.

    Parameters
    ----------
    sc, budget, settings
        As in :func:`tune_law`.
    kinds : sequence of str
        Law kinds (:func:`searched`).
    progress : callable, optional
        Called as ``progress(done, total)`` in search generations over all laws.
    """
    verification = box_plants(sc, corners=None, random_plants=settings.random_plants,
                              seed=settings.seed)  # fmt: skip
    jobs = [(k, False) for k in kinds] + (
        [("proposition1", True)] if "proposition1" in kinds else []
    )
    total = len(jobs) * settings.rounds * settings.generations
    out = []
    for done, (kind, certified) in enumerate(jobs):
        base = done * settings.rounds * settings.generations

        def report(step: int, steps: int, base: int = base) -> None:
            if progress is not None:
                progress(base + round(step / steps * settings.rounds * settings.generations), total)

        run = certified_proposition1 if certified else partial(tune_law, kind=kind)
        out.append(run(sc, budget=budget, settings=settings, verification=verification,
                       progress=report))  # fmt: skip
    return out
