"""Compiled path against the SciPy reference path: one run, a Monte Carlo, and n joints.

Run by hand: ``python benchmarks/bench_compiled.py [--samples 1000]``.  Everything is
timed in this one process (and its worker pool), on the paper's Section 4 scenario, for
the compiled path under LSODA, under RODAS5P on the generic kernels (forward-difference
Jacobian), under Hairer-Wanner's RODAS on the generated kernels (issue 16; the default
before RODAS5P) and under RODAS5P on them (the default), against the reference path:

1. one 50 s run: the reference path (``solve_ivp`` LSODA, Python right-hand side) is the
   baseline; accuracy is max |q − q_ref| against a reference run at rtol 1e-11, on the
   nominal plant and on five plants of the ±10 % motor box;
2. ``montecarlo`` of N samples on 2 workers (CSV, metrics and all), compiled, against the
   reference path on 40 samples with the same 2 workers; accuracy of the compiled
   batch on ten perturbed samples against tight single references;
3. cost per simulated second for n = 2 (the paper's arm), 3 (tests/data/three_link.urdf)
   and 6 (the UR5 scenario), compiled and reference, at rtol 1e-8 and at 1e-6 (the
   tolerance that keeps the Section 4 run within 1e-6 rad), best of 3 (the reference
   path one run);
4. the sampled-data loop (T = 1 ms, 10 s, best of 3 after compiling): under a
   Rosenbrock method (generic or generated kernels) the loop compiled whole (regulator
   and plant); under LSODA the compiled plant in the Python loop (the path of issue
   16's baseline); on the reference path the Python plant;
5. a law in Python on the held plant's RODAS kernels (a 1 s voltage table played at
   10 kHz in the Python loop, as any law without a compiled whole form runs: one call
   of the shared ``loop`` entry a hold), best of 3: the kernels handed over as
   :class:`rled.sim.entries.Callback`, typed once, against the baseline of the raw
   cfuncs, which numba types again at every call;
6. a voltage table played (8 s at 10 kHz, the identification experiment's length),
   best of 3: compiled whole (the default) against the Python loop over the same held
   plant on the same kernels, and whether the states agree to the bit;
7. RODAS5P's iteration matrix W = I/(hγ) − J of the paper's loop (J its exact Jacobian
   along the Section 4 run), factored and solved six times as a step does: the
   structured LU written for its Jacobian's structure (:mod:`rled.sim.elimination`)
   against the dense LU with partial pivoting it replaced, and the largest difference
   of the solutions.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any

import numba
import numpy as np

import rled
from common import best_time, machine
from rled.analysis.identify.excitation import experiment
from rled.analysis.montecarlo.runner import BATCH
from rled.analysis.montecarlo.sampling import draw, sample_scenario, uncertain_parameters
from rled.control.playback import Playback
from rled.io.montecarlo import montecarlo
from rled.sim import elimination
from rled.sim.compiled import initial_states
from rled.sim.plan import CompiledPath, SampledPath, plan
from rled.sim.rodas import KernelSet, run_rodas
from rled.sim.tableaus import RODAS5P
from rled.sim.zoh import simulate_sampled

TIGHT = rled.SolverOptions(solver="reference", rtol=1e-11, atol=1e-13)
TOLERANCES = ((1e-6, 1e-6), (1e-8, 1e-10))
DATA = Path(__file__).parent.parent / "tests" / "data"


#: The paths timed, as (path, method, kernel): the reference path (the baseline), then
#: the compiled path under LSODA, RODAS5P on the generic kernels, RODAS and RODAS5P on the
#: generated ones.
PATHS = (
    ("reference", None, "generic"), ("compiled", "LSODA", "generic"),
    ("compiled", "RODAS5P", "generic"), ("compiled", "RODAS", "generated"),
    ("compiled", "RODAS5P", "generated"),
)  # fmt: skip


def with_solver(
    sc: rled.Scenario, solver: str, rtol: float, atol: float, method: str | None = None,
    kernel: str = "generated",
) -> rled.Scenario:  # fmt: skip
    options = replace(sc.solver, solver=solver, method=method, rtol=rtol, atol=atol,
                      kernel=kernel)  # fmt: skip
    return replace(sc, solver=options)


def label(path: str, method: str | None, kernel: str = "generic") -> str:
    if method is None:
        return path
    return f"{path}/{method}" + ("+gen" if kernel == "generated" else "")


def single_runs(sc: rled.Scenario) -> None:
    params = uncertain_parameters(sc)
    plants = [sc.plant] + [sample_scenario(sc, params, v).plant for v in draw(params, 5, seed=7)]
    refs = [
        rled.simulate(p, sc.controller, sc.initial_state, duration=sc.duration, solver=TIGHT)
        for p in plants
    ]
    print("\n1. one 50 s run (best of 3); error = max |q - q_ref| over nominal + 5 perturbed")
    print(
        f"{'rtol':>6} {'atol':>6} {'path':<19} {'time [ms]':>10} {'speed-up':>9} "
        f"{'error [rad]':>12}"
    )
    for rtol, atol in TOLERANCES:
        times = {}
        for path, method, kernel in PATHS:
            s = with_solver(sc, path, rtol, atol, method, kernel)
            times[label(path, method, kernel)] = best_time(s.simulate)
            err = max(
                np.abs(replace(s, plant=p).simulate().q - r.q).max()
                for p, r in zip(plants, refs, strict=True)
            )
            name = label(path, method, kernel)
            ratio = times["reference"] / times[name]
            print(
                f"{rtol:>6.0e} {atol:>6.0e} {name:<19} {1e3 * times[name]:>10.2f} "
                f"{ratio:>8.1f}x {err:>12.2e}"
            )


def monte_carlo(sc: rled.Scenario, samples: int) -> None:
    print(f"\n2. montecarlo on 2 workers (batches of {BATCH} on the compiled path)")
    print(f"{'rtol':>6} {'atol':>6} {'path':<19} {'samples':>8} {'runs/s':>8} {'speed-up':>9}")
    params = uncertain_parameters(sc)
    for rtol, atol in TOLERANCES:
        rate = {}
        for path, method, kernel in PATHS:
            n = 40 if path == "reference" else samples
            s = with_solver(sc, path, rtol, atol, method, kernel)
            name = label(path, method, kernel)
            with tempfile.TemporaryDirectory() as tmp:
                start = time.perf_counter()
                montecarlo(s, samples=n, seed=1, out=Path(tmp) / "mc", workers=2)
                rate[name] = n / (time.perf_counter() - start)
            print(
                f"{rtol:>6.0e} {atol:>6.0e} {name:<19} {n:>8} {rate[name]:>8.1f} "
                f"{rate[name] / rate['reference']:>8.1f}x"
            )
        # accuracy of a compiled batch on perturbed plants, against tight references
        values = draw(params, BATCH, seed=1)
        plants = [sample_scenario(sc, params, v).plant for v in values]
        opts = rled.SolverOptions(method="RODAS5P", rtol=rtol, atol=atol)
        runs = rled.simulate_many(
            plants, [sc.controller] * BATCH, sc.initial_state, duration=sc.duration, solver=opts
        ).outcomes()
        err = 0.0
        for p, r in list(zip(plants, runs, strict=True))[:10]:
            ref = rled.simulate(
                p, sc.controller, sc.initial_state, duration=sc.duration, solver=TIGHT
            )
            assert isinstance(r, rled.Trajectory)
            err = max(err, float(np.abs(r.q - ref.q).max()))
        print(
            f"{'':>6} {'':>6} RODAS5P+gen batch: max |q - q_ref| on 10 perturbed samples "
            f"{err:.2e} rad"
        )


def scenario_n(n: int, urdf: Path) -> rled.Scenario:
    def row(v: float) -> str:
        return "[" + ", ".join([str(v)] * n) + "]"

    text = f"""
title = "{n} joints"
[robot]
model = "urdf"
path = "{urdf}"
[motors]
torque_constant = {row(0.382)}
resistance = {row(1.2)}
inductance = {row(4.6e-3)}
rotor_inertia = {row(12.43e-4)}
gear_ratio = {row(15.0)}
[controller]
KP = {row(200.0)}
KD = {row(250.0)}
KV = {row(90.0)}
Gamma = 500.0
A = {row(110.0)}
B = {row(19.0)}
epsilon = 0.27
q_desired = {row(0.3)}
[simulation]
duration = 10.0
"""
    return rled.parse_scenario(text, name=f"n{n}")


def joints() -> None:
    cases = [
        (2, "paper (closed form)", rled.load_scenario("paper")),
        (3, "tests/data/three_link.urdf", scenario_n(3, DATA / "three_link.urdf")),
        (6, "UR5 (scenario ur5)", rled.load_scenario("ur5")),
    ]
    for rtol, atol in reversed(TOLERANCES):
        print(f"\n3. cost per simulated second, rtol {rtol:g} (10 s runs, best of 3)")
        print(f"{'n':>2} {'robot':<28} {'RODAS5P+gen':>11} {'RODAS+gen':>10} "
              f"{'RODAS5P':>8} {'LSODA':>8} {'reference':>10} [ms per simulated s]")  # fmt: skip
        for n, name, sc in cases:
            sc = replace(sc, duration=10.0)
            t = [best_time(with_solver(sc, path, rtol, atol, method, kernel).simulate,
                           repeat=1 if path == "reference" else 3)
                 for path, method, kernel in PATHS]  # fmt: skip
            t_r, t_l, t_c, t_4, t_g = (1e3 * x / 10.0 for x in t)
            print(f"{n:>2} {name:<28} {t_g:>11.2f} {t_4:>10.2f} {t_c:>8.2f} {t_l:>8.2f} "
                  f"{t_r:>10.1f}")  # fmt: skip


def sampled() -> None:
    print("\n4. sampled-data loop, T = 1 ms, 10 s (zero-order hold, one integration per sample)")
    text = (
        rled.embedded_scenarios()["paper"]
        .replace("epsilon = 0.27", "epsilon = 0.27\nsample_time = 0.001")
        .replace("duration = 50.0", "duration = 10.0")
    )
    sc = rled.parse_scenario(text, name="sampled")
    times = {}
    for path, method, kernel in PATHS:
        name = label(path, method, kernel)
        s = with_solver(sc, path, 1e-8, 1e-10, method, kernel)
        if path == "compiled":
            plan([s.plant], [s.law()], s.solver).warm()  # compiled or loaded, not timed
        times[name] = best_time(s.simulate, repeat=3)
        print(f"{name:<18} {times[name]:>7.3f} s  {times['reference'] / times[name]:>5.1f}x")


def _table_runs(T: float, duration: float) -> tuple[Callable[[], rled.Trajectory], ...]:
    """A voltage table of ``duration`` at 1/T played on the paper's arm, as ``rled
    experiment`` designs it: the run compiled whole (the default), and the run in the
    Python loop over the same held plant on the same RODAS kernels."""
    sc = rled.load_scenario("paper")
    table = experiment(sc, sample_time=T, duration=duration, amplitude=20.0, seed=3).voltages
    law = Playback(voltages=table, sample_time=T)
    path = plan([sc.plant], [law], sc.solver)
    assert isinstance(path, SampledPath) and path.held == "whole"
    kw = dict(duration=duration - T, output_interval=T, options=sc.solver, sensors=None)

    def whole() -> rled.Trajectory:
        return simulate_sampled(sc.plant, law, sc.initial_state, held=path.holds[0], **kw)

    def python() -> rled.Trajectory:
        return simulate_sampled(sc.plant, law, sc.initial_state,
                                held=replace(path.holds[0], whole=False), **kw)  # fmt: skip

    return whole, python


def python_loop() -> None:
    print("\n5. a law in Python (1 s of a voltage table at 10 kHz), one loop call a hold")
    _, run = _table_runs(1e-4, 1.0)
    first = run()  # compiled or loaded, not timed
    typed = best_time(run, repeat=3)
    wrapped = KernelSet.callbacks

    def raw_cfuncs(self: KernelSet) -> tuple[object, ...]:  # the baseline
        kern = self.module.callbacks()
        lu = self.linear.callbacks()
        return (*(c.cfunc for c in kern[:3]), kern[3], *(c.cfunc for c in lu))

    KernelSet.callbacks = property(raw_cfuncs)  # type: ignore[method-assign, assignment]
    try:
        raw = best_time(run, repeat=3)
        same = np.array_equal(run().q, first.q)
    finally:
        KernelSet.callbacks = wrapped  # type: ignore[method-assign]
    print(
        f"typed once (Callback) {typed:>7.3f} s   raw cfuncs {raw:>7.3f} s   "
        f"{raw / typed:.1f}x   same run: {same}"
    )


def played() -> None:
    print("\n6. a voltage table played (8 s at 10 kHz, as rled experiment designs one)")
    whole, python = _table_runs(1e-4, 8.0)
    first = whole()  # compiled or loaded, not timed
    fast = best_time(whole, repeat=3)
    slow = best_time(python, repeat=3)
    same = np.array_equal(python().q, first.q)
    print(
        f"compiled whole {fast:>7.3f} s   Python loop {slow:>7.3f} s   "
        f"{slow / fast:.1f}x   same states: {same}"
    )


@numba.njit
def _lu_steps(W: np.ndarray, factor: Any, solve: Any, structured: bool, N: int) -> np.ndarray:
    """N factorisations of W, six solves each, by the structured callbacks or densely."""
    w = W.shape[0]
    a, rec, piv, b = np.empty((w, w)), np.empty(w), np.empty(w, dtype=np.int64), np.ones(w)
    for r in range(N):
        a[:] = W
        if structured:
            factor(a.ctypes, rec.ctypes)  # W's factors in place
        else:
            elimination.dense_factor(a, piv)
        for _ in range(6):
            b[r % w] += 1.0
            if structured:
                solve(a.ctypes, rec.ctypes, b.ctypes)
            else:
                elimination.dense_solve(a, piv, b)
    return b


def linear_algebra() -> None:
    print("\n7. W = I/(h gamma) - J of the paper's loop: one LU and six solves")
    sc = rled.load_scenario("paper")
    path = plan([sc.plant], [sc.controller], sc.solver)
    assert isinstance(path, CompiledPath)
    model, kernels = path.model, path.kernels
    t_eval = np.linspace(0.0, sc.duration, 5001)
    y0 = initial_states(model, np.asarray(sc.initial_state, dtype=float))
    run = run_rodas(model.params, model.ints, y0, t_eval, sc.solver, kernels, RODAS5P)
    states = np.concatenate([run.current[0], run.q[0], run.dq[0],
                             run.controller_states["states"][0]], axis=1)  # fmt: skip
    factor, solve = kernels.linear.callbacks()
    for t, h in ((0.01, 1e-3), (20.0, 1.0)):
        y = states[int(np.searchsorted(t_eval, t))]
        J = np.empty((model.width, model.width))
        kernels.module.jacobian(y, model.params[0].copy(), J)
        W = np.eye(model.width) / (h * RODAS5P.gamma) - J
        x, took = {}, {}
        for structured in (False, True):
            _lu_steps(W, factor, solve, structured, 10)
            start = time.perf_counter()
            _lu_steps(W, factor, solve, structured, 100_000)
            took[structured] = (time.perf_counter() - start) / 1e5
            x[structured] = _lu_steps(W, factor, solve, structured, 1)
        diff = float(np.abs(x[True] - x[False]).max() / np.abs(x[False]).max())
        print(f"t = {t:>5} s, h = {h:g} s: dense {1e9 * took[False]:>6.0f} ns, structured "
              f"{1e9 * took[True]:>6.0f} ns, {took[False] / took[True]:.1f}x, "
              f"solutions differ by {diff:.1e} (relative)")  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--samples", type=int, default=1000)
    parser.add_argument(
        "--only",
        choices=("single", "montecarlo", "joints", "sampled", "python_loop", "played", "lu"),
    )
    args = parser.parse_args()
    print(machine())
    if args.only is not None:
        sections = {"single": lambda: single_runs(rled.load_scenario("paper")),
                    "montecarlo": lambda: monte_carlo(rled.load_scenario("paper"), args.samples),
                    "joints": joints, "sampled": sampled,
                    "python_loop": python_loop, "played": played,
                    "lu": linear_algebra}  # fmt: skip
        sections[args.only]()
        return
    sc = rled.load_scenario("paper")
    for path, method, kernel in PATHS[1:]:
        options = replace(sc.solver, method=method, kernel=kernel)
        took = plan([sc.plant], [sc.controller], options).warm()
        print(f"compile or cache load for {label(path, method, kernel)}: {took:.2f} s")
    single_runs(sc)
    monte_carlo(sc, args.samples)
    joints()
    sampled()
    python_loop()
    played()
    linear_algebra()


if __name__ == "__main__":
    main()
