"""Linear PID behind the static motor model.

τ = −K_p q̃ − K_d q̇ − K_i ∫q̃: locally (semiglobally with small K_i) asymptotically
stable for K_p > k_g (Kelly, Santibáñez & Loría 2005, the paper's [10]).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

from rled.control.baselines.pd import pd_torque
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


def pid_torque(
    q: FloatArray, dq: FloatArray, xc: FloatArray, lp: FloatArray, model: FloatArray,
    out: FloatArray,
) -> None:  # fmt: skip
    """Kernel of τ = −K_p q̃ − K_d q̇ − K_i ∫q̃ [N m] (block: R̂, K̂_m, K̂_b, q_d, K_p, K_d,
    K_i; xc = ∫q̃)."""
    pd_torque(q, dq, xc, lp, model, out)
    n = q.shape[0]
    for j in range(n):
        out[j] -= lp[6 * n + j] * xc[j]


def pid_voltage(
    q: FloatArray, dq: FloatArray, i: FloatArray, xc: FloatArray, lp: FloatArray,
    model: FloatArray, work: FloatArray, out: FloatArray,
) -> None:  # fmt: skip
    """Kernel of PID's command through the static motor model [V]."""
    pid_torque(q, dq, xc, lp, model, out)
    static_voltage(out, dq, lp, out)


def pid_rate(
    q: FloatArray, dq: FloatArray, i: FloatArray, xc: FloatArray, u: FloatArray,
    lp: FloatArray, model: FloatArray, work: FloatArray, out: FloatArray,
) -> None:  # fmt: skip
    """Kernel of d/dt ∫q̃ = q̃."""
    n = q.shape[0]
    for j in range(n):
        out[j] = q[j] - lp[3 * n + j]


#: PID's compiled kernels.
KERNEL = LawKernel(voltage=pid_voltage, rate=pid_rate, name="rled.control.baselines.pid:KERNEL",
                   helpers=(pd_torque, pid_torque, static_voltage))  # fmt: skip


@dataclass(frozen=True, kw_only=True)
class PID(CompiledTorqueLaw):
    """Linear PID behind the static motor model.

    Parameters
    ----------
    Kp, Kd, Ki : ndarray, shape (n,)
        [N m/rad], [N m s/rad], [N m/(rad s)].
    q_desired : ndarray, shape (n,)
        q_d [rad].
    motor : StaticMotorModel
        The static map τ → u.
    """

    Kp: FloatArray
    Kd: FloatArray
    Ki: FloatArray
    q_desired: FloatArray
    motor: StaticMotorModel
    kernel = KERNEL
    _torque_kernel = staticmethod(pid_torque)

    #: The gains ``rled compare --tune`` searches: (field, how), how one of "joint"
    #: (one per joint, log-scaled), "signed" or "shared" (:mod:`rled.analysis.law_tuning`).
    searched = (("Kp", "joint"), ("Kd", "joint"), ("Ki", "joint"))
    #: What it measures, and the model it needs (the comparison's table).
    needs = ("q, dq", "R, K_m, K_b")

    @property
    def n_states(self) -> int:
        """∫q̃, one per joint."""
        return self.n

    def gains(self) -> tuple[FloatArray, ...]:
        # K_p, K_d, K_i after the motor rows and q_d
        return self.Kp, self.Kd, self.Ki

    def named_states(self, xc: FloatArray) -> Mapping[str, FloatArray]:
        # ``integral`` (..., n) [rad s].
        return MappingProxyType({"integral": xc})

    @classmethod
    def from_proposition1(cls, plant: Plant, c: Proposition1) -> PID:
        # Gains by the stated procedure (:mod:`rled.control.baselines.torque`).
        g = TorqueGains.of(plant, c)
        return cls(Kp=g.Kp, Kd=g.Kd, Ki=g.Ki, q_desired=c.q_desired, motor=g.motor)
