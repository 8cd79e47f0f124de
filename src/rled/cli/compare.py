"""``rled compare [SCENARIO]``: Proposition 1 and the baselines on the same plant."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import numpy as np

from rled.analysis.compare import NEEDS, compare, comparison_dict, legend_labels, parse_kinds
from rled.cli.common import add_format, add_scenario, add_solver, load, output_folder
from rled.control.registry import KINDS
from rled.core.validation import FloatArray
from rled.io.files import atomic_write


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
        type=Path,
        default=None,
        help="output folder (default: rled-out/<scenario>/compare/)",
    )


def command(args: argparse.Namespace) -> int:
    """Run every law, print the table, write comparison.json and comparison.png."""
    from rled.io.plots import comparison_figure, formats, save

    kinds = parse_kinds(args.controllers)
    figure_kinds = formats(args.format)
    sc = load(args)
    out = output_folder(args.out, Path("rled-out") / sc.name / "compare")
    print(sc.title)
    print(
        "every law in continuous time on the scenario's plant, from its initial state; "
        "torque-level baselines through the static motor model u = R Km^-1 tau + Kb dq, "
        "the cascade through its PI current loop"
    )
    print(
        f"{'controller':<13} {'2% settling [s]':>17} {'overshoot [%]':>15} "
        f"{'final |err| [rad]':>20} {'peak |u| [V]':>15} {'peak |i| [A]':>14} "
        f"{'energy [J]':>15}"
    )

    def cells(v: FloatArray, fmt: str) -> str:
        return " ".join("inf" if not np.isfinite(x) else format(x, fmt) for x in v)

    runs = compare(sc, kinds)
    for r in runs:
        m = r.metrics
        if m is None:
            print(f"{r.kind:<13} {r.error}")
            continue
        print(
            f"{r.kind:<13} {cells(m.settling_time, '.2f'):>17} {cells(m.overshoot, '.1f'):>15} "
            f"{cells(m.final_error, '.1e'):>20} {cells(m.peak_voltage, '.1f'):>15} "
            f"{cells(m.peak_current, '.1f'):>14} {cells(m.electrical_energy, '.1f'):>15}"
        )
    print(f"\n{'controller':<13} {'measures':<10} needs to know")
    for r in runs:
        sensors, model = NEEDS[r.kind]
        print(f"{r.kind:<13} {sensors:<10} {model}")
    text = json.dumps(comparison_dict(runs), indent=2) + "\n"
    atomic_write(out / "comparison.json", lambda f: f.write(text))
    drawn = {r.kind: r.trajectory for r in runs if r.trajectory is not None}
    fig = comparison_figure(
        drawn, sc.controller.q_desired, title=sc.title, labels=legend_labels(runs),
        failed=[r.kind for r in runs if r.error is not None],
    )  # fmt: skip
    paths = save(fig, out / "comparison", figure_kinds)
    print(f"wrote {', '.join(str(p) for p in [out / 'comparison.json', *paths])}")
    return 0
