"""Rigid-body dynamics of revolute chains as trigonometric polynomials.

For a chain of revolute joints the rotation of every link is a product of one rotation
per joint, each linear in (cos q_j, sin q_j); the kinetic energy ½ q̇ᵀM(q)q̇ is quadratic
in those rotations and the potential U_g linear in them.  So every entry of M(q) is a
trigonometric polynomial of degree ≤ 2 in each joint angle and every g_i(q) = ∂U_g/∂q_i
one of degree ≤ 1 (the argument of e.g. Spong, Hutchinson & Vidyasagar, *Robot
Modeling and Control*, 2006, Sec. 7.3, where M is built from link Jacobians).

:func:`trig_coefficients` recovers such a polynomial exactly from (2d + 1)ⁿ samples
by an FFT and verifies the degree claim at random configurations; nothing is assumed
about a robot that fails the check.

:class:`FourierDynamics` is the generated form the compiled simulator uses: M(q),
C(q, q̇)q̇ and g(q) of any :class:`rled.model.robots.Robot` sampled from the robot's own
methods (closed form or Pinocchio), so the compiled path has no hand-kept copy of
the rigid-body equations.  With c_f = cos(f·q), s_f = sin(f·q) for integer frequency
vectors f,

    M_ij(q) = Σ_f a_fij c_f + b_fij s_f,     g_i(q) = Σ_f α_fi c_f + β_fi s_f,

and the Coriolis/centrifugal vector comes from the Christoffel symbols (the paper's
(2) with C in Christoffel form; any factorisation gives the same C q̇):

    (C q̇)_i = Σ_jk (∂M_ij/∂q_k − ½ ∂M_jk/∂q_i) q̇_j q̇_k,
    ∂M_ij/∂q_k = Σ_f f_k (b_fij c_f − a_fij s_f).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from rled.core.errors import RLEDError
from rled.core.validation import FloatArray

if TYPE_CHECKING:  # the robots' modules import this one: no import back at run time
    from rled.model.robots.protocol import Robot

IntArray = NDArray[np.int64]

#: Coefficients below this fraction of the largest one are rounding noise of the FFT.
NOISE = 1e-12


def frequency_grid(n: int, degree: int) -> IntArray:
    """Frequency vector of each FFT coefficient, shape (k,)*n + (n,), k = 2 degree + 1,
    in ``numpy.fft.fftfreq`` order per axis (the layout of :func:`trig_coefficients`)."""
    k = 2 * degree + 1
    f1 = np.fft.fftfreq(k, 1.0 / k).astype(np.int64)
    return np.stack(np.meshgrid(*([f1] * n), indexing="ij"), axis=-1)


def trig_coefficients(
    fn: Callable[[FloatArray], Any], n: int, degree: int, what: str
) -> tuple[Any, IntArray]:
    """Exact Fourier coefficients of a matrix-valued trigonometric polynomial.

    Parameters
    ----------
    fn : callable
        q ↦ array of any fixed shape; claimed to be of degree ≤ ``degree`` in each of
        the ``n`` angles.
    n : int
        Number of angles.
    degree : int
        Degree per angle.
    what : str
        Names ``fn`` in the error message.

    Returns
    -------
    coef : ndarray, complex, shape (k,)*n + fn's shape, k = 2 degree + 1
        fn(q) = Re Σ_f coef[f] exp(i f·q) (exactly, for a real fn).
    freqs : ndarray, int, shape (k,)*n + (n,)
        The frequency vector of each coefficient.

    Raises
    ------
    RLEDError
        ``fn`` differs from the interpolant at random configurations: it is not such a
        polynomial.
    """
    k = 2 * degree + 1
    nodes = 2 * np.pi * np.arange(k) / k
    sample = np.asarray(fn(np.zeros(n)))
    values = np.empty((k,) * n + sample.shape)
    for idx in itertools.product(range(k), repeat=n):
        values[idx] = fn(nodes[list(idx)])
    coef = np.fft.fftn(values, axes=tuple(range(n))) / k**n
    freqs = frequency_grid(n, degree)
    rng = np.random.default_rng(1)
    scale = max(1.0, float(np.abs(values).max()))
    for q in rng.uniform(-np.pi, np.pi, size=(10, n)):
        phase = np.exp(1j * (freqs @ q))
        rebuilt = np.tensordot(phase, coef, axes=(tuple(range(n)), tuple(range(n)))).real
        if np.abs(rebuilt - fn(q)).max() > 1e-8 * scale:
            raise RLEDError(
                f"{what} is not a trigonometric polynomial of degree {degree} per joint"
            )
    return coef, freqs


@dataclass(frozen=True, kw_only=True)
class FourierDynamics:
    """M(q) (links only), C(q, q̇)q̇ and g(q) of S robots with one shared term structure.

    Attributes
    ----------
    freqs : ndarray, int, shape (F, n)
        Frequency vectors f (one of each ±f pair).
    m_term, m_row, m_col : ndarray, int, shape (K,)
        Frequency index and entry (i, j) of each term of M (both triangles stored).
    m_a, m_b : ndarray, shape (S, K) [kg m²]
        Cosine and sine coefficients of each term, per robot.
    g_term, g_row : ndarray, int, shape (G,)
        Frequency index and row i of each term of g.
    g_a, g_b : ndarray, shape (S, G) [N m]
        Their coefficients, per robot.
    """

    freqs: IntArray
    m_term: IntArray
    m_row: IntArray
    m_col: IntArray
    m_a: FloatArray
    m_b: FloatArray
    g_term: IntArray
    g_row: IntArray
    g_a: FloatArray
    g_b: FloatArray

    @property
    def n(self) -> int:
        """Number of joints."""
        return int(self.freqs.shape[1])

    def evaluate(
        self, q: FloatArray, dq: FloatArray, robot: int = 0
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """M(q) (n, n), C(q, q̇)q̇ (n,) and g(q) (n,) of robot ``robot``, by the very
        kernel the compiled path compiles (:func:`rigid_body_terms`), run in Python."""
        n = self.n
        mass, coriolis, gravity = np.empty((n, n)), np.empty(n), np.empty(n)
        rigid_body_terms(
            np.asarray(q, dtype=float), np.asarray(dq, dtype=float), self.freqs,
            self.m_term, self.m_row, self.m_col, self.m_a[robot], self.m_b[robot],
            self.g_term, self.g_row, self.g_a[robot], self.g_b[robot],
            np.empty(3 * self.freqs.shape[0] + 6 * n), mass, coriolis, gravity,
        )  # fmt: skip
        return mass, coriolis, gravity

    def regressor_terms(self, robot: Robot) -> tuple[FloatArray, FloatArray]:
        """The gravity regressor Y(q) of ``robot`` (g = Y π, n × p) on this structure's
        terms of g: cosine and sine coefficients of each column, shape (p, G), so that
        Y_ij(q) = Σ_t [row t = i] (a_jt cos f_t·q + b_jt sin f_t·q).

        Parameters
        ----------
        robot : Robot
            One of the robots of this structure (same n).

        Raises
        ------
        RLEDError
            A column of Y has a term outside the structure's terms of g (it cannot be
            evaluated from this structure's table).
        """
        n, p = self.n, robot.gravity_parameters.size
        a, b = np.zeros((p, self.g_term.size)), np.zeros((p, self.g_term.size))
        for j in range(p):

            def column(q: FloatArray, j: int = j) -> FloatArray:
                return np.asarray(robot.gravity_regressor(q))[:, j]

            coef, freqs = trig_coefficients(column, n, 1, f"{robot}: column {j + 1} of Y(q)")
            flat, grid = coef.reshape(-1, n), freqs.reshape(-1, n)
            scale = max(1.0, float(np.abs(flat).max()))
            placed = np.zeros(flat.shape, dtype=bool)
            for t, (k, i) in enumerate(zip(self.g_term, self.g_row, strict=True)):
                f = self.freqs[k]
                for sign in (1, -1):
                    hits = np.flatnonzero(np.all(grid == sign * f, axis=1))
                    placed[hits, i] = True
                (at,) = np.flatnonzero(np.all(grid == f, axis=1))
                factor = 1.0 if not np.any(f) else 2.0
                a[j, t], b[j, t] = factor * flat[at, i].real, -factor * flat[at, i].imag
            if np.abs(flat[~placed]).max(initial=0.0) > 1e-12 * scale:
                raise RLEDError(f"column {j + 1} of {robot}'s Y(q) has a term that its g(q) lacks")
        return a, b

    @classmethod
    def of(cls, robots: Sequence[Robot]) -> FourierDynamics:
        """The shared structure of ``robots`` (same n) from their ``fourier_coefficients``
        (the last few results are kept, by robot identity: a gain search packs the same
        robot thousands of times).

        Raises
        ------
        RLEDError
            A robot's M or g is not a trigonometric polynomial of the stated degree.
        """
        key = tuple(id(r) for r in robots)
        if key in _RECENT:
            return _RECENT[key][1]
        found = cls._build(robots)
        _RECENT[key] = (tuple(robots), found)  # the robots kept alive, so ids stay theirs
        while len(_RECENT) > 16:
            del _RECENT[next(iter(_RECENT))]
        return found

    @classmethod
    def _build(cls, robots: Sequence[Robot]) -> FourierDynamics:
        n = robots[0].n
        pairs = [r.fourier_coefficients for r in robots]
        grid = frequency_grid(n, 2).reshape(-1, n)
        m_flat = np.stack([mc.reshape(grid.shape[0], n * n) for mc, _ in pairs])
        g_flat = np.stack([gc.reshape(grid.shape[0], n) for _, gc in pairs])
        half = np.array([_leading_positive(f) for f in grid])
        keep_m = _support(m_flat) & half[:, None]
        keep_g = _support(g_flat) & half[:, None]
        used = np.flatnonzero(keep_m.any(axis=1) | keep_g.any(axis=1))
        index = np.full(grid.shape[0], -1, dtype=np.int64)
        index[used] = np.arange(used.size)
        mf, me = np.nonzero(keep_m)
        gf, gi = np.nonzero(keep_g)
        # a real polynomial pairs f with −f: 2 Re(c e^{i f·q}) = 2 Re c cos − 2 Im c sin
        factor_m = np.where(np.abs(grid[mf]).sum(axis=1) == 0, 1.0, 2.0)
        factor_g = np.where(np.abs(grid[gf]).sum(axis=1) == 0, 1.0, 2.0)
        return cls(
            freqs=np.ascontiguousarray(grid[used]),
            m_term=index[mf],
            m_row=(me // n).astype(np.int64),
            m_col=(me % n).astype(np.int64),
            m_a=np.ascontiguousarray(factor_m * m_flat[:, mf, me].real),
            m_b=np.ascontiguousarray(-factor_m * m_flat[:, mf, me].imag),
            g_term=index[gf],
            g_row=gi.astype(np.int64),
            g_a=np.ascontiguousarray(factor_g * g_flat[:, gf, gi].real),
            g_b=np.ascontiguousarray(-factor_g * g_flat[:, gf, gi].imag),
        )


#: Recent :meth:`FourierDynamics.of` results by the robots' ids.
_RECENT: dict[tuple[int, ...], tuple[tuple[Robot, ...], FourierDynamics]] = {}


def fourier_coefficients(robot: Robot, what: str) -> tuple[Any, Any]:
    """Coefficients of M(q) (degree 2) and g(q) (degree 1, placed on the degree-2 grid).

    Returns
    -------
    m_coef : ndarray, complex, shape (5,)*n + (n, n)
    g_coef : ndarray, complex, shape (5,)*n + (n,)
        In the frequency order of ``numpy.fft.fftfreq(5)`` per axis.

    Raises
    ------
    RLEDError
        Not trigonometric polynomials of those degrees (``what`` names the robot).
    """
    n = robot.n
    m_coef, _ = trig_coefficients(robot.mass_matrix, n, 2, f"{what}: M(q)")
    g_small, _ = trig_coefficients(robot.gravity, n, 1, f"{what}: g(q)")
    g_coef = np.zeros((5,) * n + (n,), dtype=complex)
    g_coef[np.ix_(*[[0, 1, 4]] * n)] = g_small  # fftfreq(3) = (0, 1, −1) ↦ slots 0, 1, 4
    return m_coef, g_coef


def _leading_positive(f: IntArray) -> bool:
    """f = 0, or its first non-zero entry is positive (one of each ±f pair)."""
    nz = np.flatnonzero(f)
    return bool(nz.size == 0 or f[nz[0]] > 0)


def _support(coef: Any) -> NDArray[np.bool_]:
    """(frequency, entry) pairs with a coefficient above the FFT's rounding, any robot."""
    mag = np.abs(coef)
    return np.asarray((mag > NOISE * max(float(mag.max()), 1e-300)).any(axis=0))


def rigid_body_terms(
    q: FloatArray,
    dq: FloatArray,
    freqs: IntArray,
    m_term: IntArray,
    m_row: IntArray,
    m_col: IntArray,
    m_a: FloatArray,
    m_b: FloatArray,
    g_term: IntArray,
    g_row: IntArray,
    g_a: FloatArray,
    g_b: FloatArray,
    work: FloatArray,
    mass: FloatArray,
    coriolis: FloatArray,
    gravity: FloatArray,
) -> None:
    """Kernel: M(q) into ``mass`` (n, n), C(q, q̇)q̇ into ``coriolis`` (n,) and g(q) into
    ``gravity`` (n,) from one robot's coefficients (module docstring; arrays as in
    :class:`FourierDynamics`, coefficients of shape (K,) and (G,)).

    ``work`` is scratch of shape (3F + 6n,): cos f·q, sin f·q and f·q̇ per frequency, then
    cos k q_j, sin k q_j (k = 0, 1, 2) per joint.  cos and sin of f·q come from the
    products Π_j exp(i f_j q_j) (2n trigonometric calls in all, not 2F).
    """
    trig_table(q, dq, freqs, work)
    mass_coriolis(dq, freqs, m_term, m_row, m_col, m_a, m_b, work, mass, coriolis)
    for i in range(q.shape[0]):
        gravity[i] = 0.0
    gravity_sum(g_term, g_row, g_a, g_b, work, freqs.shape[0], gravity)


def mass_coriolis(
    dq: FloatArray, freqs: IntArray, m_term: IntArray, m_row: IntArray, m_col: IntArray,
    m_a: FloatArray, m_b: FloatArray, work: FloatArray, mass: FloatArray,
    coriolis: FloatArray,
) -> None:  # fmt: skip
    """Kernel: M(q) into ``mass`` (n, n) and C(q, q̇)q̇ into ``coriolis`` (n,) from the
    table ``work`` of :func:`trig_table` at (q, q̇) (module docstring)."""
    n = dq.shape[0]
    nf = freqs.shape[0]
    for i in range(n):
        coriolis[i] = 0.0
        for j in range(n):
            mass[i, j] = 0.0
    for t in range(m_term.shape[0]):
        k, i, j = m_term[t], m_row[t], m_col[t]
        c, s = work[k], work[nf + k]
        mass[i, j] += m_a[t] * c + m_b[t] * s
        e = m_b[t] * c - m_a[t] * s  # ∂M_ij/∂q_r = f_r e
        # Σ_k ∂M_ij/∂q_k q̇_j q̇_k = e q̇_j (f·q̇);  −½ ∂M_ij/∂q_r q̇_i q̇_j for every row r
        coriolis[i] += e * dq[j] * work[2 * nf + k]
        half = 0.5 * e * dq[i] * dq[j]
        for r in range(n):
            coriolis[r] -= freqs[k, r] * half


def dynamics_rate(
    dq: FloatArray, freqs: IntArray, m_term: IntArray, m_row: IntArray, m_col: IntArray,
    m_a: FloatArray, m_b: FloatArray, g_term: IntArray, g_row: IntArray, g_a: FloatArray,
    g_b: FloatArray, work: FloatArray, matrix: FloatArray, vector: FloatArray,
) -> None:  # fmt: skip
    """Kernel: the rate of τ_id(q, q̇, a) = M(q) a + C(q, q̇)q̇ + g(q) along the motion with
    a held, at a = q̈: d/dt τ_id = P q̈ + r, P = Ṁ + ∂(Cq̇)/∂q̇ into ``matrix`` (n, n) and
    r = (∂(Cq̇)/∂q + ∂g/∂q) q̇ into ``vector`` (n,), exactly, from the table ``work`` of
    :func:`trig_table` at (q, q̇).

    Per term of M_ij, with m = a c + b s, e = b c − a s (so ė = −m w) and w = f·q̇: Ṁ_ij
    = e w; the Coriolis terms e q̇_j w (row i) and −½ f_r e q̇_i q̇_j (row r) of
    :func:`mass_coriolis` give, through q, −m w² q̇_j and ½ f_r m w q̇_i q̇_j to r, and,
    through q̇, e w to P_ij, e q̇_j f_r to P_ir and −½ f_r e q̇_j, −½ f_r e q̇_i to P_ri,
    P_rj; each term of g gives (b c − a s) w to r.
    """
    n = dq.shape[0]
    nf = freqs.shape[0]
    for i in range(n):
        vector[i] = 0.0
        for j in range(n):
            matrix[i, j] = 0.0
    for t in range(m_term.shape[0]):
        k, i, j = m_term[t], m_row[t], m_col[t]
        c, s, w = work[k], work[nf + k], work[2 * nf + k]
        m = m_a[t] * c + m_b[t] * s
        e = m_b[t] * c - m_a[t] * s
        vector[i] -= m * w * w * dq[j]
        matrix[i, j] += 2.0 * e * w
        for r in range(n):
            f = freqs[k, r]
            vector[r] += 0.5 * f * m * w * dq[i] * dq[j]
            matrix[i, r] += e * dq[j] * f
            matrix[r, i] -= 0.5 * f * e * dq[j]
            matrix[r, j] -= 0.5 * f * e * dq[i]
    for t in range(g_term.shape[0]):
        k = g_term[t]
        vector[g_row[t]] += (g_b[t] * work[k] - g_a[t] * work[nf + k]) * work[2 * nf + k]


def trig_table(q: FloatArray, dq: FloatArray, freqs: IntArray, work: FloatArray) -> None:
    """Kernel: cos f·q, sin f·q and f·q̇ of every frequency f into ``work`` (3F,), then
    cos k q_j, sin k q_j (k = 0, 1, 2) per joint into ``work[3F:]`` (6n,), from the
    products Π_j exp(i f_j q_j) (2n trigonometric calls in all, not 2F)."""
    n = q.shape[0]
    nf = freqs.shape[0]
    base = 3 * nf
    for j in range(n):
        c, s = math.cos(q[j]), math.sin(q[j])
        b = base + 6 * j
        work[b], work[b + 1], work[b + 2] = 1.0, c, c * c - s * s
        work[b + 3], work[b + 4], work[b + 5] = 0.0, s, 2.0 * s * c
    for k in range(nf):
        re, im, rate = 1.0, 0.0, 0.0
        for j in range(n):
            f = freqs[k, j]
            if f != 0:
                c = work[base + 6 * j + abs(f)]
                s = work[base + 6 * j + 3 + abs(f)] * (1.0 if f > 0 else -1.0)
                re, im = re * c - im * s, re * s + im * c
                rate += f * dq[j]
        work[k] = re
        work[nf + k] = im
        work[2 * nf + k] = rate


def gravity_sum(
    g_term: IntArray, g_row: IntArray, g_a: FloatArray, g_b: FloatArray, work: FloatArray,
    nf: int, gravity: FloatArray,
) -> None:  # fmt: skip
    """Kernel: adds g(q) of the coefficients g_a, g_b (G,) into ``gravity`` (n,), from the
    table ``work`` of :func:`trig_table` (F frequencies)."""
    for t in range(g_term.shape[0]):
        k = g_term[t]
        gravity[g_row[t]] += g_a[t] * work[k] + g_b[t] * work[nf + k]
