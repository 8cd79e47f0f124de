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

import numpy as np

from rled.control.baselines.torque import StaticMotorModel, TorqueGains, TorqueLaw
from rled.control.proposition1 import Proposition1
from rled.core.validation import FloatArray
from rled.model.plant import Plant


@dataclass(frozen=True, kw_only=True)
class PI2D(TorqueLaw):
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

    @property
    def n_states(self) -> int:
        """ϑ and ∫(q̃ − ϑ), n each."""
        return 2 * self.n

    def derivative(self, t: float, xc: FloatArray, q: FloatArray, dq: FloatArray) -> FloatArray:
        # (ϑ̇ = −Aϑ + Bq̇, q̃ − ϑ).
        vartheta = xc[: self.n]
        return np.concatenate((-self.A * vartheta + self.B * dq, (q - self.q_desired) - vartheta))

    def torque(self, xc: FloatArray, q: FloatArray, dq: FloatArray) -> FloatArray:
        # τ = −K_p q̃ − K_d ϑ − K_i ∫(q̃ − ϑ) [N m].
        return -self.Kp * (q - self.q_desired) - self.Kd * xc[: self.n] - self.Ki * xc[self.n :]

    def named_states(self, xc: FloatArray) -> Mapping[str, FloatArray]:
        # ``vartheta`` (..., n) [rad] and ``integral`` (..., n) [rad s].
        return MappingProxyType({"vartheta": xc[..., : self.n], "integral": xc[..., self.n :]})

    @classmethod
    def from_proposition1(cls, plant: Plant, c: Proposition1) -> PI2D:
        # Gains by the stated procedure (K_d from K̄_D, Proposition 1's own A, B).
        g = TorqueGains.of(plant, c, filtered=True)
        return cls(Kp=g.Kp, Kd=g.Kd, Ki=g.Ki, A=c.A, B=c.B, q_desired=c.q_desired, motor=g.motor)
