"""Files of a run: ``trajectory.csv``, ``summary.json``, and atomic writes.

Files are written atomically (a temporary file in the same folder, then
``os.replace``), so an interrupted run never leaves a half-written file.
"""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import IO, Any

import numpy as np

from rled.analysis.metrics import Metrics, summary_dict
from rled.core.validation import FloatArray
from rled.sim.trajectory import Trajectory


def csv_columns(
    traj: Trajectory, extra: Mapping[str, FloatArray] | None = None
) -> tuple[list[str], FloatArray]:
    """Header and data of ``trajectory.csv``.

    Columns: ``t, q1..qn, dq1..dqn, i1..in, u1..un``, then ``theta_hat1..theta_hatm``
    when the controller adapts parameters, then the ``extra`` series (each shape (T,))
    under their own names (``W``, ``dW``, ``bound27`` with ``rled run --lyapunov``).
    """
    n = traj.n
    names = ["t"]
    blocks: list[FloatArray] = [traj.t[:, None]]
    for prefix, arr in (("q", traj.q), ("dq", traj.dq), ("i", traj.current), ("u", traj.voltage)):
        names += [f"{prefix}{j + 1}" for j in range(n)]
        blocks.append(arr)
    if "theta_hat" in traj.controller_states:
        arr = traj.controller_states["theta_hat"]
        names += [f"theta_hat{j + 1}" for j in range(arr.shape[1])]
        blocks.append(arr)
    for key, series in (extra or {}).items():
        names.append(key)
        blocks.append(np.asarray(series)[:, None])
    return names, np.hstack(blocks)


def write_csv(traj: Trajectory, path: Path, extra: Mapping[str, FloatArray] | None = None) -> None:
    """Write ``trajectory.csv`` (SI units, q in rad) atomically (see :func:`csv_columns`)."""
    names, data = csv_columns(traj, extra)

    def dump(f: IO[str]) -> None:
        f.write(",".join(names) + "\n")
        np.savetxt(f, data, delimiter=",", fmt="%.10g")

    atomic_write(path, dump)


def write_summary(m: Metrics, path: Path) -> None:
    """Write ``summary.json`` atomically."""
    text = json.dumps(summary_dict(m), indent=2) + "\n"
    atomic_write(path, lambda f: f.write(text))


def atomic_write(path: Path, dump: Callable[[IO[Any]], Any], *, binary: bool = False) -> None:
    """Call ``dump(file)`` on a temporary file next to ``path``, then rename it into place.

    ``binary`` opens the temporary file in binary mode (for images).
    """
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") if binary else os.fdopen(fd, "w", newline="") as f:
            dump(f)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
