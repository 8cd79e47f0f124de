"""Reading a robot's log for identification: ``t, q1..qn, u1..un[, i1..in][, dq1..dqn]``.

The log must be uniformly sampled: eq. (1) is discretised with the voltage held over each
sample interval (the driver's zero-order hold), so jitter beyond 0.1 % of the step or a
gap is refused with the line where it occurs, as are missing columns, unequal row
lengths, non-numbers and NaN or infinite values.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rled.core.errors import ParameterError
from rled.core.validation import FloatArray

#: Largest relative deviation of a time step from the median step.
JITTER = 1e-3


@dataclass(frozen=True, kw_only=True)
class Log:
    """A uniformly sampled log.

    Parameters
    ----------
    t : ndarray, shape (N,)
        Time stamps [s].
    q, u : ndarray, shape (N, n)
        Link positions [rad] and applied voltages [V] (u_k held over [t_k, t_k+1)).
    i : ndarray, shape (N, n), optional
        Armature currents [A].
    dq : ndarray, shape (N, n), optional
        Link rates [rad/s].
    source : str
        The file, for messages.
    """

    t: FloatArray
    q: FloatArray
    u: FloatArray
    i: FloatArray | None
    dq: FloatArray | None
    source: str

    @property
    def n(self) -> int:
        """Number of joints."""
        return int(self.q.shape[1])

    @property
    def sample_time(self) -> float:
        """T [s], the median step."""
        return float(np.median(np.diff(self.t)))


def read_log(path: Path) -> Log:
    """Read and validate a log (module docstring).

    Parameters
    ----------
    path : Path
        The CSV file, with a header row.

    Raises
    ------
    ParameterError
        Anything the module docstring lists, with the line it is on.
    """
    name = str(path)
    try:
        with open(path, newline="") as f:
            rows = list(csv.reader(f))
    except OSError as exc:
        raise ParameterError(f"{name}: cannot read the log ({exc.strerror})") from None
    if not rows:
        raise ParameterError(f"{name}: the log is empty; expected a header t, q1.., u1..")
    header = [h.strip() for h in rows[0]]
    n = 0
    while f"q{n + 1}" in header:
        n += 1
    missing = [c for c in ["t", "q1", *(f"u{j + 1}" for j in range(max(n, 1)))] if c not in header]
    if missing:
        raise ParameterError(
            f"{name}: missing column(s) {', '.join(missing)}; expected t, q1..qn, u1..un "
            f"[, i1..in] [, dq1..dqn]; got {', '.join(header)}"
        )
    data = np.empty((len(rows) - 1, len(header)))
    for r, row in enumerate(rows[1:]):
        line = r + 2
        if len(row) != len(header):
            raise ParameterError(
                f"{name}: line {line} has {len(row)} values; expected {len(header)} (the header's)"
            )
        for c, cell in enumerate(row):
            try:
                value = float(cell)
            except ValueError:
                raise ParameterError(
                    f"{name}: line {line}, column {header[c]}: expected a number; got {cell!r}"
                ) from None
            if not math.isfinite(value):
                raise ParameterError(
                    f"{name}: line {line}, column {header[c]}: expected a finite number; "
                    f"got {cell!r}"
                )
            data[r, c] = value

    def block(prefix: str, required: bool) -> FloatArray | None:
        cols = [f"{prefix}{j + 1}" for j in range(n)]
        present = [c for c in cols if c in header]
        if not present and not required:
            return None
        if len(present) != n:
            absent = sorted(set(cols) - set(present))
            raise ParameterError(f"{name}: missing column(s) {', '.join(absent)}")
        return data[:, [header.index(c) for c in cols]]

    t = data[:, header.index("t")]
    steps = np.diff(t)
    if t.size < 2:
        raise ParameterError(f"{name}: the log has {t.size} rows; expected many more")
    bad = np.flatnonzero(steps <= 0)
    if bad.size:
        raise ParameterError(
            f"{name}: line {bad[0] + 3}: time does not increase (t = {t[bad[0] + 1]!r} after "
            f"{t[bad[0]]!r})"
        )
    step = float(np.median(steps))
    bad = np.flatnonzero(np.abs(steps - step) > JITTER * step)
    if bad.size:
        raise ParameterError(
            f"{name}: line {bad[0] + 3}: the time step is {steps[bad[0]]:.6g} s, not the "
            f"log's {step:.6g} s (non-uniform or gappy time stamps; resample the log)"
        )
    q, u = block("q", True), block("u", True)
    assert q is not None and u is not None
    return Log(t=t, q=q, u=u, i=block("i", False), dq=block("dq", False), source=name)
