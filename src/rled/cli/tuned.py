"""``rled compare --tune``: every law tuned to one budget, its table and its frontier."""

from __future__ import annotations

import argparse
import sys
from typing import Any

import numpy as np

from rled.analysis.law_tuning import (
    DEFAULT_SUPPLY,
    Budget,
    SearchSettings,
    Verdict,
    tune_all,
    verdict_dict,
)
from rled.control.protocol import Controller
from rled.io.scenario import Scenario


def supply_of(sc: Scenario, given: float | None) -> float:
    """The supply of the budget [V]: the lower of ``given`` and the scenario's
    ``motors.voltage_limit`` (its smallest joint's: the budget holds every joint to one
    supply, and a drive applies no more than its limit), either where only one is set,
    else :data:`rled.analysis.law_tuning.DEFAULT_SUPPLY`."""
    least = float(sc.plant.limits[1].min())
    if given is not None:
        return min(given, least)
    return least if np.isfinite(least) else DEFAULT_SUPPLY


def _cells(values: Any, fmt: str) -> str:
    return " ".join("-" if not np.isfinite(x) else format(x, fmt) for x in values)


def print_verdicts(verdicts: list[Verdict], budget: Budget, seed: int) -> None:
    """The table of one budget's verdicts."""
    print(
        f"\ntuned to one budget over {verdicts[0].plants} plants of the box (the nominal, its "
        f"corners, random ones; seed {seed}): peak |u| <= {budget.supply:g} V, peak |i| <= "
        f"{budget.current:g} A, |q - q_d| <= {budget.tolerance:g} rad at {budget.horizon:g} s"
    )
    print(
        f"{'controller':<25} {'certified':>9} {'meets':>6} {'worst settling [s]':>19} "
        f"{'peak |u| [V]':>13} {'peak |i| [A]':>13} {'final err [rad]':>18}"
    )
    for v in verdicts:
        why = f"  ({v.breaking}/{v.plants} break it; {v.note})" if not v.meets else ""
        print(
            f"{v.label:<25} {'yes' if v.certified else 'no':>9} {'yes' if v.meets else 'no':>6} "
            f"{_cells(v.settling, '.2f'):>19} {_cells(v.peak_voltage, '.0f'):>13} "
            f"{_cells(v.peak_current, '.1f'):>13} {_cells(v.final_error, '.1e'):>18}{why}"
        )


def tune_laws(
    sc: Scenario,
    kinds: list[str],
    args: argparse.Namespace,
    ratings: tuple[float, ...],
    figure_kinds: tuple[str, ...],
) -> tuple[dict[str, Any], dict[str, Controller], dict[str, Any]]:
    """Tune every law to the budget of each current rating and print the tables.

    Returns
    -------
    table : dict
        ``comparison.json``'s "tuned" entry.
    laws : dict
        The first rating's uncertified gains that meet the budget, per kind.
    files : dict
        ``law_frontier.*`` where several ratings were given.
    """
    from tqdm import tqdm

    from rled.io.frontier_plots import law_frontier_figure
    from rled.io.plots import figure_files

    supply = supply_of(sc, args.supply)
    settings = SearchSettings(seed=args.seed, generations=args.generations)
    table: dict[str, Any] = {"supply": supply, "tolerance": args.tolerance,
                             "horizon": sc.duration, "ratings": {}}  # fmt: skip
    found: dict[float, list[Verdict]] = {}
    for rating in ratings:
        budget = Budget(supply=supply, current=rating, tolerance=args.tolerance,
                        horizon=sc.duration)  # fmt: skip
        bar = tqdm(total=1, desc=f"tune to {rating:g} A", unit="gen", file=sys.stderr,
                   disable=None)  # fmt: skip

        def progress(done: int, total: int, bar: Any = bar) -> None:
            bar.total, bar.n = total, done
            bar.refresh()

        try:
            found[rating] = tune_all(sc, kinds, budget, settings, progress=progress)
        finally:
            bar.close()
        print_verdicts(found[rating], budget, args.seed)
        table["ratings"][f"{rating:g}"] = {v.label: verdict_dict(v) for v in found[rating]}
    laws = {v.kind: v.controller for v in found[ratings[0]]
            if v.meets and not v.certified and v.controller is not None}  # fmt: skip
    files: dict[str, Any] = {}
    if len(ratings) > 1:
        fig = law_frontier_figure(found, title=sc.title, supply=supply)
        files = figure_files(fig, "law_frontier", figure_kinds)
    return table, laws, files
