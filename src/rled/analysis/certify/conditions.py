"""Every stability condition of Proposition 1, evaluated soundly and in batches.

Each condition is written "lhs > rhs".  Under uncertainty ``lhs`` is a lower bound of
the left side and ``rhs`` an upper bound of the right side over the whole box, so
``lhs > rhs`` certifies every plant in the box (:mod:`rled.analysis.certify.remark2` explains the
enclosure; the robot constants d_m, d_M, k_g, k_c are the robot-box bounds of
:meth:`rled.model.robots.Robot.bounds`).  With zero uncertainty both are nominal values.
All matrices are diagonal, so λ_m and λ_M are the smallest and largest diagonal entry.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from rled.analysis.certify.remark2 import Derived, Gains
from rled.core import interval as iv
from rled.core.interval import Interval
from rled.core.validation import FloatArray
from rled.model.robots.protocol import RobotBounds
from rled.model.uncertainty import MotorBox

#: (id, the condition in words), in the order they are reported.
CONDITIONS: tuple[tuple[str, str], ...] = (
    ("10a", "λm(B) > 2 d_M / d_m  (10)"),
    ("10b", "1 > λM(L R⁻¹ A)  (10)"),
    ("25", "λm(K'P) > 4 k_g  (25)"),
    ("26a", "½ √(λm(K'P) / d_M) > ε  (26)"),
    ("26b", "½ √(λm(K_D B⁻¹) / d_M) > ε  (26)"),
    ("28a", "λm(K'P) > k_g  (28)"),
    ("28b", "(λm(K'P) − k_g) λm(K_D B⁻¹A) / (λM(K'P) + λM(K_D) + k_g)² > ε  (28)"),
    ("29a", "λm(K_D B⁻¹ A) > 0  (29)"),
    ("29b", "λm(K_D A) d_m / (2 (λM(A) d_M)²) > ε  (29)"),
    ("30", "(½ λm(B) d_m − d_M) / (2 k_c) > r  (30)"),
    ("31", "λm(K_D B⁻¹ A) / (2 λM(K_D)) > ε  (31)"),
    ("32", "λm(F2) > 0, F2 positive definite  (32)"),
    ("Kv", "λm(K_v) > 0  (Remark 2)"),
    ("KP_low", "λm(K̲_P) > 0  (Remark 2)"),
    ("KD_low", "λm(K̲_D) > 0  (Remark 2)"),
)


@dataclass(frozen=True)
class ConditionValues:
    """Worst-case sides of every condition, each array of the gains' batch shape."""

    lhs: dict[str, FloatArray]
    rhs: dict[str, FloatArray]

    def holds(self, cid: str) -> FloatArray:
        """Boolean array: condition ``cid`` is certified."""
        return np.asarray(self.lhs[cid] > self.rhs[cid])

    def all_hold(self) -> FloatArray:
        """Boolean array: every condition is certified."""
        return np.asarray(np.logical_and.reduce([self.holds(cid) for cid, _ in CONDITIONS]))


def certified_radius(B: FloatArray, bounds: RobotBounds) -> FloatArray:
    """Largest r satisfying (30): (½ λm(B) d_m − d_M) / (2 k_c), shape (...)."""
    return np.asarray(radius_of(np.min(B, axis=-1), bounds.d_m, bounds.d_M, bounds.k_c))


def radius_of(B_min: Any, dm: float, dM: float, kc: float) -> Any:
    """(30)'s left side (½ λm(B) d_m − d_M) / (2 k_c) from λm(B) [1/s], rounded down."""
    top = iv.sub(*iv.mul(0.5 * B_min, 0.5 * B_min, dm, dm), dM, dM)
    return iv.down(top[0] / (2.0 * kc))  # k_c ≥ 0 exact: ±∞ when 0 (no Coriolis)


def evaluate(
    gains: Gains, derived: Derived, box: MotorBox, bounds: RobotBounds, radius: float
) -> ConditionValues:
    """Worst-case lhs and rhs of every condition in :data:`CONDITIONS`.

    Parameters
    ----------
    gains : Gains
        Batch shape (...).
    derived : Derived
        From :func:`rled.analysis.certify.remark2.derive` for the same gains and box.
    box : MotorBox
        The motor box (for λM(L R⁻¹ A)).
    bounds : RobotBounds
        d_m, d_M, k_g, k_c valid over the robot box.
    radius : float
        r of condition (30).
    """
    eps = np.asarray(gains.epsilon, dtype=float)
    kpp, kd = derived.KP_prime, derived.KD
    kpp_min, kpp_max = kpp.min(), kpp.max()
    kd_ab = (kd * Interval(*iv.div(gains.A, gains.A, gains.B, gains.B))).min()
    kd_b = (kd / gains.B).min()
    kd_max, kd_a = kd.max(), (kd * gains.A).min()
    lhs = np.empty((len(CONDITIONS), *eps.shape))
    rhs = np.empty_like(lhs)
    with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
        sides(
            lhs, rhs, np.min(gains.B, axis=-1), np.max(gains.A, axis=-1),
            (box.x * gains.A).max().hi, kpp_min.lo, kpp_min.hi, kpp_max.lo, kpp_max.hi,
            kd_max.lo, kd_max.hi, kd_ab.lo, kd_ab.hi, kd_b.lo, kd_b.hi, kd_a.lo, kd_a.hi,
            derived.F2.min().lo, derived.Kv.min().lo, derived.KP_low.min().lo,
            derived.KD_low.min().lo, eps, bounds.k_g, bounds.d_m, bounds.d_M, bounds.k_c, radius,
        )  # fmt: skip
    ids = [cid for cid, _ in CONDITIONS]
    return ConditionValues(
        lhs={cid: np.asarray(lhs[k]) for k, cid in enumerate(ids)},
        rhs={cid: np.asarray(rhs[k]) for k, cid in enumerate(ids)},
    )


def sides(
    lhs: Any, rhs: Any, B_min: Any, A_max: Any, xA_max: Any,
    kpp_min_lo: Any, kpp_min_hi: Any, kpp_max_lo: Any, kpp_max_hi: Any,
    kd_max_lo: Any, kd_max_hi: Any, kd_ab_lo: Any, kd_ab_hi: Any, kd_b_lo: Any, kd_b_hi: Any,
    kd_a_lo: Any, kd_a_hi: Any, f2_min: Any, kv_min: Any, kpl_min: Any, kdl_min: Any,
    eps: Any, kg: float, dm: float, dM: float, kc: float, radius: float,
) -> None:  # fmt: skip
    """Every condition's worst-case sides from the reduced enclosures, into lhs and rhs.

    The one definition of the conditions' formulas (:data:`CONDITIONS`):
    :func:`evaluate` calls it on numpy arrays of a batch, and the search's compiled
    kernel (:mod:`rled.analysis.certify.compiled`) on one candidate's scalars.  The
    interval arguments come as (lo, hi) ends: λm(K'_P), λM(K'_P), λM(K_D), λm(K_D B⁻¹A),
    λm(K_D B⁻¹), λm(K_D A); of F2, K_v, K̲_P, K̲_D only the least lower end counts.

    Parameters
    ----------
    lhs, rhs : ndarray, shape (len(CONDITIONS), ...)
        Receive the lower bound of each left side (NaN, from an unbounded enclosure,
        becomes −∞: it must never certify) and the upper bound of each right side.
    B_min, A_max : float or ndarray
        λm(B) and λM(A) [1/s].
    xA_max : float or ndarray
        Upper bound of λM(L R⁻¹ A).
    kpp_min_lo, kpp_min_hi, kpp_max_lo, kpp_max_hi : float or ndarray
        λm(K'_P) and λM(K'_P) [N m/rad].
    kd_max_lo, kd_max_hi : float or ndarray
        λM(K_D) [N m s/rad].
    kd_ab_lo, kd_ab_hi, kd_b_lo, kd_b_hi, kd_a_lo, kd_a_hi : float or ndarray
        λm(K_D B⁻¹A), λm(K_D B⁻¹), λm(K_D A).
    f2_min, kv_min, kpl_min, kdl_min : float or ndarray
        Lower ends of λm(F2), λm(K_v), λm(K̲_P), λm(K̲_D).
    eps : float or ndarray
        ε [1/s].
    kg, dm, dM, kc : float
        The robot bounds k_g, d_m, d_M, k_c.
    radius : float
        r of condition (30).
    """
    half_kpp_dm = iv.mul(*iv.sqrt(*iv.div(kpp_min_lo, kpp_min_hi, dM, dM)), 0.5, 0.5)
    half_kdb_dm = iv.mul(*iv.sqrt(*iv.div(kd_b_lo, kd_b_hi, dM, dM)), 0.5, 0.5)
    top = iv.mul(*iv.sub(kpp_min_lo, kpp_min_hi, kg, kg), kd_ab_lo, kd_ab_hi)
    bottom = iv.square(*iv.add(*iv.add(kpp_max_lo, kpp_max_hi, kd_max_lo, kd_max_hi), kg, kg))
    scale29 = iv.mul(*iv.square(*iv.mul(A_max, A_max, dM, dM)), 2.0, 2.0)
    zero = 0.0 * eps
    # one entry per condition, in the order of CONDITIONS: (left side's lower bound,
    # right side's upper bound)
    pairs = (
        (B_min, iv.div(2.0 * dM, 2.0 * dM, dm, dm)[1] + zero),  # 10a
        (1.0 + zero, xA_max),  # 10b
        (kpp_min_lo, 4.0 * kg + zero),  # 25
        (half_kpp_dm[0], eps),  # 26a
        (half_kdb_dm[0], eps),  # 26b
        (kpp_min_lo, kg + zero),  # 28a
        (iv.div(*top, *bottom)[0], eps),  # 28b
        (kd_ab_lo, zero),  # 29a
        (iv.div(*iv.mul(kd_a_lo, kd_a_hi, dm, dm), *scale29)[0], eps),  # 29b
        (radius_of(B_min, dm, dM, kc), radius + zero),  # 30
        (iv.div(kd_ab_lo, kd_ab_hi, *iv.mul(kd_max_lo, kd_max_hi, 2.0, 2.0))[0], eps),  # 31
        (f2_min, zero),  # 32
        (kv_min, zero),  # Kv
        (kpl_min, zero),  # KP_low
        (kdl_min, zero),  # KD_low
    )
    for k in range(len(pairs)):
        low, high = pairs[k]
        lhs[k] = iv.select(low != low, -np.inf, low)
        rhs[k] = high


def gap(lhs: Any, rhs: Any) -> Any:
    """How far a candidate misses one condition: max(0, 1 − lhs/rhs) where rhs > 0, else
    max(0, −lhs/(|lhs| + 1)); 10 where that is not finite; 0 when it holds."""
    g = iv.select(rhs > 0, 1.0 - lhs / iv.select(rhs > 0, rhs, 1.0), -lhs / (np.abs(lhs) + 1.0))
    g = iv.select(g != g, 10.0, g)
    return np.maximum(0.0, iv.select(np.abs(g) == np.inf, 10.0, g))
