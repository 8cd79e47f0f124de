"""``rled frontier [SCENARIO]``: the certified design frontier against uncertainty."""

from __future__ import annotations

import argparse
import csv
import sys
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from rled.analysis.cap_sensitivity import cap_sensitivity, varied_kinds
from rled.analysis.certify.check import check
from rled.analysis.frontier import (
    check_kinds,
    frontier,
    grid,
    largest_uncertainty,
    scenario_delta,
)
from rled.analysis.law_tuning.search import SearchSettings
from rled.analysis.metrics import metrics
from rled.cli.common import SEED, add_format, add_scenario, load, number, output_folder, path
from rled.core.errors import ParameterError
from rled.core.validation import comma_list
from rled.io.files import claim, json_file, write_set
from rled.io.frontier_plots import frontier_figure
from rled.io.plots import figure_files, formats

#: The default grid of motor half-widths.
DELTAS = "0,0.01,0.025,0.05,0.075,0.1"


def add(sub: Any) -> None:
    """Register the command's parser."""
    fr = sub.add_parser(
        "frontier",
        help="largest certifiable epsilon and certified settling time against the uncertainty box",
    )
    add_scenario(fr)
    fr.add_argument("--uncertainty", default=DELTAS,
                    help=f"half-widths, comma-separated (default {DELTAS})")  # fmt: skip
    fr.add_argument("--kinds", default="motors",
                    help="parameter kinds the half-widths apply to, comma-separated: motors "
                    "(K_a, R, L), robot, or torque_constant, resistance, inductance, "
                    "back_emf_constant, rotor_inertia, masses, com, inertias (default "
                    "motors; the others keep the scenario's widths)")  # fmt: skip
    fr.add_argument("--radius", default=None,
                    help="radii r of (30), comma-separated (default: design.radius)")  # fmt: skip
    fr.add_argument("--umax", type=number(), default=None,
                    help="voltage limit [V] (default: motors.voltage_limit, else the peak "
                    "|u| of the scenario's own gains)")  # fmt: skip
    fr.add_argument("--target-settling", type=number(), default=None,
                    help="also report the largest half-width whose certified settling "
                    "meets this [s], and the epsilon cap's sensitivity to each kind's "
                    "width in the scenario's box")  # fmt: skip
    fr.add_argument(
        "--certificate", choices=("paper", "both"), default="paper",
        help="paper: the paper's certificate (default); both: also, at each half-width, rled "
        "tune --certificate computed (the computed certificate from the scenario's initial "
        "state): its certified settling bound and its gains' simulated worst settling "
        "(minutes per point)",
    )  # fmt: skip
    fr.add_argument("--seed", type=SEED, default=0, help="seed of every search (default 0)")
    fr.add_argument("--out", type=path, default=None,
                    help="output folder (default rled-out/<scenario>/frontier)")  # fmt: skip
    add_format(fr)


def command(args: argparse.Namespace) -> int:
    """Compute the frontier, write frontier.csv, frontier.json and the figure, print it."""
    from tqdm import tqdm

    sc = load(args)
    deltas = grid(args.uncertainty, "--uncertainty")
    chosen = check_kinds(comma_list("--kinds", args.kinds))
    if "back_emf_constant" in chosen and "back_emf_constant" not in sc.document.get("motors", {}):
        raise ParameterError(  # the rule the scenario loader applies to [uncertainty]
            "--kinds back_emf_constant applies when motors.back_emf_constant is given; "
            "without it K_e follows K_a (torque_constant)"
        )
    radii = None if args.radius is None else grid(args.radius, "--radius")
    kinds = formats(args.format)
    folder = output_folder(args.out, Path("rled-out") / sc.name / "frontier")
    claim(folder, "frontier")
    steps = len(deltas) * len(radii or (1,))
    if args.target_settling is not None:
        steps += 1 + 2 * len(varied_kinds(sc.uncertainty))
    bar = tqdm(total=steps, desc="frontier", unit="search", file=sys.stderr,
               disable=None)  # fmt: skip

    def progress(done: int, total: int) -> None:
        bar.update(1)

    sensitivity = None
    try:
        points = frontier(
            sc, deltas=deltas, kinds=chosen, radii=radii, umax=args.umax, seed=args.seed,
            computed=SearchSettings() if args.certificate == "both" else None,
            progress=progress,
        )  # fmt: skip
        if args.target_settling is not None and varied_kinds(sc.uncertainty):
            sensitivity = cap_sensitivity(sc, umax=args.umax, seed=args.seed, progress=progress)
    finally:
        bar.close()
    rows = [p.row() for p in points]
    columns = list(dict.fromkeys(k for r in rows for k in r))

    def dump_csv(f: Any) -> None:
        w = csv.DictWriter(f, fieldnames=columns, lineterminator="\n")
        w.writeheader()
        w.writerows(rows)

    result: dict[str, Any] = {"scenario": sc.name, "points": rows}
    if args.target_settling is not None:
        best = largest_uncertainty(points, args.target_settling)
        result["target_settling"] = args.target_settling
        result["largest_uncertainty"] = {f"{r:g}": d for r, d in best.items()}
        result["kinds"] = list(chosen)
    if sensitivity is not None:
        result["sensitivity"] = {
            "max_epsilon": sensitivity.cap,
            "kinds": [asdict(k) for k in sensitivity.kinds],
        }
    own = metrics(sc.simulate(), sc.controller.q_desired).settling_time.max()
    curves = {}
    for r in dict.fromkeys(p.radius for p in points):
        mine = [p for p in points if p.radius == r]
        curves[f"r = {r:g}"] = (
            100.0 * np.array([p.delta for p in mine]),
            np.array([p.settling for p in mine]),
            np.array([p.max_epsilon for p in mine]),
        )
    certified = check(
        sc.plant, sc.controller, sc.initial_state, uncertainty=sc.uncertainty,
        radius=sc.radius, bound_norm=sc.bound_norm,
    ).all_hold  # fmt: skip
    first = [p for p in points if p.radius == points[0].radius]
    computed = None if args.certificate == "paper" else (
        100.0 * np.array([p.delta for p in first]), np.array([p.computed_bound for p in first]),
        np.array([p.computed_settling for p in first]))  # fmt: skip
    figure = frontier_figure(
        curves, paper=(100 * scenario_delta(sc, chosen), float(own)), paper_certified=certified,
        title=f"{sc.title}: certified frontier (umax {points[0].umax:g} V)",
        what=("motor" if chosen == ("motors",) else ", ".join(chosen)) + " uncertainty",
        computed=computed,
    )  # fmt: skip
    files = {"frontier.csv": (dump_csv, False), "frontier.json": json_file(result),
             **figure_files(figure, "frontier", kinds)}  # fmt: skip
    written = write_set(folder, files, {"scenario": sc.name, "seed": args.seed},
                        command="frontier")  # fmt: skip
    print(sc.title)
    both = args.certificate == "both"
    extra = f" {'computed bound [s]':>18} {'its gains [s]':>13}" if both else ""
    print(f"{'radius':>6} {'delta':>6} {'max eps':>8} {'settling [s]':>12} {'eps':>7}{extra}"
          "  binding")  # fmt: skip
    for p in points:
        extra = f" {p.computed_bound:>18.3f} {p.computed_settling:>13.3f}" if both else ""
        print(f"{p.radius:>6g} {p.delta:>6g} {p.max_epsilon:>8.4f} {p.settling:>12.2f} "
              f"{p.epsilon:>7.4f}{extra}  {' '.join(p.binding)}")  # fmt: skip
    if args.target_settling is not None:
        for r, d in result["largest_uncertainty"].items():
            what = "none of the grid" if d != d else f"±{100 * d:g} %"
            print(f"radius {r}: largest uncertainty of {', '.join(chosen)} certified to "
                  f"settle within {args.target_settling:g} s: {what}")  # fmt: skip
    if sensitivity is not None:
        print(
            f"\nepsilon cap of the scenario's box ({sc.uncertainty.describe()}): "
            f"{sensitivity.cap:.4f} 1/s; what each kind costs:"
        )
        print(
            f"{'kind':<18} {'half-width':>10} {'cap if halved':>13} {'cap if exact':>12} "
            f"{'d cap/d delta':>13}"
        )
        for k in sensitivity.kinds:
            print(
                f"{k.kind:<18} {100 * k.half_width:>9.3g}% {k.cap_halved:>13.4f} "
                f"{k.cap_exact:>12.4f} {k.slope:>13.3f}"
            )
        print(f"measure first: {sensitivity.kinds[0].kind}")
    print(f"wrote {', '.join(map(str, written))}")
    return 0
