"""The fastest Proposition 1 gains a plain search finds on the Section 4 arm, no
certificate: what ``rled check --certificate computed`` is asked to certify (issue 31).

Differential evolution (SciPy, seed 1, population 8 × 12, 40 generations) over K̄_P,
K̄_V, a, b (log scale), K̄_D (either sign), one Γ for every column and ε, minimising the
worst 2 % settling time over the nominal plant and four plants of the ±10 % motor box
(2 s runs on the compiled path), plus 0.05 s per volt of peak |u| above 160 V.  The
result went into ``src/rled/scenarios/paper-fast.toml`` (about 12 minutes on this
machine).

    python benchmarks/plain_search.py
"""

from __future__ import annotations

import json
import time
from dataclasses import replace

import numpy as np
from scipy.optimize import differential_evolution

import rled
from common import machine
from rled.analysis.montecarlo.sampling import draw, sample_scenario, uncertain_parameters
from rled.sim.api import summarise_many

SUPPLY = 160.0  # V


def main() -> None:
    print(machine())
    sc = rled.load_scenario("paper")
    params = uncertain_parameters(sc)
    plants = [sc.plant] + [sample_scenario(sc, params, v).plant for v in draw(params, 4, seed=4)]
    c0 = sc.controller

    def gains(x: np.ndarray) -> rled.Proposition1:
        return replace(c0, KP=10 ** x[0:2], KD=x[2:4], KV=10 ** x[4:6], A=10 ** x[6:8],
                       B=10 ** x[8:10], Gamma=np.full(c0.Gamma.size, 10 ** x[10]),
                       epsilon=float(10 ** x[11]))  # fmt: skip

    def cost(xs: np.ndarray) -> np.ndarray:
        count = xs.shape[1]
        laws = [gains(xs[:, s]) for s in range(count)]
        found = summarise_many([p for _ in laws for p in plants], [c for c in laws for _ in plants],
                               sc.initial_state, q_desired=c0.q_desired, band=0.02,
                               duration=2.0, output_interval=0.004)  # fmt: skip
        settle = found.rows[:, 1, :].reshape(count, len(plants), -1)
        peak = found.peak_voltage.reshape(count, len(plants), -1)
        settle = np.where(np.isfinite(settle) & np.isfinite(peak), settle, 10.0)
        excess = np.nan_to_num(np.maximum(peak.max(axis=(1, 2)) - SUPPLY, 0.0), nan=1e3)
        return np.asarray(settle.max(axis=(1, 2)) + 0.05 * excess)

    bounds = ([(0, 2.5)] * 2 + [(-300, 300)] * 2 + [(0, 2.3)] * 2 + [(0, 2.5)] * 2
              + [(-1.3, 1.7)] * 2 + [(0, 3)] + [(-1.3, 1.3)])  # fmt: skip
    start = time.perf_counter()
    res = differential_evolution(cost, bounds, vectorized=True, updating="deferred", popsize=8,
                                 maxiter=40, seed=1, polish=False, tol=1e-8)  # fmt: skip
    g = gains(res.x)
    print(f"{time.perf_counter() - start:.0f} s; worst settling + penalty {res.fun:.3f} s")
    names = ("KP", "KD", "KV", "A", "B", "Gamma", "epsilon")
    print(json.dumps({k: np.atleast_1d(getattr(g, k)).tolist() for k in names}))


if __name__ == "__main__":
    main()
