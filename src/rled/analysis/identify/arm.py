"""The arm side of identification: eq. (2) is linear in the robot's parameters.

With K_m = N K_a = N K_e = K_b (SI power conservation, K_b from the motor side), the
link torque is τ = K_b i, and eq. (2) reads

    τ = Y_d(q, q̇, q̈) φ_d + Y(q) π + N² J q̈ + F_v q̇ + F_c tanh(q̇/w),

with Y_d, φ_d the robot's inertial regressor (Pinocchio's joint-torque regressor for a
URDF, the closed form for the two-link arm), Y(q) π its gravity parameterisation
(Assumption 1), and per-joint rotor inertia and viscous and Coulomb friction.  q̇, q̈
and a smoothed i come from one **Savitzky-Golay filter** (zero phase: a centred local
polynomial of degree 4 over ``window`` seconds, ``scipy.signal.savgol_filter``); the
gravity columns Y(q) are evaluated at every logged q and smoothed by the same filter as
τ, so that the gravity term is filtered exactly (F(Y(q)) π = F(g(q))), not evaluated on
a smoothed q.  The equations are taken every window length, so that their errors are
nearly independent.  Which columns the data identify is decided from the null space of
the column-scaled regressor (SVD, rank at a relative tolerance of 1e-8), ranking the
columns gravity, inertial, rotor, viscous, Coulomb (:mod:`rled.core.dependence`): a
column dependent on earlier ones is named and dropped, and the kept column it is
collinear with is reported as the combination the data do identify (for the two-link
arm, ``inertial[1] + 225*rotor_inertia[1]``: the columns q̈₁ and N₁² q̈₁), so the report
is the same whatever the rounding of the installed LAPACK.  π_k is reported only where
its column absorbs no dropped one.  π comes with Bonferroni-simultaneous intervals
from weighted least squares (per-joint residual variances), and θ* of (7) follows by
interval arithmetic with the motor side's R and K_b intervals.

What biases it: the filter (the inertial terms are evaluated on smoothed signals, which
is exact only for motion slow against the window), K_b taken as exact, friction other
than viscous plus smoothed Coulomb, and an unmodelled payload.  On the paper's arm under
``rled experiment``'s multisine the residual is mostly that filter mismatch, not sensor
noise, and it is correlated: each joint's residuals are tested (Ljung-Box,
:mod:`rled.analysis.identify.residuals`), and where they fail the covariance is
Newey-West's over time, the n equations of one instant together (π's intervals hold the
true π in 20 of 20 noise seeds, ``tests/analysis/test_identify.py``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.signal import savgol_filter
from scipy.stats import t as student

from rled.analysis.identify.log import Log
from rled.analysis.identify.motor import MotorIdentification
from rled.analysis.identify.residuals import andrews_bandwidth, hac_covariance, ljung_box
from rled.core.dependence import dependence
from rled.core.errors import ParameterError
from rled.core.interval import Interval
from rled.core.validation import FloatArray
from rled.model.plant import Plant, adapted_parameters

#: Relative tolerance of the rank decision.
RANK_TOLERANCE = 1e-8
#: Smoothing width of the Coulomb term's tanh [rad/s] (rled's default friction width).
COULOMB_WIDTH = 0.01


@dataclass(frozen=True, kw_only=True)
class ArmFit:
    """The gravity parameters and what the data identify.

    Parameters
    ----------
    gravity : ndarray, shape (p,)
        π [N m] (NaN where not identified).
    lo, hi : ndarray, shape (p,)
        Simultaneous confidence intervals of π.
    theta_lo, theta_hi : ndarray, shape (m,)
        The enclosure of θ* of (7) [V].
    unidentified : tuple of str
        Regressor columns the data do not separate (dropped).
    groups : tuple of str
        The combinations the data identify in their place, e.g.
        ``inertial[1] + 225*rotor_inertia[1]``
        (:meth:`rled.core.dependence.Dependence.combination`).
    whiteness_p : tuple of float
        Per joint, the p-value of the Ljung-Box test of the equations' residuals
        (:mod:`rled.analysis.identify.residuals`; one equation per filter window).
    covariance : {"white", "hac"}
        The intervals' covariance: the white-noise formula, or Newey-West's over time
        where a joint's residuals fail the test.
    others : dict
        The kept inertial, rotor and friction columns: name, or combination where it
        absorbs dropped columns → (estimate, standard error), in the SI units of its
        first column (kg m², kg m, kg, N m s/rad, N m).
    rank, columns : int
        Rank of the regressor and its number of columns.
    condition : float
        Condition number of the kept, column-scaled regressor.
    window : float
        Filter width [s].
    t : ndarray, shape (K,)
        Times of the equations used [s].
    measured, predicted : ndarray, shape (K, n)
        K_b i and the fitted model's torque there [N m].
    """

    gravity: FloatArray
    lo: FloatArray
    hi: FloatArray
    theta_lo: FloatArray
    theta_hi: FloatArray
    unidentified: tuple[str, ...]
    groups: tuple[str, ...]
    whiteness_p: tuple[float, ...]
    covariance: str
    others: dict[str, tuple[float, float]]
    rank: int
    columns: int
    condition: float
    window: float
    t: FloatArray
    measured: FloatArray
    predicted: FloatArray


def identify_arm(
    log: Log,
    plant: Plant,
    motors: MotorIdentification,
    *,
    confidence: float = 0.99,
    window: float = 0.015,
) -> ArmFit:
    """Identify π (and the columns the data separate) from a log (module docstring).

    Parameters
    ----------
    log : Log
        With currents.
    plant : Plant
        The robot (its regressors) and gear ratios.
    motors : MotorIdentification
        The motor side (K_b, R).
    confidence : float
        Simultaneous confidence of π's intervals.
    window : float
        Savitzky-Golay width [s].

    Raises
    ------
    ParameterError
        A window too short or too long for the log, or too few equations.
    """
    assert log.i is not None
    T, n = log.sample_time, plant.n
    width = 2 * (round(window / T) // 2) + 1
    if width < 7 or 3 * width > log.t.size:
        raise ParameterError(
            f"the arm side's filter window must span 7 samples to a third of the log; "
            f"{window:g} s is {width} samples of {log.t.size}"
        )

    def smooth(x: FloatArray, deriv: int = 0) -> FloatArray:
        return np.asarray(savgol_filter(x, width, 4, deriv=deriv, delta=T, axis=0))

    q, dq, ddq = smooth(log.q), smooth(log.q, 1), smooth(log.q, 2)
    kb = np.array([f.back_emf for f in motors.joints])
    tau = smooth(log.i) * kb
    keep = np.arange(width, log.t.size - width, width)
    if keep.size * n < 4 * n * n + 20:
        raise ParameterError(f"{log.source}: too few samples for the arm side ({keep.size})")
    robot, gear = plant.robot, plant.drives.gear_ratio
    p = robot.gravity_parameters.size
    # Y(q) at every logged q, then the same filter as τ: F(Y(q)) π = F(g(q)) exactly
    gravity = smooth(np.array([robot.gravity_regressor(x) for x in log.q]))
    blocks = []
    for k in keep:
        eye = np.eye(n)
        blocks.append(
            np.hstack([
                gravity[k], robot.inertial_regressor(q[k], dq[k], ddq[k]),
                eye * gear**2 * ddq[k], eye * dq[k], eye * np.tanh(dq[k] / COULOMB_WIDTH),
            ])
        )  # fmt: skip
    A = np.vstack(blocks)  # (K n, columns), rows joint-fastest
    y = tau[keep].reshape(-1)
    d = robot.inertial_parameters.size
    names = (
        [f"gravity[{j + 1}]" for j in range(p)] + [f"inertial[{j + 1}]" for j in range(d)]
        + [f"{kind}[{j + 1}]" for kind in ("rotor_inertia", "viscous", "coulomb")
           for j in range(n)]
    )  # fmt: skip
    dep = dependence(A, tolerance=RANK_TOLERANCE)  # gravity, inertial, rotor, friction
    kept = dep.kept
    scale = np.linalg.norm(A[:, kept], axis=0)
    B = A[:, kept] / scale
    sv = np.linalg.svd(B, compute_uv=False)
    cond = float(sv[0] / sv[-1]) if sv[-1] > 0 else math.inf
    # weighted least squares with per-joint residual variances (two steps)
    coef = np.linalg.lstsq(B, y, rcond=None)[0]
    sigma = np.sqrt(np.mean((y - B @ coef).reshape(-1, n) ** 2, axis=0))
    w = np.tile(1.0 / sigma, keep.size)
    Bw = B * w[:, None]
    coef = np.linalg.lstsq(Bw, y * w, rcond=None)[0]
    resid = (y - B @ coef) * w
    dof = B.shape[0] - B.shape[1]
    per_joint = resid.reshape(-1, n)
    whiteness = tuple(ljung_box(per_joint[:, j], parameters=0) for j in range(n))
    white = all(t.white for t in whiteness)
    if white:
        cov = float(resid @ resid) / dof * np.linalg.inv(Bw.T @ Bw)
    else:  # correlated residuals: Newey-West over time, the joints of one instant together
        lag = max(andrews_bandwidth(per_joint[:, j]) for j in range(n))
        cov = hac_covariance(Bw, resid, lag, group=n)
    est_all = coef / scale
    std_all = np.sqrt(np.diag(cov)) / scale
    others = {
        dep.combination(k, names): (float(est_all[k]), float(std_all[k]))
        for k, c in enumerate(kept) if c >= p
    }  # fmt: skip
    groups = tuple(dep.combination(k, names) for k in range(dep.rank) if dep.absorbs(k))
    # π_k is identified alone where its column is kept and absorbs no dropped column
    rows = np.minimum(np.searchsorted(kept, np.arange(p)), kept.size - 1)
    alone = np.array([kept[k] == c and not dep.absorbs(k) for c, k in enumerate(rows)])
    est = np.where(alone, est_all[rows], np.nan)
    std = np.where(alone, std_all[rows], np.inf)
    quantile = float(student.ppf(0.5 + 0.5 * (1.0 - (1.0 - confidence) / p), dof))
    lo, hi = est - quantile * std, est + quantile * std
    lo[~alone], hi[~alone] = -np.inf, np.inf
    r_iv = Interval([f.lo[1] for f in motors.joints], [f.hi[1] for f in motors.joints])
    kb_iv = Interval([f.lo[2] for f in motors.joints], [f.hi[2] for f in motors.joints])
    theta = adapted_parameters(r_iv / kb_iv, Interval(lo, hi), plant.columns)
    predicted = (B @ coef).reshape(-1, n)
    return ArmFit(
        gravity=est, lo=lo, hi=hi, theta_lo=theta.lo, theta_hi=theta.hi,
        unidentified=tuple(names[c] for c in dep.dropped), groups=groups, others=others,
        whiteness_p=tuple(t.p_value for t in whiteness),
        covariance="white" if white else "hac",
        rank=dep.rank, columns=A.shape[1],
        condition=cond,
        window=width * T, t=log.t[keep], measured=tau[keep], predicted=predicted,
    )  # fmt: skip
