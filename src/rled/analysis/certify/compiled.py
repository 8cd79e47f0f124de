"""The certificate of a candidate population, compiled by numba, for the gain searches.

The same enclosure as :func:`rled.analysis.certify.remark2.derive` followed by
:func:`rled.analysis.certify.conditions.evaluate` and
:func:`rled.analysis.certify.conditions.gap`, to the bit: the kernel calls their one
definition (:func:`~rled.analysis.certify.remark2.piece`,
:func:`~rled.analysis.certify.conditions.sides`, the interval operations of
:mod:`rled.core.interval`) on scalars, and only the reductions over pieces and joints
(hull, λm, λM) are written here, as loops.  What it saves is numpy's temporaries: the
vectorised form makes a dozen array passes per interval product over every piece of
every candidate; the loop keeps each piece in registers.  One thread, not ``prange``:
the Monte Carlo's reason (:func:`rled.sim.entries.loops`: numba's thread pools do not
survive a fork) holds for a search run in a forked worker too, and two threads saved
only 0.3 s of a 2 s search.

Loaded on first use (:func:`rled.analysis.gain_space.gaps`), never on ``import rled``.
"""

from __future__ import annotations

from typing import Any

import numba
import numpy as np
from llvmlite import ir
from numba import types
from numba.extending import intrinsic, overload, register_jitable

from rled.analysis.certify import conditions, remark2
from rled.core import interval as iv
from rled.core.validation import FloatArray
from rled.model.robots.protocol import RobotBounds
from rled.model.uncertainty import MotorBox


@overload(iv.select)
def _select(condition: Any, a: Any, b: Any) -> Any:
    """:func:`rled.core.interval.select` on scalars."""

    def impl(condition: Any, a: Any, b: Any) -> Any:  # pragma: no cover - compiled
        return a if condition else b

    return impl


@intrinsic
def _bits(typingctx: Any, v: Any) -> Any:
    """The IEEE 754 bit pattern of a float64, as an int64."""

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        return builder.bitcast(args[0], ir.IntType(64))

    return types.int64(types.float64), codegen


@intrinsic
def _float(typingctx: Any, b: Any) -> Any:
    """The float64 of an IEEE 754 bit pattern."""

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        return builder.bitcast(args[0], ir.DoubleType())

    return types.float64(types.int64), codegen


@overload(iv.down)
def _down(v: Any) -> Any:
    """``numpy.nextafter(v, −∞)`` on a scalar, by its bit pattern (numpy's ufunc is a
    call per value, the largest cost of the kernel): the next float below v."""

    def impl(v: Any) -> Any:  # pragma: no cover - compiled
        if v != v or v == -np.inf:
            return v
        if v == 0.0:
            return -5e-324
        return _float(_bits(v) - 1) if v > 0.0 else _float(_bits(v) + 1)  # type: ignore[call-arg]

    return impl


@overload(iv.up)
def _up(v: Any) -> Any:
    """``numpy.nextafter(v, ∞)`` on a scalar: the next float above v."""

    def impl(v: Any) -> Any:  # pragma: no cover - compiled
        if v != v or v == np.inf:
            return v
        if v == 0.0:
            return 5e-324
        return _float(_bits(v) + 1) if v > 0.0 else _float(_bits(v) - 1)  # type: ignore[call-arg]

    return impl


for _fn in (
    iv.add, iv.sub, iv.mul, iv.recip, iv.div, iv.square, iv.sqrt,
    remark2.piece, conditions.sides, conditions.radius_of, conditions.gap,
):  # fmt: skip
    register_jitable(error_model="numpy")(_fn)


def certified_gaps(
    gains: remark2.Gains, phi_desired: FloatArray, box: MotorBox, bounds: RobotBounds,
    radius: float,
) -> FloatArray:  # fmt: skip
    """The gaps of a population (:func:`rled.analysis.gain_space.gaps`) by
    :func:`population_gaps`, shape (len(CONDITIONS), S).

    Parameters
    ----------
    gains : Gains
        The candidates, batch shape (S,).
    phi_desired : ndarray, shape (n, m)
        Φ(q_d).
    box : MotorBox
        The motor box.
    bounds : RobotBounds
        d_m, d_M, k_g, k_c over the robot box.
    radius : float
        r of condition (30).
    """
    xlo, xhi, kb = remark2.pieces_of(box, remark2.PIECES)
    eps = np.asarray(gains.epsilon, dtype=float)
    out = np.empty((len(conditions.CONDITIONS), eps.size))
    KP, KD, KV, A, B = (
        np.ascontiguousarray(v, dtype=float)
        for v in (gains.KP, gains.KD, gains.KV, gains.A, gains.B)
    )
    population_gaps(
        KP, KD, KV, A, B, eps, gains.psi(phi_desired), xlo, xhi, kb, box.kmr.lo, box.kmr.hi,
        box.x.lo, box.x.hi, np.array([bounds.k_g, bounds.d_m, bounds.d_M, bounds.k_c]),
        float(radius), out,
    )  # fmt: skip
    return out


@numba.njit(cache=True, error_model="numpy")
def population_gaps(
    KP: FloatArray, KD: FloatArray, KV: FloatArray, A: FloatArray, B: FloatArray,
    eps: FloatArray, psi: FloatArray, xlo: FloatArray, xhi: FloatArray, kb: FloatArray,
    kmr_lo: FloatArray, kmr_hi: FloatArray, box_xlo: FloatArray, box_xhi: FloatArray,
    robot: FloatArray, radius: float, out: FloatArray,
) -> None:  # fmt: skip
    """Each candidate's gap to each condition, into ``out``.

    Parameters
    ----------
    KP, KD, KV, A, B : ndarray, shape (S, n)
        The candidates' implemented gains (A and B [1/s]).
    eps : ndarray, shape (S,)
        ε [1/s].
    psi : ndarray, shape (S, n)
        diag Ψ [V] (:meth:`rled.analysis.certify.remark2.Gains.psi`).
    xlo, xhi, kb : ndarray, shape (P, n)
        The pieces (:func:`rled.analysis.certify.remark2.pieces_of`).
    kmr_lo, kmr_hi, box_xlo, box_xhi : ndarray, shape (n,)
        The motor box's K_m/R [N m/V] and L/R [s].
    robot : ndarray, shape (4,)
        k_g, d_m, d_M, k_c.
    radius : float
        r of condition (30).
    out : ndarray, shape (len(CONDITIONS), S)
        Receives the gaps (:func:`rled.analysis.certify.conditions.gap`).
    """
    S, n = KP.shape
    P = xlo.shape[0]
    C = out.shape[0]
    inf = np.inf
    hull, lhs, rhs = np.empty(14), np.empty(C), np.empty(C)  # scratch, reused
    for s in range(S):
        e = eps[s]
        B_min, A_max, xA_max = inf, -inf, -inf
        kpp_min_lo, kpp_min_hi, kpp_max_lo, kpp_max_hi = inf, inf, -inf, -inf
        kd_max_lo, kd_max_hi = -inf, -inf
        kd_ab_lo, kd_ab_hi, kd_b_lo, kd_b_hi, kd_a_lo, kd_a_hi = inf, inf, inf, inf, inf, inf
        f2_min, kv_min, kpl_min, kdl_min = inf, inf, inf, inf
        for j in range(n):
            a, b = A[s, j], B[s, j]
            for h in range(7):
                hull[2 * h], hull[2 * h + 1] = inf, -inf
            for p in range(P):
                ends = remark2.piece(
                    xlo[p, j], xhi[p, j], kb[p, j], e, psi[s, j], KP[s, j], KD[s, j],
                    KV[s, j], a, b,
                )  # fmt: skip
                for h in range(7):
                    hull[2 * h] = np.minimum(hull[2 * h], ends[2 * h])
                    hull[2 * h + 1] = np.maximum(hull[2 * h + 1], ends[2 * h + 1])
            kpp = iv.mul(kmr_lo[j], kmr_hi[j], hull[10], hull[11])  # K'_P = K_m R⁻¹ K̲_P
            kd = iv.mul(kmr_lo[j], kmr_hi[j], hull[12], hull[13])  # K_D = K_m R⁻¹ K̲_D
            kd_ab = iv.mul(kd[0], kd[1], *iv.div(a, a, b, b))
            kd_b = iv.div(kd[0], kd[1], b, b)
            kd_a = iv.mul(kd[0], kd[1], a, a)
            B_min, A_max = np.minimum(B_min, b), np.maximum(A_max, a)
            xA_max = np.maximum(xA_max, iv.mul(box_xlo[j], box_xhi[j], a, a)[1])
            kpp_min_lo, kpp_min_hi = np.minimum(kpp_min_lo, kpp[0]), np.minimum(kpp_min_hi, kpp[1])
            kpp_max_lo, kpp_max_hi = np.maximum(kpp_max_lo, kpp[0]), np.maximum(kpp_max_hi, kpp[1])
            kd_max_lo, kd_max_hi = np.maximum(kd_max_lo, kd[0]), np.maximum(kd_max_hi, kd[1])
            kd_ab_lo, kd_ab_hi = np.minimum(kd_ab_lo, kd_ab[0]), np.minimum(kd_ab_hi, kd_ab[1])
            kd_b_lo, kd_b_hi = np.minimum(kd_b_lo, kd_b[0]), np.minimum(kd_b_hi, kd_b[1])
            kd_a_lo, kd_a_hi = np.minimum(kd_a_lo, kd_a[0]), np.minimum(kd_a_hi, kd_a[1])
            f2_min, kv_min = np.minimum(f2_min, hull[2]), np.minimum(kv_min, hull[8])
            kpl_min, kdl_min = np.minimum(kpl_min, hull[10]), np.minimum(kdl_min, hull[12])
        conditions.sides(
            lhs, rhs, B_min, A_max, xA_max, kpp_min_lo, kpp_min_hi, kpp_max_lo, kpp_max_hi,
            kd_max_lo, kd_max_hi, kd_ab_lo, kd_ab_hi, kd_b_lo, kd_b_hi, kd_a_lo, kd_a_hi,
            f2_min, kv_min, kpl_min, kdl_min, e, robot[0], robot[1], robot[2], robot[3], radius,
        )  # fmt: skip
        for c in range(C):
            out[c, s] = conditions.gap(lhs[c], rhs[c])
