"""Proposition 1's closed loop in error coordinates, exactly and enclosed over boxes.

Only Φ(q_d)θ̂ enters the command (8), so w = Φ(q_d)θ̂ ∈ Rⁿ replaces the m integrator
states: ẇ = Ψ(−q̇ − ε q̃ + ε ϑ), Ψ = Φ(q_d)ΓΦᵀ(q_d).  At rest at q_d, (9) gives ϑ = 0,
eq. (2) gives i* = K_m⁻¹g(q_d) and eq. (1) u* = R i*, so w* = R K_m⁻¹ g(q_d): an isolated
equilibrium for each plant.  In the errors x = (ĩ, q̃, q̇, ϑ, w̃) = (i − i*, q − q_d, q̇,
ϑ, w − w*) ∈ R⁵ⁿ, eqs. (1), (2), (8), (9) read exactly

    L ĩ̇  = −R ĩ − K̄_P q̃ − (K̄_V + K_b) q̇ − K̄_D ϑ + w̃
    q̃̇   = q̇
    D(q) q̈ = K_m ĩ − G(q) q̃ − F q̇ − C(q, q̇) q̇,   G(q) q̃ = g(q) − g(q_d)
    ϑ̇   = B q̇ − A ϑ
    w̃̇   = Ψ(−q̇ − ε q̃ + ε ϑ)

that is ẋ = 𝓜(q, θ, q̇) x exactly, with θ = (K_a, R, 1/L, K_e) per joint, K_m = N K_a,
K_b = N K_e, F the viscous friction at the links, and the Coriolis term C(q, q̇)q̇ written
C(q, y)q̇ with y = q̇ (C linear in y, from the trigonometric form's own kernel
:func:`rled.model.rigid_body.mass_coriolis`): the q̈ rows' q̇ block is −D⁻¹(F + C(q, y)).
Over a set where |q̇_j| ≤ r_j, y ranges over that box, as q over its own: the cubic
term is a bounded parameter of a linear system (a quasi-LPV embedding), not a norm
bound, and 𝓜 being affine in y, a test convex in 𝓜 needs only the box's vertices.
𝓜 is multi-affine in θ (each entry of degree at most one in each of K_a, R, 1/L, K_e;
y does not meet θ), so any function convex in 𝓜 takes its largest value over
a box of θ at a vertex.  G(q) is the
secant of g: row i is ∇g_i at some point of the segment [q_d, q] (the mean-value
theorem), so over a box of q it lies in the interval gradient over the box's hull with
q_d.  M(q) and g(q) are the robot's exact trigonometric form
(:class:`rled.model.rigid_body.FourierDynamics`), enclosed over boxes of q by interval
cos and sin.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from rled.control.proposition1 import Proposition1, psi
from rled.core.errors import ParameterError
from rled.core.interval import Interval
from rled.core.interval_matrix import inverse, matmul
from rled.core.validation import FloatArray, IntArray
from rled.model.plant import Plant
from rled.model.rigid_body import FourierDynamics

if TYPE_CHECKING:
    from rled.sim.trajectory import Trajectory

#: Relative error allowed for the trigonometric form of M(q) and ∂g/∂q against the robot's
#: own (its FFT keeps coefficients above 1e-12 of the largest; the tests hold it to 1e-11).
MODEL_ERROR = 1e-9
#: Gauss-Legendre nodes of the secant G(q) for the design (not the verification).
_NODES = 8


@dataclass(frozen=True, eq=False)
class ErrorLoop:
    """The closed loop of one Proposition 1 regulator on one nominal plant (module
    docstring), its parameters θ free.

    Parameters
    ----------
    plant : Plant
        The nominal plant (robot, gears, rotor inertia, viscous friction).
    controller : Proposition1
        The gains.
    """

    plant: Plant
    controller: Proposition1
    fd: FourierDynamics = field(init=False, repr=False)

    def __post_init__(self) -> None:
        f = self.plant.friction
        if f is not None and np.any(f.coulomb != 0):
            raise ParameterError(
                "the computed certificate covers viscous friction only; the plant has "
                "Coulomb friction (friction.coulomb)"
            )
        object.__setattr__(self, "fd", FourierDynamics.of([self.plant.robot]))

    @property
    def n(self) -> int:
        """Joints."""
        return self.plant.n

    @property
    def size(self) -> int:
        """State dimension, 5n."""
        return 5 * self.n

    @property
    def viscous(self) -> FloatArray:
        """F at the links [N m s/rad]."""
        f, d = self.plant.friction, self.plant.drives
        if f is None:
            return np.zeros(self.n)
        return np.asarray(f.viscous * f.side_ratio(d.gear_ratio) ** 2, dtype=float)

    @property
    def psi(self) -> FloatArray:
        """Ψ = Φ(q_d)ΓΦᵀ(q_d), shape (n, n)."""
        c = self.controller
        return psi(self.plant.regressor(c.q_desired), c.Gamma)

    # -- exact, for the design ------------------------------------------------------------
    def inertia(self, q: FloatArray) -> FloatArray:
        """D(q), shape (n, n) [kg m²], from the trigonometric form."""
        mass, _, _ = self.fd.evaluate(q, np.zeros(self.n))
        return np.asarray(mass + np.diag(self.plant.drives.reflected_inertia))

    def gravity_jacobian(self, q: FloatArray) -> FloatArray:
        """∂g/∂q at q, shape (n, n) [N m/rad]: the middle of its enclosure at the point."""
        box = self._jacobian_box(Interval(np.asarray(q, dtype=float)[None]))
        return np.asarray(0.5 * (box.lo[0] + box.hi[0]))

    def secant(self, q: FloatArray) -> FloatArray:
        """G(q) with G(q)(q − q_d) = g(q) − g(q_d): ∫₀¹ ∂g/∂q(q_d + s(q − q_d)) ds by
        Gauss-Legendre quadrature."""
        nodes, weights = np.polynomial.legendre.leggauss(_NODES)
        qd = self.controller.q_desired
        at = qd[None] + 0.5 * (1 + nodes[:, None]) * (np.asarray(q, dtype=float) - qd)[None]
        box = self._jacobian_box(Interval(at))
        return np.asarray(np.einsum("k,kij->ij", 0.5 * weights, 0.5 * (box.lo + box.hi)))

    def matrix(
        self, q: FloatArray, theta: FloatArray, rate: FloatArray | None = None
    ) -> FloatArray:
        """𝓜(q, θ, y), shape (5n, 5n), for θ = (K_a, R, L, K_e), shape (4, n).

        Parameters
        ----------
        q : ndarray, shape (n,)
            Link positions [rad].
        theta : ndarray, shape (4, n)
            The plant's motor parameters (K_a, R, 1/L, K_e).
        rate : ndarray, shape (n,), optional
            y, the velocity in C(q, y) [rad/s] (default 0: the linearisation at rest).
        """
        dinv = Interval(np.linalg.inv(self.inertia(q)))
        point = Interval(np.asarray(q, dtype=float)[None])
        y = np.zeros(self.n) if rate is None else np.asarray(rate, dtype=float)
        cor = self._coriolis_box(point, Interval(y[None]))[0]
        out = self._assemble(dinv, Interval(self.secant(q)), Interval(0.5 * (cor.lo + cor.hi)),
                             *(Interval(t) for t in theta))  # fmt: skip
        return 0.5 * (out.lo + out.hi)

    # -- enclosed, for the verification ---------------------------------------------------
    def enclosure(self, qlo: FloatArray, qhi: FloatArray, theta: Interval,
                  rate: FloatArray | None = None) -> Interval:  # fmt: skip
        """[𝓜] over boxes: every 𝓜(q, θ, y) with q in [qlo, qhi], θ in ``theta`` and y
        given, and every secant G(q) there.  𝓜 is affine in y, so a test convex in 𝓜
        that holds at every vertex of a box of y holds on it: the caller passes the
        vertices (an interval of y loses that y is one vector, and is far wider).

        Parameters
        ----------
        qlo, qhi : ndarray, shape (c, n)
            The boxes of q [rad].
        theta : Interval, shape (c, 4, n)
            The boxes of (K_a, R, 1/L, K_e).
        rate : ndarray, shape (c, n), optional
            y, the velocity in C(q, y) [rad/s] (default 0: the loop at rest).

        Returns
        -------
        Interval, shape (c, 5n, 5n)
        """
        q = Interval(qlo, qhi)
        qd = self.controller.q_desired
        hull = Interval(np.minimum(qlo, qd), np.maximum(qhi, qd))
        d = _widened(self._inertia_box(q))
        g = _widened(self._jacobian_box(hull))
        y = np.zeros(qlo.shape) if rate is None else np.asarray(rate, dtype=float)
        cor = _widened(self._coriolis_box(q, Interval(y)))
        return self._assemble(inverse(d), g, cor, *(theta[:, k] for k in range(4)))

    def _phases(self, q: Interval) -> tuple[Interval, Interval]:
        """cos and sin of f·q for every frequency f, shape (c, F)."""
        f = self.fd.freqs.astype(float)
        phase = (q[:, None, :] * Interval(f)[None]).sum(axis=-1)
        return phase.cos(), phase.sin()

    def _inertia_box(self, q: Interval) -> Interval:
        fd, n = self.fd, self.n
        cos, sin = self._phases(q)
        terms = Interval(fd.m_a[0]) * cos[:, fd.m_term] + Interval(fd.m_b[0]) * sin[:, fd.m_term]
        lo = np.zeros((q.lo.shape[0], n, n))
        hi = lo.copy()
        out = Interval(lo, hi) + Interval(np.diag(self.plant.drives.reflected_inertia))
        for t in range(fd.m_term.size):
            i, j = fd.m_row[t], fd.m_col[t]
            s = out[:, i, j] + terms[:, t]
            out.lo[:, i, j], out.hi[:, i, j] = s.lo, s.hi
        return out

    def _jacobian_box(self, q: Interval) -> Interval:
        fd, n = self.fd, self.n
        cos, sin = self._phases(q)
        rate = Interval(fd.g_b[0]) * cos[:, fd.g_term] - Interval(fd.g_a[0]) * sin[:, fd.g_term]
        zero = np.zeros((q.lo.shape[0], n, n))
        out = Interval(zero, zero.copy())  # filled in place below
        for t in range(fd.g_term.size):
            i = fd.g_row[t]
            s = out[:, i, :] + rate[:, t, None] * Interval(fd.freqs[fd.g_term[t]].astype(float))
            out.lo[:, i, :], out.hi[:, i, :] = s.lo, s.hi
        return out

    def _coriolis_box(self, q: Interval, y: Interval) -> Interval:
        """[C(q, y)] (c, n, n) over boxes of q and y (c, n), with C(q, y)y the Coriolis
        term of :func:`rled.model.rigid_body.mass_coriolis`: per term of M_ij, with e =
        b cos f·q − a sin f·q, C_ij gains e f·y and C_rj gains −½ f_r e y_i."""
        fd, n = self.fd, self.n
        cos, sin = self._phases(q)
        e = Interval(fd.m_b[0]) * cos[:, fd.m_term] - Interval(fd.m_a[0]) * sin[:, fd.m_term]
        f = fd.freqs.astype(float)
        fy = (y[:, None, :] * Interval(f)[None]).sum(axis=-1)  # f·y, (c, F)
        zero = np.zeros((q.lo.shape[0], n, n))
        out = Interval(zero, zero.copy())  # filled in place below
        for t in range(fd.m_term.size):
            k, i, j = fd.m_term[t], fd.m_row[t], fd.m_col[t]
            s = out[:, i, j] + e[:, t] * fy[:, k]
            out.lo[:, i, j], out.hi[:, i, j] = s.lo, s.hi
            for r in np.flatnonzero(f[k]):
                s = out[:, r, j] + e[:, t] * y[:, i] * Interval(-0.5 * f[k, r])
                out.lo[:, r, j], out.hi[:, r, j] = s.lo, s.hi
        return out

    def _assemble(self, dinv: Interval, g: Interval, cor: Interval, ka: Interval, r: Interval,
                  ind: Interval, ke: Interval) -> Interval:  # fmt: skip  # ind: 1/L
        """𝓜 from D⁻¹, G, C (…, n, n) and θ's rows (…, n), in interval arithmetic."""
        c, n = self.controller, self.n
        gear = self.plant.drives.gear_ratio
        km, kb, inv_l = ka * gear, ke * gear, ind
        lead = np.broadcast_shapes(dinv.lo.shape[:-2], ka.lo.shape[:-1])
        lo = np.zeros((*lead, 5 * n, 5 * n))
        hi = lo.copy()
        idx = np.arange(n)

        def put(rows: slice, cols: slice, block: Interval) -> None:
            lo[..., rows, cols], hi[..., rows, cols] = block.lo, block.hi

        def diag(rows: int, cols: int, v: Interval) -> None:
            lo[..., rows * n + idx, cols * n + idx] = v.lo
            hi[..., rows * n + idx, cols * n + idx] = v.hi

        # ĩ rows: L⁻¹(−R, −K̄_P, −(K̄_V + K_b), −K̄_D, I)
        diag(0, 0, -(r * inv_l))
        diag(0, 1, -(inv_l * c.KP))
        diag(0, 2, -(inv_l * (kb + c.KV)))
        diag(0, 3, -(inv_l * c.KD))
        diag(0, 4, inv_l)
        diag(1, 2, Interval(np.ones(n)))
        # q̈ rows: D⁻¹(K_m, −G, −(F + C(q, y)), 0, 0)
        block = slice(2 * n, 3 * n)
        put(block, slice(0, n), dinv * km[..., None, :])
        put(block, slice(n, 2 * n), -matmul(dinv, g))
        put(block, slice(2 * n, 3 * n), -matmul(dinv, cor + Interval(np.diag(self.viscous))))
        diag(3, 2, Interval(c.B))
        diag(3, 3, Interval(-c.A))
        p = self.psi
        w = slice(4 * n, 5 * n)
        put(w, slice(n, 2 * n), Interval(-c.epsilon * p))
        put(w, slice(2 * n, 3 * n), Interval(-p))
        put(w, slice(3 * n, 4 * n), Interval(c.epsilon * p))
        return Interval(lo, hi)

    # -- the initial state ------------------------------------------------------------------
    def equilibrium(self, theta: Interval) -> tuple[Interval, Interval]:
        """i* = K_m⁻¹g(q_d) [A] and w* = R i* [V] for every θ of ``theta`` (shape (4, n)),
        each shape (n,): the current and the voltage that hold q_d (eq. (1)-(2) at rest)."""
        gd = Interval(self.plant.robot.gravity(self.controller.q_desired))
        i_star = gd / (theta[0] * self.plant.drives.gear_ratio)
        return i_star, theta[1] * i_star

    def initial(self, x0: FloatArray, theta: Interval) -> Interval:
        """x(0) in error coordinates for every θ of ``theta`` (shape (4, n)): ĩ = i(0) −
        K_m⁻¹g(q_d), q̃ = q(0) − q_d, q̇(0), ϑ = 0, w̃ = −R K_m⁻¹ g(q_d) (θ̂(0) = 0).

        Parameters
        ----------
        x0 : ndarray, shape (3n,)
            The plant's initial state (i, q, q̇).
        """
        n, c = self.n, self.controller
        i_star, w_star = self.equilibrium(theta)
        parts = [
            Interval(x0[:n]) - i_star,
            Interval(x0[n : 2 * n] - c.q_desired),
            Interval(x0[2 * n :]),
            Interval(np.zeros(n)),
            -w_star,
        ]
        return Interval(
            np.concatenate([p.lo for p in parts]), np.concatenate([p.hi for p in parts])
        )

    def voltage_rows(self) -> FloatArray:
        """u − w* = −K̄_P q̃ − K̄_D ϑ − K̄_V q̇ + w̃ as rows of x, shape (n, 5n)."""
        n, c = self.n, self.controller
        rows = np.zeros((n, 5 * n))
        idx = np.arange(n)
        rows[idx, n + idx] = -c.KP
        rows[idx, 2 * n + idx] = -c.KV
        rows[idx, 3 * n + idx] = -c.KD
        rows[idx, 4 * n + idx] = 1.0
        return rows


def _widened(x: Interval) -> Interval:
    """``x`` (…, n, n) widened by :data:`MODEL_ERROR` of its largest entry per matrix."""
    pad = MODEL_ERROR * x.magnitude().max(axis=(-1, -2), keepdims=True)
    return x + Interval(-pad, pad)


def rate_vertices(rates: FloatArray) -> FloatArray:
    """The 2ⁿ vertices of the box |y_j| ≤ r_j, shape (2ⁿ, n) [rad/s]."""
    signs = np.array(list(itertools.product((-1.0, 1.0), repeat=rates.size)))
    return np.asarray(signs * rates[None, :])


def cells(lo: FloatArray, hi: FloatArray, corners: Interval, ys: FloatArray, owner: IntArray,
          cell: IntArray) -> tuple[FloatArray, FloatArray, Interval, FloatArray]:  # fmt: skip
    """:meth:`ErrorLoop.enclosure`'s arguments for the cells k: the q-box ``owner[k]`` of
    ``lo``, ``hi`` (c, n), the corner ``cell[k] // Y`` of θ (V, 4, n) and the vertex
    ``cell[k] % Y`` of y (Y, n).  Every cell of every box: ``owner, cell =
    divmod(arange(c·V·Y), V·Y)``."""
    v, y = np.divmod(cell, ys.shape[0])
    return lo[owner], hi[owner], corners[v], ys[y]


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
