"""``rled compare --samples N`` over the ±10 % box: every law's Monte Carlo on the path it
runs now against the reference path each baseline ran on before its compiled form
(issue 27), in the same process, on 2 workers.

For each law: the rate (runs/s) of its Monte Carlo on the scenario's path
(compiled for the laws with a compiled form, the reference path for the others) over
``--samples`` plants, and on the reference path over ``--reference-samples`` plants
(the same plants, the first of them: at 1-4 s a run, the full N on the reference path
would take hours); the projected time of ``compare --samples N`` is N per law over each
rate.  Kernels are compiled (or loaded from the cache) before the clock starts, as the
CLI reports them apart.

    python benchmarks/bench_compare.py [--samples 1000] [--reference-samples 20] [--laws ...]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import rled
from common import machine
from rled.control.registry import KINDS
from rled.io.montecarlo import montecarlo
from rled.sim.plan import plan


def rate(sc: rled.Scenario, samples: int, folder: Path) -> float:
    """Runs/s of a Monte Carlo of ``sc`` on 2 workers over ``samples`` plants (the whole
    run: worker start-up, files and the nominal run included)."""
    start = time.perf_counter()
    montecarlo(sc, samples=samples, seed=1, out=folder, workers=2)
    return samples / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--samples", type=int, default=1000)
    parser.add_argument("--reference-samples", type=int, default=20)
    parser.add_argument("--laws", nargs="+", choices=KINDS, default=list(KINDS))
    args = parser.parse_args()
    print(machine())
    base = rled.load_scenario("paper")
    total_now = total_before = 0.0
    print(f"{'law':<14} {'path':<9} {'runs/s':>8} {'reference runs/s':>17} {'speed-up':>9}")
    for kind in args.laws:
        sc = replace(base, kind=kind, sample_time=None, sensors=None)
        ref = replace(sc, solver=replace(sc.solver, solver="reference"))
        path = plan([sc.plant], [sc.law()], sc.solver)
        path.warm(summaries=True)
        with tempfile.TemporaryDirectory() as tmp:
            now = rate(sc, args.samples if path.kind == "compiled" else args.reference_samples,
                       Path(tmp) / "now")  # fmt: skip
            before = rate(ref, args.reference_samples, Path(tmp) / "before")
        total_now += args.samples / now
        total_before += args.samples / before
        print(f"{kind:<14} {path.kind:<9} {now:>8.1f} {before:>17.2f} {now / before:>8.1f}x")
    print(
        f"compare --samples {args.samples}, {len(args.laws)} laws: {total_now:.0f} s now, "
        f"{total_before:.0f} s on the reference path ({total_before / total_now:.1f}x)"
    )


if __name__ == "__main__":
    main()
