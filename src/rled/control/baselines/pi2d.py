"""PI²D (Ortega, Loría & Kelly 1995, the paper's [9]) behind the static motor model.

In the form the paper itself describes: a PID whose velocity is replaced by the filter
ϑ = diag{b p/(p + a)} q and whose integral acts on q̃ − ϑ:
τ = −K_p q̃ − K_d ϑ − K_i ∫(q̃ − ϑ).  Needs no velocity measurement.  The original
paper could not be consulted; the form follows the paper's Sections 1 and 3.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

from rled.control.baselines.torque import (
    CompiledTorqueLaw,
    StaticMotorModel,
    TorqueGains,
    static_voltage,
)
from rled.control.proposition1 import Proposition1
from rled.control.protocol import LawKernel
from rled.core.validation import FloatArray
from rled.model.plant import Plant


def pi2d_torque(
    q: FloatArray, dq: FloatArray, xc: FloatArray, lp: FloatArray, model: FloatArray,
    out: FloatArray,
) -> None:  # fmt: skip
    """Kernel of τ = −K_p q̃ − K_d ϑ − K_i ∫(q̃ − ϑ) [N m] (block: R̂, K̂_m, K̂_b, q_d,
    K_p, K_d, K_i, A, B; xc = (ϑ, ∫(q̃ − ϑ)))."""
    n = q.shape[0]
    for j in range(n):
        out[j] = (-lp[4 * n + j] * (q[j] - lp[3 * n + j]) - lp[5 * n + j] * xc[j]
                  - lp[6 * n + j] * xc[n + j])  # fmt: skip


def pi2d_voltage(
    q: FloatArray, dq: FloatArray, i: FloatArray, xc: FloatArray, lp: FloatArray,
    model: FloatArray, work: FloatArray, out: FloatArray,
) -> None:  # fmt: skip
    """Kernel of PI²D's command through the static motor model [V]."""
    pi2d_torque(q, dq, xc, lp, model, out)
    static_voltage(out, dq, lp, out)


def pi2d_rate(
    q: FloatArray, dq: FloatArray, i: FloatArray, xc: FloatArray, u: FloatArray,
    lp: FloatArray, model: FloatArray, work: FloatArray, out: FloatArray,
) -> None:  # fmt: skip
    """Kernel of (ϑ̇ = −A ϑ + B q̇, d/dt ∫(q̃ − ϑ) = q̃ − ϑ)."""
    n = q.shape[0]
    for j in range(n):
        out[j] = -lp[7 * n + j] * xc[j] + lp[8 * n + j] * dq[j]
        out[n + j] = (q[j] - lp[3 * n + j]) - xc[j]


#: PI²D's compiled kernels.
KERNEL = LawKernel(voltage=pi2d_voltage, rate=pi2d_rate,
                   name="rled.control.baselines.pi2d:KERNEL",
                   helpers=(pi2d_torque, static_voltage))  # fmt: skip


@dataclass(frozen=True, kw_only=True)
class PI2D(CompiledTorqueLaw):
    """PI²D (Ortega, Loría & Kelly 1995, the paper's [9]) behind the static motor model.

    Parameters
    ----------
    Kp, Kd, Ki : ndarray, shape (n,)
        [N m/rad], [N m/rad] (on ϑ), [N m/(rad s)].
    A, B : ndarray, shape (n,)
        The filter's a [1/s] and b [-].
    q_desired : ndarray, shape (n,)
        q_d [rad].
    motor : StaticMotorModel
        The static map τ → u.
    """

    Kp: FloatArray
    Kd: FloatArray
    Ki: FloatArray
    A: FloatArray
    B: FloatArray
    q_desired: FloatArray
    motor: StaticMotorModel
    kernel = KERNEL
    _torque_kernel = staticmethod(pi2d_torque)

    #: The gains ``rled compare --tune`` searches: (field, how), how one of "joint"
    #: (one per joint, log-scaled), "signed" or "shared" (:mod:`rled.analysis.law_tuning`).
    searched = (("Kp", "joint"), ("Kd", "joint"), ("Ki", "joint"), ("A", "joint"), ("B", "joint"))
    #: What it measures, and the model it needs (the comparison's table).
    needs = ("q, dq", "R, K_m, K_b")

    @property
    def n_states(self) -> int:
        """ϑ and ∫(q̃ − ϑ), n each."""
        return 2 * self.n

    def gains(self) -> tuple[FloatArray, ...]:
        # K_p, K_d, K_i, A, B after the motor rows and q_d
        return self.Kp, self.Kd, self.Ki, self.A, self.B

    def named_states(self, xc: FloatArray) -> Mapping[str, FloatArray]:
        # ``vartheta`` (..., n) [rad] and ``integral`` (..., n) [rad s].
        return MappingProxyType({"vartheta": xc[..., : self.n], "integral": xc[..., self.n :]})

    @classmethod
    def from_proposition1(cls, plant: Plant, c: Proposition1) -> PI2D:
        # Gains by the stated procedure (K_d from K̄_D, Proposition 1's own A, B).
        g = TorqueGains.of(plant, c, filtered=True)
        return cls(Kp=g.Kp, Kd=g.Kd, Ki=g.Ki, A=c.A, B=c.B, q_desired=c.q_desired, motor=g.motor)
