"""``rled run [SCENARIO]``: simulate a scenario, print its metrics, write its files."""

from __future__ import annotations

import argparse
import hashlib
import math
import sys
import time
import warnings
from collections.abc import Callable
from dataclasses import replace
from datetime import UTC, datetime
from functools import partial
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any

from rled.analysis.metrics import metrics
from rled.cli.common import add_format, add_scenario, add_solver, load, output_folder, path
from rled.core.errors import RLEDError, RLEDWarning
from rled.core.validation import FloatArray, whole_multiple
from rled.io.files import claim, write_metrics, write_set, write_trajectory
from rled.io.plots import figure_files, formats
from rled.io.scenario import Scenario
from rled.sim.trajectory import Trajectory

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from rled.export.loader import CompiledRegulator


def add(sub: Any) -> None:
    """Register the command's parser."""
    run = sub.add_parser("run", help="simulate a scenario and write its results")
    add_scenario(run)
    add_solver(run)
    run.add_argument(
        "--out", type=path, default=None, help="output folder (default: rled-out/<scenario>/)"
    )
    run.add_argument("--no-figure", action="store_true", help="skip figure.png")
    add_format(run)
    run.add_argument(
        "--controller-lib",
        type=path,
        default=None,
        help="run a compiled regulator library (rled export's interface) in the loop",
    )
    run.add_argument(
        "--controller-prefix",
        default=None,
        help="C prefix of --controller-lib (default: its file stem without 'lib')",
    )
    run.add_argument(
        "--lyapunov",
        action="store_true",
        help="add W (24), dW and bound27 (27) columns and check dW <= bound27",
    )


def command(args: argparse.Namespace) -> int:
    """Simulate, print, write."""
    if args.controller_prefix is not None and args.controller_lib is None:
        raise RLEDError("--controller-prefix goes with --controller-lib")
    sc = load(args, by_cost=args.controller_lib is None and not args.lyapunov)
    kinds = formats(args.format)
    if args.lyapunov and args.controller_lib is not None:
        raise RLEDError("--lyapunov and --controller-lib exclude each other")
    if args.lyapunov and (sc.kind != "proposition1" or sc.sample_time is not None):
        raise RLEDError(
            "--lyapunov needs the continuous-time regulator of Proposition 1; the scenario has "
            f"controller.kind = {sc.kind!r}"
            + ("" if sc.sample_time is None else " and sets controller.sample_time")
        )
    out = output_folder(args.out, Path("rled-out") / sc.name)
    claim(out, "run")  # before the run, not after it
    q_d = sc.controller.q_desired
    start = time.perf_counter()
    if args.controller_lib is not None:
        traj = sc.simulate(_library(sc, args.controller_lib, args.controller_prefix))
    elif args.lyapunov:
        from rled.analysis.certify.lyapunov import with_proof_states

        traj = sc.simulate(with_proof_states(sc.plant, sc.controller, sc.initial_state))
    else:
        traj = _simulate(sc)
    elapsed = time.perf_counter() - start
    m = metrics(traj, q_d)
    st = traj.stats
    print(f"{sc.title}")
    if args.controller_lib is not None:
        print(f"regulator: compiled regulator {args.controller_lib.name}")
    print(
        f"simulated {sc.duration:g} s in {elapsed:.2f} s "
        f"({st.solver} path: {st.method}, rtol {st.rtol:g}, {st.nfev} evaluations)"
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
    if m.peaks_unresolved_at.size:
        at = ", ".join(f"{t:g}" for t in m.peaks_unresolved_at[:5])
        warnings.warn(
            f"the peaks rest on the output samples in {m.peaks_unresolved_at.size} output "
            f"interval(s) starting at t = {at} s: re-integrating them failed, so a peak "
            "there may be higher than printed (a lower bound); shorten "
            "simulation.output_interval or set simulation.method = 'RODAS5P'",
            RLEDWarning,
            stacklevel=1,
        )
    extra = _lyapunov_columns(sc, traj) if args.lyapunov else None
    files: dict[str, tuple[Callable[[IO[Any]], Any], bool]] = {
        "trajectory.csv": (partial(write_trajectory, traj, extra=extra), False),
        "summary.json": (partial(write_metrics, m), False),
    }
    if not args.no_figure:
        fig = _figure(sc, traj, args.controller_lib is None and not args.lyapunov)
        files.update(figure_files(fig, "figure", kinds))
    about = {
        "scenario": sc.name,
        "scenario_sha256": sc.digest(),
        "solver": st.solver,
        "integrator": st.integrator,
        "kernel": st.kernel,
        "written": datetime.now(UTC).isoformat(timespec="seconds"),
    }
    if args.controller_lib is not None:  # the code that ran, not only its name
        lib = args.controller_lib.read_bytes()
        about["controller_lib"] = str(args.controller_lib)
        about["controller_lib_sha256"] = hashlib.sha256(lib).hexdigest()
    written = write_set(out, files, about, command="run")
    print(f"wrote {', '.join(str(w) for w in written)}")
    return 0


def _figure(sc: Scenario, traj: Trajectory, own_law: bool) -> Figure:
    """figure.png: the run, with its first 50 ms re-run finely for the insets (the
    scenario's own law; another law's insets draw the run's samples)."""
    from rled.io.plots import START, response_figure

    start = None
    if own_law and sc.duration > START:
        step = sc.sample_time if sc.sample_time is not None else START / 500
        start = replace(sc, duration=START, output_interval=step).simulate()
    return response_figure(traj, sc.controller.q_desired, title=sc.title, start=start)


def _library(sc: Scenario, path: Path, prefix: str | None) -> CompiledRegulator:
    """The compiled regulator at ``path``, checked against the scenario's sampling."""
    from rled.export.loader import CompiledRegulator

    if not path.is_file():
        raise RLEDError(f"--controller-lib {str(path)!r} does not exist")
    resolution = None if sc.sensors is None else sc.sensors.resolution
    law = CompiledRegulator(path, prefix=prefix, resolution=resolution)
    if law.scenario_sha256 is not None and law.scenario_sha256 != sc.digest():
        warnings.warn(  # legitimate (the same code on a perturbed plant), but say so
            f"--controller-lib was exported from another scenario (sha256 "
            f"{law.scenario_sha256[:12]}...); this run's is {sc.digest()[:12]}...",
            RLEDWarning,
            stacklevel=2,
        )
    if sc.sample_time is not None and not math.isclose(law.sample_time, sc.sample_time):
        raise RLEDError(
            f"--controller-lib samples every {law.sample_time:g} s; the scenario's "
            f"controller.sample_time is {sc.sample_time:g} s (export it again, or run the "
            "scenario it was exported from)"
        )
    if not whole_multiple(sc.output_interval, law.sample_time):
        raise RLEDError(
            f"--controller-lib samples every {law.sample_time:g} s; simulation.output_interval "
            f"({sc.output_interval:g} s) must be a whole multiple of it"
        )
    return law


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
    """W, dW, bound27 along the run, with the verdict on dW ≤ bound27 printed."""
    from rled.analysis.certify.lyapunov import Lyapunov, verdict

    v = Lyapunov.of(sc.plant, sc.controller, sc.bound_norm).along(traj)
    found = verdict(v)
    if found.first is None:
        print(
            f"Lyapunov: dW <= bound27 (27) at all {found.samples} samples; "
            f"W from {v.W[0]:.4g} to {v.W[-1]:.4g}"
        )
    else:
        k = found.first
        print(
            f"Lyapunov: dW > bound27 at {found.violations} of {found.samples} samples; first at "
            f"t = {traj.t[k]:g} s: dW = {v.dW[k]:.6g}, bound27 = {v.bound27[k]:.6g}, "
            f"q = {traj.q[k].tolist()}, dq = {traj.dq[k].tolist()}, "
            f"i = {traj.current[k].tolist()}"
        )
    return {"W": v.W, "dW": v.dW, "bound27": v.bound27}
