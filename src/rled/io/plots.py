"""Figures of a run, with matplotlib imported lazily (the Agg backend, no window).

Functions return a :class:`matplotlib.figure.Figure`; they never call ``plt.show()``.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING

from rled.core.validation import FloatArray
from rled.sim.trajectory import Trajectory

if TYPE_CHECKING:
    from matplotlib.figure import Figure


def response_figure(traj: Trajectory, q_desired: FloatArray, *, title: str = "") -> Figure:
    """The paper's Fig. 1 (q against q_d over time) with voltage and current panels.

    Parameters
    ----------
    traj : Trajectory
        The run to draw.
    q_desired : ndarray, shape (n,)
        Desired positions [rad], drawn as dashed lines.
    title : str
        Figure title.
    """
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8.0, 9.0), layout="constrained")
    ax_q, ax_u, ax_i = fig.subplots(3, 1, sharex=True)
    for j in range(traj.n):
        (line,) = ax_q.plot(traj.t, traj.q[:, j], label=f"$q_{j + 1}$")
        ax_q.axhline(
            q_desired[j], color=line.get_color(), ls="--", lw=0.8, label=f"$q_{{{j + 1}d}}$"
        )
        ax_u.plot(traj.t, traj.voltage[:, j], label=f"$u_{j + 1}$")
        ax_i.plot(traj.t, traj.current[:, j], label=f"$i_{j + 1}$")
    ax_q.set_ylabel("position [rad]")
    ax_u.set_ylabel("voltage [V]")
    ax_i.set_ylabel("current [A]")
    ax_i.set_xlabel("time [s]")
    for ax in (ax_q, ax_u, ax_i):
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", ncol=2, fontsize="small")
    if title:
        fig.suptitle(title, fontsize="medium")
    return fig


def comparison_figure(
    runs: Mapping[str, Trajectory], q_desired: FloatArray, *, title: str = ""
) -> Figure:
    """Positions of several controllers on the same plant, one panel per joint.

    Parameters
    ----------
    runs : Mapping[str, Trajectory]
        Controller name → its run (controllers that diverged are simply absent).
    q_desired : ndarray, shape (n,)
        Desired positions [rad], dashed.
    title : str
        Figure title.
    """
    from matplotlib.figure import Figure

    n = q_desired.size
    fig = Figure(figsize=(8.0, 3.2 * n), layout="constrained")
    axes = fig.subplots(n, 1, sharex=True, squeeze=False)[:, 0]
    for name, traj in runs.items():
        for j, ax in enumerate(axes):
            ax.plot(traj.t, traj.q[:, j], label=name)
    for j, ax in enumerate(axes):
        ax.axhline(q_desired[j], color="black", ls="--", lw=0.8, label="$q_d$")
        ax.set_ylabel(f"$q_{j + 1}$ [rad]")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize="small")
    axes[-1].set_xlabel("time [s]")
    if title:
        fig.suptitle(title, fontsize="medium")
    return fig
