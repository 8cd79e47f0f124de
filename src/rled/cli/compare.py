"""``rled compare [SCENARIO]``: Proposition 1 and the baselines on the same plant."""

from __future__ import annotations

import argparse
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from rled.analysis.compare import (
    LawRun,
    compare,
    compare_move,
    comparison_dict,
    current_rate,
    legend_labels,
    move_path,
    parse_kinds,
)
from rled.analysis.law_tuning import DEFAULT_CURRENT, DEFAULT_SUPPLY
from rled.cli.common import (
    MAX_PLANTS,
    MAX_WORKERS,
    SEED,
    add_format,
    add_scenario,
    add_solver,
    load,
    number,
    output_folder,
    path,
    whole,
)
from rled.cli.tuned import tune_laws
from rled.control.protocol import Controller
from rled.control.registry import KINDS, law_class
from rled.core.errors import RLEDError
from rled.core.validation import FloatArray, scalar
from rled.io.files import claim, json_file, write_set
from rled.io.montecarlo import robustness
from rled.io.scenario import Scenario


def add(sub: Any) -> None:
    """Register the command's parser."""
    cmp = sub.add_parser(
        "compare", help="run Proposition 1 and the baselines on the same plant from the same state"
    )
    add_scenario(cmp)
    add_solver(cmp)
    add_format(cmp)
    cmp.add_argument(
        "--controllers",
        default=",".join(KINDS),
        help=f"comma-separated kinds (default: {','.join(KINDS)})",
    )
    cmp.add_argument(
        "--out",
        type=path,
        default=None,
        help="output folder (default: rled-out/<scenario>/compare/)",
    )
    cmp.add_argument(
        "--samples", type=whole(0, MAX_PLANTS), default=0,
        help="also run each law on this many plants drawn in the scenario's uncertainty "
        "box (a Monte Carlo per law, in OUT/robustness/<kind>/; default 0: none)",
    )  # fmt: skip
    cmp.add_argument("--seed", type=SEED, default=0,
                     help="seed of those draws and of --tune's search (default 0)")  # fmt: skip
    cmp.add_argument(
        "--tune", action="store_true",
        help="first tune every law to one budget over the box (rled.analysis.law_tuning: "
        "the worst settling time, subject to peak |u| <= --supply, peak |i| <= "
        "--current-rating and the final error <= --tolerance on every plant), print the "
        "verdicts and write them under 'tuned' in comparison.json, then compare the tuned "
        "laws that meet it",
    )  # fmt: skip
    cmp.add_argument(
        "--supply", type=number(), default=None,
        help="the drive's supply for --tune [V], never above motors.voltage_limit (default: "
        "motors.voltage_limit, else "
        f"{DEFAULT_SUPPLY:g} V, see rled.analysis.law_tuning.DEFAULT_SUPPLY)",
    )  # fmt: skip
    cmp.add_argument(
        "--current-rating", type=str, default=None,
        help="the drive's current rating for --tune [A]; several, comma-separated, give "
        "the per-law frontier of settling time against it (comparison.json, "
        "law_frontier.png), and the comparison runs the first one's gains "
        f"(default {DEFAULT_CURRENT:g}, see rled.analysis.law_tuning.DEFAULT_CURRENT)",
    )  # fmt: skip
    cmp.add_argument("--tolerance", type=number(), default=None,
                     help="largest final |q - q_d| for --tune [rad] (default 1e-3)")  # fmt: skip
    cmp.add_argument("--generations", type=whole(1, 10_000), default=None,
                     help="--tune's generations of differential evolution per round "
                     "(default 25)")  # fmt: skip
    cmp.add_argument(
        "--current-sample-time", type=number(), default=None,
        help="the current loop's period of the laws that read i [s], a whole divisor of "
        "controller.sample_time: the cascade then runs multirate (i* every "
        "controller.sample_time, its PI every this), Tarn's law and backstepping whole at "
        "this rate (default: every law at controller.sample_time)",
    )  # fmt: skip
    cmp.add_argument(
        "--move", type=number(), default=None, metavar="T",
        help="also run every law on a smooth point-to-point move: its set point from the "
        "initial position to q_d along the minimum-jerk path of T seconds (rled.control."
        "reference), in continuous time on the reference path; a second table, and "
        "'move' in comparison.json (default: the step only)",
    )  # fmt: skip
    cmp.add_argument("--workers", type=whole(1, MAX_WORKERS), default=1,
                     help="worker processes of those runs (default 1)")  # fmt: skip


#: The defaults of the flags that set ``--tune``'s budget (each refused without it).
TUNE_DEFAULTS: dict[str, Any] = {
    "supply": None,
    "current_rating": f"{DEFAULT_CURRENT:g}",
    "tolerance": 1e-3,
    "generations": 25,
}


def command(args: argparse.Namespace) -> int:
    """Run every law, print the table, write comparison.json and comparison.png."""
    from rled.analysis.frontier import grid
    from rled.io.plots import START, comparison_figure, figure_files, formats

    kinds = parse_kinds(args.controllers)
    figure_kinds = formats(args.format)
    for key, default in TUNE_DEFAULTS.items():  # the budget's flags, honoured or refused
        if getattr(args, key) is None:
            setattr(args, key, default)
        elif not args.tune:
            raise RLEDError(f"--{key.replace('_', '-')} sets --tune's budget; add --tune")
    ratings = grid(args.current_rating, "--current-rating")
    for rating in ratings:
        scalar("--current-rating", rating)
    sc = load(args)
    if args.current_sample_time is not None:
        current_rate(sc, args.current_sample_time)
    if args.move is not None:
        move_path(sc, args.move)  # a sampled loop or a bad T refused before the folder
    out = output_folder(args.out, Path("rled-out") / sc.name / "compare")
    claim(out, "compare")
    if not args.samples and (out / "robustness").exists():  # decided before any work
        raise RLEDError(
            f"--out {out} holds robustness/ of an earlier rled compare --samples, which this "
            "run would leave beside its own files; choose another --out, or remove it"
        )
    print(sc.title)
    extra: dict[str, Any] = {}
    laws = None
    tuned: Any = None
    if args.tune:
        tuned, laws, extra = tune_laws(sc, kinds, args, ratings, figure_kinds)
    loop = ("continuous time" if sc.sample_time is None
            else f"the sampled loop at T = {sc.sample_time * 1e3:g} ms (Proposition 1 Tustin, the "
            "others emulated), through the scenario's sensors")  # fmt: skip
    if args.current_sample_time is not None:
        loop += (f", the current loops at {args.current_sample_time * 1e3:g} ms (the cascade "
                 "multirate, Tarn and backstepping whole)")  # fmt: skip
    print(
        f"\nevery law in {loop}, on the scenario's plant and its limits, from its initial "
        "state; torque-level baselines through the static motor model u = R Km^-1 tau + "
        "Kb dq, the cascade through its PI current loop; "
        + (
            "the gains tuned above where they meet the budget (uncertified), else the stated "
            "procedure's"
            if args.tune
            else "gains by the stated procedure"
        )
    )
    runs = compare(sc, kinds, laws, current_sample_time=args.current_sample_time, start=START)
    _table(runs)
    moved = None
    if args.move is not None:
        print(
            f"\nthe smooth move: every law's set point from the initial position to q_d "
            f"along the minimum-jerk path of {args.move:g} s (Flash & Hogan 1985; no "
            "feed-forward), in continuous time on the reference path; settling from t = 0"
        )
        moved = compare_move(sc, kinds, laws, duration=args.move)
        _table(moved)
    print(f"\n{'controller':<13} {'measures':<10} needs to know")
    for r in runs:
        sensors, model = law_class(r.kind).needs
        print(f"{r.kind:<13} {sensors:<10} {model}")
    result = comparison_dict(runs)
    if tuned is not None:
        result["tuned"] = tuned
    if moved is not None:
        result["move"] = {
            "duration": args.move,
            "path": "minimum jerk (Flash & Hogan 1985)",
            "solver": "reference",
            "laws": comparison_dict(moved),
        }
    if args.samples:
        result["robustness"] = _robustness(sc, kinds, args, out / "robustness", laws)
    drawn = {r.kind: r.trajectory for r in runs if r.trajectory is not None}
    fig = comparison_figure(
        drawn, sc.controller.q_desired, title=sc.title, labels=legend_labels(runs),
        failed=[r.kind for r in runs if r.error is not None],
        starts={r.kind: r.start for r in runs if r.start is not None},
    )  # fmt: skip
    files = {
        "comparison.json": json_file(result),
        **figure_files(fig, "comparison", figure_kinds),
        **extra,
    }
    settings: dict[str, Any] = {
        "scenario": sc.name,
        "controllers": kinds,
        "seed": args.seed,
        "current_sample_time": args.current_sample_time,
        "move": args.move,
    }
    if args.tune:
        settings["tune"] = {
            "supply": args.supply,
            "current_rating": list(ratings),
            "tolerance": args.tolerance,
            "generations": args.generations,
        }
    folder = out / "robustness"
    kept = [str(p.relative_to(out)) for p in sorted(folder.rglob("*")) if p.is_file()]
    paths = write_set(out, files, settings, command="compare", kept=kept)
    print(f"wrote {', '.join(map(str, paths))}")
    return 0


def _table(runs: Sequence[LawRun]) -> None:
    """Print the runs' metrics, one law a row (its error where it failed)."""
    print(
        f"{'controller':<13} {'2% settling [s]':>17} {'overshoot [%]':>15} "
        f"{'final |err| [rad]':>20} {'peak |u| [V]':>15} {'peak |i| [A]':>14} "
        f"{'energy [J]':>15} {'chatter (u ripple V / i ripple A)':>34}"
    )

    def cells(v: FloatArray, fmt: str) -> str:
        return " ".join("inf" if not np.isfinite(x) else format(x, fmt) for x in v)

    for r in runs:
        m, ch = r.metrics, r.chatter
        if m is None or ch is None:
            print(f"{r.kind:<13} {r.error}")
            continue
        ripple = f"{cells(ch.ripple_voltage, '.2g')} / {cells(ch.ripple_current, '.2g')}"
        print(
            f"{r.kind:<13} {cells(m.settling_time, '.2f'):>17} {cells(m.overshoot, '.1f'):>15} "
            f"{cells(m.final_error, '.1e'):>20} {cells(m.peak_voltage, '.1f'):>15} "
            f"{cells(m.peak_current, '.1f'):>14} {cells(m.electrical_energy, '.1f'):>15} "
            f"{('CHATTERS' if ch.any else 'none') + ' (' + ripple + ')':>34}"
        )


def _robustness(
    sc: Scenario, kinds: list[str], args: argparse.Namespace, folder: Path,
    laws: Mapping[str, Controller] | None,
) -> Any:  # fmt: skip
    """Run the Monte Carlo of every law (the tuned ones where ``laws`` has them), print
    its table, return its JSON."""
    import sys

    from tqdm import tqdm

    bar = tqdm(total=args.samples * len(kinds), desc="robustness", unit="run",
               file=sys.stderr, disable=None)  # fmt: skip
    seen: dict[str, int] = {}

    def progress(kind: str, done: int, total: int) -> None:
        bar.update(done - seen.get(kind, 0))
        seen[kind] = done

    try:
        runs = robustness(sc, kinds, samples=args.samples, seed=args.seed, out=folder,
                          workers=args.workers, progress=progress, laws=laws)  # fmt: skip
    finally:
        bar.close()
    gains = ("the tuned gains where they met the budget, else the procedure's" if laws
             else "the procedure's gains")  # fmt: skip
    print(f"\nover {args.samples} plants of the box ({sc.uncertainty.describe()}), seed "
          f"{args.seed}, {gains}; settling percentiles over the runs that converged:")  # fmt: skip
    print(f"{'controller':<13} {'converged':>10} {'settling p50 [s]':>18} {'p95 [s]':>15} "
          f"{'peak |u| p95 [V]':>18}")  # fmt: skip
    out: dict[str, Any] = {}
    for kind, run in runs.items():
        summary = run.summary
        settle = summary["settling_time"]
        volts = summary["peak_voltage"]
        assert isinstance(settle, dict) and isinstance(volts, dict)

        def cells(table: dict[str, Any], key: str, fmt: str) -> str:
            return " ".join("-" if v is None else format(v[key], fmt) for v in table.values())

        print(f"{kind:<13} {f'{run.converged}/{run.samples}':>10} "
              f"{cells(settle, 'p50', '.2f'):>18} {cells(settle, 'p95', '.2f'):>15} "
              f"{cells(volts, 'p95', '.0f'):>18}")  # fmt: skip
        out[kind] = {"converged": run.converged, "samples": run.samples, **summary}
    return out
