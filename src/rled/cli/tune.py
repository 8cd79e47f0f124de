"""``rled tune [SCENARIO]``: search certified gains that settle fastest within umax."""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

from rled.analysis.tune import tune_scenario
from rled.cli.check import print_report
from rled.cli.common import (
    MAX_GENERATIONS,
    SEED,
    add_scenario,
    add_solver,
    load,
    number,
    output_folder,
    path,
    whole,
)
from rled.control.proposition1 import GAIN_NAMES
from rled.core.errors import ParameterError, RLEDError, RLEDWarning
from rled.io.files import atomic_write
from rled.io.scenario import Scenario, scenario_toml


def add(sub: Any) -> None:
    """Register the command's parser."""
    tun = sub.add_parser(
        "tune",
        help="search gains certified over the uncertainty box that "
        "settle fastest within a voltage limit",
    )
    add_scenario(tun)
    add_solver(tun)
    tun.add_argument(
        "--radius",
        type=number(),
        default=None,
        help="radius r of condition (30) (default: the scenario's design.radius)",
    )
    tun.add_argument(
        "--umax",
        type=number(),
        default=None,
        help="largest peak |u| [V] (default: the peak of the scenario's own gains; with "
        "--certificate computed, the scenario's motors.voltage_limit, else 160 V; never above "
        "motors.voltage_limit)",
    )
    tun.add_argument(
        "--hold-box", action="store_true",
        help="keep peak |u| <= umax on every corner of the uncertainty box too, not on the "
        "nominal plant only",
    )  # fmt: skip
    tun.add_argument(
        "--certificate", choices=("paper", "computed"), default="paper",
        help="paper: gains that meet Proposition 1's conditions over the box (default); "
        "computed: a search without the conditions, its winner certified by the computed "
        "certificate from the scenario's initial state, shrunk toward the scenario's own "
        "gains until it certifies (about a minute per certificate on a +-10%% box)",
    )  # fmt: skip
    tun.add_argument("--seed", type=SEED, default=0, help="random seed (default 0)")
    tun.add_argument(
        "--generations",
        type=whole(1, MAX_GENERATIONS),
        default=None,
        help="differential-evolution generations of the search (default 300 on the paper's "
        "certificate's proxy, 25 per round of the computed certificate's simulated search)",
    )
    tun.add_argument(
        "--out",
        type=path,
        default=None,
        help="where to write the tuned scenario (default: rled-out/<scenario>/tuned.toml)",
    )


def _check_writable(out: Path) -> None:
    """Refuse an --out that the tuned scenario could not be written to."""
    if out.is_dir():
        raise RLEDError(f"--out {out} is a folder; give the path of the .toml file to write")
    folder = output_folder(out.parent, out.parent)
    if not os.access(folder, os.W_OK):
        raise RLEDError(f"--out {out}: cannot write into {folder} (permission denied)")


def command(args: argparse.Namespace) -> int:
    """Search, write the tuned scenario, print the check and the comparison."""
    sc = load(args, check=_computed_check if args.certificate == "computed" else None)
    if sc.sample_time is not None:
        warnings.warn(
            "rled tune designs and simulates the continuous-time regulator; the "
            "scenario's controller.sample_time is kept in the written file but not "
            "used by the search",
            RLEDWarning,
            stacklevel=1,
        )
    out = args.out if args.out is not None else Path("rled-out") / sc.name / "tuned.toml"
    _check_writable(out)  # before the search, not after it
    if args.certificate == "computed":
        return computed_command(sc, args, out)
    progress, bars = _bars()
    start = time.perf_counter()
    try:
        found = tune_scenario(
            sc, umax=args.umax, radius=args.radius, seed=args.seed,
            generations=300 if args.generations is None else args.generations,
            hold_box=args.hold_box, progress=progress,
        )  # fmt: skip
    finally:
        for bar in bars.values():
            bar.close()
    elapsed = time.perf_counter() - start
    res, c = found.result, found.result.controller
    title = (
        f"{sc.title} [gains from rled tune, seed {found.settings.seed}, "
        f"umax {found.settings.umax:g} V]"
    )
    text = scenario_toml(sc, controller=c, title=title)
    atomic_write(out, lambda f: f.write(text))
    print(title)
    print_report(found.report, sc.uncertainty)
    print(
        f"\nsearch: {elapsed:.1f} s, {res.candidates_checked} candidate gain sets checked, "
        f"{res.simulations} simulated; slowest linearised decay rate {res.decay_rate:.4g} 1/s"
    )
    if found.settings.hold_on:
        print(f"umax {found.settings.umax:g} V held on the nominal plant and "
              f"{len(found.settings.hold_on)} corners of the box")  # fmt: skip
    fmt = "  ".join
    print(f"{'':<10} {'2% settling [s]':>24} {'peak |u| [V]':>24}")
    for name, mm in (("original", found.original), ("tuned", found.tuned)):
        print(
            f"{name:<10} {fmt(f'{v:.2f}' for v in mm.settling_time):>24} "
            f"{fmt(f'{v:.1f}' for v in mm.peak_voltage):>24}"
        )
    print(
        settling_comparison(
            float(found.original.settling_time.max()), float(found.tuned.settling_time.max())
        )
    )
    for key in GAIN_NAMES:
        print(f"  {key:<6} {[round(float(v), 4) for v in getattr(c, key)]}")
    print(f"  epsilon {c.epsilon:.6g}")
    print(f"wrote {out}")
    return 0 if found.report.all_hold else 1


def _bars() -> tuple[Callable[[str, int, int], None], dict[str, Any]]:
    """A progress callback drawing one bar per stage on stderr, and the bars (to close)."""
    from tqdm import tqdm

    bars: dict[str, Any] = {}

    def progress(stage: str, done: int, total: int) -> None:
        if stage not in bars:
            bars[stage] = tqdm(
                total=total, desc=f"{stage:<8}", unit="step", leave=True, file=sys.stderr,
                disable=None,
            )  # fmt: skip
        bars[stage].total = total
        bars[stage].update(done - bars[stage].n)

    return progress, bars


def _computed_check(sc: Scenario, args: argparse.Namespace) -> None:
    """Refuse, before any compile or search, what --certificate computed cannot certify
    (the scenario, or a supply below what holding q_d needs)."""
    from rled.analysis.certify.computed import validate_scenario
    from rled.cli.tuned import supply_of

    validate_scenario(sc, umax=supply_of(sc, args.umax))


def computed_command(sc: Scenario, args: argparse.Namespace, out: Path) -> int:
    """``--certificate computed`` (:mod:`rled.analysis.law_tuning.computed`): search,
    certify, shrink; write the tuned scenario; exit 0 when the gains found meet the
    budget on every verification plant, 1 otherwise."""
    from rled.analysis.law_tuning import SearchSettings
    from rled.analysis.law_tuning.computed import budget_of, computed_tune
    from rled.cli.check import print_certificate
    from rled.cli.tuned import print_verdicts, supply_of

    for key, flag in (("radius", "--radius"), ("hold_box", "--hold-box")):
        if getattr(args, key):
            raise ParameterError(
                f"{flag} is the paper's certificate's; the computed certificate's set holds "
                "the scenario's initial state and its voltage bound covers every plant of the "
                f"box: drop {flag}"
            )
    if args.solver is not None:
        raise ParameterError(
            "--solver sets the paper's certificate's search; the computed certificate's "
            "search and verdicts run on the paths rled compare --tune uses: drop --solver"
        )
    supply = supply_of(sc, args.umax)
    budget = budget_of(sc, supply)
    extra = {} if args.generations is None else {"generations": args.generations}
    settings = SearchSettings(seed=args.seed, **extra)
    progress, bars = _bars()
    start = time.perf_counter()
    try:
        found = computed_tune(sc, budget=budget, settings=settings, progress=progress)
    finally:
        for bar in bars.values():
            bar.close()
    elapsed = time.perf_counter() - start
    c = found.controller
    title = f"{sc.title} [gains from rled tune --certificate computed, seed {args.seed}, " \
            f"umax {supply:g} V]"  # fmt: skip
    text = scenario_toml(sc, controller=c, title=title)
    atomic_write(out, lambda f: f.write(text))
    print(title)
    print(f"uncertainty: {sc.uncertainty.describe()}")
    print_certificate(found.certificate)
    print(f"\nsearch and certificates: {elapsed:.1f} s, {found.certifications} certificates "
          f"computed; the gains are s = {found.blend:.4g} of the way from the scenario's own "
          "(s = 0) to the fast search's (s = 1)")  # fmt: skip
    print_verdicts([found.fast, found.verdict], budget, args.seed)
    for key in GAIN_NAMES:
        print(f"  {key:<6} {[round(float(v), 4) for v in getattr(c, key)]}")
    print(f"  epsilon {c.epsilon:.6g}")
    print(f"wrote {out}")
    return 0 if found.verdict.meets else 1


def settling_comparison(original: float, tuned: float) -> str:
    """One line comparing the slowest joints' 2 % settling times (inf: not settled).

    Parameters
    ----------
    original, tuned : float
        Settling times [s] of the original and tuned gains.
    """
    if not math.isfinite(tuned):
        return (
            "tuned gains do not settle within the run's duration (slowest joint); "
            "lengthen simulation.duration"
        )
    if not math.isfinite(original):
        return "the original gains do not settle within the run; the tuned ones do"
    if tuned <= original:
        how = f"{original / tuned:.2f}x faster"
    else:
        how = f"{tuned / original:.2f}x slower"
    return f"tuned gains settle {how} than the original (slowest joint)"
