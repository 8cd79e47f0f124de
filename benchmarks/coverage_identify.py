"""Coverage of ``rled identify``'s motor box on the logs people have (the identification
issue's matrix): {multisine from ``rled experiment``, closed-loop step under Proposition 1,
closed-loop step under PD + g} x {10 kHz, 1 kHz, 500 Hz} x {white noise, a 4096-count
encoder}.

Each seed draws its own true plant (R, L, K_a of each joint uniform within ±5 % of the
paper's motors, K_e = K_a), simulates the three experiments on it (8 s each; the
multisine table designed on the nominal scenario at each rate and played held; the
closed loops logged at 10 kHz and decimated), adds the cell's sensor errors (10 mA of
current noise in both; 2e-5 rad of white position noise, or a 4096-count motor encoder
behind the 15:1 gear), and identifies with the defaults (99 % simultaneous box,
``--inter-sample auto``).  Per cell: the share of seeds whose box holds all six true
values, the share refused (``identify`` writes no box: a fit the residuals refute, or a
log it cannot use), the share warned (position noise over 20 % of the residual, or
residuals that fail the whiteness test), and the largest mean relative error of L, R
and K_b.

Run by hand: ``python benchmarks/coverage_identify.py --seeds 20`` (2 workers; about 25
minutes on this machine).  Not a speed benchmark: it measures what the intervals are
worth.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import replace
from multiprocessing import Pool

import numpy as np

import rled
from common import machine
from rled.analysis.identify.excitation import experiment
from rled.analysis.identify.log import Log
from rled.analysis.identify.motor import identify_motors
from rled.cli.identify import MISFIT_LAG1, POSITION_NOISE_WARNING
from rled.control.playback import Playback

RATES = (10_000, 1_000, 500)
EXPERIMENTS = ("multisine", "proposition1", "pd_gravity")
NOISES = ("white", "encoder")
GEAR, COUNTS, CURRENT_NOISE, POSITION_NOISE = 15.0, 4096, 0.01, 2e-5


def true_scenario(seed: int) -> rled.Scenario:
    paper = rled.load_scenario("paper")
    rng = np.random.default_rng(10_000 + seed)
    d = paper.plant.drives
    f = rng.uniform(0.95, 1.05, size=(3, d.n))
    ka = d.torque_constant * f[2]
    drives = replace(d, resistance=d.resistance * f[0], inductance=d.inductance * f[1],
                     torque_constant=ka, back_emf_constant=ka)  # fmt: skip
    return replace(paper, plant=replace(paper.plant, drives=drives))


def logs(seed: int) -> dict[tuple[str, int], rled.Trajectory]:
    true = true_scenario(seed)
    nominal = rled.load_scenario("paper")
    out: dict[tuple[str, int], rled.Trajectory] = {}
    for rate in RATES:
        T = 1.0 / rate
        ex = experiment(nominal, sample_time=T, duration=8.0, amplitude=20.0, seed=seed)
        law = Playback(voltages=ex.voltages, sample_time=T)
        out["multisine", rate] = rled.simulate(
            true.plant, law, true.initial_state, duration=8.0 - T, output_interval=T,
            solver=true.solver,
        )  # fmt: skip
    for kind in ("proposition1", "pd_gravity"):
        law = true.controller if kind == "proposition1" else true.regulator(kind)
        fine = rled.simulate(true.plant, law, true.initial_state, duration=8.0,
                             output_interval=1.0 / RATES[0], solver=true.solver)  # fmt: skip
        for rate in RATES:
            out[kind, rate] = _every(fine, RATES[0] // rate)
    return out


def _every(traj: rled.Trajectory, k: int) -> rled.Trajectory:
    return replace(traj, t=traj.t[::k], q=traj.q[::k], dq=traj.dq[::k],
                   current=traj.current[::k], voltage=traj.voltage[::k],
                   controller_states={}, peaks=None)  # fmt: skip


def measure(traj: rled.Trajectory, noise: str, rng: np.random.Generator) -> Log:
    if noise == "white":
        q = traj.q + rng.normal(0.0, POSITION_NOISE, traj.q.shape)
    else:
        step = 2 * np.pi / (COUNTS * GEAR)
        q = np.round(traj.q / step) * step
    i = traj.current + rng.normal(0.0, CURRENT_NOISE, traj.current.shape)
    return Log(t=traj.t, q=q, u=traj.voltage, i=i, dq=None, source="simulated")


def one_seed(seed: int) -> list[dict[str, object]]:
    true = true_scenario(seed).plant.drives
    exact = np.array([true.inductance, true.resistance, true.Kb]).T  # (n, 3)
    rows = []
    for (kind, rate), traj in logs(seed).items():
        for noise in NOISES:
            rng = np.random.default_rng(seed * 7919 + rate + len(noise))
            row: dict[str, object] = {"experiment": kind, "rate": rate, "noise": noise}
            try:
                fit = identify_motors(measure(traj, noise, rng))
            except rled.RLEDError as exc:
                rows.append(row | {"refused": True, "why": str(exc)[:80]})
                continue
            if any(abs(f.residual_lag1) > MISFIT_LAG1 for f in fit.joints):
                rows.append(row | {"refused": True, "why": "residuals refute the fit"})
                continue
            lo = np.array([f.lo for f in fit.joints])
            hi = np.array([f.hi for f in fit.joints])
            est = np.array([[f.inductance, f.resistance, f.back_emf] for f in fit.joints])
            rows.append(row | {
                "refused": False, "covered": bool(np.all((lo <= exact) & (exact <= hi))),
                "warned": any(f.position_noise_share > POSITION_NOISE_WARNING
                              or f.covariance == "hac" for f in fit.joints),
                "error": ((est - exact) / exact).tolist(),
                "half_width": ((hi - lo) / 2 / exact).tolist(),
            })  # fmt: skip
    return rows


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--json", default=None, help="also write every row to this file")
    args = parser.parse_args()
    with Pool(args.workers) as pool:
        rows = [r for chunk in pool.imap_unordered(one_seed, range(args.seeds)) for r in chunk]
    print(f"{machine()}; {args.seeds} seeds per cell, 99 % simultaneous box")
    print(
        "| log | rate | sensors | box holds all 6 | refused | warned | largest mean error "
        "(L, R, K_b) | mean half-width (L, R, K_b) |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for kind in EXPERIMENTS:
        for rate in RATES:
            for noise in NOISES:
                cell = [r for r in rows if (r["experiment"], r["rate"], r["noise"])
                        == (kind, rate, noise)]  # fmt: skip
                kept = [r for r in cell if not r["refused"]]
                covered = sum(bool(r["covered"]) for r in kept)
                warned = sum(bool(r["warned"]) for r in kept)
                refused = len(cell) - len(kept)
                if kept:
                    err = np.abs(np.mean([r["error"] for r in kept], axis=0)).max(axis=0)
                    hw = np.mean([r["half_width"] for r in kept], axis=(0, 1))
                    e = ", ".join(f"{100 * x:.2g} %" for x in err)
                    h = ", ".join(f"{100 * x:.2g} %" for x in hw)
                else:
                    e = h = "-"
                print(
                    f"| {kind} | {rate / 1000:g} kHz | {noise} | {covered} of {len(kept)} | "
                    f"{refused} of {len(cell)} | {warned} of {len(kept)} | {e} | {h} |"
                )
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
