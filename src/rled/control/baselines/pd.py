"""Plain PD, τ = −K_p q̃ − K_d q̇ (no gravity model): on the torque-driven arm it stops where
K_p (q_d − q*) = g(q*), short of q_d (Kelly, Santibáñez & Loría 2005, [10], Ch. 6)."""

from __future__ import annotations

from dataclasses import dataclass

from rled.control.baselines.torque import StaticMotorModel, TorqueGains, TorqueLaw
from rled.control.proposition1 import Proposition1
from rled.core.validation import FloatArray
from rled.model.plant import Plant


@dataclass(frozen=True, kw_only=True)
class PD(TorqueLaw):
    """Plain PD (module docstring).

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

    def torque(self, xc: FloatArray, q: FloatArray, dq: FloatArray) -> FloatArray:
        return -self.Kp * (q - self.q_desired) - self.Kd * dq

    @classmethod
    def from_proposition1(cls, plant: Plant, c: Proposition1) -> PD:
        g = TorqueGains.of(plant, c)
        return cls(Kp=g.Kp, Kd=g.Kd, q_desired=c.q_desired, motor=g.motor)
