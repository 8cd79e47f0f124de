"""Reference-path solvers on the paper's Section 4 run: time against accuracy.

Run by hand: ``python benchmarks/bench_solvers.py``.  Every method is timed in this
one process on the same 50 s run; accuracy is max |q − q_ref| against a Radau run at
rtol 1e-12.  Radau at each tolerance is the baseline of the ratio column.
"""

from __future__ import annotations

import numpy as np

import rled
from common import best_time, machine
from rled.sim.options import METHODS


def run(sc: rled.Scenario, method: str, rtol: float) -> rled.Trajectory:
    return rled.simulate(
        sc.plant,
        sc.controller,
        sc.initial_state,
        duration=sc.duration,
        output_interval=sc.output_interval,
        solver=rled.SolverOptions(solver="reference", method=method, rtol=rtol, atol=rtol * 1e-2),
    )


def time_run(sc: rled.Scenario, method: str, rtol: float) -> float:
    return best_time(lambda: run(sc, method, rtol))


def main() -> None:
    sc = rled.load_scenario("paper")
    ref = run(sc, "Radau", 1e-12)
    print(machine())
    print(f"{'method':<7} {'rtol':>6} {'time [s]':>9} {'vs Radau':>9} {'max|q-q_ref| [rad]':>19}")
    for rtol in (1e-6, 1e-8):
        base = time_run(sc, "Radau", rtol)
        for method in METHODS:
            t = base if method == "Radau" else time_run(sc, method, rtol)
            err = np.abs(run(sc, method, rtol).q - ref.q).max()
            print(f"{method:<7} {rtol:>6.0e} {t:>9.3f} {base / t:>8.2f}x {err:>19.2e}")


if __name__ == "__main__":
    main()
