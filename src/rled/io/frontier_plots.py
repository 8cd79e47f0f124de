"""Figures of the design frontiers: the certified frontier against uncertainty (``rled
frontier``) and each law's settling against the current rating (``rled compare --tune``),
in the style of :mod:`rled.io.plots`."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from rled.core.validation import FloatArray
from rled.io.plots import blank_figure, colour, in_style, legend_outside

if TYPE_CHECKING:
    from matplotlib.figure import Figure


@in_style
def frontier_figure(
    curves: Mapping[str, tuple[FloatArray, FloatArray, FloatArray]],
    *,
    paper: tuple[float, float] | None = None,
    paper_certified: bool = True,
    title: str = "",
    what: str = "motor uncertainty",
    computed: tuple[FloatArray, FloatArray, FloatArray] | None = None,
) -> Figure:
    """Certified settling time and ε cap against the box half-width of some kinds.

    Parameters
    ----------
    curves : Mapping[str, (ndarray, ndarray, ndarray)]
        Legend label (a radius or umax) → δ [%], certified settling [s] (inf: none),
        ε cap [1/s], each shape (K,).
    paper : (float, float), optional
        The scenario's own gains: (δ [%], settling [s]), marked.
    paper_certified : bool
        Whether those gains pass the check on their box (the legend says so).
    title : str
        What the frontier is of.
    what : str
        The half-width's kinds, for the axis label.
    computed : (ndarray, ndarray, ndarray), optional
        The computed certificate's points: δ [%], certified bound [s] and measured worst
        settling [s] of its tune's gains (inf: none certified), drawn on the left.
    """
    fig = blank_figure(10.5, 4.0)
    left, right = fig.subplots(1, 2)
    for k, (name, (delta, settling, cap)) in enumerate(curves.items()):
        ok = np.isfinite(settling)
        left.plot(delta[ok], settling[ok], "o-", color=colour(k), label=name)
        right.plot(delta, cap, "o-", color=colour(k), label=name)
    if computed is not None:
        delta, bound, measured = computed
        ok = np.isfinite(bound)
        left.plot(delta[ok], bound[ok], "s--", color="black",
                  label="computed certificate: its bound")  # fmt: skip
        left.plot(delta[ok], measured[ok], "s:", color="grey",
                  label="computed certificate's gains: simulated")  # fmt: skip
    if paper is not None:
        own = "scenario's own gains" + ("" if paper_certified else " (not certified)")
        left.plot(*paper, "*", ms=12, color="black", label=own)
    left.set_xlabel(f"{what} ±δ [%]")
    left.set_ylabel("certified 2 % settling [s]")
    right.set_xlabel(f"{what} ±δ [%]")
    right.set_ylabel("largest certifiable ε [1/s]")
    left.legend()
    right.legend()
    fig.suptitle(title or "certified design frontier")
    return fig


def law_frontier_figure(found: Mapping[float, Sequence[Any]], *, title: str = "",
                        supply: float) -> Figure:  # fmt: skip
    """Per law, its worst-plant settling time (slowest joint) against the current rating
    it was tuned to (``rled compare --tune --current-rating a,b,...``); a gap where a law
    does not meet the budget, and "(never meets it)" in the legend of a law that meets
    none.

    Parameters
    ----------
    found : Mapping[float, sequence of Verdict]
        Rating [A] → the verdicts of :func:`rled.analysis.law_tuning.tune_all`.
    title : str
        The scenario's title.
    supply : float
        The supply of every budget [V], for the title.
    """
    from matplotlib.ticker import FixedLocator, NullLocator

    fig = blank_figure(9.0, 4.5)
    ax = fig.subplots()
    ratings = sorted(found)
    for k, label in enumerate(v.label for v in found[ratings[0]]):
        rows = [next(v for v in found[r] if v.label == label) for r in ratings]
        ys = [float(np.max(v.settling)) if v.meets else np.nan for v in rows]
        never = all(not v.meets for v in rows)
        ax.plot(ratings, ys, "o-", color=colour(k),
                label=f"{label} (never meets it)" if never else label)  # fmt: skip
    ax.set_xscale("log")
    ax.xaxis.set_major_locator(FixedLocator(ratings))
    ax.xaxis.set_minor_locator(NullLocator())
    ax.set_xticklabels([f"{r:g}" for r in ratings])
    ax.set_xlabel("current rating [A]")
    ax.set_ylabel("worst-plant 2 % settling, slowest joint [s]")
    ax.set_title(f"{title}\nevery law tuned to peak |u| ≤ {supply:g} V, peak |i| ≤ the rating",
                 fontsize=9)  # fmt: skip
    legend_outside(ax)
    return fig
