"""Linear PID behind the static motor model.

τ = −K_p q̃ − K_d q̇ − K_i ∫q̃: locally (semiglobally with small K_i) asymptotically
stable for K_p > k_g (Kelly, Santibáñez & Loría 2005, the paper's [10]).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

from rled.control.baselines.torque import StaticMotorModel, TorqueGains, TorqueLaw
from rled.control.proposition1 import Proposition1
from rled.core.validation import FloatArray
from rled.model.plant import Plant


@dataclass(frozen=True, kw_only=True)
class PID(TorqueLaw):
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

    @property
    def n_states(self) -> int:
        """∫q̃, one per joint."""
        return self.n

    def derivative(self, t: float, xc: FloatArray, q: FloatArray, dq: FloatArray) -> FloatArray:
        # d/dt ∫q̃ = q̃.
        return q - self.q_desired

    def torque(self, xc: FloatArray, q: FloatArray, dq: FloatArray) -> FloatArray:
        # τ = −K_p q̃ − K_d q̇ − K_i ∫q̃ [N m].
        return -self.Kp * (q - self.q_desired) - self.Kd * dq - self.Ki * xc

    def named_states(self, xc: FloatArray) -> Mapping[str, FloatArray]:
        # ``integral`` (..., n) [rad s].
        return MappingProxyType({"integral": xc})

    @classmethod
    def from_proposition1(cls, plant: Plant, c: Proposition1) -> PID:
        # Gains by the stated procedure (:mod:`rled.control.baselines.torque`).
        g = TorqueGains.of(plant, c)
        return cls(Kp=g.Kp, Kd=g.Kd, Ki=g.Ki, q_desired=c.q_desired, motor=g.motor)
