"""A certificate computed for the given gains (``rled check --certificate computed``).

The paper's certificate (Proposition 1 with Remark 2) is derived for every gain set that
meets its conditions; this one is computed for one gain set, over the scenario's box of
motor parameters, in three steps (issue 31):

1. **A quadratic Lyapunov function from convex optimisation.**  In the error coordinates
   of :mod:`rled.analysis.certify.error_loop`, scaled by the peaks of the nominal run
   (z = x / s), V = zᵀ P z with P from the linear matrix inequalities
   𝓜̃ᵀP + P𝓜̃ + 2αP ≼ 0, P ≽ I, at the box's vertices and at configurations the
   nominal run visits and the set will hold (the simulation-guided choice of Topcu,
   Packard & Seiler, "Local stability analysis using simulations and sum-of-squares
   programming", Automatica 44(10), 2008; robust over vertices as in Topcu, Packard,
   Seiler & Balas, "Robust region-of-attraction estimation", IEEE TAC 55(1), 2010),
   α maximised by bisection, λ_max(P) minimised; solved by cvxpy with Clarabel.  This
   step only proposes P: nothing below trusts it.
2. **A sound verification.**  The level c is the largest V(x(0)) over the box, enclosed
   in interval arithmetic, so {V ≤ c} holds every plant's initial state.  On that set
   |q̃_j|² ≤ μ_j c and |q̇_j|² ≤ ν_j c, each μ, ν proved by a definiteness test
   (:func:`rled.core.interval_matrix.negative_definite` of aaᵀ − μP).  Along the loop
   ẋ = 𝓜(q, θ, q̇)x exactly (the Coriolis term C(q, y)q̇ with y = q̇, error_loop's
   quasi-LPV form), so V̇ = zᵀ(𝓜̃ᵀP + P𝓜̃)z, and V̇ ≤ −2αV on the set if
   𝓜̃ᵀP + P𝓜̃ + 2αP ≼ 0 for every q in the q-box of the set, every |y_j| ≤ (ν_j c)^½
   and every plant of the box: a branch and bound over boxes of q, each enclosed in
   interval arithmetic (outward rounding) at every vertex of y's box and every corner of
   θ, and tested by the definiteness test, splitting what fails.  The rate climbs the
   ladder :data:`LADDER` of fractions of the design's α while the proof holds, with one
   P solved for :data:`MARGIN` of it (room for the enclosures' width).
3. **What it certifies.**  V(t) ≤ c e^{−2αt} for every plant, so joint j is inside its
   band b_j (2 % of its step) once μ_j c e^{−2αt} ≤ b_j²: the settling bound
   T = max_j ln(μ_j c / b_j²) / (2α).  The command u = w* + a_jᵀx (a_j
   :meth:`ErrorLoop.voltage_rows`) stays within |w*_j| + (μ_u,j c)^½ on the set, for
   every plant: where that is at most the supply, the limiter never acts and the
   certificate covers the limited loop.

What it does not cover is said in the report: Coulomb friction (refused), a robot box
(the rigid-body parameters are the nominal ones).  Sampling: where it holds, the voltage
may be held over any T below T* (:mod:`rled.analysis.certify.emulation`).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from rled.analysis.certify.branch_bound import branch_and_bound
from rled.analysis.certify.emulation import sample_time_bound, sampled_bounds
from rled.analysis.certify.error_loop import ErrorLoop
from rled.analysis.certify.lmi import Design
from rled.analysis.metrics import SETTLING_BAND
from rled.core.errors import ParameterError
from rled.core.interval import Interval, up
from rled.core.interval_matrix import matmul, quadratic_bound
from rled.core.validation import FloatArray
from rled.model.uncertainty import Uncertainty

if TYPE_CHECKING:
    from rled.control.proposition1 import Proposition1
    from rled.model.plant import Plant
    from rled.sim.scenario import Scenario
    from rled.sim.trajectory import Trajectory

#: Fractions of the design's α the verification climbs while the proof holds (the
#: highest proved is kept), and the one it falls back to where the first fails.
LADDER = (0.5, 0.65, 0.8, 0.85, 0.9)
FALLBACK = 0.25
#: The rate, as a fraction of the design's α, P is solved for on the ladder: room for the
#: enclosures' width (the fallback's P is solved halfway between its α and the design's).
MARGIN = 0.95
#: Times the design is refined on the q-box of a failed verification, per α.
REFINEMENTS = 2
#: Most corners of the motor box tested (2⁹: three parameters of three joints).
MAX_VERTICES = 512


@dataclass(frozen=True, kw_only=True)
class ComputedCertificate:
    """The computed certificate of one gain set over one box (module docstring).

    Parameters
    ----------
    holds : bool
        Whether V̇ ≤ −2αV was proved on the whole set, for every plant.
    alpha : float
        The rate α [1/s] proved (the design's, where nothing was).
    P : ndarray, shape (5n, 5n)
        V = zᵀPz, z = x / scale.
    scale : ndarray, shape (5n,)
        The state scaling s (units of ĩ [A], q̃ [rad], q̇ [rad/s], ϑ [rad], w̃ [V]).
    level : float
        c: the set {V ≤ c} holds every plant's initial state.
    q_range : ndarray, shape (n, 2)
        The box of q the set lies in [rad].
    settling_bound : float
        T [s]: every plant of the box inside its band from T on (inf where not proved).
    band : ndarray, shape (n,)
        The bands b_j [rad].
    voltage_bound : ndarray, shape (n,)
        The largest |u_j| on the set, over the box [V].
    umax : float or None
        The supply the voltage bound is held against.
    cells : int
        Boxes of (q, θ) the branch and bound tested.
    failure : str
        Where the proof gave out (empty when it holds).
    design_alpha : float
        The α the convex step reached on its samples [1/s].
    sample_time_bound : float
        T* [s]: the voltage held over any T < T* keeps every plant stable from the set
        (:mod:`rled.analysis.certify.emulation`); 0 where nothing was proved.
    sampling : tuple of float
        (β, h, ℓ), what T* rests on: V̇ ≤ −2αV + 2β√V|e|, |ė| ≤ h√V + ℓ|e| (NaN: none).
    """

    holds: bool
    alpha: float
    P: FloatArray
    scale: FloatArray
    level: float
    q_range: FloatArray
    settling_bound: float
    band: FloatArray
    voltage_bound: FloatArray
    umax: float | None
    cells: int
    failure: str
    design_alpha: float
    sample_time_bound: float
    sampling: tuple[float, float, float]

    @property
    def within_supply(self) -> bool | None:
        """Whether the set lies where |u| ≤ umax for every plant (None: no umax)."""
        return None if self.umax is None else bool(np.all(self.voltage_bound <= self.umax))

    @property
    def certified(self) -> bool:
        """The verdict: V̇ ≤ −2αV proved on the set, and the set within the supply where
        one is given (so the limiter never acts)."""
        return self.holds and self.within_supply is not False

    def as_dict(self) -> dict[str, Any]:
        """A JSON-ready report."""
        return {
            "certificate": "computed", "holds": self.holds, "alpha": self.alpha,
            "design_alpha": self.design_alpha, "level": self.level,
            "settling_bound": self.settling_bound if math.isfinite(self.settling_bound) else None,
            "band": self.band.tolist(), "q_range": self.q_range.tolist(),
            "voltage_bound": self.voltage_bound.tolist(), "umax": self.umax,
            "within_supply": self.within_supply, "cells": self.cells, "failure": self.failure,
            "sample_time_bound": _finite(self.sample_time_bound),
            "sampling": {k: _finite(v) for k, v in zip(("beta", "h", "ell"), self.sampling,
                                                       strict=True)},
            "scale": self.scale.tolist(), "P": self.P.tolist(),
        }  # fmt: skip


def _finite(v: float) -> float | None:
    """``v`` for JSON: ``None`` where it is inf or NaN."""
    return v if math.isfinite(v) else None


def certify_scenario(sc: Scenario, *, umax: float | None = None,
                     max_cells: int = 2000) -> ComputedCertificate:  # fmt: skip
    """:func:`certify` of a scenario's Proposition 1 regulator over its box, from its
    initial state, guided by its nominal run: the scaling s is each error coordinate's
    peak along it, and the convex step's configurations are points of it and q_d.

    Parameters
    ----------
    sc : Scenario
        The scenario (``controller.kind = "proposition1"``, continuous time).
    umax : float, optional
        The supply [V]; default the scenario's ``motors.voltage_limit`` (largest joint).
    max_cells : int
        Budget of the branch and bound.
    """
    if sc.kind != "proposition1":
        raise ParameterError(
            f"the computed certificate is for Proposition 1; the scenario has "
            f"controller.kind = {sc.kind!r}"
        )
    run = sc.simulate()
    c = sc.controller
    x = error_states(sc.plant, c, run)
    s = np.max(np.abs(x), axis=0)
    floor = np.maximum(1e-3 * np.max(s.reshape(5, -1), axis=1), 1e-9)
    s = np.maximum(s, np.repeat(floor, sc.plant.n))
    picks = np.linspace(0, run.t.size - 1, 9).astype(int)
    samples = np.vstack([run.q[picks], c.q_desired[None]])
    step = np.abs(c.q_desired - sc.initial_state[sc.plant.n : 2 * sc.plant.n])
    band = SETTLING_BAND * np.where(step > 0, step, 1.0)
    if umax is None and np.all(np.isfinite(sc.plant.limits[1])):
        umax = float(np.max(sc.plant.limits[1]))
    return certify(sc.plant, c, sc.initial_state, uncertainty=sc.uncertainty, scale=s,
                   samples=samples, band=band, umax=umax, max_cells=max_cells)  # fmt: skip


def error_states(plant: Plant, controller: Proposition1, run: Trajectory) -> FloatArray:
    """A run's states in the error coordinates of the nominal plant, shape (T, 5n)."""
    c = controller
    gd = plant.robot.gravity(c.q_desired)
    i_star = gd / plant.drives.Km
    w = run.controller_states["theta_hat"] @ plant.regressor(c.q_desired).T
    return np.hstack(
        [
            run.current - i_star,
            run.q - c.q_desired,
            run.dq,
            run.controller_states["vartheta"],
            w - plant.drives.resistance * i_star,
        ]
    )


def motor_box(plant: Plant, uncertainty: Uncertainty) -> tuple[Interval, bool]:
    """θ's box (K_a, R, 1/L, K_e per joint), shape (4, n), from the scenario's widths, and
    whether K_e is tied to K_a (K_e = K_a K_e₀/K_a₀, as in
    :class:`~rled.model.uncertainty.MotorBox`, unless the box gives K_e apart)."""
    d = plant.drives
    ka = uncertainty.interval("torque_constant", d.torque_constant)
    tied = uncertainty.back_emf_constant is None
    ke = (ka * (d.back_emf_constant / d.torque_constant) if tied
          else uncertainty.interval("back_emf_constant", d.back_emf_constant))  # fmt: skip
    rows = [ka, uncertainty.interval("resistance", d.resistance),
            uncertainty.interval("inductance", d.inductance).reciprocal(), ke]  # fmt: skip
    return Interval(np.stack([r.lo for r in rows]), np.stack([r.hi for r in rows])), tied


def vertices(plant: Plant, theta: Interval, tied: bool) -> Interval:
    """The corners of θ's box, shape (V, 4, n): every end of K_a, R, 1/L (and K_e where it
    is free); a tied K_e is K_a's corner times K_e₀/K_a₀, enclosed.  𝓜 being
    multi-affine in θ, a test convex in 𝓜 that holds at every corner holds on the box."""
    lo, hi = theta.lo, theta.hi
    rows = 3 if tied else 4
    free = [(k, j) for k in range(rows) for j in range(lo.shape[1]) if lo[k, j] < hi[k, j]]
    ratio = Interval(plant.drives.back_emf_constant / plant.drives.torque_constant)
    out_lo, out_hi = [], []
    for signs in itertools.product((0, 1), repeat=len(free)):
        v = lo.copy()
        for (k, j), sgn in zip(free, signs, strict=True):
            v[k, j] = hi[k, j] if sgn else lo[k, j]
        corner = Interval(v)
        if tied:
            ke = corner[0] * ratio
            corner = Interval(np.vstack([v[:3], ke.lo[None]]), np.vstack([v[:3], ke.hi[None]]))
        out_lo.append(corner.lo)
        out_hi.append(corner.hi)
    return Interval(np.array(out_lo), np.array(out_hi))


def certify(
    plant: Plant,
    controller: Proposition1,
    x0: FloatArray,
    *,
    uncertainty: Uncertainty | None = None,
    scale: FloatArray,
    samples: FloatArray,
    band: FloatArray,
    umax: float | None = None,
    max_cells: int = 2000,
) -> ComputedCertificate:
    """The computed certificate (module docstring) of ``controller`` on ``plant``'s box.

    Parameters
    ----------
    plant : Plant
        The nominal plant.
    controller : Proposition1
        The gains.
    x0 : ndarray, shape (3n,)
        The initial plant state (i, q, q̇).
    uncertainty : Uncertainty, optional
        The box (motor widths; a robot width is refused); none: the nominal plant.
    scale : ndarray, shape (5n,)
        The state scaling s (positive).
    samples : ndarray, shape (k, n)
        Configurations the convex step starts from (those the run visits).
    band : ndarray, shape (n,)
        The settling bands [rad].
    umax : float, optional
        The supply [V] the voltage bound is compared with.
    max_cells : int
        Budget of q-boxes for each verification.
    """
    unc = uncertainty if uncertainty is not None else Uncertainty()
    if unc.robot or any(getattr(unc, k) is not None for k in ("masses", "com", "inertias")):
        raise ParameterError(
            "the computed certificate covers the motor box only; set uncertainty.robot = 0 "
            "(the rigid-body parameters are taken as the nominal ones)"
        )
    if unc.rotor_inertia is not None:
        raise ParameterError(
            "the computed certificate takes the rotor inertia as exact; drop "
            "uncertainty.rotor_inertia"
        )
    loop = ErrorLoop(plant, controller)
    theta, tied = motor_box(plant, unc)
    corners = vertices(plant, theta, tied)
    if corners.lo.shape[0] > MAX_VERTICES:
        raise ParameterError(
            f"the computed certificate tests every corner of the motor box; this box has "
            f"{corners.lo.shape[0]} (at most {MAX_VERTICES}): give fewer parameters a width"
        )
    design = Design(loop, np.asarray(scale, dtype=float), corners, np.atleast_2d(samples))
    top = design.largest_alpha()
    Found = tuple[ComputedCertificate | None, FloatArray | None]

    def attempt(fraction: float, margin: float, p: FloatArray | None) -> Found:
        """The verification at α = fraction·top with P (solved at rate margin·top: room for
        the enclosures' width), P refined on the q-box of a failure; the verdict (None: no
        P) and the P it ended with."""
        if p is None:
            return None, None
        for _ in range(REFINEMENTS):
            found = _verify(loop, p, design.scale, theta, corners, x0, fraction * top, band,
                            umax, max_cells, top)  # fmt: skip
            if found.holds or not design.add_range(found.q_range):
                break
            refined = design.lyapunov(margin * top)
            if refined is None:
                break
            p = refined
        return found, p

    first, p = attempt(LADDER[0], MARGIN, design.lyapunov(MARGIN * top))
    if first is None or not first.holds:
        low = 0.5 * (1 + FALLBACK)
        fallback, _ = attempt(FALLBACK, low, design.lyapunov(low * top))
        last = fallback if fallback is not None else first
    else:
        last = first
        for fraction in LADDER[1:]:
            higher, p = attempt(fraction, MARGIN, p)
            if higher is None or not higher.holds:
                break
            last = higher
    if last is None:
        n = plant.n
        return ComputedCertificate(
            holds=False, alpha=0.0, P=np.full((5 * n, 5 * n), np.nan), scale=design.scale,
            level=math.nan, q_range=np.full((n, 2), np.nan), settling_bound=math.inf,
            band=np.asarray(band, dtype=float), voltage_bound=np.full(n, np.inf), umax=umax,
            cells=0, design_alpha=top, sample_time_bound=0.0, sampling=(math.nan,) * 3,
            failure=_infeasible(design, corners),
        )  # fmt: skip
    return last


def _infeasible(design: Design, corners: Interval) -> str:
    """Why no P was found: an unstable corner (named), or LMIs infeasible at every rate."""
    if design.unstable is None:
        return ("no quadratic Lyapunov function decreases on the pool of configurations and "
                "corners at any rate tried (the LMIs are infeasible)")  # fmt: skip
    v, rate = design.unstable
    names = ("K_a", "R", "1/L", "K_e")
    corner = 0.5 * (corners.lo[v] + corners.hi[v])
    where = "; ".join(f"{name} = {', '.join(f'{x:.4g}' for x in row)}"
                      for name, row in zip(names, corner, strict=True))  # fmt: skip
    return (
        f"the linearisation at q_d does not decay on the corner {where} of the motor box "
        f"(spectral abscissa {rate:.3g} 1/s): no Lyapunov function exists there"
    )


def _verify(loop: ErrorLoop, p: FloatArray, s: FloatArray, theta: Interval, corners: Interval,
            x0: FloatArray, alpha: float, band: FloatArray, umax: float | None,
            max_cells: int, design: float) -> ComputedCertificate:  # fmt: skip
    """Step 2 of the module docstring for this P and α."""
    n = loop.n
    pi = Interval(p)
    z0 = loop.initial(x0, theta) / Interval(s)
    level = float((z0 * matmul(pi, z0[:, None])[:, 0]).sum(axis=0).hi)
    qd = loop.controller.q_desired
    mu_q = np.array([_extent(p, s, n + j) for j in range(n)])
    reach = np.sqrt(mu_q * level) * (1 + 1e-12)
    q_range = np.stack([qd - reach, qd + reach], axis=1)
    # |q̇_j| ≤ r_j on the set: the range of y in C(q, y) (error_loop's quasi-LPV form)
    rates = np.sqrt([_extent(p, s, 2 * n + j) * level for j in range(n)]) * (1 + 1e-12)
    fixed = Interval(2 * alpha) * pi
    cells, failure, holds = branch_and_bound(loop, p, s, corners, q_range, rates, fixed, max_cells)
    # what the set certifies
    rows = loop.voltage_rows() * s[None, :]
    km = theta[0] * loop.plant.drives.gear_ratio
    w_star = Interval(loop.plant.robot.gravity(qd)) * theta[1] / km
    mu_u = np.array([quadratic_bound(p, np.outer(r, r)) for r in rows])
    volts = up(w_star.magnitude() + np.sqrt(mu_u * level) * (1 + 1e-12))
    reach_band = float(np.max(mu_q * level / np.asarray(band, dtype=float) ** 2))
    settle = math.log(max(reach_band, 1.0)) / (2 * alpha) if holds and alpha > 0 else math.inf
    sampling = (math.nan,) * 3
    if holds:
        sampling = sampled_bounds(loop, p, s, theta, corners, q_range, rates)
    return ComputedCertificate(
        holds=holds, alpha=alpha, P=p, scale=s, level=level, q_range=q_range,
        settling_bound=settle, band=np.asarray(band, dtype=float), voltage_bound=volts,
        umax=umax, cells=cells, failure=failure, design_alpha=design,
        sample_time_bound=sample_time_bound(alpha, *sampling) if holds else 0.0,
        sampling=sampling,
    )  # fmt: skip


def _extent(p: FloatArray, s: FloatArray, k: int) -> float:
    """The least μ proved with x_k² ≤ μ V, for the coordinate x_k = s_k z_k."""
    e = np.zeros(p.shape[0])
    e[k] = s[k]
    return quadratic_bound(p, np.outer(e, e))
