"""The computed certificate's table (``docs/explanation/computed-certificate.md``, issue 31):
for the gains of the ``paper-fast`` scenario (a plain search, no certificate) and the
paper's own, from a step short of q_d, on the nominal plant and the ±10 % motor box,
what ``rled check --certificate computed`` proves, with its time; where it holds, its
sample-time bound T* (the emulation bound) beside the largest sample time at which
the scenario's Tustin regulator is measured to converge on the nominal plant (3 s runs,
every joint within 1e-3 rad at the end, bisected to 0.2 %).

    python benchmarks/study_computed_certificate.py [ROW ...]   (rows from 0; default all)
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import replace

import rled
from common import machine
from rled.analysis.certify.computed import certify_scenario
from rled.control.sampled import SampledProposition1

#: (scenario, step short of q_d [rad] or None for its own start, motor half-width).
CASES = (
    ("paper-fast", 0.01, 0.0), ("paper-fast", 0.05, 0.0), ("paper-fast", 0.01, 0.1),
    ("paper-fast", 0.05, 0.1), ("paper-fast", 0.2, 0.0), ("paper-fast", None, 0.1),
    ("paper", None, 0.1),
)  # fmt: skip


def largest_sample_time(sc: rled.Scenario, lo: float = 1e-4, hi: float = 0.05) -> float:
    """The largest T (within [lo, hi], 0.2 %) at which the sampled loop converges."""

    def converges(T: float) -> bool:
        law = SampledProposition1(sc.controller, T)
        try:
            run = rled.simulate(sc.plant, law, sc.initial_state, duration=3.0,
                                output_interval=T * max(1, round(0.01 / T)))  # fmt: skip
        except rled.SimulationError:
            return False
        return bool(abs(run.q[-1] - sc.controller.q_desired).max() < 1e-3)

    if not converges(lo):
        return 0.0
    while hi / lo > 1.002:
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if converges(mid) else (lo, mid)
    return lo


def main() -> None:
    only = {int(k) for k in sys.argv[1:]}  # row numbers to run (default all)
    print(machine())
    print("| gains | step from q_d | motor box | alpha proved [1/s] | certified settling "
          "| |u| bound on the set | boxes of q | time | T* | largest T measured |")  # fmt: skip
    for row, (name, step, motors) in enumerate(CASES):
        if only and row not in only:
            continue
        sc = rled.load_scenario(name)
        x0 = sc.initial_state.copy()
        if step is not None:
            x0[2:4] = sc.controller.q_desired - step
        sc = replace(sc, initial_state=x0, uncertainty=rled.Uncertainty(motors=motors))
        start = time.perf_counter()
        cert = certify_scenario(sc, umax=160.0)
        took = time.perf_counter() - start
        proved = f"{cert.alpha:.3g}" if cert.holds else f"not proved ({cert.failure})"
        settle = f"{cert.settling_bound:.3g} s" if math.isfinite(cert.settling_bound) else ""
        volts = ", ".join(f"{v:.3g}" for v in cert.voltage_bound)
        where = "Section 4's" if step is None else f"{step:g} rad"
        star = measured = ""
        if cert.holds:
            star = f"{cert.sample_time_bound * 1e6:.3g} µs"
            measured = f"{largest_sample_time(sc) * 1e3:.3g} ms"
        print(f"| {name} | {where} | ±{motors:.0%} | {proved} | {settle} | {volts} V | "
              f"{cert.cells} | {took:.0f} s | {star} | {measured} |", flush=True)  # fmt: skip


if __name__ == "__main__":
    main()
