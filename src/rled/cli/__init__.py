"""The ``rled`` command: parse arguments, build the scenario, call the library, report.

Bad input of any kind ends with one line on stderr and exit status 2; argument
parsing uses :mod:`argparse` (standard library), made to print that one line too.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
import tomllib
import warnings
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, NoReturn

import numpy as np

from rled.control.protocol import Controller
from rled.control.baselines.torque import KINDS
from rled.core.errors import RLEDError, RLEDWarning, SimulationError
from rled.sim.trajectory import (
    Trajectory,
    atomic_write,
    metrics,
    saturation_fraction,
    summary_dict,
    write_csv,
    write_summary,
)
from rled.io.scenario.build import (
    DEFAULT_SCENARIO,
    Scenario,
    embedded_scenarios,
    load_scenario,
    scenario_toml,
)
from rled.sim.reference import SOLVERS
from rled.core.validation import FloatArray

if TYPE_CHECKING:
    from rled.analysis.certify.check import CheckReport
    from rled.analysis.certify.uncertainty import Uncertainty


class _Parser(argparse.ArgumentParser):
    """argparse that reports a usage error in one line (exit status 2)."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")


def _add_scenario(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "scenario",
        nargs="?",
        default=DEFAULT_SCENARIO,
        help=f"TOML file or embedded scenario name (default: {DEFAULT_SCENARIO})",
    )


def _add_solver(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--solver",
        choices=SOLVERS,
        default=None,
        help="simulation path for Proposition 1's loop, continuous or sampled "
        "(default: the scenario's simulation.solver, itself 'compiled' by default)",
    )


def _load(args: argparse.Namespace) -> Scenario:
    """The scenario named on the command line, with ``--solver`` applied and the
    compiled kernels made ready (their compile or cache-load time reported apart)."""
    sc = load_scenario(args.scenario)
    if getattr(args, "solver", None) is not None:
        sc = replace(sc, solver=replace(sc.solver, solver=args.solver))
    if sc.solver.solver == "compiled":
        from rled.sim.compiled import compile_kernels

        print(f"compiled path ready in {compile_kernels():.2f} s (numba, cached on disk)")
    return sc


def _parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="rled",
        description="Rigid-link electrically-driven robots: "
        "model, regulate (Proposition 1) and simulate.",
    )
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    run = sub.add_parser("run", help="simulate a scenario and write its results")
    _add_scenario(run)
    _add_solver(run)
    run.add_argument(
        "--out", type=Path, default=None, help="output folder (default: rled-out/<scenario>/)"
    )
    run.add_argument("--no-figure", action="store_true", help="skip figure.png")
    run.add_argument(
        "--lyapunov",
        action="store_true",
        help="add W (24), dW and bound27 (27) columns and check dW <= bound27",
    )
    chk = sub.add_parser(
        "check",
        help="check every stability condition of Proposition 1 "
        "(worst case over the scenario's uncertainty)",
    )
    _add_scenario(chk)
    chk.add_argument("--json", action="store_true", help="print the report as JSON")
    tun = sub.add_parser(
        "tune",
        help="search gains certified over the uncertainty box that "
        "settle fastest within a voltage limit",
    )
    _add_scenario(tun)
    _add_solver(tun)
    tun.add_argument(
        "--radius",
        type=float,
        default=None,
        help="radius r of condition (30) (default: the scenario's design.radius)",
    )
    tun.add_argument(
        "--umax",
        type=float,
        default=None,
        help="largest peak |u| [V] (default: the peak of the scenario's own gains)",
    )
    tun.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    tun.add_argument(
        "--generations",
        type=int,
        default=300,
        help="differential-evolution generations of the search (default 300)",
    )
    tun.add_argument(
        "--out",
        type=Path,
        default=None,
        help="where to write the tuned scenario (default: rled-out/<scenario>/tuned.toml)",
    )
    cmp = sub.add_parser(
        "compare", help="run Proposition 1 and the baselines on the same plant from the same state"
    )
    _add_scenario(cmp)
    _add_solver(cmp)
    cmp.add_argument(
        "--controllers",
        default=",".join(KINDS),
        help=f"comma-separated kinds (default: {','.join(KINDS)})",
    )
    cmp.add_argument(
        "--out",
        type=Path,
        default=None,
        help="output folder (default: rled-out/<scenario>/compare/)",
    )
    mc = sub.add_parser(
        "montecarlo", help="simulate plants drawn in the scenario's uncertainty box"
    )
    _add_scenario(mc)
    _add_solver(mc)
    mc.add_argument("--samples", type=int, required=True, help="number of plants N")
    mc.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    mc.add_argument(
        "--out",
        type=Path,
        default=None,
        help="output folder (default: rled-out/<scenario>/montecarlo/)",
    )
    mc.add_argument("--resume", action="store_true", help="complete an interrupted run")
    mc.add_argument(
        "--scheduler",
        default=None,
        help="address of a dask.distributed scheduler to run the chunks on",
    )
    mc.add_argument(
        "--workers",
        type=int,
        default=min(2, os.cpu_count() or 1),
        help="local worker processes without --scheduler (default: up to 2)",
    )
    show = sub.add_parser("scenario", help="list embedded scenarios, or print one as TOML")
    show.add_argument("name", nargs="?", help="embedded scenario to print")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``rled`` command; returns the exit status."""
    args = _parser().parse_args(argv)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            commands = {
                "run": _run,
                "check": _check,
                "tune": _tune,
                "compare": _compare,
                "montecarlo": _montecarlo,
                "scenario": _scenario,
            }
            status = commands[args.command](args)
        except RLEDError as exc:
            _print_warnings(caught)
            print(f"rled {args.command}: error: {exc}", file=sys.stderr)
            return 2
    _print_warnings(caught)
    return status


def _print_warnings(caught: list[warnings.WarningMessage]) -> None:
    for w in caught:
        print(f"rled: warning: {w.message}", file=sys.stderr)


def _run(args: argparse.Namespace) -> int:
    sc = _load(args)
    out = args.out if args.out is not None else Path("rled-out") / sc.name
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise RLEDError(f"--out {out}: cannot create the folder ({exc.strerror})") from None
    q_d = sc.controller.q_desired
    controller: Controller | None = None
    if args.lyapunov:
        _only_proposition1(sc, "--lyapunov")
    if args.lyapunov and sc.sample_time is not None:
        raise RLEDError(
            "--lyapunov needs the continuous-time regulator; the scenario sets "
            "controller.sample_time"
        )
    if args.lyapunov:
        from rled.analysis.certify.lyapunov import with_proof_states

        controller = with_proof_states(sc.plant, sc.controller, sc.initial_state)
    start = time.perf_counter()
    traj = _simulate(sc) if controller is None else sc.simulate(controller)
    elapsed = time.perf_counter() - start
    m = metrics(traj, q_d)
    print(f"{sc.title}")
    print(
        f"simulated {sc.duration:g} s in {elapsed:.2f} s "
        f"({traj.solver.method}, rtol {traj.solver.rtol:g}, {traj.solver.nfev} evaluations)"
    )
    print(
        f"{'joint':>5} {'final |error| [rad]':>20} {'2% settling [s]':>16} "
        f"{'peak |u| [V]':>13} {'peak |i| [A]':>13}"
    )
    for j in range(traj.n):
        ts = m.settling_time[j]
        ts_text = f"{ts:.2f}" if ts != float("inf") else "not settled"
        print(
            f"{j + 1:>5} {m.final_error[j]:>20.3e} {ts_text:>16} "
            f"{m.peak_voltage[j]:>13.2f} {m.peak_current[j]:>13.2f}"
        )
    print(f"converged: {'yes' if m.converged else 'no'}")
    extra = _lyapunov_columns(sc, traj) if args.lyapunov else None
    write_csv(traj, out / "trajectory.csv", extra)
    write_summary(m, out / "summary.json")
    written = ["trajectory.csv", "summary.json"]
    if not args.no_figure:
        from rled.io.plots import response_figure

        fig = response_figure(traj, q_d, title=sc.title)
        atomic_write(
            out / "figure.png", lambda f: fig.savefig(f, format="png", dpi=110), binary=True
        )
        written.append("figure.png")
    print(f"wrote {', '.join(str(out / w) for w in written)}")
    return 0


def _simulate(sc: Scenario) -> Trajectory:
    """The scenario's own run, with a progress bar when it is a (long) sampled one."""
    if sc.sample_time is None:
        return sc.simulate()
    from tqdm import tqdm

    with tqdm(total=1, desc="simulate", unit="step", file=sys.stderr, disable=None) as bar:

        def progress(done: int, total: int) -> None:
            bar.total = total
            bar.update(done - bar.n)

        return sc.simulate(progress=progress)


def _lyapunov_columns(sc: Scenario, traj: Trajectory) -> dict[str, FloatArray]:
    """W, dW, bound27 along the run, with a report of every sample where dW > bound27."""
    from rled.analysis.certify.lyapunov import Lyapunov

    v = Lyapunov.of(sc.plant, sc.controller, sc.bound_norm).along(traj)
    bad = np.flatnonzero(v.dW > v.bound27)
    if bad.size == 0:
        print(
            f"Lyapunov: dW <= bound27 (27) at all {traj.t.size} samples; "
            f"W from {v.W[0]:.4g} to {v.W[-1]:.4g}"
        )
    else:
        k = int(bad[0])
        print(
            f"Lyapunov: dW > bound27 at {bad.size} of {traj.t.size} samples; first at "
            f"t = {traj.t[k]:g} s: dW = {v.dW[k]:.6g}, bound27 = {v.bound27[k]:.6g}, "
            f"q = {traj.q[k].tolist()}, dq = {traj.dq[k].tolist()}, "
            f"i = {traj.current[k].tolist()}"
        )
    return {"W": v.W, "dW": v.dW, "bound27": v.bound27}


def _check(args: argparse.Namespace) -> int:
    from rled.analysis.certify.check import check, report_dict

    sc = load_scenario(args.scenario)
    _only_proposition1(sc, "rled check")
    rep = check(
        sc.plant, sc.controller, sc.initial_state, uncertainty=sc.uncertainty, radius=sc.radius,
        bound_norm=sc.bound_norm,
    )  # fmt: skip
    if sc.sample_time is not None:
        warnings.warn(
            "the certificate is for the continuous-time regulator; the sampled loop "
            "(controller.sample_time) is not covered by the proof",
            RLEDWarning,
            stacklevel=1,
        )
    if sc.plant.voltage_limit is not None:
        fraction = saturation_fraction(_simulate(sc), sc.plant.voltage_limit)
        for j in np.flatnonzero(fraction > 0):
            warnings.warn(
                f"the scenario's run saturates motors.voltage_limit on joint {j + 1} "
                f"({100 * fraction[j]:.2g} % of the samples); the proof of Proposition 1 "
                "does not cover saturation",
                RLEDWarning,
                stacklevel=1,
            )
    if args.json:
        print(json.dumps(report_dict(rep), indent=2))
        return 0 if rep.all_hold else 1
    print(sc.title)
    _print_check(rep, sc.uncertainty)
    return 0 if rep.all_hold else 1


def _print_check(rep: CheckReport, unc: Uncertainty) -> None:
    """The check table, derived matrices, certificate and verdict."""
    b = rep.bounds
    print(f"uncertainty: motors ±{100 * unc.motors:g} %, robot ±{100 * unc.robot:g} %")
    print(f"method: {rep.method}")
    print(
        f"robot bounds: k_g = {b.k_g:.5g}, k_c = {b.k_c:.5g}, d_m = {b.d_m:.5g}, d_M = {b.d_M:.5g}"
    )
    print(f"\n{'id':<7} {'condition':<66} {'lhs':>11} {'rhs':>11} {'margin':>8}  holds")
    for c in rep.conditions:
        margin = "" if c.margin is None else f"{c.margin:.3f}"
        print(
            f"{c.id:<7} {c.words:<66} {c.lhs:>11.5g} {c.rhs:>11.5g} {margin:>8}  "
            f"{'yes' if c.holds else 'NO'}"
        )
    print("\nderived (per joint, [lo, hi] over the box):")
    d = rep.derived
    for name in ("Psi", "F1", "F2", "F3", "F4", "Kv", "KP_low", "KD_low", "KP_prime", "KD"):
        iv = getattr(d, name)
        cells = "  ".join(f"[{lo:.5g}, {hi:.5g}]" for lo, hi in zip(iv.lo, iv.hi, strict=True))
        print(f"  {name:<9} {cells}")
    ini = rep.initial
    print(f"\ncertified radius (30): {rep.radius:.5g} (design radius r = {rep.design_radius:g})")
    print(
        f"initial error state: |x(0)| = {ini.norm:.4g} (worst over the box {ini.norm_worst:.4g}; "
        f"with theta_bar instead of theta*: {ini.norm_effective:.4g}): "
        f"{'covered' if rep.covered else 'NOT covered'} by the certificate"
    )
    for v in rep.violations:
        print(f"error: {v}")
    failing = [c.id for c in rep.conditions if not c.holds]
    print(
        f"all conditions hold: {'yes' if rep.all_hold else 'no'}"
        + (f" (failing: {', '.join(failing)})" if failing else "")
    )


def _tune(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from rled.analysis.certify.check import check
    from rled.analysis.tune import TuneSettings, tune

    sc = _load(args)
    _only_proposition1(sc, "rled tune")
    if sc.sample_time is not None:
        warnings.warn(
            "rled tune designs and simulates the continuous-time regulator; the "
            "scenario's controller.sample_time is kept in the written file but not "
            "used by the search",
            RLEDWarning,
            stacklevel=1,
        )
    # validate every option before the slow part (umax is checked again once known)
    settings = TuneSettings(
        umax=args.umax if args.umax is not None else 1.0,
        radius=args.radius if args.radius is not None else sc.radius,
        seed=args.seed,
        generations=args.generations,
        solver=sc.solver.solver,
        bound_norm=sc.bound_norm,
    )
    base = sc.simulate()
    base_m = metrics(base, sc.controller.q_desired)
    umax = args.umax if args.umax is not None else float(base_m.peak_voltage.max())
    settings = replace(settings, umax=umax)
    out = args.out if args.out is not None else Path("rled-out") / sc.name / "tuned.toml"
    bars: dict[str, tqdm] = {}  # type: ignore[type-arg]

    def progress(stage: str, done: int, total: int) -> None:
        if stage not in bars:
            bars[stage] = tqdm(
                total=total,
                desc=f"{stage:<8}",
                unit="step",
                leave=True,
                file=sys.stderr,
                disable=None,
            )
        bars[stage].update(done - bars[stage].n)

    start = time.perf_counter()
    try:
        res = tune(
            sc.plant,
            sc.controller,
            sc.initial_state,
            duration=sc.duration,
            uncertainty=sc.uncertainty,
            settings=settings,
            progress=progress,
        )
    finally:
        for bar in bars.values():
            bar.close()
    elapsed = time.perf_counter() - start
    c = res.controller
    # the winner, re-simulated with the scenario's own solver settings
    run = sc.simulate(c)
    m = metrics(run, c.q_desired)
    rep = check(
        sc.plant, c, sc.initial_state, uncertainty=sc.uncertainty, radius=settings.radius,
        bound_norm=sc.bound_norm,
    )  # fmt: skip
    title = f"{sc.title} [gains from rled tune, seed {settings.seed}, umax {umax:g} V]"
    text = scenario_toml(sc, controller=c, title=title)
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise RLEDError(f"--out {out}: cannot create the folder ({exc.strerror})") from None
    atomic_write(out, lambda f: f.write(text))
    print(title)
    _print_check(rep, sc.uncertainty)
    print(
        f"\nsearch: {elapsed:.1f} s, {res.candidates_checked} candidate gain sets checked, "
        f"{res.simulations} simulated; slowest linearised decay rate {res.decay_rate:.4g} 1/s"
    )
    fmt = "  ".join
    print(f"{'':<10} {'2% settling [s]':>24} {'peak |u| [V]':>24}")
    for name, mm in (("original", base_m), ("tuned", m)):
        print(
            f"{name:<10} {fmt(f'{v:.2f}' for v in mm.settling_time):>24} "
            f"{fmt(f'{v:.1f}' for v in mm.peak_voltage):>24}"
        )
    print(_settling_comparison(float(base_m.settling_time.max()), float(m.settling_time.max())))
    for key in ("KP", "KD", "KV", "Gamma", "A", "B"):
        print(f"  {key:<6} {[round(float(v), 4) for v in getattr(c, key)]}")
    print(f"  epsilon {c.epsilon:.6g}")
    print(f"wrote {out}")
    return 0 if rep.all_hold else 1


def _settling_comparison(original: float, tuned: float) -> str:
    """One line comparing the slowest joint's 2 % settling times (inf: not settled)."""
    if not math.isfinite(tuned):
        return (
            "tuned gains do not settle within the run's duration (slowest joint); "
            "lengthen simulation.duration"
        )
    if not math.isfinite(original):
        return "the original gains do not settle within the run; the tuned ones do"
    if tuned <= original:
        how = f"{original / tuned:.2f}x faster"
    else:
        how = f"{tuned / original:.2f}x slower"
    return f"tuned gains settle {how} than the original (slowest joint)"


def _only_proposition1(sc: Scenario, what: str) -> None:
    if sc.kind != "proposition1":
        raise RLEDError(
            f"{what} is for Proposition 1; the scenario has controller.kind = {sc.kind!r}"
        )


def _compare(args: argparse.Namespace) -> int:
    from rled.io.plots import comparison_figure

    kinds = [k.strip() for k in args.controllers.split(",") if k.strip()]
    for k in kinds:
        if k not in KINDS:
            raise RLEDError(f"--controllers: unknown kind {k!r}; known: {', '.join(KINDS)}")
    if not kinds:
        raise RLEDError(f"--controllers must name at least one of {', '.join(KINDS)}")
    sc = _load(args)
    out = args.out if args.out is not None else Path("rled-out") / sc.name / "compare"
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise RLEDError(f"--out {out}: cannot create the folder ({exc.strerror})") from None
    q_d = sc.controller.q_desired
    runs: dict[str, Trajectory] = {}
    rows: dict[str, object] = {}
    print(sc.title)
    print(
        "every law in continuous time on the scenario's plant, from its initial state; "
        "baselines through the static motor model u = R Km^-1 tau + Kb dq"
    )
    print(
        f"{'controller':<13} {'2% settling [s]':>17} {'overshoot [%]':>15} "
        f"{'final |err| [rad]':>20} {'peak |u| [V]':>15} {'peak |i| [A]':>14} "
        f"{'energy [J]':>15}"
    )

    def cells(v: FloatArray, fmt: str) -> str:
        return " ".join("inf" if not np.isfinite(x) else format(x, fmt) for x in v)

    for k in kinds:
        try:
            traj = sc.simulate(sc.regulator(k))
        except SimulationError as exc:
            rows[k] = {"diverged": str(exc)}
            print(f"{k:<13} {exc}")
            continue
        runs[k] = traj
        m = metrics(traj, q_d)
        rows[k] = {
            **summary_dict(m),
            "overshoot": m.overshoot.tolist(),
            "electrical_energy": m.electrical_energy.tolist(),
        }
        print(
            f"{k:<13} {cells(m.settling_time, '.2f'):>17} {cells(m.overshoot, '.1f'):>15} "
            f"{cells(m.final_error, '.1e'):>20} {cells(m.peak_voltage, '.1f'):>15} "
            f"{cells(m.peak_current, '.1f'):>14} {cells(m.electrical_energy, '.1f'):>15}"
        )
    text = json.dumps(rows, indent=2) + "\n"
    atomic_write(out / "comparison.json", lambda f: f.write(text))
    fig = comparison_figure(runs, q_d, title=sc.title)
    atomic_write(
        out / "comparison.png", lambda f: fig.savefig(f, format="png", dpi=110), binary=True
    )
    print(f"wrote {out / 'comparison.json'}, {out / 'comparison.png'}")
    return 0


def _montecarlo(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from rled.analysis.montecarlo.runner import montecarlo

    sc = _load(args)
    out = args.out if args.out is not None else Path("rled-out") / sc.name / "montecarlo"
    state = {"done": 0, "total": args.samples}
    with tqdm(total=args.samples, desc="samples", unit="run", file=sys.stderr, disable=None) as bar:

        def progress(done: int, total: int) -> None:
            state["done"] = done
            bar.update(done - bar.n)

        try:
            res = montecarlo(
                sc,
                samples=args.samples,
                seed=args.seed,
                out=out,
                resume=args.resume,
                scheduler=args.scheduler,
                workers=args.workers,
                progress=progress,
            )
        except KeyboardInterrupt:
            bar.close()
            print(
                f"rled montecarlo: interrupted; {state['done']} of {state['total']} samples "
                f"are on disk in {out / 'samples.csv'}; rerun with --resume",
                file=sys.stderr,
            )
            return 130
    print(sc.title)
    print(f"{res.samples} samples, {res.converged} converged, {res.samples - res.converged} not")
    for key, unit in (("settling_time", "s"), ("peak_voltage", "V"), ("peak_current", "A")):
        per_joint = res.summary[key]
        assert isinstance(per_joint, dict)
        for joint, stats in per_joint.items():
            text = (
                "no finite values"
                if stats is None
                else ", ".join(f"{k} {v:.4g}" for k, v in stats.items())
            )
            print(f"  {key} [{unit}] {joint}: {text}")
    print(f"wrote {out / 'samples.csv'}, {out / 'summary.json'}, {out / 'histograms.png'}")
    return 0


def _scenario(args: argparse.Namespace) -> int:
    embedded = embedded_scenarios()
    if args.name is None:
        for name, text in embedded.items():
            print(f"{name:<12} {tomllib.loads(text)['title']}")
        return 0
    if args.name not in embedded:
        raise RLEDError(f"no embedded scenario {args.name!r}; embedded: {', '.join(embedded)}")
    sys.stdout.write(embedded[args.name])
    return 0


if __name__ == "__main__":
    sys.exit(main())
