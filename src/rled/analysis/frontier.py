"""The certified design frontier: what each level of uncertainty allows.

For each radius r of (30) and each half-width δ of a grid (ascending), given to the
chosen parameter kinds (default ``motors``: K_a, R and L; or any of
:data:`rled.model.uncertainty.KINDS`, the others keeping the scenario's
widths), a point of the frontier holds

* the ε cap of the certificate (:func:`rled.analysis.epsilon_cap.max_epsilon`);
* the certified settling time: ``rled tune`` (:func:`rled.analysis.tune.tune`, its
  default 300 generations, from the scenario's gains) on that box, its winner
  re-simulated with the scenario's own solver settings (the cap's gains themselves where
  the tune finds nothing); ``inf`` where no certified gain set keeps its run within umax.

Shorter searches were measured and dropped (``benchmarks/bench_frontier.py``,
``docs/reference/benchmarks.md``): a 40-generation tune from the neighbouring point's
winner gave 41 s at ±10 % (that winner is not certified on the wider box), a
150-generation one from the cap's gains 20.7 s and took longer in all than nine full
tunes; the full tune gives 13.85 s.
* the binding conditions at the cap, and the tuned gains;
* where asked, the computed certificate's point (issue 31): ``rled tune --certificate
  computed`` (:func:`rled.analysis.law_tuning.computed.computed_tune`) on that box, its
  certified settling bound and the worst settling its gains are measured at on the
  box's plants (``inf`` where nothing certifies from the scenario's initial state).

:func:`largest_uncertainty` answers the inverse question from the frontier: the
largest δ of the grid whose certified settling meets a target.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from rled.analysis.epsilon_cap import max_epsilon, scenario_umax
from rled.analysis.law_tuning.search import SearchSettings
from rled.analysis.metrics import metrics
from rled.analysis.tune import TuneSettings, search_options, tune
from rled.control.proposition1 import GAIN_NAMES, Proposition1
from rled.core.errors import ParameterError, RLEDError
from rled.core.validation import comma_list, positive_integer, scalar
from rled.model.uncertainty import KINDS, ROBOT_KINDS, nominal_values

if TYPE_CHECKING:
    from rled.sim.scenario import Scenario

#: Generations of each point's tune (``rled tune``'s default).
GENERATIONS = 300


@dataclass(frozen=True, kw_only=True)
class FrontierPoint:
    """One point of the frontier.

    Parameters
    ----------
    delta : float
        Relative half-width of the chosen kinds.
    kinds : tuple of str
        The kinds δ applies to.
    radius : float
        r of (30).
    umax : float
        Voltage limit of the search [V].
    max_epsilon : float
        The certificate's ε cap [1/s].
    binding : tuple of str
        Conditions binding at the cap.
    settling : float
        2 % settling time of the tuned gains, slowest joint [s] (``inf``: none found).
    epsilon : float
        ε of the tuned gains [1/s] (NaN: none found).
    gains : dict
        The tuned gains by name (:data:`rled.control.proposition1.GAIN_NAMES`, lists),
        empty when none was found.
    computed_bound : float
        The computed certificate's settling bound of its tune's gains [s] (inf: none
        certified; NaN: not asked).
    computed_settling : float
        Those gains' worst 2 % settling over the box's plants, simulated [s].
    """

    delta: float
    kinds: tuple[str, ...]
    radius: float
    umax: float
    max_epsilon: float
    binding: tuple[str, ...]
    settling: float
    epsilon: float
    gains: dict[str, list[float]]
    computed_bound: float = math.nan
    computed_settling: float = math.nan

    def row(self) -> dict[str, Any]:
        """The point as a flat record (a CSV row, a JSON object); the computed
        certificate's columns only where it was asked."""
        computed = (
            {}
            if math.isnan(self.computed_bound)
            else {
                "computed_bound": self.computed_bound,
                "computed_settling": self.computed_settling,
            }
        )
        return {
            "delta": self.delta, "kinds": " ".join(self.kinds), "radius": self.radius,
            "umax": self.umax,
            "max_epsilon": self.max_epsilon, "binding": " ".join(self.binding),
            "settling": self.settling, "epsilon": self.epsilon,
        } | computed | {
            f"{k}_{j + 1}": v for k, vals in self.gains.items() for j, v in enumerate(vals)
        }  # fmt: skip


def grid(text: str, name: str) -> tuple[float, ...]:
    """A comma-separated grid of numbers from the command line, validated.

    Parameters
    ----------
    text : str
        "0,0.01,0.05".
    name : str
        The option, for messages ("--uncertainty").
    """
    entries = comma_list(name, text)
    try:
        values = tuple(float(v) for v in entries)
    except ValueError:
        raise ParameterError(f"{name} must be comma-separated numbers; got {text!r}") from None
    if not values:
        raise ParameterError(f"{name} must hold at least one number; got {text!r}")
    return values


def check_kinds(kinds: Sequence[str], name: str = "--kinds") -> tuple[str, ...]:
    """``kinds`` validated: each ``motors``, ``robot`` or one of :data:`KINDS`, once.

    Parameters
    ----------
    kinds : sequence of str
        The kinds.
    name : str
        The option, for messages.
    """
    allowed = ("motors", "robot", *KINDS)
    out = tuple(dict.fromkeys(kinds))
    for k in out:
        if k not in allowed:
            raise ParameterError(f"{name} entries must be among {', '.join(allowed)}; got {k!r}")
    if not out:
        raise ParameterError(f"{name} must name at least one parameter kind; got none")
    return out


def scenario_delta(sc: Scenario, kinds: Sequence[str]) -> float:
    """The scenario's own half-width of ``kinds`` (the largest relative one), where its
    gains sit on the frontier.

    Parameters
    ----------
    sc : Scenario
        The scenario.
    kinds : sequence of str
        As for :func:`frontier`.
    """
    expand = {"motors": ("torque_constant", "resistance", "inductance"), "robot": ROBOT_KINDS}
    out = 0.0
    for k in (m for kind in kinds for m in expand.get(kind, (kind,))):
        nominal = nominal_values(sc.plant, k)
        if sc.uncertainty.varies_alone(k) and nominal is not None:
            out = max(out, sc.uncertainty.relative_half_width(k, nominal))
    return out


def frontier(
    sc: Scenario,
    *,
    deltas: Sequence[float],
    kinds: Sequence[str] = ("motors",),
    radii: Sequence[float] | None = None,
    umax: float | None = None,
    generations: int = GENERATIONS,
    seed: int = 0,
    computed: SearchSettings | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> list[FrontierPoint]:
    """The frontier of a scenario (module docstring).

    Parameters
    ----------
    sc : Scenario
        The scenario (``controller.kind`` must be "proposition1"); the widths of
        ``kinds`` are replaced by each δ, the others kept.
    deltas : sequence of float
        Relative half-widths, each in [0, 1).
    kinds : sequence of str
        The kinds δ applies to: ``motors`` (K_a, R, L), ``robot`` (masses, com,
        inertias) or any of :data:`rled.model.uncertainty.KINDS`.
    radii : sequence of float, optional
        Radii r of (30) (default: ``design.radius``).
    umax : float, optional
        Voltage limit [V] (default: ``motors.voltage_limit``, else the peak |u| of the
        scenario's own run).
    generations : int
        Generations of each point's tune.
    seed : int
        Seed of every search.
    computed : SearchSettings, optional
        Where given, each point also gets the computed certificate's tune with this
        search (module docstring); its seed is ``seed``.
    progress : callable, optional
        ``progress(done, total)`` after each point.
    """
    if sc.kind != "proposition1":
        raise ParameterError(
            f"the frontier is for Proposition 1; the scenario has controller.kind = {sc.kind!r}"
        )
    positive_integer("--generations", generations)
    for d in deltas:
        if scalar("--uncertainty", d, sign="nonnegative") >= 1.0:
            raise ParameterError(f"--uncertainty entries must lie in [0, 1); got {d!r}")
    kinds = check_kinds(kinds)
    radii = tuple(scalar("--radius", r) for r in (radii or (sc.radius,)))
    limit = scenario_umax(sc, umax)
    points: list[FrontierPoint] = []
    total, done = len(radii) * len(deltas), 0
    by_box: dict[float, tuple[float, float]] = {}  # the computed certificate's, per δ
    for r in radii:
        for d in sorted(deltas):
            unc = sc.uncertainty.scaled(kinds, d)
            cap = max_epsilon(
                sc.plant, sc.controller, sc.initial_state, uncertainty=unc, umax=limit,
                radius=r, bound_norm=sc.bound_norm, seed=seed,
            )  # fmt: skip
            settings = TuneSettings(
                umax=limit, radius=r, seed=seed, generations=generations,
                solver=search_options(sc.solver), bound_norm=sc.bound_norm,
            )  # fmt: skip
            try:
                c: Proposition1 = tune(
                    sc.plant, sc.controller, sc.initial_state, duration=sc.duration,
                    uncertainty=unc, settings=settings,
                ).controller  # fmt: skip
            except RLEDError:  # the cap's own gains, if their run stays within umax
                c = cap.controller
            m = metrics(sc.simulate(c), c.q_desired)
            if m.peak_voltage.max() > limit:
                settling, eps, gains = math.inf, math.nan, {}
            else:
                settling = float(m.settling_time.max())
                eps = float(c.epsilon)
                gains = {k: np.atleast_1d(getattr(c, k)).tolist() for k in GAIN_NAMES}
            bound = measured = math.nan
            if computed is not None:  # one per box: it does not depend on the radius r
                if d not in by_box:
                    by_box[d] = _computed(replace(sc, uncertainty=unc), limit,
                                          replace(computed, seed=seed))  # fmt: skip
                bound, measured = by_box[d]
            points.append(
                FrontierPoint(
                    delta=d, kinds=kinds, radius=r, umax=limit, max_epsilon=cap.max_epsilon,
                    binding=cap.binding, settling=settling, epsilon=eps, gains=gains,
                    computed_bound=bound, computed_settling=measured,
                )
            )  # fmt: skip
            done += 1
            if progress is not None:
                progress(done, total)
    return points


def _computed(sc: Scenario, supply: float, settings: SearchSettings) -> tuple[float, float]:
    """(certified bound, measured worst settling) of the computed certificate's tune on
    the scenario's box; (inf, inf) where nothing certifies."""
    from rled.analysis.law_tuning.computed import budget_of, computed_tune

    try:
        found = computed_tune(sc, budget=budget_of(sc, supply), settings=settings)
    except RLEDError:
        return math.inf, math.inf
    return float(found.certificate.settling_bound), float(np.max(found.verdict.settling))


def largest_uncertainty(points: Sequence[FrontierPoint], target: float) -> dict[float, float]:
    """Per radius, the largest δ of the frontier whose certified settling is at most
    ``target`` [s] (NaN where no point meets it).

    Parameters
    ----------
    points : sequence of FrontierPoint
        The frontier.
    target : float
        Settling time to meet [s].
    """
    target = scalar("--target-settling", target)
    out: dict[float, float] = {}
    for p in points:
        best = out.get(p.radius, math.nan)
        if p.settling <= target and not p.delta <= best:
            out[p.radius] = p.delta
        else:
            out.setdefault(p.radius, best)
    return out
