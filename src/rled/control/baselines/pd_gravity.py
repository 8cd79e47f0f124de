"""PD plus gravity compensation (Takegaki & Arimoto 1981), behind the static motor model.

τ = −K_p q̃ − K_d q̇ + ĝ(q), ĝ the nominal gravity model: globally asymptotically
stable on the torque-driven arm for every K_p, K_d > 0.
"""

from __future__ import annotations

from dataclasses import dataclass

from rled.control.baselines.pd import pd_torque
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
from rled.model.robots.protocol import Robot


def pd_gravity_torque(
    q: FloatArray, dq: FloatArray, xc: FloatArray, lp: FloatArray, model: FloatArray,
    out: FloatArray,
) -> None:  # fmt: skip
    """Kernel of τ = −K_p q̃ − K_d q̇ + ĝ(q) [N m] (block as plain PD's)."""
    pd_torque(q, dq, xc, lp, model, out)
    for j in range(q.shape[0]):
        out[j] += model[j]


def pd_gravity_voltage(
    q: FloatArray, dq: FloatArray, i: FloatArray, xc: FloatArray, lp: FloatArray,
    model: FloatArray, work: FloatArray, out: FloatArray,
) -> None:  # fmt: skip
    """Kernel of PD + ĝ's command through the static motor model [V]."""
    pd_gravity_torque(q, dq, xc, lp, model, out)
    static_voltage(out, dq, lp, out)


#: PD + ĝ's compiled kernels.
KERNEL = LawKernel(
    voltage=pd_gravity_voltage,
    rate=no_rate,
    name="rled.control.baselines.pd_gravity:KERNEL",
    helpers=(pd_torque, pd_gravity_torque, static_voltage),
    uses=("gravity",),
)


@dataclass(frozen=True, kw_only=True)
class PDGravity(CompiledTorqueLaw):
    """PD plus gravity compensation (Takegaki & Arimoto 1981), behind the static motor model.

    Parameters
    ----------
    Kp, Kd : ndarray, shape (n,)
        [N m/rad], [N m s/rad].
    q_desired : ndarray, shape (n,)
        q_d [rad].
    robot : Robot
        The nominal robot (its g(q)).
    motor : StaticMotorModel
        The static map τ → u.
    """

    Kp: FloatArray
    Kd: FloatArray
    q_desired: FloatArray
    robot: Robot
    motor: StaticMotorModel
    kernel = KERNEL
    _torque_kernel = staticmethod(pd_gravity_torque)

    #: The gains ``rled compare --tune`` searches: (field, how), how one of "joint"
    #: (one per joint, log-scaled), "signed" or "shared" (:mod:`rled.analysis.law_tuning`).
    searched = (("Kp", "joint"), ("Kd", "joint"))
    #: What it measures, and the model it needs (the comparison's table).
    needs = ("q, dq", "g(q); R, K_m, K_b")

    def gains(self) -> tuple[FloatArray, ...]:
        # K_p, K_d after the motor rows and q_d
        return self.Kp, self.Kd

    uses = ("gravity",)

    @property
    def model(self) -> Robot:
        """The nominal robot: ĝ(q)."""
        return self.robot

    @classmethod
    def from_proposition1(cls, plant: Plant, c: Proposition1) -> PDGravity:
        # Gains by the stated procedure (:mod:`rled.control.baselines.torque`).
        g = TorqueGains.of(plant, c)
        return cls(Kp=g.Kp, Kd=g.Kd, q_desired=c.q_desired, robot=plant.robot, motor=g.motor)
