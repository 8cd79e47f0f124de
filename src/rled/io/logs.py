"""Reading a robot's log for identification: ``t, q1..qn, u1..un[, i1..in][, dq1..dqn]``.

The log is UTF-8 CSV text (a byte-order mark allowed, blank lines skipped) of at most
:data:`MAX_BYTES`, its numbers decimal (``1_0``, ``0x10`` and words are refused).  It
must be uniformly sampled: eq. (1) is discretised with the voltage held over each
sample interval (the driver's zero-order hold), so jitter beyond 0.1 % of the step or a
gap is refused with the line where it occurs, as are missing columns, unequal row
lengths, non-numbers and NaN or infinite values.
"""

from __future__ import annotations

import csv
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from rled.analysis.identify.log import Log
from rled.core.errors import ParameterError
from rled.core.validation import FloatArray, IntArray, parse_number

#: Largest relative deviation of a time step from the median step.
JITTER = 1e-3
#: Largest log read [bytes]: an hour of a six-joint arm at 1 kHz is about 130 MiB of CSV.
MAX_BYTES = 512 * 2**20


#: A joint whose logged position spans more than this [rad] moves (many encoder counts:
#: a 4096-count encoder resolves 1.5e-3 rad).
STILL = 0.01


def joints(header: list[str]) -> int:
    """n: the columns q1, q2, ... present in a row, counted from q1."""
    n = 0
    while f"q{n + 1}" in header:
        n += 1
    return n


def _rows(reader: Iterator[list[str]], name: str) -> tuple[list[str], FloatArray, IntArray]:
    """The header, the numbers (rows, columns) and each row's line number, read row by row
    into a growing array (memory in proportion to the numbers, not the text); blank
    lines, a trailing one too, are skipped."""
    header = next((row for row in reader if row), None)
    if header is None:
        raise ParameterError(f"{name}: the log is empty; expected a header t, q1.., u1..")
    header = [h.strip() for h in header]
    twice = sorted({h for h in header if header.count(h) > 1})
    if twice:
        raise ParameterError(f"{name}: column(s) {', '.join(twice)} appear more than once")
    n = joints(header)
    missing = [c for c in ["t", "q1", *(f"u{j + 1}" for j in range(max(n, 1)))] if c not in header]
    if missing:
        raise ParameterError(
            f"{name}: missing column(s) {', '.join(missing)}; expected t, q1..qn, u1..un "
            f"[, i1..in] [, dq1..dqn]; got {', '.join(header)}"
        )
    data, lines, k = np.empty((1024, len(header))), np.empty(1024, dtype=np.intp), 0
    for row in reader:
        if not row:
            continue
        line = getattr(reader, "line_num", k + 2)
        if len(row) != len(header):
            raise ParameterError(
                f"{name}: line {line} has {len(row)} values; expected {len(header)} (the header's)"
            )
        if k == data.shape[0]:
            data, lines = np.resize(data, (2 * k, len(header))), np.resize(lines, 2 * k)
        for c, cell in enumerate(row):
            try:
                data[k, c] = parse_number(cell)
            except ValueError:
                finite = cell.strip().lower().lstrip("+-") not in ("nan", "inf", "infinity")
                raise ParameterError(
                    f"{name}: line {line}, column {header[c]}: expected a "
                    f"{'' if finite else 'finite '}number; got {cell!r}"
                ) from None
        lines[k] = line
        k += 1
    return header, data[:k], lines[:k]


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
        size = path.stat().st_size
        if size > MAX_BYTES:
            raise ParameterError(
                f"{name}: the log is {size / 2**20:.0f} MiB; rled reads logs up to "
                f"{MAX_BYTES // 2**20} MiB (split it, or resample it)"
            )
        with open(path, newline="", encoding="utf-8-sig") as f:
            header, data, lines = _rows(csv.reader(f), name)
    except OSError as exc:
        raise ParameterError(f"{name}: cannot read the log ({exc.strerror})") from None
    except UnicodeDecodeError as exc:
        raise ParameterError(
            f"{name}: byte {exc.start} is not UTF-8 text; expected a CSV log (t, q1.., u1..)"
        ) from None
    except csv.Error as exc:  # a NUL byte, a field over the csv module's limit
        raise ParameterError(f"{name}: not a CSV log ({exc})") from None
    n = joints(header)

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
            f"{name}: line {lines[bad[0] + 1]}: time does not increase "
            f"(t = {float(t[bad[0] + 1])!r} after {float(t[bad[0]])!r})"
        )
    step = float(np.median(steps))
    bad = np.flatnonzero(np.abs(steps - step) > JITTER * step)
    if bad.size:
        raise ParameterError(
            f"{name}: line {lines[bad[0] + 1]}: the time step is {steps[bad[0]]:.6g} s, not the "
            f"log's {step:.6g} s (non-uniform or gappy time stamps; resample the log)"
        )
    q, u = block("q", True), block("u", True)
    assert q is not None and u is not None
    dq = block("dq", False)
    if dq is not None:
        for j in range(n):
            moved = float(np.ptp(q[:, j]))
            if moved > STILL and not np.any(dq[:, j]):
                raise ParameterError(
                    f"{name}: dq{j + 1} is 0 in every row while q{j + 1} moves by "
                    f"{moved:.3g} rad (a velocity column never filled?); fill it, or drop "
                    "the dq columns and rled differentiates q"
                )
    return Log(t=t, q=q, u=u, i=block("i", False), dq=dq, source=name)
