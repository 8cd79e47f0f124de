"""Remark 2: from the implemented gains K̄_P, K̄_D, K̄_V to the proof's gains.

The proof of Proposition 1 splits the implemented gains as (11)-(16):

    K̄_P = K̲_P + εK_b + εK_v + β2,   K̄_D = K̲_D − εK_b − εK_v − β3,   K̄_V = K_v + β1,
    β1 = LR⁻¹(K̲_P + K̲_D B + Ψ),  β2 = εLR⁻¹Ψ,  β3 = LR⁻¹(K̲_D A + εΨ),  Ψ = Φ(q_d)ΓΦᵀ(q_d),

and Remark 2 inverts it (all matrices diagonal, so elementwise per joint):

    F4 = (I − LR⁻¹A)⁻¹ B,        F3 = K̄_D + εK_b + εLR⁻¹Ψ,
    F1 = K̄_P − εK_b − εLR⁻¹Ψ + F3 F4 + Ψ,
    F2 = [I − εLR⁻¹ + εLR⁻¹(I − LR⁻¹A)⁻¹B]⁻¹                         (32)
    K_v = (K̄_V − LR⁻¹F1) F2,      K̲_P = K̄_P − εK_b − εK_v − εLR⁻¹Ψ,
    K̲_D = (K̄_D + εK_b + εK_v + εLR⁻¹Ψ)(I − LR⁻¹A)⁻¹,
    K'_P = K_m R⁻¹ K̲_P,  K_D = K_m R⁻¹ K̲_D                                 (21)

Under uncertainty every quantity is an :class:`~rled.core.interval.Interval` enclosing its
values over the :class:`~rled.analysis.certify.uncertainty.MotorBox`.  K_v, K̲_P and K̲_D are
affine in K_b, so its two end points are evaluated exactly; L/R (x below) enters
rationally, so its range is cut into ``pieces`` sub-intervals, each bounded by
interval arithmetic, and the hull taken (the enclosure tightens as ``pieces`` grows);
K_m R⁻¹ multiplies last, as an independent factor.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from rled.analysis.certify.uncertainty import MotorBox
from rled.control.proposition1 import Proposition1, psi
from rled.core.interval import Interval
from rled.core.validation import FloatArray

#: Sub-intervals of each joint's L/R range (more: tighter, slower).
PIECES = 16


@dataclass(frozen=True, kw_only=True)
class Gains:
    """Proposition 1's gains as arrays with a leading batch shape (...).

    Attributes
    ----------
    KP, KD, KV, A, B : ndarray, shape (..., n)
        Diagonals of K̄_P, K̄_D, K̄_V, A, B.
    Gamma : ndarray, shape (..., m)
        Diagonal of Γ.
    epsilon : ndarray, shape (...)
        ε.
    """

    KP: FloatArray
    KD: FloatArray
    KV: FloatArray
    Gamma: FloatArray
    A: FloatArray
    B: FloatArray
    epsilon: FloatArray

    @classmethod
    def of(cls, c: Proposition1) -> Gains:
        """The gains of one controller (batch shape ())."""
        return cls(
            KP=c.KP, KD=c.KD, KV=c.KV, Gamma=c.Gamma, A=c.A, B=c.B, epsilon=np.asarray(c.epsilon)
        )

    def psi(self, phi_desired: FloatArray) -> FloatArray:
        """diag Ψ (:func:`rled.control.proposition1.psi`), shape (..., n) (Ψ is diagonal
        under Assumption 3)."""
        return np.asarray(np.diagonal(psi(phi_desired, self.Gamma), axis1=-2, axis2=-1))


@dataclass(frozen=True, kw_only=True)
class Derived:
    """The proof's matrices (diagonals), each an Interval of shape (..., n)."""

    Psi: Interval
    F1: Interval
    F2: Interval
    F3: Interval
    F4: Interval
    Kv: Interval
    KP_low: Interval
    KD_low: Interval
    KP_prime: Interval
    KD: Interval


def derive(
    gains: Gains, phi_desired: FloatArray, box: MotorBox, *, pieces: int = PIECES
) -> Derived:
    """Remark 2's matrices for every gain set in ``gains`` over every plant in ``box``.

    Parameters
    ----------
    gains : Gains
        Batch shape (...).
    phi_desired : ndarray, shape (n, m)
        Φ(q_d).
    box : MotorBox
        Ranges of L/R, K_b, K_m/R per joint.
    pieces : int
        Sub-intervals of L/R per joint (1 is used when the range is a point).

    Returns
    -------
    Derived
        Enclosures, shape (..., n).
    """
    k = 1 if box.x.degenerate else pieces
    edges = np.linspace(box.x.lo, box.x.hi, k + 1)  # (k+1, n)
    x = Interval(np.concatenate([edges[:-1]] * 2), np.concatenate([edges[1:]] * 2))  # (2k, n)
    kb = np.concatenate(
        [
            np.broadcast_to(box.Kb.lo, (k, box.Kb.lo.size)),
            np.broadcast_to(box.Kb.hi, (k, box.Kb.hi.size)),
        ]
    )  # (2k, n)
    g = _with_piece_axis(gains)
    eps = g.epsilon
    psi = gains.psi(phi_desired)[..., None, :]
    exps = x * eps * psi
    f4 = g.B / (1.0 - x * g.A)
    f3 = exps + (g.KD + eps * kb)
    f1 = f3 * f4 + (g.KP - eps * kb + psi) - exps
    f2 = (1.0 - x * eps + x * eps * f4).reciprocal()
    kv = (g.KV - x * f1) * f2
    kp_low = (g.KP - eps * kb) - eps * kv - exps
    kd_low = (eps * kv + exps + (g.KD + eps * kb)) / (1.0 - x * g.A)
    hull = [v.hull(axis=-2) for v in (f1, f2, f3, f4, kv, kp_low, kd_low)]
    f1h, f2h, f3h, f4h, kvh, kplh, kdlh = hull
    return Derived(
        Psi=Interval(gains.psi(phi_desired)),
        F1=f1h,
        F2=f2h,
        F3=f3h,
        F4=f4h,
        Kv=kvh,
        KP_low=kplh,
        KD_low=kdlh,
        KP_prime=box.kmr * kplh,
        KD=box.kmr * kdlh,
    )


def implementable_gains(
    KP_low: FloatArray,
    KD_low: FloatArray,
    Kv: FloatArray,
    gains: Gains,
    phi_desired: FloatArray,
    x: FloatArray,
    Kb: FloatArray,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """K̄_P, K̄_D, K̄_V from the proof's K̲_P, K̲_D, K_v by (11)-(16), for one plant.

    Parameters
    ----------
    KP_low, KD_low, Kv : ndarray, shape (..., n)
        The proof's gains.
    gains : Gains
        Supplies Γ, A, B and ε (its K̄ fields are ignored).
    phi_desired : ndarray, shape (n, m)
        Φ(q_d).
    x, Kb : ndarray, shape (n,)
        L/R [s] and K_b [V s/rad] of the plant.
    """
    eps = np.asarray(gains.epsilon)[..., None]
    psi = gains.psi(phi_desired)
    beta1 = x * (KP_low + KD_low * gains.B + psi)
    beta2 = eps * x * psi
    beta3 = x * (KD_low * gains.A + eps * psi)
    return (KP_low + eps * Kb + eps * Kv + beta2, KD_low - eps * Kb - eps * Kv - beta3, Kv + beta1)


def _with_piece_axis(g: Gains) -> Gains:
    """Insert the pieces axis before the joint axis (ε gets both trailing axes)."""
    eps = np.asarray(g.epsilon)[..., None, None]
    return Gains(
        KP=g.KP[..., None, :],
        KD=g.KD[..., None, :],
        KV=g.KV[..., None, :],
        Gamma=g.Gamma[..., None, :],
        A=g.A[..., None, :],
        B=g.B[..., None, :],
        epsilon=eps,
    )


def proof_voltage(
    KP_low: Any, KD_low: Any, q_err: Any, vartheta: Any, phi_desired: FloatArray, theta_hat: Any
) -> Any:
    """u_c = −K̲_P q̃ − K̲_D ϑ + Φ(q_d) θ̂, the voltage of the proof's ξ = i − R⁻¹u_c (before (17)).

    u_c is linear, so the same function of the rates (q̇, ϑ̇, dθ̂/dt) gives u̇_c.

    Parameters
    ----------
    KP_low, KD_low : ndarray or Interval, shape (n,)
        The proof's gains K̲_P, K̲_D (intervals over a box).
    q_err, vartheta : ndarray, shape (n,)
        q̃ [rad] and ϑ [rad] (or their rates).
    phi_desired : ndarray, shape (n, m)
        Φ(q_d).
    theta_hat : ndarray, shape (m,)
        θ̂ [V] (or its rate).
    """
    return -(KP_low * q_err) - KD_low * vartheta + phi_desired @ theta_hat
