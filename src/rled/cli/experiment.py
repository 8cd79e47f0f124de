"""``rled experiment [SCENARIO] --out DIR``: an excitation experiment to run on the robot."""

from __future__ import annotations

import argparse
import sys
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from rled.analysis.identify.excitation import experiment
from rled.cli.common import SEED, add_scenario, load, number, output_folder, path
from rled.io.files import Files, claim, json_file, write_set, write_trajectory


def add(sub: Any) -> None:
    """Register the command's parser."""
    ex = sub.add_parser(
        "experiment",
        help="a multisine voltage table for identifying the motors (rled identify), "
        "simulated first against the limits",
    )
    add_scenario(ex)
    ex.add_argument("--duration", type=number(), default=20.0, help="length [s] (default 20)")
    ex.add_argument("--sample-time", type=number(), default=1e-3,
                    help="the table's step, played as a zero-order hold [s] "
                    "(default 0.001)")  # fmt: skip
    ex.add_argument("--amplitude", type=number(), default=None,
                    help="peak |u| per joint [V] (default 30 %% of motors.voltage_limit, "
                    "else 12 V)")  # fmt: skip
    ex.add_argument("--max-excursion", type=number(), default=1.0,
                    help="largest joint motion allowed, |q - q(0)| [rad] (default 1)")  # fmt: skip
    ex.add_argument("--seed", type=SEED, default=0, help="seed of the phases (default 0)")
    ex.add_argument("--out", type=path, default=None,
                    help="output folder (default rled-out/<scenario>/experiment)")  # fmt: skip


def command(args: argparse.Namespace) -> int:
    """Design, simulate, and write the table only if the prediction stays within limits."""
    sc = load(args)
    folder = output_folder(args.out, Path("rled-out") / sc.name / "experiment")
    claim(folder, "experiment")
    ex = experiment(
        sc, sample_time=args.sample_time, duration=args.duration, amplitude=args.amplitude,
        max_excursion=args.max_excursion, seed=args.seed,
    )  # fmt: skip
    n = sc.plant.n
    print(sc.title)
    print(f"multisine {ex.band[0]:g}-{ex.band[1]:.4g} Hz, {ex.voltages.shape[0]} rows every "
          f"{ex.sample_time:g} s")  # fmt: skip
    for j in range(n):
        print(f"  joint {j + 1}: peak |u| {ex.peak_voltage[j]:.4g} V, peak |i| "
              f"{ex.peak_current[j]:.4g} A, excursion {ex.excursion[j]:.4g} rad")  # fmt: skip
    if ex.problems:  # a result, not bad input: exit 1, and nothing unsafe on disk
        print(
            "rled experiment: the predicted response breaks a limit, so no table was "
            f"written: {'; '.join(ex.problems)} (lower --amplitude)",
            file=sys.stderr,
        )
        return 1
    t = ex.sample_time * np.arange(ex.voltages.shape[0])

    def dump_table(f: Any) -> None:
        f.write(",".join(["t", *(f"u{j + 1}" for j in range(n))]) + "\n")
        np.savetxt(f, np.column_stack([t, ex.voltages]), delimiter=",", fmt="%.10g")

    summary = {
        "scenario": sc.name, "sample_time": ex.sample_time, "band_hz": list(ex.band),
        "rows": int(ex.voltages.shape[0]), "seed": args.seed,
        "peak_voltage": ex.peak_voltage.tolist(), "peak_current": ex.peak_current.tolist(),
        "excursion": ex.excursion.tolist(), "max_excursion": args.max_excursion,
    }  # fmt: skip
    files: Files = {
        "experiment.csv": (dump_table, False),
        "predicted.csv": (partial(write_trajectory, ex.predicted), False),
        "experiment.json": json_file(summary),
    }
    table, *rest = write_set(folder, files, {"scenario": sc.name, "seed": args.seed},
                             command="experiment")  # fmt: skip
    print(f"wrote {table} (play it as a zero-order hold and log t, q, u, i at the same "
          f"rate), {', '.join(map(str, rest))}")  # fmt: skip
    return 0
