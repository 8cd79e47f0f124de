"""Compiled closed-loop simulation: a numba right-hand side under ODEPACK's LSODA.

The same model as :mod:`rled.sim.reference`, generated rather than re-typed:

* the electrical equation (1), the drive limits, friction and Proposition 1's (8)-(9)
  are the very kernels the reference path calls (:func:`rled.model.plant.armature_rate`,
  :func:`rled.model.plant.drive_voltage`, :func:`rled.model.friction.friction_torque`,
  :func:`rled.control.proposition1.regulator_voltage` and ``regulator_rate``), compiled
  here by numba;
* the rigid-body terms M(q), C(q, q̇)q̇, g(q) of (2) are the robot's own (closed form or
  Pinocchio), sampled into exact trigonometric polynomials
  (:class:`rled.model.rigid_body.FourierDynamics`) and evaluated by a compiled kernel;
  D = M + N J N is then solved for q̈ by a Cholesky factorisation (D is symmetric
  positive definite, property (3); Golub & Van Loan, *Matrix Computations*, 4th ed.,
  Alg. 4.2.1).

Nothing is specific to two joints.

Integrator, chosen by benchmark (``benchmarks/bench_compiled.py``, figures in the
README): ODEPACK's LSODA, the same method as the reference path's default, through
``scipy.integrate.odeint`` (which steps to every output time inside ODEPACK, measured
1.3-1.9x faster for a batch of 100 than ``scipy.integrate.ode`` called once per output
time), calling the compiled right-hand side and a compiled Jacobian (forward differences of the same
kernels, one plant's block at a time: one call where LSODA would difference the band
through 2w − 1 Python callbacks).  A batch of S plants is one stacked system whose
Jacobian is block diagonal, given to LSODA as banded (half-bandwidth w − 1, w one
plant's state size), so one Python call evaluates every plant.
LSODA's local error test uses the weighted *max* norm (ODEPACK's STODA calls VMNORM),
so one plant's error cannot hide among many; the shared step size is the smallest any
plant needs.  Wheels only: numbalsoda (LSODA callable from numba, faster still) needs a
Fortran compiler on this Python, and explicit Runge-Kutta methods are held to tiny
steps by the loop's fast modes (−101 ± 555j 1/s in Section 4).

A plant whose state leaves ``divergence_limit`` (or turns non-finite) is frozen where it
is and reported as diverged, so the others of its batch run on; an exhausted
``max_evaluations`` budget freezes all.  numba caches the machine code on disk
(``cache=True``): the first run of a fresh install compiles (a few seconds,
:func:`compile_kernels` measures it), later runs load it.
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

import numba
import numpy as np
from numpy.typing import NDArray
from scipy.integrate import ODEintWarning, odeint

from rled.control.proposition1 import Proposition1, regulator_rate, regulator_voltage
from rled.core.errors import ParameterError, SimulationError
from rled.model.friction import friction_torque
from rled.model.plant import Plant, armature_rate, drive_voltage
from rled.sim.trajectory import SolverStats, Trajectory
from rled.model.rigid_body import FourierDynamics, rigid_body_terms
from rled.sim.reference import SolverOptions, output_times
from rled.core.validation import FloatArray

IntArray = NDArray[np.int64]

_armature_rate = numba.njit(cache=True, inline="always", error_model="numpy")(armature_rate)
_drive_voltage = numba.njit(cache=True, inline="always", error_model="numpy")(drive_voltage)
_friction_torque = numba.njit(cache=True, inline="always", error_model="numpy")(friction_torque)
_regulator_voltage = numba.njit(cache=True, inline="always", error_model="numpy")(regulator_voltage)
_regulator_rate = numba.njit(cache=True, inline="always", error_model="numpy")(regulator_rate)
_rigid_body_terms = numba.njit(cache=True, inline="always", error_model="numpy")(rigid_body_terms)

#: Rows of the per-joint block of a sample's parameter vector.
_ROWS = (
    "R",
    "L",
    "Kb",
    "Km",
    "Jr",
    "Fv",
    "Fc",
    "ratio",
    "ilim",
    "vlim",
    "KP",
    "KD",
    "KV",
    "A",
    "B",
    "qd",
    "windup",
)
_NR = len(_ROWS)

#: Solver name recorded in :class:`rled.sim.trajectory.SolverStats`.
METHOD = "LSODA (odeint, compiled)"


@numba.njit(cache=True, error_model="numpy")
def _cholesky_solve(a: FloatArray, b: FloatArray, out: FloatArray) -> None:
    """Solve a x = b for symmetric positive definite a (overwritten by its factor)."""
    n = b.shape[0]
    for j in range(n):
        s = a[j, j]
        for k in range(j):
            s -= a[j, k] * a[j, k]
        a[j, j] = math.sqrt(s)
        for i in range(j + 1, n):
            s = a[i, j]
            for k in range(j):
                s -= a[i, k] * a[j, k]
            a[i, j] = s / a[j, j]
    for i in range(n):
        s = b[i]
        for k in range(i):
            s -= a[i, k] * out[k]
        out[i] = s / a[i, i]
    for i in range(n - 1, -1, -1):
        s = out[i]
        for k in range(i + 1, n):
            s -= a[k, i] * out[k]
        out[i] = s / a[i, i]


@numba.njit(cache=True, inline="always", error_model="numpy")
def _row_blocks(
    p: FloatArray, n: int, m: int, nk: int, ng: int
) -> tuple[FloatArray, float, float, FloatArray, FloatArray, FloatArray, FloatArray,
           FloatArray, FloatArray]:  # fmt: skip
    """The blocks of one parameter row (the layout :meth:`CompiledModel._pack` writes):
    per-joint rows (_NR, n), ε, friction width, Γ (m,), Φ(q_d) (n, m), then the
    rigid-body coefficients m_a, m_b (nk,) and g_a, g_b (ng,)."""
    vec = p[: _NR * n].reshape((_NR, n))
    o = _NR * n
    eps, width = p[o], p[o + 1]
    o += 2
    gamma = p[o : o + m]
    o += m
    phi = p[o : o + n * m].reshape((n, m))
    o += n * m
    m_a, m_b = p[o : o + nk], p[o + nk : o + 2 * nk]
    o += 2 * nk
    return vec, eps, width, gamma, phi, m_a, m_b, p[o : o + ng], p[o + ng : o + 2 * ng]


@numba.njit(cache=True, inline="always", error_model="numpy")
def _loop_voltage(
    y: FloatArray, vec: FloatArray, phi: FloatArray, n: int, u: FloatArray, ua: FloatArray
) -> None:
    """u of (8) into ``u`` and the voltage the drivers apply into ``ua``, state y."""
    q, dq = y[n : 2 * n], y[2 * n : 3 * n]
    _regulator_voltage(q, dq, y[3 * n :], vec[10], vec[11], vec[12], vec[15], phi, u)
    _drive_voltage(u, y[:n], dq, vec[0], vec[2], vec[8], vec[9], ua)


@numba.njit(cache=True, error_model="numpy")
def _sample_rhs(
    y: FloatArray, p: FloatArray, ints: IntArray, work: FloatArray, mass: FloatArray,
    out: FloatArray,
) -> None:  # fmt: skip
    """ẏ of one closed loop y = (i, q, q̇, ϑ, θ̂) for the parameter row ``p``."""
    n, m, nk, ng, nf = ints[0], ints[1], ints[2], ints[3], ints[4]
    o = 5
    freqs = ints[o : o + nf * n].reshape((nf, n))
    o += nf * n
    m_term, m_row, m_col = (
        ints[o : o + nk],
        ints[o + nk : o + 2 * nk],
        ints[o + 2 * nk : o + 3 * nk],
    )
    o += 3 * nk
    g_term, g_row = ints[o : o + ng], ints[o + ng : o + 2 * ng]
    vec, eps, width, gamma, phi, m_a, m_b, g_a, g_b = _row_blocks(p, n, m, nk, ng)
    i, q, dq, xc = y[:n], y[n : 2 * n], y[2 * n : 3 * n], y[3 * n :]
    u, ua, tmp = work[:n], work[n : 2 * n], work[2 * n : 3 * n]
    h, g, f = work[3 * n : 4 * n], work[4 * n : 5 * n], work[5 * n : 6 * n]
    _loop_voltage(y, vec, phi, n, u, ua)
    _armature_rate(ua, i, dq, vec[0], vec[2], vec[1], out[:n])
    _rigid_body_terms(
        q,
        dq,
        freqs,
        m_term,
        m_row,
        m_col,
        m_a,
        m_b,
        g_term,
        g_row,
        g_a,
        g_b,
        work[6 * n :],
        mass,
        h,
        g,
    )
    _friction_torque(dq, vec[5], vec[6], width, vec[7], f)
    for j in range(n):
        out[n + j] = dq[j]
        mass[j, j] += vec[4, j]
        tmp[j] = vec[3, j] * i[j] - h[j] - g[j] - f[j]
    _cholesky_solve(mass, tmp, out[2 * n : 3 * n])
    _regulator_rate(
        q, dq, xc, u, vec[13], vec[14], eps, vec[15], gamma, phi, vec[16], tmp, out[3 * n :]
    )


@numba.njit(cache=True, error_model="numpy")
def _batch_rhs(
    y: FloatArray, t: float, P: FloatArray, ints: IntArray, status: FloatArray,
    limits: FloatArray, out: FloatArray,
) -> FloatArray:  # fmt: skip
    """ẏ of S stacked closed loops (odeint's argument order); frozen ones stay put.

    ``status[s] = (kind, t)``: 0 running, 1 diverged, 2 budget used up.  ``limits`` =
    (divergence limit, evaluation budget, evaluations so far).
    """
    n, nf = ints[0], ints[4]
    S = P.shape[0]
    w = y.shape[0] // S
    limits[2] += 1.0
    if limits[2] > limits[1]:
        for s in range(S):
            if status[s, 0] == 0.0:
                status[s, 0], status[s, 1] = 2.0, t
    work = np.empty(12 * n + 3 * nf)
    mass = np.empty((n, n))
    for s in range(S):
        ys, outs = y[s * w : (s + 1) * w], out[s * w : (s + 1) * w]
        if status[s, 0] == 0.0:
            big = 0.0
            for k in range(w):
                big = max(big, abs(ys[k]))
            if not big <= limits[0]:  # also catches NaN
                status[s, 0], status[s, 1] = 1.0, t
        if status[s, 0] != 0.0:
            outs[:] = 0.0
            continue
        _sample_rhs(ys, P[s], ints, work, mass, outs)
    return out


@numba.njit(cache=True, error_model="numpy")
def _batch_jacobian(
    y: FloatArray, t: float, P: FloatArray, ints: IntArray, status: FloatArray,
    limits: FloatArray, out: FloatArray,
) -> FloatArray:  # fmt: skip
    """∂ẏ/∂y of the S stacked loops by forward differences, one plant's block at a time,
    in LSODA's banded storage: ``jac[i − j + w − 1, j] = ∂f_i/∂y_j`` (block diagonal, so
    half-bandwidth w − 1).  The same kernels as :func:`_batch_rhs`; one call replaces
    the 2w − 1 calls LSODA would make to difference the band itself."""
    n, nf = ints[0], ints[4]
    S = P.shape[0]
    w = y.shape[0] // S
    limits[2] += w + 1.0
    jac = np.zeros((2 * w - 1, y.shape[0]))
    work = np.empty(12 * n + 3 * nf)
    mass = np.empty((n, n))
    f0, f1, yp = np.empty(w), np.empty(w), np.empty(w)
    for s in range(S):
        if status[s, 0] != 0.0:
            continue
        ys = y[s * w : (s + 1) * w]
        _sample_rhs(ys, P[s], ints, work, mass, f0)
        yp[:] = ys
        for k in range(w):
            h = 1.4901161193847656e-08 * max(abs(ys[k]), 1.0)  # √(machine ε) scaled
            yp[k] = ys[k] + h
            _sample_rhs(yp, P[s], ints, work, mass, f1)
            yp[k] = ys[k]
            for i in range(w):
                jac[w - 1 + i - k, s * w + k] = (f1[i] - f0[i]) / h
    return jac


@numba.njit(cache=True, error_model="numpy")
def _applied_voltages(Y: FloatArray, P: FloatArray, ints: IntArray, U: FloatArray) -> None:
    """Applied voltages U (S, T, n) of the states Y (S, T, w), by the kernels of (8)."""
    n, m, nk, ng = ints[0], ints[1], ints[2], ints[3]
    u = np.empty(n)
    for s in range(P.shape[0]):
        vec, _, _, _, phi, _, _, _, _ = _row_blocks(P[s], n, m, nk, ng)
        for k in range(Y.shape[1]):
            _loop_voltage(Y[s, k], vec, phi, n, u, U[s, k])


@dataclass(frozen=True)
class CompiledModel:
    """S closed loops packed for the compiled kernels (built by :meth:`pack`).

    Attributes
    ----------
    params : ndarray, shape (S, p)
        One row per loop: per-joint block (R, L, K_b, K_m, N J N, F_v, F_c, friction side
        ratio, current limit, voltage limit, K̄_P, K̄_D, K̄_V, a, b, q_d, anti-windup limit),
        ε, friction width, Γ, Φ(q_d), then the rigid-body coefficients.
    ints : ndarray, int, shape (r,)
        n, m and the shared rigid-body term structure.
    n, m : int
        Joints and adapted parameters.
    """

    params: FloatArray
    ints: IntArray
    n: int
    m: int

    @property
    def width(self) -> int:
        """State size of one loop, 3n + n + m."""
        return 4 * self.n + self.m

    @classmethod
    def pack(cls, plants: Sequence[Plant], controllers: Sequence[Proposition1]) -> CompiledModel:
        """Pack plant–controller pairs (same n and m) into parameter rows.

        Raises
        ------
        ParameterError
            A controller is not Proposition 1, or the loops differ in n or m.
        """
        for c in controllers:
            if not isinstance(c, Proposition1):
                raise ParameterError(
                    f"the compiled path simulates Proposition 1 only; got {type(c).__name__} "
                    "(use --solver reference)"
                )
        n, m = plants[0].n, controllers[0].m
        for p, c in zip(plants, controllers, strict=True):
            if p.n != n or c.n != n or c.m != m:
                raise ParameterError(
                    f"a compiled batch needs one n and m; got n = {p.n}, {c.n} and m = {c.m} "
                    f"against {n} and {m}"
                )
        gains = [
            (c.KP, c.KD, c.KV, c.A, c.B, c.q_desired, c.windup_limit, c.epsilon, c.Gamma,
             c.phi_desired)
            for c in controllers
        ]  # fmt: skip
        return cls._pack(plants, gains, m)

    @classmethod
    def held(cls, plant: Plant) -> CompiledModel:
        """The plant alone under a voltage held constant (zero-order hold): the loop's
        law with zero gains, Φ = I and Γ = 0, so u = θ̂ and θ̂ never moves; set θ̂ (the
        last n states) to the held voltage before each interval."""
        n = plant.n
        zero, one = np.zeros(n), np.ones(n)
        hold = (zero, zero, zero, one, one, zero, np.full(n, np.inf), 0.0, zero, np.eye(n))
        return cls._pack([plant], [hold], n)

    @classmethod
    def _pack(
        cls, plants: Sequence[Plant], gains: Sequence[tuple[Any, ...]], m: int
    ) -> CompiledModel:
        """Parameter rows from plants and (K̄_P, K̄_D, K̄_V, a, b, q_d, windup limit, ε, Γ,
        Φ(q_d)) per loop."""
        n = plants[0].n
        robots = list({id(p.robot): p.robot for p in plants}.values())
        row_of = {id(r): k for k, r in enumerate(robots)}
        fd = FourierDynamics.of(robots)
        nk, ng = fd.m_term.size, fd.g_term.size
        ints = np.concatenate(
            (
                np.array([n, m, nk, ng, fd.freqs.shape[0]], dtype=np.int64),
                fd.freqs.ravel(),
                fd.m_term,
                fd.m_row,
                fd.m_col,
                fd.g_term,
                fd.g_row,
            )
        ).astype(np.int64)
        rows = []
        for p, (KP, KD, KV, A, B, q_d, windup, eps, Gamma, phi) in zip(plants, gains, strict=True):
            d, fr = p.drives, p.friction
            zero = np.zeros(n)
            ilim, vlim = p.limits
            vec = (
                d.resistance,
                d.inductance,
                d.Kb,
                d.Km,
                d.reflected_inertia,
                zero if fr is None else fr.viscous,
                zero if fr is None else fr.coulomb,
                np.ones(n) if fr is None else fr.side_ratio(d.gear_ratio),
                ilim,
                vlim,
                KP,
                KD,
                KV,
                A,
                B,
                q_d,
                windup,
            )
            k = row_of[id(p.robot)]
            rows.append(
                np.concatenate(
                    (
                        np.concatenate(vec),
                        [eps, 1.0 if fr is None else fr.width],
                        Gamma,
                        phi.ravel(),
                        fd.m_a[k],
                        fd.m_b[k],
                        fd.g_a[k],
                        fd.g_b[k],
                    )
                )
            )
        return cls(params=np.ascontiguousarray(rows, dtype=float), ints=ints, n=n, m=m)


@dataclass(frozen=True)
class Batch:
    """S runs of one compiled batch on one time grid (from :func:`run_batch`).

    Attributes
    ----------
    t : ndarray, shape (T,)
        Sample times [s].
    states : ndarray, shape (S, T, 4n + m)
        (i, q, q̇, ϑ, θ̂) of each run; a failed run holds its last good state.
    voltage : ndarray, shape (S, T, n)
        Applied voltages [V].
    errors : tuple of (SimulationError or None), length S
        What stopped each run, or ``None``.
    solver : SolverStats
        The shared solver's work.
    """

    t: FloatArray
    states: FloatArray
    voltage: FloatArray
    errors: tuple[SimulationError | None, ...]
    solver: SolverStats

    @property
    def n(self) -> int:
        """Number of joints."""
        return int(self.voltage.shape[2])

    def block(self, k: int) -> FloatArray:
        """States block k of every run, shape (S, T, n): 0 i [A], 1 q [rad], 2 q̇ [rad/s]."""
        n = self.n
        return self.states[:, :, k * n : (k + 1) * n]

    def trajectory(self, s: int, controller: Proposition1) -> Trajectory:
        """Run s as a :class:`rled.sim.trajectory.Trajectory`."""
        n, y = self.n, self.states[s]
        xc = np.ascontiguousarray(y[:, 3 * n :])
        return Trajectory(
            t=self.t,
            q=np.ascontiguousarray(y[:, n : 2 * n]),
            dq=np.ascontiguousarray(y[:, 2 * n : 3 * n]),
            current=np.ascontiguousarray(y[:, :n]),
            voltage=self.voltage[s],
            controller_states=MappingProxyType(dict(controller.named_states(xc))),
            solver=self.solver,
        )


def run_batch(
    plants: Sequence[Plant],
    controllers: Sequence[Proposition1],
    x0: FloatArray,
    *,
    duration: float,
    output_interval: float = 0.01,
    options: SolverOptions | None = None,
) -> Batch:
    """Simulate S closed loops (1)-(2), (8)-(9) as one stacked system (module docstring).

    Parameters
    ----------
    plants, controllers : sequence of Plant, Proposition1, length S
        The loops; all with the same n and m.
    x0 : array_like, shape (3n,) or (S, 3n)
        Initial plant states (i [A], q [rad], q̇ [rad/s]); controllers start at rest.
    duration, output_interval : float
        Simulated time and output sampling [s], as in :func:`rled.sim.reference.simulate`.
    options : SolverOptions, optional
        rtol, atol, max_evaluations and divergence_limit are used; ``method`` is LSODA.
    """
    opts = options if options is not None else SolverOptions()
    model = CompiledModel.pack(plants, controllers)
    S, n, w = len(plants), model.n, model.width
    x0 = np.broadcast_to(np.asarray(x0, dtype=float), (S, 3 * n))
    if not np.all(np.isfinite(x0)):
        raise ParameterError(f"initial state must be finite (i, q, dq); got {x0.tolist()}")
    t_eval = output_times(duration, output_interval)
    y0 = np.zeros((S, w))
    y0[:, : 3 * n] = x0
    status = np.zeros((S, 2))
    limits = np.array([opts.divergence_limit, float(opts.max_evaluations), 0.0])
    out = np.empty(S * w)
    args = (model.params, model.ints, status, limits, out)
    Y, message = _integrate(y0.ravel(), t_eval, args, w, opts)
    if message:
        status[status[:, 0] == 0.0] = (3.0, math.nan)
    U = np.empty((S, t_eval.size, n))
    _applied_voltages(Y, model.params, model.ints, U)
    errors = tuple(_error(kind, t_stop, opts, message) for kind, t_stop in status)
    stats = SolverStats(METHOD, opts.rtol, opts.atol, int(limits[2]), 0, 0)
    return Batch(t=t_eval, states=Y, voltage=U, errors=errors, solver=stats)


def _error(kind: float, t_stop: float, opts: SolverOptions, message: str) -> SimulationError | None:
    """The error of a run's final status (``None``: it ran to the end)."""
    if kind == 1.0:
        return SimulationError(
            f"the closed loop diverged at t = {t_stop:.4g} s (a state exceeded "
            f"{opts.divergence_limit:g}); check the gains with the design conditions"
        )
    if kind == 2.0:
        return SimulationError(
            f"the solver used up simulation.max_evaluations = {opts.max_evaluations} "
            f"right-hand-side evaluations by t = {t_stop:.4g} s; loosen "
            "simulation.rtol/atol or raise simulation.max_evaluations"
        )
    if kind == 3.0:
        return SimulationError(f"the solver ({METHOD}) failed: {message}")
    return None


def simulate_batch(
    plants: Sequence[Plant],
    controllers: Sequence[Proposition1],
    x0: FloatArray,
    *,
    duration: float,
    output_interval: float = 0.01,
    options: SolverOptions | None = None,
) -> list[Trajectory | SimulationError]:
    """:func:`run_batch` as one trajectory, or the error that stopped it, per loop."""
    batch = run_batch(
        plants, controllers, x0, duration=duration, output_interval=output_interval,
        options=options,
    )  # fmt: skip
    return [
        err if err is not None else batch.trajectory(s, controllers[s])
        for s, err in enumerate(batch.errors)
    ]


def _integrate(
    y0: FloatArray, t_eval: FloatArray, args: tuple[Any, ...], w: int, opts: SolverOptions
) -> tuple[FloatArray, str]:
    """S stacked loops over all of t_eval by ``odeint`` (LSODA, compiled banded Jacobian
    of half-bandwidth w − 1; for S = 1 that is the full matrix).  Returns the states,
    shape (S, T, w), and LSODA's message ("" on success); after a failure every later
    output holds the last state LSODA reached."""
    with warnings.catch_warnings():  # its message is reported in the run's error
        warnings.simplefilter("ignore", ODEintWarning)
        Y, info = odeint(
            _batch_rhs, y0, t_eval, args=args, Dfun=_batch_jacobian, rtol=opts.rtol,
            atol=opts.atol, ml=w - 1, mu=w - 1, mxstep=opts.max_evaluations,
            full_output=True,
        )  # fmt: skip
    message = str(info["message"])
    if message == "Integration successful.":
        message = ""
    else:
        # output k + 1 was not reached: its row holds the state at t = tcur[k]
        reached = np.asarray(info["tcur"]) >= t_eval[1:]
        k = int(np.argmin(reached)) + 1 if not reached.all() else t_eval.size - 1
        Y[k + 1 :] = Y[k]
        message = f"LSODA stopped at t = {float(info['tcur'][k - 1]):.4g} s: {message}"
    S = y0.size // w
    return np.ascontiguousarray(Y.reshape(t_eval.size, S, w).transpose(1, 0, 2)), message


def held_plant(
    plant: Plant, options: SolverOptions | None = None
) -> Callable[[FloatArray, FloatArray, float], tuple[FloatArray, int, str]]:
    """The compiled plant under a zero-order hold, for the sampled-data loop.

    Returns ``advance(x, u, T) -> (x after T, evaluations, message)``: eq. (1)-(2) from
    x (i, q, q̇), shape (3n,), with the voltage u, shape (n,), held for T seconds, by
    LSODA (``odeint``) with the compiled right-hand side and Jacobian; ``message`` is
    empty on success.
    """
    opts = options if options is not None else SolverOptions()
    model = CompiledModel.held(plant)
    n, w = model.n, model.width
    y = np.zeros(w)
    status = np.zeros((1, 2))
    limits = np.array([math.inf, math.inf, 0.0])
    args = (model.params, model.ints, status, limits, np.empty(w))

    def advance(x: FloatArray, u: FloatArray, T: float) -> tuple[FloatArray, int, str]:
        y[: 3 * n], y[3 * n : 4 * n], y[4 * n :] = x, 0.0, u
        limits[2] = 0.0
        Y, info = odeint(
            _batch_rhs, y, [0.0, T], args=args, Dfun=_batch_jacobian, ml=w - 1, mu=w - 1,
            rtol=opts.rtol, atol=opts.atol, mxstep=100_000, full_output=True,
        )  # fmt: skip
        message = str(info["message"])
        if status[0, 0] != 0.0:
            status[:] = 0.0
            message = "the state became non-finite"
        elif message == "Integration successful.":
            message = ""
        return Y[-1, : 3 * n], int(limits[2]), message

    return advance


def simulate_compiled(
    plant: Plant,
    controller: Proposition1,
    x0: FloatArray,
    *,
    duration: float,
    output_interval: float = 0.01,
    options: SolverOptions | None = None,
) -> Trajectory:
    """One closed loop on the compiled path; arguments as :func:`rled.sim.reference.simulate`.

    Raises
    ------
    SimulationError
        The state diverged, the evaluation budget ran out, or LSODA failed.
    """
    x0 = np.asarray(x0, dtype=float)
    if x0.shape != (3 * plant.n,):
        raise ParameterError(
            f"initial state must have {3 * plant.n} entries (i, q, dq); got shape {x0.shape}"
        )
    (res,) = simulate_batch(
        [plant],
        [controller],
        x0,
        duration=duration,
        output_interval=output_interval,
        options=options,
    )
    if isinstance(res, SimulationError):
        raise res
    return res


def compile_kernels() -> float:
    """Compile (or load from numba's cache) every kernel; returns the seconds it took."""
    start = time.perf_counter()
    from rled.io.scenario.build import load_scenario

    sc = load_scenario(None)
    simulate_batch(
        [sc.plant] * 2, [sc.controller] * 2, sc.initial_state, duration=0.02, output_interval=0.01
    )
    return time.perf_counter() - start
