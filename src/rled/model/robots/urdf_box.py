"""The parameter box of a URDF robot: sound bounds when link masses, centre-of-mass
distances and inertias are uncertain.

Each body k of the (reduced) Pinocchio model has the dynamic parameters
φ_k = (m, m c, I_o) (Pinocchio's ``toDynamicParameters``: mass, first moment, inertia at
the frame origin, I_o = I_c + m S(c)ᵀS(c) by Steiner's theorem).  The box varies, per
body, the mass m, the centre-of-mass distance |c| (its direction kept: c = s c₀) and
the rotational inertia about the centre of mass as a whole (I_c = t I_c₀, measured by
its largest principal moment).  Interval arithmetic gives each φ_i a range, hence a
largest deviation w_i = max |φ_i − φ_i₀|.

M(q), U_g(q), g(q) and the base parameters π are linear in φ (the joint-torque and
potential-energy regressors), so with B_i(q) = ∂M/∂φ_i and U_i(q) = ∂U_g/∂φ_i (exact
trigonometric polynomials, coefficients by FFT as for M itself):

* d_m and d_M: D(q) grows in the Loewner order with every mass and inertia
  (:func:`loewner_ends`), so the robots at the box's lower and upper ends bound them,
  each by the nominal method; what moving the centre of mass adds, ΔM(q), is bounded
  by |ΔM_ab(q)| ≤ e_ab = Σ_i w_i Σ_f |B_i,f,ab| and ‖ΔM(q)‖₂ ≤ ‖e‖₂ (an entrywise
  majorant bounds the spectral norm), which moves each eigenvalue by at most ‖e‖₂
  (Weyl);
* each Christoffel symbol's coefficient bound and each |∂g_i/∂q_j| bound grows by at
  most Σ_i w_i times its value for B_i, U_i (triangle inequality on coefficients);
* π ranges over π₀ ± |T| w, T the base-parameter map of the regressor.

All sound, and exact for a zero-width box; conservative in that the parameters of one
body are treated as independent.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from rled.core.errors import ParameterError
from rled.core.interval import Interval
from rled.core.validation import FloatArray
from rled.model.rigid_body import frequency_grid

#: The box parameters of a URDF body, by scenario key.
BOX_KEYS = ("masses", "com", "inertias")


def body_parameters(model: Any) -> dict[str, FloatArray]:
    """Mass [kg], centre-of-mass distance |c| [m] and largest principal moment of I_c
    [kg m²] of each body of ``model``, shape (n,) each."""
    bodies = [model.inertias[j] for j in range(1, model.njoints)]
    return {
        "masses": np.array([b.mass for b in bodies]),
        "com": np.array([float(np.linalg.norm(b.lever)) for b in bodies]),
        "inertias": np.array([float(np.linalg.eigvalsh(b.inertia)[-1]) for b in bodies]),
    }


def apply(model: Any, values: Mapping[str, Any]) -> None:
    """Set some :func:`body_parameters` of ``model`` in place (c and I_c scaled).

    Parameters
    ----------
    model : pinocchio.Model
        The model, changed in place.
    values : Mapping[str, array_like]
        New values by key of :data:`BOX_KEYS`, one per body.
    """
    import pinocchio as pin

    nominal = body_parameters(model)
    for key in values:
        if key not in BOX_KEYS:
            raise ParameterError(f"uncertainty.{key} is not a box parameter of a URDF robot")
    for k in range(model.njoints - 1):
        body = model.inertias[k + 1]
        mass = float(values["masses"][k]) if "masses" in values else body.mass
        lever, inertia = np.array(body.lever), np.array(body.inertia)
        if "com" in values and nominal["com"][k] > 0:
            lever = lever * float(values["com"][k]) / nominal["com"][k]
        if "inertias" in values:
            inertia = inertia * float(values["inertias"][k]) / nominal["inertias"][k]
        model.inertias[k + 1] = pin.Inertia(mass, lever, inertia)


def parameter_widths(model: Any, box: Mapping[str, Interval], com_only: bool = False) -> FloatArray:
    """w_i = max |φ_i − φ_i₀| over the box, shape (10 n,), in Pinocchio's order.

    Parameters
    ----------
    model : pinocchio.Model
        The nominal model.
    box : Mapping[str, Interval]
        Ranges of :func:`body_parameters` (absent keys: nominal), shape (n,) each.
    com_only : bool
        Measure only what moving the centre of mass adds, max |φ(m, s, t) − φ(m, 1, t)|
        (Δh = m (s − 1) c₀, ΔI_o = m (s² − 1) S(c₀)ᵀS(c₀)), for :func:`loewner_ends`.
    """
    nominal = body_parameters(model)
    out = []
    for k in range(model.njoints - 1):
        body = model.inertias[k + 1]
        c0, ic0 = np.array(body.lever), np.array(body.inertia)

        def factor(key: str, k: int = k) -> Interval:
            if key not in box:
                return Interval(1.0)
            iv, p0 = box[key][k], nominal[key][k]
            if p0 == 0.0:
                if float(iv.hi) > 0.0:
                    raise ParameterError(
                        f"uncertainty.{key}[{k + 1}]: the body's nominal {key} is 0, so it "
                        "has no direction to scale; its interval must be [0, 0]"
                    )
                return Interval(1.0)
            return Interval(iv.lo / p0, iv.hi / p0)

        m = box["masses"][k] if "masses" in box else Interval(body.mass)
        s, t = factor("com"), factor("inertias")
        sts = float(c0 @ c0) * np.eye(3) - np.outer(c0, c0)
        idx = ([0, 0, 1, 0, 1, 2], [0, 1, 1, 2, 2, 2])  # xx, xy, yy, xz, yz, zz
        if com_only:
            h, i_o, m = m * (s - 1.0) * c0, m * (s.square() - 1.0) * sts, Interval(0.0)
            phi0 = np.zeros(10)
        else:
            h, i_o = m * s * c0, t * ic0 + m * s.square() * sts
            phi0 = np.array(body.toDynamicParameters())
        lo = np.concatenate([np.atleast_1d(m.lo), h.lo, i_o.lo[idx]])
        hi = np.concatenate([np.atleast_1d(m.hi), h.hi, i_o.hi[idx]])
        out.append(np.maximum(np.abs(hi - phi0), np.abs(lo - phi0)))
    return np.concatenate(out)


def loewner_ends(box: Mapping[str, Interval]) -> tuple[dict[str, Any], dict[str, Any]]:
    """Body parameters whose D(q) is below and above that of every robot of the box,
    for any q, the centre of mass held: (masses, inertias) at their lower and upper ends.

    A body's spatial inertia is m [[1, −S(c)], [S(c), S(c)ᵀS(c)]] + diag(0, I_c): a
    positive semi-definite matrix times m plus one times t (I_c = t I_c₀), so it grows
    in the Loewner order with m and t; D(q) = Σ J_kᵀ G_k J_k + N J N grows with it.
    What moving the centre of mass adds is bounded apart (``com_only`` widths).

    Parameters
    ----------
    box : Mapping[str, Interval]
        Ranges of :func:`body_parameters`.
    """
    keys = [k for k in ("masses", "inertias") if k in box]
    return {k: box[k].lo for k in keys}, {k: box[k].hi for k in keys}


def basis_majorants(
    model: Any, data: Any, config: Callable[[FloatArray], FloatArray], coefficients: Any
) -> tuple[Any, Any, Any]:
    """Per dynamic parameter i: Σ_f |B_i,f| (n, n), the Christoffel coefficient bound
    (n, n, n) and the |∂²U_i/∂q∂q| coefficient bound (n, n), stacked over i.

    B_i(q) = ∂M/∂φ_i comes from the joint-torque regressor, M(q) e_j = (Y(q, 0, e_j) −
    Y(q, 0, 0)) φ, and U_i(q) from the potential-energy regressor (Pinocchio).

    Parameters
    ----------
    model, data : pinocchio.Model, pinocchio.Data
        The robot's model.
    config : callable
        Joint angles q ↦ Pinocchio configuration.
    coefficients : callable
        (fn, degree) ↦ (Fourier coefficients, frequencies) of a trigonometric
        polynomial, verified (:func:`rled.model.rigid_body.trig_coefficients`).

    Returns
    -------
    e, c, b : ndarray, shapes (P, n, n), (P, n, n, n), (P, n, n), P = 10 n
    """
    import pinocchio as pin

    n = model.nv
    z = np.zeros(n)

    def m_basis(q: FloatArray) -> FloatArray:
        x = config(q)
        rest = np.array(pin.computeJointTorqueRegressor(model, data, x, z, z)).reshape(n, -1)
        cols = [
            np.array(pin.computeJointTorqueRegressor(model, data, x, z, e)).reshape(n, -1) - rest
            for e in np.eye(n)
        ]
        return np.stack(cols, axis=1)  # (n, n, P): row i, column j of M, parameter p

    def u_basis(q: FloatArray) -> FloatArray:
        return np.array(pin.computePotentialEnergyRegressor(model, data, config(q)))

    m_coef, _ = coefficients(m_basis, degree=2)
    u_coef, u_freqs = coefficients(u_basis, degree=1)
    return _majorants(m_coef, u_coef, u_freqs)


def _majorants(m_basis: Any, u_basis: Any, u_freqs: Any) -> tuple[Any, Any, Any]:
    """:func:`basis_majorants` from the basis coefficients ((5,)*n + (n, n, P) and
    (3,)*n + (P,)) and the latter's frequencies."""
    n = u_freqs.shape[-1]
    mag = np.abs(m_basis).reshape(-1, n, n, m_basis.shape[-1])  # per frequency
    f = np.abs(frequency_grid(n, 2)).astype(float).reshape(-1, n)
    e = np.moveaxis(mag.sum(axis=0), -1, 0)
    # |c_ijk| coefficient ≤ ½(|f_k||B_ij| + |f_j||B_ik| + |f_i||B_jk|), summed over f
    fb = np.einsum("fk,fijp->pijk", f, mag)  # Σ_f |f_k| |B_ij,f|
    c = 0.5 * (fb + np.swapaxes(fb, -1, -2) + np.moveaxis(fb, -1, -3))
    uf = np.abs(u_freqs).astype(float).reshape(-1, n)
    b = np.einsum("fi,fj,fp->pij", uf, uf, np.abs(u_basis).reshape(uf.shape[0], -1))
    return e, c, b
