"""A sample time the computed certificate covers: the emulation bound T* (issue 31).

The continuous-time certificate (:mod:`rled.analysis.certify.computed`) proves
V̇ ≤ −2αV on the set {V ≤ c}, V = zᵀPz, for every plant of the box.  Sampled and held,
the law's voltage u = w* + A_u x is applied as û(t) = u(t_k) on [t_k, t_k+1), so the
plant sees u + e with e = û − u, and e returns to 0 at every sample.  The emulation
results of Nešić, Teel & Carnevale ("Explicit computation of the sampling period in
emulation of controllers for nonlinear sampled-data systems", IEEE TAC 54(3), 2009,
after Carnevale, Teel & Nešić, IEEE TAC 52(5), 2007) give a sample time below which the
loop stays stable, from two bounds on the set:

* **the plant's side**: V̇ ≤ −2αV + 2β√V |e|, where e enters the current rows of eq. (1)
  as e_j/L_j, so by Cauchy-Schwarz in P's inner product β = max(1/L)·λ_max(S_i⁻¹P_ii
  S_i⁻¹)^½ (P_ii and S_i the current block of P and of the scaling);
* **the error's side**: |ė| = |u̇| ≤ h√V + ℓ|e|, with u̇ = A_u(𝓜(q, θ, q̇)x + B e):
  h = √μ_G, where zᵀGᵀGz ≤ μ_G zᵀPz for G = A_u S 𝓜̃ over boxes of the set's q-range,
  at every vertex of its box of q̇ (the Coriolis term, as in the certificate) and every
  corner of the motor box (‖Gz‖ is convex in G, which is multi-affine in θ and affine in
  y, so its largest value over both boxes is at a vertex), proved by the definiteness
  test of [GᵀG] − μ_G P; ℓ = ‖A_u B‖,
  zero for Proposition 1, whose voltage does not read the current.

With W(e) = κ|e| and Young's inequality (2β√V|e| ≤ εV + β²|e|²/ε), the conditions of
NTC's Theorem hold with L = ℓ, H(x) = κh√V and γ² > β²/(εκ²), where 2α − ε > κ²h²;
the least γ over ε and κ is γ* = βh/α (ε = α).  Every T < T(γ*, L) is then a stable
sample time from every initial state of the set, where T(γ, L) is the time the
solution of φ̇ = −2Lφ − γ(φ² + 1) takes from +∞ to 0 (:func:`emulation_time`).  The
hybrid Lyapunov function V + γφ(τ)W² never increases, and V ≤ c holds all along, so
the set's bounds stay valid.

What it covers: the voltage sampled and held, the law's own states (ϑ, w) integrated
exactly between samples (emulation); the Tustin recursion's discretisation of them
(:mod:`rled.control.sampled`) is not covered, and the bound is far below the sample
times at which that recursion is measured to converge.
"""

from __future__ import annotations

import math

import numpy as np

from rled.analysis.certify.error_loop import ErrorLoop, cells, rate_vertices
from rled.core.interval import Interval
from rled.core.interval_matrix import matmul, negative_definite, quadratic_bound, transpose
from rled.core.validation import FloatArray

#: Boxes of q (in all) over which h is bounded: a grid over the set's q-range.
GRID_BOXES = 64
#: Relative widening of a bound computed by a few floating-point operations.
MARGIN = 1 + 1e-12


def emulation_time(gamma: float, lipschitz: float) -> float:
    """T(γ, L) of Carnevale, Teel & Nešić (2007), for sampling (λ = 0): the time
    φ̇ = −2Lφ − γ(φ² + 1) takes from φ = +∞ to 0 [s].

    Parameters
    ----------
    gamma : float
        γ > 0 [1/s].
    lipschitz : float
        L ≥ 0 [1/s].
    """
    if lipschitz == 0.0:
        return math.pi / (2.0 * gamma)
    ratio = gamma / lipschitz
    if ratio > 1.0:
        r = math.sqrt(ratio * ratio - 1.0)
        return math.atan(r) / (lipschitz * r)
    if ratio == 1.0:
        return 1.0 / lipschitz
    r = math.sqrt(1.0 - ratio * ratio)
    return math.atanh(r) / (lipschitz * r)


def sample_time_bound(alpha: float, beta: float, h: float, ell: float) -> float:
    """T*: the sampled loop is stable for every T < T* (module docstring), from the rate
    α [1/s] proved, β [1/(s·V)]·√, h [V/s] and ℓ [1/s] with V̇ ≤ −2αV + 2β√V|e| and
    |ė| ≤ h√V + ℓ|e|; 0 where α or h is not positive and finite."""
    if not (alpha > 0 and math.isfinite(beta) and math.isfinite(h) and math.isfinite(ell)):
        return 0.0
    if beta == 0.0 or h == 0.0:
        return math.inf
    return emulation_time(beta * h / alpha, ell)


def sampled_bounds(
    loop: ErrorLoop, p: FloatArray, s: FloatArray, theta: Interval, corners: Interval,
    q_range: FloatArray, rates: FloatArray,
) -> tuple[float, float, float]:  # fmt: skip
    """(β, h, ℓ) of the module docstring on the certificate's set.

    Parameters
    ----------
    loop : ErrorLoop
        The loop in error coordinates.
    p, s : ndarray
        V = zᵀPz, z = x / s.
    theta, corners : Interval
        The motor box (4, n) and its corners (V, 4, n).
    q_range : ndarray, shape (n, 2)
        The set's box of q [rad].
    rates : ndarray, shape (n,)
        |q̇_j| ≤ r_j on the set [rad/s].
    """
    n = loop.n
    currents = np.arange(n)
    k = p[np.ix_(currents, currents)] / np.outer(s[:n], s[:n])
    # products of a few rounded floats: the margin 1e-12 dwarfs their rounding
    beta = float(np.max(theta[2].hi) * math.sqrt(quadratic_bound(np.eye(n), k))) * MARGIN
    rows = loop.voltage_rows()
    ell = float(np.max(theta[2].hi) * np.linalg.norm(rows[:, :n])) * MARGIN  # Frobenius
    per = max(1, int(GRID_BOXES ** (1.0 / n)))
    edges = [np.linspace(lo, hi, per + 1) for lo, hi in q_range]
    grid = np.array(np.meshgrid(*[np.arange(per)] * n, indexing="ij")).reshape(n, -1).T
    lo = np.array([[edges[j][c[j]] for j in range(n)] for c in grid])
    hi = np.array([[edges[j][c[j] + 1] for j in range(n)] for c in grid])
    ys = rate_vertices(rates)
    each = corners.lo.shape[0] * ys.shape[0]
    owner, cell = np.divmod(np.arange(lo.shape[0] * each), each)
    big = loop.enclosure(*cells(lo, hi, corners, ys, owner, cell))
    g = matmul(Interval(rows * s[None, :])[None], big * Interval(s[None, :] / s[:, None])[None])
    gram = matmul(transpose(g), g)  # (c·V, m, m) ∋ GᵀG
    mid = 0.5 * (gram.lo + gram.hi)
    mu = float(np.max(np.linalg.eigvals(np.linalg.solve(p[None], mid)).real))
    pi = Interval(p)[None]
    mu_g = math.inf
    for grow in (1e-3, 1e-1, 1.0, 10.0, 100.0):
        trial = abs(mu) * (1 + grow) + 1e-300
        held, _ = negative_definite(gram - Interval(trial) * pi)
        if held.all():
            mu_g = trial
            break
    h = float(math.sqrt(mu_g)) * MARGIN if math.isfinite(mu_g) else math.inf
    return beta, h, ell
