"""``rled montecarlo`` as a user runs it: the marginal rate, startup excluded.

Run by hand: ``python benchmarks/bench_montecarlo.py [--small 1000 --large 3000]``.  The
paper's Section 4 scenario with its ±10 % motor box, on 2 worker processes (the CLI's
default), CSV, metrics, histograms and all, for each tolerance and each path: LSODA
(``simulation.method = "LSODA"``, the compiled path before issue 16) is the first
baseline; Hairer-Wanner's RODAS (``method = "RODAS"``, the default before RODAS5P) on the
same generated kernels and structured LU the second; RODAS5P (Steinebach's order 5(4),
the default) the path measured.  Each count runs in this process through
:func:`rled.io.montecarlo.montecarlo`, as the CLI calls it (its worker processes fork
from this one); the marginal rate is (large − small) / (t_large − t_small), each time
the best of :data:`REPEAT` runs, which removes what both counts share (the worker pool's
start, the kernels' load, the summary and figures).  The paths are interleaved, so that
a busy spell of this shared machine slows each alike.  The error column is
max |q − q_ref| of one Section 4 run at that tolerance on that path, against the
reference path at rtol 1e-11.  Then where a run's time goes, for each Rosenbrock method
(a steadier ratio than the marginal rates'): the same blocks in this one process, the
kernels' share (integration, true peaks and metrics, which run together in
:func:`rled.sim.entries.summaries`) timed apart from the rest (sampling the plants,
packing them, the CSV rows), and the output grid's share of the kernels.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

import rled
from common import machine
from rled.analysis.montecarlo import runner
from rled.analysis.montecarlo.sampling import draw, uncertain_parameters
from rled.io.montecarlo import montecarlo
from rled.sim import rodas

TOLERANCES = (1e-5, 1e-6)
#: The baselines, then the default (RODAS5P on generated kernels, structured LU): each
#: the ``simulation.method`` it names.
PATHS = ("LSODA", "RODAS", "RODAS5P")
#: Each count is run this many times and its shortest time kept (the machine is shared).
REPEAT = 3


def scenario(rtol: float, path: str) -> rled.Scenario:
    sc = rled.load_scenario("paper")
    return replace(sc, solver=replace(sc.solver, rtol=rtol, atol=rtol, method=path))


def run_seconds(sc: rled.Scenario, samples: int) -> float:
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        montecarlo(sc, samples=samples, seed=1, out=Path(tmp) / "mc", workers=2)
        return time.perf_counter() - start


def section4_error(sc: rled.Scenario) -> float:
    ref = rled.simulate(
        sc.plant, sc.controller, sc.initial_state, duration=sc.duration,
        solver=rled.SolverOptions(solver="reference", rtol=1e-11, atol=1e-13),
    )  # fmt: skip
    return float(np.abs(sc.simulate().q - ref.q).max())


def per_run(sc: rled.Scenario, samples: int) -> tuple[float, float]:
    """Seconds per run of the Monte Carlo's blocks in this process: in all, and in the
    kernels (integration, peaks, metrics: :func:`rled.sim.rodas.run_summaries`)."""
    params = uncertain_parameters(sc)
    blocks = runner.blocks_of(sc, list(enumerate(draw(params, samples, 1))))
    runner.run_chunk(sc, params, blocks[0])  # loaded, not timed
    spent = [0.0]
    inner = rodas.run_summaries

    def timed(*args: object, **kw: object) -> object:
        start = time.perf_counter()
        found = inner(*args, **kw)  # type: ignore[arg-type]
        spent[0] += time.perf_counter() - start
        return found

    rodas.run_summaries = timed  # type: ignore[assignment]
    try:
        start = time.perf_counter()
        for block in blocks:
            runner.run_chunk(sc, params, block)
        total = time.perf_counter() - start
    finally:
        rodas.run_summaries = inner
    return total / samples, spent[0] / samples


def shares(rtol: float, samples: int, path: str) -> None:
    """Per run, in this process: the kernels and the rest, and of the kernels the output
    grid's share (the same runs with 6 output samples instead of 5,001: no dense output,
    applied voltages and metrics there; timing only)."""
    sc = scenario(rtol, path)
    total, kernel = per_run(sc, samples)
    _, coarse = per_run(replace(sc, output_interval=sc.duration / 5), samples)
    print(f"{rtol:>6.0e} {path:<8} one process, per run: {1e3 * total:.3f} ms; the kernels "
          f"{1e3 * kernel:.3f} ms ({100 * kernel / total:.0f} %: integration and true peaks "
          f"{1e3 * coarse:.3f}, the 5,001-point grid's dense output, voltages and metrics "
          f"{1e3 * (kernel - coarse):.3f}); sampling, packing and CSV rows "
          f"{1e3 * (total - kernel):.3f} ms")  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--small", type=int, default=1000)
    parser.add_argument("--large", type=int, default=3000)
    args = parser.parse_args()
    print(machine())
    print(f"marginal runs/s of rled montecarlo, {args.small} and {args.large} samples, 2 workers")
    counts = (args.small, args.large)
    print(f"{'rtol':>6} {'path':<8} {'t_small [s]':>11} {'t_large [s]':>11} {'runs/s':>8} "
          f"{'vs LSODA':>8} {'vs RODAS':>8} {'error [rad]':>11}")  # fmt: skip
    for rtol in TOLERANCES:
        best = {(path, count): float("inf") for path in PATHS for count in counts}
        for path in PATHS:
            run_seconds(scenario(rtol, path), 50)  # compiles, or loads the cache
        for _ in range(REPEAT):  # the paths interleaved, so a busy spell hits each alike
            for path in PATHS:
                for count in counts:
                    took = run_seconds(scenario(rtol, path), count)
                    best[path, count] = min(best[path, count], took)
        rates = {}
        for path in PATHS:
            t_small, t_large = (best[path, count] for count in counts)
            rates[path] = (args.large - args.small) / (t_large - t_small)
            rodas = rates.get(PATHS[1])
            versus = f"{rates[path] / rodas:>7.2f}x" if rodas else f"{'':>8}"
            print(f"{rtol:>6.0e} {path:<8} {t_small:>11.2f} {t_large:>11.2f} "
                  f"{rates[path]:>8.0f} {rates[path] / rates['LSODA']:>7.1f}x {versus} "
                  f"{section4_error(scenario(rtol, path)):>11.1e}")  # fmt: skip
    print("\nwhere a run's time goes (the two Rosenbrock methods)")
    for rtol in TOLERANCES:
        for path in PATHS[1:]:
            shares(rtol, args.small, path)


if __name__ == "__main__":
    main()
