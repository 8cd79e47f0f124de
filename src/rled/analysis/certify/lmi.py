"""Step 1 of the computed certificate (:mod:`rled.analysis.certify.computed`): a
quadratic Lyapunov matrix P from linear matrix inequalities, by cutting planes.

With 𝓜̃ = S⁻¹𝓜(q, θ)S the scaled matrix of :mod:`rled.analysis.certify.error_loop`, P
solves  minimise λ_max(P)  subject to  P ≽ I,  𝓜̃ᵀP + P𝓜̃ + 2αP ≼ 0  at a pool of
(configuration, corner of the motor box) pairs: the robust LMIs over vertices of Topcu,
Packard, Seiler & Balas, "Robust region-of-attraction estimation", IEEE TAC 55(1), 2010,
at configurations a simulation visits (Topcu, Packard & Seiler, Automatica 44(10),
2008).  The pool's pairs enter as cutting planes (Kelley's method; Boyd & Vandenberghe,
*Convex Optimization*, 2004, Sec. 11.1 for the LMIs).  Solved by cvxpy with Clarabel.
Nothing here is trusted: the verification re-proves what it needs.
"""

from __future__ import annotations

import itertools
import warnings
from collections.abc import Callable

import numpy as np

from rled.analysis.certify.error_loop import ErrorLoop
from rled.core.interval import Interval
from rled.core.validation import FloatArray

#: Violated pairs (the worst first) added to the LMIs per cutting-plane round.
CUTS = 24
#: Configurations of the pool closer than this [rad] are one (a run's samples at rest
#: repeat q_d, and repeated LMIs only slow the solver).
SAME = 1e-6


class Design:
    """P for a rate α by cutting planes (module docstring).  The LMIs start at
    one corner at every given configuration; after each solve, the exact
    largest eigenvalue of 𝓜̃ᵀP + P𝓜̃ + 2αP at every corner and configuration of the
    pool is computed, and the worst violations join the constraints, until none is left
    (Kelley's cutting planes; Boyd & Vandenberghe, *Convex Optimization*, 2004, Sec. 11.1
    for the LMIs)."""

    def __init__(
        self,
        loop: ErrorLoop,
        scale: FloatArray,
        corners: Interval,
        samples: FloatArray,
        progress: Callable[[str], None] | None = None,
    ) -> None:
        self.loop, self.scale = loop, scale
        #: Told of each solve before it starts (a six-joint arm's take minutes).
        self.progress = progress
        mid = 0.5 * (corners.lo + corners.hi)
        points = [np.asarray(q, dtype=float) for q in samples]
        #: The pool's configurations, one of each within :data:`SAME`, the last given last
        #: (q_d, where :meth:`largest_alpha` reads the linear systems).
        self.points = [points[-1]]
        for q in points[-2::-1]:
            if np.min(np.abs(np.array(self.points) - q).max(axis=1)) > SAME:
                self.points.insert(0, q)
        self.corners = mid
        self._matrices: dict[tuple[int, int], FloatArray] = {}
        #: The (configuration, corner) pairs constrained so far: kept across rates, as
        #: what binds at one α binds near it.
        self.active = {(k, 0) for k in range(len(self.points))}
        #: A corner whose linear system at q_d does not decay, and its spectral abscissa.
        self.unstable: tuple[int, float] | None = None

    def matrix(self, k: int, v: int) -> FloatArray:
        """𝓜̃ at configuration k and corner v (cached)."""
        if (k, v) not in self._matrices:
            m = self.loop.matrix(self.points[k], self.corners[v])
            self._matrices[(k, v)] = m * self.scale[None, :] / self.scale[:, None]
        return self._matrices[(k, v)]

    def add_range(self, q_range: FloatArray) -> bool:
        """Add a grid of 3 per joint over ``q_range`` (n, 2) to the pool; whether any
        point is new."""
        axes = [np.linspace(lo, hi, 3) for lo, hi in q_range]
        grid = np.array(list(itertools.product(*axes)))
        known = np.array(self.points)
        new = [q for q in grid if np.min(np.abs(known - q).max(axis=1)) > SAME]
        self.points += new
        return bool(new)

    def largest_alpha(self) -> float:
        """The largest α (bisection, 6 halvings) with a P on the pool, at most the slowest
        decay of the linear systems of every corner at q_d; 0 where one of them does not
        decay (then no P exists: :attr:`unstable` names it)."""
        k = len(self.points) - 1
        rates = [float(np.linalg.eigvals(self.matrix(k, v)).real.max())
                 for v in range(self.corners.shape[0])]  # fmt: skip
        worst = int(np.argmax(rates))
        if rates[worst] >= 0:
            self.unstable = (worst, rates[worst])
            return 0.0
        lo, hi = 0.0, -rates[worst]
        for _ in range(6):
            mid = 0.5 * (lo + hi)
            if self.lyapunov(mid) is None:
                hi = mid
            else:
                lo = mid
        return lo

    def lyapunov(self, alpha: float) -> FloatArray | None:
        """P ≽ I with the LMIs at rate α on the whole pool, λ_max(P) least; None where
        infeasible."""
        active = self.active | {(k, 0) for k in range(len(self.points))}
        for _ in range(30):
            if self.progress is not None:
                m = self.loop.size
                self.progress(f"LMIs at alpha = {alpha:.3g}: {len(active)} blocks of {m}x{m}")
            p = _solve(self.loop.size, [self.matrix(k, v) for k, v in sorted(active)], alpha)
            if p is None:
                return None
            worst = []
            for k in range(len(self.points)):
                for v in range(self.corners.shape[0]):
                    if (k, v) in active:
                        continue
                    a = self.matrix(k, v)
                    top = float(np.linalg.eigvalsh(a.T @ p + p @ a + 2 * alpha * p)[-1])
                    if top > 0:
                        worst.append((top, k, v))
            if not worst:
                self.active = active
                return p
            active |= {(k, v) for _, k, v in sorted(worst, reverse=True)[:CUTS]}
            self.active = active
        return None


def _solve(m: int, matrices: list[FloatArray], alpha: float) -> FloatArray | None:
    """The LMIs of :class:`Design` for these matrices, by cvxpy and Clarabel."""
    import cvxpy as cp

    p = cp.Variable((m, m), symmetric=True)
    t = cp.Variable()
    cons = [p >> np.eye(m), p << t * np.eye(m)]
    cons += [a.T @ p + p @ a + 2 * alpha * p << 0 for a in matrices]
    prob = cp.Problem(cp.Minimize(t), cons)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # "inaccurate": the verification decides
            prob.solve(solver=cp.CLARABEL)  # type: ignore[no-untyped-call]
    except cp.SolverError:
        return None
    if prob.status not in ("optimal", "optimal_inaccurate") or p.value is None:
        return None
    value = np.asarray(p.value, dtype=float)
    return np.asarray(0.5 * (value + value.T))
