"""``rled tune`` on the paper's scenario: what it reaches, and how long it takes.

Run by hand: ``python benchmarks/bench_tune.py``.  The baseline is the 2 % settling
time of the paper's own gains, simulated in this process exactly as ``rled run`` does;
the target of issue 3 is gains certified over the ±10 % motor box with radius 1 and
peak |u| ≤ 160 V that settle at least 3× faster, found in under 60 s.

Each seed's search runs twice in this process: as it did before issue 16 (candidates on
LSODA, the linearisation by central differences of the Python right-hand side, each
population's certificate in numpy's vectorised interval arithmetic) and as it does now
(RODAS5P on the generated kernels, their exact Jacobian, the certificate's compiled
kernel); the winners must be the same.
"""

from __future__ import annotations

import time
from dataclasses import replace

import rled
from common import machine
from rled.analysis.certify.check import check
from rled.analysis.tune import SEARCH_SOLVER, TuneSettings, tune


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
    before = replace(SEARCH_SOLVER, method="LSODA", kernel="generic")
    paths = {"before": {"solver": before, "certificate": "numpy"}, "now": {}}
    for seed in (0, 1, 2):
        took, found = {}, {}
        for name, kw in paths.items():
            start = time.perf_counter()
            res = tune(
                sc.plant,
                sc.controller,
                sc.initial_state,
                duration=sc.duration,
                uncertainty=sc.uncertainty,
                settings=TuneSettings(umax=160.0, radius=1.0, seed=seed, **kw),  # type: ignore[arg-type]
            )
            took[name], found[name] = time.perf_counter() - start, res.controller
        same = found["before"].epsilon == found["now"].epsilon
        c = found["now"]
        ts, peak = settling(sc, c)
        ok = check(sc.plant, c, sc.initial_state, uncertainty=sc.uncertainty, radius=1.0).all_hold
        print(
            f"seed {seed}: {took['before']:5.1f} s before, {took['now']:5.1f} s now "
            f"({took['before'] / took['now']:.2f}x), same winner: {same}; settling {ts:.2f} s "
            f"({base_ts / ts:.2f}x faster), peak |u| {peak:.1f} V, eps {c.epsilon:.4f}, "
            f"certified: {ok}"
        )


if __name__ == "__main__":
    main()
