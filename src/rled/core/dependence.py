"""Which columns of a matrix are independent, and what the dependent ones leave identifiable.

A regressor A with dependent columns determines, from y = A θ, only the combinations
E θ whose rows E lie in A's row space.  Which columns to keep, and so which
combinations to report, is a choice; a pivoted QR makes it by comparing column norms,
so between two collinear columns of equal norm rounding in the installed LAPACK decides
(the fresh-machine issue: ``inertial[1]`` or ``rotor_inertia[1]``, from one build to the
next).  Here the choice is made by a stated order, not by rounding:

1. The columns are scaled to unit norm and A = U S Vᵀ (SVD); the rank r counts the
   singular values above ``tolerance`` times the largest, and column c is represented by
   w_c = S_r V_r[c]ᵀ, its coordinates in the r-dimensional column space (the directions
   of the discarded singular values, rounding and noise, are left out).
2. Going through the columns in the given order, a column is kept where its w_c has a
   component, relative to its own norm, above ``tolerance`` outside the span of the
   columns kept before it (Gram-Schmidt, done twice for accuracy); otherwise it is
   dependent on them.  This is the reduced row echelon form of A's row space with the
   columns in that order (Golub & Van Loan, *Matrix Computations*, 4th ed., §5.4 on
   rank-deficient least squares, and the base-parameter literature of robot
   identification: Gautier & Khalil, "Direct calculation of minimum set of inertial
   parameters of serial robots", IEEE TRA 6(3), 1990, which orders the columns the
   same way).
3. The transfer matrix Z (kept × columns) with A = A[:, kept] Z follows from
   W[:, kept] Z = W; Z's entries for the kept columns are the identity.  The parameters
   the data identify are β = Z θ: kept column k's coefficient estimates
   θ_k + Σ_c Z[k, c] θ_c over the dropped columns c it absorbs.

The result depends on the order and on the data's rank, not on which routine ran:
permuting the columns, with the same order of names, gives the same combinations.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from rled.core.errors import ParameterError
from rled.core.validation import FloatArray, IntArray

#: Relative size below which a singular value, a residual or a coefficient counts as zero.
TOLERANCE = 1e-8


@dataclass(frozen=True, kw_only=True)
class Dependence:
    """The independent columns of a matrix and the combinations they stand for.

    Parameters
    ----------
    kept : ndarray of int, shape (r,)
        Indices of the columns kept, ascending.
    dropped : ndarray of int, shape (c - r,)
        Indices of the columns dependent on the kept ones.
    transfer : ndarray, shape (r, c)
        Z with A = A[:, kept] Z (in A's own units); Z[:, kept] is the identity and a
        coefficient below the tolerance is exactly zero.
    order : ndarray of int, shape (c,)
        The ranking the columns were kept by (the order of a combination's terms).
    """

    kept: IntArray
    dropped: IntArray
    transfer: FloatArray
    order: IntArray

    @property
    def rank(self) -> int:
        """The number of independent columns r."""
        return int(self.kept.size)

    def absorbs(self, k: int) -> bool:
        """Whether kept column ``kept[k]`` stands for a combination with dropped ones.

        Parameters
        ----------
        k : int
            Position in :attr:`kept`.
        """
        return bool(np.any(self.transfer[k, self.dropped] != 0.0))

    def combination(self, k: int, names: Sequence[str]) -> str:
        """The combination kept column ``kept[k]`` identifies, in words.

        For example ``inertial[1] + 225*rotor_inertia[1]``: the coefficient of each
        dropped column it absorbs (six significant figures), in A's own units, the
        terms in the ranking's order.

        Parameters
        ----------
        k : int
            Position in :attr:`kept`.
        names : sequence of str
            The name of each of A's columns.
        """
        text = names[int(self.kept[k])]
        for c in self.order:
            z = float(self.transfer[k, c])
            if c in self.dropped and z != 0.0:
                sign = "-" if z < 0 else "+"
                text += f" {sign} {abs(z):.6g}*{names[int(c)]}"
        return text


def dependence(
    A: FloatArray, *, order: Sequence[int] | None = None, tolerance: float = TOLERANCE
) -> Dependence:
    """Rank the columns of ``A`` in ``order`` and keep those independent of the earlier ones.

    Parameters
    ----------
    A : ndarray, shape (rows, c)
        The matrix (a regressor); a column whose norm is under ``tolerance`` times the
        largest column's is a zero column, dependent (on nothing).
    order : sequence of int, optional
        The columns' ranking, a permutation of ``range(c)``: of two dependent columns the
        one ranked first is kept.  Default: the order of ``A``'s columns.
    tolerance : float
        Relative size under which a singular value, residual or coefficient is zero.

    Raises
    ------
    ParameterError
        A non-finite matrix, or an order that is not a permutation of the columns.
    """
    A = np.asarray(A, dtype=float)
    cols = A.shape[1]
    rank_order = np.arange(cols) if order is None else np.asarray(order, dtype=np.intp)
    if sorted(rank_order.tolist()) != list(range(cols)):
        raise ParameterError(f"order must be a permutation of the {cols} columns; got {order}")
    if not np.all(np.isfinite(A)):
        raise ParameterError("the matrix whose columns are ranked has non-finite entries")
    scale = np.linalg.norm(A, axis=0)
    # a column of rounding-sized entries (a regressor's structural zero) is a zero column
    live = scale > tolerance * max(float(scale.max(initial=0.0)), np.finfo(float).tiny)
    scaled = np.where(live, A / np.where(live, scale, 1.0), 0.0)
    _, sv, vt = np.linalg.svd(scaled, full_matrices=False)
    r = int(np.sum(sv > tolerance * sv[0])) if sv.size and sv[0] > 0 else 0
    W = sv[:r, None] * vt[:r]  # (r, c): column c of the scaled A in its column space
    basis: list[FloatArray] = []
    kept: list[int] = []
    for c in rank_order:
        if not live[c]:
            continue
        w = W[:, c].copy()
        norm = float(np.linalg.norm(w))
        for _ in range(2):  # classical Gram-Schmidt, reorthogonalised once
            for b in basis:
                w -= (b @ w) * b
        resid = float(np.linalg.norm(w))
        if norm > 0.0 and resid > tolerance * norm and len(kept) < r:
            basis.append(w / resid)
            kept.append(int(c))
    kept_arr = np.sort(np.array(kept, dtype=np.intp))
    dropped = np.setdiff1d(np.arange(cols), kept_arr).astype(np.intp)
    Z = np.zeros((kept_arr.size, cols))
    if kept_arr.size:
        Z = np.linalg.lstsq(W[:, kept_arr], W, rcond=None)[0]
        Z[np.abs(Z) <= tolerance * max(1.0, float(np.abs(Z).max()))] = 0.0
        Z[:, kept_arr] = np.eye(kept_arr.size)
        # back to A's units: θ_k + Σ Z_kc (s_c / s_k) θ_c
        Z = Z * np.where(live, scale, 0.0)[None, :] / scale[kept_arr][:, None]
    return Dependence(kept=kept_arr, dropped=dropped, transfer=Z, order=rank_order)
