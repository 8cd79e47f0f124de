"""Figures of rled, in one small style (matplotlib only, imported lazily, no window).

Every figure: units on every axis, one colour per joint (or per law), legends outside
the data, a title that names the scenario and what is shown.  Functions return a
:class:`matplotlib.figure.Figure`; :func:`figure_files` makes it files of an output set
(:func:`rled.io.files.write_set`) in the requested formats.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from functools import partial, wraps
from typing import IO, TYPE_CHECKING, Any, ParamSpec, TypeVar, cast

import numpy as np

from rled.core.errors import ParameterError
from rled.core.validation import FloatArray
from rled.sim.trajectory import Trajectory

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

#: Figure formats ``--format`` accepts.
FORMATS = ("png", "svg")
#: The start of a run drawn in the inset of u and i [s].
START = 0.05
P = ParamSpec("P")
R = TypeVar("R")
STYLE: dict[str, Any] = {
    "font.size": 9.0,
    "axes.titlesize": 10.0,
    "axes.labelsize": 9.0,
    "legend.fontsize": 8.0,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "lines.linewidth": 1.3,
}


def formats(text: str) -> tuple[str, ...]:
    """``--format png,svg`` as a tuple, each checked.

    Parameters
    ----------
    text : str
        Comma-separated formats.
    """
    out = tuple(f.strip() for f in text.split(",") if f.strip())
    bad = [f for f in out if f not in FORMATS]
    if bad or not out:
        raise ParameterError(
            f"--format must list some of {', '.join(FORMATS)}, comma-separated; got {text!r}"
        )
    return out


def figure_files(
    fig: Figure, stem: str, kinds: Sequence[str] = ("png",)
) -> dict[str, tuple[Callable[[IO[Any]], Any], bool]]:
    """``fig`` as the files ``stem.png``, ``stem.svg``, … of an output set
    (:func:`rled.io.files.write_set`): name → (dump, binary).

    Parameters
    ----------
    fig : Figure
        The figure.
    stem : str
        The file name without its suffix.
    kinds : sequence of str
        Formats of :data:`FORMATS`.
    """
    return {f"{stem}.{kind}": (partial(fig.savefig, format=kind, dpi=110), True) for kind in kinds}


def in_style(draw: Callable[P, R]) -> Callable[P, R]:
    """Draw under :data:`STYLE` (rcParams are read when each artist is made)."""

    @wraps(draw)
    def styled(*args: P.args, **kwargs: P.kwargs) -> R:
        from matplotlib import rc_context

        with rc_context(cast(Any, STYLE)):
            return draw(*args, **kwargs)

    return styled


def blank_figure(width: float, height: float) -> Figure:
    from matplotlib.figure import Figure

    return Figure(figsize=(width, height), layout="constrained")


def colour(k: int) -> Any:
    from matplotlib import colormaps

    return colormaps["tab10"](k % 10)


def legend_outside(ax: Axes, **kw: Any) -> None:
    """The legend to the right of the axes, off the data."""
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0, **kw)


def _steady_limits(ax: Axes, t: FloatArray, values: FloatArray) -> None:
    """y limits from the part of the run after the start, so the steady state is readable
    (the start's spike is in the inset)."""
    late = values[t >= START]
    if late.size:
        lo, hi = float(late.min()), float(late.max())
        pad = 0.1 * max(hi - lo, 1e-9 * max(abs(hi), 1.0), 1e-12)
        ax.set_ylim(lo - pad, hi + pad)


@in_style
def response_figure(
    traj: Trajectory,
    q_desired: FloatArray,
    *,
    title: str = "",
    start: Trajectory | None = None,
) -> Figure:
    """The paper's Fig. 1 (q against q_d), u and i, and |q̃| on a log axis.

    u and i are scaled to the run after its first 50 ms, so the steady state is
    readable; beside each, a panel shows the first 50 ms (``start``, a finely sampled
    run of them, when given) with the true peaks marked and labelled.

    Parameters
    ----------
    traj : Trajectory
        The run.
    q_desired : ndarray, shape (n,)
        Desired positions [rad], dashed.
    title : str
        The scenario's title.
    start : Trajectory, optional
        The first 50 ms or more, finely sampled, for the start panels.
    """
    fig = blank_figure(11.0, 10.0)
    ax = fig.subplot_mosaic(
        [["q", "q"], ["u", "u0"], ["i", "i0"], ["e", "e"]], width_ratios=[2.6, 1.0]
    )
    n = traj.n
    for j in range(n):
        c = colour(j)
        ax["q"].plot(traj.t, traj.q[:, j], color=c, label=f"$q_{j + 1}$")
        ax["q"].axhline(q_desired[j], color=c, ls="--", lw=0.8, label=f"$q_{{{j + 1}d}}$")
        ax["u"].plot(traj.t, traj.voltage[:, j], color=c, label=f"$u_{j + 1}$")
        ax["i"].plot(traj.t, traj.current[:, j], color=c, label=f"$i_{j + 1}$")
        err = np.abs(traj.q[:, j] - q_desired[j])
        ax["e"].semilogy(traj.t, np.where(err > 0, err, np.nan), color=c,
                         label=rf"$|\tilde q_{j + 1}|$")  # fmt: skip
    ax["q"].set_ylabel("position q [rad]")
    ax["u"].set_ylabel("voltage u [V]")
    ax["i"].set_ylabel("current i [A]")
    ax["e"].set_ylabel(r"$|q - q_d|$ [rad]")
    for key in ("q", "u", "i", "e"):
        ax[key].set_xlabel("time t [s]")
    _steady_limits(ax["u"], traj.t, traj.voltage)
    _steady_limits(ax["i"], traj.t, traj.current)
    ax["u"].set_title("after the start (the start's spike is on the right)", fontsize=8)
    if traj.peaks is not None:
        first = start or traj
        _start(ax["u0"], first, "voltage", traj.peaks.voltage, traj.peaks.voltage_time, "V")
        _start(ax["i0"], first, "current", traj.peaks.current, traj.peaks.current_time, "A")
    for key in ("q", "e"):
        legend_outside(ax[key], ncol=1)
    for main, side in (("u", "u0"), ("i", "i0")):  # the lines' legend with the peaks'
        lines, names = ax[main].get_legend_handles_labels()
        marks, texts = ax[side].get_legend_handles_labels()
        ax[side].legend(lines + marks, names + texts, loc="upper left",
                        bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)  # fmt: skip
    fig.suptitle(f"{title}: response" if title else "response")
    return fig


def _start(
    ax: Axes, run: Trajectory, what: str, peak: FloatArray, when: FloatArray, unit: str
) -> None:
    """The first 50 ms of ``what``, each joint's true peak marked and labelled."""
    early = run.t <= max(START, 1.2 * float(np.max(when)))
    values = getattr(run, what)
    for j in range(values.shape[1]):
        c = colour(j)
        sign = np.sign(values[early, j][np.argmax(np.abs(values[early, j]))]) or 1.0
        ax.plot(1e3 * run.t[early], values[early, j], color=c)
        ax.plot([1e3 * when[j]], [sign * peak[j]], marker="v" if sign > 0 else "^",
                color=c, ms=6, ls="none",
                label=f"peak {peak[j]:.1f} {unit} at {1e3 * when[j]:.1f} ms")  # fmt: skip
    ax.set_xlabel("time t [ms]")
    ax.set_ylabel(f"{what} [{unit}]")
    ax.set_title("first 50 ms, true peaks", fontsize=8)


@in_style
def comparison_figure(
    runs: Mapping[str, Trajectory],
    q_desired: FloatArray,
    *,
    title: str = "",
    labels: Mapping[str, str] | None = None,
    failed: Sequence[str] = (),
    starts: Mapping[str, Trajectory] | None = None,
) -> Figure:
    """q, u and i of several laws on the same plant: one column per joint, the time axis
    linear over the first 50 ms and logarithmic after (the start and the settling both
    readable).  A law that failed is drawn up to its failure, marked, and left out of
    the axis limits.  Where ``starts`` has a law's first 50 ms re-run finely, its first
    50 ms are drawn from that run (the currents' spikes at their time and height).

    Parameters
    ----------
    runs : Mapping[str, Trajectory]
        Law → its run (for a law that failed: its run up to the failure).
    q_desired : ndarray, shape (n,)
        Desired positions [rad], dashed.
    title : str
        The scenario's title.
    labels : Mapping[str, str], optional
        Law → legend text (settling times, or "diverged at t = …").
    failed : sequence of str
        The laws of ``runs`` that failed.
    starts : Mapping[str, Trajectory], optional
        Law → its first 50 ms (or more) sampled finely.
    """
    n = q_desired.size
    fig = blank_figure(3.4 * n + 1.0, 9.0)
    axes = fig.subplots(3, n, sharex=True, squeeze=False)
    for k, (name, traj) in enumerate(runs.items()):
        style = {"ls": ":", "lw": 1.0} if name in failed else {}
        fine = (starts or {}).get(name)
        for j in range(n):
            for row, values in enumerate((traj.q, traj.voltage, traj.current)):
                t, v = traj.t, values[:, j]
                if fine is not None:
                    head = fine.t <= START
                    tail = traj.t > START
                    early = (fine.q, fine.voltage, fine.current)[row][head, j]
                    t, v = np.concatenate((fine.t[head], t[tail])), np.concatenate((early, v[tail]))
                axes[row, j].plot(t, v, color=colour(k),
                                  label=(labels or {}).get(name, name), **style)  # fmt: skip
            if name in failed:
                axes[0, j].axvline(traj.t[-1], color=colour(k), ls=":", lw=0.8)
    good = [r for name, r in runs.items() if name not in failed]
    good += [r for name, r in (starts or {}).items() if name not in failed]
    for j in range(n):
        axes[0, j].axhline(q_desired[j], color="black", ls="--", lw=0.8, label="$q_d$")
        axes[0, j].set_title(f"joint {j + 1}")
        for row, (name, unit) in enumerate((("q", "rad"), ("u", "V"), ("i", "A"))):
            ax = axes[row, j]
            ax.set_ylabel(f"${name}_{j + 1}$ [{unit}]")
            ax.set_xscale("symlog", linthresh=START, linscale=0.6)
            ax.set_xlim(0.0, max(float(r.t[-1]) for r in runs.values()))
            if good:
                data = np.concatenate(
                    [(r.q, r.voltage, r.current)[row][:, j] for r in good]
                    + ([np.atleast_1d(q_desired[j])] if row == 0 else [])
                )
                lo, hi = float(data.min()), float(data.max())
                pad = 0.08 * max(hi - lo, 1e-9)
                ax.set_ylim(lo - pad, hi + pad)
        axes[2, j].set_xlabel("time t [s] (linear to 50 ms, then log)")
    handles, names = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, names, loc="outside lower center", ncol=min(3, len(names)))
    fig.suptitle(f"{title}\nevery law on the same plant, from the same state")
    return fig


@in_style
def histogram_figure(
    columns: Mapping[str, FloatArray],
    nominal: Mapping[str, float],
    *,
    title: str = "",
) -> Figure:
    """Histograms of Monte Carlo metrics: one panel per column, the nominal plant's value
    and the 5/50/95 % percentiles marked.

    Parameters
    ----------
    columns : Mapping[str, ndarray]
        Axis label (with its unit) → the values of that metric over the samples, laid
        out row by row three to a row.
    nominal : Mapping[str, float]
        Axis label → the nominal plant's value (marked when present).
    title : str
        What was sampled (N and the box).
    """
    from matplotlib.ticker import MaxNLocator

    keys = list(columns)
    rows = -(-len(keys) // 3)
    fig = blank_figure(10.5, 2.8 * rows + 0.6)
    axes = fig.subplots(rows, 3, squeeze=False).ravel()
    for ax, key in zip(axes, keys, strict=False):
        col = np.asarray(columns[key])
        col = col[np.isfinite(col)]
        # one filled step artist instead of 30 bar patches: measured 1.4x faster to draw
        counts, edges = np.histogram(col, bins=30)
        ax.stairs(counts, edges, fill=True, color=colour(0), alpha=0.6, label="samples")
        if col.size:
            for q, style in zip((5, 50, 95), (":", "-", ":"), strict=True):
                ax.axvline(float(np.percentile(col, q)), color="black", ls=style, lw=0.9,
                           label={5: "5 %", 50: "median (50 %)", 95: "5 and 95 %"}[q])  # fmt: skip
        if key in nominal:
            ax.axvline(nominal[key], color=colour(3), lw=1.4, label="nominal plant")
        ax.set_xlabel(key)
        ax.set_ylabel("count")
        ax.ticklabel_format(axis="x", useOffset=False)
        ax.xaxis.set_major_locator(MaxNLocator(4))
    for ax in axes[len(keys) :]:
        ax.set_visible(False)
    handles, names = axes[0].get_legend_handles_labels()
    keep = {nm: h for h, nm in zip(handles, names, strict=True) if nm != "5 %"}
    fig.legend(list(keep.values()), list(keep), loc="outside lower center", ncol=len(keep))
    fig.suptitle(title or "Monte Carlo")
    return fig


@in_style
def identification_figure(
    t: FloatArray,
    measured: FloatArray,
    predicted: FloatArray,
    *,
    torque: tuple[FloatArray, FloatArray, FloatArray] | None = None,
    title: str = "",
) -> Figure:
    """Measured against predicted armature current, its residual, and (optionally) the
    link torque K_b i against the arm model's, per joint.

    Parameters
    ----------
    t : ndarray, shape (N,)
        Time [s].
    measured, predicted : ndarray, shape (N, n)
        Logged current and the identified model's output-error prediction [A].
    torque : (ndarray, ndarray, ndarray), optional
        Times (K,), measured and predicted torque (K, n) [N m] of the arm side.
    title : str
        What was identified.
    """
    n = measured.shape[1]
    fig = blank_figure(5.0 * n, 7.5 if torque is not None else 5.0)
    axes = fig.subplots(3 if torque is not None else 2, n, squeeze=False, sharex=True)
    if torque is not None:
        tk, tau, model = torque
        for j in range(n):
            axes[2, j].plot(tk, tau[:, j], ".", ms=2, color=colour(0), label="K_b i")
            axes[2, j].plot(tk, model[:, j], lw=0.6, color=colour(1), label="eq. (2) fit")
            axes[2, j].set_ylabel("τ [N m]")
            axes[2, j].legend(loc="upper right")
    for j in range(n):
        axes[0, j].plot(t, measured[:, j], lw=0.6, color=colour(0), label="measured")
        axes[0, j].plot(t, predicted[:, j], lw=0.6, color=colour(1), label="predicted")
        axes[0, j].set_title(f"joint {j + 1}")
        axes[0, j].set_ylabel("i [A]")
        axes[0, j].legend(loc="upper right")
        axes[1, j].plot(t, measured[:, j] - predicted[:, j], lw=0.4, color=colour(2))
        axes[1, j].set_ylabel("measured − predicted [A]")
        axes[-1, j].set_xlabel("t [s]")
    fig.suptitle(title or "identification fit")
    return fig
