"""The computed certificate's branch and bound (:mod:`rled.analysis.certify.computed`,
step 2): 𝓜̃ᵀP + P𝓜̃ + 2αP ≼ 0 proved over the set's box of q, at every corner of the motor
box and every vertex of the set's box of velocities, in outward-rounded interval
arithmetic, splitting the q-boxes that fail."""

from __future__ import annotations

from collections import deque

import numpy as np

from rled.analysis.certify.error_loop import ErrorLoop, cells, rate_vertices
from rled.core.interval import Interval
from rled.core.interval_matrix import matmul, negative_definite, transpose
from rled.core.validation import FloatArray

#: Cells (q-box, corner of θ, vertex of y) enclosed and tested at once.
BATCH = 4096


def branch_and_bound(loop: ErrorLoop, p: FloatArray, s: FloatArray, corners: Interval,
                     q_range: FloatArray, rates: FloatArray, fixed: Interval,
                     max_cells: int) -> tuple[int, str, bool]:  # fmt: skip
    """Test 𝓜̃ᵀP + P𝓜̃ + fixed ≼ 0 over boxes of q, every |y_j| ≤ r_j, at every corner of
    θ, splitting each failing box along its widest side until all pass or the budget
    ends.  A cell (corner of θ, vertex of y) that passes on a box passes on every box
    inside it (the enclosure over the larger box holds the smaller's matrices), so a
    box's halves test only the cells that failed on it.

    Parameters
    ----------
    loop : ErrorLoop
        The loop in error coordinates.
    p, s : ndarray
        V = zᵀPz, z = x / s; shapes (5n, 5n) and (5n,).
    corners : Interval, shape (V, 4, n)
        The corners of the motor box.
    q_range : ndarray, shape (n, 2)
        The set's box of q [rad].
    rates : ndarray, shape (n,)
        |q̇_j| ≤ r_j on the set [rad/s].
    fixed : Interval, shape (5n, 5n)
        The term added to 𝓜̃ᵀP + P𝓜̃ (2αP).
    max_cells : int
        Budget of q-boxes.

    Returns
    -------
    tested : int
        q-boxes tested.
    failure : str
        Where the proof gave out ("" where it holds).
    holds : bool
        Whether every box passed.
    """
    n = loop.n
    ys = rate_vertices(rates)
    every = np.arange(corners.lo.shape[0] * ys.shape[0])
    boxes = deque([(q_range[:, 0].copy(), q_range[:, 1].copy(), every)])
    tested = 0
    pi = Interval(p)
    similarity = Interval(s[None, :] / s[:, None])  # 𝓜̃ = S⁻¹𝓜S
    while boxes:
        batch = [boxes.popleft()]
        count = batch[0][2].size
        while boxes and count + boxes[0][2].size <= BATCH:
            batch.append(boxes.popleft())
            count += batch[-1][2].size
        tested += len(batch)
        owner = np.concatenate([np.full(b[2].size, k) for k, b in enumerate(batch)])
        cell = np.concatenate([b[2] for b in batch])
        lo = np.stack([b[0] for b in batch])
        hi = np.stack([b[1] for b in batch])
        big = loop.enclosure(*cells(lo, hi, corners, ys, owner, cell))
        x = matmul(pi[None], big * similarity[None])
        held, margins = negative_definite(x + transpose(x) + fixed[None])
        failed = ~np.asarray(held, dtype=bool)
        for k in np.unique(owner[failed]):
            mine = owner == k
            if tested + len(boxes) + 2 > max_cells:
                where = ", ".join(f"q{j + 1} in [{lo[k, j]:.4g}, {hi[k, j]:.4g}]"
                                  for j in range(n))  # fmt: skip
                words = (f"the bound on dV/dt + 2 alpha V is {margins[mine].max():.3g} > 0 at "
                         f"{where} (the budget of {max_cells} boxes ran out)")  # fmt: skip
                return tested, words, False
            failing = cell[mine & failed]
            side = int(np.argmax(hi[k] - lo[k]))
            mid = 0.5 * (lo[k, side] + hi[k, side])
            left_hi, right_lo = hi[k].copy(), lo[k].copy()
            left_hi[side], right_lo[side] = mid, mid
            boxes += [(lo[k], left_hi, failing), (right_lo, hi[k], failing)]
    return tested, "", True
