"""RODAS's iteration matrix factored on a pivot order fixed by its structure, as
straight-line code generated per loop structure.

Every step of RODAS (:mod:`rled.sim.rosenbrock`) factors W = I/(hγ) − J and solves six
systems with it; by dense LU with partial pivoting that was about half of a step of
the paper's loop (measured, issue 27).  A closed loop's Jacobian is sparse (the
paper's arm: 38 of 121 entries; q' = q̇, the adaptive estimates enter only the
voltages), its structure is known from the trace (:mod:`rled.sim.generated`), and on
the pivot order chosen here from that structure alone the factors fill in little,
so the factorisation and the solve are written out for the structure as code with
no loops and no index arrays: 3.9x faster than the dense ones on the paper's loop
(``benchmarks/bench_compiled.py --only lu``).

The order is Markowitz's (H. M. Markowitz, "The elimination form of the inverse and its
application to linear programming", Management Science 3 (1957) 255-269), on the
diagonal: at each step the remaining diagonal entry with the least (r − 1)(c − 1), r
and c the entries of its row and column among those remaining, fill included; ties to
the lowest index.  Pivots fixed before any value is known carry no guarantee, so
each factorisation is checked: a pivot zero or not finite, or factors with
‖ |L| |U| ‖∞ > :data:`GROWTH` ‖W‖∞, refuse it, and the caller factors W densely by
partial pivoting instead.  The test bounds the backward error of the solves:
(W + ΔW) x̂ = b with |ΔW| ≤ γ_{3w} |L| |U| (N. J. Higham, *Accuracy and Stability of
Numerical Algorithms*, 2nd ed., SIAM (2002), Theorem 9.4), so ‖ΔW‖∞ ≤ γ_{3w}
GROWTH ‖W‖∞, the bound partial pivoting gives with growth GROWTH.

"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np
from numba.extending import register_jitable

from rled.core.validation import FloatArray

#: The growth test's bound: factors with ‖ |L| |U| ‖∞ ≤ GROWTH ‖W‖∞ are kept, others
#: refused (module docstring).
GROWTH = 10.0


@dataclass(frozen=True)
class Plan:
    """The elimination plan of a w × w matrix (module docstring), in the matrix's own
    indices.

    Parameters
    ----------
    order : tuple of int
        The pivots, in the order they are eliminated (w).
    below : tuple of tuple of int
        Per pivot, the rows below it that it updates (its multipliers' rows).
    right : tuple of tuple of int
        Per pivot, the columns right of it (its row of U).
    """

    order: tuple[int, ...]
    below: tuple[tuple[int, ...], ...]
    right: tuple[tuple[int, ...], ...]

    @property
    def updates(self) -> int:
        """The multiply-adds of a factorisation on the plan (the length of its code)."""
        return sum(len(b) * (len(r) + 1) for b, r in zip(self.below, self.right, strict=True))


def elimination_plan(nonzeros: Iterable[tuple[int, int]], width: int) -> Plan:
    """The elimination plan of a w × w matrix whose entries outside ``nonzeros`` and the
    diagonal are zero for every value (module docstring).

    Parameters
    ----------
    nonzeros : iterable of (int, int)
        (row, column) of the entries that may be nonzero.
    width : int
        w.
    """
    full = np.eye(width, dtype=bool)
    for i, j in nonzeros:
        full[i, j] = True
    remaining = list(range(width))
    order, below, right = [], [], []
    while remaining:
        sub = full[np.ix_(remaining, remaining)]
        rows, cols = sub.sum(axis=1), sub.sum(axis=0)
        k = remaining[int(np.argmin((rows - 1) * (cols - 1)))]  # first of the least
        remaining.remove(k)
        lower = tuple(i for i in remaining if full[i, k])
        upper = tuple(j for j in remaining if full[k, j])
        full[np.ix_(lower, upper)] = True  # the fill
        order.append(k)
        below.append(lower)
        right.append(upper)
    return Plan(order=tuple(order), below=tuple(below), right=tuple(right))


def factor_source(plan: Plan, nonzeros: Iterable[tuple[int, int]]) -> list[str]:
    """``factor(a, rec)``: the LU of the w × w matrix at the pointer ``a`` (row-major) in
    place on the plan's pivots, straight-line code, 1/u_kk into ``rec``; returns False,
    ``a`` partly factored, where a pivot is zero or not finite or the growth test fails
    (module docstring).

    Parameters
    ----------
    plan : Plan
        The plan (:func:`elimination_plan`).
    nonzeros : iterable of (int, int)
        The entries of the matrix that may be nonzero (the plan's, without the fill).
    """
    order, below, right = plan.order, plan.below, plan.right
    w = len(order)
    rows: dict[int, list[int]] = {i: [i * w + i] for i in range(w)}
    for i, j in sorted(set(nonzeros)):
        if i != j:
            rows[i].append(i * w + j)
    sums = ", ".join(" + ".join(f"abs(a[{k}])" for k in rows[i]) for i in range(w))
    lines = ["def factor(a, rec):", f"    norm = max({sums})  # ‖A‖∞"]
    for m, k in enumerate(order):  # a zero pivot gives rec = inf, tested at the end
        lines.append(f"    rec[{k}] = 1.0 / a[{k * w + k}]")
        for i in below[m]:
            lines.append(f"    a[{i * w + k}] *= rec[{k}]")
            lines += [f"    a[{i * w + j}] -= a[{i * w + k}] * a[{k * w + j}]" for j in right[m]]
    terms = {i: [f"u{i}"] for i in range(w)}  # (|L| |U| e)_i, L's unit diagonal first
    for m, k in enumerate(order):
        u = "".join(f" + abs(a[{k * w + j}])" for j in right[m])
        lines.append(f"    u{k} = abs(a[{k * w + k}]){u}")  # (|U| e)_k
        for i in below[m]:
            terms[i].append(f"abs(a[{i * w + k}]) * u{k}")
    growth = ", ".join(" + ".join(terms[i]) for i in range(w))
    pivots = " + ".join(f"abs(rec[{k}])" for k in range(w))
    return [
        *lines,
        f"    growth = max({growth})",
        f"    return {pivots} < math.inf and norm < math.inf and growth <= {GROWTH!r} * norm",
    ]


def solve_source(plan: Plan) -> list[str]:
    """``solve(a, rec, b)``: b ← A⁻¹ b at the pointers, with the factors of
    :func:`factor_source`'s ``factor`` on the same plan, straight-line code.

    Parameters
    ----------
    plan : Plan
        The plan (:func:`elimination_plan`).
    """
    order, below, right = plan.order, plan.below, plan.right
    w = len(order)
    lines = ["def solve(a, rec, b):"]
    for m, k in enumerate(order):  # L, in pivot order
        lines += [f"    b[{i}] -= a[{i * w + k}] * b[{k}]" for i in below[m]]
    for m in range(w - 1, -1, -1):  # U, backwards
        k = order[m]
        terms = "".join(f" - a[{k * w + j}] * b[{j}]" for j in right[m])
        lines.append(f"    b[{k}] = (b[{k}]{terms}) * rec[{k}]")
    return lines


@register_jitable(error_model="numpy")
def dense_factor(a: FloatArray, piv: np.ndarray) -> bool:
    """LU with partial pivoting in place (Doolittle, unit lower factor below the
    diagonal); False if a pivot vanishes."""
    w = a.shape[0]
    for k in range(w):
        p = k
        big = abs(a[k, k])
        for i in range(k + 1, w):
            if abs(a[i, k]) > big:
                big, p = abs(a[i, k]), i
        piv[k] = p
        if big == 0.0:
            return False
        if p != k:
            for j in range(w):
                a[k, j], a[p, j] = a[p, j], a[k, j]
        inv = 1.0 / a[k, k]
        for i in range(k + 1, w):
            a[i, k] *= inv
            f = a[i, k]
            if f != 0.0:
                for j in range(k + 1, w):
                    a[i, j] -= f * a[k, j]
    return True


@register_jitable(error_model="numpy")
def dense_solve(a: FloatArray, piv: np.ndarray, b: FloatArray) -> None:
    """b ← A⁻¹ b with the factors of :func:`dense_factor`."""
    w = a.shape[0]
    for k in range(w):
        p = piv[k]
        if p != k:
            b[k], b[p] = b[p], b[k]
    for i in range(w):
        s = b[i]
        for j in range(i):
            s -= a[i, j] * b[j]
        b[i] = s
    for i in range(w - 1, -1, -1):
        s = b[i]
        for j in range(i + 1, w):
            s -= a[i, j] * b[j]
        b[i] = s / a[i, i]
