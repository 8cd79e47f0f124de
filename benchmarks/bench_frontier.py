"""``rled frontier`` against what it replaces: separate ``rled tune`` runs, one per point.

Run by hand: ``python benchmarks/bench_frontier.py``.  On the paper's scenario (r = 1,
umax = 160 V), nine motor half-widths 0-10 %: the frontier (its ε cap and a tune per
point) against nine ``rled tune`` runs, in this one process.  Prints the time of each
and both settling times per point.
"""

from __future__ import annotations

import time
from dataclasses import replace

import rled
from common import machine
from rled.analysis.frontier import frontier
from rled.analysis.tune import tune_scenario
from rled.model.uncertainty import Uncertainty

DELTAS = (0.0, 0.0125, 0.025, 0.0375, 0.05, 0.0625, 0.075, 0.0875, 0.1)


def main() -> None:
    print(machine())
    sc = rled.load_scenario("paper")
    start = time.perf_counter()
    points = frontier(sc, deltas=DELTAS, umax=160.0)
    t_frontier = time.perf_counter() - start
    start = time.perf_counter()
    tuned = []
    for d in DELTAS:
        s = replace(sc, uncertainty=Uncertainty(motors=d))
        try:
            tuned.append(float(tune_scenario(s, umax=160.0).tuned.settling_time.max()))
        except rled.RLEDError:
            tuned.append(float("inf"))
    t_tunes = time.perf_counter() - start
    print(f"{'delta':>6} {'max eps':>8} {'frontier settling':>18} {'rled tune settling':>19}")
    for p, t in zip(points, tuned, strict=True):
        print(f"{p.delta:>6g} {p.max_epsilon:>8.4f} {p.settling:>18.2f} {t:>19.2f}")
    print(f"frontier of {len(DELTAS)} points: {t_frontier:.1f} s; {len(DELTAS)} separate "
          f"rled tune runs: {t_tunes:.1f} s ({t_tunes / t_frontier:.2f}x)")  # fmt: skip


if __name__ == "__main__":
    main()
