"""The voltage-level adaptive regulator of Proposition 1, eq. (8)-(9).

    u  = −K̄_P q̃ − K̄_D ϑ − K̄_V q̇ + Φ(q_d) θ̂                    (8)
    θ̂  = Γ Φᵀ(q_d) ∫₀ᵗ [−q̇ + ε(−q̃ + ϑ)] dr
    ϑ  = diag{b_i p / (p + a_i)} q,   realised as ϑ̇ = −A ϑ + B q̇   (9), (22)

with q̃ = q − q_d.  No current or torque is measured.  The state is x_c = (ϑ, θ̂),
both zero at t = 0 (filter at rest, integral from 0).  All gain matrices are
diagonal and stored as their diagonals.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import TYPE_CHECKING

import numpy as np

from rled.control.protocol import CompiledLaw, Controller, LawKernel
from rled.core.errors import ParameterError
from rled.core.validation import FloatArray, scalar, vector

if TYPE_CHECKING:
    from rled.model.plant import Plant

#: The diagonal gains of (8)-(9), in the order every table and file lists them
#: (ε, a scalar, and q_d come after them).
GAIN_NAMES = ("KP", "KD", "KV", "Gamma", "A", "B")


def psi(phi_desired: FloatArray, gamma: FloatArray) -> FloatArray:
    """Ψ = Φ(q_d) Γ Φᵀ(q_d), shape (..., n, n), the matrix of (11)-(16) and Remark 2.

    Parameters
    ----------
    phi_desired : ndarray, shape (n, m)
        Φ(q_d).
    gamma : ndarray, shape (..., m)
        Diagonal of Γ (any leading batch shape).
    """
    return np.asarray(np.einsum("ic,...c,jc->...ij", phi_desired, gamma, phi_desired))


@dataclass(frozen=True, kw_only=True)
class Proposition1(Controller):
    """Proposition 1's regulator (satisfies :class:`rled.control.Controller`).

    Parameters
    ----------
    KP : array_like, shape (n,)
        Diagonal of K̄_P [V/rad], positive.
    KD : array_like, shape (n,)
        Diagonal of K̄_D [V/rad]; the paper allows it to be non-positive, so any
        finite value is accepted.
    KV : array_like, shape (n,)
        Diagonal of K̄_V [V s/rad], positive.
    Gamma : array_like, shape (m,)
        Diagonal of Γ [V/rad], positive, one per column of Φ.
    A : array_like, shape (n,)
        Filter poles a_i [1/s], positive.
    B : array_like, shape (n,)
        Filter gains b_i [-], positive (ϑ ≈ (b/a) q̇ at low frequency).
    epsilon : float
        ε > 0 [1/s].
    q_desired : array_like, shape (n,)
        Constant desired link positions q_d [rad].
    phi_desired : array_like, shape (n, m)
        Φ(q_d), the regressor of eq. (7) at q_d.
    voltage_limit : array_like, shape (n,), optional
        The drivers' supply limit [V], needed by ``anti_windup``.
    anti_windup : bool
        Conditional integration: while joint j's command exceeds its voltage limit, the
        integrand of joint j is held at zero, which freezes θ̂'s block of joint j (only
        that block enters u_j, Assumption 3).  Not part of the paper; off by default.
    prefix : str
        Name used for these gains in error messages ("controller.").
    """

    KP: FloatArray
    KD: FloatArray
    KV: FloatArray
    Gamma: FloatArray
    A: FloatArray
    B: FloatArray
    epsilon: float
    q_desired: FloatArray
    phi_desired: FloatArray
    voltage_limit: FloatArray | None = None
    anti_windup: bool = False
    prefix: str = "controller."

    #: The gains ``rled compare --tune`` searches: (field, how), how one of "joint"
    #: (one per joint, log-scaled), "signed" or "shared" (:mod:`rled.analysis.law_tuning`).
    @classmethod
    def from_proposition1(cls, plant: Plant, c: Proposition1) -> Proposition1:
        """The scenario's own gains (the registry's factory for ``"proposition1"``).

        Parameters
        ----------
        plant : Plant
            The nominal plant (unused: the gains are the scenario's).
        c : Proposition1
            The scenario's regulator, returned as it is.
        """
        return c

    searched = (
        ("KP", "joint"),
        ("KD", "signed"),
        ("KV", "joint"),
        ("A", "joint"),
        ("B", "joint"),
        ("Gamma", "shared"),
        ("epsilon", "shared"),
    )
    #: What it measures, and the model it needs (the comparison's table).
    needs = ("q, dq", "bounds on the motor and robot parameters (Remark 2); g's structure")

    def __post_init__(self) -> None:
        p = self.prefix
        q_d = vector(p + "q_desired", self.q_desired, sign="finite")
        n = q_d.size
        object.__setattr__(self, "q_desired", q_d)
        for key in ("KP", "KV", "A", "B"):
            object.__setattr__(self, key, vector(p + key, getattr(self, key), length=n))
        object.__setattr__(self, "KD", vector(p + "KD", self.KD, length=n, sign="finite"))
        phi = np.array(self.phi_desired, dtype=float)
        if phi.ndim != 2 or phi.shape[0] != n or not np.all(np.isfinite(phi)):
            raise ParameterError(
                f"phi_desired must be a finite ({n}, m) matrix, Φ(q_d); got shape {phi.shape}"
            )
        phi.setflags(write=False)
        object.__setattr__(self, "phi_desired", phi)
        gamma = vector(p + "Gamma", self.Gamma, length=phi.shape[1], per="one per parameter")
        object.__setattr__(self, "Gamma", gamma)
        object.__setattr__(self, "epsilon", scalar(p + "epsilon", self.epsilon))
        if self.voltage_limit is not None:
            limit = vector("motors.voltage_limit", self.voltage_limit, length=n)
            object.__setattr__(self, "voltage_limit", limit)
        if not isinstance(self.anti_windup, bool):
            raise ParameterError(f"{p}anti_windup must be true or false; got {self.anti_windup!r}")
        if self.anti_windup and self.voltage_limit is None:
            raise ParameterError(f"{p}anti_windup needs motors.voltage_limit")

    @property
    def n(self) -> int:
        """Number of joints."""
        return int(self.q_desired.size)

    @property
    def m(self) -> int:
        """Number of adapted parameters (columns of Φ)."""
        return int(self.phi_desired.shape[1])

    @property
    def n_states(self) -> int:
        """n filter states ϑ plus m estimates θ̂."""
        return self.n + self.m

    def initial_state(self) -> FloatArray:
        """(ϑ(0), θ̂(0)) = 0."""
        return np.zeros(self.n_states)

    @property
    def windup_limit(self) -> FloatArray:
        """Command level above which anti-windup freezes a joint's block, shape (n,) [V]
        (``inf``: never, i.e. without ``anti_windup``)."""
        if self.anti_windup and self.voltage_limit is not None:
            return self.voltage_limit
        return np.full(self.n, np.inf)

    def derivative(self, t: float, xc: FloatArray, q: FloatArray, dq: FloatArray) -> FloatArray:
        # (ϑ̇, dθ̂/dt) from (9) and the integrand of θ̂ in (8).
        out, work = np.empty(self.n_states), np.empty(2 * self.n)
        regulator_voltage(
            q, dq, xc, self.KP, self.KD, self.KV, self.q_desired, self.phi_desired, work
        )
        regulator_rate(
            q, dq, xc, work, self.A, self.B, self.epsilon, self.q_desired, self.Gamma,
            self.phi_desired, self.windup_limit, work[self.n :], out,
        )  # fmt: skip
        return out

    def voltage(self, t: float, xc: FloatArray, q: FloatArray, dq: FloatArray) -> FloatArray:
        # u of eq. (8) [V].
        out = np.empty(self.n)
        regulator_voltage(
            q, dq, xc, self.KP, self.KD, self.KV, self.q_desired, self.phi_desired, out
        )
        return out

    def saturated(self, xc: FloatArray, q: FloatArray, dq: FloatArray) -> FloatArray:
        """Boolean, shape (n,): the command of (8) exceeds the voltage limit.

        Parameters
        ----------
        xc : ndarray, shape (..., n_states)
            The controller's own state.
        q : ndarray, shape (n,)
            Link positions [rad].
        dq : ndarray, shape (n,)
            Link rates [rad/s].
        """
        if self.voltage_limit is None:
            return np.zeros(self.n, dtype=bool)
        return np.asarray(np.abs(self.voltage(0.0, xc, q, dq)) > self.voltage_limit)

    def named_states(self, xc: FloatArray) -> Mapping[str, FloatArray]:
        # ``vartheta`` (..., n) [rad] and ``theta_hat`` (..., m) [V].
        return MappingProxyType({"vartheta": xc[..., : self.n], "theta_hat": xc[..., self.n :]})

    def compiled_law(self) -> CompiledLaw:
        """The compiled form (:data:`KERNEL`): the block (K̄_P, K̄_D, K̄_V, A, B, q_d,
        anti-windup level; n each), ε, Γ (m,) and Φ(q_d) (n × m, row-major)."""
        block = np.concatenate(
            (
                self.KP, self.KD, self.KV, self.A, self.B, self.q_desired, self.windup_limit,
                [self.epsilon], self.Gamma, np.ravel(self.phi_desired),
            )
        )  # fmt: skip
        return CompiledLaw(kernel=KERNEL, block=block, n_states=self.n_states)


# -- kernels: loop form, shared with the compiled path (rled.sim.kernels) -----------------
def regulator_voltage(
    q: FloatArray,
    dq: FloatArray,
    xc: FloatArray,
    KP: FloatArray,
    KD: FloatArray,
    KV: FloatArray,
    q_desired: FloatArray,
    phi: FloatArray,
    out: FloatArray,
) -> None:
    """Kernel of eq. (8): u = −K̄_P q̃ − K̄_D ϑ − K̄_V q̇ + Φ(q_d) θ̂ into ``out[:n]`` [V].

    ``xc`` = (ϑ, θ̂), shape (n + m,); ``phi`` = Φ(q_d), shape (n, m); gains shape (n,).
    """
    n, m = phi.shape
    for i in range(n):
        u = -KP[i] * (q[i] - q_desired[i]) - KD[i] * xc[i] - KV[i] * dq[i]
        for c in range(m):
            u += phi[i, c] * xc[n + c]
        out[i] = u


def regulator_rate(
    q: FloatArray,
    dq: FloatArray,
    xc: FloatArray,
    u: FloatArray,
    A: FloatArray,
    B: FloatArray,
    epsilon: float,
    q_desired: FloatArray,
    Gamma: FloatArray,
    phi: FloatArray,
    windup_limit: FloatArray,
    work: FloatArray,
    out: FloatArray,
) -> None:
    """Kernel of (9) and θ̂'s integrand in (8): (ϑ̇, dθ̂/dt) into ``out``, shape (n + m,).

    ϑ̇ = −A ϑ + B q̇ and dθ̂/dt = Γ Φᵀ(q_d) [−q̇ + ε(−q̃ + ϑ)], the integrand of joint j
    held at zero while |u_j| > windup_limit_j (conditional integration; ``inf``: off).
    ``u`` is the command of (8), shape (n,); ``work`` is scratch of shape (n,).
    """
    n, m = phi.shape
    for i in range(n):
        out[i] = -A[i] * xc[i] + B[i] * dq[i]
        e = -dq[i] + epsilon * (-(q[i] - q_desired[i]) + xc[i])
        work[i] = 0.0 if abs(u[i]) > windup_limit[i] else e
    for c in range(m):
        s = 0.0
        for i in range(n):
            s += phi[i, c] * work[i]
        out[n + c] = Gamma[c] * s


def law_voltage(
    q: FloatArray, dq: FloatArray, i: FloatArray, xc: FloatArray, lp: FloatArray,
    model: FloatArray, work: FloatArray, out: FloatArray,
) -> None:  # fmt: skip
    """:data:`KERNEL`'s voltage: eq. (8) with the gains of the block ``lp``
    (:meth:`Proposition1.compiled_law`)."""
    n = q.shape[0]
    m = xc.shape[0] - n
    phi = lp[7 * n + 1 + m : 7 * n + 1 + m + n * m].reshape((n, m))
    regulator_voltage(q, dq, xc, lp[:n], lp[n : 2 * n], lp[2 * n : 3 * n], lp[5 * n : 6 * n],
                      phi, out)  # fmt: skip


def law_rate(
    q: FloatArray, dq: FloatArray, i: FloatArray, xc: FloatArray, u: FloatArray,
    lp: FloatArray, model: FloatArray, work: FloatArray, out: FloatArray,
) -> None:  # fmt: skip
    """:data:`KERNEL`'s state rate: (9) and θ̂'s integrand in (8), block as
    :func:`law_voltage`'s."""
    n = q.shape[0]
    m = xc.shape[0] - n
    phi = lp[7 * n + 1 + m : 7 * n + 1 + m + n * m].reshape((n, m))
    regulator_rate(
        q, dq, xc, u, lp[3 * n : 4 * n], lp[4 * n : 5 * n], lp[7 * n], lp[5 * n : 6 * n],
        lp[7 * n + 1 : 7 * n + 1 + m], phi, lp[6 * n : 7 * n], work, out,
    )  # fmt: skip


#: Proposition 1's compiled kernels.
KERNEL = LawKernel(
    voltage=law_voltage,
    rate=law_rate,
    name="rled.control.proposition1:KERNEL",
    helpers=(regulator_voltage, regulator_rate),
)
