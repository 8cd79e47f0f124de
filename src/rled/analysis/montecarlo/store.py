"""A Monte Carlo's rows and what they summarise: the columns of ``samples.csv``, one row
of a sample, the percentiles of the rows (the files themselves are
:mod:`rled.io.montecarlo`'s)."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from rled.analysis.metrics import Metrics
from rled.analysis.montecarlo.sampling import Parameter
from rled.core.validation import FloatArray
from rled.sim.scenario import Scenario


def header(sc: Scenario, params: Sequence[Parameter]) -> list[str]:
    """Column names of ``samples.csv``.

    Parameters
    ----------
    sc : Scenario
        The scenario (its joint count).
    params : sequence of Parameter
        The sampled parameters.
    """
    cols = ["sample", *(p.name for p in params)]
    for key in ("final_error", "settling_time", "peak_voltage", "peak_current"):
        cols += [f"{key}_{j + 1}" for j in range(sc.plant.n)]
    return [*cols, "peaks_unresolved", "converged"]


def row(index: int, values: FloatArray, m: Metrics | None, n: int, unresolved: int) -> str:
    """One CSV line (with its newline) for sample ``index``; ``m`` None: the run failed;
    ``unresolved`` the output intervals whose peaks rest on the samples (its peak
    columns then lower bounds: :attr:`rled.sim.trajectory.Summaries.peaks_unresolved`)."""
    if m is None:
        results, converged = np.full(4 * n, math.nan), False
    else:
        results = np.concatenate((m.final_error, m.settling_time, m.peak_voltage, m.peak_current))
        converged = m.converged
    cells = [
        str(index),
        *(format(float(v), ".17g") for v in values),
        *(format(float(v), ".17g") for v in results),
        str(int(unresolved)),
        str(int(converged)),
    ]
    return ",".join(cells) + "\n"


def summarise(cols: list[str], data: FloatArray, n: int) -> dict[str, object]:
    conv = data[:, cols.index("converged")] == 1
    out: dict[str, object] = {
        "counts": {
            "samples": int(data.shape[0]),
            "converged": int(conv.sum()),
            "not_converged": int((~conv).sum()),
            # samples whose peak columns are lower bounds (:func:`row`)
            "peaks_unresolved": int((data[:, cols.index("peaks_unresolved")] > 0).sum()),
        }
    }
    for key in ("settling_time", "peak_voltage", "peak_current", "final_error"):
        per_joint = {}
        for j in range(n):
            col = data[:, cols.index(f"{key}_{j + 1}")]
            col = col[np.isfinite(col)]
            per_joint[f"joint_{j + 1}"] = (
                {
                    "p5": float(np.percentile(col, 5)),
                    "p50": float(np.percentile(col, 50)),
                    "p95": float(np.percentile(col, 95)),
                    "max": float(col.max()),
                }
                if col.size
                else None
            )
        out[key] = per_joint
    return out
