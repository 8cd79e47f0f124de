"""The largest sample time at which each law still converges on the paper's example
(issue 18): Proposition 1 in its Tustin form with measured q̇, the torque-level
baselines by emulation (:mod:`rled.control.emulated`).

Run by hand: ``python benchmarks/bench_sampled_laws.py``.  "Converges", as in
``bench_sampled.py``: a 30 s sampled run whose every joint settles into its 2 % band;
bisection on T between 0.1 ms (below, the 30 s run needs more than the
solver's evaluation budget) and 8 ms, to 0.05 ms.  The laws that measure current
(cascade, Tarn) are not run: the sampled loop measures q and q̇ only.  Plain PD is not
run either: it settles at its gravity offset, never within 2 % of q_d.

Then, at T = 1 ms, the same laws with imperfect sensors (``rled.Sensors``): a
4096-count motor-side encoder and 0.01 rad/s of velocity noise, one seed: whether each
still converges, its settling time and its final error.
"""

from __future__ import annotations

import time

import rled
from common import machine
from rled.control.emulated import Emulated
from rled.control.sampled import SampledProposition1

KINDS = ("proposition1", "pd_gravity", "pid", "adaptive_pd", "pi2d")


def regulator(sc: rled.Scenario, kind: str, T: float) -> rled.DiscreteController:
    if kind == "proposition1":
        return SampledProposition1(sc.controller, T, velocity="measured")
    return Emulated(sc.regulator(kind), T)


def run(sc: rled.Scenario, kind: str, T: float, sensors: rled.Sensors | None = None
        ) -> rled.Metrics | None:  # fmt: skip
    try:
        traj = rled.simulate(sc.plant, regulator(sc, kind, T), sc.initial_state, duration=30.0,
                             output_interval=T * round(0.05 / T), solver=sc.solver,
                             sensors=sensors)  # fmt: skip
    except rled.SimulationError:
        return None
    return rled.metrics(traj, sc.controller.q_desired)


def converges(sc: rled.Scenario, kind: str, T: float) -> bool:
    m = run(sc, kind, T)
    return m is not None and m.converged


def main() -> None:
    sc = rled.load_scenario("paper")
    print(machine())
    for kind in KINDS:
        start = time.perf_counter()
        lo, hi = 1e-4, 8e-3
        if not converges(sc, kind, lo):
            print(f"{kind:<13} does not converge even at T = {lo * 1e3:g} ms")
            continue
        if converges(sc, kind, hi):
            print(f"{kind:<13} converges at T = {hi * 1e3:g} ms, the top of the search")
            continue
        while hi - lo > 5e-5:
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if converges(sc, kind, mid) else (lo, mid)
        took = time.perf_counter() - start
        print(f"{kind:<13} converges up to T = {lo * 1e3:.2f} ms (not at {hi * 1e3:.2f} ms); "
              f"{took:.0f} s")  # fmt: skip
    print("T = 1 ms, 4096-count motor encoder, 0.01 rad/s velocity noise:")
    for kind in KINDS:
        sensors = rled.Sensors(sc.plant.drives.gear_ratio, counts_per_revolution=4096,
                               velocity_noise=0.01, seed=0)  # fmt: skip
        m = run(sc, kind, 1e-3, sensors)
        if m is None:
            print(f"{kind:<13} diverges")
            continue
        settle = " / ".join(f"{x:.2f}" for x in m.settling_time)
        final = " / ".join(f"{x:.1e}" for x in m.final_error)
        print(f"{kind:<13} converged {m.converged}, settling {settle} s, final error {final} rad")


if __name__ == "__main__":
    main()
