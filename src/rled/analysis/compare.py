"""Proposition 1 and the baselines on the same plant from the same state (``rled compare``).

Each law runs in the loop the scenario describes: its plant with its limits
(``motors.voltage_limit``, ``motors.current_limit``) and, where ``controller.sample_time``
is set, sampled through the scenario's sensors (Proposition 1 in its Tustin form,
:class:`rled.control.sampled.SampledProposition1`; every other law by emulation,
:class:`rled.control.emulated.Emulated`, the laws that measure current sampling i too).
A drive closes its current loop faster than the position loop: given a current loop's
sample time T_i (a whole divisor of T), the cascade runs multirate
(:class:`rled.control.emulated.MultirateCascade`: i* every T, its PI every T_i), and
Tarn's law and backstepping, which have no separate current loop but read i, run whole
at T_i; the laws that read no current stay at T.  Every run is read on a grid that
resolves it (:func:`resolving_interval`), so that the chatter detector
(:mod:`rled.analysis.chatter`) and the settling times see the signal, not an alias of
it.

A second task, beside the step: a smooth point-to-point move (:func:`compare_move`),
every law's set point moved to q_d along a minimum-jerk path
(:mod:`rled.control.reference`), since the peak figures of a step and of a smooth
start are not comparable.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from rled.analysis.chatter import Chatter, chatter
from rled.analysis.metrics import Metrics, metrics, summary_dict
from rled.control.baselines.cascade import Cascade
from rled.control.emulated import Emulated, MultirateCascade
from rled.control.proposition1 import Proposition1
from rled.control.protocol import Controller, DiscreteController, is_discrete, measures_current
from rled.control.reference import MinimumJerk, Moving
from rled.control.registry import KINDS, law_class
from rled.control.sampled import SampledProposition1
from rled.core.errors import ParameterError, SimulationError
from rled.core.validation import FloatArray, comma_list, scalar, whole_multiple
from rled.sim.api import simulate
from rled.sim.trajectory import Trajectory

if TYPE_CHECKING:
    from rled.sim.scenario import Scenario


@dataclass(frozen=True, kw_only=True)
class LawRun:
    """One law's run, or the error that stopped it.

    Parameters
    ----------
    kind : str
        The controller kind.
    trajectory : Trajectory or None
        Its run (for a law that failed: its run up to just before the failure, if known).
    metrics : Metrics or None
        Its metrics (``None`` when it failed).
    error : SimulationError or None
        What stopped it.
    chatter : Chatter or None
        The tail of its u and i (``None`` when it failed).
    start : Trajectory or None
        Its start re-run finely, for the figure (:func:`compare`'s ``start``; ``None``
        where not asked, for a sampled law, read at every hold already, or when it
        failed).
    """

    kind: str
    trajectory: Trajectory | None
    metrics: Metrics | None
    error: SimulationError | None
    chatter: Chatter | None = None
    start: Trajectory | None = None


def parse_kinds(text: str) -> list[str]:
    """Controller kinds from a comma-separated list, each checked against the registry.

    Parameters
    ----------
    text : str
        For example "proposition1,pid".
    """
    kinds = comma_list("--controllers", text)
    for k in kinds:
        law_class(k, "--controllers")  # a built-in kind or 'module:Class'; refused by name
    if not kinds:
        raise ParameterError(f"--controllers must name at least one of {', '.join(KINDS)}")
    return kinds


def resolving_interval(sc: Scenario) -> float:
    """An output interval that resolves every law's loop: at most the scenario's, its
    sample time (a sampled loop, read at every hold), or a quarter of the fastest
    electrical time constant L/R (a continuous one) [s]; a law whose current loop runs
    faster is read at its own holds (:func:`compare`).

    Parameters
    ----------
    sc : Scenario
        The scenario.
    """
    if sc.sample_time is not None:
        return float(sc.sample_time)
    d = sc.plant.drives
    return min(sc.output_interval, float(np.min(d.inductance / d.resistance)) / 4)


def running_law(
    sc: Scenario, law: Controller, current_sample_time: float | None = None
) -> Controller | DiscreteController:
    """``law`` as the scenario runs it: itself in continuous time, else sampled at
    ``controller.sample_time``, a law that reads i at ``current_sample_time`` where given
    (module docstring).

    Parameters
    ----------
    sc : Scenario
        The scenario.
    law : Controller
        A continuous law designed for its nominal plant.
    current_sample_time : float, optional
        T_i, the current loop's period [s] (needs ``controller.sample_time``).
    """
    if current_sample_time is not None:
        current_sample_time = current_rate(sc, current_sample_time)
    if sc.sample_time is None:
        return law
    if isinstance(law, Proposition1):
        return SampledProposition1(law, sc.sample_time, velocity=sc.velocity)
    if current_sample_time is None or not measures_current(law):
        return Emulated(law, sc.sample_time)
    if isinstance(law, Cascade):
        return MultirateCascade(law, current_sample_time, sc.sample_time)
    return Emulated(law, current_sample_time)


#: Most current-loop samples per position sample, and in one run, ``--current-sample-time``
#: accepts: beyond them a run takes hours (each current sample is one step of the loop).
MAX_CURRENT_RATIO = 1000
MAX_CURRENT_SAMPLES = 10_000_000


def current_rate(sc: Scenario, current_sample_time: float) -> float:
    """``current_sample_time`` [s], checked: positive, and a whole divisor of the
    scenario's ``controller.sample_time``.

    Raises
    ------
    ParameterError
        The scenario runs in continuous time, T is not a whole multiple of T_i, or T_i
        asks more samples than :data:`MAX_CURRENT_RATIO` or :data:`MAX_CURRENT_SAMPLES`.
    """
    ti = scalar("--current-sample-time", current_sample_time)
    if sc.sample_time is None:
        raise ParameterError(
            "--current-sample-time needs a sampled loop (controller.sample_time); the "
            "scenario runs in continuous time"
        )
    if sc.sample_time / ti > MAX_CURRENT_RATIO or sc.duration / ti > MAX_CURRENT_SAMPLES:
        raise ParameterError(
            f"--current-sample-time {ti:g} s asks {sc.sample_time / ti:.3g} current samples "
            f"per position sample and {sc.duration / ti:.3g} in the run; at most "
            f"{MAX_CURRENT_RATIO} and {MAX_CURRENT_SAMPLES:.0e} (a drive's current loop runs "
            "10-20 times faster than its position loop)"
        )
    if not whole_multiple(sc.sample_time, ti):
        raise ParameterError(
            f"--current-sample-time must divide controller.sample_time ({sc.sample_time:g} s) "
            f"a whole number of times; got {ti:g} s"
        )
    return ti


def compare(
    sc: Scenario,
    kinds: Sequence[str],
    laws: Mapping[str, Controller] | None = None,
    *,
    current_sample_time: float | None = None,
    start: float | None = None,
) -> list[LawRun]:
    """Run each law of ``kinds`` in the scenario's loop (module docstring) on its plant
    and from its state.

    Baselines are designed for the nominal plant by the stated procedure of
    :mod:`rled.control.baselines.torque` unless ``laws`` gives their gains; a law that
    diverges or fails is reported, not raised (its run up to just before the failure
    is kept, to draw).

    Parameters
    ----------
    sc : Scenario
        The scenario.
    kinds : sequence of str
        Controller kinds (:data:`rled.control.registry.KINDS`).
    laws : mapping of str to Controller, optional
        Per kind, the continuous law to run instead of the procedure's (tuned gains).
    current_sample_time : float, optional
        T_i, the current loop's period of the laws that read i [s] (module docstring).
    start : float, optional
        Also re-run each continuous law's first ``start`` seconds 500 times finer
        (:attr:`LawRun.start`), where the run is longer: the figure draws the current's
        spike from it, not from the resolving grid.
    """
    chosen = dict(laws or {})
    out = []
    for kind in kinds:
        law = running_law(sc, chosen.get(kind) or sc.regulator(kind), current_sample_time)
        step = law.sample_time if is_discrete(law) else resolving_interval(sc)  # every hold
        try:
            traj = _run(sc, law, sc.duration, step)
        except SimulationError as exc:
            out.append(LawRun(kind=kind, trajectory=_until(sc, law, exc, step), metrics=None,
                              error=exc))  # fmt: skip
            continue
        m = metrics(traj, sc.controller.q_desired)
        fine = None
        if start is not None and not is_discrete(law) and sc.duration > start:
            fine = _run(sc, law, start, start / 500)
        out.append(LawRun(kind=kind, trajectory=traj, metrics=m, error=None,
                          chatter=chatter(traj), start=fine))  # fmt: skip
    return out


def move_path(sc: Scenario, duration: float) -> MinimumJerk:
    """The smooth move of ``duration`` seconds [s] from the scenario's initial position
    to its q_d (:class:`rled.control.reference.MinimumJerk`), checked: the scenario runs
    in continuous time, and ``duration`` is positive and ends within the run.

    Raises
    ------
    ParameterError
        The scenario is sampled (``controller.sample_time``), or ``duration`` is not
        positive or not shorter than ``simulation.duration``.
    """
    if sc.sample_time is not None:
        raise ParameterError(
            f"--move runs the laws in continuous time; the scenario samples them "
            f"(controller.sample_time = {sc.sample_time:g} s)"
        )
    if scalar("--move", duration) >= sc.duration:
        raise ParameterError(
            f"--move {duration:g} s does not end within the run (simulation.duration = "
            f"{sc.duration:g} s): give a shorter move or a longer run"
        )
    n = sc.plant.n
    return MinimumJerk(start=sc.initial_state[n : 2 * n], goal=sc.controller.q_desired,
                       duration=duration)  # fmt: skip


def compare_move(
    sc: Scenario, kinds: Sequence[str], laws: Mapping[str, Controller] | None = None, *,
    duration: float,
) -> list[LawRun]:  # fmt: skip
    """Run each law of ``kinds`` on the smooth move: its set point from the initial
    position to q_d along the minimum-jerk path of ``duration`` seconds
    (:class:`rled.control.reference.Moving`), on the scenario's plant with its limits,
    from its state, for the scenario's duration, in continuous time.

    The moving set point has no compiled form, so every run is on the reference path
    (SciPy's LSODA at the scenario's tolerances); its metrics are the step's (settling
    from t = 0, so it includes the move; true peaks; the signal's energy).

    Parameters
    ----------
    sc : Scenario
        The scenario (continuous time).
    kinds : sequence of str
        Controller kinds.
    laws : mapping of str to Controller, optional
        Per kind, the law to run instead of the procedure's (as :func:`compare`).
    duration : float
        The move's duration T [s], > 0.

    Raises
    ------
    ParameterError
        As :func:`move_path`.
    """
    path = move_path(sc, duration)
    solver = replace(sc.solver, solver="reference", method=None, kernel="auto")
    chosen, out = dict(laws or {}), []
    for kind in kinds:
        law = Moving(chosen.get(kind) or sc.regulator(kind), path, sc.plant.regressor)
        try:
            traj = simulate(sc.plant, law, sc.initial_state, duration=sc.duration,
                            output_interval=resolving_interval(sc), solver=solver)  # fmt: skip
        except SimulationError as exc:
            out.append(LawRun(kind=kind, trajectory=None, metrics=None, error=exc))
            continue
        m = metrics(traj, sc.controller.q_desired)
        out.append(LawRun(kind=kind, trajectory=traj, metrics=m, error=None, chatter=chatter(traj)))
    return out


def _run(
    sc: Scenario, law: Controller | DiscreteController, duration: float, step: float
) -> Trajectory:
    """``law`` (from :func:`running_law`) for ``duration``, sampled every ``step``."""
    return simulate(
        sc.plant, law, sc.initial_state, duration=duration, output_interval=step,
        solver=sc.solver, sensors=sc.sensors if sc.sample_time is not None else None,
    )  # fmt: skip


def _until(
    sc: Scenario, law: Controller | DiscreteController, exc: SimulationError, step: float
) -> Trajectory | None:
    """The run of a law that failed, up to just before it failed (to draw it), if known."""
    if not exc.t > 0.0:
        return None
    duration = 0.999 * exc.t
    step = min(step, duration / 200)
    if sc.sample_time is not None:
        holds = max(1, int(duration / 200 / sc.sample_time))
        step = holds * sc.sample_time
        duration = max(step, step * int(duration / step))
    try:
        return _run(sc, law, duration, step)
    except SimulationError:
        return None


def legend_labels(runs: Sequence[LawRun]) -> dict[str, str]:
    """Per law, its name with its 2 % settling times, or where it failed.

    Parameters
    ----------
    runs : sequence of LawRun
        From :func:`compare`.
    """
    out = {}
    for r in runs:
        if r.metrics is not None:
            times = " / ".join("never" if not t < float("inf") else f"{t:.1f}"
                               for t in r.metrics.settling_time)  # fmt: skip
            out[r.kind] = f"{r.kind} (settles {times} s)"
        else:
            t = r.error.t if r.error is not None else float("nan")
            out[r.kind] = (
                f"{r.kind} (diverged at t = {t:.3g} s)" if t == t else f"{r.kind} (failed)"
            )
    return out


def comparison_dict(runs: Sequence[LawRun]) -> dict[str, Any]:
    """``comparison.json``: per kind, the summary, overshoot and energy, or why it failed.

    Parameters
    ----------
    runs : sequence of LawRun
        From :func:`compare`.
    """
    rows: dict[str, Any] = {}
    for r in runs:
        sensors, model = law_class(r.kind).needs
        needs = {"sensors": sensors, "model": model}
        if r.metrics is None:
            rows[r.kind] = {"diverged": str(r.error), "needs": needs}
        else:
            holding = holding_energy(r.trajectory) if r.trajectory is not None else None
            rows[r.kind] = {
                "needs": needs,
                **summary_dict(r.metrics),
                "overshoot": r.metrics.overshoot.tolist(),
                "electrical_energy": r.metrics.electrical_energy.tolist(),
                "holding_energy": None if holding is None else holding.tolist(),
                "transient_energy": None
                if holding is None
                else (r.metrics.electrical_energy - holding).tolist(),
            }
            if r.chatter is not None:
                rows[r.kind]["chatter"] = {
                    "chatters": r.chatter.chatters.tolist(), "tail": r.chatter.tail,
                    "ripple_voltage": r.chatter.ripple_voltage.tolist(),
                    "ripple_current": r.chatter.ripple_current.tolist(),
                }  # fmt: skip
    return rows


def holding_energy(traj: Trajectory) -> FloatArray:
    """Per joint, the energy of holding the final state for the whole run: the final
    power u_j(T) i_j(T) (at rest, R i² of the current that balances gravity) times the
    run's length [J]; the run's electrical energy less this is what the motion cost.

    Parameters
    ----------
    traj : Trajectory
        A run.
    """
    return np.asarray(traj.voltage[-1] * traj.current[-1] * (traj.t[-1] - traj.t[0]))
