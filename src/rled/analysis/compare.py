"""Proposition 1 and the baselines on the same plant from the same state (``rled compare``)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

from rled.analysis.metrics import Metrics, metrics, summary_dict
from rled.control.registry import KINDS
from rled.core.errors import ParameterError, SimulationError
from rled.sim.trajectory import Trajectory

if TYPE_CHECKING:
    from rled.sim.scenario import Scenario


#: What each law needs to run: the sensors, and what it must know of the plant (hats:
#: nominal values, used as if exact).  From each law's own module docstring.
NEEDS: dict[str, tuple[str, str]] = {
    "proposition1": ("q, dq", "bounds on the motor and robot parameters (Remark 2); g's structure"),
    "pd_gravity": ("q, dq", "g(q); R, K_m, K_b"),
    "pid": ("q, dq", "R, K_m, K_b"),
    "pi2d": ("q", "R, K_m, K_b"),
    "adaptive_pd": ("q, dq", "g's structure; R, K_m, K_b"),
    "pd": ("q, dq", "R, K_m, K_b"),
    "cascade": ("q, dq, i", "g(q); L, R, K_m, K_b"),
    "tarn": ("q, dq, i", "the exact model: M, C, g; L, R, K_m, K_b"),
    "backstepping": ("q, dq, i", "M, C, K_m; g's structure (g, L, R, K_b adapted)"),
}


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
    """

    kind: str
    trajectory: Trajectory | None
    metrics: Metrics | None
    error: SimulationError | None


def parse_kinds(text: str) -> list[str]:
    """Controller kinds from a comma-separated list, each checked against the registry.

    Parameters
    ----------
    text : str
        For example "proposition1,pid".
    """
    kinds = [k.strip() for k in text.split(",") if k.strip()]
    for k in kinds:
        if k not in KINDS:
            raise ParameterError(f"--controllers: unknown kind {k!r}; known: {', '.join(KINDS)}")
    if not kinds:
        raise ParameterError(f"--controllers must name at least one of {', '.join(KINDS)}")
    return kinds


def compare(sc: Scenario, kinds: Sequence[str]) -> list[LawRun]:
    """Run each law of ``kinds`` in continuous time on the scenario's plant and state.

    Baselines are designed for the nominal plant by the stated procedure of
    :mod:`rled.control.baselines.torque`; a law that diverges or fails is reported, not
    raised (its run up to just before the failure is kept, to draw).

    Parameters
    ----------
    sc : Scenario
        The scenario.
    kinds : sequence of str
        Controller kinds (:data:`rled.control.registry.KINDS`).
    """
    out = []
    for kind in kinds:
        try:
            traj = sc.simulate(sc.regulator(kind))
        except SimulationError as exc:
            out.append(LawRun(kind=kind, trajectory=_until(sc, kind, exc), metrics=None, error=exc))
            continue
        m = metrics(traj, sc.controller.q_desired)
        out.append(LawRun(kind=kind, trajectory=traj, metrics=m, error=None))
    return out


def _until(sc: Scenario, kind: str, exc: SimulationError) -> Trajectory | None:
    """The run of a law that failed, up to just before it failed (to draw it), if known."""
    if not exc.t > 0.0:
        return None
    duration = 0.999 * exc.t
    short = replace(sc, duration=duration, output_interval=min(sc.output_interval, duration / 200))
    try:
        return short.simulate(short.regulator(kind))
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
        needs = {"sensors": NEEDS[r.kind][0], "model": NEEDS[r.kind][1]}
        if r.metrics is None:
            rows[r.kind] = {"diverged": str(r.error), "needs": needs}
        else:
            rows[r.kind] = {
                "needs": needs,
                **summary_dict(r.metrics),
                "overshoot": r.metrics.overshoot.tolist(),
                "electrical_energy": r.metrics.electrical_energy.tolist(),
            }
    return rows
