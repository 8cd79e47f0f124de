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
values over the :class:`~rled.model.uncertainty.MotorBox`.  K_v, K̲_P and K̲_D are
affine in K_b, so its two end points are evaluated exactly; L/R (x below) enters
rationally, so its range is cut into ``pieces`` sub-intervals, each bounded by
interval arithmetic, and the hull taken (the enclosure tightens as ``pieces`` grows);
K_m R⁻¹ multiplies last, as an independent factor.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from rled.control.proposition1 import Proposition1, psi
from rled.core import interval as iv
from rled.core.interval import Interval
from rled.core.validation import FloatArray
from rled.model.uncertainty import MotorBox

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
    xlo, xhi, kb = pieces_of(box, pieces)
    g = _with_piece_axis(gains)
    psi = gains.psi(phi_desired)[..., None, :]
    with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
        ends = piece(xlo, xhi, kb, g.epsilon, psi, g.KP, g.KD, g.KV, g.A, g.B)
    parts = [Interval(ends[2 * j], ends[2 * j + 1]) for j in range(7)]
    f1h, f2h, f3h, f4h, kvh, kplh, kdlh = [v.hull(axis=-2) for v in parts]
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


def pieces_of(box: MotorBox, pieces: int) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The pieces Remark 2 is evaluated on: each joint's L/R range cut into ``pieces``
    sub-intervals (one when the range is a point), each with K_b at its lower and at its
    upper end.

    Parameters
    ----------
    box : MotorBox
        Ranges of L/R and K_b per joint.
    pieces : int
        Sub-intervals of L/R per joint.

    Returns
    -------
    xlo, xhi, kb : ndarray, shape (2k, n)
        The pieces' L/R ends [s] and K_b [V s/rad]: the k pieces at K_b's lower end,
        then the k at its upper end.
    """
    k = 1 if box.x.degenerate else pieces
    edges = np.linspace(box.x.lo, box.x.hi, k + 1)  # (k+1, n)
    n = box.Kb.lo.size
    kb = np.concatenate([np.broadcast_to(box.Kb.lo, (k, n)), np.broadcast_to(box.Kb.hi, (k, n))])
    return np.concatenate([edges[:-1]] * 2), np.concatenate([edges[1:]] * 2), kb


def piece(
    xlo: Any, xhi: Any, kb: Any, eps: Any, psi: Any, KP: Any, KD: Any, KV: Any, A: Any, B: Any
) -> tuple[Any, ...]:
    """Remark 2's (32) on one piece: L/R in [xlo, xhi] and K_b at one end point.

    The one definition of the enclosure: :func:`derive` evaluates it on numpy arrays of
    every piece and gain set at once, and the search's compiled kernel
    (:mod:`rled.analysis.certify.compiled`) on scalars, with the same operations in the
    same order, hence the same bounds to the bit.  Every operation is an interval one,
    rounded outwards, the sums and products of exact numbers (K̄_D + εK_b) included.

    Parameters
    ----------
    xlo, xhi : float or ndarray
        The piece of L/R [s].
    kb : float or ndarray
        K_b [V s/rad] (an end point: the quantities are affine in it).
    eps, psi : float or ndarray
        ε [1/s] and diag Ψ [V].
    KP, KD, KV, A, B : float or ndarray
        The implemented gains' diagonals (A and B [1/s]).

    Returns
    -------
    tuple
        Lower and upper ends of F1, F2, F3, F4, K_v, K̲_P, K̲_D, in that order (14 values,
        of the arguments' broadcast shape).
    """
    exps = iv.mul(*iv.mul(xlo, xhi, eps, eps), psi, psi)  # x ε Ψ
    den = iv.sub(1.0, 1.0, *iv.mul(xlo, xhi, A, A))  # I − LR⁻¹A
    inv_den = iv.recip(*den)
    f4 = iv.mul(B, B, *inv_den)
    eps_kb = iv.mul(eps, eps, kb, kb)  # every sum of exact numbers rounds outwards too
    kd_eps = iv.add(KD, KD, *eps_kb)
    f3 = iv.add(*exps, *kd_eps)
    kp_kb = iv.sub(KP, KP, *eps_kb)
    f1 = iv.sub(*iv.add(*iv.mul(*f3, *f4), *iv.add(*kp_kb, psi, psi)), *exps)
    xe = iv.mul(xlo, xhi, eps, eps)
    f2 = iv.recip(*iv.add(*iv.sub(1.0, 1.0, *xe), *iv.mul(*xe, *f4)))
    kv = iv.mul(*iv.sub(KV, KV, *iv.mul(xlo, xhi, *f1)), *f2)
    eps_kv = iv.mul(*kv, eps, eps)
    kp_low = iv.sub(*iv.sub(*kp_kb, *eps_kv), *exps)
    kd_low = iv.mul(*iv.add(*iv.add(*eps_kv, *exps), *kd_eps), *inv_den)
    return (*f1, *f2, *f3, *f4, *kv, *kp_low, *kd_low)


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
