"""The budget every law is tuned to, the plants of the box it must hold on, and the
verdict of a law's gains on them (:mod:`rled.analysis.law_tuning`)."""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from rled.analysis.montecarlo.sampling import draw, sample_plant, uncertain_parameters
from rled.control.protocol import Controller
from rled.core.errors import ParameterError
from rled.core.validation import FloatArray, scalar
from rled.model.plant import Plant
from rled.sim.api import summarise_many
from rled.sim.options import SolverOptions
from rled.sim.trajectory import Summaries

if TYPE_CHECKING:
    from rled.sim.scenario import Scenario

#: Default supply of ``rled compare --tune`` [V] where the scenario sets no
#: ``motors.voltage_limit``: the paper's own Section 4 run asks 157 V at its peak (its
#: Fig. 1; ``rled run`` reproduces it), so the drive it simulates supplies at least that.
#: The motors' catalog page (Baldor BR1202, p. G-11, the paper's [12]) could not be
#: consulted for their rated voltage; this is a stated assumption, not a rating.
DEFAULT_SUPPLY = 160.0

#: Default current rating of ``rled compare --tune`` [A]: a stated assumption, not the
#: catalog's rating (not available here, see :data:`DEFAULT_SUPPLY`): about six times
#: the 3.4 A that joint 1 draws to hold the arm at the paper's q_d
#: (g₁(q_d)/K_m1 = 28.9 N m / 8.6 N m/A), the margin a servo drive's peak rating
#: usually gives over the holding current.
DEFAULT_CURRENT = 20.0

#: The verification's runs, and their output samples over the horizon.
VERIFY = SolverOptions(rtol=1e-8, atol=1e-10, divergence_limit=1e4, max_evaluations=400_000)
VERIFY_SAMPLES = 20_000


#: Corners of the box the verification runs at most (all of them up to this many).
MAX_CORNERS = 64


@dataclass(frozen=True, kw_only=True)
class Budget:
    """What every law must meet on every plant of the box (module docstring).

    Parameters
    ----------
    supply : float
        Peak |u| allowed [V] (the drive's supply).
    current : float
        Peak |i| allowed [A] (the drive's current rating).
    tolerance : float
        Largest final |q_j − q_dj| [rad] at the end of the horizon.
    band : float
        Relative settling band (0.02: the 2 % settling time).
    horizon : float
        H, the length of every run [s].
    """

    supply: float
    current: float
    horizon: float
    tolerance: float = 1e-3
    band: float = 0.02

    def __post_init__(self) -> None:
        for key, flag in (("supply", "--supply"), ("current", "--current-rating"),
                          ("tolerance", "--tolerance"), ("horizon", "--horizon")):  # fmt: skip
            object.__setattr__(self, key, scalar(flag, getattr(self, key)))
        if not 0.0 < scalar("band", self.band) < 1.0:
            raise ParameterError(f"band must be in (0, 1); got {self.band!r}")

    def excess(self, found: Summaries) -> FloatArray:
        """Each run's largest relative excess over the budget (0 where it meets it; inf
        where the run failed), shape (S,)."""
        over = np.stack([
            found.peak_voltage.max(axis=1) / self.supply,
            found.peak_current.max(axis=1) / self.current,
            found.rows[:, 0, :].max(axis=1) / self.tolerance,
        ]).max(axis=0) - 1.0  # fmt: skip
        failed = np.array([e is not None for e in found.errors]) | ~np.isfinite(over)
        return np.where(failed, np.inf, np.maximum(over, 0.0))


@dataclass(frozen=True, kw_only=True)
class Verdict:
    """A law's tuned gains, as the verification found them.

    Parameters
    ----------
    kind : str
        The law.
    label : str
        Its row ("proposition1 (certified)" for the certified tuning).
    controller : Controller or None
        The gains (``None`` where no search could run).
    gains : dict
        The searched gains.
    certified : bool
        Whether the gains carry a certificate over the box: the paper's (Remark 2), or
        the computed one where the label says so.
    meets : bool
        Whether every verification plant met the budget.
    settling, peak_voltage, peak_current, final_error : ndarray, shape (n,)
        Per joint, the worst over the verification plants [s, V, A, rad].
    plants : int
        Verification plants.
    breaking : int
        Of them, those that break the budget (a failed run included).
    note : str
        What broke the budget on the worst plant, or why nothing was tuned.
    """

    kind: str
    label: str
    controller: Controller | None
    gains: dict[str, Any]
    certified: bool
    meets: bool
    settling: FloatArray
    peak_voltage: FloatArray
    peak_current: FloatArray
    final_error: FloatArray
    plants: int
    breaking: int
    note: str


def box_plants(sc: Scenario, *, corners: int | None, random_plants: int, seed: int) -> list[Plant]:
    """The nominal plant, corners of the box and seeded random plants of it, each
    without its limits (:func:`unlimited`); the nominal plant alone where the scenario
    has no box.

    Parameters
    ----------
    sc : Scenario
        The scenario and its ``[uncertainty]``.
    corners : int or None
        Corners wanted: ``None`` for all of them (:data:`MAX_CORNERS` seeded ones where
        there are more), else this many seeded ones.
    random_plants : int
        Seeded plants drawn uniformly in the box.
    seed : int
        Seed of the choice of corners and of the draws.
    """
    nominal = unlimited(sc.plant)
    if sc.uncertainty.exact:
        return [nominal]
    params = uncertain_parameters(sc)
    rng = np.random.default_rng(seed)
    count = 2 ** len(params)
    wanted = min(count, MAX_CORNERS) if corners is None else min(count, corners)
    if wanted == count:
        picks: Sequence[Sequence[int]] = list(itertools.product((0, 1), repeat=len(params)))
    else:
        picks = rng.integers(0, 2, size=(wanted, len(params))).tolist()
    ends = np.array([[p.lo, p.hi] for p in params])
    rows = [ends[np.arange(len(params)), np.asarray(pick)] for pick in picks]
    rows += list(draw(params, random_plants, seed=seed + 1)) if random_plants else []
    return [nominal] + [sample_plant(nominal, params, r) for r in rows]


def unlimited(plant: Plant) -> Plant:
    """``plant`` without its supply and current limits: the budget judges the commanded
    voltage and the current, which a limiter would hide (module docstring of
    :mod:`rled.analysis.law_tuning`).

    Parameters
    ----------
    plant : Plant
        A plant.
    """
    return replace(plant, voltage_limit=None, current_limit=None)


def runs(sc: Scenario, plants: Sequence[Plant], laws: Sequence[Controller], budget: Budget,
         solver: SolverOptions, *, samples: int) -> Summaries:  # fmt: skip
    """Every law on every plant (law-major: S·P runs), summarised over the horizon on
    ``samples`` output intervals."""
    return summarise_many(
        [p for _ in laws for p in plants], [c for c in laws for _ in plants], sc.initial_state,
        q_desired=sc.controller.q_desired, band=budget.band, duration=budget.horizon,
        output_interval=budget.horizon / samples, solver=solver,
    )  # fmt: skip


def worst_plant(excess: FloatArray) -> int:
    """The plant that breaks the budget worst (a failed run first), from
    :meth:`Budget.excess`."""
    return int(np.argmax(np.where(np.isfinite(excess), excess, 1e300)))


def verdict(sc: Scenario, kind: str, label: str, c: Controller, gains: dict[str, Any],
            budget: Budget, plants: Sequence[Plant], *, certified: bool) -> Verdict:  # fmt: skip
    """``c`` run on every verification plant at :data:`VERIFY` and judged."""
    found = runs(sc, plants, [c], budget, VERIFY, samples=VERIFY_SAMPLES)
    excess = budget.excess(found)
    ok = np.array([e is None for e in found.errors])
    worst = worst_plant(excess)
    note = ""
    if excess[worst] > 0:
        error = found.errors[worst]
        note = f"plant {worst}: " + (
            str(error) if error is not None else _broken(found, worst, budget)
        )
    rows = found.rows[ok]

    def worst_of(values: FloatArray) -> FloatArray:
        return values.max(axis=0) if values.size else np.full(len(sc.controller.q_desired), np.nan)

    return Verdict(
        kind=kind, label=label, controller=c, gains=gains, certified=certified,
        meets=bool(np.all(excess == 0.0)), settling=worst_of(rows[:, 1, :]),
        peak_voltage=worst_of(found.peak_voltage[ok]),
        peak_current=worst_of(found.peak_current[ok]), final_error=worst_of(rows[:, 0, :]),
        plants=len(plants), breaking=int(np.count_nonzero(excess > 0)), note=note,
    )  # fmt: skip


def _broken(found: Summaries, s: int, budget: Budget) -> str:
    """Which part of the budget run ``s`` breaks, with its value."""
    u, i, e = found.peak_voltage[s].max(), found.peak_current[s].max(), found.rows[s, 0].max()
    parts = [f"peak |u| {u:.1f} V > {budget.supply:g} V" if u > budget.supply else "",
             f"peak |i| {i:.1f} A > {budget.current:g} A" if i > budget.current else "",
             f"final |q - q_d| {e:.1e} rad > {budget.tolerance:g} rad"
             if e > budget.tolerance else ""]  # fmt: skip
    return "; ".join(p for p in parts if p)


def verdict_dict(v: Verdict) -> dict[str, Any]:
    """A verdict for ``comparison.json``'s "tuned" entry (``null`` for a value that does not exist).

    Parameters
    ----------
    v : Verdict
        From :func:`tune_law` or :func:`certified_proposition1`.
    """

    def listed(values: FloatArray) -> list[float | None]:
        return [float(x) if np.isfinite(x) else None for x in values]

    return {
        "kind": v.kind, "certified": v.certified, "meets_budget": v.meets, "gains": v.gains,
        "worst_settling_time": listed(v.settling), "worst_peak_voltage": listed(v.peak_voltage),
        "worst_peak_current": listed(v.peak_current), "worst_final_error": listed(v.final_error),
        "plants": v.plants, "plants_breaking_budget": v.breaking, "note": v.note,
    }  # fmt: skip
