"""The files of a Monte Carlo run: rows appended whole, a resume that never mixes runs,
the summary and the histograms."""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from rled.analysis.metrics import Metrics
from rled.analysis.montecarlo.sampling import Parameter
from rled.core.errors import ParameterError, RLEDError
from rled.core.validation import FloatArray
from rled.io.scenario import Scenario

if TYPE_CHECKING:
    from matplotlib.figure import Figure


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
    return [*cols, "converged"]


def row(index: int, values: FloatArray, m: Metrics | None, n: int) -> str:
    """One CSV line (with its newline) for sample ``index``; ``m`` None: the run failed."""
    if m is None:
        results, converged = np.full(4 * n, math.nan), False
    else:
        results = np.concatenate((m.final_error, m.settling_time, m.peak_voltage, m.peak_current))
        converged = m.converged
    cells = [
        str(index),
        *(format(float(v), ".17g") for v in values),
        *(format(float(v), ".17g") for v in results),
        str(int(converged)),
    ]
    return ",".join(cells) + "\n"


def append_rows(csv: Path, lines: str) -> None:
    """Append whole rows, synced; on a fault (a full disk) cut the file back to where it
    was, so no half row is ever left, and raise one line naming the file.

    Parameters
    ----------
    csv : Path
        ``samples.csv``.
    lines : str
        Complete rows, each ending in a newline.
    """
    size = csv.stat().st_size
    try:
        with open(csv, "a", encoding="utf-8") as f:
            f.write(lines)
            f.flush()
            os.fsync(f.fileno())
    except OSError as exc:
        with open(csv, "r+b") as f:
            f.truncate(size)
        raise RLEDError(
            f"{csv}: cannot append rows ({exc.strerror or exc}); every row before is kept, "
            "rerun with --resume once there is room"
        ) from None


def finished_rows(csv: Path, cols: list[str]) -> int:
    """Count the complete rows, dropping a row cut short by a crash (no newline)."""
    raw = csv.read_bytes()
    if not raw.endswith(b"\n"):
        raw = raw[: raw.rfind(b"\n") + 1]
        with open(csv, "wb") as f:
            f.write(raw)
            f.flush()
            os.fsync(f.fileno())
    lines = raw.decode().splitlines()
    if not lines or lines[0] != ",".join(cols):
        raise ParameterError(f"{csv} has another header; choose another --out")
    return len(lines) - 1


def load(csv: Path) -> tuple[list[str], FloatArray]:
    with open(csv, encoding="utf-8") as f:
        cols = f.readline().strip().split(",")
    data = np.loadtxt(csv, delimiter=",", skiprows=1, ndmin=2)
    return cols, data


def summarise(cols: list[str], data: FloatArray, n: int) -> dict[str, object]:
    conv = data[:, cols.index("converged")] == 1
    out: dict[str, object] = {
        "counts": {
            "samples": int(data.shape[0]),
            "converged": int(conv.sum()),
            "not_converged": int((~conv).sum()),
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


def histograms(
    cols: list[str], data: FloatArray, n: int, nominal: Metrics | None, title: str
) -> Figure:
    """The histograms figure of ``samples.csv`` (settling time, peak |u|, peak |i| of
    each joint), the nominal plant's values and the percentiles marked.

    Parameters
    ----------
    cols : list of str
        The header.
    data : ndarray, shape (N, len(cols))
        The rows.
    n : int
        Joints.
    nominal : Metrics or None
        The nominal plant's run (``None``: it failed, nothing is marked).
    title : str
        What was sampled.
    """
    from rled.io.plots import histogram_figure

    columns, marks = {}, {}
    for j in range(n):
        for key, unit in (("settling_time", "s"), ("peak_voltage", "V"), ("peak_current", "A")):
            label = f"{key.replace('_', ' ')}, joint {j + 1} [{unit}]"
            columns[label] = data[:, cols.index(f"{key}_{j + 1}")]
            nom = np.full(n, np.nan) if nominal is None else getattr(nominal, key)
            if np.isfinite(nom[j]):
                marks[label] = float(nom[j])
    return histogram_figure(columns, marks, title=title)
