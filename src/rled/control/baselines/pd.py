"""Plain PD, τ = −K_p q̃ − K_d q̇ (no gravity model): on the torque-driven arm it stops where
K_p (q_d − q*) = g(q*), short of q_d (Kelly, Santibáñez & Loría 2005, [10], Ch. 6)."""

from __future__ import annotations

from dataclasses import dataclass

from rled.control.baselines.torque import (
    CompiledTorqueLaw,
    StaticMotorModel,
    TorqueGains,
    no_rate,
    static_voltage,
)
from rled.control.proposition1 import Proposition1
from rled.control.protocol import LawKernel
from rled.core.validation import FloatArray
from rled.model.plant import Plant


def pd_torque(
    q: FloatArray, dq: FloatArray, xc: FloatArray, lp: FloatArray, model: FloatArray,
    out: FloatArray,
) -> None:  # fmt: skip
    """Kernel of τ = −K_p q̃ − K_d q̇ [N m] (block: R̂, K̂_m, K̂_b, q_d, K_p, K_d)."""
    n = q.shape[0]
    for j in range(n):
        out[j] = -lp[4 * n + j] * (q[j] - lp[3 * n + j]) - lp[5 * n + j] * dq[j]


def pd_voltage(
    q: FloatArray, dq: FloatArray, i: FloatArray, xc: FloatArray, lp: FloatArray,
    model: FloatArray, work: FloatArray, out: FloatArray,
) -> None:  # fmt: skip
    """Kernel of plain PD's command through the static motor model [V]."""
    pd_torque(q, dq, xc, lp, model, out)
    static_voltage(out, dq, lp, out)


#: Plain PD's compiled kernels.
KERNEL = LawKernel(voltage=pd_voltage, rate=no_rate, name="rled.control.baselines.pd:KERNEL",
                   helpers=(pd_torque, static_voltage))  # fmt: skip


@dataclass(frozen=True, kw_only=True)
class PD(CompiledTorqueLaw):
    """Plain PD, τ = −K_p q̃ − K_d q̇ through the static motor model, with no gravity model.

    Parameters
    ----------
    Kp, Kd, q_desired : ndarray, shape (n,)
        [N m/rad], [N m s/rad], q_d [rad].
    motor : StaticMotorModel
        The static map τ → u.
    """

    Kp: FloatArray
    Kd: FloatArray
    q_desired: FloatArray
    motor: StaticMotorModel
    kernel = KERNEL
    _torque_kernel = staticmethod(pd_torque)

    #: The gains ``rled compare --tune`` searches: (field, how), how one of "joint"
    #: (one per joint, log-scaled), "signed" or "shared" (:mod:`rled.analysis.law_tuning`).
    searched = (("Kp", "joint"), ("Kd", "joint"))
    #: What it measures, and the model it needs (the comparison's table).
    needs = ("q, dq", "R, K_m, K_b")

    def gains(self) -> tuple[FloatArray, ...]:
        # K_p, K_d after the motor rows and q_d
        return self.Kp, self.Kd

    @classmethod
    def from_proposition1(cls, plant: Plant, c: Proposition1) -> PD:
        g = TorqueGains.of(plant, c)
        return cls(Kp=g.Kp, Kd=g.Kd, q_desired=c.q_desired, motor=g.motor)
