"""``rled tune`` on the paper's scenario: what it reaches, and how long it takes.

Run by hand: ``python benchmarks/bench_tune.py``.  The baseline is the 2 % settling
time of the paper's own gains, simulated in this process exactly as ``rled run`` does;
the target of issue 3 is gains certified over the ±10 % motor box with radius 1 and
peak |u| ≤ 160 V that settle at least 3× faster, found in under 60 s.
"""

from __future__ import annotations

import time

import rled
from common import machine
from rled.analysis.certify.check import check
from rled.analysis.tune import TuneSettings, tune


def settling(sc: rled.Scenario, c: rled.Proposition1) -> tuple[float, float]:
    run = sc.simulate(c)
    m = rled.metrics(run, c.q_desired)
    return float(m.settling_time.max()), float(m.peak_voltage.max())


def main() -> None:
    sc = rled.load_scenario("paper")
    print(machine())
    base_ts, base_u = settling(sc, sc.controller)
    base_ok = check(
        sc.plant, sc.controller, sc.initial_state, uncertainty=sc.uncertainty, radius=1.0
    ).all_hold
    print(
        f"paper gains: settling {base_ts:.2f} s, peak |u| {base_u:.1f} V, "
        f"certified over the box: {base_ok}"
    )
    for seed in (0, 1, 2):
        start = time.perf_counter()
        res = tune(
            sc.plant,
            sc.controller,
            sc.initial_state,
            duration=sc.duration,
            uncertainty=sc.uncertainty,
            settings=TuneSettings(umax=160.0, radius=1.0, seed=seed),
        )
        elapsed = time.perf_counter() - start
        ts, peak = settling(sc, res.controller)
        ok = check(
            sc.plant, res.controller, sc.initial_state, uncertainty=sc.uncertainty, radius=1.0
        ).all_hold
        print(
            f"seed {seed}: {elapsed:5.1f} s, settling {ts:.2f} s ({base_ts / ts:.2f}x faster), "
            f"peak |u| {peak:.1f} V, eps {res.controller.epsilon:.4f}, certified: {ok}"
        )


if __name__ == "__main__":
    main()
