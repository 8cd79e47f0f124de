"""Vectorised interval arithmetic with outward rounding, for sound worst-case bounds.

An :class:`Interval` holds numpy arrays ``lo ≤ hi`` of any (broadcastable) shape, so
one expression bounds a whole batch of candidate gain sets at once.  Every operation
returns an enclosure of the exact range (the natural interval extension), widened by
one ulp outwards (``numpy.nextafter``) so that floating-point rounding can never make
it too narrow.  Dividing by an interval that contains zero gives (−∞, ∞).

Why hand-written: the Python interval packages (``mpmath.iv``, ``pyinterval``) work
on scalars; the gain search evaluates thousands of candidates per call as arrays.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from rled.core.validation import FloatArray

_INF = np.inf
#: Absolute error allowed for numpy's cos and sin (below 1 ulp of 1 in glibc; 4 ulps kept).
TRIG_ERROR = 4 * np.finfo(float).eps
#: Relative margin of the test for a multiple of π inside an interval.
_MARGIN = 1e-12


def down(v: Any) -> Any:
    """The next float below v (rounds a computed lower end outwards)."""
    return np.nextafter(v, -_INF)


def up(v: Any) -> Any:
    """The next float above v (rounds a computed upper end outwards)."""
    return np.nextafter(v, _INF)


# -- the operations on (lo, hi) pairs ---------------------------------------------------
# One definition of each operation for two callers: the Interval class below applies
# them to numpy arrays, and the certificate's compiled search kernel
# (:mod:`rled.analysis.certify.compiled`) to scalars inside numba, which registers them.
# They are therefore branch-free: a choice goes through :func:`select`.


def select(condition: Any, a: Any, b: Any) -> Any:
    """``a`` where ``condition`` holds, else ``b`` (``numpy.where``; the compiled kernel
    overloads it with the scalar ``a if condition else b``)."""
    return np.where(condition, a, b)


def add(alo: Any, ahi: Any, blo: Any, bhi: Any) -> tuple[Any, Any]:
    """[a] + [b], rounded outwards."""
    return down(alo + blo), up(ahi + bhi)


def sub(alo: Any, ahi: Any, blo: Any, bhi: Any) -> tuple[Any, Any]:
    """[a] − [b], rounded outwards."""
    return down(alo - bhi), up(ahi - blo)


def mul(alo: Any, ahi: Any, blo: Any, bhi: Any) -> tuple[Any, Any]:
    """[a] × [b]: the least and largest of the four end-point products, rounded outwards
    (a NaN product, 0 × ∞, propagates)."""
    p, q, r, s = alo * blo, alo * bhi, ahi * blo, ahi * bhi
    lo = np.minimum(np.minimum(p, q), np.minimum(r, s))
    hi = np.maximum(np.maximum(p, q), np.maximum(r, s))
    return down(lo), up(hi)


def recip(lo: Any, hi: Any) -> tuple[Any, Any]:
    """1 / [a]; (−∞, ∞) where [a] contains zero (divisions by zero must not trap)."""
    straddles = (lo <= 0) & (hi >= 0)
    return select(straddles, -_INF, down(1.0 / hi)), select(straddles, _INF, up(1.0 / lo))


def div(alo: Any, ahi: Any, blo: Any, bhi: Any) -> tuple[Any, Any]:
    """[a] / [b] = [a] × (1 / [b])."""
    rlo, rhi = recip(blo, bhi)
    return mul(alo, ahi, rlo, rhi)


def square(lo: Any, hi: Any) -> tuple[Any, Any]:
    """[a]², the exact range (not [a] × [a]), rounded outwards."""
    a, b = lo * lo, hi * hi
    least = select((lo <= 0) & (hi >= 0), 0.0, np.minimum(a, b))
    return down(least), up(np.maximum(a, b))


def sqrt(lo: Any, hi: Any) -> tuple[Any, Any]:
    """√[a] over its non-negative part (negative ends clip to 0), rounded outwards."""
    return down(np.sqrt(np.maximum(lo, 0.0))), up(np.sqrt(np.maximum(hi, 0.0)))


class Interval:
    """Closed intervals [lo, hi], elementwise over arrays.

    Parameters
    ----------
    lo : array_like
        Lower ends.
    hi : array_like, optional
        Upper ends (``lo`` when omitted: a degenerate, exact interval).
    """

    __slots__ = ("hi", "lo")
    lo: FloatArray
    hi: FloatArray
    #: Make numpy arrays defer to Interval's reflected operators (array * Interval).
    __array_ufunc__ = None

    def __init__(self, lo: Any, hi: Any = None) -> None:
        lo_arr = np.asarray(lo, dtype=float)
        hi_arr = lo_arr if hi is None else np.asarray(hi, dtype=float)
        lo_arr, hi_arr = np.broadcast_arrays(lo_arr, hi_arr)
        self.lo, self.hi = lo_arr, hi_arr

    @staticmethod
    def of(value: Interval | Any) -> Interval:
        """``value`` as an Interval (numbers and arrays become exact intervals)."""
        return value if isinstance(value, Interval) else Interval(value)

    def __getitem__(self, index: Any) -> Interval:
        return Interval(self.lo[index], self.hi[index])

    def __repr__(self) -> str:
        return f"Interval(lo={self.lo!r}, hi={self.hi!r})"

    # -- arithmetic --------------------------------------------------------------------
    def __add__(self, other: Interval | Any) -> Interval:
        o = Interval.of(other)
        return Interval(*add(self.lo, self.hi, o.lo, o.hi))

    __radd__ = __add__

    def __neg__(self) -> Interval:
        return Interval(-self.hi, -self.lo)

    def __sub__(self, other: Interval | Any) -> Interval:
        o = Interval.of(other)
        return Interval(*sub(self.lo, self.hi, o.lo, o.hi))

    def __rsub__(self, other: Any) -> Interval:
        return Interval.of(other) - self

    def __mul__(self, other: Interval | Any) -> Interval:
        o = Interval.of(other)
        return Interval(*mul(self.lo, self.hi, o.lo, o.hi))

    __rmul__ = __mul__

    def reciprocal(self) -> Interval:
        """1 / self; (−∞, ∞) where the interval contains zero."""
        with np.errstate(divide="ignore", over="ignore"):  # 1/tiny → ±inf is the right bound
            return Interval(*recip(self.lo, self.hi))

    def __truediv__(self, other: Interval | Any) -> Interval:
        return self * Interval.of(other).reciprocal()

    def __rtruediv__(self, other: Any) -> Interval:
        return Interval.of(other) * self.reciprocal()

    def square(self) -> Interval:
        """self², exact range (not self × self)."""
        return Interval(*square(self.lo, self.hi))

    def sqrt(self) -> Interval:
        """√self over the non-negative part (negative ends clip to 0)."""
        return Interval(*sqrt(self.lo, self.hi))

    def cos(self) -> Interval:
        """cos over each interval: the end points' values, and ±1 where a multiple of π
        lies inside (found with a margin, so a near miss widens, never narrows), widened
        by :data:`TRIG_ERROR` for the library cosine's rounding."""
        a, b = self.lo, self.hi
        ca, cb = np.cos(a), np.cos(b)
        k_lo = np.ceil((a - _MARGIN * (1 + np.abs(a))) / np.pi)
        k_hi = np.floor((b + _MARGIN * (1 + np.abs(b))) / np.pi)
        wide = ~np.isfinite(a) | ~np.isfinite(b) | (b - a >= 2 * np.pi)
        has_max = wide | (k_hi - k_lo >= 1) | ((k_lo <= k_hi) & (np.mod(k_lo, 2) == 0))
        has_min = wide | (k_hi - k_lo >= 1) | ((k_lo <= k_hi) & (np.mod(k_lo, 2) == 1))
        with np.errstate(invalid="ignore"):
            lo = np.where(has_min, -1.0, np.minimum(ca, cb) - TRIG_ERROR)
            hi = np.where(has_max, 1.0, np.maximum(ca, cb) + TRIG_ERROR)
        return Interval(np.maximum(lo, -1.0), np.minimum(hi, 1.0))

    def sin(self) -> Interval:
        """sin over each interval, as cos(x − π/2) with π/2 itself enclosed."""
        return (self - Interval(down(np.pi / 2), up(np.pi / 2))).cos()

    def sum(self, axis: int = -1) -> Interval:
        """Enclosure of the sum over ``axis`` (each partial sum rounded outwards)."""
        lo, hi = np.moveaxis(self.lo, axis, 0), np.moveaxis(self.hi, axis, 0)
        slo, shi = lo[0], hi[0]
        for k in range(1, lo.shape[0]):
            slo, shi = add(slo, shi, lo[k], hi[k])
        return Interval(slo, shi)

    # -- reductions --------------------------------------------------------------------
    def min(self, axis: int = -1) -> Interval:
        """Enclosure of min over ``axis`` (λ_m of a diagonal matrix)."""
        return Interval(self.lo.min(axis=axis), self.hi.min(axis=axis))

    def max(self, axis: int = -1) -> Interval:
        """Enclosure of max over ``axis`` (λ_M of a diagonal matrix)."""
        return Interval(self.lo.max(axis=axis), self.hi.max(axis=axis))

    def hull(self, axis: int) -> Interval:
        """Smallest interval containing all intervals along ``axis``."""
        return Interval(self.lo.min(axis=axis), self.hi.max(axis=axis))

    def magnitude(self) -> FloatArray:
        """max |x| over the interval."""
        return np.maximum(np.abs(self.lo), np.abs(self.hi))

    @property
    def degenerate(self) -> bool:
        """True when every interval is a single point."""
        return bool(np.all(self.lo == self.hi))
