"""``rled montecarlo [SCENARIO] --samples N``: plants drawn in the uncertainty box."""

from __future__ import annotations

import argparse
import os
import sys
import warnings
from pathlib import Path
from typing import Any

from rled.cli.common import (
    MAX_PLANTS,
    MAX_WORKERS,
    SEED,
    add_format,
    add_scenario,
    add_solver,
    load,
    path,
    whole,
)
from rled.core.errors import RLEDWarning


def add(sub: Any) -> None:
    """Register the command's parser."""
    mc = sub.add_parser(
        "montecarlo", help="simulate plants drawn in the scenario's uncertainty box"
    )
    add_scenario(mc)
    add_solver(mc)
    add_format(mc)
    mc.add_argument(
        "--samples", type=whole(1, MAX_PLANTS), required=True, help="number of plants N"
    )
    mc.add_argument("--seed", type=SEED, default=0, help="random seed (default 0)")
    mc.add_argument(
        "--out",
        type=path,
        default=None,
        help="output folder (default: rled-out/<scenario>/montecarlo/)",
    )
    mc.add_argument("--resume", action="store_true", help="complete an interrupted run")
    mc.add_argument(
        "--scheduler",
        default=None,
        help="address of a dask.distributed scheduler to run the chunks on",
    )
    mc.add_argument(
        "--workers",
        type=whole(1, MAX_WORKERS),
        default=min(2, os.cpu_count() or 1),
        help="local worker processes without --scheduler (default: up to 2)",
    )


def command(args: argparse.Namespace) -> int:
    """Run (or resume), print the percentiles; exit 130 after Ctrl-C."""
    from tqdm import tqdm

    from rled.io.montecarlo import montecarlo
    from rled.io.plots import formats

    kinds = formats(args.format)

    sc = load(args, summaries=True)  # the workers, forked after, inherit the compiled code
    out = args.out if args.out is not None else Path("rled-out") / sc.name / "montecarlo"
    state = {"done": 0, "total": args.samples}
    with tqdm(total=args.samples, desc="samples", unit="run", file=sys.stderr, disable=None) as bar:

        def progress(done: int, total: int) -> None:
            state["done"] = done
            bar.update(done - bar.n)

        try:
            res = montecarlo(
                sc,
                samples=args.samples,
                seed=args.seed,
                out=out,
                resume=args.resume,
                scheduler=args.scheduler,
                workers=args.workers,
                progress=progress,
                formats=kinds,
            )
        except KeyboardInterrupt:
            bar.close()
            print(
                f"rled montecarlo: interrupted; {state['done']} of {state['total']} samples "
                f"are on disk in {out / 'samples.csv'}; rerun with --resume",
                file=sys.stderr,
            )
            return 130
    print(sc.title)
    print(f"{res.samples} samples, {res.converged} converged, {res.samples - res.converged} not")
    for key, unit in (("settling_time", "s"), ("peak_voltage", "V"), ("peak_current", "A")):
        per_joint = res.summary[key]
        assert isinstance(per_joint, dict)
        for joint, stats in per_joint.items():
            text = (
                "no finite values"
                if stats is None
                else ", ".join(f"{k} {v:.4g}" for k, v in stats.items())
            )
            print(f"  {key} [{unit}] {joint}: {text}")
    counts = res.summary["counts"]
    assert isinstance(counts, dict)
    if counts["peaks_unresolved"]:
        warnings.warn(
            f"the peaks of {counts['peaks_unresolved']} sample(s) rest on the output samples "
            "in some interval (samples.csv's peaks_unresolved > 0): re-integrating it failed, "
            "so their peak columns are lower bounds; shorten simulation.output_interval or "
            "set simulation.method = 'RODAS5P'",
            RLEDWarning,
            stacklevel=1,
        )
    figures = ", ".join(str(out / f"histograms.{k}") for k in kinds)
    print(f"wrote {out / 'samples.csv'}, {out / 'summary.json'}, {figures}")
    return 0
