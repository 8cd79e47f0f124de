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

import numpy as np

from rled.analysis.certify.remark2 import Derived, Gains
from rled.analysis.certify.uncertainty import MotorBox
from rled.core.interval import Interval
from rled.core.validation import FloatArray
from rled.model.robots.protocol import RobotBounds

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
    return np.asarray((0.5 * np.min(B, axis=-1) * bounds.d_m - bounds.d_M) / (2.0 * bounds.k_c))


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
    kg, dm, dM = bounds.k_g, bounds.d_m, bounds.d_M
    eps = np.asarray(gains.epsilon, dtype=float)
    ones = np.ones_like(eps)
    kpp, kd = derived.KP_prime, derived.KD
    lm_kpp, lm_kd_ab = kpp.min(), (kd * (gains.A / gains.B)).min()
    lm_kd_b = (kd / gains.B).min()
    lM_kd = kd.max()
    lM_A = np.max(gains.A, axis=-1)
    lhs: dict[str, Interval | FloatArray] = {
        "10a": np.min(gains.B, axis=-1),
        "10b": ones,
        "25": lm_kpp,
        "26a": 0.5 * (lm_kpp / dM).sqrt(),
        "26b": 0.5 * (lm_kd_b / dM).sqrt(),
        "28a": lm_kpp,
        "28b": (lm_kpp - kg) * lm_kd_ab / (kpp.max() + lM_kd + kg).square(),
        "29a": lm_kd_ab,
        "29b": (kd * gains.A).min() * dm / (2.0 * (lM_A * dM) ** 2),
        "30": certified_radius(gains.B, bounds),
        "31": lm_kd_ab / (2.0 * lM_kd),
        "32": derived.F2.min(),
        "Kv": derived.Kv.min(),
        "KP_low": derived.KP_low.min(),
        "KD_low": derived.KD_low.min(),
    }
    rhs: dict[str, FloatArray] = {
        "10a": 2.0 * dM / dm * ones,
        "10b": (box.x * gains.A).max().hi,
        "25": 4.0 * kg * ones,
        "26a": eps,
        "26b": eps,
        "28a": kg * ones,
        "28b": eps,
        "29a": 0.0 * ones,
        "29b": eps,
        "30": radius * ones,
        "31": eps,
        "32": 0.0 * ones,
        "Kv": 0.0 * ones,
        "KP_low": 0.0 * ones,
        "KD_low": 0.0 * ones,
    }
    low = {k: (v.lo if isinstance(v, Interval) else np.asarray(v)) for k, v in lhs.items()}
    # a NaN bound (from an unbounded enclosure) must never certify anything
    low = {k: np.where(np.isnan(v), -np.inf, v) for k, v in low.items()}
    return ConditionValues(lhs=low, rhs={k: np.asarray(v, dtype=float) for k, v in rhs.items()})
