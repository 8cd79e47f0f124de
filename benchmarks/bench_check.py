"""Worst-case condition checks per second: vectorised batches against one-by-one.

Run by hand: ``python benchmarks/bench_check.py``.  Candidates are random gain sets
around the paper's, checked over the ±10 % motor box (16 L/R pieces per joint).  The
baseline is ``rled.analysis.certify.check.check`` called once per candidate in this process.
Each batch runs on numpy's vectorised interval arithmetic (``derive`` and ``evaluate``)
and on the searches' compiled kernel (``certified_gaps``, which also forms the gaps; the
same bounds to the bit), the kernel compiled or loaded from its cache before timing.
"""

from __future__ import annotations

import numpy as np

import rled
from common import best_time, machine
from rled.analysis.certify.check import check
from rled.analysis.certify.compiled import certified_gaps
from rled.analysis.certify.conditions import evaluate
from rled.analysis.certify.remark2 import Gains, derive
from rled.model.uncertainty import MotorBox


def candidates(c: rled.Proposition1, k: int, rng: np.random.Generator) -> Gains:
    f = np.exp(rng.uniform(np.log(0.5), np.log(2.0), size=(k, 6)))
    return Gains(
        KP=c.KP * f[:, :1],
        KD=c.KD * f[:, 1:2],
        KV=c.KV * f[:, 2:3],
        Gamma=np.broadcast_to(c.Gamma, (k, c.m)),
        A=c.A * f[:, 3:4],
        B=c.B * f[:, 4:5],
        epsilon=c.epsilon * f[:, 5],
    )


def main() -> None:
    sc = rled.load_scenario("paper")
    c, plant = sc.controller, sc.plant
    box = MotorBox.around(plant.drives, rled.Uncertainty(motors=0.1))
    bounds = plant.robot.bounds(plant.drives.reflected_inertia)
    rng = np.random.default_rng(0)
    print(machine())
    loop_n = 50
    loop = best_time(
        lambda: [
            check(plant, c, sc.initial_state, uncertainty=rled.Uncertainty(motors=0.1))
            for _ in range(loop_n)
        ]
    )
    base_rate = loop_n / loop
    certified_gaps(candidates(c, 10, rng), c.phi_desired, box, bounds, 1.0)
    print(f"{'batch':>8} {'path':>9} {'time [s]':>9} {'sets/s':>10} {'vs one-by-one':>14}")
    print(f"{'1 (loop)':>8} {'check':>9} {loop:>9.3f} {base_rate:>10.0f} {1.0:>13.1f}x")
    for k in (100, 1000, 10000):
        g = candidates(c, k, rng)
        paths = {
            "numpy": lambda g=g: evaluate(g, derive(g, c.phi_desired, box), box, bounds, 1.0),
            "compiled": lambda g=g: certified_gaps(g, c.phi_desired, box, bounds, 1.0),
        }
        for name, run in paths.items():
            t = best_time(run)
            print(f"{k:>8} {name:>9} {t:>9.3f} {k / t:>10.0f} {k / t / base_rate:>13.1f}x")


if __name__ == "__main__":
    main()
